"""The paper / exact_tangent / smooth models against hand-computed cases, lights and vectors.

Hard cases for every model in MODELS are in test_hard_cases.py.
"""

import numpy as np
import pytest

from softshadow_addon import vectors as vec
from softshadow_addon.lights import (
    area_equivalent_radius,
    lit_mask,
    model_light,
    sphere_light,
    sun_light,
)
from softshadow_addon.models import MODELS, Model
from softshadow_addon.models import common as c
from softshadow_addon.types import Light, Primitive

pytestmark = pytest.mark.filterwarnings("error")

PAPER = MODELS["paper"]
EXACT = MODELS["exact_tangent"]
SMOOTH = MODELS["smooth"]
OWN = (PAPER, EXACT, SMOOTH)


def prim(kind, pts, radii, falloff=None):
    radii = np.asarray(radii, float)
    fall = 2 * radii if falloff is None else np.asarray(falloff, float)
    return Primitive(kind, np.asarray(pts, float).reshape(-1, 3), radii, fall, name="t")


def dens(model, pr, light, x, **kw):
    with np.errstate(all="raise"):
        return model.density(pr, light, np.atleast_2d(np.asarray(x, float)), samples=16, **kw)


# ---- paper 3.1: sphere -------------------------------------------------------------------------

def paper_sphere(s, rs, p, rp, x, rpp=None):
    """The paper's 3.1 written out literally (errata applied), one point."""
    s, p, x = (np.asarray(a, float) for a in (s, p, x))
    rpp = rp if rpp is None else rpp
    lam = -np.dot(p - x, p - s) / np.dot(p - s, p - s)
    if lam <= 0:
        return 0.0
    xbar = p + lam * (p - s)
    d = np.linalg.norm(x - xbar)
    d1 = rp + lam * (rp - rs)
    d2 = rpp + lam * (rpp + rs)
    if d <= d1:
        return 1.0
    if d >= d2:
        return 0.0
    return (d2 - d) / (d2 - d1)


@pytest.mark.parametrize("x, expected", [
    ((1.5, 0, 0), 0.75),      # lambda = 1, d1 = 1, d2 = 3
    ((0.5, 0, 0), 1.0),       # umbra
    ((3.5, 0, 0), 0.0),       # outside the penumbra
    ((2.0, 0, 0), 0.5),
    ((1.0, 0, 7.5), 0.0),     # lambda = -0.5: in front of the occluder casts nothing
])
def test_paper_sphere_hand_values(x, expected):
    pr = prim("sphere", [0, 0, 5], [1.0])
    got = dens(PAPER, pr, sphere_light([0, 0, 10], 1.0), [x])[0]
    assert got == pytest.approx(expected, abs=1e-12)


def test_paper_sphere_antumbra_on_axis():
    # r_s = 3, r_p = 1, lambda = 2: d1 = 1 + 2 (1 - 3) = -3, d2 = 1 + 2 (1 + 3) = 9; d = 0
    pr = prim("sphere", [0, 0, 5], [1.0])
    got = dens(PAPER, pr, sphere_light([0, 0, 10], 3.0), [[0, 0, -5]])[0]
    assert got == pytest.approx(9 / 12, abs=1e-12)


def test_paper_sphere_random_points_match_literal_formula():
    rng = np.random.default_rng(1)
    s, rs, p, rp = np.array([0.3, -0.2, 9.0]), 0.8, np.array([0.1, 0.2, 4.0]), 0.7
    x = rng.uniform(-4, 4, (300, 3)) * [1, 1, 0.5] + [0, 0, 1]
    got = dens(PAPER, prim("sphere", p, [rp]), sphere_light(s, rs), x)
    want = [paper_sphere(s, rs, p, rp, xi) for xi in x]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_paper_sphere_step_at_contact():
    pr = prim("sphere", [0, 0, 5], [1.0])
    light = sphere_light([0, 0, 10], 1.0)
    # lambda = 2e-15: d2 - d1 = 4e-15 -> the step: 1 inside d1 ~ r_p, 0 outside
    got = dens(PAPER, pr, light, [[0.5, 0, 5 - 1e-14], [1.5, 0, 5 - 1e-14]])
    np.testing.assert_array_equal(got, [1.0, 0.0])


