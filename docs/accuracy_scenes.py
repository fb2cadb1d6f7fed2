"""The accuracy scenes of docs/accuracy.md (issue 11): run compare on each, write the table.

    python3 docs/accuracy_scenes.py run OUT [NAME ...]   ./softshadow compare per scene into OUT/
    python3 docs/accuracy_scenes.py write OUT            print the section's Markdown; copy the
                                                         pictures to docs/img/accuracy_scene_*

``run`` compares each scene of sample_blends/accuracy/ (default: the seven of issue 11; the world
scenes of issue 15, ``WORLD_NAMES``, by name) at 160x120 against a
truth of two halves of 512 spp, with the default model (``physical``) at ``--aa 4`` and Cycles
at 16 spp for scale (the command each runs is printed first). ``write`` reads
OUT/<scene>/compare.json and prints, per light, the bake's penumbra RMSE and mean penumbra
bias, the truth's penumbra noise and the standard error of its mean, whether issue 11's
"Done when" holds, and how the truth was made with its coverage bias; then the pictures
(side by side, the bake's fine error map, |error| 0 .. 0.05); then the world scenes' World row
(its RMSE over the receivers against the Cycles world-only truth, the truth's own noise, issue
15's bound per scene, ``WORLD_BOUNDS``) and their pictures. Standard library only.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
REPO = DOCS.parent
SCENES = REPO / "sample_blends" / "accuracy"
NAMES = ("accuracy_sphere_light", "accuracy_big_light", "accuracy_low_light",
         "accuracy_rectangle", "accuracy_disk", "accuracy_capsule", "accuracy_triangle")
# issue 15's "Done when": the world row's RMSE over its receivers against the Cycles world-only
# truth, per scene (uniform world: spheres 0.01, capsules and triangles 0.02; SH world 0.03)
WORLD_BOUNDS = {"accuracy_world_sphere": 0.01, "accuracy_world_capsule": 0.02,
                "accuracy_world_triangle": 0.02, "accuracy_world_sh": 0.03}
WORLD_NAMES = tuple(WORLD_BOUNDS)
# the "Done when" covers sphere lights and area lights; capsules and triangles have
# their own bound (penumbra RMSE <= 0.01 against the best truth available)
CAPSULE_TRIANGLE = ("accuracy_capsule", "accuracy_triangle")
COMPARE = ["--resolution", "160x120", "--reference-spp", "1024", "--aa", "4",
           "--models", "physical", "--spp", "16", "--render-samples", "16"]


def command(name: str, out: Path) -> list[str]:
    """The compare command line of one scene."""
    return [str(REPO / "softshadow"), "compare", str(SCENES / f"{name}.blend"),
            "-o", str(out / name), *COMPARE]


def run(out: Path, names) -> int:
    for name in names:
        cmd = command(name, out)
        print("$", " ".join(cmd), flush=True)
        code = subprocess.call(cmd)
        if code:
            return code
    return 0


def verdict(name, rmse, bias, noise, se) -> str:
    """Whether issue 11's bound holds for one light of scene ``name``."""
    if name in CAPSULE_TRIANGLE:
        return "yes" if rmse <= 0.01 else "no (RMSE > 0.01)"
    bad = []
    if rmse > max(0.006, 1.5 * noise):
        bad.append(f"RMSE > {max(0.006, 1.5 * noise):.4f}")
    if abs(bias) > 0.003 + se:
        bad.append(f"abs bias > {0.003 + se:.4f}")
    return "no (" + ", ".join(bad) + ")" if bad else "yes"


def _pictures(out: Path, img: Path, name: str, data: dict, bake: dict) -> list[str]:
    """Copy scene ``name``'s side-by-side picture and the bake's (fine) error map into ``img``;
    their Markdown lines."""
    short = name.removeprefix("accuracy_")
    for key, rel in (("side", "side_by_side.png"),
                     ("error", bake.get("heatmap_fine") or bake["heatmap"])):
        shutil.copyfile(out / name / rel, img / f"accuracy_scene_{short}_{key}.png")
    return [f"#### {short}: {bake['setting']}, Blender {data['blender']}", "",
            f"![{short} side by side](img/accuracy_scene_{short}_side.png)",
            f"![{short} error map](img/accuracy_scene_{short}_error.png)", ""]


