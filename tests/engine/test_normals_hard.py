"""Hard cases with receiver normals (issue 11 item 5), on every model that takes normals:
normals of zero length, NaN or facing away from the light; a light half below the receiver's
horizon; a normal perpendicular to the light direction; an area light seen edge-on; a receiver
behind an area light. Results are always finite and in [0, 1], with no numpy warnings."""

import numpy as np
import pytest

from softshadow_addon import evaluate, parse_scene
from softshadow_addon.models import MODELS

pytestmark = pytest.mark.filterwarnings("error")

TAKE = sorted(name for name, m in MODELS.items() if m.takes_normals)
SAMPLES = 64
PRIMS = {
    "sphere": {"type": "sphere", "center": [1.0, 0.2, 1.0], "radius": 0.6},
    "segment": {"type": "segment", "p": [0.0, -1.0, 1.0], "q": [1.5, 1.0, 1.3],
                "radius_p": 0.25, "radius_q": 0.15},
    "triangle": {"type": "triangle", "vertices": [[0, -1, 1.0], [1.5, 0, 1.2], [0.3, 1, 1.1]],
                 "radii": [0.1, 0.2, 0.1]},
}
LIGHTS = {
    "sphere": {"type": "sphere", "position": [5.0, 0.0, 1.5], "radius": 1.5},
    "sun": {"type": "sun", "direction": [-1.0, 0.0, -0.25], "angle": 0.6},
    "area": {"type": "area", "position": [5.0, 0.0, 1.5], "direction": [-1.0, 0.0, -0.2],
             "shape": "RECTANGLE", "size": 2.0, "size_y": 0.5, "tangent": [0.2, 1.0, 0.3]},
    "disk": {"type": "area", "position": [5.0, 0.0, 1.5], "direction": [-1.0, 0.0, -0.2],
             "shape": "DISK", "size": 1.6},
}


def _scene(light, prim):
    return parse_scene({"format": "softshadow-scene", "version": 2,
                        "lights": [{"name": "L", **LIGHTS[light]}], "primitives": [PRIMS[prim]]})


def _floor(n=40):
    x = np.zeros((n, 3))
    x[:, 0] = np.linspace(-2.0, 1.8, n)
    x[:, 1] = np.linspace(-0.6, 0.6, n)
    return x


def _run(model, scene, x, normals):
    with np.errstate(all="raise", under="ignore"):
        f = evaluate(scene, x, model=model, samples=SAMPLES, normals=normals)[0]
    assert np.all(np.isfinite(f)) and f.min() >= 0.0 and f.max() <= 1.0
    return f