def test_paper_sphere_hard_light_is_a_step():
    pr = prim("sphere", [0, 0, 5], [1.0])
    x = np.stack([np.linspace(0, 4, 81), np.zeros(81), np.zeros(81)], 1)
    got = dens(PAPER, pr, sphere_light([0, 0, 10], 0.0), x)
    np.testing.assert_array_equal(got, (x[:, 0] <= 2.0).astype(float))   # d1 = d2 = 2


def test_paper_sun_hand_value():
    pr = prim("sphere", [0, 0, 5], [1.0])
    theta = 0.1
    d1, d2 = 1 - 5 * np.sin(theta), 1 + 5 * np.sin(theta)                  # t = 5
    got = dens(PAPER, pr, sun_light([0, 0, -3], 2 * theta), [[1.2, 0, 0], [0, 0, 6]])
    assert got[0] == pytest.approx((d2 - 1.2) / (d2 - d1), abs=1e-12)
    assert got[1] == 0.0                                                   # upstream


def test_falloff_radius_widens_only_the_penumbra():
    pr = prim("sphere", [0, 0, 5], [1.0], falloff=[1.5])
    light = sphere_light([0, 0, 10], 1.0)
    x = [[1.0, 0, 0], [3.5, 0, 0]]
    # falloff: d1 = 1, d2 = 1.5 + 1 * (1.5 + 1) = 4
    got = dens(PAPER, pr, light, x, falloff=True)
    np.testing.assert_allclose(got, [1.0, (4 - 3.5) / 3], atol=1e-12)
    assert dens(PAPER, pr, light, x)[1] == 0.0


# ---- paper 3.2: segment -----------------------------------------------------------------------

def paper_segment_nu(s, p, q, x):
    """Paper 3.2 literally: A..F, lambda, mu, G, H, J and the cross-product component rule."""
    A, B = np.dot(x - s, p - s), np.dot(p - s, p - s)
    C, D = np.dot(q - p, p - s), np.dot(x - s, q - p)
    E, F = np.dot(p - s, q - p), np.dot(q - p, q - p)
    mu = (A * E - B * D) / (C * E - B * F)
    lam = (A * F - C * D) / (B * F - C * E)
    xbar = s + lam * (p - s) + mu * (q - p)
    G, H, J = lam * (p - s) + mu * (q - p), xbar - p, q - p
    jg = np.cross(J, G)
    k = int(np.argmax(np.abs(jg)))
    return np.cross(H, G)[k] / jg[k]


def test_segment_hand_value():
    # plane p, q, s is x = 0; x-bar = (0, 0.5, 0); the ray from s meets pq at y = 0.25:
    # nu = 0.5625, r = 0.71875, lambda = 1, d = 1, d1 = 0.4375, d2 = 2.4375 -> f = 0.71875
    pr = prim("segment", [[0, -2, 5], [0, 2, 5]], [1.0, 0.5])
    light = sphere_light([0, 0, 10], 1.0)
    nu = c.segment_nu(light, pr.points[0], pr.points[1], np.array([[1, 0.5, 0]]))[0]
    assert nu == pytest.approx(0.5625, abs=1e-12)
    assert dens(PAPER, pr, light, [[1, 0.5, 0]])[0] == pytest.approx(0.71875, abs=1e-12)


