"""The scene arranged for the comparison renders, and one Cycles render read back as arrays.

:func:`prepare_scene` changes an opened file that is never saved: exact Cycles geometry for the
union primitives (``exact.py``: point clouds, hair curves, tangent-plane solids), generated
metaballs for blend groups (``generated.py``; metaball primitives are their own geometry),
sphere lights as true
spheres (``use_soft_falloff`` off), Cycles CPU with no denoising, no adaptive sampling, direct
light only (``max_bounces = 0``) and a 1-pixel box pixel filter (the bake's ``--aa`` is a box
filter too), one light group per soft-shadowed light, the casters marked with an object pass
index. What the primitives stand in for is taken out of the picture: meshes linked as
``shadow_of`` and primitive objects that render a surface of their own (curves, TRIANGLES
meshes) lose every Cycles ray visibility, since the generated geometry shows them instead.

Arrays read back have row 0 at the *top* (Blender's buffers are flipped here); radiance is
linear; seconds are wall clock.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from .. import compat, export, generated, render
from . import exact
from .options import CompareError

CASTER_INDEX = 7301            # Object pass index given to the casters (to mask their pixels)
LIGHTGROUP_PREFIX = "sscmp_"
RAY_VISIBILITY = ("visible_camera", "visible_diffuse", "visible_glossy", "visible_transmission",
                  "visible_volume_scatter", "visible_shadow")


@dataclass
class Setup:
    """What ``prepare_scene`` arranged: the lights (object names, light-group names, engine
    description order), the casters whose shadows are switched, the resolution in pixels."""

    lights: list[str]
    lightgroups: list[str]
    casters: list[str]
    hidden: list[str]
    resolution: tuple[int, int]
    description: dict = field(default_factory=dict)
    geometry: dict = field(default_factory=dict)   # kind -> the truth's objects (exact.py)
    quiet: bool = False          # hide Blender's own lines ("Saved: ...") while rendering
    world: dict | None = None    # the world block when the world lights the scene (world.py)


@contextmanager
def blender_output_hidden(enabled: bool):
    """While active, what Blender writes to stdout (file descriptor 1: a "Saved: ..." line per
    pass file) goes to a temporary file; it is replayed on stderr if the block raises."""
    if not enabled:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield
        except BaseException:
            sys.stdout.flush()
            os.dup2(saved, 1)
            sink.seek(0)
            sys.stderr.write(sink.read().decode(errors="replace")[-4000:])
            raise
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


# ------------------------------------------------------------------------------ scene setup


def prepare_scene(scene, resolution=None, *, world=True, log=print) -> Setup:
    """Arrange ``scene`` (an opened file that is never saved) for the comparison renders.

    Makes the generated geometry, switches sphere lights to true spheres, sets Cycles CPU with
    no denoising, no adaptive sampling, direct light only and a 1 px box filter, adds one light
    group per soft-shadowed light, marks the casters with an object pass index and takes the
    meshes the primitives stand in for out of every ray. Raises CompareError for scenes the
    comparison cannot handle (no camera, no soft-shadowed light, no primitive). ``world``: find
    whether the world lights the scene (``Setup.world``; compare's World row, ``world.py``).
    """
    if scene.camera is None:
        raise CompareError(f"scene {scene.name!r} has no camera (set Scene > Camera)")
    try:
        desc = export.scene_description(scene, bpy.context.evaluated_depsgraph_get())
    except export.ExportError as exc:
        raise CompareError(str(exc)) from None
    if not desc["primitives"]:
        raise CompareError(f"scene {scene.name!r} has no soft-shadow primitive")
    from .world import lighting_world

    world_light = lighting_world(scene, desc, log) if world else None
    scene.softshadow.auto_geometry = False   # no handler rebuilds hulls behind our back
    built = generated.update_geometry(scene, bpy.context.evaluated_depsgraph_get())
    if built["errors"]:
        name, msg = next(iter(built["errors"].items()))
        raise CompareError(f"Object '{name}': no geometry can be made for it: {msg}")
    geometry = exact.build_exact_geometry(scene, desc)

    r = scene.render
    if resolution is None:
        resolution = render.effective_resolution(scene)
    r.resolution_x, r.resolution_y = int(resolution[0]), int(resolution[1])
    r.resolution_percentage = 100
    r.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.use_denoising = False
    c.use_adaptive_sampling = False
    c.use_animated_seed = False
    c.max_bounces = 0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    r.film_transparent = False
    if hasattr(c, "time_limit"):
        c.time_limit = 0.0

    light_objs = export.light_objects(scene)
    for obj in light_objs:
        if obj.data.type in ("POINT", "SPOT"):
            obj.data.use_soft_falloff = False

    view_layer = scene.view_layers[0]
    lightgroups = render.add_light_groups(view_layer, light_objs, LIGHTGROUP_PREFIX)
    render.enable_passes(view_layer, depth=True)
    view_layer.use_pass_object_index = True

    made = [o for o in scene.objects if export.is_generated(o)]
    metaballs = [o for o in export.primitive_objects(scene) if o.type == "META"]
    casters = made + metaballs
    groups = [o.name for o in casters if o.type == "META"]
    if groups:
        geometry["group"] = groups
    keep = {o.name for o in casters}
    hidden = [o for o in export.shadow_casters_to_hide(scene) if o.name not in keep]
    for obj in hidden:
        for flag in RAY_VISIBILITY:
            setattr(obj, flag, False)
    for obj in casters:
        obj.hide_render = False
        obj.visible_camera = True
        obj.softshadow.show_in_bake = True  # the bake contender sees them too (issue 16)
        obj.pass_index = CASTER_INDEX
    return Setup(lights=[o.name for o in light_objs], lightgroups=lightgroups,
                 casters=[o.name for o in casters], hidden=[o.name for o in hidden],
                 resolution=(r.resolution_x, r.resolution_y), description=desc,
                 geometry=geometry, world=world_light)


#: what the casters are hidden from in the shadowless render: every ray but the camera's. Shadow
#: rays alone are not enough: Cycles' multiple importance sampling also gathers a light through
#: BSDF-sampled rays, which the casters would still stop (under a 27-degree sphere light the
#: penumbrae of the truth came out 2 % too light that way)
SHADOWLESS_HIDDEN_FROM = tuple(flag for flag in RAY_VISIBILITY if flag != "visible_camera")


def set_shadows(scene, setup: Setup, on: bool) -> None:
    """Switch the casters' Cycles shadows on (ground truth) or off (shadowless: the receivers
    are lit as if the casters were gone; the camera still sees them)."""
    for name in setup.casters:
        obj = scene.objects[name]
        for flag in SHADOWLESS_HIDDEN_FROM:
            setattr(obj, flag, on)


# ------------------------------------------------------------------------------ rendering


@dataclass
class Frame:
    """One Cycles render: arrays with row 0 at the *top*; ``seconds`` of the render call."""

    image: np.ndarray            # (H, W, 4) linear Combined
    lights: list[np.ndarray]     # per soft-shadowed light (H, W, 4) Combined_<group>
    depth: np.ndarray            # (H, W)
    index: np.ndarray            # (H, W) object pass index (point-sampled)
    seconds: float


def render_frame(scene, setup: Setup, work_dir, *, spp: int, seed: int, shadows: bool) -> Frame:
    """Render the current frame with Cycles at ``spp`` samples and ``seed`` and read its passes.

    ``seconds`` is the wall clock of the render call alone (the passes it writes included,
    reading them back excluded)."""
    scene.cycles.samples = int(spp)
    scene.cycles.seed = int(seed)
    set_shadows(scene, setup, shadows)
    slots = [render.IMAGE, render.DEPTH, ("index", "FLOAT", compat.object_index_socket())]
    slots += [render.light_pass(f"light{i}", g) for i, g in enumerate(setup.lightgroups)]
    folder = Path(tempfile.mkdtemp(prefix="frame-", dir=work_dir))
    with blender_output_hidden(setup.quiet):
        t0 = time.perf_counter()
        paths = render.render_passes(scene, folder, slots)
        seconds = time.perf_counter() - t0

    def read(name):
        return np.ascontiguousarray(render.read_exr(paths[name])[::-1]).astype(np.float64)

    frame = Frame(image=read("image"), depth=read("depth")[..., 0], index=read("index")[..., 0],
                  lights=[read(f"light{i}") for i in range(len(setup.lightgroups))],
                  seconds=seconds)
    shutil.rmtree(folder, ignore_errors=True)
    return frame


def dilate(mask: np.ndarray, px: int = 1) -> np.ndarray:
    """Boolean ``mask`` grown by ``px`` pixels (8-neighbourhood)."""
    out = np.asarray(mask, bool).copy()
    for _ in range(px):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        grown[1:, 1:] |= out[:-1, :-1]
        grown[:-1, :-1] |= out[1:, 1:]
        grown[1:, :-1] |= out[:-1, 1:]
        grown[:-1, 1:] |= out[1:, :-1]
        out = grown
    return out
