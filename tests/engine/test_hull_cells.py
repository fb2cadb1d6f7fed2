"""physical's segments and triangles: the light's cells (hull_cells.py), their antialiased
coverage (hull_cover.py) and the per-cell union of primitives sharing a penumbra."""

import numpy as np
import pytest

from softshadow_addon.accuracy import model_light
from softshadow_addon.evaluate import evaluate
from softshadow_addon.models import hull_cells, hull_cover, physical, reference
from softshadow_addon.scene import parse_scene

PHYS = physical.MODEL
LAMP = {"name": "Lamp", "type": "sphere", "position": [0.4, -0.6, 5.0], "radius": 0.8}
CROSSING = [{"type": "segment", "p": [-1.2, -0.3, 0.8], "q": [1.0, 0.4, 1.1],
             "radius_p": 0.225, "radius_q": 0.225},
            {"type": "segment", "p": [0.2, 0.9, 0.5], "q": [0.4, -0.9, 1.4],
             "radius_p": 0.225, "radius_q": 0.225}]
TRIANGLES = [{"type": "triangle", "vertices": [[-1.4, -0.6, 1.0], [0.6, -0.3, 1.3],
                                               [-0.5, 0.9, 0.8]], "radii": [0.08] * 3},
             {"type": "triangle", "vertices": [[0.5, 0.4, 0.6], [1.6, 0.2, 0.9],
                                               [1.2, 1.3, 1.2]], "radii": [0.08] * 3}]
MIXED = [CROSSING[0], {"type": "sphere", "center": [0.3, 0.1, 1.3], "radius": 0.35}]


def _scene(prims, light=LAMP):
    return parse_scene({"format": "softshadow-scene", "version": 2, "lights": [light],
                        "primitives": prims})


def _floor(n=41):
    gx, gy = np.meshgrid(np.linspace(-3, 3, n), np.linspace(-2.5, 3, n))
    return np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)


def test_box_fraction_is_the_parallelogram_cut_by_a_straight_edge():
    rng = np.random.default_rng(3)
    s, t = rng.uniform(-1, 1, (2, 200000))
    for p1, p2 in ((0.3, 0.1), (0.2, 0.2), (0.5, 1e-7)):
        proj = s * p1 + t * p2
        for off in (-0.6, -0.25, -0.05, 0.0, 0.1, 0.35):
            want = np.mean(proj <= off)
            got = hull_cover.box_fraction(np.array([off]), np.array([p1]), np.array([p2]))[0]
            assert abs(got - want) < 3e-3
    # exactly 0 and 1 outside the cell, and the hard step for a cell of no size
    f = hull_cover.box_fraction(np.array([-0.5, 0.5, 1e-12, -1e-12]), np.array([0.2, 0.2, 0, 0]),
                                np.array([0.1, 0.1, 0, 0]))
    assert list(f) == [0.0, 1.0, 1.0, 0.0]


@pytest.mark.parametrize("light", [LAMP, {"name": "Sun", "type": "sun",
                                          "direction": [0.2, 0.1, -1.0], "angle": 0.5}])
def test_cells_tile_the_light(light):
    ml = model_light(_scene(CROSSING, light).lights[0])
    x = _floor(5)
    cells = hull_cells.light_cells(ml, x)
    assert cells.weight.shape == (hull_cells.QUAD_POINTS, len(x))     # cells first
    assert np.allclose(cells.weight.sum(axis=0), 1.0)
    w = np.stack(cells.w, axis=-1)
    assert np.allclose(np.linalg.norm(w, axis=-1), 1.0)
    for half in (cells.a, cells.b):       # half-axes lie across the cell's direction
        assert np.max(np.abs(np.sum(np.stack(half, axis=-1) * w, axis=-1))) < 1e-12
    # with normals the weights still sum to 1 where some of the light is above the horizon
    up = hull_cells.light_cells(ml, x, np.tile([0.0, 0.0, 1.0], (len(x), 1)))
    assert np.allclose(up.weight.sum(axis=0), 1.0) and np.all(up.lit)


