"""The bake's shadowless render lights the receivers as if the casters were gone (Cycles).

The bake turns off the casters' own shadows and composites the baked ones instead. Cycles'
shadow-ray switch alone is not enough: its multiple importance sampling also gathers a light
through BSDF-sampled rays, which a caster still stops, so part of the caster's shadow stayed in
the "shadowless" light (3.6 % of the light in the penumbra under a 27-degree sphere light) and
the composite was darkened twice there. Real bpy, 48x36, 16 samples."""

import importlib.util
from pathlib import Path

import bmesh
import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)


def _big_light_scene():
    """A mesh ball (a caster with a surface) with a sphere primitive standing in for its shadow,
    under a sphere light of radius 2.1 at 4.4 m (27 degrees half-angle)."""
    scene = sb.base_scene(48, 36)
    mesh = bpy.data.meshes.new("Ball")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=24, v_segments=12, radius=0.45)
    bm.to_mesh(mesh)
    bm.free()
    ball = bpy.data.objects.new("Ball", mesh)
    ball.location = (0.0, 0.0, 0.9)
    scene.collection.objects.link(ball)
    stand_in = sb.add_sphere_primitive(scene, "BallShadow", (0.0, 0.0, 0.9), 0.45)
    stand_in.softshadow.shadow_of = ball
    lamp = sb.add_point_light(scene, "Lamp", (0.7, 0.0, 4.4), radius=2.1, energy=1000.0)
    if hasattr(lamp.data, "use_soft_falloff"):
        lamp.data.use_soft_falloff = False
    scene.cycles.samples = 16
    return scene, ball, lamp


@pytest.fixture
def mods(addon):
    from softshadow.operators import bake, export, render
    from softshadow.operators.bake import passes

    return bake, export, render, passes


def test_shadowless_light_is_the_light_without_the_casters(mods, scene, tmp_path):
    bake, export, render, passes = mods
    scene, ball, lamp = _big_light_scene()
    options = bake.resolve_options(scene, engine="CYCLES", model="physical", frames=(1, 1),
                                   aa=1)
    view_layer = scene.view_layers[0]

    def light_pass(folder, casters):
        with bake.scene_state(scene):
            _main, contrib, files, _k = passes.render_frame(
                scene, options, [lamp], tmp_path / folder, view_layer, casters)
            light = render.read_exr(contrib[0])[..., :3].astype(np.float64)
            depth = render.read_exr(files["depth"])[..., 0].astype(np.float64)
        return light, depth

    before = bake.state_signature(scene)
    mis = lamp.data.cycles.use_multiple_importance_sampling
    shadowless, depth_a = light_pass("a", export.shadow_casters_to_hide(scene))
    assert bake.state_signature(scene) == before
    assert lamp.data.cycles.use_multiple_importance_sampling == mis
    ball.hide_render = True
    gone, depth_b = light_pass("b", [])
    floor = (np.abs(depth_a - depth_b) < 1e-4) & (depth_b < 1e3)  # not the ball, not the sky
    floor[1:] &= floor[:-1]
    floor[:-1] &= floor[1:]
    floor[:, 1:] &= floor[:, :-1]
    floor[:, :-1] &= floor[:, 1:]                      # and their neighbours (pixel filter)
    a, b = shadowless[floor], gone[floor]
    assert floor.sum() > 1000 and b.min() > 0
    assert np.abs(a / b - 1.0).max() < 1e-4
