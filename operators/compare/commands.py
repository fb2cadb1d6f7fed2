"""The command-line commands ``compare`` and ``demo`` (offered to operators/cli.py through
``CLI_COMMANDS``: ``{name: (help, add_arguments(parser), run(args) -> int)}``).

``demo`` compares the default sample, ``sample_blends/spheres.blend``, which only a checkout has
(the extension's zip does not ship sample_blends/): it is offered only where that file exists.
``compare`` is offered everywhere. Bad input raises ``cli.CliError`` (exit 2) naming the file
or option.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from .eevee import DEFAULT_EEVEE
from .options import (
    DEFAULT_AA,
    DEFAULT_MODELS,
    DEFAULT_REFERENCE_SPP,
    DEFAULT_RENDER_SAMPLES,
    DEFAULT_SPP,
    CompareError,
)
from .pipeline import compare_scene

DEMO_SAMPLE = Path(__file__).resolve().parents[2] / "sample_blends" / "spheres.blend"

#: The demo: the default sample at 320x240 against a 1024-spp truth; Cycles at 1..256 spp, the
#: bake (the default model, aa 1) as curves over its render samples, with its lights as they
#: are and as points (see README.md for what it prints; docs/accuracy.md has every model).
DEMO = {"resolution": (320, 240), "spp": (1, 4, 16, 64, 256), "reference_spp": 1024,
        "models": ("physical",), "aa": (1,), "render_samples": (1, 4, 16, 64),
        "point_lights": (False, True)}


def _int_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected whole numbers separated by commas, got "
                                         f"{text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected numbers >= 1, got {text!r}")
    return values


def _taa_list(text: str) -> tuple[int, ...]:
    return () if text.strip().lower() in ("", "0", "none") else _int_list(text)


def _name_list(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(",") if v.strip())


def _add_compare_arguments(parser):
    from ..cli import resolution_arg

    parser.add_argument("file", metavar="FILE.blend", help="the .blend file to compare on")
    parser.add_argument("-o", "--output", metavar="DIR", required=True,
                        help="output folder: compare.json, report.md and the pictures")
    parser.add_argument("--spp", type=_int_list, default=DEFAULT_SPP, metavar="N,N,...",
                        help="Cycles sample counts to time (default 1,4,16,64,256)")
    parser.add_argument("--models", type=_name_list, default=DEFAULT_MODELS, metavar="M,M,...",
                        help="engine models to bake (default: all five)")
    parser.add_argument("--reference-spp", type=int, default=DEFAULT_REFERENCE_SPP, metavar="N",
                        help=f"samples of the ground truth (default {DEFAULT_REFERENCE_SPP})")
    parser.add_argument("--resolution", type=resolution_arg, metavar="WxH",
                        help="pixels (default: the file's)")
    parser.add_argument("--aa", type=_int_list, default=DEFAULT_AA, metavar="K,K",
                        help="the bake's k x k sub-pixel factors (default 1,2)")
    parser.add_argument("--render-samples", type=_int_list, default=DEFAULT_RENDER_SAMPLES,
                        metavar="N,N,...",
                        help="samples of the bake's own Cycles render, swept: each bake setting "
                             "is a curve over them (default "
                             + ",".join(str(v) for v in DEFAULT_RENDER_SAMPLES) + ")")
    parser.add_argument("--point-lights", action="store_true",
                        help="also bake with the shadowless render's soft-shadowed lights as "
                             "points (exact for diffuse receivers; each setting a second curve)")
    parser.add_argument("--samples", type=int, metavar="N",
                        help="light samples of the reference model (default: the scene's)")
    parser.add_argument("--repeat", type=int, default=1, metavar="N",
                        help="timed runs per contender; the fastest is kept (default 1)")
    parser.add_argument("--scene", metavar="NAME", help="scene (default: the file's active)")
    parser.add_argument("--eevee", type=_taa_list, default=DEFAULT_EEVEE, metavar="N,N,...",
                        help="EEVEE's own soft shadows at these TAA samples (e.g. 16,64; "
                             "default: none; 0 or none: none)")
    parser.add_argument("--verbose", action="store_true",
                        help="show Blender's own output while rendering")


def _run_compare(args) -> int:
    from ..cli import CliError, check_blend_path, check_output_dir

    path = check_blend_path(args.file)
    out = check_output_dir(args.output)
    try:
        compare_scene(path, out, spp=args.spp, models=args.models,
                      reference_spp=args.reference_spp, resolution=args.resolution, aa=args.aa,
                      render_samples=args.render_samples, samples=args.samples,
                      scene_name=args.scene, repeat=args.repeat, quiet=not args.verbose,
                      eevee=args.eevee, log=_log,
                      point_lights=(False, True) if args.point_lights else (False,))
    except CompareError as exc:
        raise CliError(str(exc), prog="softshadow compare") from None
    return 0


def _add_demo_arguments(parser):
    parser.add_argument("-o", "--output", metavar="DIR", default="out/demo",
                        help="output folder (default out/demo)")
    parser.add_argument("--file", metavar="FILE.blend", default=str(DEMO_SAMPLE),
                        help="the sample to use (default sample_blends/spheres.blend)")
    parser.add_argument("--verbose", action="store_true",
                        help="show Blender's own output while rendering")


def _run_demo(args) -> int:
    from ..cli import CliError, check_blend_path, check_output_dir

    path = check_blend_path(args.file)
    out = check_output_dir(args.output)
    t0 = time.perf_counter()
    try:
        result = compare_scene(path, out, log=_log, quiet=not args.verbose, **DEMO)
    except CompareError as exc:
        raise CliError(str(exc), prog="softshadow demo") from None
    for line in fastest_lines(result):
        _log(line)
    _log(f"demo done in {time.perf_counter() - t0:.0f} s. Pictures: {out / 'side_by_side.png'} "
         f"(truth, Cycles, each model), {out / 'accuracy_vs_time.png'} (the curves: shadow and "
         f"image RMSE against seconds), heatmaps in {out / 'heatmaps'}; the table: "
         f"{out / 'report.md'}")
    return 0


def fastest_lines(result: dict) -> list[str]:
    """Per image RMSE target of ``result["time_to_image"]`` (compare.json): the bake curve that
    reaches it first, its seconds and Cycles' ("not reached" where no curve does)."""
    entries = result.get("time_to_image") or []
    cycles = next((e for e in entries if e["curve"] == "Cycles"), None)
    lines = []
    for k, x in enumerate(result.get("image_targets") or []):
        reached = [(e["times"][k]["seconds"], e) for e in entries
                   if e["curve"] != "Cycles" and e["times"][k]["seconds"] is not None]
        c = None if cycles is None else cycles["times"][k]["seconds"]
        cs = "Cycles: not reached" if c is None else f"Cycles {c:.3g} s"
        if not reached:
            lines.append(f"image RMSE {x:g}: no bake setting reaches it; {cs}")
            continue
        sec, best = min(reached, key=lambda t: t[0])
        how = "<= " if best["times"][k]["how"] == "at its first point" else ""
        ratio = "" if c is None else f" (Cycles / bake {c / sec:.2f}x)"
        lines.append(f"image RMSE {x:g}: fastest bake {best['curve']} in {how}{sec:.3g} s; "
                     f"{cs}{ratio}")
    return lines


def _log(text: str) -> None:
    print(f"softshadow: {text}", flush=True)


def cli_commands(demo_sample: Path = DEMO_SAMPLE) -> dict:
    """The commands to offer: ``compare`` always, ``demo`` where ``demo_sample`` exists."""
    commands = {
        "compare": ("compare the bake with Cycles' own soft shadows: errors, pictures, time",
                    _add_compare_arguments, _run_compare),
    }
    if demo_sample.is_file():
        commands["demo"] = ("bake and compare the default sample at 320x240 (a few minutes "
                            "on 2 cores)", _add_demo_arguments, _run_demo)
    return commands


CLI_COMMANDS = cli_commands()
