"""The batch command line: one argument parser for ``./softshadow bake|export-scene|compare|demo``
and for real Blender's ``blender -c softshadow bake ...`` (registered in :func:`register`).

``main(argv)`` takes the arguments *starting with the subcommand* and returns the exit code:

====  =====================================================================================
code  meaning
====  =====================================================================================
0     done
1     a failure while running: a render or engine error in a bake, a write that failed (full
      disk). Finished frames are kept and marked done in ``DIR/bake.json``; ``--resume``
      bakes only the others
2     bad input: invalid arguments, a missing / corrupt / not-a-.blend file, no camera, no
      soft-shadowed light, no soft-shadow caster, bad primitive data, an output folder that
      cannot be written, resolution 0, a scene too large. One line on stderr
      (``softshadow[ bake]: error: ...``) naming the file, object or field. Found before the
      bake starts, nothing is written; found at a later frame (data animated into a bad
      value), the frames before it are kept, as for 1
130   interrupted (Ctrl-C); finished frames kept, as for 1
====  =====================================================================================

A bake prints one line per step on stdout: ``softshadow: [ 42%] frame 3: evaluate``.

Files are opened with ``use_scripts=False``: the Python a .blend may carry never runs. The
opened file is never saved: a batch bake or export leaves the .blend exactly as it was.

Other modules add subcommands (``compare``, ``demo``) through a hook: a module of
``operators`` listed in :data:`HOOK_MODULES` that defines ``CLI_COMMANDS``, a dict
``{name: (help, add_arguments(parser), run(args) -> int)}``. ``run`` may raise
:class:`CliError` for bad input (exit 2) and may use the helpers here (:func:`resolution_arg`,
:func:`check_blend_path`, :func:`check_output_dir`, :func:`open_blend`).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import re
import sys
import tempfile
from pathlib import Path

PROG = "softshadow"
HOOK_MODULES = ("compare",)

# Blender's own limits: render resolution 4..65536 per axis (we allow 1: the bake may render
# positions at any size), frames -1048574..1048574 (MAXFRAME).
MAX_RESOLUTION = 65536
MAX_FRAME = 1048574
MAX_AA = 4

# The first bytes of a .blend: plain, gzip-compressed (old files), zstd-compressed (3.0+).
BLEND_MAGICS = (b"BLENDER", b"\x1f\x8b", b"\x28\xb5\x2f\xfd")

ENGINES = {"cycles": "CYCLES", "eevee": "EEVEE"}


class CliError(Exception):
    """Bad input from the command line: the message is one line naming the file, object or field.

    ``prog`` is what the message is printed after (``softshadow bake: error: ...``).
    """

    def __init__(self, message: str, prog: str = PROG):
        super().__init__(message)
        self.prog = prog


class _HelpExit(Exception):
    """argparse asked to exit (``--help``): carry the status instead of leaving the process."""

    def __init__(self, status: int):
        super().__init__(status)
        self.status = status


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of calling ``sys.exit`` (Blender must get a code)."""

    def error(self, message):
        raise CliError(f"{message} (see {self.prog} --help)", prog=self.prog)

    def exit(self, status=0, message=None):
        if message:
            sys.stderr.write(message)
        raise _HelpExit(status)


# ----------------------------------------------------------------------------------- arguments

