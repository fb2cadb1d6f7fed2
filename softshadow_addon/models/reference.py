"""The ``reference`` model: numerical integration over the light with exact ray tests.

The yardstick of the other models (docs/method.md, "reference"). 0 = lit, 1 = umbra; world
units, radians. F is the fraction of the light, measured in solid angle seen from x, whose
rays from x are blocked before they reach the light:

- sphere light: directions uniform in the solid angle of the light's cap seen from x; each ray
  ends where it meets the light sphere;
- sun: directions uniform in the cone of half-angle theta about -direction; rays are infinite;
- area light (``ModelLight.emitter`` "rectangle" or "ellipse"): points uniform in the emitter's
  area, weighted by cos(emitter angle) / distance^2 (the solid angle each point stands for);
  the emitter emits to its ``emitter_normal`` side only (no light behind it: 0).

With receiver normals n (``normals=``), each sample's weight is also multiplied by
max(0, n . dir) and the weights renormalised: the cosine-weighted (irradiance) fraction
1 - E_occluded / E_unoccluded of a Lambertian receiver, the light below the horizon left out
(all of it below: 0). Without normals: the solid-angle fraction.

Samples: a stratified, jittered sqrt(N) x sqrt(N) grid (n = max(1, round(sqrt(samples))), so
n^2 samples) mapped to the light by an area-preserving map; the jitter comes from a fixed seed
(``SEED``), the same pattern for every point, so results are deterministic and chunk-independent.

Ray tests are exact against the primitives' true shapes (``hull.py``: ball, cone-sphere = hull of
two balls, hull of three balls): the segment from x to the light point meets the convex shape K
iff the line's closest-approach ball at parameter s* overlaps the line with 0 <= s* <= t_light,
or the light point lies in K (x in K gives 1).

``joint_density(prims, light, x, samples, blend)``: blend None / "union" / "max" / "multiply":
a ray is blocked if any primitive blocks it (the true union). blend "sum" / "smooth": the ray is
marched against the soft-object isosurface: each primitive's Wyvill field
C(z) = 1 - 4/9 z^6 + 17/9 z^4 - 22/9 z^2 (z < 1, else 0) with z = 1/2 + phi_half(y) / Rbar,
phi_half the clearance of y from the primitive's hull with radii R/2 (R the falloff radii) and
Rbar their mean (for a sphere, z = |y - p| / R exactly); the fields combine by the blend's rule
(compose.py: sum, or the smooth max) and the surface is the 0.5 level: a lone primitive's
surface sits at its radius when R = 2 x radius.
"""

from __future__ import annotations

import numpy as np

from .. import compose
from .. import vectors as vec
from .caps import one_minus_cos
from .contract import Model
from .hull import capsule_min, point_phi, triangle_line_candidates
from .soft_objects import wyvill
from .surface import to_surface

SEED = 19990611
#: ray x sample elements per chunk (bounds memory)
CHUNK_ELEMENTS = 1 << 20
#: samples along a ray when marching an isosurface, then a golden-section refinement
MARCH_STEPS = 48
REFINE_STEPS = 24
ISO = 0.5


def _grid(samples: int) -> np.ndarray:
    """(n^2, 2) jittered stratified points in [0, 1)^2 from the fixed seed."""
    n = max(1, int(round(np.sqrt(max(int(samples), 1)))))
    rng = np.random.default_rng(SEED)
    i, k = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    jit = rng.random((n, n, 2))
    u = np.stack([(i + jit[..., 0]) / n, (k + jit[..., 1]) / n], axis=-1)
    return u.reshape(-1, 2)