def write(out: Path) -> int:
    img = DOCS / "img"
    img.mkdir(exist_ok=True)
    head = ("| scene | light | penumbra RMSE | mean penumbra bias | truth penumbra noise | "
            "truth mean SE | done when | truth geometry (coverage bias) |")
    lines = [head, "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    pictures = []
    for name in NAMES:
        path = out / name / "compare.json"
        if not path.is_file():
            continue
        data = json.loads(path.read_text())
        noise = {n["light"]: n for n in data["reference_noise"]["lights"]}
        geometry = "; ".join(
            f"{kind}: {g['made_with']} ({g['coverage']['area_bias_px']:+.1f} px area, "
            f"{100 * g['coverage']['fraction']:.2f} % abs)" if g.get("coverage") else
            f"{kind}: {g['made_with']}" for kind, g in data["truth_geometry"].items())
        bake = next(r for r in data["rows"] if r["method"] == "bake")
        for x in bake["lights"]:
            n = noise[x["light"]]
            ok = verdict(name, x["penumbra_rmse"], x["penumbra_bias"], n["penumbra_rms"],
                         n["penumbra_mean_se"])
            lines.append(
                f"| {name.removeprefix('accuracy_')} | {x['light']} | {x['penumbra_rmse']:.4f} | "
                f"{x['penumbra_bias']:+.4f} | {n['penumbra_rms']:.4f} | "
                f"{n['penumbra_mean_se']:.4f} | {ok} | {geometry} |")
        pictures += _pictures(out, img, name, data, bake)
    print("\n".join(lines + [""] + pictures))
    write_world(out, img)
    return 0


def world_verdict(name, rmse) -> str:
    """Whether issue 15's bound holds for the world row of scene ``name``."""
    bound = WORLD_BOUNDS[name]
    return "yes" if rmse <= bound else f"no (RMSE > {bound})"


def write_world(out: Path, img: Path) -> None:
    """The world section: per world scene the bake's World row over the receivers, the truth's
    own noise there, the bound, and the pictures (side by side, the bake's fine error map)."""
    lines = ["| scene | world | bake | World RMSE (receivers) | mean bias | truth noise (RMS) | "
             "truth spp | receivers | bound | done when | Cycles 16 spp World RMSE |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    pictures = []
    for name in WORLD_NAMES:
        path = out / name / "compare.json"
        if not path.is_file():
            continue
        data = json.loads(path.read_text())
        noise = next(n for n in data["reference_noise"]["lights"] if n["light"] == "World")
        bake = next(r for r in data["rows"] if r["method"] == "bake")
        cyc = next((r for r in data["rows"] if r["method"] == "cycles"), None)
        x = next(w for w in bake["lights"] if w["light"] == "World")
        c = next((w for w in cyc["lights"] if w["light"] == "World"), None) if cyc else None
        short = name.removeprefix("accuracy_")
        cycles = f"{c['rmse']:.4f}" if c else "-"
        lines.append(
            f"| {short} | {data['world']['type']} | {bake['setting']} | {x['rmse']:.4f} | "
            f"{x['bias']:+.4f} | {noise['rms']:.4f} | {data['reference_spp']} | "
            f"{data['receiver_pixels']} | {WORLD_BOUNDS[name]} | "
            f"{world_verdict(name, x['rmse'])} | {cycles} |")
        pictures += _pictures(out, img, name, data, bake)
    if len(lines) > 2:
        print("\n".join(["", "<!-- world scenes: generated by docs/accuracy_scenes.py write -->"]
                        + lines + [""] + pictures + ["<!-- end of the world scenes -->"]))


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 2 or argv[0] not in ("run", "write"):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    out = Path(argv[1])
    if argv[0] == "run":
        return run(out, argv[2:] or NAMES)
    return write(out)


if __name__ == "__main__":
    sys.exit(main())
