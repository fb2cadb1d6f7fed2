"""planner_parts: the smaller balls that cover segments and triangles hold them, the tile test
with them keeps every tile a ray from which meets the primitive and the light, and planned still
equals naive on scenes of segments and triangles, degenerate ones included."""

import numpy as np
import pytest

from softshadow_addon import evaluate_detailed, parse_scene
from softshadow_addon.bench import floor_points, visible_scene
from softshadow_addon.models import MODELS
from softshadow_addon.models.hull import point_phi
from softshadow_addon.planner import LightBound, light_bound, may_shadow, primitive_balls
from softshadow_addon.planner_parts import parts_meet, primitive_parts, scene_parts
from softshadow_addon.tiling import make_tiling
from softshadow_addon.types import Primitive
from tests.engine.scenes_random import rays_from_tile


def _prim(kind, pts, radii, falloff=None):
    pts = np.asarray(pts, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    return Primitive(kind, pts, radii, 2.0 * radii if falloff is None else np.asarray(falloff))


def _degenerate(rng):
    """Segments and triangles of every degenerate shape, with random radii and offsets."""
    o = rng.uniform(-50, 50, 3)
    e = rng.normal(size=3)
    r2, r3 = rng.uniform(0.01, 1.0, 2), rng.uniform(0.01, 1.0, 3)
    return [
        _prim("segment", [o, o], r2),                                       # zero length
        _prim("segment", [o, o + 1e-9 * e], r2),                           # nearly zero
        _prim("segment", [o, o + 5.0 * e], [1e-4, 2.0]),                   # a steep cone
        _prim("triangle", [o, o + e, o + 2.5 * e], r3),                   # collinear
        _prim("triangle", [o, o, o + e], r3),                              # two vertices equal
        _prim("triangle", [o, o, o], r3),                                  # one point
        _prim("triangle", [o, o + 3 * e, o + 3 * e + 1e-7 * rng.normal(size=3)], r3),  # sliver
    ]


def _random(rng):
    kind = str(rng.choice(["segment", "triangle"]))
    k = 2 if kind == "segment" else 3
    return _prim(kind, rng.normal(size=(k, 3)) * rng.uniform(0.1, 5) + rng.uniform(-20, 20, 3),
                 rng.uniform(0.001, 1.5, k), rng.uniform(1.0, 3.0, k) * rng.uniform(0.001, 1.5, k))


def _hull_samples(prim, rng, n, falloff):
    """Points of the primitive's hull (with its falloff radii where asked): interpolated balls'
    interiors and surfaces (module doc of planner_parts), as (n, 3)."""
    pts = np.asarray(prim.points)
    radii = np.maximum(prim.radii, prim.falloff_radii) if falloff else prim.radii
    lam = rng.dirichlet(np.ones(len(pts)) * 0.5, size=n)
    lam[: len(pts)] = np.eye(len(pts))                                  # the vertices
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    depth = np.where(rng.random(n) < 0.5, 1.0, rng.random(n) ** (1 / 3))  # half on the surface
    return lam @ pts + ((lam @ radii) * depth)[:, None] * d


@pytest.mark.parametrize("seed", range(20))
def test_parts_hold_the_primitive(seed):
    """Every point of a segment's or triangle's hull lies in one of its parts (with the falloff
    radii when falloff=True); spheres have none."""
    rng = np.random.default_rng(seed)
    prims = _degenerate(rng) + [_random(rng) for _ in range(6)]
    for prim in prims:
        for falloff in (False, True):
            centers, radii = primitive_parts(prim, falloff)
            assert len(radii) > 0 and np.all(np.isfinite(radii)) and np.all(radii > 0)
            y = _hull_samples(prim, rng, 3000, falloff)
            d = np.linalg.norm(y[:, None, :] - centers[None], axis=2)
            assert np.all(np.any(d <= radii[None], axis=1)), (prim.type, falloff)
    ball = _prim("sphere", [[0.0, 0.0, 0.0]], [1.0])
    assert len(primitive_parts(ball, False)[1]) == 0


def test_parts_are_smaller_than_the_ball():
    """The bench's capsule (length 1.8, radius 0.54): its one ball has radius 1.44, its parts
    less than 0.8 each."""
    seg = _prim("segment", [[-0.9, 0, 2], [0.9, 0, 2]], [0.54, 0.54])
    _c, big = primitive_balls([seg], np.array([False]))
    _c, parts = primitive_parts(seg, False)
    assert big[0] == pytest.approx(1.44) and np.all(parts < 0.8)


def _ray_hits(prim, x, y, falloff, steps=48):
    """(n,) does the segment x[i] -> y[i] meet the primitive's hull? (sampled along the
    segment: every hit reported is a true hit, a grazing one may be missed)"""
    radii = np.maximum(prim.radii, prim.falloff_radii) if falloff else prim.radii
    s = np.linspace(0.0, 1.0, steps)
    z = x[:, None, :] + s[None, :, None] * (y - x)[:, None, :]              # (n, S, 3)
    rel = np.asarray(prim.points)[:, None, None, :] - z[None]
    return np.any(point_phi(prim.type, rel, radii) <= 0.0, axis=1)


def _bound(rng, seed):
    if seed % 4 == 0:
        w = rng.normal(size=3)
        w /= np.linalg.norm(w)
        angle = float(rng.choice([0.0, rng.uniform(0, 0.5)]))
        return LightBound("sun", np.zeros(3), 0.0, w, angle, angle == 0.0)
    radius = float(rng.choice([0.0, rng.uniform(0, 2)]))
    return LightBound("ball", rng.normal(size=3) * 4, radius, np.zeros(3), 0.0, radius == 0.0)


@pytest.mark.parametrize("seed", range(10))
def test_parts_keep_every_tile_a_shadowing_ray_leaves(seed):
    """Tiles (t, rho), points in them, rays to points of the light (a sun: directions within its
    half-angle): wherever a ray meets the primitive, the tile is kept by the primitive's ball
    and by its parts (point light, sun, receivers inside the primitive included)."""
    rng = np.random.default_rng(seed)
    bound = _bound(rng, seed)
    prims = [_random(rng) for _ in range(4)] + _degenerate(rng)[:: 2 + seed % 2]
    for prim in prims:                  # near the light and the tiles, so that rays meet them
        shift = rng.normal(size=3) * 2.0 - np.asarray(prim.points).mean(axis=0)
        prim.points[:] = prim.points + shift
    falloff = rng.random(len(prims)) < 0.5
    parts = scene_parts(prims, falloff)
    centers, radii = primitive_balls(prims, falloff)
    tiles = rng.normal(size=(24, 3)) * 4
    rho = rng.uniform(0, 1.0, 24) * (seed % 3 > 0)
    keep = may_shadow(centers, radii, tiles, rho, bound)
    n = 600
    dropped = 0
    for i in range(len(tiles)):
        x, y = rays_from_tile(rng, tiles[i], rho[i], bound, n, far=60.0)
        for j, prim in enumerate(prims):
            part_keep = parts_meet(parts, np.array([j]), tiles[i:i + 1], rho[i:i + 1], bound)[0]
            dropped += bool(keep[i, j] and not part_keep)
            if _ray_hits(prim, x, y, bool(falloff[j])).any():
                assert keep[i, j] and part_keep, (i, j, prim.type)
    assert dropped > 0          # the parts do drop tiles the ball keeps


def test_spheres_are_never_refined():
    """parts_meet says True for every primitive without parts (spheres)."""
    prims = [_prim("sphere", [[0.0, 0.0, 0.0]], [1.0]), _prim("sphere", [[5.0, 0, 0]], [0.1])]
    parts = scene_parts(prims, np.array([False, True]))
    bound = LightBound("ball", np.array([0.0, 0.0, 10.0]), 0.5, np.zeros(3), 0.0, False)
    got = parts_meet(parts, np.array([0, 1, 1]), np.array([[50.0, 0, 0]] * 3), np.zeros(3),
                     bound)
    assert got.all()


def test_parts_drop_tiles_of_the_bench_segments():
    """On the bench's 100 segments, the parts drop some of the tiles their balls keep (issue
    13), and none where the ball drops one (they only refine it)."""
    scene = parse_scene(visible_scene("segment", 100))
    falloff = np.zeros(100, dtype=bool)
    centers, radii = primitive_balls(scene.primitives, falloff)
    pts = floor_points(120, 68)
    tiling = make_tiling(pts.reshape(-1, 3), None, pts.shape[:2])
    bound = light_bound(scene.lights[0])
    keep = may_shadow(centers, radii, tiling.centers, tiling.radii, bound)
    rows, cols = np.nonzero(keep)
    parts = parts_meet(scene_parts(scene.primitives, falloff), cols, tiling.centers[rows],
                       tiling.radii[rows], bound)
    assert 0 < (~parts).sum() < len(parts)


def _hull_scene(seed, light):
    """Segments and triangles (degenerate ones among them) over the floor, some in blend
    groups (falloff radii for the models that use them), under ``light``."""
    rng = np.random.default_rng(seed)
    c = [float(v) for v in rng.uniform(-2, 2, 2)] + [float(rng.uniform(1.0, 3.0))]
    e = [float(v) for v in rng.normal(size=3)]
    far = [c[0] + 2 * e[0], c[1] + 2 * e[1], c[2] + 0.3 * e[2]]
    prims = [
        {"type": "segment", "p": c, "q": c, "radius_p": 0.4, "radius_q": 0.6},        # length 0
        {"type": "segment", "p": [-3, 1, 1.5], "q": [3, 1.5, 2.0], "radius_p": 0.3,
         "radius_q": 0.5, "group": "g_sum"},
        {"type": "triangle", "vertices": [c, [c[0] + e[0], c[1] + e[1], c[2]], far],
         "radii": [0.3, 0.2, 0.4], "group": "g_smooth"},
        {"type": "triangle", "vertices": [[-2, -2, 1], [0, -2, 1.5], [2, -2, 2]],       # collinear
         "radii": [0.3, 0.3, 0.5]},
        {"type": "triangle", "vertices": [[1, 2, 2], [3, 2, 2], [2, 4, 2.5]],
         "radii": [0.2, 0.4, 0.3], "falloff_radius": 0.9, "group": "g_sum"},
        {"type": "sphere", "center": [-3, -3, 1.5], "radius": 0.5},
    ]
    return parse_scene({"format": "softshadow-scene", "version": 1, "lights": [light],
                        "primitives": prims, "combine": "max",
                        "groups": {"g_sum": {"blend": "sum"}, "g_smooth": {"blend": "smooth"}}})


LIGHTS = [
    {"name": "Key", "type": "sphere", "position": [0.5, -1.0, 9.0], "radius": 0.8},
    {"name": "Point", "type": "sphere", "position": [-1.0, 0.5, 8.0], "radius": 0.0},
    {"name": "Sun", "type": "sun", "direction": [0.3, -0.2, -1.0], "angle": 0.2},
    {"name": "HardSun", "type": "sun", "direction": [-0.2, 0.1, -1.0], "angle": 0.0},
    {"name": "Spot", "type": "spot", "position": [0, 0, 7], "radius": 0.4,
     "direction": [0, 0, -1], "spot_size": 2.0},
    {"name": "Panel", "type": "area", "position": [0, 0, 8], "direction": [0, 0.2, -1],
     "shape": "RECTANGLE", "size": 1.5, "size_y": 0.5},
]


def _receivers(scene, seed):
    """The floor, and points scattered in the scene's box with some on and inside the
    primitives (their centres, a vertex ball's surface)."""
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(np.linspace(-6, 6, 40), np.linspace(-6, 6, 30))
    floor = np.stack([gx, gy, np.zeros_like(gx)], axis=-1)
    inner = [np.asarray(p.points) for p in scene.primitives]
    on = [np.asarray(p.points)[0] + np.array([p.radii[0], 0, 0]) for p in scene.primitives]
    pts = np.concatenate([rng.uniform([-6, -6, -0.5], [6, 6, 4], (300, 3)), *inner,
                          np.array(on)])
    return floor, pts


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("light", LIGHTS, ids=[lt["name"] for lt in LIGHTS])
def test_plan_equals_naive_on_hull_scenes(model, light):
    """Planned (ball, parts, points) equals naive on segments and triangles of degenerate
    shapes, in falloff groups, with receivers on and inside them, under every kind of light."""
    samples = 4 if MODELS[model].joint else 16
    for seed in range(2):
        scene = _hull_scene(seed, light)
        for points in _receivers(scene, seed):
            a = evaluate_detailed(scene, points, model=model, samples=samples, chunk=300)
            b = evaluate_detailed(scene, points, model=model, samples=samples, plan=False,
                                  chunk=300)
            np.testing.assert_allclose(a.densities, b.densities, rtol=0, atol=1e-6)
            assert a.stats["evaluations"] <= b.stats["evaluations"]
