"""Planner: conservative culling (plan == naive), and its decisions on small hand-made cases."""

import numpy as np
import pytest

from softshadow_addon import evaluate_detailed, parse_scene
from softshadow_addon.models import MODELS
from softshadow_addon.planner import LightBound, may_shadow, point_keep
from softshadow_addon.tiling import image_order, morton_order
from tests.engine.scenes_random import (
    floor_image,
    random_normals,
    random_scene,
    rays_from_tile,
    scattered_points,
)

ANALYTIC = sorted(name for name, m in MODELS.items() if not m.joint)
JOINT = sorted(name for name, m in MODELS.items() if m.joint)


def _samples(model):
    return 4 if MODELS[model].joint else 16


@pytest.mark.parametrize("model", ANALYTIC + JOINT)
@pytest.mark.parametrize("seed", range(12))
def test_plan_equals_naive_on_random_scenes(model, seed):
    scene = parse_scene(random_scene(seed))
    for points in (floor_image(seed=seed), scattered_points(seed=seed)):
        a = evaluate_detailed(scene, points, model=model, samples=_samples(model), chunk=300)
        b = evaluate_detailed(scene, points, model=model, samples=_samples(model), plan=False,
                              chunk=300)
        np.testing.assert_allclose(a.densities, b.densities, rtol=0, atol=1e-6)
        assert a.stats["evaluations"] <= b.stats["evaluations"]
        assert np.isfinite(a.densities).all()


@pytest.mark.parametrize("model", ANALYTIC + JOINT)
@pytest.mark.parametrize("seed", range(8))
def test_plan_equals_naive_with_normals(model, seed):
    """With receiver normals (some unusable, some facing away) planned still equals naive, and
    chunks of any size pick the same rows of normals as of points."""
    scene = parse_scene(random_scene(seed))
    for points in (floor_image(seed=seed), scattered_points(seed=seed)):
        normals = random_normals(points.shape, seed)
        a = evaluate_detailed(scene, points, model=model, samples=_samples(model), chunk=300,
                              normals=normals)
        b = evaluate_detailed(scene, points, model=model, samples=_samples(model), plan=False,
                              chunk=300, normals=normals)
        c = evaluate_detailed(scene, points, model=model, samples=_samples(model), chunk=77,
                              normals=normals)
        np.testing.assert_allclose(a.densities, b.densities, rtol=0, atol=1e-6)
        np.testing.assert_allclose(a.densities, c.densities, rtol=0, atol=1e-12)
        assert np.isfinite(a.densities).all()
        assert a.densities.min() >= 0.0 and a.densities.max() <= 1.0


def _scene(lights, prims, **extra):
    return parse_scene({"format": "softshadow-scene", "version": 1, "lights": lights,
                        "primitives": prims, **extra})


KEY = {"name": "Key", "type": "sphere", "position": [0, 0, 10], "radius": 0.5}
BALL = {"type": "sphere", "center": [0, 0, 3], "radius": 1.0}
FAR = {"type": "sphere", "center": [60, 0, 3], "radius": 1.0}  # its shadow misses the floor
MODEL = ANALYTIC[0]


def _per_light(result, name):
    return next(r for r in result.stats["per_light"] if r["light"] == name)


def test_out_of_view_primitive_is_culled():
    res = evaluate_detailed(_scene([KEY], [BALL, FAR]), floor_image(), model=MODEL)
    rep = _per_light(res, "Key")
    assert rep["primitives_culled"] == 1
    assert 0 < res.stats["evaluations"] < res.stats["evaluations_naive"] / 2
    assert res.densities.max() > 0.99


def test_light_with_no_caster_is_skipped():
    res = evaluate_detailed(_scene([KEY], []), floor_image(), model=MODEL)
    assert res.stats["lights_skipped"] == [{"light": "Key", "reason": "no caster"}]
    res = evaluate_detailed(_scene([KEY], [FAR]), floor_image(), model=MODEL)
    assert res.stats["lights_skipped"] == [{"light": "Key", "reason": "no caster"}]
    assert res.stats["evaluations"] == 0 and not res.densities.any()


def test_zero_energy_light_is_skipped_and_dark():
    res = evaluate_detailed(_scene([{**KEY, "energy": 0}], [BALL]), floor_image(), model=MODEL)
    assert res.stats["lights_skipped"] == [{"light": "Key", "reason": "zero energy"}]
    assert res.stats["evaluations"] == 0 and not res.densities.any()


