"""The render passes of one frame, per engine, and the positions the densities are taken at.

``render_frame(scene, options, lights, work, view_layer)`` renders into the folder ``work``:

- the main render (Image, Depth, Position, and Normal when the bake hands normals to the
  engine and no positions render follows) at the output resolution, or, with the sub-pixel
  composite (Cycles, k > 1, ``subpixel``), at k x the resolution with the pixel's samples
  shared out over its sub-pixels;
- each soft-shadowed light's own contribution: Cycles gives it in the same render, one light
  group per light (``render.add_light_groups``); EEVEE has no light groups, so each light is
  rendered alone without the world, and when a material emits, the emission-only render is
  subtracted from each (emission is in every light-alone render);
- with the world pass (``world_pass``): Cycles' world in a light group of its own, EEVEE's
  world rendered alone (every light hidden); the Normal pass always;
- a data-pass bake (``options["passes_only"]``, Cycles) renders only ``data_render``: the data
  passes, one sample, no lights, no world, no bounces; no image and no contributions;
- a positions render, Depth and Position (and Normal) again at k x resolution with one sample:
  with k > 1 when the main render is at the output resolution, and with EEVEE or normals when
  the main render takes more than one sample per pixel (or per sub-pixel).
  The normals always come from the render the positions come from, one sample per position, so
  they are supersampled exactly like them (Cycles' Normal pass is a mean over the samples while
  its Position pass is sample 0's: with more samples a pixel on an edge would hold the mean
  normal of two surfaces at the position of one).

Scene settings are changed freely here: the pipeline restores them (``state.scene_state``).
"""

from __future__ import annotations

from contextlib import contextmanager

import bpy
import numpy as np

from .. import compat, export, render
from . import subpixel, world_pass

LIGHTGROUP_PREFIX = "softshadow_"
#: node types that emit, with their (strength, colour) input names; a linked input counts as
#: emitting (its value is unknown here)
EMITTERS = {"EMISSION": ("Strength", "Color"),
            "BSDF_PRINCIPLED": ("Emission Strength", "Emission Color")}


def view_layer_of(scene):
    """The context's view layer when it is one of ``scene``'s, else its first."""
    vl = bpy.context.view_layer
    if vl is not None and scene.view_layers.get(vl.name) == vl:
        return vl
    return scene.view_layers[0]


def _set_samples(scene, options, samples):
    if options["engine"] == "CYCLES":
        scene.cycles.samples = samples
    else:
        setattr(scene.eevee, compat.eevee_samples_attr(), samples)


def _prepare(scene, options, view_layer, casters):
    """Engine, resolution (percentage 100, no border), passes, samples; casters cast no
    shadow of their own (the baked shadow replaces it); stand-ins are hidden from the camera
    (``export.stand_ins_to_hide``)."""
    w, h = options["resolution"]
    r = scene.render
    r.engine = compat.render_engine_id(options["engine"])
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.use_border = False
    view_layer.use = True
    render.enable_passes(view_layer, position=True, depth=True,
                         normal=world_pass.needs_normals(options)
                         and not positions_render_needed(options))
    for obj in casters:
        obj.visible_shadow = False
    if world_pass.wanted(options) and options["engine"] == "CYCLES":
        world_pass.hide_from_sky(casters)  # visible_shadow alone leaves them blocking the sky
    for obj in export.stand_ins_to_hide(scene):
        obj.visible_camera = False
    _set_samples(scene, options, options["render_samples"])


#: a light type's extent, set to 0 while the shadowless render takes the light as a point
#: (``point_lights``); area lights keep theirs (their irradiance is no point's)
LIGHT_EXTENT = {"POINT": "shadow_soft_size", "SPOT": "shadow_soft_size", "SUN": "angle"}