def _basis(axis):
    helper = np.where((np.abs(axis[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    e1 = np.cross(helper, axis)
    e1 = e1 / vec.length(e1)[:, None]
    return e1, np.cross(axis, e1)


def _cap_dirs(axis, omc_a, u):
    """Directions (n, S, 3) uniform in solid angle in the cap (axis (n, 3), 1 - cos a (n,))."""
    s2 = np.clip(0.5 * u[None, :, 0] * omc_a[:, None], 0.0, 1.0)   # sin^2(rho / 2)
    phi = 2.0 * np.pi * u[None, :, 1]
    e1, e2 = _basis(axis)
    sr = 2.0 * np.sqrt(s2 * (1.0 - s2))                # sin rho, cos rho = 1 - 2 sin^2(rho / 2)
    return ((1.0 - 2.0 * s2)[..., None] * axis[:, None, :]
            + (sr * np.cos(phi))[..., None] * e1[:, None, :]
            + (sr * np.sin(phi))[..., None] * e2[:, None, :])


def light_samples(light, x, u):
    """Rays for points x (n, 3) and grid u (S, 2): (dirs (n, S, 3) unit, tl (n, S) distance to
    the light point (inf for a sun), weights (n, S) summing to 1 per point, or 0 where the point
    gets no light)."""
    n = len(x)
    if light.kind == "sun":
        axis = np.broadcast_to(-np.asarray(light.direction, dtype=np.float64), (n, 3)).copy()
        omc = np.full(n, 2.0 * np.sin(0.5 * float(light.theta)) ** 2)
        dirs = _cap_dirs(axis, omc, u)
        return dirs, np.full(dirs.shape[:2], np.inf), np.full(dirs.shape[:2], 1.0 / len(u))
    center = np.asarray(light.center, dtype=np.float64)
    if light.emitter in ("rectangle", "ellipse") and light.emitter_axes is not None:
        ax = np.asarray(light.emitter_axes, dtype=np.float64)
        hs = np.asarray(light.emitter_half_sizes, dtype=np.float64)
        if light.emitter == "rectangle":
            pu, pv = 2.0 * u[:, 0] - 1.0, 2.0 * u[:, 1] - 1.0
        else:
            rho, phi = np.sqrt(u[:, 0]), 2.0 * np.pi * u[:, 1]
            pu, pv = rho * np.cos(phi), rho * np.sin(phi)
        pts = center + (pu * hs[0])[:, None] * ax[0] + (pv * hs[1])[:, None] * ax[1]   # (S, 3)
        rel = pts[None, :, :] - x[:, None, :]
        tl = vec.length(rel)
        dirs = rel / np.where(tl > 0, tl, 1.0)[..., None]
        cos_l = -vec.dot(dirs, np.asarray(light.emitter_normal, dtype=np.float64))
        w = np.where(cos_l > 0, cos_l, 0.0) / np.where(tl > 0, tl * tl, np.inf)
        tot = w.sum(axis=1, keepdims=True)
        return dirs, tl, np.where(tot > 0, w / np.where(tot > 0, tot, 1.0), 0.0)
    sx = center - x
    ls = vec.length(sx)
    rs = float(light.radius)
    axis = vec.safe_normalize(sx, fallback=(0.0, 0.0, 1.0))
    k = np.where(ls > rs, rs / np.where(ls > 0, ls, 1.0), 1.0)
    dirs = _cap_dirs(axis, one_minus_cos(k), u)
    b = vec.dot(dirs, sx[:, None, :])
    disc = np.maximum(b * b - (ls * ls - rs * rs)[:, None], 0.0)
    outside = (ls > rs)[:, None]
    tl = np.where(outside, b - np.sqrt(disc), b + np.sqrt(disc))
    return dirs, np.maximum(tl, 0.0), np.full(dirs.shape[:2], 1.0 / len(u))


def _balls(prim_type, c, r, dirs):
    """Candidate (ball centre, ball radius, phi) of the line problem for the rays dirs."""
    if prim_type == "sphere":
        cb = np.broadcast_to(c[0], dirs.shape)
        p = cb - vec.dot(cb, dirs)[..., None] * dirs
        return [(cb, np.full(dirs.shape[:2], r[0]), vec.length(p) - r[0])]
    if prim_type == "segment":
        t, phi = capsule_min(c[0], c[1], r[0], r[1], dirs)
        return [(c[0] + t[..., None] * (c[1] - c[0]), r[0] + t * (r[1] - r[0]), phi)]
    return triangle_line_candidates(c, r, dirs)


def ray_blocked(prim_type, c, r, dirs, tl) -> np.ndarray:
    """(n, S) bool: the ray from x along dirs meets the primitive before distance tl.

    c (k, n, 1, 3) centres relative to x, r (k,) radii, dirs (n, S, 3) unit, tl (n, S)."""
    hit = np.zeros(dirs.shape[:2], dtype=bool)
    any_line = np.zeros(dirs.shape[:2], dtype=bool)
    for cb, _rb, phi in _balls(prim_type, c, r, dirs):
        s = vec.dot(cb, dirs)
        line = phi <= 0
        any_line |= line
        hit |= line & (s >= 0) & (s <= tl)
    check = any_line & ~hit & np.isfinite(tl)
    if np.any(check):
        idx = np.nonzero(check)
        y = dirs[idx] * tl[idx][:, None]                           # light points relative to x
        cy = np.stack([np.broadcast_to(ci, dirs.shape)[idx] for ci in c]) - y
        hit[idx] = point_phi(prim_type, cy, r) <= 0
    return hit


def _rel(prim, x):
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    return pts[:, None, None, :] - x[None, :, None, :]


def _chunks(n, per_point):
    step = max(1, CHUNK_ELEMENTS // max(per_point, 1))
    for lo in range(0, n, step):
        yield slice(lo, min(n, lo + step))


def _toward_light(light, x):
    if light.kind == "sun":
        return np.broadcast_to(-np.asarray(light.direction, dtype=np.float64), np.shape(x))
    return vec.safe_normalize(np.asarray(light.center, dtype=np.float64) - x,
                              fallback=(0.0, 0.0, 1.0))


def _out_of_union(prims, light, xs):
    """xs with receivers inside a primitive moved onto its surface (models/surface.py); twice
    over the set, since leaving one primitive can enter an overlapping one."""
    for _ in range(2):
        for prim in prims:
            pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
            r = np.asarray(prim.radii, dtype=np.float64).reshape(-1)
            rel = pts - pts[0]  # relative coordinates: nothing rounds far from the origin
            xs = pts[0] + to_surface(lambda y, rel=rel, r=r, prim=prim:
                                     point_phi(prim.type, rel[:, None, :] - y[None], r),
                                     xs - pts[0], float(np.max(r)), _toward_light(light, xs))
    return xs


def cosine_weights(w, dirs, normals):
    """The samples' weights (n, S) times max(0, n . dir), renormalised per point to sum 1 (the
    cosine-weighted fraction of a Lambertian receiver); rows with nothing above the horizon get
    0 weights. ``normals`` None: ``w`` unchanged."""
    if normals is None:
        return w
    cw = w * np.maximum(vec.dot(dirs, np.asarray(normals)[:, None, :]), 0.0)
    tot = cw.sum(axis=1, keepdims=True)
    return np.where(tot > 0, cw / np.where(tot > 0, tot, 1.0), 0.0)


def _union_chunk(prims, light, xs, u, normals=None):
    xs = _out_of_union(prims, light, xs)
    dirs, tl, w = light_samples(light, xs, u)
    w = cosine_weights(w, dirs, normals)
    blocked = np.zeros(dirs.shape[:2], dtype=bool)
    inside = np.zeros(len(xs), dtype=bool)
    for prim in prims:
        c = _rel(prim, xs)
        r = np.asarray(prim.radii, dtype=np.float64).reshape(-1)
        inside |= point_phi(prim.type, c[:, :, 0, :], r) <= 0
        todo = ~blocked
        if np.any(todo):
            blocked |= ray_blocked(prim.type, c, r, dirs, tl) & todo
    return np.where(inside, 1.0, np.sum(w * blocked, axis=1))


# ---- soft-object fields --------------------------------------------------------------------

def field(prim, y) -> np.ndarray:
    """Field (...) of one primitive at points y (..., 3) (module docstring)."""
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    big_r = np.asarray(prim.falloff_radii, dtype=np.float64).reshape(-1)
    c = np.stack([p - y for p in pts])
    phi_half = point_phi(prim.type, c, 0.5 * big_r)
    rbar = float(np.mean(big_r))
    if not rbar > 0:
        return np.zeros(np.shape(phi_half))            # a zero falloff radius: no field
    return wyvill(0.5 + phi_half / rbar)


def _support(prim):
    """Bounding ball (centre, radius) of the field's support."""
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    cen = pts.mean(axis=0)
    rad = float(np.max(vec.length(pts - cen)) + np.max(prim.falloff_radii))
    return cen, rad


def _blend_field(prims, blend, y):
    return compose.fold(blend, [field(p, y) for p in prims])


def _blend_chunk(prims, light, xs, u, blend, normals=None):
    scale = max(float(np.max(p.falloff_radii)) for p in prims)
    if scale > 0:  # receivers inside the blended surface are read on it (models/surface.py)
        o = np.asarray(prims[0].points, dtype=np.float64).reshape(-1, 3)[0]
        xs = o + to_surface(lambda y: ISO - _blend_field(prims, blend, y + o), xs - o, scale,
                            _toward_light(light, xs))
    dirs, tl, w = light_samples(light, xs, u)
    w = cosine_weights(w, dirs, normals)
    lo = np.full(dirs.shape[:2], np.inf)
    hi = np.full(dirs.shape[:2], -np.inf)
    for prim in prims:
        cen, rad = _support(prim)
        cr = cen - xs
        b = vec.dot(dirs, cr[:, None, :])
        disc = b * b - (vec.dot(cr, cr) - rad * rad)[:, None]
        ok = disc > 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        lo = np.where(ok, np.minimum(lo, b - sq), lo)
        hi = np.where(ok, np.maximum(hi, b + sq), hi)
    lo = np.maximum(lo, 0.0)
    hi = np.minimum(hi, tl)
    live = hi > lo
    blocked = np.zeros(dirs.shape[:2], dtype=bool)
    if np.any(live):
        idx = np.nonzero(live)
        d = dirs[idx]
        org = xs[idx[0]]
        a0, a1 = lo[idx], hi[idx]
        frac = (np.arange(MARCH_STEPS) + 0.5) / MARCH_STEPS
        ts = a0[:, None] + (a1 - a0)[:, None] * frac[None, :]
        vals = _blend_field(prims, blend, org[:, None, :] + ts[..., None] * d[:, None, :])
        best = np.argmax(vals, axis=1)
        top = vals[np.arange(len(best)), best]
        step = (a1 - a0) / MARCH_STEPS
        centre = ts[np.arange(len(best)), best]
        left = np.maximum(centre - step, a0)   # stay on the ray's live span: before it lies x's
        right = np.minimum(centre + step, a1)  # own inside (a receiver read on the surface)
        gr = 0.5 * (np.sqrt(5.0) - 1.0)
        for _ in range(REFINE_STEPS):
            m1 = right - gr * (right - left)
            m2 = left + gr * (right - left)
            f1 = _blend_field(prims, blend, org + m1[:, None] * d)
            f2 = _blend_field(prims, blend, org + m2[:, None] * d)
            top = np.maximum(top, np.maximum(f1, f2))
            go_left = f1 > f2
            right = np.where(go_left, m2, right)
            left = np.where(go_left, left, m1)
        blocked[idx] = top >= ISO
    inside = _blend_field(prims, blend, xs) >= ISO
    return np.where(inside, 1.0, np.sum(w * blocked, axis=1))


# ---- the Model -------------------------------------------------------------------------------

def joint_density(prims, light, x, *, samples: int = 256, blend: str | None = None,
                  normals=None):
    """(N,) density of the set ``prims`` at x (module docstring for ``blend``); with ``normals``
    (N, 3) unit, the cosine-weighted fraction (module docstring)."""
    x = vec.as_points(x)
    prims = list(prims)
    out = np.zeros(len(x))
    if len(x) == 0 or not prims:
        return out
    u = _grid(samples)
    march = blend in ("sum", "smooth")
    per_point = len(u) * (MARCH_STEPS * len(prims) if march else 4)
    for sl in _chunks(len(x), per_point):
        ns = None if normals is None else np.asarray(normals, dtype=np.float64)[sl]
        if march:
            out[sl] = _blend_chunk(prims, light, x[sl], u, blend, ns)
        else:
            out[sl] = _union_chunk(prims, light, x[sl], u, ns)
    return np.clip(np.nan_to_num(out, nan=0.0), 0.0, 1.0)


def density(prim, light, x, *, samples: int = 256, falloff: bool = False,
            normals=None) -> np.ndarray:
    """Model.density_fn of ``reference``: one primitive's exact shape (``falloff=True``: the
    primitive's own soft-object isosurface, which is its shape when R = 2 x radius)."""
    return joint_density([prim], light, x, samples=samples, blend="sum" if falloff else None,
                         normals=normals)


MODEL = Model("reference", density, joint=True, joint_fn=joint_density, takes_normals=True,
              description="numerical integration over the light with exact ray tests "
                          "(--samples N)")