def test_spot_facing_away_has_no_receiver():
    spot = {"name": "Up", "type": "spot", "position": [0, 0, 10], "radius": 0.2,
            "direction": [0, 0, 1], "spot_size": 0.5}
    res = evaluate_detailed(_scene([spot, KEY], [BALL]), floor_image(), model=MODEL)
    assert res.stats["lights_skipped"] == [{"light": "Up", "reason": "no receiver"}]
    assert not res.densities[0].any() and res.densities[1].any()


def test_hard_lights_take_the_hard_path():
    lights = [{"name": "Point", "type": "sphere", "position": [0, 0, 10], "radius": 0.0},
              {"name": "HardSun", "type": "sun", "direction": [0, 0, -1], "angle": 0.0}, KEY]
    res = evaluate_detailed(_scene(lights, [BALL]), floor_image(), model=MODEL)
    assert res.stats["hard_lights"] == ["Point", "HardSun"]
    soft, hard = _per_light(res, "Key"), _per_light(res, "Point")
    assert hard["hard"] and not soft["hard"]
    assert hard["evaluations"] < soft["evaluations"]  # the point light's cone is the tightest


def test_early_exit_once_a_point_is_umbra():
    inner = {"type": "sphere", "center": [0, 0, 2], "radius": 0.5}
    res = evaluate_detailed(_scene([KEY], [BALL, inner]), floor_image(), model=MODEL)
    rep = _per_light(res, "Key")
    assert rep["early_exits"] > 0
    naive = evaluate_detailed(_scene([KEY], [BALL, inner]), floor_image(), model=MODEL,
                              plan=False)
    np.testing.assert_allclose(res.densities, naive.densities, atol=1e-6)


def test_stats_counts():
    res = evaluate_detailed(_scene([KEY], [BALL, FAR]), floor_image(nan_rows=2), model=MODEL)
    st = res.stats
    assert st["points"] == 24 * 32 and st["non_finite_points"] == res.non_finite == 2
    assert st["evaluations_naive"] == (24 * 32 - 2) * 2
    assert st["planned"] and st["model"] == MODEL


# ---- the geometric test itself ------------------------------------------------------------------

def _segment_hits_ball(x, y, c, radius):
    """(n,) do the segments x[i] -> y[i] meet the ball (c, radius)?"""
    d = y - x
    u = np.clip(np.einsum("ij,ij->i", c - x, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300),
                0, 1)
    return np.linalg.norm(x + u[:, None] * d - c, axis=1) <= radius


@pytest.mark.parametrize("seed", range(40))
def test_support_never_drops_a_shadowing_ray(seed):
    """Sample tiles, points in them and segments to the light: every hit must be kept."""
    rng = np.random.default_rng(seed)
    if seed % 4 == 0:
        w = rng.normal(size=3)
        w /= np.linalg.norm(w)
        bound = LightBound("sun", np.zeros(3), 0.0, w, float(rng.uniform(0, 0.5)), seed % 8 == 0)
    else:
        bound = LightBound("ball", rng.normal(size=3) * 3, float(rng.choice([0, 1]) *
                           rng.uniform(0, 2)), np.zeros(3), 0.0, False)
    tiles = rng.normal(size=(30, 3)) * 4
    rho = rng.uniform(0, 1.5, 30) * (seed % 2)
    centers = rng.normal(size=(6, 3)) * 3
    radii = rng.uniform(0.1, 1.5, 6)
    keep = may_shadow(centers, radii, tiles, rho, bound)
    n = 4000
    for i in range(len(tiles)):
        x, y = rays_from_tile(rng, tiles[i], rho[i], bound, n, far=100.0)
        for j in range(len(centers)):
            if _segment_hits_ball(x, y, centers[j], radii[j]).any():
                assert keep[i, j], (i, j)
            # the same for single points
            hits = _segment_hits_ball(x, y, centers[j], radii[j])
            if hits.any():
                assert point_keep(x[hits], centers[j], radii[j], bound).all()
    assert not keep.all()  # the test does cull


def test_hard_light_cone_is_tight():
    """r = 0: a point just outside the exact shadow cone of the ball is dropped."""
    bound = LightBound("ball", np.array([0.0, 0.0, 10.0]), 0.0, np.zeros(3), 0.0, True)
    center, radius = np.array([0.0, 0.0, 5.0]), 1.0
    edge = 10.0 * np.tan(np.arcsin(radius / 5.0))  # shadow radius on z = 0
    pts = np.array([[edge * 0.999, 0, 0], [edge * 1.001, 0, 0]])
    assert point_keep(pts, center, radius, bound).tolist() == [True, False]


