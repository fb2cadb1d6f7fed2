"""The world's cheaper sphere path (issue 15's cost target): ``world.fold_spheres`` and the
planned chunks give the densities of the per-pair ``uniform_spheres`` within rounding."""

import numpy as np
import pytest

from softshadow_addon import parse_scene
from softshadow_addon.models import world as model
from softshadow_addon.world_eval import evaluate_world


def columns(a):
    return tuple(np.ascontiguousarray(a[:, k]) for k in range(3))


@pytest.mark.parametrize("combine", model.COMBINES)
def test_fold_spheres_equals_the_per_pair_fold(combine):
    """Spheres far above every receiver (the closed form only), others the horizon cuts, one a
    receiver is inside and one below some horizons, together: the fold of uniform_spheres."""
    rng = np.random.default_rng(11)
    x = rng.uniform(-2, 2, (700, 3)) * [1, 1, 0.1]
    n = rng.normal(size=(700, 3)) * [0.3, 0.3, 1.0] + [0, 0, 2.0]
    n /= np.linalg.norm(n, axis=1)[:, None]
    high = np.column_stack([rng.uniform(-3, 3, (30, 2)), rng.uniform(3, 6, 30)])
    low = np.column_stack([rng.uniform(-2, 2, (8, 2)), rng.uniform(-0.5, 0.6, 8)])
    centers = np.vstack([high, low, x[:1]])                   # the last holds receiver 0
    radii = np.concatenate([rng.uniform(0.2, 0.8, 30), rng.uniform(0.1, 0.7, 8), [0.3]])
    for sel in (np.arange(30), np.arange(30, 39), np.arange(39)):
        want = model.REDUCE[combine](model.uniform_spheres(centers[sel], radii[sel], x, n))
        got = model.fold_spheres(centers[sel], radii[sel], columns(x), columns(n), combine)
        assert np.all((got >= 0) & (got <= 1))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    empty = model.fold_spheres(centers[:0], radii[:0], columns(x), columns(n), combine)
    assert np.array_equal(empty, np.zeros(len(x)))


def test_planned_chunks_match_naive_where_nothing_is_culled():
    """A 96 x 64 image of a floor under 40 near spheres (nothing below 1/512, so nothing culled)
    and a segment: planned (chunks, fold_spheres, masks) equals naive within 1e-12."""
    g = np.linspace(-1.5, 1.5, 96), np.linspace(-1, 1, 64)
    gx, gy = np.meshgrid(*g)
    x = np.stack([gx, gy, np.zeros_like(gx)], axis=-1)
    n = np.broadcast_to([0.0, 0.0, 1.0], x.shape).copy()
    n[::5, ::3] = [0.6, 0.0, 0.8]
    rng = np.random.default_rng(12)
    balls = np.column_stack([rng.uniform(-1.5, 1.5, 40), rng.uniform(-1, 1, 40),
                             rng.uniform(0.2, 1.2, 40), rng.uniform(0.3, 0.6, 40)])
    prims = [{"type": "sphere", "center": b[:3].tolist(), "radius": float(b[3])}
             for b in balls]
    prims.append({"type": "segment", "p": [0, 0, 0.5], "q": [1, 0.3, 0.8], "radius_p": 0.2,
                  "radius_q": 0.1})
    scene = parse_scene({"format": "softshadow-scene", "version": 2, "lights": [],
                         "primitives": prims,
                         "world": {"version": 1, "type": "uniform", "color": [1, 1, 1]}})
    for combine in model.COMBINES:
        planned = evaluate_world(scene, x, n, combine=combine)
        naive = evaluate_world(scene, x, n, combine=combine, plan=False)
        assert planned.stats["culled"] == 0
        np.testing.assert_allclose(planned.density, naive.density, rtol=0, atol=1e-12)
