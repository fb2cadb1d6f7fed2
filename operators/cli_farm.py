"""The ``check-manifest`` subcommand: is a bake folder complete? (a farm job's last task)

``check-manifest DIR [--frames A-B] [--summary FILE]`` reads ``DIR/bake.json`` and checks that
every frame of the range (default: bake.json's ``frame_range`` and every frame it lists) is
listed as done and that every file a done frame names passes ``files.check_complete``. It
prints one line per problem and a last line ``softshadow: check-manifest: N of M frame(s)
done, all files complete`` (or what is missing), and writes the same as JSON to
``DIR/bake_summary.json`` (``--summary``: elsewhere), atomically.

Exit codes as ``cli.py``'s: 0 complete; 1 frames missing, failed or with incomplete files
(``bake --resume`` over the range bakes only those); 2 bad input (no readable bake.json).
"""

from __future__ import annotations

from pathlib import Path

from ..softshadow_addon.atomic import write_json_atomic
from . import files
from .cli import PROG, CliError, check_output_file, frames_arg

SUMMARY_NAME = "bake_summary.json"


def frame_list_arg(text: str) -> list[int]:
    """``"A-B,C,D-E"`` (each part as ``cli.frames_arg``) -> the sorted frames."""
    frames = set()
    for part in text.split(","):
        first, last = frames_arg(part)
        frames.update(range(first, last + 1))
    return sorted(frames)


def add_arguments(parser) -> None:
    parser.add_argument("folder", metavar="DIR", help="the bake's output folder")
    parser.add_argument("--frames", type=frame_list_arg, metavar="A-B[,C-D...]",
                        help="the frames that must be done (default: bake.json's range)")
    parser.add_argument("--summary", metavar="FILE",
                        help=f"where to write the summary JSON (default: DIR/{SUMMARY_NAME})")


def summarise(out_dir: Path, manifest: dict, frames: list[int] | None) -> dict:
    """The summary of a bake folder: ``expected``, ``done``, ``missing`` and ``failed`` (frame
    lists), ``incomplete`` ({frame: [file, ...]}), ``complete`` (bool)."""
    from .bake import records

    entries = {e.get("frame"): e for e in manifest.get("frames", []) if isinstance(e, dict)}
    if frames is None:
        first, last = manifest.get("frame_range") or (0, -1)
        expected = sorted(set(range(int(first), int(last) + 1)) | {
            f for f in entries if isinstance(f, int)})
    else:
        expected = list(frames)
    done, missing, failed, incomplete = [], [], [], {}
    for frame in expected:
        entry = entries.get(frame)
        if entry is None:
            missing.append(frame)
        elif entry.get("status") != "done":
            failed.append(frame)
        else:
            try:
                bad = [p for p in records.frame_files(entry)
                       if not files.is_complete(out_dir / p)]
            except (KeyError, TypeError, AttributeError):
                bad = ["(damaged entry)"]
            if bad:
                incomplete[str(frame)] = bad
            else:
                done.append(frame)
    return {"folder": str(out_dir), "expected": expected, "done": done, "missing": missing,
            "failed": failed, "incomplete": incomplete,
            "complete": not (missing or failed or incomplete)}


def run_check_manifest(args) -> int:
    from . import bake

    out_dir = Path(args.folder).expanduser().absolute()
    prog = f"{PROG} check-manifest"
    manifest = bake.read_manifest(out_dir)
    if manifest is None:
        raise CliError(f"{out_dir / bake.MANIFEST_NAME}: missing or not a bake's manifest",
                       prog=prog)
    summary_path = check_output_file(args.summary or out_dir / SUMMARY_NAME)
    summary = summarise(out_dir, manifest, args.frames)
    for frame in summary["missing"]:
        print(f"{prog}: frame {frame}: not baked", flush=True)
    for frame in summary["failed"]:
        print(f"{prog}: frame {frame}: failed", flush=True)
    for frame, bad in summary["incomplete"].items():
        print(f"{prog}: frame {frame}: incomplete files: {', '.join(bad)}", flush=True)
    total, done = len(summary["expected"]), len(summary["done"])
    tail = "all files complete" if summary["complete"] else \
        "run bake --resume over the range to bake the others"
    print(f"{prog}: {done} of {total} frame(s) done, {tail}", flush=True)
    write_json_atomic(summary_path, summary)
    return 0 if summary["complete"] else 1


CLI_COMMANDS = {
    "check-manifest": ("check that a bake folder lists every frame done with complete files",
                       add_arguments, run_check_manifest),
}
