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

Every subcommand comes from a module of ``operators`` listed in :data:`COMMAND_MODULES`
(``cli_commands``: ``bake``, ``export-scene``; ``cli_farm``: ``check-manifest``; ``compare``:
``compare``, ``demo``) that defines
``CLI_COMMANDS``, a dict ``{name: (help, add_arguments(parser), run(args) -> int)}``. ``run``
may raise :class:`CliError` for bad input (exit 2) and may use the helpers here
(:func:`resolution_arg`, :func:`check_blend_path`, :func:`check_output_dir`, :func:`open_blend`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from pathlib import Path

from . import files, signals

PROG = "softshadow"
COMMAND_MODULES = ("cli_commands", "cli_farm", "compare")  # their subcommands, in --help order

# Blender's own frame limit: -1048574..1048574 (MAXFRAME). The resolution limit is the bake's
# (``bake.MAX_RESOLUTION``: 1..65536 per axis; Blender renders 4..65536, but the bake may render
# positions at any size).
MAX_FRAME = 1048574

# The first bytes of a .blend: plain, gzip-compressed (old files), zstd-compressed (3.0+).
BLEND_MAGICS = (b"BLENDER", b"\x1f\x8b", b"\x28\xb5\x2f\xfd")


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
    """``"WxH"`` -> ``(W, H)`` in pixels, each 1..``bake.MAX_RESOLUTION`` (65536)."""
    from .bake import MAX_RESOLUTION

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


def int_range(low: int, high: int | None):
    """An argparse type: a whole number in low..high (high None: no upper bound)."""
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


def build_parser() -> argparse.ArgumentParser:
    """The one parser for every entry point (``./softshadow`` and ``blender -c softshadow``):
    one subcommand per entry of each COMMAND_MODULES module's ``CLI_COMMANDS``."""
    parser = _Parser(prog=PROG, description="Soft shadows by function evaluation: batch tools.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, (help_text, add_arguments, run) in _commands().items():
        command = sub.add_parser(name, help=help_text, description=help_text)
        add_arguments(command)
        command.set_defaults(run=run)
    return parser


def _commands() -> dict:
    """{name: (help, add_arguments, run)} of every subcommand (see the module docstring)."""
    commands = {}
    for module_name in COMMAND_MODULES:
        module = importlib.import_module(f"..{module_name}", __name__)
        commands.update(module.CLI_COMMANDS)
    return commands


# --------------------------------------------------------------------------------- input checks

def check_blend_path(path: str | os.PathLike) -> Path:
    """The path of an existing, readable .blend file, judged by its first bytes; else CliError."""
    path = Path(path)
    if not path.exists():
        raise CliError(f"{path}: no such file")
    if path.is_dir():
        raise CliError(f"{path}: is a folder, not a .blend file")
    if not path.is_file():  # a FIFO would block the read below forever; a device, a socket
        raise CliError(f"{path}: is not a regular file, not a .blend file")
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
    """An output folder that exists and can be written, or can be made; nothing is left behind
    (``files.check_output_dir``). Returns the absolute path; raises CliError."""
    try:
        return files.check_output_dir(path)
    except files.OutputPathError as exc:
        raise CliError(str(exc)) from None


def check_output_file(path: str | os.PathLike) -> Path:
    """A file path whose folder exists (or can be made) and can be written; else CliError."""
    try:
        return files.check_output_file(path)
    except files.OutputPathError as exc:
        raise CliError(str(exc)) from None


def open_blend(path: Path, scene_name: str | None = None):
    """Open ``path`` without running its scripts and without loading its UI; return the scene.

    Raises CliError naming the file (corrupt, unreadable) or the scene (not in the file).
    """
    import bpy

    try:  # a Ctrl-C in the file's load handlers (Cycles' do_versions) is acted on after them
        with signals.held_during_blender():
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
