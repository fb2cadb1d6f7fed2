"""The comparison's written results: the Markdown report (its table and the equal-error time
ratios) and compare.json.

``rows`` are compare.json rows (see operators/compare): seconds are wall-clock seconds, errors
are in shadow density (0 lit .. 1 umbra) or relative image RMSE.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .curves import IMAGE_TARGETS, time_table, times_to_error
from .plots import loggable

_COLUMNS = (("method", "method", "{}"), ("setting", "setting", "{}"),
            ("seconds", "seconds", "{:.3f}"), ("bake_seconds", "bake s", "{:.3f}"),
            ("shadow_rmse", "shadow RMSE", "{:.4f}"), ("max_error", "max error", "{:.3f}"),
            ("penumbra_rmse", "penumbra RMSE", "{:.4f}"), ("image_rmse", "image RMSE", "{:.4f}"),
            ("image_rmse_receivers", "image RMSE receivers", "{:.4f}"),
            ("image_rmse_casters", "image RMSE casters", "{:.4f}"))


def markdown_table(rows) -> str:
    """The rows as a Markdown table (columns as in compare.json; '-' where a row has no value)."""
    head = "| " + " | ".join(c[1] for c in _COLUMNS) + " |"
    sep = "| " + " | ".join("---" for _ in _COLUMNS) + " |"
    lines = [head, sep]
    for r in rows:
        cells = []
        for key, _, fmt in _COLUMNS:
            v = r.get(key)
            cells.append("-" if v is None else fmt.format(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def equal_error_ratios(rows, key: str = "shadow_rmse") -> list[dict]:
    """For each bake row: the Cycles time needed for the same error, interpolated log-log along
    the measured Cycles curve, and its ratio to the bake's total seconds. ``cycles_seconds`` is
    None (and ``note`` says why) when the bake's error lies outside the measured Cycles range."""
    cyc = sorted((r for r in rows if r["method"] == "cycles"), key=lambda r: r["seconds"])
    out = []
    for r in (r for r in rows if r["method"] == "bake"):
        err = loggable(r[key])
        sec = None
        note = ""
        for a, b in zip(cyc, cyc[1:], strict=False):
            ea, eb = loggable(a[key]), loggable(b[key])
            if min(ea, eb) <= err <= max(ea, eb) and ea != eb:
                t = (math.log(err) - math.log(ea)) / (math.log(eb) - math.log(ea))
                sa, sb = loggable(a["seconds"]), loggable(b["seconds"])
                sec = math.exp(math.log(sa) + t * (math.log(sb) - math.log(sa)))
                break
        if sec is None and cyc:
            best = min(loggable(c[key]) for c in cyc)
            worst = max(loggable(c[key]) for c in cyc)
            note = ("more accurate than every Cycles run measured" if err < best else
                    "less accurate than every Cycles run measured" if err > worst else
                    "Cycles curve not monotone here")
        out.append({"setting": r["setting"], "error": r[key], "bake_seconds": r["seconds"],
                    "cycles_seconds": sec,
                    "time_ratio": (sec / r["seconds"]) if sec and r["seconds"] > 0 else None,
                    "note": note})
    return out



def ratio_table(ratios, header, *, digits=3) -> list[str]:
    """Markdown lines (ending with a blank) of an equal-error table: ``ratios`` from
    ``equal_error_ratios``, ``header`` its five column titles, seconds to ``digits`` places."""
    lines = ["| " + " | ".join(header) + " |", "| --- | --- | --- | --- | --- |"]
    for q in ratios:
        cs = "-" if q["cycles_seconds"] is None else f"{q['cycles_seconds']:.{digits}f}"
        ratio = (q["note"] or "-") if q["time_ratio"] is None else f"{q['time_ratio']:.2f}x"
        lines.append(f"| {q['setting']} | {q['error']:.4f} | {q['bake_seconds']:.{digits}f} | "
                     f"{cs} | {ratio} |")
    return lines + [""]