@contextmanager
def lights_as_points(lights):
    """Within the block, each of ``lights`` (light objects) whose type has an extent in
    LIGHT_EXTENT has it at 0 (a point, or a sun of angle 0); put back afterwards."""
    changed = []
    try:
        for obj in lights:
            attr = LIGHT_EXTENT.get(obj.data.type)
            if attr is not None:
                changed.append((obj.data, attr, getattr(obj.data, attr)))
                setattr(obj.data, attr, 0.0)
        yield
    finally:
        for data, attr, value in changed:
            setattr(data, attr, value)


def _data_slots(options, normal=True) -> list:
    """The data passes the densities are taken from: Depth, Position (and Normal, when the bake
    uses normals, or the world pass, and ``normal``)."""
    return [render.DEPTH, render.POSITION] + (
        [render.NORMAL] if world_pass.needs_normals(options) and normal else [])


def positions_render_needed(options) -> bool:
    """Do the positions (and normals) come from a render of their own (one sample, aa x the
    resolution)? When the main render is coarser than aa x the resolution (it is aa x with the
    sub-pixel composite, ``subpixel``); with EEVEE or normals and more than one sample per
    pixel of the main render (EEVEE's data passes are jittered, Cycles' Normal pass is
    averaged)."""
    one_sample_only = options["engine"] == "EEVEE" or world_pass.needs_normals(options)
    if subpixel.wanted(options):
        return one_sample_only and subpixel.samples_per_subpixel(options) > 1
    return options["aa"] > 1 or (one_sample_only and options["render_samples"] > 1)


@contextmanager
def main_resolution(scene, options):
    """Within the block, the main render's resolution and samples: with the sub-pixel
    composite (``subpixel.wanted``) aa x the resolution and ``subpixel.samples_per_subpixel``
    samples, else unchanged; the output resolution and render samples put back afterwards."""
    if not subpixel.wanted(options):
        yield
        return
    w, h = options["resolution"]
    k, r = options["aa"], scene.render
    r.resolution_x, r.resolution_y = w * k, h * k
    _set_samples(scene, options, subpixel.samples_per_subpixel(options))
    try:
        yield
    finally:
        r.resolution_x, r.resolution_y = w, h
        _set_samples(scene, options, options["render_samples"])


def _cycles_main(scene, options, lights, work, view_layer):
    """One render with a light group per light: (main files, {light index: its pass}).
    The soft-shadowed lights are light-sampled only (no MIS): Cycles' BSDF-sampled rays would
    still be stopped by the casters, whose shadow rays alone are off, and the shadowless light
    would keep part of their shadow (3.6 % of the light in the penumbra under a 27-degree
    sphere light; tests/blender/test_bake_shadowless.py)."""
    for obj in lights:
        obj.data.cycles.use_multiple_importance_sampling = False
    groups = render.add_light_groups(view_layer, lights, LIGHTGROUP_PREFIX)
    slots = [render.IMAGE] + _data_slots(options, not positions_render_needed(options))
    slots += [render.light_pass(f"light{i}", g) for i, g in enumerate(groups)]
    if world_pass.wanted(options):  # the world alone in a light group of its own
        slots.append(render.light_pass("world", world_pass.add_lightgroup(scene, view_layer)))
    main = render.render_passes(scene, work / "main", slots, view_layer=view_layer,
                                kept=_kept(options, slots))
    contrib = {i: main[f"light{i}"] for i in range(len(lights))}
    if world_pass.wanted(options):
        contrib["world"] = main["world"]
    return main, contrib


def _kept(options, slots) -> set:
    """The files of the main render that become the bake's outputs as written (the combined
    render and the lights' contributions; the data passes are read and written anew): none
    with the sub-pixel composite, whose outputs are filtered from them. ``render_passes``
    writes the others uncompressed, as scratch files."""
    if subpixel.wanted(options):
        return set()
    return {name for name, _kind, _socket in slots} - {s[0] for s in _data_slots(options)}


def _render_image(scene, work, view_layer, kept=True):
    return render.render_passes(scene, work, [render.IMAGE], view_layer=view_layer,
                                kept={"image"} if kept else ())["image"]


