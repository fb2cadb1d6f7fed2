"""The bake: export -> render passes -> engine densities -> per-light EXRs -> composite -> JSON.

``bake_scene(scene, out_dir, ...)`` runs it synchronously (batch, scripts, tests);
``bake_steps(...)`` is the same bake as a generator of progress steps, which ``drive`` advances
(the modal operator ``SOFTSHADOW_OT_bake`` drives it from a timer; closing the generator
cancels cleanly).

Per frame F (``####`` = F, 4 digits) the output folder DIR gets

- ``composite_####.exr`` (32-bit RGBA, scene linear) and ``composite_####.png`` (view transform):
  each soft-shadowed light's direct contribution x (1 - strength x f_sd) + everything else;
- ``shadow_density_<light>_####.exr``: R = G = B = f_sd of that light (0 lit, 1 umbra), A = 1;
- ``position_####.exr``: RGB = the world positions the densities were evaluated at (the Position
  pass, or positions rebuilt from Depth for EEVEE; at k x resolution with anti-aliasing k > 1),
  A = 1 where a pixel shows geometry (evaluated) and 0 for background (f_sd = 0 there);
- ``normal_####.exr`` (when the bake hands normals to the engine): RGB = the unit world normals
  of the receivers' visible side the densities were evaluated with (same pixels as
  ``position``), A = 1 where a pixel has one, 0 where the engine took the solid-angle fraction;
- ``combined_####.exr`` (the render) and ``light_<light>_####.exr`` (that light's contribution);
- ``bake.json``: see ``manifest`` and docs/bake.md.

Files are written to ``DIR/.softshadow-tmp-<pid>/`` and renamed into place when a frame is
complete, so a killed bake never leaves a half-written file under a final name. Every scene setting
the bake changes is restored afterwards (``state.scene_state``), after success, error or cancel.

Modules, one job each: ``options`` (option checks and limits), ``state`` (the settings the bake
changes: snapshot, restore, signature), ``workdir`` (output and work folders, stale work),
``manifest`` (bake.json), ``passes`` (renders per engine, positions), ``frame`` (one frame),
``pipeline`` (the frame range, its driver), ``operator`` (the UI operator), ``child_bake``,
``child`` and ``child_boot`` (the UI bake in a child process).
"""

from . import child_bake
from .frame import BakeJob, bake_frame
from .manifest import (
    MANIFEST_FORMAT,
    MANIFEST_VERSION,
    READABLE_VERSIONS,
    SourceMismatchError,
    build_manifest,
    check_source,
    done_entries,
    kept_frames,
    light_density,
    read_manifest,
    source_of,
    write_manifest,
)
from .operator import SOFTSHADOW_OT_bake, classes
from .options import (
    ENGINES,
    MAX_AA,
    MAX_POINTS,
    MAX_RESOLUTION,
    BakeInputError,
    check_scene,
    resolve_options,
    safe_name,
    unique_names,
)
from .passes import LIGHTGROUP_PREFIX, has_emission, minus_emission
from .pipeline import (
    STEPS_PER_FRAME,
    BakeCancelled,
    MissingInputError,
    bake_scene,
    bake_steps,
    check_missing,
    drive,
)
from .state import scene_state, state_signature
from .workdir import MANIFEST_NAME, check_output_dir, remove_stale_work, work_root

__all__ = [
    "ENGINES", "LIGHTGROUP_PREFIX", "MANIFEST_FORMAT", "MANIFEST_NAME", "MANIFEST_VERSION",
    "MAX_AA", "MAX_POINTS", "MAX_RESOLUTION", "READABLE_VERSIONS", "STEPS_PER_FRAME",
    "BakeCancelled",
    "BakeInputError", "BakeJob", "MissingInputError", "SOFTSHADOW_OT_bake",
    "SourceMismatchError", "bake_frame", "bake_scene", "bake_steps", "build_manifest",
    "check_missing", "check_output_dir", "check_scene", "check_source", "classes",
    "done_entries", "drive",
    "has_emission", "kept_frames", "light_density", "minus_emission", "read_manifest",
    "remove_stale_work",
    "resolve_options", "safe_name", "scene_state", "source_of", "state_signature",
    "unique_names",
    "work_root", "write_manifest",
]


def unregister():
    """The add-on goes: a running UI bake's child is killed, its copy removed."""
    child_bake.close_all()