@pytest.mark.parametrize("prims,tol", [(CROSSING, 0.01), (TRIANGLES, 0.009), (MIXED, 0.01)],
                         ids=["crossing-capsules", "two-triangles", "capsule-and-ball"])
def test_shared_penumbrae_are_a_union_not_a_max(prims, tol):
    """Two primitives shadowing one point partly: a direction blocked by both counts once.
    Folding their densities by max (before) was 0.03 RMSE off on the capsules and the ball."""
    scene = _scene(prims)
    x = _floor(61)
    f = evaluate(scene, x, model="physical").reshape(-1)
    pen = np.flatnonzero((f > 0.02) & (f < 0.98))
    pick = np.random.default_rng(0).choice(pen, 80, replace=False)
    truth = reference.MODEL.joint_density(scene.primitives, model_light(scene.lights[0]),
                                          x[pick], samples=4096)
    err = f[pick] - truth
    assert np.sqrt(np.mean(err ** 2)) < tol
    naive = evaluate(scene, x[pick], model="physical", plan=False).reshape(-1)
    assert np.max(np.abs(naive - f[pick])) <= 1e-6


def test_normals_union_is_planned_equal_naive_and_in_range():
    scene = _scene(CROSSING + TRIANGLES[1:])
    x = _floor(41)
    n = np.tile([0.0, 0.3, 1.0], (len(x), 1))
    n /= np.linalg.norm(n, axis=1)[:, None]
    f = evaluate(scene, x, model="physical", normals=n)
    g = evaluate(scene, x, model="physical", normals=n, plan=False)
    assert np.all(np.isfinite(f)) and f.min() >= 0.0 and f.max() <= 1.0
    assert np.max(np.abs(f - g)) <= 1e-6


def test_a_primitive_given_twice_counts_once():
    one = evaluate(_scene(CROSSING[:1]), _floor(31), model="physical")
    two = evaluate(_scene([CROSSING[0], CROSSING[0]]), _floor(31), model="physical")
    assert np.max(np.abs(one - two)) <= 1e-12


def test_degenerate_hulls_stay_finite_and_close_to_their_balls():
    ml = model_light(_scene(CROSSING).lights[0])
    x = _floor(21)
    ball = _scene([{"type": "sphere", "center": [0.0, 0.0, 1.0], "radius": 0.4}]).primitives[0]
    point = _scene([{"type": "segment", "p": [0.0, 0.0, 1.0], "q": [0.0, 0.0, 1.0],
                     "radius_p": 0.4, "radius_q": 0.4}]).primitives[0]
    flat = _scene([{"type": "triangle", "vertices": [[-0.5, 0, 1], [0, 0, 1], [0.5, 0, 1]],
                    "radii": [0.2, 0.2, 0.2]}]).primitives[0]
    line = _scene([{"type": "segment", "p": [-0.5, 0, 1], "q": [0.5, 0, 1],
                    "radius_p": 0.2, "radius_q": 0.2}]).primitives[0]
    exact = PHYS.density(ball, ml, x)
    f_point = PHYS.density(point, ml, x)
    assert np.all(np.isfinite(f_point)) and np.max(np.abs(f_point - exact)) < 0.02
    f_flat, f_line = PHYS.density(flat, ml, x), PHYS.density(line, ml, x)
    assert np.all(np.isfinite(f_flat)) and np.max(np.abs(f_flat - f_line)) < 0.02
    # an occluder beyond the light casts nothing; a receiver inside reads its surface
    beyond = _scene([{"type": "segment", "p": [0.0, -0.6, 9.0], "q": [0.8, -0.6, 9.0],
                      "radius_p": 0.3, "radius_q": 0.3}]).primitives[0]
    assert np.all(PHYS.density(beyond, ml, x) == 0.0)
    inside = PHYS.density(line, ml, np.array([[0.0, 0.0, 1.0 - 0.1], [0.0, 0.0, 1.0 + 0.1]]))
    assert inside[0] == pytest.approx(1.0, abs=1e-9) and inside[1] < 1e-9
