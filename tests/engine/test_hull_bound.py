"""hull_bound.classify: the points it proves 0 or 1 get exactly the quadrature's value there.

hull_cover.hull_density skips the cells of the points ``classify`` proves wholly lit or wholly
in umbra; here every point of random segments and triangles, under sphere lights and suns,
with and without receiver normals, is also computed the long way (cells for every point), and
the two must agree: bit for bit where a point was classified, to rounding elsewhere.
"""

from __future__ import annotations

import numpy as np
import pytest

from softshadow_addon.lights import ModelLight, sphere_light
from softshadow_addon.models import hull_cells, hull_cover
from softshadow_addon.models.hull import point_phi
from softshadow_addon.models.hull_bound import classify


def _long_way(kind, c, r, light, x, normals=None):
    """hull_density with every point's cells computed (no classification)."""
    rel = c[:, None, :] - x[None]
    cells = hull_cells.light_cells(light, x, normals)
    f = hull_cover._fraction(cells, hull_cover.cover(kind, cells, rel, r))
    return np.where(point_phi(kind, rel[:, :, None, :], r)[:, 0] <= 0, 1.0, f)


def _case(rng):
    kind = str(rng.choice(["segment", "triangle"]))
    k = 2 if kind == "segment" else 3
    c = rng.normal(size=(k, 3)) * rng.uniform(0.2, 2.0) + [0.0, 0.0, rng.uniform(0.5, 4.0)]
    r = rng.uniform(0.02, 0.6, size=k)
    if rng.random() < 0.5:
        light = sphere_light(np.array([rng.normal(), rng.normal(), rng.uniform(3.0, 12.0)]),
                             rng.uniform(0.05, 2.0))
    else:
        d = np.array([0.5 * rng.normal(), 0.5 * rng.normal(), -1.0])
        light = ModelLight(kind="sun", direction=d / np.linalg.norm(d),
                           theta=rng.uniform(0.001, 0.45))
    g = np.linspace(-4.0, 4.0, 25)
    gx, gy = np.meshgrid(g, g)
    x = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    x += rng.normal(size=3) * [0.1, 0.1, 0.3]
    normals = None
    if rng.random() < 0.3:
        normals = rng.normal(size=(len(x), 3)) * 0.3 + [0.0, 0.0, 1.0]
        normals /= np.linalg.norm(normals, axis=1)[:, None]
    return kind, c, r, light, x, normals


@pytest.mark.parametrize("seed", range(4))
def test_classified_points_get_the_quadratures_value(seed):
    rng = np.random.default_rng(seed)
    counts = np.zeros(3, dtype=int)
    for _ in range(40):
        kind, c, r, light, x, normals = _case(rng)
        fast = hull_cover.hull_density(kind, c, r, light, x, normals)
        slow = _long_way(kind, c, r, light, x, normals)
        zero, one = classify(kind, c[:, None, :] - x[None], r, light, x, normals)
        assert not np.any(zero & one)
        assert np.all(slow[zero] == 0.0), (kind, light.kind)
        assert np.all(slow[one] == 1.0), (kind, light.kind)
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)
        counts += [zero.sum(), one.sum(), len(x)]
    assert counts[0] + counts[1] > 0.3 * counts[2]      # it does classify most lit points


def test_umbra_and_lit_of_the_bench_layout_are_classified():
    """A capsule and a rounded triangle 2 units over the floor under a sphere light 20 units
    up: the points well inside the shadow are proved 1, those well outside 0."""
    light = sphere_light(np.array([0.0, -4.0, 20.0]), 1.0)
    g = np.linspace(-3.0, 3.0, 61)
    gx, gy = np.meshgrid(g, g)
    x = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    for kind, c, r in (("segment", np.array([[-0.9, 0.0, 2.0], [0.9, 0.0, 2.0]]), [0.54] * 2),
                       ("triangle", np.array([[-0.9, -0.54, 2.0], [0.9, -0.54, 2.0],
                                              [0.0, 1.0, 2.0]]), [0.27] * 3)):
        r = np.asarray(r)
        slow = _long_way(kind, c, r, light, x)
        zero, one = classify(kind, c[:, None, :] - x[None], r, light, x)
        assert np.all(slow[zero] == 0.0) and np.all(slow[one] == 1.0)
        assert one.sum() > 0.6 * (slow == 1.0).sum(), kind
        assert zero.sum() > 0.8 * (slow == 0.0).sum(), kind


def _skipped_cells_equal_every_cell(want, seed, cover):
    """``cover`` (segment_cover or triangle_cover) of 25 random ``want`` hulls with its cell
    skips (cap cells) equals the coverage with every cell computed (``cap=False`` forces that)."""
    rng = np.random.default_rng(seed)
    done = 0
    while done < 25:
        kind, c, r, light, x, normals = _case(rng)
        if kind != want:
            continue
        done += 1
        cells = hull_cells.light_cells(light, x, normals)
        rel = c[:, None, :] - x[None]
        np.testing.assert_array_equal(cover(cells, rel, r),
                                      cover(cells._replace(cap=False), rel, r))


@pytest.mark.parametrize("seed", range(2))
def test_segment_cells_skipped_are_exactly_uncovered(seed):
    """segment_cover computes its balls only in the cells the capsule may touch (cap cells,
    depth weight 1), its end balls only where the closest ball leaves the cell less than wholly
    covered: the same coverage as every cell computed, bit for bit."""
    _skipped_cells_equal_every_cell("segment", 100 + seed, hull_cover.segment_cover)


