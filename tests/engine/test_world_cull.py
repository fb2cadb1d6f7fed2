"""The planner's world skip and cull (issue 15): the 1/512 bound holds, a distant crowd is free."""

import numpy as np

from softshadow_addon import parse_scene, planner
from softshadow_addon.models import world as model
from softshadow_addon.models import world_sh
from softshadow_addon.types import Primitive
from softshadow_addon.world_eval import evaluate_world

UNIFORM = {"version": 1, "type": "uniform", "color": [1.0, 0.5, 0.25]}
SH = {"version": 1, "type": "sh", "order": 3, "strength": 1.0,
      "coefficients": [[1.0, 1.0, 1.0], [0.2, 0.2, 0.2], [0.7, 0.7, 0.7], [0.1, 0.1, 0.1],
                       [0.1, 0.1, 0.1], [0.0, 0.0, 0.0], [0.3, 0.3, 0.3], [0.1, 0.1, 0.1],
                       [0.2, 0.2, 0.2]]}


def scene(prims, world=UNIFORM):
    return parse_scene({"format": "softshadow-scene", "version": 2, "lights": [],
                        "primitives": prims, "world": world})


def test_the_bound_holds_for_every_normal():
    """f <= kappa (R / d)^2 for a ball of radius R at distance d, kappa = pi L_max / E0 (1 for a
    uniform world), over random normals and distances: the bound world_keep culls by."""
    rng = np.random.default_rng(3)
    x = np.zeros((4000, 3))
    n = rng.normal(size=(4000, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    for block in (UNIFORM, SH):
        world = scene([], block).world
        e0 = world_sh.irradiance(world, n)
        kappa = np.pi * world_sh.radiance_bound(world) / e0
        for d in (1.05, 2.0, 10.0):
            c = rng.normal(size=3)
            c *= d / np.linalg.norm(c)
            prim = Primitive("sphere", c[None, :], np.array([1.0]), np.array([2.0]))
            f = model.density(world, prim, x, n, e0)
            assert np.all(f <= kappa / d ** 2 * (1 + 1e-9))


def test_world_keep_is_conservative_at_every_point_of_a_tile():
    rng = np.random.default_rng(4)
    world = scene([], UNIFORM).world
    t = np.zeros((1, 3))
    rho = np.array([0.5])
    centers = rng.normal(size=(200, 3)) * 20
    radii = rng.uniform(0.1, 1.0, 200)
    keep = planner.world_keep(centers, radii, t, rho, np.ones(1))[0]
    pts = rng.normal(size=(300, 3))
    pts = 0.5 * pts / np.linalg.norm(pts, axis=1)[:, None] * rng.uniform(0, 1, (300, 1))
    n = rng.normal(size=(300, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    assert 0 < keep.sum() < len(keep)
    for j in np.flatnonzero(~keep):
        prim = Primitive("sphere", centers[j][None, :], radii[j:j + 1], 2 * radii[j:j + 1])
        assert model.density(world, prim, pts, n).max() < planner.WORLD_CULL


def test_a_distant_crowd_costs_nothing():
    g = np.linspace(-2, 2, 9)
    x = np.stack(list(np.meshgrid(g, g)) + [np.zeros((9, 9))], axis=-1)
    n = np.broadcast_to([0.0, 0.0, 1.0], x.shape)
    crowd = [{"type": "sphere", "center": [40.0 + (i % 30), -15.0 + (i // 30), 1.0],
              "radius": 0.5} for i in range(900)]
    near = {"type": "sphere", "center": [0.0, 0.0, 1.0], "radius": 0.5}
    for block in (UNIFORM, SH):
        r = evaluate_world(scene(crowd, block), x, n)
        assert r.stats["evaluations"] == 0 and np.all(r.density == 0.0)
        both = evaluate_world(scene([near] + crowd, block), x, n)
        alone = evaluate_world(scene([near], block), x, n, plan=False)
        assert both.stats["evaluations"] == 81
        assert np.array_equal(both.density, alone.density)
        naive = evaluate_world(scene(crowd, block), x, n, plan=False).density
        assert 0 < naive.max() < 900 / 512


def test_skip_reasons_need_no_evaluation():
    x = np.zeros((4, 3))
    n = np.tile([0.0, 0.0, 1.0], (4, 1))
    assert evaluate_world(scene([], UNIFORM), x, n).stats["skipped"] == "no caster"
    prim = {"type": "sphere", "center": [0.0, 0.0, 1.0], "radius": 0.5}
    assert evaluate_world(scene([prim], UNIFORM), x, np.zeros((4, 3))).stats["skipped"] == \
        "no receiver"
