"""Umbra tests for the planner: balls of receivers where a sphere's density is exactly 1.

``Model.umbra(prim, light, t, rho, falloff=...)`` -> (T,) bool is True only where the model's
density is exactly 1 at *every* point x of the ball (t[i], rho[i]); the planner then fills
those tiles with 1 instead of evaluating them, so it must never be True where a point would
get less. Only sphere occluders are tested (other primitives: None). Each test bounds the
quantities the model computes over the ball, in the directions that make umbra harder, and
keeps a relative slack of ``SLACK`` (far above the rounding of the models' float64 arithmetic).

- ``physical`` (caps.cap_fraction times the depth weight): every x outside the ball (no
  surface reading), the light's cap inside the occluder's (c + a < b, angles seen from x) and
  the occluder wholly nearer than the light (g = 1). Over the ball: b >= asin(r / (|p - t| +
  rho)), a <= asin(r_s / (|s - t| - rho)), and c exceeds its value at t by at most
  asin(rho / |p - t|) + asin(rho / |s - t|) (moving the viewpoint by rho turns the direction to
  a point at distance L by at most asin(rho / L)). Suns: a = theta, c moves by asin(rho / L_p).
  An area light is bounded by the ball through its polygon (area.bounding_radius), which holds
  both the equal-area sphere of the solid-angle path and the true emitter of the normals path.
- the paper family (``common.Spec``): lambda > 0 and d < min(d1, d2) everywhere (the profile
  is 1 there). lambda is affine with gradient (p - s) / D^2 and d (the distance to the axis) is
  1-Lipschitz, so over the ball lambda lies within rho / D of its value at t and d within rho;
  the borders are affine in lambda (every Spec's are: docs/method.md), so their minimum over
  that range is at an end. Suns: t along the travel direction, within rho.
"""

from __future__ import annotations

import numpy as np

from ..vectors import cross_length_of, dot, length, length_of
from .area import bounding_radius, is_emitter

#: relative slack of every comparison (the models' rounding is about 1e-15 relative)
SLACK = 1e-7
#: relative slack of the reach tests (``Model.umbra_reach``): they may say "no umbra point"
#: only with this margin, so that the finer tests they skip could not have passed
REACH_SLACK = 1e-6