def resolution_arg(text: str) -> tuple[int, int]:
    """``"WxH"`` -> ``(W, H)`` in pixels, each 1..65536."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT in pixels (e.g. 64x48), got {text!r}")
    width, height = int(match.group(1)), int(match.group(2))
    if not (1 <= width <= MAX_RESOLUTION and 1 <= height <= MAX_RESOLUTION):
        raise argparse.ArgumentTypeError(
            f"width and height must be 1..{MAX_RESOLUTION} pixels, got {text!r}")
    return width, height


def frames_arg(text: str) -> tuple[int, int]:
    """``"A-B"`` (inclusive) or ``"F"`` -> ``(first, last)``.

    Negative frames are allowed: ``--frames=-5--1`` (with ``=``, else it looks like an option).
    """
    match = re.fullmatch(r"\s*(-?\d+)\s*(?:(?:-|\.\.)\s*(-?\d+)\s*)?", text)
    if not match:
        raise argparse.ArgumentTypeError(f"expected a frame F or a range A-B, got {text!r}")
    first = int(match.group(1))
    last = int(match.group(2)) if match.group(2) is not None else first
    if last < first:
        raise argparse.ArgumentTypeError(f"the range ends before it starts: {text!r}")
    if not (-MAX_FRAME <= first and last <= MAX_FRAME):
        raise argparse.ArgumentTypeError(f"frames must be within +-{MAX_FRAME}, got {text!r}")
    return first, last


def frame_arg(text: str) -> int:
    """One frame number."""
    try:
        frame = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole frame number, got {text!r}") from None
    if abs(frame) > MAX_FRAME:
        raise argparse.ArgumentTypeError(f"frames must be within +-{MAX_FRAME}, got {text!r}")
    return frame


def _int_range(low: int, high: int | None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < low or (high is not None and value > high):
            span = f"{low}..{high}" if high is not None else f"at least {low}"
            raise argparse.ArgumentTypeError(f"must be {span}, got {value}")
        return value

    parse.__name__ = "int"
    return parse


def model_names() -> tuple[str, ...]:
    """The model names a scene can store (``Scene.softshadow.model``), which the bake takes.

    Read from the properties module, not the engine: parsing arguments (and ``--help``) must not
    depend on importing the engine.
    """
    from .properties import MODEL_ITEMS

    return tuple(item[0] for item in MODEL_ITEMS)


def build_parser() -> argparse.ArgumentParser:
    """The one parser for every entry point (``./softshadow`` and ``blender -c softshadow``)."""
    parser = _Parser(prog=PROG, description="Soft shadows by function evaluation: batch tools.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    bake = sub.add_parser(
        "bake", help="render passes, evaluate soft shadows, composite (one set per frame)",
        description="Bake a .blend: render its passes, evaluate the soft-shadow densities at the "
                    "Position pass and composite. Options not given come from the scene's Soft "
                    "Shadows settings. The .blend is opened without running its scripts and is "
                    "never saved.")
    bake.add_argument("file", metavar="FILE.blend", help="the .blend file to bake")
    bake.add_argument("-o", "--output", metavar="DIR", required=True,
                      help="output folder (made if missing); DIR/bake.json lists what was made")
    bake.add_argument("--engine", choices=sorted(ENGINES), help="render engine of the passes")
    bake.add_argument("--model", choices=model_names(), help="penumbra model of the engine")
    bake.add_argument("--samples", type=_int_range(1, None), metavar="N",
                      help="light samples of the reference model")
    bake.add_argument("--render-samples", type=_int_range(1, None), metavar="N",
                      help="samples of the pass renders (Cycles or EEVEE)")
    bake.add_argument("--resolution", type=resolution_arg, metavar="WxH",
                      help="output resolution in pixels (default: the scene's)")
    bake.add_argument("--frames", type=frames_arg, metavar="A-B",
                      help="inclusive frame range, or one frame (default: the current frame)")
    bake.add_argument("--aa", type=_int_range(1, MAX_AA), metavar="K",
                      help=f"K x K sub-pixel evaluation of the shadows, 1..{MAX_AA}")
    bake.add_argument("--scene", metavar="NAME", help="scene to bake (default: the file's active)")
    bake.add_argument("--resume", action="store_true",
                      help="skip frames that DIR/bake.json marks done")
    bake.set_defaults(run=run_bake)

    export = sub.add_parser(
        "export-scene", help="write the engine's view of a .blend as scene JSON",
        description="Write the scene description the bake hands to the engine "
                    "(docs/scene_format.md). The .blend is opened without running its scripts.")
    export.add_argument("file", metavar="FILE.blend", help="the .blend file to read")
    export.add_argument("-o", "--output", metavar="scene.json", required=True,
                        help="the JSON file to write (replaced if it exists)")
    export.add_argument("--frame", type=frame_arg, metavar="F",
                        help="frame to evaluate (default: the current frame)")
    export.add_argument("--scene", metavar="NAME", help="scene to export (default: the active)")
    export.set_defaults(run=run_export_scene)

    for name, (help_text, add_arguments, run) in _hook_commands().items():
        hooked = sub.add_parser(name, help=help_text, description=help_text)
        add_arguments(hooked)
        hooked.set_defaults(run=run)
    return parser


def _hook_commands() -> dict:
    """Subcommands other modules offer through ``CLI_COMMANDS`` (see the module docstring)."""
    commands = {}
    for module_name in HOOK_MODULES:
        try:
            module = importlib.import_module(f"..{module_name}", __name__)
        except ModuleNotFoundError as exc:  # that module is not written yet
            if exc.name != f"{__package__}.{module_name}":
                raise
            continue
        commands.update(getattr(module, "CLI_COMMANDS", {}))
    return commands


# --------------------------------------------------------------------------------- input checks

def check_blend_path(path: str | os.PathLike) -> Path:
    """The path of an existing, readable .blend file, judged by its first bytes; else CliError."""
    path = Path(path)
    if not path.exists():
        raise CliError(f"{path}: no such file")
    if path.is_dir():
        raise CliError(f"{path}: is a folder, not a .blend file")
    try:
        with open(path, "rb") as handle:
            head = handle.read(8)
    except OSError as exc:
        raise CliError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    if not head:
        raise CliError(f"{path}: is empty, not a .blend file")
    if not head.startswith(BLEND_MAGICS):
        raise CliError(f"{path}: not a .blend file (no BLENDER header)")
    return path.resolve()


def check_output_dir(path: str | os.PathLike) -> Path:
    """An output folder that exists and can be written, or can be made; nothing is left behind.

    Writing is probed for real (a temporary file or folder, removed at once): permission bits
    say nothing for root or on read-only mounts. Returns the absolute path; raises CliError.
    """
    path = Path(path).expanduser().absolute()
    if path.exists() and not path.is_dir():
        raise CliError(f"output folder {path}: is a file")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise CliError(f"output folder {path}: cannot be made: {existing} is a file")
    try:
        if existing == path:
            fd, probe = tempfile.mkstemp(prefix=".softshadow-probe-", dir=path)
            os.close(fd)
            os.remove(probe)
        else:
            os.rmdir(tempfile.mkdtemp(prefix=".softshadow-probe-", dir=existing))
    except OSError as exc:
        verb = "cannot be written" if existing == path else f"cannot be made in {existing}"
        raise CliError(f"output folder {path}: {verb}: {exc.strerror or exc}") from None
    return path


def check_output_file(path: str | os.PathLike) -> Path:
    """A file path whose folder exists (or can be made) and can be written; else CliError."""
    path = Path(path).expanduser().absolute()
    if path.is_dir():
        raise CliError(f"output file {path}: is a folder")
    if path.exists() and not path.is_file():  # a device or a pipe: never rename over it
        raise CliError(f"output file {path}: is not a regular file")
    try:
        check_output_dir(path.parent)
    except CliError as exc:
        raise CliError(f"output file {path}: {exc}") from None
    return path


def open_blend(path: Path, scene_name: str | None = None):
    """Open ``path`` without running its scripts and without loading its UI; return the scene.

    Raises CliError naming the file (corrupt, unreadable) or the scene (not in the file).
    """
    import bpy

    try:
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
    except RuntimeError as exc:
        reason = " ".join(str(exc).split()).removeprefix("Error: ")
        raise CliError(f"{path}: cannot be opened as a .blend file: {reason}") from None
    if scene_name is None:
        scene = bpy.context.scene
        if scene is None:
            raise CliError(f"{path}: has no scene")
        return scene
    scene = bpy.data.scenes.get(scene_name)
    if scene is None:
        names = ", ".join(repr(s.name) for s in bpy.data.scenes)
        raise CliError(f"{path}: has no scene {scene_name!r} (it has {names})")
    window = bpy.context.window or next(iter(bpy.context.window_manager.windows), None)
    if window is not None:  # make it the context scene (its depsgraph is the evaluated one)
        window.scene = scene
    return scene


def check_bake_scene(scene, path: Path) -> None:
    """What a bake needs before anything is rendered: a camera, a soft-shadowed light, a caster.

    The scene is read only. Raises CliError naming the file, scene and missing piece.
    """
    from . import export

    where = f"{path}: scene {scene.name!r}"
    camera = scene.camera
    if camera is None:
        raise CliError(f"{where} has no camera (set Scene > Camera)")
    if camera.type != "CAMERA":
        raise CliError(f"{where}: its camera {camera.name!r} is a {camera.type}, not a camera")
    if not export.light_objects(scene):  # the export's own choice: enabled and rendered
        raise CliError(f"{where} has no soft-shadowed light (enable Light > Soft Shadows > "
                       "Casts Primitive Soft Shadows on at least one light)")
    if not export.primitive_objects(scene):
        raise CliError(f"{where} has no soft-shadow caster (no object with Soft Shadows "
                       "Primitive other than None)")
    width = scene.render.resolution_x * scene.render.resolution_percentage // 100
    height = scene.render.resolution_y * scene.render.resolution_percentage // 100
    if width < 1 or height < 1:
        raise CliError(f"{where}: render resolution is {width}x{height} pixels; "
                       "pass --resolution WxH")


def describe_scene(scene, path: Path) -> dict:
    """The engine's scene description of ``scene`` at its current frame; CliError on bad data."""
    from . import export

    try:  # no depsgraph given: the export takes the context's evaluated one for this scene
        return export.scene_description(scene)
    except export.ExportError as exc:
        raise CliError(f"{path}: {exc}") from None