def test_image_order_covers_every_finite_pixel_once():
    finite = np.ones(37 * 45, dtype=bool)
    finite[[5, 100, 101, 900]] = False
    order, starts = image_order(finite, (37, 45))
    assert sorted(order.tolist()) == np.flatnonzero(finite).tolist()
    assert starts[0] == 0 and starts[-1] == len(order) and np.all(np.diff(starts) > 0)
    assert np.max(np.diff(starts)) <= 256


def test_morton_order_is_a_permutation_of_finite_rows():
    pts = scattered_points(500)
    finite = np.isfinite(pts).all(axis=1)
    order, codes = morton_order(pts, finite)
    assert sorted(order.tolist()) == np.flatnonzero(finite).tolist()
    assert np.all(np.diff(codes.astype(np.float64)) >= 0)


def test_point_list_tiles_are_compact():
    """A flattened image in (N, 3) form gets tiles about as small as the image's own blocks."""
    from softshadow_addon.bench import floor_points
    from softshadow_addon.tiling import make_tiling

    pts = floor_points(240, 135)
    flat = pts.reshape(-1, 3)
    finite = np.ones(len(flat), dtype=bool)
    as_list = make_tiling(flat, finite)
    as_image = make_tiling(flat, finite, (135, 240))
    assert sorted(as_list.order.tolist()) == list(range(len(flat)))
    assert np.max(np.diff(as_list.starts)) <= 256
    assert np.median(as_list.radii) <= 2 * np.median(as_image.radii)
    assert np.max(as_list.radii) <= 2 * np.max(as_image.radii)


def _translated(obj, offset):
    """The scene description moved by ``offset`` (positions only; directions unchanged)."""
    out = {**obj, "lights": [], "primitives": []}
    for light in obj["lights"]:
        light = dict(light)
        if "position" in light:
            light["position"] = [a + b for a, b in zip(light["position"], offset, strict=True)]
        out["lights"].append(light)
    for prim in obj["primitives"]:
        prim = dict(prim)
        for key in ("center", "p", "q"):
            if key in prim:
                prim[key] = [a + b for a, b in zip(prim[key], offset, strict=True)]
        if "vertices" in prim:
            prim["vertices"] = [[a + b for a, b in zip(v, offset, strict=True)]
                                for v in prim["vertices"]]
        out["primitives"].append(prim)
    return out


@pytest.mark.parametrize("seed", range(4))
def test_plan_equals_naive_far_from_the_origin_and_for_float32(seed):
    offset = np.array([1e5, -1e5, 1e5])
    scene = parse_scene(_translated(random_scene(seed), offset))
    points = (floor_image(seed=seed) + offset).astype(np.float32)
    a = evaluate_detailed(scene, points, model=MODEL)
    b = evaluate_detailed(scene, points, model=MODEL, plan=False)
    np.testing.assert_allclose(a.densities, b.densities, rtol=0, atol=1e-6)


# ---- umbra tiles, the image fast path and the algebraic point test ----------------------------

UMBRA_MODELS = [name for name, m in MODELS.items() if not m.joint]


@pytest.mark.parametrize("model", UMBRA_MODELS)
@pytest.mark.parametrize("seed", range(6))
def test_umbra_balls_are_umbra_at_every_point(model, seed):
    """Model.umbra may only say True where the density is exactly 1 all over the ball."""
    from softshadow_addon.lights import model_light, sun_light
    from softshadow_addon.types import Light, Primitive

    rng = np.random.default_rng(seed)
    m = MODELS[model]
    lights = [model_light(Light("L", "sphere", position=np.array([0, 0, 12.0]),
                                radius=float(rng.uniform(0.0, 1.5)))),
              sun_light(rng.normal([0, 0, -1], 0.2), float(rng.uniform(0.0, 0.3)))]
    hits = 0
    for ml in lights:
        for _ in range(20):
            c = rng.uniform([-1, -1, 2], [1, 1, 6])
            r = float(rng.uniform(0.3, 1.5))
            prim = Primitive("sphere", c[None], np.array([r]), np.array([2 * r]))
            t = np.column_stack([rng.uniform(-3, 3, 300), rng.uniform(-3, 3, 300),
                                 rng.uniform(-0.5, 0.5, 300)])
            rho = rng.uniform(0.0, 0.6, 300)
            for falloff in (False, True):
                sure = m.umbra(prim, ml, t, rho, falloff=falloff)
                if sure is None or not sure.any():
                    continue
                hits += int(sure.sum())
                # points spread over each sure ball, its centre and its rim included
                d = rng.normal(size=(len(t), 8, 3))
                d /= np.linalg.norm(d, axis=2, keepdims=True)
                scale = np.concatenate([np.zeros((len(t), 1)), np.ones((len(t), 3)),
                                        rng.uniform(0, 1, (len(t), 4))], axis=1)
                x = (t[:, None, :] + d * (scale * rho[:, None])[..., None])[sure].reshape(-1, 3)
                f = m.density(prim, ml, x, falloff=falloff)
                assert np.all(f == 1.0), (model, falloff, f.min())
    assert hits > 0


