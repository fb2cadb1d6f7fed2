"""The area light's hot path on coordinate columns (models/area_columns.py) against the general
code it stands in for: ``cap_area`` (the clip of the emitter's polygon by one cap, summed over
the circle's crossings without sorting) equals ``irradiance.polygon_area`` (which sorts the
circle's pieces and tests each), ``sphere_fraction`` equals ``polygon_fraction`` on the same
rows, and ``lights.above_horizon`` (centre above: decided at once) equals its formula."""

import numpy as np
import pytest

from softshadow_addon import lights
from softshadow_addon.models import area
from softshadow_addon.models import area_columns as cols
from softshadow_addon.models.irradiance import cap, polygon_area, polygon_arrays
from softshadow_addon.scene import parse_scene


def _panel(shape="RECTANGLE", size=(3.2, 0.8), tangent=(1.0, 1.0, 0.0)):
    """The bench's tilted, rotated area light (or another shape) as the models see it."""
    light = {"name": "Panel", "type": "area", "position": [0.0, -4.0, 20.0],
             "direction": [0.0, 0.25, -1.0], "shape": shape, "size": size[0],
             "size_y": size[1], "tangent": list(tangent)}
    return lights.model_light(parse_scene({"format": "softshadow-scene", "version": 2,
                                           "lights": [light], "primitives": []}).lights[0])


def _receivers(count, seed):
    """Receivers on and around the floor below the panel, with unit normals near +z."""
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(-12, 12, count), rng.uniform(-14, 8, count),
                         rng.uniform(-0.5, 3.0, count)])
    n = rng.normal(size=(count, 3)) * 0.3 + [0.0, 0.0, 1.0]
    return x, n / np.linalg.norm(n, axis=1, keepdims=True)


def _caps_seen(light, x, rng, spread=0.25, sizes=(0.02, 1.5)):
    """For each receiver a cap whose axis is near the emitter's centre, of radius in
    ``sizes``: (unit axes (N, 3), sin a (N,), 1 - cos a (N,))."""
    c = np.asarray(light.center) - x
    c = c / np.linalg.norm(c, axis=1, keepdims=True) + rng.normal(size=x.shape) * spread
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    a = rng.uniform(*sizes, len(x))
    return c, np.sin(a), 1.0 - np.cos(a)


@pytest.mark.parametrize("shape", ["RECTANGLE", "ELLIPSE"])
@pytest.mark.parametrize("spread, sizes", [(0.25, (0.02, 1.5)), (0.05, (0.01, 0.2)),
                                           (0.02, (0.001, 0.05)), (0.5, (1.0, 0.5 * np.pi))])
def test_cap_area_equals_the_sorted_clip(shape, spread, sizes):
    """Caps crossing the polygon, holding it, inside it and apart from it; hemispheres too."""
    light = _panel(shape, (3.2, 0.8) if shape == "RECTANGLE" else (2.0, 1.2))
    rng = np.random.default_rng(7)
    x, n = _receivers(4000, 3)
    axis, sin_a, omc_a = _caps_seen(light, x, rng, spread, sizes)
    verts = area.polygon(light, x)
    want = polygon_area(n, polygon_arrays(verts), [cap(axis, sin_a, omc_a)])
    poly = cols.polygon(area.corners(light), cols.columns(x))
    got = cols.cap_area(cols.columns(n), poly, cols.columns(axis), sin_a, omc_a)
    # both boundary sums cancel digits for caps of a few milliradians: either is within 5e-12
    # of the sorted clip run in long double there (the polygon's own area is about 6e-3)
    assert np.max(np.abs(got - want)) < 1e-11
    # and the polygon itself is the engine's usual one
    axes, _u, ev, lengths = polygon_arrays(verts)
    every = np.arange(len(x))
    for mine, usual in ((poly.verts, verts), (poly.axes, axes), (poly.frames(), ev),
                        (poly.lengths, lengths), (poly.take(every[::2]).lengths, lengths[::2])):
        assert np.max(np.abs(cols.rows(mine, slice(None)) - usual)) < 1e-15


