"""The exact cosine-weighted fraction of ``physical`` (models/irradiance.py) against an
independent semi-analytic integral: rings about the light's axis, on each ring the arcs inside
the occluder's cap and above the horizon in closed form, the cosine integrated exactly along
them, and the rings summed by the midpoint rule (RINGS rings: converged to about 1e-6, the
kinks where a ring first meets a circle limit it)."""

import numpy as np
import pytest

from softshadow_addon.lights import sphere_light, sun_light
from softshadow_addon.models import MODELS
from softshadow_addon.models.irradiance import cap, polygon_area, polygon_arrays, weighted_area
from softshadow_addon.models.physical import sphere_density
from softshadow_addon.types import Primitive

RINGS = 6000
TWO_PI = 2.0 * np.pi


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _frame(c):
    helper = np.array([1.0, 0, 0]) if abs(c[0]) < 0.9 else np.array([0, 1.0, 0])
    u = _unit(np.cross(helper, c))
    return u, np.cross(c, u)


def _ring_arc(c, u, v, rho, d, cos_b):
    """Arc (start (R,), length (R,)) of the ring at angle rho (R,) about c inside the cap
    (d, cos_b); length 2 pi: the whole ring, 0: none."""
    pu, pv = np.dot(u, d), np.dot(v, d)
    big = np.sin(rho) * np.hypot(pu, pv)
    need = cos_b - np.cos(rho) * np.dot(c, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(big > 0, need / big, np.where(need <= 0, -2.0, 2.0))
    half = np.arccos(np.clip(ratio, -1.0, 1.0))
    return np.arctan2(pv, pu) - half, 2.0 * half


def _overlap(a0, la, b0, lb):
    """Pieces (start, length) of the intersection of two arcs (each (R,)), at most two."""
    shift = np.mod(b0 - a0, TWO_PI)
    out = []
    for off in (shift, shift - TWO_PI):
        lo = np.maximum(0.0, off)
        hi = np.minimum(la, off + lb)
        out.append((a0 + lo, np.maximum(hi - lo, 0.0)))
    return out


def semi_analytic(n, c, a, occluders):
    """n . Phi(L & caps) for the light cap (c, a) and ``occluders`` [(axis, angular radius)]
    (the horizon is one: (n, pi/2))."""
    u, v = _frame(c)
    rho = (np.arange(RINGS) + 0.5) / RINGS * a
    pieces = [(np.zeros(RINGS), np.full(RINGS, TWO_PI))]
    for d, b in occluders:
        s, ln = _ring_arc(c, u, v, rho, _unit(d), np.cos(b))
        s = np.where(ln >= TWO_PI, 0.0, s)
        pieces = [q for p0, pl in pieces for q in _overlap(p0, pl, s, ln)]
    nc, nu, nv = np.dot(n, c), np.dot(n, u), np.dot(n, v)
    total = np.zeros(RINGS)
    for p0, pl in pieces:
        p1 = p0 + pl
        total += (np.cos(rho) * nc * pl
                  + np.sin(rho) * (nu * (np.sin(p1) - np.sin(p0)) - nv * (np.cos(p1) - np.cos(p0))))
    return float(np.sum(total * np.sin(rho)) * a / RINGS)


def _caps(n, c, a, occluders):
    caps_ = [cap(np.asarray([c]), np.sin(a), 1 - np.cos(a))]
    caps_ += [cap(np.asarray([_unit(d)]), np.sin(b), 1 - np.cos(b)) for d, b in occluders]
    return weighted_area(np.asarray([n]), caps_)[0]


RNG = np.random.default_rng(11)
RANDOM = [(_unit(RNG.normal(size=3)), _unit(RNG.normal(size=3)), RNG.uniform(0.05, 1.4),
           [(_unit(RNG.normal(size=3)), RNG.uniform(0.05, 2.0)) for _ in range(k)])
          for k in (1, 2, 2, 3, 3)]


@pytest.mark.parametrize("case", range(len(RANDOM)))
def test_weighted_area_of_random_caps(case):
    n, c, a, occ = RANDOM[case]
    assert _caps(n, c, a, occ) == pytest.approx(semi_analytic(n, c, a, occ), abs=2e-6)


@pytest.mark.parametrize("a", [0.3, 1.2, 2.6])
def test_a_whole_cap_and_the_same_cap_twice(a):
    n, c = _unit([0.3, -0.2, 1.0]), _unit([0.1, 0.5, 1.0])
    whole = np.pi * np.sin(a) ** 2 * np.dot(n, c)
    assert _caps(n, c, a, []) == pytest.approx(whole, rel=1e-12)
    assert _caps(n, c, a, [(c, a)]) == pytest.approx(whole, rel=1e-12)
    assert _caps(n, c, a, [(c, a), (c, a)]) == pytest.approx(whole, rel=1e-12)
    assert abs(_caps(n, c, a, [(-c, np.pi - a)])) < 1e-12          # a cap and its complement
    assert _caps(n, c, a, [(-c, 0.1)]) == pytest.approx(0.0, abs=1e-15) or a > np.pi - 0.1


def test_tangent_circles():
    n, c = _unit([0.0, 0.2, 1.0]), _unit([0.0, 0.0, 1.0])
    a = 0.4
    inner = _unit([np.sin(0.25), 0.0, np.cos(0.25)])                     # inside, touching
    assert _caps(n, c, a, [(inner, 0.15)]) == pytest.approx(
        np.pi * np.sin(0.15) ** 2 * np.dot(n, inner), rel=1e-6)   # sqrt(eps) at the touch
    outer = _unit([np.sin(0.6), 0.0, np.cos(0.6)])                       # outside, touching
    assert abs(_caps(n, c, a, [(outer, 0.2)])) < 1e-8                    # sqrt(eps) there


def _ball(center, r):
    c = np.asarray(center, dtype=float).reshape(1, 3)
    return Primitive("sphere", c, np.array([float(r)]), np.array([2.0 * r]))


def _expected(light, x, n, center, r):
    """The cosine-weighted occluded fraction at x by the ball, semi-analytic (depth weight 1:
    the cases keep the ball well in front of the light)."""
    if light.kind == "sun":
        c, a = -np.asarray(light.direction), light.theta
    else:
        s = light.center - x
        c, a = _unit(s), np.arcsin(light.radius / np.linalg.norm(s))
    o = np.asarray(center) - x
    occ = [(_unit(o), np.arcsin(r / np.linalg.norm(o)))]
    hor = [(n, 0.5 * np.pi)]
    den = semi_analytic(n, c, a, hor)
    return 0.0 if den <= 0 else semi_analytic(n, c, a, hor + occ) / den


# (light, receiver, normal, ball centre, radius): what each case is about
CASES = {
    "above horizon, partial": (sphere_light([0, 0, 10], 1.5), [0.9, 0, 0], [0.3, 0, 1],
                               [0, 0, 3], 0.8),
    "straddling the horizon": (sphere_light([4, 0, 4], 2.0), [0, 0, 0], [-0.8, 0, 0.5],
                               [1.3, 0.2, 1.2], 0.6),
    "light half below": (sphere_light([6, 0, 0], 1.5), [0, 0, 0], [0, 0, 1], [3, 0, 0.2], 0.5),
    "normal perpendicular to the light": (sphere_light([5, 0, 0.5], 1.0), [0, 0, 0], [0, 0, 1],
                                          [2.5, 0.1, 0.3], 0.4),
    "antumbra": (sphere_light([0, 0, 10], 2.0), [0.2, 0, 0], [0.4, 0, 1], [0, 0, 5], 0.3),
    "sun partial": (sun_light([0.3, 0, -1], 0.5), [0.4, 0, 0], [0.5, 0.2, 1], [0, 0, 3], 0.7),
    "sun straddling": (sun_light([1, 0, -0.3], 0.6), [0, 0, 0], [0, 0, 1], [-3, 0.1, 1.1],
                       0.9),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_physical_is_exact_against_the_semi_analytic_integral(name):
    light, x, n, center, r = CASES[name]
    x, n = np.asarray([x], dtype=float), np.asarray([_unit(n)])
    got = sphere_density(np.asarray(center, dtype=float), r, light, x, n)[0]
    want = _expected(light, x[0], n[0], center, r)
    assert 0.0 < want < 1.0
    assert got == pytest.approx(want, abs=1e-4)
    assert abs(got - want) < 3e-6                  # in fact exact up to RINGS' own error


def test_physical_against_a_converged_reference():
    """The yardstick: ``reference`` with 2^18 cosine-weighted samples (stratified: its error is
    below 1e-3 here, measured against the semi-analytic value) agrees with physical."""
    light, x, n, center, r = CASES["straddling the horizon"]
    x, n = np.asarray([x], dtype=float), np.asarray([_unit(n)])
    ball = _ball(center, r)
    ref = MODELS["reference"].density(ball, light, x, samples=1 << 18, normals=n)[0]
    got = MODELS["physical"].density(ball, light, x, normals=n)[0]
    want = _expected(light, x[0], n[0], center, r)
    assert abs(ref - want) < 1e-3
    assert abs(got - want) < 1e-6


def test_light_wholly_below_the_horizon_is_lit_and_wholly_hidden_is_umbra():
    light = sphere_light([0, 0, 10], 1.0)
    x = np.zeros((2, 3))
    n = np.array([[0, 0, -1.0], [0, 0, 1.0]])
    f = MODELS["physical"].density(_ball([0, 0, 5], 2.0), light, x, normals=n)
    assert f.tolist() == [0.0, 1.0]


def test_inside_the_occluder_the_tangent_plane_is_one_more_cap():
    """A receiver inside a ball is read on its surface: the half-space behind the tangent
    plane hides part of the light; with normals that part is cosine-weighted too."""
    light = sphere_light([5, 0, 1.3], 2.0)               # straddles the tangent plane
    center, r = np.array([0.0, 0, 0]), 1.0
    x = np.array([[0.0, 0, 0.999]])                      # just inside, the top of the ball
    n = np.array([_unit([0.6, 0, 1.0])])
    got = MODELS["physical"].density(_ball(center, r), light, x, normals=n)[0]
    top = np.array([0.0, 0, 1.0])
    s = light.center - x[0]               # the light as x sees it, cut by the tangent plane
    c, a = _unit(s), np.arcsin(light.radius / np.linalg.norm(s))
    hor = [(n[0], 0.5 * np.pi)]
    want = (semi_analytic(n[0], c, a, hor + [(-top, 0.5 * np.pi)])
            / semi_analytic(n[0], c, a, hor))
    assert 0.0 < want < 1.0
    assert got == pytest.approx(want, abs=1e-4)


def test_a_spherical_polygon_cut_by_caps():
    """A rectangle seen from a point (four great arcs): Lambert's formula alone, and cut by an
    occluder's cap and the horizon; the vectorised polygon_area equals weighted_area, and the
    polygon clipped by caps agrees with a fine Fibonacci-sphere quadrature."""
    x = np.array([0.3, -0.2, 0.0])
    c, e0 = np.array([0.5, 0.2, 3.0]), _unit([1.0, 0.3, 0.0])
    nn = _unit([0.1, -0.2, -1.0])
    e0 = _unit(e0 - np.dot(e0, nn) * nn)
    e1 = np.cross(nn, e0)
    corners = [c + sx * 1.5 * e0 + sy * 0.4 * e1
               for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
    verts = np.array([_unit(p - x) for p in corners])[None]
    n = np.array([_unit([0.9, 0.0, 0.3])])
    lam = sum(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)) * _unit(np.cross(a, b))
              for a, b in zip(verts[0], np.roll(verts[0], -1, axis=0), strict=True))
    assert weighted_area(n, [], verts)[0] == pytest.approx(0.5 * np.dot(n[0], lam), rel=1e-12)
    o_axis, b = _unit(np.array([0.6, 0.1, 2.0]) - x), 0.5
    caps = [cap(np.asarray([o_axis]), np.sin(b), 1 - np.cos(b)), cap(n, 1.0, 1.0)]
    m = 2_000_000
    k = np.arange(m) + 0.5
    z = 1 - 2 * k / m
    r = np.sqrt(1 - z * z)
    turn = k * np.pi * (3 - np.sqrt(5))
    w = np.stack([r * np.cos(turn), r * np.sin(turn), z], axis=1)
    axes = polygon_arrays(verts)[0][0]
    inside = np.all(w @ axes.T >= 0, axis=1) & (w @ o_axis >= np.cos(b)) & (w @ n[0] >= 0)
    quad = 4 * np.pi * np.mean(inside * (w @ n[0]))
    for used in ([], caps[:1], caps[1:], caps):
        assert polygon_area(n, polygon_arrays(verts), used)[0] == pytest.approx(
            weighted_area(n, used, verts)[0], abs=1e-14)
    assert weighted_area(n, caps, verts)[0] == pytest.approx(quad, abs=2e-5)
