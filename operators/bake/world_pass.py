"""The bake's world pass (issue 15): the sky's occlusion by the primitives as one more density.

With ``Scene.softshadow.world_shadows`` on (``bake_scene(..., world=True)``; the option
``"world": True``), each frame exports the world (``export.scene_description(...,
with_world=True)``: a world the export refuses is a BakeInputError naming the world and the
node) and, unless the frame's world is skipped (``skip_reason``: none, disabled, black, no
caster; then nothing of this module runs and the frame is baked as without the toggle):

- the Normal pass is rendered (the world always needs the receivers' normals, also when the
  lights' model takes none: ``needs_normals``);
- the density f_w (0: the whole sky reaches the receiver, 1: none of it) is
  ``softshadow_addon.world_eval.evaluate_world`` at the same (sub-)pixels as the lights'
  densities, k x k box-filtered, written as ``density_world_####.exr`` (R = G = B);
- the world's own light: Cycles puts the world alone in the light group WORLD_LIGHTGROUP
  (``World.lightgroup``; its ``Combined_<group>`` pass), EEVEE renders the world alone (every
  light hidden, emission taken out), ``world_####.exr``;
- the composite takes ``strength x world light x f_w`` out of the image, as for a light
  (``compositor.composite_array``), strength = ``Scene.softshadow.world_strength`` (0..1).

The casters' engine shadows: ``visible_shadow = False`` does not stop a mesh blocking the sky
(Cycles gathers the world through BSDF-sampled rays, which that flag leaves alone; measured on
5.0.1: floor under a hidden-from-camera ball 0.358 with it off against 0.405 unoccluded). With
the world pass, Cycles' casters are also invisible to diffuse, glossy, transmission and volume
rays (HIDE_FROM_SKY), which gives the unoccluded 0.405; their bounce light and reflections then
leave the render too, as their shadows do. The bake's state table restores every one.
"""

from __future__ import annotations

import numpy as np

from .. import compositor, render
from .options import BakeInputError

#: the Cycles light group the world is put in for the bake's render
WORLD_LIGHTGROUP = "softshadow_world"
#: what the world's density is (bake.json's ``quantity``)
QUANTITY = "world irradiance fraction"
#: the ray visibilities switched off on the casters so that they do not block the sky in Cycles
HIDE_FROM_SKY = compositor.HIDE_FROM_SKY


def wanted(options) -> bool:
    """Is the world pass asked for (the toggle)?"""
    return bool(options.get("world"))


def skip_reason(options, desc) -> str | None:
    """Why this frame has no world pass (None: it has one): 'off' (the toggle), 'no world',
    or the planner's reason (disabled, black, no caster: ``planner.world_skip_reason``)."""
    if not wanted(options):
        return "off"
    if "world" not in desc:
        return "no world"
    from ... import softshadow_addon as engine
    from ...softshadow_addon import planner

    return planner.world_skip_reason(engine.parse_scene(desc), None)


def frame_options(options, reason) -> dict:
    """The options of one frame: ``world`` kept only when the frame has a world pass, so a
    skipped frame renders and evaluates exactly as without the toggle."""
    out = {k: v for k, v in options.items() if k != "world"}
    if reason is None:
        out["world"] = True
    return out


def needs_normals(options) -> bool:
    """Does the frame render the Normal pass (the lights' model takes normals, or the world)?"""
    return bool(options["normals"] or options.get("world"))


def hide_from_sky(casters) -> None:
    """Cycles: the casters out of the world's occlusion (HIDE_FROM_SKY off; restored by the
    bake's state table)."""
    for obj in casters:
        for attr in HIDE_FROM_SKY:
            setattr(obj, attr, False)


def add_lightgroup(scene, view_layer) -> str:
    """Cycles: the world alone in the light group WORLD_LIGHTGROUP of ``view_layer`` (added
    when missing); returns the group's name (its pass: ``render.light_pass``)."""
    world = scene.world
    try:
        world.lightgroup = WORLD_LIGHTGROUP
    except (AttributeError, TypeError, RuntimeError) as exc:  # a linked world is read-only
        raise BakeInputError(f"World '{world.name}': cannot be put in the light group "
                             f"'{WORLD_LIGHTGROUP}' ({exc}); make it local or turn World "
                             "Shadows off") from None
    if view_layer.lightgroups.get(WORLD_LIGHTGROUP) is None:
        view_layer.lightgroups.add(name=WORLD_LIGHTGROUP)
    return WORLD_LIGHTGROUP


def density(desc, pos, normals, mask, k):
    """The world's density image (H, W) float32 in [0, 1] (k x k box-filtered; 0 on the
    background) and the engine's report, at the positions ``pos`` (H k, W k, 3) with their
    ``normals`` where ``mask``."""
    from ... import softshadow_addon as engine
    from ...softshadow_addon.models import world_sh
    from ...softshadow_addon.world_eval import evaluate_world

    full = np.zeros(mask.shape, dtype=np.float64)
    parsed = engine.parse_scene(desc)
    if mask.any():
        result = evaluate_world(parsed, pos[mask], normals[mask])
        full[mask] = result.density
        stats = dict(result.stats)
    else:
        stats = {"skipped": "no receiver"}
    # an SH sky whose projection rings below 0 is clamped there (docs/world.md): say so
    stats["clamped"] = world_sh.clamps(parsed.world)
    return np.clip(render.box_filter(full, k), 0.0, 1.0).astype(np.float32), stats


def label(light_names) -> str:
    """The world's name in the "Soft Shadows" group (``compositor.world_label``)."""
    return compositor.world_label(light_names)


def strength(scene) -> float:
    """``Scene.softshadow.world_strength`` (1 without the property), rounded as lights' are."""
    return round(float(getattr(getattr(scene, "softshadow", None), "world_strength", 1.0)), 6)


def entry(density_file, contribution_file, strength_value, stats) -> dict:
    """The frame's bake.json ``world`` entry: its files (``contribution`` only when the bake
    rendered it), strength, quantity, normals (always true) and the engine's ``skipped`` /
    ``evaluations`` / ``culled``, and ``clamped``: whether the SH sky's radiance went below 0
    somewhere and was clamped at 0 there."""
    out = {"shadow_density": density_file}
    if contribution_file is not None:
        out["contribution"] = contribution_file
    out.update(strength=strength_value, quantity=QUANTITY, normals=True,
               stats={key: _plain(stats.get(key)) for key in ("skipped", "evaluations",
                                                               "culled", "clamped")})
    return out


def _plain(value):
    """A report value as JSON (numpy integers as int)."""
    return int(value) if isinstance(value, np.integer) else value
