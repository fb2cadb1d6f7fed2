"""Hard cases for EVERY model in MODELS (issue 2): finite values in [0, 1], no numpy warnings.

Models registered later (physical, reference) are tested automatically: every test is
parametrised over ``MODELS``. Configurations come from hypothesis (a seed plus the case's
parameters) and a numpy generator for the receiver points. Sampling models (``reference``) get
a noise allowance in the continuity test only.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softshadow_addon.lights import sphere_light, sun_light
from softshadow_addon.models import MODELS, common
from softshadow_addon.types import Primitive

pytestmark = pytest.mark.filterwarnings("error")

NAMES = sorted(MODELS)
KINDS = ("sphere", "segment", "triangle")
SAMPLES = 64
FAST = settings(max_examples=12, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(0, 2**32 - 1)


def sampled(model) -> bool:
    return bool(getattr(model, "sampled", model.joint or model.name == "reference"))


def run(name, pr, light, x, samples=SAMPLES, **kw):
    """Density with warnings as errors; checks shape, finiteness and range.

    Division by zero, overflow and invalid operations raise; underflow (to a correct 0 or
    subnormal) is left at numpy's default, ignored.
    """
    x = np.asarray(x)
    with np.errstate(all="raise", under="ignore"):
        f = MODELS[name].density(pr, light, x, samples=samples, **kw)
    assert f.shape == (len(x),)
    assert np.all(np.isfinite(f)), f"{name}: non-finite values"
    assert np.all((f >= 0) & (f <= 1)), f"{name}: values outside [0, 1]: {f.min()} {f.max()}"
    return f


# ---- configurations ---------------------------------------------------------------------------

def make_prim(kind, pts, radii, falloff=None):
    pts = np.asarray(pts, float).reshape(-1, 3)
    radii = np.broadcast_to(np.asarray(radii, float), (len(pts),)).copy()
    fall = 2 * radii if falloff is None else np.asarray(falloff, float)
    return Primitive(kind, pts, radii, fall, name=kind)


def random_prim(rng, kind, scale=1.0, origin=(0, 0, 0), rmin=0.1, rmax=0.6, acute=False):
    """A primitive near origin, size ~ scale; radii in scale * [rmin, rmax].

    acute: a triangle with all angles < 90 degrees (vertices on a circle, arcs < 180 degrees).
    """
    k = {"sphere": 1, "segment": 2, "triangle": 3}[kind]
    spread = 0.0 if kind == "sphere" else 1.0
    pts = np.asarray(origin, float) + scale * spread * rng.uniform(-1, 1, (k, 3)) * [1, 1, 0.3]
    if acute and kind == "triangle":
        phi = rng.uniform(0, 2 * np.pi) + np.cumsum([0, *rng.uniform(1.6, 2.6, 2)])
        ring = np.column_stack([np.cos(phi), np.sin(phi), rng.uniform(-0.2, 0.2, 3)])
        pts = np.asarray(origin, float) + scale * ring
    return make_prim(kind, pts, scale * rng.uniform(rmin, rmax, k))


def random_light(rng, kind, scale=1.0, origin=(0, 0, 0), rs=None):
    """A sphere light 3..8 scale above origin, or a sun shining roughly down."""
    if kind == "sun":
        d = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), -1.0])
        return sun_light(d, rng.uniform(0.0, 0.6) if rs is None else rs)
    c = np.asarray(origin, float) + scale * np.array(
        [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(3, 8)])
    return sphere_light(c, scale * (rng.uniform(0.05, 1.5) if rs is None else rs))


def toward(light, c):
    """Unit direction of the light's travel at c."""
    if light.kind == "sun":
        return light.direction
    v = c - light.center
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.array([0, 0, -1.0])