@pytest.mark.parametrize("seed", range(2))
def test_triangle_cells_skipped_are_exactly_uncovered(seed):
    """triangle_cover likewise (cells its rays cross the triangle of centres or an edge's
    closest ball comes near): the same coverage as every cell computed."""
    _skipped_cells_equal_every_cell("triangle", 200 + seed, hull_cover.triangle_cover)


@pytest.mark.parametrize("shape", ["collinear", "two equal vertices", "one point"])
def test_degenerate_triangles_are_never_proved_in_umbra_by_their_cone(shape):
    """A triangle of no area spans a cone of no volume from x: no cap lies inside it. Before,
    the side of its third vertex (rounding noise about 0) could pick the inside of each edge at
    random, and a point 2.3 units clear of a collinear triangle (tests/engine/
    test_planner_parts.py's scene, x above it, the light above x) was proved 1."""
    c = {"collinear": [[-2.0, -2.0, 1.0], [0.0, -2.0, 1.5], [2.0, -2.0, 2.0]],
         "two equal vertices": [[-2.0, -2.0, 1.0], [-2.0, -2.0, 1.0], [2.0, -2.0, 2.0]],
         "one point": [[0.0, -2.0, 1.5]] * 3}[shape]
    c, r = np.array(c), np.array([0.3, 0.3, 0.5])
    light = sphere_light(np.array([0.5, -1.0, 9.0]), 0.8)
    rng = np.random.default_rng(5)
    x = np.concatenate([[[2.080315574701773, 0.8182097028207833, 2.3280645904550874]],
                        rng.uniform([-6, -6, -0.5], [6, 6, 4], (2000, 3))])
    slow = _long_way("triangle", c, r, light, x)
    zero, one = classify("triangle", c[:, None, :] - x[None], r, light, x)
    assert np.all(slow[one] == 1.0) and np.all(slow[zero] == 0.0)
    assert not one[0] and hull_cover.hull_density("triangle", c, r, light, x[:1])[0] == 0.0


def _as_primitive(kind, c, r):
    from softshadow_addon import parse_scene

    key = "vertices" if kind == "triangle" else None
    prim = ({"type": "triangle", key: c.tolist(), "radii": r.tolist()} if key else
            {"type": "segment", "p": c[0].tolist(), "q": c[1].tolist(),
             "radius_p": float(r[0]), "radius_q": float(r[1])})
    return parse_scene({"format": "softshadow-scene", "version": 1, "primitives": [prim],
                        "lights": [{"type": "sphere", "position": [0, 0, 9], "radius": 1}]}
                       ).primitives[0]


@pytest.mark.parametrize("seed", range(3))
def test_physical_point_bounds_are_the_densitys_own_zeros_and_ones(seed):
    """``physical``'s Model.point_bounds (which the planner asks before evaluating) proves a
    point 0 or 1 only where ``density`` gives exactly that: also for points inside the hull
    (their density is the surface's), receivers facing away from the light (1 becomes 0) and
    rows without a normal; and ``density(bounded=True)`` on the points it leaves undecided is
    the density, bit for bit."""
    from softshadow_addon.models import MODELS

    model = MODELS["physical"]
    rng = np.random.default_rng(300 + seed)
    proved = 0
    for _ in range(30):
        kind, c, r, light, x, normals = _case(rng)
        prim = _as_primitive(kind, c, r)
        u = rng.normal(size=(len(c), 10, 3))              # inside each ball, every side
        u *= (0.9 * r[:, None, None] / np.linalg.norm(u, axis=-1, keepdims=True))
        x = np.concatenate([x, (c[:, None, :] + u).reshape(-1, 3)])
        if normals is not None:
            normals = np.concatenate([normals, np.tile([0.0, 0.0, 1.0], (10 * len(c), 1))])
            normals[::7] *= -1.0                         # facing away from the light
            normals[::11] = 0.0                          # no usable normal
        f = model.density(prim, light, x, normals=normals)
        zero, one = model.point_bounds(prim, light, x, normals=normals)
        assert not np.any(zero & one)
        assert np.all(f[zero] == 0.0) and np.all(f[one] == 1.0), (kind, light.kind)
        rest = ~(zero | one)
        got = model.density(prim, light, x[rest], bounded=True,
                            normals=None if normals is None else normals[rest])
        np.testing.assert_array_equal(got, f[rest])
        proved += int(zero.sum() + one.sum())
    assert proved > 0


def test_point_bounds_leave_spheres_and_falloff_undecided():
    from softshadow_addon import parse_scene
    from softshadow_addon.models import MODELS

    model = MODELS["physical"]
    light = sphere_light(np.array([0.0, 0.0, 10.0]), 1.0)
    x = np.stack([np.linspace(-3, 3, 50), np.zeros(50), np.zeros(50)], axis=1)
    ball = parse_scene({"format": "softshadow-scene", "version": 1,
                        "lights": [{"type": "sphere", "position": [0, 0, 9], "radius": 1}],
                        "primitives": [{"type": "sphere", "center": [0, 0, 2], "radius": 1}]}
                       ).primitives[0]
    capsule = _as_primitive("segment", np.array([[-1.0, 0, 2], [1.0, 0, 2]]), np.array([.5, .5]))
    for prim, falloff in ((ball, False), (capsule, True)):
        zero, one = model.point_bounds(prim, light, x, falloff=falloff)
        assert not zero.any() and not one.any()
    zero, one = model.point_bounds(capsule, light, x)
    assert one.any() and zero.any()