@pytest.mark.parametrize("model", ["physical", "paper", "smooth", "exact_tangent"])
@pytest.mark.parametrize("light", [
    {"name": "Key", "type": "sphere", "position": [0.0, -4.0, 20.0], "radius": 1.0},
    {"name": "Sun", "type": "sun", "direction": [0.2, 0.3, -1.0], "angle": 0.1},
    {"name": "Pt", "type": "sphere", "position": [1.0, -2.0, 15.0], "radius": 0.0}])
def test_plan_equals_naive_on_an_umbra_rich_image(model, light):
    """The benchmark's layout (most shadow is umbra, filled per tile) on a NaN-free image, the
    image path that tiles without gathering the points."""
    from softshadow_addon.bench import floor_points, visible_scene

    obj = visible_scene("sphere", 10)
    obj["lights"] = [light]
    scene = parse_scene(obj)
    points = floor_points(400, 225)
    a = evaluate_detailed(scene, points, model=model, chunk=4096)
    b = evaluate_detailed(scene, points, model=model, plan=False)
    np.testing.assert_allclose(a.densities, b.densities, rtol=0, atol=1e-6)
    assert (a.densities == 1).mean() > 0.05


@pytest.mark.parametrize("model", ["physical", "paper"])
def test_umbra_tiles_are_filled_not_evaluated(model):
    """The same model without its umbra test evaluates more points and gives the same rows."""
    from softshadow_addon.bench import floor_points, visible_scene
    from softshadow_addon.models import Model

    scene = parse_scene(visible_scene("sphere", 10))
    points = floor_points(960, 540)
    m = MODELS[model]
    blind = Model(model, m.density, blend_falloff=m.blend_falloff)
    a = evaluate_detailed(scene, points, model=model)
    c = evaluate_detailed(scene, points, model=blind)
    np.testing.assert_array_equal(a.densities, c.densities)
    assert a.stats["evaluations"] < 0.9 * c.stats["evaluations"]


def test_image_tiling_is_the_gathered_tiling():
    from softshadow_addon.tiling import image_tiling, make_tiling

    rng = np.random.default_rng(5)
    for shape in [(37, 45), (16, 16), (5, 7), (32, 17), (135, 240)]:
        pts = rng.normal(size=(shape[0] * shape[1], 3))
        fast = image_tiling(pts, shape)
        slow = make_tiling(pts, np.ones(len(pts), dtype=bool), shape)
        np.testing.assert_array_equal(fast.starts, slow.starts)
        np.testing.assert_array_equal(fast.centers, slow.centers)
        np.testing.assert_array_equal(fast.radii, slow.radii)
        np.testing.assert_array_equal(fast.points_of(0, fast.count), slow.order)
        k = fast.count // 2
        np.testing.assert_array_equal(fast.points_of(k, fast.count), slow.points_of(k, slow.count))


@pytest.mark.parametrize("seed", range(6))
def test_point_test_keeps_what_the_ball_test_keeps(seed):
    """point_keep (algebraic) keeps every point that support(rho = 0) (angles) keeps."""
    from softshadow_addon.planner import light_bound, support
    from softshadow_addon.types import Light

    rng = np.random.default_rng(seed)
    for kind in ("sphere", "sun"):
        for radius in (0.0, float(rng.uniform(0.01, 2.0))):
            if kind == "sun":
                d = rng.normal(size=3)
                light = Light("S", "sun", direction=d / np.linalg.norm(d), angle=radius)
            else:
                light = Light("L", "sphere", position=rng.normal(size=3) * 5, radius=radius)
            bound = light_bound(light)
            x = rng.normal(size=(5000, 3)) * 4
            c, r = rng.normal(size=3) * 3, float(rng.uniform(0.05, 2.0))
            old = support(c, r, x, 0.0, bound)
            assert not np.any(old & ~point_keep(x, c, r, bound))