def receivers(rng, pr, light, n, scale=1.0):
    """Points behind the primitive (through its penumbra), around it and inside it."""
    c = pr.points.mean(axis=0)
    u = toward(light, c)
    behind = (c + np.outer(rng.uniform(0.0, 6.0, n), u) * scale
              + rng.normal(0, 1.2, (n, 3)) * scale)
    around = c + rng.uniform(-4, 4, (n, 3)) * scale
    inside = pr.points[rng.integers(0, len(pr.points), n)] + (
        rng.normal(0, 1, (n, 3)) * 0.3 * pr.radii.min())
    return np.concatenate([behind, around, inside])


# ---- hard-shadow truth (r_s -> 0): does the segment light..x meet the hull of balls? ----------

def clearance(pr, y):
    """Signed distance-like clearance of points y (M, 3) from the primitive (equal radii)."""
    r = pr.radii.max()
    pts = pr.points
    if pr.type == "sphere":
        return np.linalg.norm(y - pts[0], axis=1) - r
    if pr.type == "segment":
        return _seg_dist(y, pts[0], pts[1]) - r
    e1, e2 = pts[1] - pts[0], pts[2] - pts[0]
    n = np.cross(e1, e2)
    v = y - pts[0]
    h = v @ n / np.dot(n, n)
    flat = v - np.outer(h, n)
    nn = np.dot(n, n)
    b1 = np.cross(flat, e2) @ n / nn
    b2 = np.cross(e1, flat) @ n / nn
    inside = (b1 >= 0) & (b2 >= 0) & (b1 + b2 <= 1)
    edges = np.min([_seg_dist(y, pts[a], pts[b]) for a, b in ((0, 1), (1, 2), (2, 0))], axis=0)
    return np.where(inside, np.abs(h) * np.linalg.norm(n), edges) - r


def _seg_dist(y, p, q):
    j = q - p
    t = np.clip((y - p) @ j / np.dot(j, j), 0, 1)
    return np.linalg.norm(y - p - np.outer(t, j), axis=1)


def hard_truth(pr, light, x, iters=90):
    """(blocked, margin): minimum clearance along the light's ray to x, by ternary search.

    The clearance is convex along a line for these convex shapes (equal radii), so a ternary
    search finds its minimum. margin is that minimum over the radius (distance from the border).
    """
    if light.kind == "sun":
        far = np.max(np.abs(pr.points)) + 1e3 * (1 + np.max(np.abs(x)))
        start = x - far * light.direction
    else:
        start = np.broadcast_to(light.center, x.shape)
    lo, hi = np.zeros(len(x)), np.ones(len(x))
    seg = x - start
    for _ in range(iters):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        c1 = clearance(pr, start + m1[:, None] * seg)
        c2 = clearance(pr, start + m2[:, None] * seg)
        lo, hi = np.where(c1 < c2, lo, m1), np.where(c1 < c2, m2, hi)
    best = clearance(pr, start + 0.5 * (lo + hi)[:, None] * seg)
    return best < 0, best / pr.radii.max()


# ---- the tests -----------------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
@FAST
@given(seed=seeds, light_kind=st.sampled_from(["sphere", "sun"]))
def test_random_scenes_are_finite_and_bounded(name, kind, seed, light_kind):
    rng = np.random.default_rng(seed)
    pr = random_prim(rng, kind)
    light = random_light(rng, light_kind)
    run(name, pr, light, receivers(rng, pr, light, 60))
    run(name, pr, light, receivers(rng, pr, light, 20), falloff=True)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