def test_cap_area_where_the_circle_runs_through_a_corner_or_touches_an_edge():
    """The degenerate rows (a corner on the circle, an edge's circle tangent to it, the cap's
    axis on an edge's pole) give what the sorted clip gives (AMBIGUOUS_TURN, unpaired
    crossings: handed to polygon_area)."""
    light = _panel()
    x, n = _receivers(600, 11)
    verts = area.polygon(light, x)
    axes = polygon_arrays(verts)[0]
    rng = np.random.default_rng(5)
    k = rng.integers(0, 4, len(x))
    rows = np.arange(len(x))
    axis = verts.mean(axis=1) + rng.normal(size=x.shape) * 0.02
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    omc = 1.0 - np.sum(axis * verts[rows, k], axis=1)      # corner k on the circle
    third = len(x) // 3
    tangent = 1.0 - np.sqrt(np.clip(1.0 - np.sum(axis * axes[rows, k], axis=1) ** 2, 0, 1))
    omc[third:2 * third] = tangent[third:2 * third]       # edge k's circle tangent
    axis[2 * third:] = axes[2 * third:, 0]                 # the axis on edge 0's pole
    omc[2 * third:] = 0.3
    omc = np.clip(omc, 1e-6, 1.0)
    sin_a = np.sqrt(omc * (2.0 - omc))
    want = polygon_area(n, polygon_arrays(verts), [cap(axis, sin_a, omc)])
    got = cols.cap_area(cols.columns(n), cols.polygon(area.corners(light), cols.columns(x)),
                        cols.columns(axis), sin_a, omc)
    assert np.all(np.isfinite(got))
    corner, tangent, pole = slice(0, third), slice(third, 2 * third), slice(2 * third, None)
    # (through a corner, each is within 1e-12 of the sorted clip run in long double)
    assert np.max(np.abs(got[corner] - want[corner])) < 3e-12
    assert np.max(np.abs(got[pole] - want[pole])) < 1e-12
    # a tangent circle is ill-conditioned (the edge's part inside moves as the square root of
    # a rounding): both are within 2e-8 of the sorted clip run in long double there
    assert np.max(np.abs(got[tangent] - want[tangent])) < 5e-8


@pytest.mark.parametrize("shape", ["RECTANGLE", "DISK"])
def test_sphere_fraction_equals_polygon_fraction(shape):
    """Balls' caps over the emitter with receivers whose horizon holds every corner and ones
    it cuts (the general path): the same fractions as polygon_fraction on every partial row."""
    light = _panel(shape, (3.2, 0.8) if shape == "RECTANGLE" else (2.0, 2.0))
    rng = np.random.default_rng(2)
    x, n = _receivers(3000, 8)
    n[::3] = np.array([0.0, 0.9, 0.2]) / np.hypot(0.9, 0.2)   # the horizon cuts the panel
    axis, kb, omc_b = _caps_seen(light, x, rng, 0.05, (0.02, 0.3))
    f_bound = np.full(len(x), 0.5)
    f_bound[:50], f_bound[50:100] = 0.0, 1.0                  # kept as they are
    got = area.sphere_fraction(light, x, n, axis, kb, omc_b, f_bound)
    # what sphere_fraction does on (N, M, 3) arrays: a cap outside one edge's half-space
    # misses (0), one holding every corner covers (1), the rest polygon_fraction
    verts = area.polygon(light, x)
    edge_axes = polygon_arrays(verts)[0]
    misses = np.any(np.einsum("nmk,nk->nm", edge_axes, axis) <= -kb[:, None], axis=1)
    covers = np.all(np.einsum("nmk,nk->nm", verts, axis) >= 1.0 - omc_b[:, None], axis=1)
    want = np.where(misses, 0.0, np.where(covers, 1.0, area.polygon_fraction(
        light, x, n, [cap(axis, kb, omc_b)])))
    assert np.all(got[:50] == 0.0) and np.all(got[50:100] == 1.0)
    # rounding of the clipped area (about 1e-14) over the emitter's (about 6e-3)
    assert np.max(np.abs(got[100:] - want[100:])) < 1e-10
    partial = (want[100:] > 0.0) & (want[100:] < 1.0)
    assert np.count_nonzero(partial) > 300 and np.count_nonzero(~partial) > 100
    cut = ~np.all(np.einsum("nmk,nk->nm", verts, n) > 0.0, axis=1)
    assert np.count_nonzero(cut[100:] & partial) > 10     # the general path was taken too


@pytest.mark.parametrize("make", [lambda: _panel(), lambda: _panel("ELLIPSE", (2.0, 0.7)),
                                  lambda: lights.sphere_light([0.0, 0.0, 1.0], 0.5)])
def test_above_horizon_decides_centres_above_at_once(make):
    """Centre above, centre below with a corner above, wholly below, zero normals: the
    formula of the docstring, row by row."""
    light = make()
    rng = np.random.default_rng(4)
    x = rng.uniform(-3, 3, (5000, 3)) + np.asarray(light.center)
    n = rng.normal(size=(5000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n[:100] = 0.0
    c = np.asarray(light.center)
    height = np.sum(n * (c - x), axis=1)
    if light.emitter_axes is not None:
        s = np.asarray(light.emitter_half_sizes) * (n @ np.asarray(light.emitter_axes).T)
        reach = (np.abs(s).sum(axis=1) if light.emitter == "rectangle"
                 else np.hypot(s[:, 0], s[:, 1]))
    else:
        reach = light.radius
    want = np.all(n == 0.0, axis=1) | (height + reach > 0.0)
    got = lights.above_horizon(light, x, n)
    assert got.dtype == bool and np.array_equal(got, want)
    assert 0 < np.count_nonzero(~want) and np.count_nonzero((height <= 0) & want) > 0
