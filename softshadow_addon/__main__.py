"""Command line: ``python -m softshadow_addon evaluate|validate|bench`` (run from the repo root).

- ``evaluate --scene S.json --points P.npy --out F.npy [--model M] [--samples N] [--no-plan]
  [--stats STATS.json] [--normals N.npy] [--world]``: P.npy holds (N, 3) (or (..., 3)) world
  positions; F.npy gets float32 (L, N), one row per light in file order, 0 = lit, 1 = umbra.
  The number of rows of P with a non-finite coordinate (they get 0) is printed on stderr. N.npy
  (the points' shape) holds the receivers' world normals: models that take normals then give
  the irradiance fraction (``evaluate.evaluate_detailed``). ``--world`` (needs ``--normals``):
  F.npy gets one more row, last, with the world's density when the scene has a world
  (docs/world.md); without a world block it is (L, N) as before.
- ``validate --scene S.json``: check a scene file, print a one-line summary.
- ``bench [--naive] [--quick] [--models M1,M2] [--only table|targets|combine]``: the
  benchmark of bench.py.
- ``accuracy [--quick] [--out FILE] [--normals]``: the measured accuracy and cost table of
  accuracy.py; ``--normals``: the table with receiver normals (accuracy_normals.py).

Files of ``evaluate``: every output path is checked before anything is computed; only
regular files are written (never a device, a FIFO or a folder), never over an input (also
through another path or a link); F.npy (and STATS.json) appear whole or not at all. P.npy must
be a regular ``.npy`` file (an ``.npz`` archive or a FIFO is refused).

Limits (docs/scene_format.md): points are read and evaluated points_io.POINTS_CHUNK (2^20) at a
time, so memory follows the chunk, not the input; a scene has at most scene.MAX_PRIMITIVES
(100000) primitives and scene.MAX_LIGHTS (1000) lights, refused at once with the count.

Exit status: 0 on success, 2 on invalid input with one line ``path: message`` on stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys

from . import points_io
from .atomic import temporary_path
from .evaluate import DEFAULT_MODEL, evaluate_detailed, resolve_model
from .points_io import RowsFile, check_outputs, chunk_ranges, open_normals, open_points
from .scene import MAX_LIGHTS, MAX_PRIMITIVES, SceneError, load_scene

EXIT_INVALID = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line ``softshadow_addon: message`` and status 2."""

    def error(self, message):
        print(f"{self.prog}: {message}", file=sys.stderr)
        raise SystemExit(EXIT_INVALID)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="softshadow_addon", description="soft shadows by function evaluation")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    limits = (f"Limits: at most {MAX_PRIMITIVES} primitives and {MAX_LIGHTS} lights per scene; "
              f"points are read {points_io.POINTS_CHUNK} at a time (memory follows that, not "
              "the input). Only regular files are read and written; outputs are checked "
              "before computing and never replace an input.")
    ev = sub.add_parser("evaluate", help="shadow densities of a scene at positions",
                        epilog=limits)
    ev.add_argument("--scene", required=True, help="scene JSON (docs/scene_format.md)")
    ev.add_argument("--points", required=True, help=".npy file of (N, 3) world positions")
    ev.add_argument("--out", required=True, help=".npy file to write: float32 (L, N)")
    ev.add_argument("--model", default=DEFAULT_MODEL, help=f"model name (default {DEFAULT_MODEL})")
    ev.add_argument("--samples", type=int, default=64, help="light samples (reference model)")
    ev.add_argument("--no-plan", action="store_true", help="evaluate naively (no culling)")
    ev.add_argument("--stats", help="write the planner's report to this JSON file")
    ev.add_argument("--normals", help=".npy file of the receivers' world normals, the points' "
                                      "shape (irradiance fraction instead of solid angle)")
    ev.add_argument("--world", action="store_true",
                    help="one more row, last: the world's density (a scene with a world "
                         "block; needs --normals)")
    va = sub.add_parser("validate", help="check a scene file", epilog=limits)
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
    ac.add_argument("--normals", action="store_true",
                    help="the table with receiver normals (physical's irradiance fraction)")
    return parser