@FAST
@given(seed=seeds, light_kind=st.sampled_from(["sphere", "sun"]), tiny=st.sampled_from([0, 1e-5]))
def test_small_light_tends_to_the_hard_shadow(name, kind, seed, light_kind, tiny):
    """r_s = 0 / sun angle 0 is a step; r_s -> 0 tends to the exact hard shadow.

    Small radii against the distance to the light (<= about 0.1) keep the paper's approximate
    tangent points within 1% of the true border; points closer than 5% of the radius to the
    border are not judged.
    """
    rng = np.random.default_rng(seed)
    # equal radii: exact truth. The paper's vertex rule misses edge shadows at obtuse vertices
    # (test_paper_vertex_rule_at_an_obtuse_vertex), so the paper gets acute triangles here.
    pr = random_prim(rng, kind, rmin=0.2, rmax=0.2, acute=name == "paper")
    light = random_light(rng, light_kind, rs=tiny)
    if light.kind == "sphere":
        light = sphere_light(light.center * [1, 1, 3], light.radius)   # 9..24 above
    x = receivers(rng, pr, light, 80)
    x = x[clearance(pr, x) > 0.05 * 0.2]                        # receivers outside the shape
    f = run(name, pr, light, x)
    blocked, margin = hard_truth(pr, light, x)
    judged = np.abs(margin) > 0.05
    np.testing.assert_allclose(f[judged], blocked[judged].astype(float), atol=0.02)
    if tiny == 0 and not sampled(MODELS[name]):
        assert np.all((f == 0) | (f == 1)), "a zero-size light must give a step"


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", ("sphere", "segment"))
def test_antumbra_large_light(name, kind):
    """r_s >> r_p: far behind on the axis the occluder hides only part of the light."""
    pr = make_prim(kind, [[0, 0, 5], [0, 0.01, 5]][: {"sphere": 1, "segment": 2}[kind]], 0.2)
    light = sphere_light([0, 0, 10], 1.0)                      # antumbra from z < 3.75
    x = np.array([[0, 0, z] for z in (4.0, 0.0, -5.0, -20.0, -40.0)])
    f = run(name, pr, light, x, samples=1024)
    assert np.all(f[1:] < 1.0) and np.all(f[1:] > 0.0)
    if not sampled(MODELS[name]):
        assert np.all(np.diff(f[1:]) <= 1e-12)                 # fading with depth


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("light_kind", ("sphere", "sun"))
def test_axis_contact_and_inside(name, kind, light_kind):
    """x on the axis (d = 0), x at contact (lambda -> 0 on both sides), x inside."""
    rng = np.random.default_rng(7)
    pr = random_prim(rng, kind, rmin=0.3, rmax=0.5)
    light = random_light(rng, light_kind, rs=0.3 if light_kind == "sphere" else 0.2)
    c = pr.points[0]
    u = toward(light, c)
    axis = c + np.outer([0.0, 1e-300, 1e-15, 1e-9, 0.5, 3.0], u)
    side = np.cross(u, [1.0, 0, 0])
    side /= np.linalg.norm(side)
    contact = c + np.outer([-1e-15, -1e-300, 0.0, 1e-300, 1e-15, 1e-12], u) + 0.2 * side
    inside = c + rng.normal(0, 0.1, (50, 3)) * pr.radii.min()
    f = run(name, pr, light, np.concatenate([axis, contact, inside]))
    if kind == "sphere" and light_kind == "sphere":
        assert f[4] == pytest.approx(1.0, abs=1e-9)            # inside the umbra on the axis


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("where", ("touching", "inside", "at_centre"))
def test_light_touching_or_inside(name, kind, where):
    rng = np.random.default_rng(8)
    pr = random_prim(rng, kind, rmin=0.5, rmax=0.5)
    c = pr.points[0]
    rs = 0.3
    centre = {"touching": c + [0, 0, 0.5 + rs], "inside": c + [0, 0, 0.1], "at_centre": c}[where]
    light = sphere_light(centre, rs)
    run(name, pr, light, receivers(rng, pr, light, 40))
    run(name, pr, light, receivers(rng, pr, light, 20), falloff=True)


@pytest.mark.parametrize("name", NAMES)
def test_light_on_the_line_pq(name):
    pr = make_prim("segment", [[0, -2, 5], [0, 2, 5]], [0.5, 0.3])
    rng = np.random.default_rng(9)
    for s in ([0, -10, 5], [0, 7, 5], [0, 0, 5], [0, -2, 5]):
        light = sphere_light(s, 0.4)
        run(name, pr, light, rng.uniform(-5, 5, (60, 3)) + [0, 0, 5])
    run(name, pr, sun_light([0, 1, 0], 0.1), rng.uniform(-5, 5, (60, 3)) + [0, 0, 5])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("shape", ("zero_segment", "collinear", "zero_area", "tiny_triangle"))