@pytest.mark.parametrize("model", TAKE)
@pytest.mark.parametrize("prim", sorted(PRIMS))
@pytest.mark.parametrize("light", sorted(LIGHTS))
def test_unusable_normals_give_the_solid_angle_fraction(model, prim, light):
    scene, x = _scene(light, prim), _floor()
    plain = _run(model, scene, x, None)
    for bad in ([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [np.inf, 0.0, 0.0], [0.0, -np.inf, 1.0]):
        np.testing.assert_array_equal(_run(model, scene, x, np.broadcast_to(bad, x.shape)), plain)


@pytest.mark.parametrize("model", TAKE)
@pytest.mark.parametrize("prim", sorted(PRIMS))
@pytest.mark.parametrize("light", sorted(LIGHTS))
def test_normals_facing_away_from_the_light_give_0(model, prim, light):
    scene, x = _scene(light, prim), _floor()
    away = np.broadcast_to([-1.0, 0.0, -1.0], x.shape)        # the whole light below
    np.testing.assert_array_equal(_run(model, scene, x, away), 0.0)


@pytest.mark.parametrize("model", TAKE)
@pytest.mark.parametrize("prim", sorted(PRIMS))
@pytest.mark.parametrize("light", sorted(LIGHTS))
def test_light_half_below_and_normal_perpendicular_to_it(model, prim, light):
    """Up normals see these grazing lights half below the horizon; normals perpendicular to
    the way to the light see half of it: finite, in [0, 1], and continuous in the normal.
    The receivers hover at the casters' height behind them, in their shadows."""
    scene, x = _scene(light, prim), _floor()
    x[:, 0] = np.linspace(-3.0, -0.3, len(x))
    x[:, 2] = 1.1
    up = _run(model, scene, x, np.broadcast_to([0.0, 0.0, 1.0], x.shape))
    side = _run(model, scene, x, np.broadcast_to([0.0, 1.0, 0.0], x.shape))
    tilt = _run(model, scene, x, np.broadcast_to([0.0, 1.0, 1e-9], x.shape))
    assert np.abs(side - tilt).max() < (0.02 if model == "reference" else 1e-6)
    assert up.max() > 0.0 or side.max() > 0.0           # the casters do shadow


def test_physical_half_below_matches_the_converged_reference():
    scene, x = _scene("sphere", "sphere"), _floor(12)
    up = np.broadcast_to([0.0, 0.0, 1.0], x.shape)
    a = evaluate(scene, x, model="physical", normals=up)[0]
    b = evaluate(scene, x, model="reference", samples=1 << 16, normals=up)[0]
    assert np.abs(a - b).max() < 0.01


@pytest.mark.parametrize("model", TAKE)
@pytest.mark.parametrize("prim", sorted(PRIMS))
@pytest.mark.parametrize("shape", ["area", "disk"])
def test_area_light_seen_edge_on(model, prim, shape):
    """Receivers in the emitter's plane and just in front of it: in the plane nothing is lit
    (0); just in front, finite and in [0, 1]."""
    scene = _scene(shape, prim)
    light = scene.lights[0]
    d = light.direction
    side = np.cross(d, light.tangent)
    x = light.position + np.linspace(1.5, 6.0, 20)[:, None] * side
    normals = np.broadcast_to(-side, x.shape)
    np.testing.assert_array_equal(_run(model, scene, x, normals), 0.0)
    _run(model, scene, x + 1e-9 * d, normals)
    _run(model, scene, x + 1e-3 * d, normals)


@pytest.mark.parametrize("model", TAKE)
@pytest.mark.parametrize("prim", sorted(PRIMS))
@pytest.mark.parametrize("shape", ["area", "disk"])
def test_receiver_behind_an_area_light_gets_0(model, prim, shape):
    scene = _scene(shape, prim)
    light = scene.lights[0]
    x = light.position - np.linspace(0.1, 3.0, 10)[:, None] * light.direction
    normals = np.broadcast_to(light.direction, x.shape)        # facing the emitter's back
    np.testing.assert_array_equal(_run(model, scene, x, normals), 0.0)


def test_rectangle_is_exact_against_the_converged_reference():
    """A ball under the rotated 4:1 rectangle, with normals: physical (the spherical polygon,
    exact) against reference sampling the true emitter with 2^16 cosine-weighted samples."""
    scene = _scene("area", "sphere")
    x = _floor(24)
    x[:, 2] = 0.4
    normals = np.broadcast_to([0.3, 0.0, 1.0], x.shape) / np.hypot(0.3, 1.0)
    a = evaluate(scene, x, model="physical", normals=normals)[0]
    b = evaluate(scene, x, model="reference", samples=1 << 16, normals=normals)[0]
    assert ((a > 0.01) & (a < 0.99)).sum() >= 3          # the penumbra is sampled
    assert np.abs(a - b).max() < 5e-3


def test_rectangle_turned_by_its_tangent_is_the_rectangle_with_sides_swapped():
    base = dict(LIGHTS["area"])
    d = np.array(base["direction"]) / np.linalg.norm(base["direction"])
    t = np.array(parse_scene({"format": "softshadow-scene", "version": 2,
                              "lights": [base], "primitives": []}).lights[0].tangent)
    turned = {**base, "tangent": list(np.cross(d, t))}
    swapped = {**base, "size": base["size_y"], "size_y": base["size"]}
    x = _floor()
    normals = np.broadcast_to([0.2, 0.1, 1.0], x.shape)
    out = []
    for light in (turned, swapped, base):
        scene = parse_scene({"format": "softshadow-scene", "version": 2, "lights": [light],
                             "primitives": [PRIMS["sphere"]]})
        out.append(evaluate(scene, x, model="physical", normals=normals)[0])
    np.testing.assert_allclose(out[0], out[1], atol=1e-12)
    assert np.abs(out[0] - out[2]).max() > 0.05
