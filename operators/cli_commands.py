"""The ``bake`` and ``export-scene`` subcommands: their arguments, input checks and runners.

Offered to the command line (``cli.py``) through ``CLI_COMMANDS``, as every subcommand is. A bad
input raises ``cli.CliError`` (exit 2) before anything is rendered or written; see ``cli.py``'s
docstring for the exit codes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from ..softshadow_addon.atomic import write_text_atomic
from . import signals
from .cli import (
    PROG,
    CliError,
    check_blend_path,
    check_output_dir,
    check_output_file,
    frame_arg,
    frames_arg,
    int_range,
    open_blend,
    resolution_arg,
)

ENGINES = {"cycles": "CYCLES", "eevee": "EEVEE"}


def model_names() -> tuple[str, ...]:
    """The model names a scene can store (``Scene.softshadow.model``), which the bake takes.

    Read from the properties module, not the engine: parsing arguments (and ``--help``) must not
    depend on importing the engine.
    """
    from .properties import MODEL_ITEMS

    return tuple(item[0] for item in MODEL_ITEMS)


def add_bake_arguments(bake) -> None:
    """The arguments of ``bake FILE.blend -o DIR [...]``."""
    from .bake import MAX_AA

    bake.description = (
        "Bake a .blend: render its passes, evaluate the soft-shadow densities at the Position "
        "pass and composite. Options not given come from the scene's Soft Shadows settings. "
        "The .blend is opened without running its scripts and is never saved (unless "
        "--link-compositor).")
    bake.add_argument("file", metavar="FILE.blend", help="the .blend file to bake")
    bake.add_argument("-o", "--output", metavar="DIR", required=True,
                      help="output folder (made if missing); DIR/bake.json lists what was made")
    bake.add_argument("--engine", choices=sorted(ENGINES), help="render engine of the passes")
    bake.add_argument("--model", choices=model_names(), help="penumbra model of the engine")
    bake.add_argument("--samples", type=int_range(1, None), metavar="N",
                      help="light samples of the reference model")
    bake.add_argument("--render-samples", type=int_range(1, None), metavar="N",
                      help="samples of the pass renders (Cycles or EEVEE)")
    bake.add_argument("--resolution", type=resolution_arg, metavar="WxH",
                      help="output resolution in pixels (default: the scene's)")
    bake.add_argument("--frames", type=frames_arg, metavar="A-B",
                      help="inclusive frame range, or one frame (default: the current frame)")
    bake.add_argument("--aa", type=int_range(1, MAX_AA), metavar="K",
                      help=f"K x K sub-pixel evaluation of the shadows, 1..{MAX_AA}")
    bake.add_argument("--scene", metavar="NAME", help="scene to bake (default: the file's active)")
    bake.add_argument("--resume", action="store_true",
                      help="skip frames that DIR/bake.json marks done (refused when DIR was "
                           "baked from another .blend, scene, or version of the .blend)")
    bake.add_argument("--force", action="store_true",
                      help="with --resume: keep DIR's done frames even if baked from another "
                           "source")
    bake.add_argument("--allow-missing", action="store_true",
                      help="bake without missing libraries, missing linked data and blocked "
                           "Python drivers (listed in bake.json's \"dropped\"); without it "
                           "they are refused, exit 2")
    bake.add_argument("--passes-only", action="store_true", default=None,
                      help="data-pass bake (Cycles): render only Position, Depth and Normal "
                           "(one sample, no lighting) and write the densities, no composite; "
                           "the scene's own render composites them (--link-compositor)")
    bake.add_argument("--link-compositor", action="store_true",
                      help="after the bake, link DIR into the scene's compositor (F12 and "
                           "Render Animation then give the shadowed image) and save the .blend "
                           "(its previous version is kept as FILE.blend1)")
    bake.add_argument("--source", type=source_arg, help=argparse.SUPPRESS)  # the UI's child


SOURCE_KEYS = {"blend_path": (str, type(None)), "size": (int, type(None)),
               "mtime_ns": (int, type(None)), "scene": (str,)}


def source_arg(text: str) -> dict:
    """The hidden ``--source JSON`` of the UI bake's child (``bake/child.py``): bake.json's
    ``source`` (``bake.source_of``'s dict) naming the user's file, not the copy it bakes."""
    try:
        value = json.loads(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a JSON object, got {text!r}") from None
    if not isinstance(value, dict) or set(value) != set(SOURCE_KEYS) or not all(
            isinstance(value[k], kinds) and not isinstance(value[k], bool)
            for k, kinds in SOURCE_KEYS.items()):
        raise argparse.ArgumentTypeError(f"expected {{{', '.join(SOURCE_KEYS)}}}, got {text!r}")
    return value


def add_export_arguments(export) -> None:
    """The arguments of ``export-scene FILE.blend -o scene.json [--frame F]``."""
    export.description = ("Write the scene description the bake hands to the engine "
                          "(docs/scene_format.md). The .blend is opened without running its "
                          "scripts.")
    export.add_argument("file", metavar="FILE.blend", help="the .blend file to read")
    export.add_argument("-o", "--output", metavar="scene.json", required=True,
                        help="the JSON file to write (replaced if it exists)")
    export.add_argument("--frame", type=frame_arg, metavar="F",
                        help="frame to evaluate (default: the current frame)")
    export.add_argument("--scene", metavar="NAME", help="scene to export (default: the active)")
    export.add_argument("--allow-missing", action="store_true",
                        help="export without missing libraries, missing linked data and "
                             "blocked Python drivers (named on stderr); without it: exit 2")


# --------------------------------------------------------------------------------- input checks

def check_missing(scene, path: Path, allow: bool, render=True) -> list[dict]:
    """Missing libraries, missing linked data, missing world images (with ``render``) and
    failed (blocked Python) drivers of ``scene`` (``export.missing_inputs``): CliError naming
    each unless ``allow``, when one warning line on stderr names them. Returns them."""
    from . import export

    items = export.missing_inputs(scene, render=render)
    if items and not allow:
        raise CliError(f"{path}: {export.missing_line(items)}; add --allow-missing to go on "
                       "without them")
    if items:
        print(f"{PROG}: warning: {path}: going on without: {export.missing_line(items)}",
              file=sys.stderr, flush=True)
    return items


def check_bake_scene(scene, path: Path, missing=()) -> None:
    """What a bake needs before anything is rendered: a camera, a soft-shadowed light, a caster.

    The scene is read only. Raises CliError naming the file, scene and missing piece (and the
    ``missing`` inputs, from ``check_missing``, that may be why).
    """
    from . import export, render

    where = f"{path}: scene {scene.name!r}"
    why = f" ({export.missing_line(missing)})" if missing else ""
    camera = scene.camera
    if camera is None:
        raise CliError(f"{where} has no camera (set Scene > Camera)")
    if camera.type != "CAMERA":
        raise CliError(f"{where}: its camera {camera.name!r} is a {camera.type}, not a camera")
    if not export.light_objects(scene):  # the export's own choice: enabled and rendered
        raise CliError(f"{where} has no soft-shadowed light (enable Light > Soft Shadows > "
                       f"Casts Primitive Soft Shadows on at least one light){why}")
    if not export.primitive_objects(scene) and not export.has_instanced_primitive(scene):
        raise CliError(f"{where} has no soft-shadow caster (no object with Soft Shadows "
                       f"Primitive other than None){why}")
    width, height = render.effective_resolution(scene)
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
    missing = check_missing(scene, path, args.allow_missing)
    check_bake_scene(scene, path, missing)
    describe_scene(scene, path)  # bad primitive data is bad input: refuse before rendering

    from . import bake

    options = bake_options(args)
    if args.link_compositor:
        check_link_resolution(scene, path, args.resolution)
    from .bake.interrupts import sigint_noted

    came = None
    try:  # the bake makes the output folder once its own checks pass
        with sigint_noted() as came:  # a Ctrl-C that Blender dropped stops the next step
            bake.bake_scene(scene, str(out_dir), progress=_print_progress, cancel=came,
                            **options)
    except bake.SourceMismatchError as exc:  # the folder is another source's: no hint
        raise CliError(f"{path}: {exc}", prog=f"{PROG} bake") from None
    except bake.BakeInputError as exc:
        _print_resume_hint(out_dir)  # bad data at a later frame: earlier frames are kept
        raise CliError(f"{path}: {exc}", prog=f"{PROG} bake") from None
    except bake.BakeCancelled as exc:  # in batch: Ctrl-C, as the bake reports it
        _print_resume_hint(out_dir)
        print(f"{PROG}: bake interrupted: {exc}", file=sys.stderr, flush=True)
        return 130
    except Exception as exc:  # a render or engine failure mid-bake: finished frames are kept
        _print_resume_hint(out_dir)
        if came is not None and came():  # after a Ctrl-C that Blender dropped in a callback
            print(f"{PROG}: bake interrupted; the step it came in then failed: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
            return 130
        print(f"{PROG} bake: error: bake of {path} failed: {type(exc).__name__}: {exc}",
              file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        _print_resume_hint(out_dir)
        raise
    print(f"{PROG}: baked {path.name} -> {out_dir / 'bake.json'}", flush=True)
    return link_and_save(scene, path, out_dir) if args.link_compositor else 0


def check_link_resolution(scene, path: Path, resolution) -> None:
    """CliError (before any render) when --link-compositor meets a --resolution the scene
    does not render at: the linked compositor's densities must be the render's size."""
    from . import render

    size = tuple(render.effective_resolution(scene))
    if resolution is not None and tuple(resolution) != size:
        raise CliError(f"{path}: --link-compositor needs the scene's own resolution "
                       f"{size[0]}x{size[1]}, got --resolution {resolution[0]}x{resolution[1]}")


def link_and_save(scene, path: Path, out_dir: Path) -> int:
    """Link the bake in ``out_dir`` into ``scene``'s compositor and save the .blend: 0, or 1
    with one error line when the link or the save fails (the bake itself is done)."""
    import bpy

    from . import compositor_link
    from .bake import read_manifest

    try:
        compositor_link.link(scene, out_dir, read_manifest(out_dir))
        with signals.held_during_blender():  # its save handlers, as open_blend's load handlers
            bpy.ops.wm.save_mainfile(filepath=str(path))
    except (compositor_link.LinkError, RuntimeError, OSError) as exc:
        print(f"{PROG} bake: error: --link-compositor: {exc}", file=sys.stderr, flush=True)
        return 1
    print(f"{PROG}: linked the compositor of {path.name} (scene {scene.name!r}) to {out_dir}",
          flush=True)
    return 0


def _print_resume_hint(out_dir: Path) -> None:
    from . import bake

    done = bake.done_entries(bake.read_manifest(out_dir))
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
        "force": bool(getattr(args, "force", False)),
        "allow_missing": bool(getattr(args, "allow_missing", False)),
        "source": getattr(args, "source", None),
        "passes_only": getattr(args, "passes_only", None),
    }


def run_export_scene(args) -> int:
    """``export-scene FILE.blend -o scene.json [--frame F]``: the engine's view of the scene."""
    path = check_blend_path(args.file)
    out_path = check_output_file(args.output)
    if out_path.exists() and os.path.samefile(out_path, path):  # never over the input
        raise CliError(f"{out_path}: is the .blend being read; give another output file")
    scene = open_blend(path, args.scene)
    if args.frame is not None:
        with signals.held_during_blender():
            scene.frame_set(args.frame)
    check_missing(scene, path, args.allow_missing, render=False)
    description = describe_scene(scene, path)
    text = json.dumps(description, indent=2, allow_nan=False, default=_json_default) + "\n"
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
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


def _print_progress(fraction: float, text: str) -> None:
    """One line per bake step on stdout: ``softshadow: [ 42%] text`` (fraction in [0, 1], as
    ``bake.bake_scene`` reports it)."""
    print(f"{PROG}: [{100 * min(max(fraction, 0.0), 1.0):3.0f}%] {text}", flush=True)


CLI_COMMANDS = {
    "bake": ("render passes, evaluate soft shadows, composite (one set per frame)",
             add_bake_arguments, run_bake),
    "export-scene": ("write the engine's view of a .blend as scene JSON",
                     add_export_arguments, run_export_scene),
}