def test_segment_matches_literal_procedure():
    rng = np.random.default_rng(2)
    s, rs = np.array([0.2, -0.1, 9.0]), 0.9
    p, q, rp, rq = np.array([0.1, -1, 4.0]), np.array([0.5, 2, 5.5]), 0.6, 0.3
    x = rng.uniform(-4, 4, (200, 3)) * [1, 1, 0.5]
    light = sphere_light(s, rs)
    got = dens(PAPER, prim("segment", [p, q], [rp, rq]), light, x)
    want = []
    for xi in x:
        nu = paper_segment_nu(s, p, q, xi)
        if nu < 0:
            want.append(paper_sphere(s, rs, p, rp, xi))
        elif nu > 1:
            want.append(paper_sphere(s, rs, q, rq, xi))
        else:
            want.append(paper_sphere(s, rs, p + nu * (q - p), (1 - nu) * rp + nu * rq, xi))
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_segment_endpoint_fallbacks():
    pr = prim("segment", [[0, -2, 5], [0, 2, 5]], [1.0, 0.5])
    light = sphere_light([0, 0, 10], 1.0)
    x = np.array([[0.3, -5, 0], [0.2, 6, 0]])                               # nu < 0, nu > 1
    got = dens(PAPER, pr, light, x)
    want = [paper_sphere([0, 0, 10], 1.0, [0, -2, 5], 1.0, x[0]),
            paper_sphere([0, 0, 10], 1.0, [0, 2, 5], 0.5, x[1])]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_light_on_line_pq_uses_the_closest_endpoint():
    pr = prim("segment", [[0, -2, 5], [0, 2, 5]], [1.0, 0.5])
    rng = np.random.default_rng(3)
    x = rng.uniform(-3, 3, (100, 3)) + [0, 0, 5]
    for s, end, r in (([0, -10, 5], [0, -2, 5], 1.0), ([0, 9, 5], [0, 2, 5], 0.5)):
        light = sphere_light(s, 0.7)
        for model in OWN:
            got = dens(model, pr, light, x)
            want = dens(model, prim("sphere", end, [r]), light, x)
            np.testing.assert_allclose(got, want, atol=1e-12)


def test_zero_length_segment_is_the_larger_sphere():
    pr = prim("segment", [[1, 1, 5], [1, 1, 5]], [0.4, 0.9])
    light = sphere_light([0, 0, 10], 0.5)
    x = np.random.default_rng(4).uniform(-3, 3, (100, 3))
    for model in OWN:
        np.testing.assert_allclose(dens(model, pr, light, x),
                                   dens(model, prim("sphere", [1, 1, 5], [0.9]), light, x),
                                   atol=1e-12)


def test_segment_under_a_sun_reduces_like_the_paper():
    # sun straight down on a horizontal segment: the shadow at (1, 0.5, 0) comes from y = 0.5
    pr = prim("segment", [[0, -2, 5], [0, 2, 5]], [1.0, 0.5])
    sun = sun_light([0, 0, -1], 0.2)
    nu = c.segment_nu(sun, pr.points[0], pr.points[1], np.array([[1, 0.5, 0]]))[0]
    assert nu == pytest.approx(0.625, abs=1e-12)
    r = 0.375 * 1.0 + 0.625 * 0.5
    want = dens(PAPER, prim("sphere", [0, 0.5, 5], [r]), sun, [[1, 0.5, 0]])
    assert dens(PAPER, pr, sun, [[1, 0.5, 0]])[0] == pytest.approx(want[0], abs=1e-12)


# ---- paper 3.3: triangle ----------------------------------------------------------------------

TRI = [[-1, -1, 5], [1, -1, 5], [0, 1, 5]]


def test_triangle_cases():
    pr = prim("triangle", TRI, [0.2, 0.3, 0.25])
    light = sphere_light([0, 0, 10], 0.5)
    inside, edge, vertex, front = [0, 0, 0], [0.3, -3, 0], [-4, -4, 0], [0, 0, 7]
    got = dens(PAPER, pr, light, [inside, edge, vertex, front])
    assert got[0] == 1.0                                        # x-bar inside, x behind
    edge_seg = prim("segment", TRI[:2], [0.2, 0.3])             # gamma < 0 -> edge pq
    assert got[1] == pytest.approx(dens(PAPER, edge_seg, light, [edge])[0], abs=1e-12)
    corner = prim("sphere", TRI[0], [0.2])                      # beta, gamma < 0 -> vertex p
    assert got[2] == pytest.approx(dens(PAPER, corner, light, [vertex])[0], abs=1e-12)
    assert got[3] == 0.0                                        # in front of the triangle