def test_degenerate_shapes(name, shape):
    pts = {"zero_segment": [[1, 1, 5], [1, 1, 5]],
           "collinear": [[-1, 0, 5], [0, 0, 5], [2, 0, 5]],
           "zero_area": [[1, 1, 5]] * 3,
           "tiny_triangle": [[0, 0, 5], [1e-9, 0, 5], [0, 1e-9, 5]]}[shape]
    kind = "segment" if shape == "zero_segment" else "triangle"
    pr = make_prim(kind, pts, 0.4)
    rng = np.random.default_rng(10)
    for light in (sphere_light([0.3, 0.2, 10], 0.6), sun_light([0.1, 0, -1], 0.1)):
        f = run(name, pr, light, receivers(rng, pr, light, 40))
        assert f.max() > 0                                       # it still casts a shadow


@pytest.mark.parametrize("name", NAMES)
def test_light_line_parallel_to_the_triangle_plane(name):
    pr = make_prim("triangle", [[-1, -1, 5], [1, -1, 5], [0, 1, 5]], 0.2)
    rng = np.random.default_rng(11)
    level = np.column_stack([rng.uniform(-5, 5, (40, 2)), np.full(40, 10.0)])  # light's height
    run(name, pr, sphere_light([0, 0, 10], 0.5), level)
    graze = rng.uniform(-3, 3, (40, 3)) + [0, 0, 5]
    run(name, pr, sun_light([1, 0, 0], 0.1), graze)              # sun in the plane
    run(name, pr, sun_light([1, 0, 1e-13], 0.1), graze)          # almost


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
def test_zero_radius_and_zero_sun_angle(name, kind):
    rng = np.random.default_rng(12)
    base = random_prim(rng, kind)
    pr = make_prim(kind, base.points, 0.0, falloff=np.zeros(len(base.points)))
    for light in (sphere_light([0, 0, 8], 0.5), sphere_light([0, 0, 8], 0.0),
                  sun_light([0, 0, -1], 0.0), sun_light([0, 0, -1], 0.3)):
        run(name, pr, light, receivers(rng, base, light, 30))
        run(name, pr, light, receivers(rng, base, light, 10), falloff=True)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=6, deadline=None, derandomize=True)
@given(seed=seeds, light_kind=st.sampled_from(["sphere", "sun"]))
def test_scales_1e_minus6_to_1e4(name, kind, seed, light_kind):
    """The same scene at scales 1e-6 .. 1e4 gives the same densities."""
    rng = np.random.default_rng(seed)
    pr = random_prim(rng, kind)
    light = random_light(rng, light_kind)
    x = receivers(rng, pr, light, 40)
    base = run(name, pr, light, x)
    for k in (1e-6, 1e-3, 1e2, 1e4):
        pk = make_prim(kind, pr.points * k, pr.radii * k)
        lk = light if light.kind == "sun" else sphere_light(light.center * k, light.radius * k)
        np.testing.assert_allclose(run(name, pk, lk, x * k), base, atol=1e-6)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=6, deadline=None, derandomize=True)
@given(seed=seeds, light_kind=st.sampled_from(["sphere", "sun"]))
def test_translated_by_1e5(name, kind, seed, light_kind):
    rng = np.random.default_rng(seed)
    pr = random_prim(rng, kind)
    light = random_light(rng, light_kind)
    x = receivers(rng, pr, light, 40)
    base = run(name, pr, light, x)
    t = np.array([1e5, -1e5, 1e5])
    pt = make_prim(kind, pr.points + t, pr.radii)
    lt = light if light.kind == "sun" else sphere_light(light.center + t, light.radius)
    np.testing.assert_allclose(run(name, pt, lt, x + t), base, atol=1e-6)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