# ----------------------------------------------------------------------------------- commands

def run_bake(args) -> int:
    """``bake FILE.blend -o DIR ...``: validate everything first, then ``bake.bake_scene``."""
    path = check_blend_path(args.file)
    out_dir = check_output_dir(args.output)
    scene = open_blend(path, args.scene)
    check_bake_scene(scene, path)
    describe_scene(scene, path)  # bad primitive data is bad input: refuse before rendering

    from . import bake

    options = bake_options(args)
    try:  # the bake makes the output folder once its own checks pass
        bake.bake_scene(scene, str(out_dir), progress=_print_progress, **options)
    except getattr(bake, "BakeInputError", ()) as exc:
        _print_resume_hint(out_dir)  # bad data at a later frame: earlier frames are kept
        raise CliError(f"{path}: {exc}", prog=f"{PROG} bake") from None
    except getattr(bake, "BakeCancelled", ()) as exc:  # in batch: Ctrl-C, as the bake reports it
        _print_resume_hint(out_dir)
        print(f"{PROG}: bake interrupted: {exc}", file=sys.stderr, flush=True)
        return 130
    except Exception as exc:  # a render or engine failure mid-bake: finished frames are kept
        _print_resume_hint(out_dir)
        print(f"{PROG} bake: error: bake of {path} failed: {type(exc).__name__}: {exc}",
              file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        _print_resume_hint(out_dir)
        raise
    print(f"{PROG}: baked {path.name} -> {out_dir / 'bake.json'}", flush=True)
    return 0


def _done_frames(out_dir: Path) -> list[int]:
    """Frames ``out_dir/bake.json`` lists as done (none when it is missing or unreadable)."""
    try:
        report = json.loads((out_dir / "bake.json").read_text(encoding="utf-8"))
        return [int(e["frame"]) for e in report.get("frames", []) if e.get("status") == "done"]
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return []


def _print_resume_hint(out_dir: Path) -> None:
    done = _done_frames(out_dir)
    if done:
        print(f"{PROG}: {len(done)} finished frame(s) kept in {out_dir / 'bake.json'}; run "
              "again with --resume to bake only the others", file=sys.stderr, flush=True)


def bake_options(args) -> dict:
    """The keyword arguments of ``bake.bake_scene`` from the parsed arguments.

    An option not given is None, so the bake takes it from the scene (``Scene.softshadow`` and
    the render settings): engine 'CYCLES' | 'EEVEE'; resolution (W, H) pixels; frames
    (first, last) inclusive.
    """
    return {
        "engine": ENGINES[args.engine] if args.engine else None,
        "model": args.model,
        "samples": args.samples,
        "render_samples": args.render_samples,
        "resolution": args.resolution,
        "frames": args.frames,
        "aa": args.aa,
        "resume": bool(args.resume),
    }


def run_export_scene(args) -> int:
    """``export-scene FILE.blend -o scene.json [--frame F]``: the engine's view of the scene."""
    path = check_blend_path(args.file)
    out_path = check_output_file(args.output)
    scene = open_blend(path, args.scene)
    if args.frame is not None:
        scene.frame_set(args.frame)
    description = describe_scene(scene, path)
    text = json.dumps(description, indent=2, allow_nan=False, default=_json_default) + "\n"
    try:
        write_text_atomic(out_path, text)
    except OSError as exc:  # a full disk, a quota: nothing is left under the final name
        print(f"{PROG} export-scene: error: {out_path}: cannot be written: "
              f"{exc.strerror or exc}", file=sys.stderr, flush=True)
        return 1
    print(f"{PROG}: wrote {out_path} ({len(description.get('lights', []))} lights, "
          f"{len(description.get('primitives', []))} primitives)", flush=True)
    return 0


def _json_default(value):
    """numpy scalars and arrays (should the export hand any) as plain JSON numbers and lists."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file next to ``path``, then rename it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _print_progress(*args, **kwargs) -> None:
    """One line per bake step on stdout: ``softshadow: [ 42%] text``.

    Accepts ``(fraction, text)`` (fraction in [0, 1]) or just ``(text)``.
    """
    fraction = kwargs.get("fraction")
    text = kwargs.get("text", "")
    if len(args) >= 2:
        fraction, text = args[0], args[1]
    elif len(args) == 1:
        if isinstance(args[0], str):
            text = args[0]
        else:
            fraction = args[0]
    if isinstance(fraction, (int, float)) and math.isfinite(fraction):
        print(f"{PROG}: [{100 * min(max(fraction, 0.0), 1.0):3.0f}%] {text}", flush=True)
    else:
        print(f"{PROG}: {text}", flush=True)


# -------------------------------------------------------------------------------------- entry

def main(argv=None) -> int:
    """Run one subcommand; ``argv`` starts with the subcommand. Returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.run(args) or 0)
    except _HelpExit as exc:
        return exc.status
    except CliError as exc:
        print(f"{exc.prog}: error: {exc}", file=sys.stderr, flush=True)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr, flush=True)
        return 130


def _blender_command(argv) -> int:
    """``blender -c softshadow ARGS``: Blender hands the arguments after the command id."""
    return main(list(argv))


_cli_handles: list = []  # the handle register_cli_command gave; needed to unregister it


def register():
    import bpy

    _cli_handles.append(bpy.utils.register_cli_command(PROG, _blender_command))


def unregister():
    import bpy

    while _cli_handles:
        bpy.utils.unregister_cli_command(_cli_handles.pop())