def _eevee_main(scene, options, lights, work, view_layer):
    """The main render, then each light alone with no world (emission taken out): (main files,
    {light index: its contribution}); with the world pass also the world alone (every light
    hidden; emission taken out), under the key "world"."""
    slots = [render.IMAGE] + _data_slots(options, not positions_render_needed(options))
    kept_main = _kept(options, slots)
    main = render.render_passes(scene, work / "main", slots, view_layer=view_layer,
                                kept=kept_main)
    emits = has_emission(scene)
    kept = bool(kept_main) and not emits     # with emission the lights' files are written anew
    all_lights = [o for o in scene.objects if o.type == "LIGHT" and not o.hide_render]
    world, scene.world = scene.world, None
    contrib = {}
    for i, obj in enumerate(lights):
        for other in all_lights:
            other.hide_render = other is not obj
        contrib[i] = _render_image(scene, work / f"light{i}", view_layer, kept)
    if world_pass.wanted(options):
        for other in all_lights:
            other.hide_render = True
        scene.world = world
        contrib["world"] = _render_image(scene, work / "world", view_layer, kept)
        scene.world = None
    if emits:  # emission is in every light-alone render: take it out once
        for other in all_lights:
            other.hide_render = True
        emission = render.read_exr(_render_image(scene, work / "emission", view_layer,
                                                 kept=False))
        contrib = minus_emission(scene, work / "net", contrib, emission)
    for other in all_lights:
        other.hide_render = False
    scene.world = world
    return main, contrib


def _position_render(scene, options, work, view_layer):
    """Depth and Position (and Normal) only, at aa x resolution, one sample: Cycles' come from
    sample 0 anyway; EEVEE's from its (jittered) TAA sample, centred with one sample."""
    w, h = options["resolution"]
    aa, r = options["aa"], scene.render
    r.resolution_x, r.resolution_y = w * aa, h * aa
    _set_samples(scene, options, 1)
    render.enable_passes(view_layer, normal=world_pass.needs_normals(options))  # (only here)
    files = render.render_passes(scene, work / "positions", _data_slots(options),
                                 view_layer=view_layer)
    r.resolution_x, r.resolution_y = w, h
    _set_samples(scene, options, options["render_samples"])
    return files


#: the Cycles settings of a data-pass render (``data_render``): one sample, no bounces, no
#: denoising or adaptive sampling (with the lights and the world out, nothing is lit)
DATA_RENDER_CYCLES = {"samples": 1, "max_bounces": 0, "use_denoising": False,
                      "use_adaptive_sampling": False}


def data_render(scene, options, work, view_layer):
    """The data-pass bake's one render (Cycles): Depth, Position (and Normal) at aa x the
    resolution, with DATA_RENDER_CYCLES, every light hidden and no world, so that no lighting
    is computed. The camera rays and the materials are the full render's: the positions and
    normals are those of the bake's own one-sample positions render (tested). Returns the
    position files {depth, position[, normal]}."""
    w, h = options["resolution"]
    aa, r = options["aa"], scene.render
    r.resolution_x, r.resolution_y = w * aa, h * aa
    for key, value in DATA_RENDER_CYCLES.items():
        setattr(scene.cycles, key, value)
    for obj in scene.objects:
        if obj.type == "LIGHT":
            obj.hide_render = True
    scene.world = None
    render.enable_passes(view_layer, normal=world_pass.needs_normals(options))
    return render.render_passes(scene, work / "positions", _data_slots(options),
                                view_layer=view_layer)