def test_triangle_barycentrics_of_the_light_line():
    light = sphere_light([0, 0, 10], 0.5)
    bary, behind = c.triangle_barycentrics(light, np.array(TRI, float), np.array([[0, -3, 0]]))
    # the line meets z = 5 at (0, -1.5, 5): alpha = beta = 0.625, gamma = -0.25
    np.testing.assert_allclose(bary[0], [0.625, 0.625, -0.25], atol=1e-12)
    assert behind[0]


def test_triangle_sun_and_parallel_line():
    pr = prim("triangle", TRI, [0.2, 0.2, 0.2])
    sun = sun_light([0, 0, -1], 0.1)
    assert dens(PAPER, pr, sun, [[0, 0, 0]])[0] == 1.0
    # s - x parallel to the plane: x at the light's height; the sun grazing the plane
    light = sphere_light([0, 0, 10], 0.5)
    for model in OWN:
        got = dens(model, pr, light, [[3, 0, 10], [0, 2, 10]])
        assert np.all((got >= 0) & (got <= 1))
        graze = dens(model, pr, sun_light([1, 0, 0], 0.1), [[3, 0, 5], [3, 0, 5.1]])
        assert np.all((graze >= 0) & (graze <= 1))


def test_degenerate_triangle_is_the_union_of_its_edges():
    pr = prim("triangle", [[-1, 0, 5], [0, 0, 5], [1, 0, 5]], [0.2, 0.5, 0.2])
    light = sphere_light([0, 0, 10], 0.5)
    x = np.random.default_rng(5).uniform(-3, 3, (100, 3))
    for model in OWN:
        parts = [dens(model, prim("segment", [pr.points[a], pr.points[b]],
                                  [pr.radii[a], pr.radii[b]]), light, x)
                 for a, b in ((0, 1), (1, 2), (2, 0))]
        np.testing.assert_allclose(dens(model, pr, light, x), np.max(parts, axis=0), atol=1e-12)


# ---- exact borders and the smooth profile ---------------------------------------------------

def angle(u, v):
    return np.arctan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v))


def test_exact_borders_are_the_common_tangent_cones():
    s, rs, p, rp = np.array([0, 0, 10.0]), 2.0, np.array([0, 0, 5.0]), 1.0
    for lam in (0.3, 1.0, 2.5):
        d1, d2 = c.exact_sphere_borders(lam, 5.0, rp, rp, rs)
        x1 = p + lam * (p - s) + [d1, 0, 0]
        x2 = p + lam * (p - s) + [d2, 0, 0]
        # umbra border (antumbra border where d1 < 0): one cap touches the other from inside
        a, b = np.arcsin(rs / np.linalg.norm(s - x1)), np.arcsin(rp / np.linalg.norm(p - x1))
        assert angle(p - x1, s - x1) == pytest.approx(abs(a - b), abs=1e-12)
        # penumbra border: the caps touch from outside
        lhs = angle(p - x2, s - x2)
        rhs = np.arcsin(rp / np.linalg.norm(p - x2)) + np.arcsin(rs / np.linalg.norm(s - x2))
        assert lhs == pytest.approx(rhs, abs=1e-12)