def _asin_ratio(num, den):
    """asin(num / den) for den > num >= 0 (pi/2 elsewhere); in place on one new array."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.divide(num, den)          # den is an array (T,) at every call
    ratio[~(den > num)] = 1.0
    np.clip(ratio, 0.0, 1.0, out=ratio)
    return np.arcsin(ratio, out=ratio)


def _columns(c, t):
    """The three columns (T,) of c (3,) - t (T, 3)."""
    return [c[0] - t[:, 0], c[1] - t[:, 1], c[2] - t[:, 2]]


def _angle_of(q, w):
    """Angle (T,) between vectors given as column triples q and w (atan2 form)."""
    return np.arctan2(cross_length_of(q, w), q[0] * w[0] + q[1] * w[1] + q[2] * w[2])


#: (primitives tuple, its sphere columns): the last scene's, reused while the planner calls
#: with the same (immutable) tuple, chunk after chunk
_LAST = (None, None)


def sphere_table(prims):
    """(is a sphere (P,), centre (P, 3), radius (P,), falloff radius (P,)) of ``prims`` (1, 0
    for non-spheres), cached for the last tuple seen (kept alive by the cache, so its identity
    cannot be reused)."""
    global _LAST
    last = _LAST
    if last[0] is prims:
        return last[1]
    sphere = np.array([p.type == "sphere" for p in prims], dtype=bool)
    centers = np.zeros((len(prims), 3))
    radii = np.ones(len(prims))
    outer = np.ones(len(prims))
    idx = np.flatnonzero(sphere)
    if idx.size:
        sp = [prims[j] for j in idx]
        centers[idx] = [np.asarray(p.points, dtype=np.float64).reshape(-1)[:3] for p in sp]
        radii[idx] = [np.asarray(p.radii, dtype=np.float64).reshape(-1)[0] for p in sp]
        outer[idx] = [np.asarray(p.falloff_radii, dtype=np.float64).reshape(-1)[0] for p in sp]
    table = (sphere, centers, radii, outer)
    if isinstance(prims, tuple):
        _LAST = (prims, table)
    return table


def _sphere_arrays(prims, which, falloff, need_falloff_radii: bool):
    """Per ball (B,) of the primitives ``prims[which]``: (is a sphere, centre (B, 3), radius,
    penumbra radius (the falloff radius where ``falloff[j]`` and ``need_falloff_radii``))."""
    sphere, centers, radii, outer = sphere_table(prims)
    which = np.asarray(which, dtype=np.int64)
    r = radii[which]
    if need_falloff_radii:
        use = np.asarray(falloff, dtype=bool)[which] & sphere[which]
        r2 = np.where(use, outer[which], r)
    else:
        r2 = r
    return sphere[which], centers[which], r, r2


def _physical_test(p, r, light, t, rho):
    """The ``physical`` umbra test (T,) bool of balls (t, rho) against spheres of centres ``p``
    ((3,) or (T, 3)) and radii ``r`` (float or (T,)): the same arithmetic either way."""
    p = np.asarray(p, dtype=np.float64)
    q = [p[..., 0] - t[:, 0], p[..., 1] - t[:, 1], p[..., 2] - t[:, 2]]
    lp = length_of(*q)
    outside = lp - rho > r * (1.0 + SLACK)
    b_min = _asin_ratio(r, lp + rho)
    turn_p = _asin_ratio(rho, lp)
    if light.kind == "sun":
        a = float(light.theta)
        w = -np.asarray(light.direction, dtype=np.float64).reshape(3)
        c_max = _angle_of(q, [np.full(len(t), w[0]), np.full(len(t), w[1]),
                              np.full(len(t), w[2])]) + turn_p
        return outside & (c_max + a < b_min * (1.0 - SLACK) - 1e-12)
    s = np.asarray(light.center, dtype=np.float64).reshape(3)
    rs = float(light.radius)
    if is_emitter(light):      # with normals physical sees the true emitter: bound it whole
        rs = max(rs, bounding_radius(light))
    v = _columns(s, t)
    ls = length_of(*v)
    a_max = _asin_ratio(rs, ls - rho)
    c_max = _angle_of(q, v) + turn_p + _asin_ratio(rho, ls)
    nearer = (ls - rho) - (lp + rho) >= (rs + r) * (1.0 + SLACK)        # depth weight g1 = 1
    away = ls - rho > rs * (1.0 + SLACK) + 1e-300                       # x outside the light
    return outside & nearer & away & (c_max + a_max < b_min * (1.0 - SLACK) - 1e-12)


def physical_sphere_umbra(prim, light, t, rho, *, falloff: bool = False):
    """The ``physical`` test of the module docstring for a sphere occluder (else None).
    Written on coordinate columns (no (T, 3) temporaries): the planner calls it on every
    tile and sub-tile a sphere may shadow."""
    if prim.type != "sphere" or falloff:
        return None
    p = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)[0]
    r = float(np.asarray(prim.radii).reshape(-1)[0])
    t = np.asarray(t, dtype=np.float64).reshape(-1, 3)
    rho = np.asarray(rho, dtype=np.float64).reshape(-1)
    return _physical_test(p, r, light, t, rho)


def physical_sphere_umbra_many(prims, which, light, t, rho, falloff):
    """``physical_sphere_umbra`` of many primitives in one call (``Model.umbra_many``): ball i
    (t[i], rho[i]) against ``prims[which[i]]`` (False for non-spheres and ``falloff[j]``);
    the same arithmetic per ball as one primitive at a time, so the same answers."""
    sphere, p, r, _outer = _sphere_arrays(prims, which, falloff, False)
    ok = sphere & ~np.asarray(falloff, dtype=bool)[which]
    if not ok.any():
        return np.zeros(len(which), dtype=bool)
    t = np.asarray(t, dtype=np.float64).reshape(-1, 3)
    rho = np.asarray(rho, dtype=np.float64).reshape(-1)
    return ok & _physical_test(p, r, light, t, rho)


physical_sphere_umbra.many = physical_sphere_umbra_many


def _physical_reach(p, r, light, t, rho):
    """(T,) bool, False only where no ball centred in (t, rho) can pass ``_physical_test``:
    that test passing at a ball centred at t' implies c + a < b at t' itself (its bounds hold
    the values at the centre), and over (t, rho) c >= c(t) - asin(rho / |p - t|) -
    asin(rho / |s - t|), a >= asin(r_s / (|s - t| + rho)), b <= asin(r / (|p - t| - rho)).
    Sphere lights (suns and emitters: True everywhere), with a slack far above rounding."""
    if light.kind == "sun":
        return np.ones(len(t), dtype=bool)
    q = [p[..., 0] - t[:, 0], p[..., 1] - t[:, 1], p[..., 2] - t[:, 2]]
    lp = length_of(*q)
    s = np.asarray(light.center, dtype=np.float64).reshape(3)
    rs = float(light.radius)
    if is_emitter(light):
        rs = max(rs, bounding_radius(light))
    v = _columns(s, t)
    ls = length_of(*v)
    clear = (lp - rho > r * (1.0 + REACH_SLACK)) & (ls > rho * (1.0 + REACH_SLACK))
    b_max = _asin_ratio(r, lp - rho)
    c_min = _angle_of(q, v) - _asin_ratio(rho, lp) - _asin_ratio(rho, ls)
    a_min = _asin_ratio(rs, ls + rho)
    return ~(clear & (c_min + a_min > b_max * (1.0 + REACH_SLACK) + 1e-9))


def physical_sphere_reach_many(prims, which, light, t, rho, falloff):
    """``Model.umbra_reach`` of ``physical`` (``_physical_reach``; True for non-spheres)."""
    sphere, p, r, _outer = _sphere_arrays(prims, which, falloff, False)
    ok = sphere & ~np.asarray(falloff, dtype=bool)[which]
    t = np.asarray(t, dtype=np.float64).reshape(-1, 3)
    rho = np.asarray(rho, dtype=np.float64).reshape(-1)
    return ~ok | _physical_reach(p, r, light, t, rho)


physical_sphere_umbra.reach = physical_sphere_reach_many


def _spec_test(spec, p, r, r2, light, t, rho, which=None, groups=1):
    """The paper-family umbra test (T,) bool against spheres of centres ``p`` ((3,) or (T, 3))
    and radii ``r``, ``r2`` (floats or (T,)); ``which`` (T,) the ball's sphere among
    ``groups`` (for the degenerate light-at-the-centre check, per sphere), or None (one)."""
    p = np.asarray(p, dtype=np.float64)
    v = t - p
    if light.kind == "sun":
        w = np.asarray(light.direction, dtype=np.float64)
        w = w / length(w)
        along = dot(v, w)
        dist = length(v - along[:, None] * w)
        lo, hi = along - rho, along + rho
        ends = [spec.sun_borders(e, r, r2, float(light.theta)) for e in (lo, hi)]
        positive = lo > SLACK * (length(v) + rho + r)
        fine = True
    else:
        w = p - np.asarray(light.center, dtype=np.float64)
        big_d = length(w)
        rs = float(light.radius)
        reach = length(v) + rho
        if which is None:
            far = float(np.max(reach, initial=0.0))
        else:
            far = np.zeros(groups)
            np.maximum.at(far, which, reach)
            far = far[which]
        fine = big_d > 1e-9 * (r + rs + far)         # else the light is at the centre
        lam = dot(v, w) / (big_d * big_d)
        dist = length(v - lam[:, None] * w)
        lo, hi = lam - rho / big_d, lam + rho / big_d
        ends = [spec.sphere_borders(e, big_d, r, r2, rs) for e in (lo, hi)]
        positive = lo > SLACK * (length(v) + rho + r) / big_d
    border = np.broadcast_to(ends[0][0], dist.shape)     # pairwise: no (4, T) stack
    for b in (ends[0][1], ends[1][0], ends[1][1]):
        border = np.minimum(border, b)
    scale = length(v) + rho + r + r2
    return fine & positive & (dist + rho < border - SLACK * scale)


def _spec_reach(spec, p, r, r2, light, t, rho):
    """(T,) bool, False only where no ball centred in (t, rho) can pass ``_spec_test``: that
    test passing at t' implies lambda(t') > 0 and d(t') < min(d1, d2) at lambda(t'), and over
    (t, rho) lambda lies in [lo, hi] = lambda(t) -/+ rho / D, d >= d(t) - rho, and (the borders
    are affine in lambda) min(d1, d2) <= min(max(d1(lo), d1(hi)), max(d2(lo), d2(hi))).
    Sphere lights (suns: True everywhere)."""
    if light.kind == "sun":
        return np.ones(len(t), dtype=bool)
    v = t - p
    w = p - np.asarray(light.center, dtype=np.float64)
    big_d = length(w)
    rs = float(light.radius)
    lam = dot(v, w) / (big_d * big_d)
    dist = length(v - lam[:, None] * w)
    lo, hi = lam - rho / big_d, lam + rho / big_d
    (d1_lo, d2_lo), (d1_hi, d2_hi) = (spec.sphere_borders(e, big_d, r, r2, rs) for e in (lo, hi))
    top = np.minimum(np.maximum(d1_lo, d1_hi), np.maximum(d2_lo, d2_hi))
    scale = length(v) + rho + r + r2
    behind = hi < -REACH_SLACK * scale / big_d
    beyond = dist - rho > top + REACH_SLACK * scale
    return ~((big_d > 0) & (behind | beyond))


def spec_sphere_umbra(spec, prim, light, t, rho, *, falloff: bool = False):
    """The paper-family test of the module docstring for a sphere occluder (else None)."""
    if prim.type != "sphere":
        return None
    p = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)[0]
    r = float(np.asarray(prim.radii).reshape(-1)[0])
    r2 = float(np.asarray(prim.falloff_radii if falloff else prim.radii).reshape(-1)[0])
    t = np.asarray(t, dtype=np.float64).reshape(-1, 3)
    rho = np.asarray(rho, dtype=np.float64).reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return _spec_test(spec, p, r, r2, light, t, rho)


def spec_sphere_umbra_many(spec, prims, which, light, t, rho, falloff):
    """``spec_sphere_umbra`` of many primitives in one call (``Model.umbra_many``; False for
    non-spheres): the same arithmetic per ball as one primitive at a time."""
    sphere, p, r, r2 = _sphere_arrays(prims, which, falloff, True)
    if not sphere.any():
        return np.zeros(len(which), dtype=bool)
    t = np.asarray(t, dtype=np.float64).reshape(-1, 3)
    rho = np.asarray(rho, dtype=np.float64).reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return sphere & _spec_test(spec, p, r, r2, light, t, rho, which, len(prims))


def spec_sphere_reach_many(spec, prims, which, light, t, rho, falloff):
    """``Model.umbra_reach`` of the paper family (``_spec_reach``; True for non-spheres)."""
    sphere, p, r, r2 = _sphere_arrays(prims, which, falloff, True)
    t = np.asarray(t, dtype=np.float64).reshape(-1, 3)
    rho = np.asarray(rho, dtype=np.float64).reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return ~sphere | _spec_reach(spec, p, r, r2, light, t, rho)


def make_spec_umbra_fn(spec):
    """A Model.umbra_fn for ``spec`` (see spec_sphere_umbra)."""

    def umbra_fn(prim, light, t, rho, *, falloff: bool = False):
        return spec_sphere_umbra(spec, prim, light, t, rho, falloff=falloff)

    def many(prims, which, light, t, rho, falloff):
        return spec_sphere_umbra_many(spec, prims, which, light, t, rho, falloff)

    def reach(prims, which, light, t, rho, falloff):
        return spec_sphere_reach_many(spec, prims, which, light, t, rho, falloff)

    umbra_fn.many = many
    umbra_fn.reach = reach
    return umbra_fn