def truth_lines(meta: dict) -> list[str]:
    """Markdown lines (ending with a blank): how the truth renders each primitive kind and its
    coverage bias against the exact hulls (``meta["truth_geometry"]``, see compare/coverage)."""
    geometry = meta.get("truth_geometry") or {}
    if not geometry:
        return []
    lines = ["## How the truth was made", "",
             "Coverage of each kind's casters alone (Cycles Alpha) against the exact hulls, in "
             "pixels of this resolution: area bias (> 0: the truth's casters too big), summed "
             "|difference| and that as a fraction of the exact area.", "",
             "| kind | primitives | truth geometry | exact area px | area bias px | abs diff px "
             "| fraction |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for kind, g in geometry.items():
        c = g.get("coverage")
        cells = (["-"] * 4 if c is None else
                 [f"{c['area_px']:.0f}", f"{c['area_bias_px']:+.1f}", f"{c['abs_diff_px']:.1f}",
                  f"{c['fraction']:.4f}"])
        lines.append(f"| {kind} | {g.get('primitives')} | {g.get('made_with')} | "
                     + " | ".join(cells) + " |")
    return lines + [""]


def light_lines(meta: dict, rows) -> list[str]:
    """Markdown lines (ending with a blank): per light and row, the penumbra RMSE and mean
    penumbra bias, with the truth's penumbra noise and the standard error of its mean; with a
    "World" row (compare's world, issue 15) its RMSE and bias over all its receivers too."""
    noise = {n["light"]: n for n in (meta.get("reference_noise") or {}).get("lights", [])}
    if not noise:
        return []
    lines = ["## Per light: penumbra errors against the truth's own noise", "",
             "| light | method | setting | penumbra RMSE | mean penumbra bias | truth penumbra "
             "noise | truth mean SE | penumbra px |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        for x in r.get("lights") or []:
            n = noise.get(x["light"], {})
            lines.append(f"| {x['light']} | {r['method']} | {r['setting']} | "
                         f"{x['penumbra_rmse']:.4f} | {x['penumbra_bias']:+.4f} | "
                         f"{n.get('penumbra_rms', 0.0):.4f} | {n.get('penumbra_mean_se', 0.0):.4f}"
                         f" | {x['penumbra_pixels']} |")
    world = noise.get("World")
    if world is None:
        return lines + [""]
    lines += ["", "## The world row: errors over its receivers (issue 15)", "",
              "| method | setting | World RMSE | mean bias | truth noise (RMS) |",
              "| --- | --- | --- | --- | --- |"]
    for r in rows:
        for x in r.get("lights") or []:
            if x["light"] == "World" and "rmse" in x:
                lines.append(f"| {r['method']} | {r['setting']} | {x['rmse']:.4f} | "
                             f"{x['bias']:+.4f} | {world.get('rms', 0.0):.4f} |")
    return lines + [""]


def write_report(out_dir, meta: dict, rows, images: dict) -> Path:
    """Write ``DIR/report.md``: what was measured, the table, equal-error time ratios and the
    pictures (``images``: caption -> path relative to DIR). Returns the path."""
    out_dir = Path(out_dir)
    noise = meta.get("reference_noise", {})
    lines = [f"# Soft shadows against Cycles: {meta.get('scene', '')}", ""]
    lines.append(
        f"Resolution {meta.get('resolution')}, reference {meta.get('reference_spp')} spp "
        f"(two halves of {meta.get('reference_spp', 0) // 2} spp, different seeds); reference "
        f"noise (RMS, density): {noise.get('rms', 0):.4f} overall, "
        f"{noise.get('penumbra_rms', 0):.4f} in penumbrae. Blender {meta.get('blender')}, "
        f"{meta.get('cpus')} CPU threads. Every row is a measurement of this run.")
    lines += ["", "Errors are in shadow density (0 lit .. 1 umbra) on receiver pixels; image RMSE "
              "is relative to the mean pixel value, over the whole frame and over the receiver "
              "pixels only (without the casters' own surfaces) and over the casters' own pixels "
              "(the truth and the bake show the same exact geometry there). Bake seconds: "
              "`seconds` is the total (its shadowless render, density evaluation and composite), "
              "`bake s` the density evaluation alone.", "", markdown_table(rows), ""]
    lines += truth_lines(meta) + light_lines(meta, rows)
    ratios = equal_error_ratios(rows)
    if ratios:
        lines += ["## Equal shadow error: Cycles time against bake time", ""]
        lines += ratio_table(ratios, ("bake", "shadow RMSE", "bake s", "Cycles s at that error",
                                      "ratio"), digits=3)
        lines += ["## Equal whole-frame image error: Cycles time against bake time", ""]
        lines += ratio_table(equal_error_ratios(rows, "image_rmse"),
                             ("bake", "image RMSE", "bake s", "Cycles s at that error", "ratio"),
                             digits=3)
    targets = meta.get("image_targets") or IMAGE_TARGETS
    lines += ["## Time to reach an image RMSE, per curve", "",
              "Each curve is one contender setting over its sample counts (Cycles: spp; a bake "
              "setting: its render samples), interpolated log-log between measured points; "
              "'<=' where the curve's first point (fewest samples) is already below the target "
              "(its seconds are an upper bound), in brackets Cycles' time over the curve's.", ""]
    lines += time_table(times_to_error(rows, targets), targets)
    for caption, rel in images.items():
        lines += [f"### {caption}", "", f"![{caption}]({rel})", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON (numpy scalars converted; non-finite floats become null)."""

    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, Path):
            return str(v)
        return v

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(clean(obj), indent=2))
    return path