def test_exact_sun_borders_touch_the_sun_disk():
    theta, r, p = 0.2, 1.0, np.array([0, 0, 5.0])
    for t in (0.5, 3.0):
        d1, d2 = c.exact_sun_borders(t, r, r, theta)
        up = np.array([0, 0, 1.0])                               # towards the sun
        x1, x2 = p + [d1, 0, -t], p + [d2, 0, -t]
        assert angle(p - x1, up) + theta == pytest.approx(
            np.arcsin(r / np.linalg.norm(p - x1)), abs=1e-12)
        assert angle(p - x2, up) - theta == pytest.approx(
            np.arcsin(r / np.linalg.norm(p - x2)), abs=1e-12)


def test_exact_tangent_uses_exact_borders_with_the_linear_ramp():
    pr = prim("sphere", [0, 0, 5], [1.0])
    light = sphere_light([0, 0, 10], 2.0)
    d1, d2 = c.exact_sphere_borders(1.0, 5.0, 1.0, 1.0, 2.0)
    d = 0.5 * (d1 + d2) + 0.1
    got = dens(EXACT, pr, light, [[d, 0, 0]])[0]
    assert got == pytest.approx((d2 - d) / (d2 - d1), abs=1e-12)
    u = (d - d1) / (d2 - d1)
    w = 2 * u - 1
    want = (np.arccos(w) - w * np.sqrt(1 - w * w)) / np.pi
    assert dens(SMOOTH, pr, light, [[d, 0, 0]])[0] == pytest.approx(want, abs=1e-12)


def test_edge_coverage_shape():
    u = np.linspace(0, 1, 1001)
    f = c.edge_coverage(u)
    assert f[0] == 1.0 and f[-1] == pytest.approx(0.0, abs=1e-15)
    assert f[500] == pytest.approx(0.5, abs=1e-12)
    assert np.all(np.diff(f) <= 0)
    assert abs(f[1] - f[0]) < 1e-3 and abs(f[-1] - f[-2]) < 1e-3    # flat at both borders


def test_exact_borders_survive_overlapping_light():
    # light overlapping the occluder: no internal common tangent; the cosine is clamped
    d1, d2 = c.exact_sphere_borders(np.array([0.5]), 1.0, 1.0, 1.0, 0.5)
    assert np.isfinite(d1).all() and np.isfinite(d2).all() and d2[0] > d1[0]


# ---- lights -----------------------------------------------------------------------------------

def test_model_light_mapping_table():
    pos, down = np.array([1.0, 2, 3]), np.array([0, 0, -1.0])
    pt = model_light(Light("P", "sphere", position=pos, radius=0.5))
    assert pt.kind == "sphere" and pt.radius == 0.5 and np.allclose(pt.center, pos)
    sun = model_light(Light("S", "sun", direction=np.array([0.0, 0, -2]), angle=0.2))
    assert sun.kind == "sun" and sun.theta == pytest.approx(0.1)
    assert np.allclose(sun.direction, down)
    spot = model_light(Light("Sp", "spot", position=pos, radius=0.2, direction=down,
                             spot_size=np.pi / 2))
    assert spot.kind == "sphere" and spot.cone_half_angle == pytest.approx(np.pi / 4)
    area = model_light(Light("A", "area", position=pos, direction=down, shape="RECTANGLE",
                             size=2.0, size_y=3.0))
    assert area.kind == "sphere" and area.radius == pytest.approx(np.sqrt(6 / np.pi))
    assert area.emitter == "rectangle" and np.allclose(area.emitter_half_sizes, [1, 1.5])
    u, v = area.emitter_axes
    assert abs(np.dot(u, down)) < 1e-12 and abs(np.dot(v, down)) < 1e-12
    assert np.dot(np.cross(u, v), down) == pytest.approx(1.0)


