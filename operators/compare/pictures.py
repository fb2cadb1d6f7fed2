"""The comparison's pictures: side_by_side.png (final images and per-light densities of the
truth, some Cycles rows, the EEVEE rows and the bake rows at the largest ``aa``) and
heatmaps/<row>.png (|error|
of each row per light, with a colour bar, 0 .. ``report.HEAT_MAX``); for bake rows also
heatmaps/<row>_fine.png on 0 .. ``FINE_HEAT_MAX`` (penumbra errors of a few thousandths show).
Drawn with ``report`` (numpy only).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import report
from .scene import Setup
from .truth import Truth

FINE_HEAT_MAX = 0.05   # the fine error maps' |error| at full colour


def _slug(setting: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in setting).strip("_")


def write_pictures(out_dir: Path, setup: Setup, truth: Truth, rows, pictures) -> dict:
    """side_by_side.png and heatmaps/<row>.png; returns {caption: path relative to out_dir}."""
    level = np.percentile(report.luminance(truth.image), 99)
    exposure = 0.9 / level if level > 0 else 1.0
    cyc = [r for r in rows if r["method"] == "cycles"]
    picks = [cyc[i] for i in sorted({0, len(cyc) // 2, len(cyc) - 1})] if cyc else []
    bakes = [r for r in rows if r["method"] == "bake"]
    best_aa = max((r["aa"] for r in bakes), default=1)
    shown = picks + [r for r in rows if r["method"] == "eevee"]
    shown += [r for r in bakes if r["aa"] == best_aa]
    names = [f"TRUTH {truth.spp} SPP"] + [_short(r) for r in shown]
    n = max(len(report.wrap(t, truth.image.shape[1])) for t in names)
    tiles_img = [report.label(report.to_srgb8(truth.image, exposure), names[0], min_lines=n)]
    tiles_img += [report.label(report.to_srgb8(pictures[r["setting"]][1], exposure),
                               _short(r), min_lines=n) for r in shown]
    blocks = [report.label(report.grid(tiles_img, cols=4), "FINAL IMAGE", scale=2)]
    for i, name in enumerate(truth.names or setup.lights):
        tiles = [report.label(report.density_image(truth.density[i], truth.valid[i]), names[0],
                              min_lines=n)]
        tiles += [report.label(report.density_image(pictures[r["setting"]][0][i], truth.valid[i]),
                               _short(r), min_lines=n) for r in shown
                  if i < len(pictures[r["setting"]][0])]
        blocks.append(report.label(report.grid(tiles, cols=4),
                                   f"SHADOW DENSITY: {name}", scale=2))
    width = max(b.shape[1] for b in blocks)
    sheet = np.concatenate([np.pad(b, ((0, 4), (0, width - b.shape[1]), (0, 0)),
                                   constant_values=255) for b in blocks], axis=0)
    report.write_png(out_dir / "side_by_side.png", sheet)
    images = {"side by side (top: final images; below: shadow density per light, white = lit, "
              "black = umbra, blue-grey = not a receiver)": "side_by_side.png"}
    for r in rows:
        scales = [("heatmap", "", report.HEAT_MAX)]
        if r["method"] == "bake":
            scales.append(("heatmap_fine", "_fine", FINE_HEAT_MAX))
        for key, suffix, vmax in scales:
            r[key] = _heatmap(out_dir, setup, truth, r, pictures[r["setting"]][0], suffix, vmax)
    return images


def _heatmap(out_dir, setup, truth, row, dens, suffix, vmax) -> str:
    names = (truth.names or setup.lights)[:len(dens)]
    tiles = [report.label(report.heatmap(dens[i] - truth.density[i], truth.valid[i], vmax=vmax),
                          f"{name[:18]}") for i, name in enumerate(names)]
    tiles.append(report.colour_bar(max(120, tiles[0].shape[1]), vmax=vmax))
    rel = f"heatmaps/{_slug(row['setting'])}{suffix}.png"
    report.write_png(out_dir / rel, report.label(report.grid(tiles, cols=len(tiles)),
                                                 f"{row['method']} {row['setting']} "
                                                 f"RMSE {row['shadow_rmse']:.4f}"))
    return rel


def _short(row) -> str:
    if row["method"] == "cycles":
        return f"CYCLES {row['spp']} SPP"
    if row["method"] == "eevee":
        return f"EEVEE {row['taa']} TAA {row.get('device', '')}".strip()
    return f"{row['model']} AA{row['aa']}"
