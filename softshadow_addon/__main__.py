"""Command line: ``python -m softshadow_addon evaluate|validate|bench`` (run from the repo root).

- ``evaluate --scene S.json --points P.npy --out F.npy [--model M] [--samples N] [--no-plan]
  [--stats STATS.json]``: P.npy holds (N, 3) (or (..., 3)) world positions; F.npy gets float32
  (L, N), one row per light in file order, 0 = lit, 1 = umbra. The number of rows of P with a
  non-finite coordinate (they get 0) is printed on stderr.
- ``validate --scene S.json``: check a scene file, print a one-line summary.
- ``bench [--naive] [--quick] [--models M1,M2] [--only table|targets|combine]``: the
  benchmark of bench.py.
- ``accuracy [--quick] [--out FILE]``: the measured accuracy and cost table of accuracy.py.

Exit status: 0 on success, 2 on invalid input with one line ``path: message`` on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .atomic import write_atomic
from .evaluate import DEFAULT_MODEL, evaluate_detailed
from .scene import SceneError, load_scene

EXIT_INVALID = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line ``softshadow_addon: message`` and status 2."""

    def error(self, message):
        print(f"{self.prog}: {message}", file=sys.stderr)
        raise SystemExit(EXIT_INVALID)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="softshadow_addon", description="soft shadows by function evaluation")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    ev = sub.add_parser("evaluate", help="shadow densities of a scene at positions")
    ev.add_argument("--scene", required=True, help="scene JSON (docs/scene_format.md)")
    ev.add_argument("--points", required=True, help=".npy file of (N, 3) world positions")
    ev.add_argument("--out", required=True, help=".npy file to write: float32 (L, N)")
    ev.add_argument("--model", default=DEFAULT_MODEL, help=f"model name (default {DEFAULT_MODEL})")
    ev.add_argument("--samples", type=int, default=64, help="light samples (reference model)")
    ev.add_argument("--no-plan", action="store_true", help="evaluate naively (no culling)")
    ev.add_argument("--stats", help="write the planner's report to this JSON file")
    va = sub.add_parser("validate", help="check a scene file")
    va.add_argument("--scene", required=True)
    be = sub.add_parser("bench", help="benchmark fixed synthetic workloads")
    be.add_argument("--naive", action="store_true", help="also run without planning, with ratio")
    be.add_argument("--quick", action="store_true", help="a short version")
    be.add_argument("--models", help="comma-separated models of the table (default: all)")
    be.add_argument("--only", choices=("table", "targets", "combine"),
                    help="run one part only (combine: union combines against reference)")
    ac = sub.add_parser("accuracy", help="measured accuracy/cost table (docs/method.md)")
    ac.add_argument("--quick", action="store_true", help="truth at 1024 samples, 6x6 receivers")
    ac.add_argument("--out", help="also write the table (markdown) to this file")
    return parser


def _load_points(path: str) -> np.ndarray:
    """(N, 3) float positions from a .npy file, or SceneError naming the file."""
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise SceneError(path, f"cannot read a .npy array: {exc}") from None
    except MemoryError as exc:  # a huge (or lying) header: a clear refusal, not a traceback
        raise SceneError(path, f"too large for memory: {exc}") from None
    if arr.ndim < 2 or arr.shape[-1] != 3 or not (np.issubdtype(arr.dtype, np.floating)
                                                  or np.issubdtype(arr.dtype, np.integer)):
        raise SceneError(path, f"must hold an (N, 3) float array, got {arr.dtype} {arr.shape}")
    return arr.reshape(-1, 3)


def _cmd_evaluate(args) -> int:
    scene = load_scene(args.scene)
    points = _load_points(args.points)
    if args.samples < 1:
        raise SceneError("--samples", f"must be >= 1, got {args.samples}")
    try:
        result = evaluate_detailed(scene, points, model=args.model, samples=args.samples,
                                   plan=not args.no_plan)
    except ValueError as exc:  # unknown model name
        raise SceneError("--model", str(exc).split(": ", 1)[-1]) from None
    except MemoryError:
        need = 8 * (len(scene.lights) + 3) * len(points)
        raise SceneError(args.points, f"too large for memory: {len(points)} points x "
                                      f"{len(scene.lights)} lights need more than {need} bytes "
                                      "of float64; evaluate fewer points per call") from None
    _write_atomic(args.out, lambda fh: np.save(fh, result.densities.astype(np.float32)))
    if args.stats:
        _write_atomic(args.stats, lambda fh: fh.write(json.dumps(result.stats, indent=1)
                                                      .encode("utf-8")))
    print(f"non-finite points: {result.non_finite}", file=sys.stderr)
    return 0


def _write_atomic(path: str, write) -> None:
    """``atomic.write_atomic``, with an OSError (a full disk, a missing folder) as the SceneError
    ``path: cannot write: reason``."""
    try:
        write_atomic(path, write)
    except OSError as exc:
        raise SceneError(path, f"cannot write: {exc.strerror or exc}") from None


def _cmd_validate(args) -> int:
    scene = load_scene(args.scene)
    print(f"{args.scene}: ok, {len(scene.lights)} lights, {len(scene.primitives)} primitives, "
          f"{len(scene.groups)} groups, combine {scene.combine}")
    return 0


def _cmd_bench(args) -> int:
    from .bench import main as bench_main

    models = [m for m in (args.models or "").split(",") if m] or None
    parts = (args.only,) if args.only else ("targets", "table", "combine")
    return bench_main(naive=args.naive, quick=args.quick, models=models, parts=parts)


def _cmd_accuracy(args) -> int:
    from .accuracy import run

    return run(quick=args.quick, out=args.out)


_COMMANDS = {"evaluate": _cmd_evaluate, "validate": _cmd_validate, "bench": _cmd_bench,
             "accuracy": _cmd_accuracy}


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except SceneError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_INVALID


if __name__ == "__main__":
    sys.exit(main())