def _rotation(axis, angle):
    """Rodrigues' rotation matrix about the unit ``axis`` by ``angle`` (radians)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def test_rotated_rectangular_area_light_mapping_follows_its_rotation():
    """The Light carries the emitter's normal (``direction``), so a rectangle rotated about any
    axis but its normal maps to a rotated emitter: normal, axes and the shadow the true emitter
    casts (``reference``) all change; the axes stay an orthonormal frame of the new plane."""
    down = np.array([0, 0, -1.0])
    base = Light("A", "area", position=np.array([0, 0, 8.0]), direction=down, shape="RECTANGLE",
                 size=4.0, size_y=0.5)
    rot = _rotation([1, 0, 0], 0.6)
    turned = Light("A", "area", position=base.position, direction=rot @ down,
                   shape="RECTANGLE", size=4.0, size_y=0.5)
    m0, m1 = model_light(base), model_light(turned)
    np.testing.assert_allclose(m1.emitter_normal, rot @ down, atol=1e-15)
    assert not np.allclose(m1.emitter_normal, m0.emitter_normal)
    u, v = m1.emitter_axes
    assert abs(u @ m1.emitter_normal) < 1e-12 and abs(v @ m1.emitter_normal) < 1e-12
    assert np.cross(u, v) @ m1.emitter_normal == pytest.approx(1.0)
    ball = prim("sphere", [0, 0, 4], [0.8])
    x = np.stack([np.linspace(-3, 3, 13), np.zeros(13), np.zeros(13)], axis=1)
    f0 = MODELS["reference"].density(ball, m0, x, samples=64)
    f1 = MODELS["reference"].density(ball, m1, x, samples=64)
    assert np.max(np.abs(f1 - f0)) > 0.05


def test_area_light_rotation_about_its_normal_is_carried_by_its_tangent():
    """Scene format 2 carries the rotation about the normal (``Light.tangent``, the emitter's
    +X axis): without one the in-plane axes are ``vectors.perpendicular_basis(normal)`` (as in
    version 1); a rectangle turned by 90 degrees through its tangent is the same emitter as the
    one with size and size_y swapped, for ``reference`` sampling it; the paper's models see the
    round equal-area sphere, so for them the rotation changes nothing."""
    from dataclasses import fields

    assert {f.name for f in fields(Light)} == {"name", "type", "position", "radius",
                                               "direction", "angle", "spot_size", "shape",
                                               "size", "size_y", "tangent", "spread", "energy"}
    n = np.array([0.2, -0.3, -1.0]) / np.linalg.norm([0.2, -0.3, -1.0])
    u, v = vec.perpendicular_basis(n)
    pos = np.array([0, 0, 8.0])
    wide = model_light(Light("A", "area", position=pos, direction=n, shape="RECTANGLE",
                             size=3.0, size_y=1.0))
    tall = model_light(Light("A", "area", position=pos, direction=n, shape="RECTANGLE",
                             size=1.0, size_y=3.0))
    turned = model_light(Light("A", "area", position=pos, direction=n, shape="RECTANGLE",
                               size=3.0, size_y=1.0, tangent=v))
    np.testing.assert_allclose(wide.emitter_axes, np.stack([u, v]))
    assert wide.radius == tall.radius == turned.radius
    ball = prim("segment", [[-1, 0, 4], [1, 0.5, 4]], [0.4, 0.3])
    x = np.stack([np.linspace(-3, 3, 25), np.linspace(-1, 1, 25), np.zeros(25)], axis=1)
    ref = MODELS["reference"]
    f_turned, f_tall, f_wide = (ref.density(ball, m, x, samples=4096)
                                for m in (turned, tall, wide))
    np.testing.assert_allclose(f_turned, f_tall, atol=0.01)   # two sample patterns, one emitter
    assert np.abs(f_turned - f_wide).max() > 0.1
    for name in ("paper", "exact_tangent", "smooth"):
        np.testing.assert_array_equal(MODELS[name].density(ball, wide, x),
                                      MODELS[name].density(ball, turned, x))


@pytest.mark.parametrize("shape, size, size_y, radius", [
    ("SQUARE", 2.0, 0.0, 2 / np.sqrt(np.pi)),
    ("RECTANGLE", 2.0, 3.0, np.sqrt(6 / np.pi)),
    ("DISK", 2.0, 0.0, 1.0),
    ("ELLIPSE", 2.0, 8.0, 2.0),
])
def test_area_equivalent_radius_keeps_the_area(shape, size, size_y, radius):
    assert area_equivalent_radius(shape, size, size_y) == pytest.approx(radius)


def test_unknown_light_type_names_the_light():
    with pytest.raises(ValueError, match="'Lamp'.*'laser'"):
        model_light(Light("Lamp", "laser"))


def test_lit_mask_spot_cone_and_area_front():
    spot = model_light(Light("Sp", "spot", position=np.zeros(3), radius=0.1,
                             direction=np.array([0, 0, -1.0]), spot_size=np.pi / 2))
    x = np.array([[0, 0, -1], [0.9, 0, -1], [1.1, 0, -1], [0, 0, 1]])
    np.testing.assert_array_equal(lit_mask(spot, x), [True, True, False, False])
    area = model_light(Light("A", "area", position=np.zeros(3), direction=np.array([0, 0, -1.0]),
                             shape="DISK", size=1.0))
    np.testing.assert_array_equal(lit_mask(area, x), [True, True, True, False])
    assert lit_mask(sun_light([0, 0, -1], 0.1), x).all()
    assert lit_mask(sphere_light([0, 0, 0], 1.0), x).all()


# ---- vector helpers and the registry ----------------------------------------------------------

def test_vector_helpers_are_safe():
    with np.errstate(all="raise"):
        assert vec.safe_divide(1.0, 0.0, 7.0) == 7.0
        np.testing.assert_array_equal(vec.safe_normalize(np.zeros((2, 3))), np.zeros((2, 3)))
        assert vec.norm(np.array([1e200, 1e200, 0])) == pytest.approx(np.sqrt(2) * 1e200)
        assert vec.norm(np.array([1e-200, 0, 0])) == pytest.approx(1e-200)
        t, d = vec.project_on_line(np.array([[1.0, 2, 0]]), np.array([2.0, 0, 0]))
        assert t[0] == 0.5 and d[0] == 2.0
        assert vec.closest_on_segment(np.array([5.0, 0, 0]), np.array([1.0, 0, 0])) == 1.0
        u, v = vec.perpendicular_basis(np.array([0, 0, 1.0]))
        assert np.allclose(np.cross(u, v), [0, 0, 1])


def test_written_out_vector_helpers_match_numpy():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(2, 5, 4, 3))
    np.testing.assert_allclose(vec.dot(a, b), np.einsum("...i,...i->...", a, b), rtol=1e-15)
    np.testing.assert_allclose(vec.cross(a, b[0]), np.cross(a, b[0]), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(vec.length(a), np.linalg.norm(a, axis=-1), rtol=1e-15)
    np.testing.assert_allclose(vec.norm(a), vec.length(a), rtol=1e-15)


def test_registry_is_the_table_of_every_model():
    assert list(MODELS) == ["paper", "exact_tangent", "smooth", "physical", "reference"]
    assert all(MODELS[name].name == name for name in MODELS)
    assert [name for name in MODELS if MODELS[name].joint] == ["reference"]


def test_registry_holds_the_own_models():
    for name in ("paper", "exact_tangent", "smooth"):
        assert isinstance(MODELS[name], Model) and MODELS[name].name == name
        assert not MODELS[name].joint
    with pytest.raises(TypeError):
        PAPER.joint_density([], sphere_light([0, 0, 1], 1), np.zeros((1, 3)))


def test_empty_input_and_unknown_primitive():
    light = sphere_light([0, 0, 10], 1.0)
    assert dens(PAPER, prim("sphere", [0, 0, 5], [1.0]), light, np.zeros((0, 3))).shape == (0,)
    bad = Primitive("cube", np.zeros((1, 3)), np.ones(1), np.ones(1), name="Box")
    with pytest.raises(ValueError, match="'Box'.*'cube'"):
        dens(PAPER, bad, light, [[0, 0, 0]])