def test_float32_input(name, kind):
    rng = np.random.default_rng(13)
    pr = random_prim(rng, kind)
    light = random_light(rng, "sphere")
    x32 = receivers(rng, pr, light, 40).astype(np.float32)
    f32 = run(name, pr, light, x32)
    assert f32.dtype == np.float64
    np.testing.assert_allclose(f32, run(name, pr, light, x32.astype(np.float64)), atol=1e-9)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=8, deadline=None, derandomize=True)
@given(seed=seeds, light_kind=st.sampled_from(["sphere", "sun"]))
def test_small_moves_give_small_changes(name, kind, seed, light_kind):
    """Scan lines across the penumbra behind the primitive: no jumps.

    Discontinuities the docs name are avoided: receivers stay outside the primitive and behind
    it, and for triangles the light is smaller than the radii (so that an edge's shadow is
    umbra on the axis and meets the interior's 1 continuously) and, for the paper, acute (its
    vertex rule jumps beyond an obtuse vertex); docs/method.md names both.
    """
    rng = np.random.default_rng(seed)
    pr = random_prim(rng, kind, rmin=0.3, rmax=0.6, acute=name == "paper")
    if light_kind == "sun":
        # triangles: t sin(theta) < r at every depth scanned, so edges keep an umbra
        light = random_light(rng, "sun", rs=rng.uniform(0.02, 0.08) if kind == "triangle"
                             else rng.uniform(0.1, 0.6))
    else:
        rmax = 0.25 if kind == "triangle" else 1.5
        light = random_light(rng, "sphere", rs=rng.uniform(0.05, rmax))
    c = pr.points.mean(axis=0)
    u = toward(light, c)
    side = np.cross(u, rng.normal(size=3))
    side /= np.linalg.norm(side)
    # sampling models: a coarser scan, and each step may flip a dozen of the fixed light samples
    noisy = sampled(MODELS[name])
    steps = np.linspace(-4, 4, 4001 if noisy else 20001)
    tol = 0.05 + (12.0 / SAMPLES if noisy else 0.0)
    outside_shape = make_prim(kind, pr.points, pr.radii.max())
    for depth in ((1.5,) if noisy else (1.5, 4.0)):
        x = c + depth * u + np.outer(steps, side)
        out = clearance(outside_shape, x) > 0.01
        f = run(name, pr, light, x)
        pair = out[1:] & out[:-1]
        jumps = np.where(pair, np.abs(np.diff(f)), 0.0)
        k = int(np.argmax(jumps))
        assert jumps[k] <= tol, f"{name}: jump {f[k]:.3f} -> {f[k + 1]:.3f} at {x[k]}"


def test_paper_vertex_rule_at_an_obtuse_vertex():
    """Documented defect of the paper's 3.3: beyond an obtuse vertex (two negative barycentrics)
    the vertex's sphere misses the shadow of its edges; exact_tangent and smooth use the max of
    the vertex's two edges and get it right."""
    pr = make_prim("triangle", [[-3, 0, 5], [3, 0, 5], [0, 0.5, 5]], 0.2)   # obtuse at (0, .5)
    light = sphere_light([0, 0, 20], 0.0)
    x = np.array([[0.3, 0.57, 0.0]]) * 20 / 15      # x-bar (0.3, 0.57): beyond the apex, 0.12
    #                                                 from edge 2-1, 0.31 from the apex
    bary, _ = common.triangle_barycentrics(light, pr.points, x)
    assert (bary[0] < 0).sum() == 2
    blocked, margin = hard_truth(pr, light, x)
    assert blocked[0] and margin[0] < -0.05
    assert run("paper", pr, light, x)[0] == 0.0
    for name in ("exact_tangent", "smooth"):
        assert run(name, pr, light, x)[0] == 1.0