def render_frame(scene, options, lights, work, view_layer, casters):
    """Render the passes of the current frame into ``work``; ``casters``: the objects whose
    own shadows the baked ones replace. Returns (main files {image, depth, position[, normal]},
    {light index: contribution EXR}, position files {depth, position[, normal]}, k of the
    position render); a data-pass bake (``passes_only``) gives no main files and no
    contributions."""
    eevee = options["engine"] == "EEVEE"
    _prepare(scene, options, view_layer, casters)
    if options.get("passes_only"):  # no image, no contributions: the user's render has them
        return {}, {}, data_render(scene, options, work, view_layer), options["aa"]
    engine_main = _eevee_main if eevee else _cycles_main
    with lights_as_points(lights if options.get("point_lights") else ()), \
            main_resolution(scene, options):
        main, contrib = engine_main(scene, options, lights, work, view_layer)
    if positions_render_needed(options):
        return main, contrib, _position_render(scene, options, work, view_layer), options["aa"]
    return main, contrib, main, options["aa"] if subpixel.wanted(options) else 1


def positions(scene, options, files):
    """World positions (H, W, 3) float64 (0 outside the mask), the foreground mask, and how
    many pixels showed geometry but had a NaN/inf position (masked out, f_sd = 0 there).

    Cycles: its Position pass (float32, pixel centres). EEVEE: its Position pass is float16, so
    positions are rebuilt from its float32 Depth and the camera, at the sub-pixel offset where
    EEVEE sampled (``render.sample_offset``, fitted to the float16 pass)."""
    depth = render.read_exr(files["depth"])[..., 0]
    pos = render.read_exr(files["position"])[..., :3].astype(np.float64)
    if options["engine"] == "EEVEE":
        mask = render.foreground_mask(depth, scene.camera)
        offset = render.sample_offset(scene, scene.camera, pos, mask)
        pos = render.positions_from_depth(scene, scene.camera, depth, offset)
    mask = render.foreground_mask(depth, scene.camera, pos)
    non_finite = int((render.foreground_mask(depth, scene.camera) & ~mask).sum())
    pos = np.where(mask[..., None], pos, 0.0)
    return pos, mask, non_finite


def normals(scene, options, files, mask):
    """Unit world normals (H, W, 3) float64 of the receivers' visible side at the positions'
    pixels (``files``: the same render as the positions), zero where ``mask`` is False or the
    pass holds no normal (the engine then takes the solid-angle fraction there); None when the
    bake renders no Normal pass. The pass's space per engine and version:
    ``compat.normal_pass_space``."""
    if not world_pass.needs_normals(options):
        return None
    space = compat.normal_pass_space(options["engine"])
    return render.world_normals(render.read_exr(files["normal"]), space, scene.camera, mask)


# ------------------------------------------------------------------------------ emission

def _emits(node) -> bool:
    strength, colour = (node.inputs.get(name) for name in EMITTERS[node.type])
    if strength is None or colour is None:
        return False
    if strength.is_linked or colour.is_linked:
        return True
    return strength.default_value > 0 and max(colour.default_value[:3]) > 0


def has_emission(scene) -> bool:
    """Does a rendered object's material emit light? (EEVEE bakes then render the emission
    alone once and subtract it from each light's render, so baked shadows leave it alone.)"""
    for obj in scene.objects:
        if obj.hide_render or not hasattr(obj, "material_slots"):
            continue
        for slot in obj.material_slots:
            mat = slot.material
            # (use_nodes is not read: 5.0 deprecates it; a tree that is off only costs a render)
            if mat is None or mat.node_tree is None:
                continue
            if any(n.type in EMITTERS and _emits(n) for n in mat.node_tree.nodes):
                return True
    return False


def minus_emission(scene, work, contrib, emission):
    """Each light-alone render (EXR paths by light index) minus the emission-only render
    ((H, W, 4) array), as new EXRs in ``work``: what each light itself contributes. Alpha is
    kept. Returns {light index: path}."""
    arrays = {}
    for i, path in contrib.items():
        arr = render.read_exr(path).astype(np.float32)
        arr[..., :3] = np.maximum(arr[..., :3] - emission[..., :3], 0.0)
        arrays[f"net{i}"] = arr
    written = render.write_exrs(scene, work, arrays)
    return {i: written[f"net{i}"] for i in contrib}