def test_profile_reports_every_stage_and_changes_nothing():
    from softshadow_addon.stages import STAGES

    scene = _scene([KEY], [BALL, FAR])
    plain = evaluate_detailed(scene, floor_image(nan_rows=0), model=MODEL)
    timed = evaluate_detailed(scene, floor_image(nan_rows=0), model=MODEL, profile=True)
    assert "stage_seconds" not in plain.stats
    assert list(timed.stats["stage_seconds"]) == list(STAGES)
    assert all(v >= 0 for v in timed.stats["stage_seconds"].values())
    np.testing.assert_array_equal(plain.densities, timed.densities)


def test_sub_tiles_are_four_by_four_pixel_blocks_of_a_whole_tile():
    """sub_offsets cuts a whole image tile (row-major 16 x 16 pixels) into 16 blocks of 4 x 4
    pixels, every pixel once; a point list's tiles into runs of 16 consecutive points."""
    from softshadow_addon.tiling import image_tiling, make_tiling, sub_offsets

    shape = (48, 64)
    tiling = image_tiling(np.zeros((shape[0] * shape[1], 3)), shape)
    off = sub_offsets(tiling)
    assert off.shape == (16, 16)
    np.testing.assert_array_equal(np.sort(off.ravel()), np.arange(256))
    pix = tiling.points_of(0, 1)[off]                      # (16 sub-tiles, 16 pixels)
    rows, cols = np.divmod(pix, shape[1])
    assert np.all(np.ptp(rows, axis=1) == 3) and np.all(np.ptp(cols, axis=1) == 3)
    listed = make_tiling(np.random.default_rng(0).normal(size=(1000, 3)), None)
    np.testing.assert_array_equal(sub_offsets(listed), np.arange(256).reshape(16, 16))


@pytest.mark.parametrize("model", ["physical", "paper"])
def test_umbra_sub_tiles_are_filled_not_evaluated(model, monkeypatch):
    """The umbra test on 4 x 4 sub-tiles: the same rows as without it, and fewer evaluations
    (the points of tiles an umbra's edge crosses); image and point-list input alike."""
    from softshadow_addon import planned
    from softshadow_addon.bench import floor_points, visible_scene

    scene = parse_scene(visible_scene("sphere", 10))
    points = floor_points(480, 270)
    for pts, share in ((points, 0.8), (points.reshape(-1, 3), 0.95)):   # 4 x 4 blocks, runs
        a = evaluate_detailed(scene, pts, model=model)
        with monkeypatch.context() as m:
            m.setattr(planned, "_umbra_sub_tiles", lambda *args, **kw: None)
            c = evaluate_detailed(scene, pts, model=model)
        np.testing.assert_array_equal(a.densities, c.densities)
        assert a.stats["evaluations"] < share * c.stats["evaluations"]


@pytest.mark.parametrize("kind", ["segment", "triangle"])
@pytest.mark.parametrize("normals", [False, True])
def test_point_bounds_skip_points_and_change_nothing(kind, normals):
    """The per-point test of every primitive before any is evaluated (``Model.point_bounds``):
    the same rows as without it, and far fewer evaluations (a point in the umbra of a primitive
    later in file order is no longer evaluated for those before it; a primitive is not
    evaluated where it gives exactly 0)."""
    import copy

    from softshadow_addon.bench import floor_points, visible_scene

    scene = parse_scene(visible_scene(kind, 30))
    points = floor_points(240, 135)
    extra = {"normals": np.broadcast_to([0.0, 0.0, 1.0], points.shape)} if normals else {}
    blind = copy.copy(MODELS["physical"])
    blind._point_bounds_fn = None
    a = evaluate_detailed(scene, points, model="physical", **extra)
    c = evaluate_detailed(scene, points, model=blind, **extra)
    np.testing.assert_array_equal(a.densities, c.densities)
    assert a.stats["evaluations"] < 0.6 * c.stats["evaluations"]
    naive = evaluate_detailed(scene, points, model="physical", plan=False, **extra)
    np.testing.assert_allclose(a.densities, naive.densities, rtol=0, atol=1e-6)
