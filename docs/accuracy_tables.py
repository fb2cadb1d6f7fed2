"""Make the measured part of docs/accuracy.md from compare runs (numpy + standard library).

    python docs/accuracy_tables.py out/accuracy > /tmp/accuracy_tables.md

For each ``out/accuracy/<sample>/compare.json`` (made by ``./softshadow compare``, see
docs/accuracy.md): copies side_by_side.png, accuracy_vs_time.png and two heatmaps to
``docs/img/accuracy_<sample>_*.png`` and prints a Markdown section with the run's settings, its
reference noise, the table of rows, the equal-error time ratios (shadow RMSE; whole-frame
image RMSE) and the time each curve (Cycles by spp; each bake setting by its render samples)
takes to reach a whole-frame image RMSE. The summary lists, per sample, the bake setting fastest
against Cycles at equal whole-frame image error and the most accurate one. Nothing is typed in
by hand.
"""

import json
import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS.parent))  # operators/report is numpy only: no bpy needed
from operators import report  # noqa: E402


def section(run_dir: Path) -> str:
    data = json.loads((run_dir / "compare.json").read_text())
    name = run_dir.name
    rows = data["rows"]
    img = DOCS / "img"
    img.mkdir(exist_ok=True)
    pics = {"side": "side_by_side.png", "time": "accuracy_vs_time.png"}
    cyc = [r for r in rows if r["method"] == "cycles"]
    bakes = [r for r in rows if r["method"] == "bake"]
    best = min(bakes, key=lambda r: r["shadow_rmse"]) if bakes else None
    mid = cyc[len(cyc) // 2] if cyc else None
    for key, row in (("heat_cycles", mid), ("heat_best", best)):
        if row is not None:
            pics[key] = row["heatmap"]
    for key, rel in pics.items():
        shutil.copyfile(run_dir / rel, img / f"accuracy_{name}_{key}.png")
    n = data["reference_noise"]
    lines = [f"### {data['scene']}", "",
             f"{data['resolution'][0]}x{data['resolution'][1]} px, truth {data['reference_spp']} "
             f"spp ({data['reference_seconds']:.1f} s for its four half renders), "
             f"{data['receiver_pixels']} receiver pixels, {data['penumbra_pixels']} penumbra "
             f"pixel-lights; lights {', '.join(data['lights'])}; bake render "
             f"{data['render_samples']} spp. Reference noise (RMS density): {n['rms']:.4f} over "
             f"receivers, {n['penumbra_rms']:.4f} in penumbrae. Blender {data['blender']}, "
             f"{data['cpus']} CPU threads.", "", report.markdown_table(rows), ""]
    for key, what in (("shadow_rmse", "shadow RMSE"),
                      ("image_rmse", "whole-frame image RMSE"),
                      ("image_rmse_receivers", "receivers' image RMSE")):
        ratios = report.equal_error_ratios(rows, key)
        if not ratios:
            continue
        lines += [f"Equal {what} (Cycles time interpolated log-log along its curve):", ""]
        lines += report.ratio_table(ratios, ("bake", what, "total s", "Cycles s at that error",
                                             "Cycles / bake"), digits=2)
    targets = data.get("image_targets") or report.IMAGE_TARGETS
    lines += ["Time to reach a whole-frame image RMSE, per curve (log-log between its measured "
              "points; '<=': its first point (fewest samples) is already below; in brackets "
              "Cycles' time over the curve's):", ""]
    lines += report.time_table(report.times_to_error(rows, targets), targets)
    lines += [f"![{name}: side by side](img/accuracy_{name}_side.png)", "",
              f"![{name}: shadow RMSE and whole-frame image RMSE against seconds, one line per "
              f"curve](img/accuracy_{name}_time.png)", ""]
    if "heat_cycles" in pics:
        lines += [f"Error maps (|error|, 0 .. {report.HEAT_MAX}): Cycles {mid['setting']} and "
                  f"the most accurate bake, {best['setting']}:", "",
                  f"![{name}: error of Cycles {mid['setting']}]"
                  f"(img/accuracy_{name}_heat_cycles.png) "
                  f"![{name}: error of {best['setting']}](img/accuracy_{name}_heat_best.png)", ""]
    return "\n".join(lines)


def summary(run_dirs) -> str:
    """One line per sample: the most accurate bake (shadow RMSE) and the Cycles time at its
    error, and the same for the fastest bake within 10 % of the best error."""
    lines = ["| sample | bake | shadow RMSE | total s | evaluation s | Cycles s at that error "
             "| Cycles / bake | Cycles 64 spp: RMSE, s |", "| --- | --- | --- | --- | --- | --- "
             "| --- | --- |"]
    for run in run_dirs:
        data = json.loads((run / "compare.json").read_text())
        rows = data["rows"]
        bakes = [r for r in rows if r["method"] == "bake"]
        if not bakes:
            continue
        best = min(bakes, key=lambda r: r["shadow_rmse"])
        quick = min((r for r in bakes if r["shadow_rmse"] <= 1.1 * best["shadow_rmse"]),
                    key=lambda r: r["seconds"])
        ratios = {q["setting"]: q for q in report.equal_error_ratios(rows)}
        c64 = next((r for r in rows if r["method"] == "cycles" and r["spp"] == 64), None)
        c64s = "-" if c64 is None else f"{c64['shadow_rmse']:.4f}, {c64['seconds']:.2f}"
        for r in [best] + ([quick] if quick is not best else []):
            q = ratios[r["setting"]]
            cs = "-" if q["cycles_seconds"] is None else f"{q['cycles_seconds']:.2f}"
            ratio = ((q["note"] or "-") if q["time_ratio"] is None
                     else f"{q['time_ratio']:.2f}x")
            lines.append(f"| {run.name} | {r['setting']} | {r['shadow_rmse']:.4f} | "
                         f"{r['seconds']:.2f} | {r['bake_seconds']:.3f} | {cs} | {ratio} | "
                         f"{c64s} |")
    return "\n".join(lines)


def image_summary(run_dirs, key="image_rmse") -> str:
    """One line per sample: the bake row with the highest Cycles / bake time ratio at equal
    ``key`` (whole-frame or receivers' image RMSE, interpolated along Cycles' curve), and the
    row with the lowest error with its ratio (or why it has none)."""
    lines = ["| sample | bake | image RMSE | total s | Cycles s at that error | Cycles / bake |",
             "| --- | --- | --- | --- | --- | --- |"]
    for run in run_dirs:
        rows = json.loads((run / "compare.json").read_text())["rows"]
        ratios = report.equal_error_ratios(rows, key)
        if not ratios:
            continue
        timed = [q for q in ratios if q["time_ratio"] is not None]
        picks = []
        if timed:
            picks.append(max(timed, key=lambda q: q["time_ratio"]))
        most = min(ratios, key=lambda q: q["error"])
        if most not in picks:
            picks.append(most)
        for q in picks:
            cs = "-" if q["cycles_seconds"] is None else f"{q['cycles_seconds']:.2f}"
            ratio = ((q["note"] or "-") if q["time_ratio"] is None
                     else f"{q['time_ratio']:.2f}x")
            lines.append(f"| {run.name} | {q['setting']} | {q['error']:.4f} | "
                         f"{q['bake_seconds']:.2f} | {cs} | {ratio} |")
    return "\n".join(lines)


def main(argv):
    root = Path(argv[0] if argv else "out/accuracy")
    runs = sorted(p for p in root.iterdir() if (p / "compare.json").exists())
    print("## Summary\n")
    print("At equal whole-frame image RMSE: the bake setting fastest against Cycles, and the "
          "most accurate one.\n")
    print(image_summary(runs))
    print()
    print("The same on the receivers' pixels only (without the casters' own surfaces):\n")
    print(image_summary(runs, "image_rmse_receivers"))
    print()
    print("At equal shadow RMSE: the most accurate bake setting, and the fastest within 10 % "
          "of its error.\n")
    print(summary(runs))
    print()
    print("\n".join(section(p) for p in runs))


if __name__ == "__main__":
    main(sys.argv[1:])