def _evaluate_chunks(args, scene, points, out, normals=None):
    """Evaluate ``points`` (and their ``normals``, read with the same ranges) chunk by chunk
    (points_io.POINTS_CHUNK at a time) into the rows file ``out``; returns (non-finite count,
    the merged report)."""
    non_finite, parts = 0, []
    for a, b in chunk_ranges(len(points), points_io.POINTS_CHUNK):
        try:
            result = evaluate_detailed(scene, points.read(a, b), model=args.model,
                                       samples=args.samples, plan=not args.no_plan,
                                       normals=None if normals is None else normals.read(a, b),
                                       world=args.world)
        except ValueError as exc:  # unknown model name
            raise SceneError("--model", str(exc).split(": ", 1)[-1]) from None
        except MemoryError:
            need = 8 * (len(scene.lights) + 3) * (b - a)
            raise SceneError(args.points, f"too large for memory: {b - a} points x "
                                          f"{len(scene.lights)} lights need more than {need} "
                                          "bytes of float64; evaluate fewer points per call"
                             ) from None
        out.write(a, result.densities.reshape(out.rows, b - a))
        non_finite += result.non_finite
        parts.append(result.stats)
    return non_finite, merge_stats(parts)


# per-light report keys that are not summed over chunks: the smallest, or the same in all
_PER_LIGHT_MIN = ("primitives_culled",)
_CONSTANT = ("lights", "primitives", "world_row")


def merge_stats(parts: list) -> dict:
    """One report from the reports of consecutive chunks of points (evaluate_detailed's stats).

    One chunk: that report unchanged. More: counts are summed, ``skipped`` is kept where every
    chunk skipped the light for the same reason, ``primitives_culled`` is the smallest over the
    chunks (an upper bound of those culled for every point) and ``chunks`` is added."""
    if len(parts) == 1:
        return parts[0]
    first = parts[0]
    out = {}
    for key, value in first.items():
        summable = isinstance(value, int) and not isinstance(value, bool) and key not in _CONSTANT
        out[key] = sum(part[key] for part in parts) if summable else value
    out["per_light"] = [_merge_light([part["per_light"][i] for part in parts])
                        for i in range(len(first["per_light"]))]
    out["lights_skipped"] = [{"light": r["light"], "reason": r["skipped"]}
                             for r in out["per_light"] if r.get("skipped") is not None]
    if first.get("world") is not None:
        out["world"] = _merge_light([part["world"] for part in parts])
    out["chunks"] = len(parts)
    return out


def _merge_light(reports: list) -> dict:
    out = dict(reports[0])
    for key, value in reports[0].items():
        if key in _PER_LIGHT_MIN:
            out[key] = min(r.get(key, value) for r in reports)
        elif isinstance(value, int) and not isinstance(value, bool):
            out[key] = sum(r.get(key, 0) for r in reports)
    reasons = {r.get("skipped") for r in reports}
    out["skipped"] = reasons.pop() if len(reasons) == 1 else None
    return out


def _cmd_evaluate(args) -> int:
    inputs = (args.scene, args.points) + ((args.normals,) if args.normals else ())
    check_outputs((args.out, args.stats), inputs)
    scene = load_scene(args.scene)
    points = open_points(args.points)
    normals = open_normals(args.normals, points) if args.normals else None
    if args.samples < 1:
        raise SceneError("--samples", f"must be >= 1, got {args.samples}")
    if args.world and normals is None:
        raise SceneError("--world", "needs --normals (the world's density is defined for "
                                    "receivers with a normal)")
    _check_model(args.model)
    rows = len(scene.lights) + (1 if args.world and scene.world is not None else 0)
    stats_tmp = temporary_path(args.stats) if args.stats else None
    try:
        with _writing(args.out), RowsFile(args.out, rows, len(points)) as out:
            non_finite, stats = _evaluate_chunks(args, scene, points, out, normals)
            if stats_tmp is not None:  # written before either is renamed: both or neither
                with _writing(args.stats):
                    _write_file(stats_tmp, json.dumps(stats, indent=1).encode("utf-8"))
            out.commit()
        if stats_tmp is not None:
            with _writing(args.stats):
                os.replace(stats_tmp, args.stats)
    finally:
        if stats_tmp is not None:
            stats_tmp.unlink(missing_ok=True)
    print(f"non-finite points: {non_finite}", file=sys.stderr)
    return 0


def _check_model(model: str) -> None:
    """SceneError ``--model: must be one of ...`` for an unknown model, before any computing."""
    try:
        resolve_model(model)
    except ValueError as exc:
        raise SceneError("--model", str(exc).split(": ", 1)[-1]) from None


@contextlib.contextmanager
def _writing(path):
    """An OSError (a full disk, a missing folder) inside as the SceneError
    ``path: cannot write: reason``."""
    try:
        yield
    except OSError as exc:
        raise SceneError(str(path), f"cannot write: {exc.strerror or exc}") from None


def _write_file(path, data: bytes) -> None:
    """``data`` at ``path`` (a temporary), flushed to disk."""
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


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
    if args.normals:
        from .accuracy_normals import run as run_normals

        return run_normals(quick=args.quick, out=args.out)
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
