"""The ``physical`` model: the occluded fraction of the light's solid angle (docs/method.md).

0 = lit, 1 = umbra; world units, radians. What the light is, seen from a receiver x:

- sphere light (centre s, radius r_s): the cap of angular radius a = asin(r_s / |s - x|) about
  s - x (a = pi/2 for x inside the light);
- sun (unit travel direction d, half-angle theta): the cap of radius theta about -d.

Occluders:

- **sphere**: exact cap-cap intersection (``caps.cap_fraction``), antumbra included.
- **segment / triangle**: a quadrature over the light (hull_cells.py, hull_cover.py): the light
  cut into ``hull_cells.QUAD_POINTS`` cells that tile it, each covered by the fraction of it
  the primitive's silhouette leaves on the near side of a straight edge at the signed angular
  distance of the cell's centre (the ball of the hull closest to the cell's ray, closed form),
  antialiased over the cell's own parallelogram; the density is the cells' weighted coverage.
  Several segments and triangles (and balls) shadowing one point partly are combined cell by
  cell (``hull_union.union_density``, through accumulate.py).
- x inside the occluder: read on its surface (``models/surface.py``): the part of the light
  behind the tangent plane there, so a primitive's own lit side stays lit.
- Depth: the cap-cap picture assumes the occluder lies between x and the light. For a sphere
  light each ball (the sphere, or the ball a quadrature cell sees) is weighted by
  g = max(g1, g2), g1 = clip(((L_s + r_s) - (L_p - r)) / (2 (r_s + r)), 0, 1) (1 when the ball
  is wholly nearer than the light, 0 when wholly beyond it, linear in between: continuous) and
  g2 = clip((r - |s - p|) / r_s, 0, 1) (1 when the light is inside the ball). Suns: g = 1 (an
  occluder in front of x along -d is always between x and the sun; one behind x is not seen by
  the cap picture at all, exactly).

``falloff=True`` (blend groups, paper section 5): the primitive is read as a solid core of its
radii with a semi-transparent halo out to its falloff radii R. At radius r + u (R - r), u in
[0, 1], the halo's opacity is o(u) = min(1, 2 C(1/2 + u/2)), C Wyvill's soft-object field
(o = 1 at the core, 0 at R; with R = 2 r this is exactly 2 x the primitive's field, so the
opacities of a sum-blend group reach 1 where the blended field reaches the iso-value 0.5).
A ray's opacity is that of its closest approach, so the halo's shadow is the layer-cake
average of the densities of the hulls of radii r + u (R - r) over the opacity levels: the mean
over ``FALLOFF_NODES`` = 4 levels (j + 1/2) / 4, at the radii where o takes those levels
(``falloff_nodes``). The umbra stays the core's; the penumbra widens with R, as in the paper.
"""

from __future__ import annotations

import numpy as np

from .. import vectors as vec
from ..lights import above_horizon
from ..vectors import cross, dot, length, length_of
from . import area
from .caps import cap_fraction, one_minus_cos
from .contract import Model
from .hull import point_phi
from .hull_bound import classify, maybe_inside
from .hull_cover import hull_solve
from .hull_union import CellRecord, fold
from .irradiance import cap, cosine_fraction, light_above
from .soft_objects import wyvill
from .surface import surface_normals
from .umbra import physical_sphere_umbra

#: opacity levels of the halo for falloff=True
FALLOFF_NODES = 4
#: points per chunk: keeps the working arrays in cache (measured: 4x faster than one pass over
#: 2e6 points); hulls chunk their (points, cells) arrays themselves (hull_cover.CHUNK)
CHUNK = 16384
#: sin of a light's angular radius below which, wholly above the horizon, the solid-angle
#: fraction stands for the cosine-weighted one (they differ by O(a) < 1e-5 there)
TINY_LIGHT = 1e-5


def _angle(u, v):
    """Angle (radians, [0, pi]) between u and v (..., 3): atan2(|u x v|, u.v), never acos."""
    return np.arctan2(length(cross(u, v)), dot(u, v))


def light_cap(light, x):
    """The light seen from x (N, 3): (axis (N, 3) unit towards the light, a (N,) angular radius,
    1 - cos a (N,), sx (N, 3) light centre relative to x (None for a sun), rs)."""
    n = len(x)
    if light.kind == "sun":
        axis = np.broadcast_to(-np.asarray(light.direction, dtype=np.float64), (n, 3))
        a = np.full(n, float(light.theta))
        return axis, a, 2.0 * np.sin(0.5 * a) ** 2, None, 0.0
    sx = np.asarray(light.center, dtype=np.float64) - x
    ls = length(sx)
    rs = float(light.radius)
    axis = vec.safe_normalize(sx, fallback=(0.0, 0.0, 1.0))
    k = np.where(ls > rs, rs / np.where(ls > 0, ls, 1.0), 1.0)
    a = np.arcsin(np.clip(k, 0.0, 1.0))
    return axis, a, one_minus_cos(k), sx, rs


def depth_weight(sx, rs, ball_c, ball_r):
    """g = max(g1, g2) (...) in [0, 1] of the module docstring: how much a ball (centre ball_c
    (..., 3) relative to x, radius ball_r) counts as lying between x and a sphere light whose
    centre is sx (..., 3) relative to x with radius rs. sx None (a sun): 1."""
    if sx is None:
        return np.ones(np.shape(ball_r))
    ls = length(sx)
    lp = length(ball_c)
    g1 = np.clip(((ls + rs) - (lp - ball_r)) / np.maximum(2.0 * (rs + ball_r), 1e-300), 0.0, 1.0)
    dsp = length(sx - ball_c)
    g2 = np.clip((ball_r - dsp) / np.maximum(rs, 1e-12 * np.abs(ball_r) + 1e-300), 0.0, 1.0)
    return np.maximum(g1, g2)


def sphere_density(center, r, light, x, normals=None):
    """Exact occluded solid-angle fraction (N,) of a ball (centre (3,), radius r > 0) at x; with
    unit ``normals`` (N, 3), the exact cosine-weighted fraction (module docstring).

    Written on coordinate columns (no (N, 3) reductions): this is the default model's hot path.
    """
    return _sphere_density(center, r, light, x, normals)[0]


def _cosine_partial(f, light_axis, ka, omc_a, occ_axis, kb, omc_b, normals):
    """``f`` (N,), the cap-cap fraction, with its partial values (0 < f < 1) replaced by the
    exact cosine-weighted fraction (irradiance.cosine_fraction: light, horizon, occluder caps).
    0 and 1 stay as they are (no overlap; the light wholly hidden, horizon or not), and so does
    a light below TINY_LIGHT radians wholly above the horizon (there the two fractions differ
    by O(a) and the boundary integral would cancel digits)."""
    above = light_above(normals, light_axis, ka)
    sel = np.flatnonzero((f > 0.0) & (f < 1.0) & ~((ka < TINY_LIGHT) & above))
    if sel.size == 0:
        return f
    out = f.copy()
    if sel.size == len(f):
        light = cap(light_axis, ka, omc_a)
        out[:] = cosine_fraction(normals, light, [cap(occ_axis, kb, omc_b)], above)
        return out
    light = cap(light_axis[sel], ka[sel], omc_a[sel])
    out[sel] = cosine_fraction(normals[sel], light, [cap(occ_axis[sel], kb[sel], omc_b[sel])],
                               above[sel])
    return out


def _sphere_density(center, r, light, x, normals=None):
    """(sphere_density, |center - x|) (both (N,)): the distance tells the caller who is inside.
    One sphere: ``_sphere_columns`` with its centre, radius and weight g2 at every point."""
    center = np.asarray(center, dtype=np.float64).reshape(1, 3)
    cx, cy, cz = (float(v) for v in center[0])
    g2 = float(_light_inside(center, np.array([float(r)]), light)[0])
    return _sphere_columns(cx, cy, cz, r, g2, light, x, normals)


def _light_inside(centers, radii, light) -> np.ndarray:
    """g2 (B,) of the module docstring for balls (centres (B, 3), radii (B,)): how far a sphere
    light's centre lies inside each ball, 0 (outside) .. 1 (a light radius deep); 0 for a
    sun."""
    if light.kind == "sun":
        return np.zeros(len(radii))
    rs = float(light.radius)
    dsp = length(np.asarray(light.center, dtype=np.float64) - centers)
    return np.minimum(np.maximum((radii - dsp) / np.maximum(rs, 1e-12 * radii + 1e-300), 0.0),
                      1.0)


def _sphere_columns(cx, cy, cz, r, g2, light, x, normals=None):
    """(sphere_density, |centre - x|) (both (N,)) with a sphere per point: centre columns
    cx, cy, cz (N,), radii r (N,) and the light-inside-the-ball weight g2 (N,) of each point's
    sphere, or scalars for one sphere at every point (``_sphere_density``); with normals an
    area light is its true emitter: first its bounding cap (area.py)."""
    emitter = normals is not None and area.is_emitter(light)
    vx, vy, vz = cx - x[:, 0], cy - x[:, 1], cz - x[:, 2]      # occluder centre - x
    lp = length_of(vx, vy, vz)
    if light.kind == "sun":
        ax, ay, az = (-float(v) for v in np.asarray(light.direction).reshape(3))
        a = float(light.theta)
        omc_a = 2.0 * np.sin(0.5 * a) ** 2
    else:
        sxc, syc, szc = (float(v) for v in np.asarray(light.center).reshape(3))
        ax, ay, az = sxc - x[:, 0], syc - x[:, 1], szc - x[:, 2]   # light centre - x
        ls = length_of(ax, ay, az)
        rs = float(light.radius)
        rc = area.bounding_radius(light) if emitter else rs
        ka = np.where(ls > rc, rc / np.where(ls > 0, ls, 1.0), 1.0)
        a = np.arcsin(ka)
        omc_a = one_minus_cos(ka)
    crx, cry, crz = vy * az - vz * ay, vz * ax - vx * az, vx * ay - vy * ax
    c = np.arctan2(length_of(crx, cry, crz), vx * ax + vy * ay + vz * az)
    kb = np.minimum(r / np.where(lp > 0, lp, 1.0), 1.0)
    omc_b = one_minus_cos(kb)
    f = cap_fraction(a, np.arcsin(kb), c, omc_a, omc_b)
    if normals is not None:
        sel = np.flatnonzero((f > 0.0) & (f < 1.0))     # only the partial ones change
        if sel.size:
            m = sel.size
            if light.kind == "sun":
                l_axis = np.broadcast_to([ax, ay, az], (m, 3))
                ka_s, omc_s = np.full(m, np.sin(a)), np.full(m, omc_a)
            else:
                l_axis = (np.stack([ax[sel], ay[sel], az[sel]], axis=1)
                          / np.where(ls[sel] > 0, ls[sel], 1.0)[:, None])
                ka_s, omc_s = ka[sel], omc_a[sel]
            o_axis = (np.stack([vx[sel], vy[sel], vz[sel]], axis=1)
                      / np.where(lp[sel] > 0, lp[sel], 1.0)[:, None])
            if emitter:
                f[sel] = area.sphere_fraction(light, x[sel], normals[sel], o_axis, kb[sel],
                                              omc_b[sel], f[sel])
            else:
                f[sel] = _cosine_partial(f[sel], l_axis, ka_s, omc_s, o_axis, kb[sel],
                                         omc_b[sel], normals[sel])
    if light.kind != "sun":
        g1 = np.clip(((ls + rs) - (lp - r)) / np.maximum(2.0 * (rs + r), 1e-300), 0.0, 1.0)
        f = f * np.maximum(g1, g2)
    return np.where(lp <= r, 1.0, f), lp


def sphere_density_many(prims, which, light, x, falloff, normals=None):
    """``density`` of sphere ``prims[which[k]]`` at x[k] (x (n, 3), ``falloff`` (P,) bool,
    ``normals`` (n, 3) unit or zero rows or None) for every k in one call, or None where this
    kernel does not apply (non-spheres, falloff radii): the same values as one primitive at a
    time (``Model.density_many``), an area light's true emitter included."""
    from .umbra import sphere_table

    which = np.asarray(which, dtype=np.int64)
    sphere, centers, radii, _outer = sphere_table(prims)
    if not np.all(sphere[which]) or np.any(np.asarray(falloff, dtype=bool)[which]):
        return None
    x = vec.as_points(x)
    if normals is not None:
        normals = vec.as_points(normals)
        n0, n1, n2 = normals[:, 0], normals[:, 1], normals[:, 2]
        has = n0 * n0 + n1 * n1 + n2 * n2 > 0.0      # Model._split's rule
        if not has.all():
            out = np.zeros(len(x))
            for rows, nrm in ((np.flatnonzero(~has), None), (np.flatnonzero(has), normals)):
                if rows.size:
                    out[rows] = sphere_density_many(prims, which[rows], light, x[rows], falloff,
                                                    None if nrm is None else nrm[rows])
            return out
    g2_all = _light_inside(centers, radii, light)
    cols = [centers[:, i][which] for i in range(3)]
    r = radii[which]
    f = np.empty(len(x))
    inside = np.empty(len(x), dtype=bool)
    for lo in range(0, len(x), CHUNK):
        s = slice(lo, lo + CHUNK)
        f[s], lp = _sphere_columns(cols[0][s], cols[1][s], cols[2][s], r[s], g2_all[which[s]],
                                   light, x[s], None if normals is None else normals[s])
        inside[s] = lp < r[s]
    if np.any(inside):      # read on the surface, per sphere (as _sphere_at_radii)
        zero = np.zeros((1, 1, 3))
        for j in np.unique(which[inside]):
            sel = np.flatnonzero(inside & (which == j))
            rj = float(radii[j])
            _all, surface = surface_normals(
                lambda y, rj=rj: point_phi("sphere", zero - y[None], [rj]), x[sel] - centers[j],
                rj)
            f[sel] = half_space_density(light, x[sel], surface,
                                        None if normals is None else normals[sel])
    if normals is not None:
        pos = np.flatnonzero(f >= 1.0)
        if pos.size:
            f[pos[~above_horizon(light, x[pos], normals[pos])]] = 0.0
    return np.minimum(np.fmax(f, 0.0), 1.0)


def halo_opacity(u) -> np.ndarray:
    """Opacity o(u) = min(1, 2 C(1/2 + u/2)) of the falloff halo at relative radius u in [0, 1]
    (0 = the core's radius, 1 = the falloff radius); C is Wyvill's field of z = r / R."""
    z = 0.5 + 0.5 * np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    return np.clip(2.0 * wyvill(z), 0.0, 1.0)


def falloff_nodes(k: int = FALLOFF_NODES) -> np.ndarray:
    """Relative radii u_j (k,) where the halo's opacity is (j + 1/2) / k (bisection, 60 steps)."""
    level = (np.arange(k) + 0.5) / k
    lo, hi = np.zeros(k), np.ones(k)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        above = halo_opacity(mid) > level
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    return 0.5 * (lo + hi)


def _sphere_at_radii(p, r: float, light, x, normals=None):
    """``_density_at_radii`` of a sphere, with its inside test read off the distances the
    density computes anyway (|p - x| < r is the sphere's clearance < 0, bit for bit)."""
    f = np.empty(len(x))
    inside = np.empty(len(x), dtype=bool)
    for lo in range(0, len(x), CHUNK):
        f[lo:lo + CHUNK], lp = _sphere_density(p, r, light, x[lo:lo + CHUNK],
                                               None if normals is None else normals[lo:lo + CHUNK])
        inside[lo:lo + CHUNK] = lp < r
    if np.any(inside):
        sub = x[inside]
        zero = np.zeros((1, 1, 3))
        _all, surface = surface_normals(lambda y: point_phi("sphere", zero - y[None], [r]),
                                        sub - p, r)
        f[inside] = half_space_density(light, sub, surface,
                                       None if normals is None else normals[inside])
    return f


def _density_at_radii(prim, r, light, x, normals=None, cells=None, bounded=False):
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    if prim.type == "sphere":
        return _sphere_at_radii(pts[0], float(r[0]), light, x, normals)
    if prim.type in ("segment", "triangle"):
        return _hull_at_radii(prim, pts, np.asarray(r, dtype=np.float64), light, x, normals,
                              cells, bounded)
    raise ValueError(f"primitive {prim.name!r}: unknown type {prim.type!r}")


def _hull_at_radii(prim, pts, r, light, x, normals=None, cells=None, bounded=False):
    """A segment's or triangle's density (hull_cover.hull_solve), its cells' coverage kept in
    ``cells`` (a hull_union.CellRecord, or None) for the per-cell union. A receiver inside the
    occluder is read on its surface (models/surface.py): the exact fraction of the light behind
    the tangent plane there, which is what the density just outside tends to (relative
    coordinates: nothing rounds far from the origin); the clearance is computed only where the
    hull's bounding ball or plane does not already prove x outside (hull_bound.maybe_inside).
    ``bounded``: x are points ``hull_point_bounds`` left undecided (hull_solve's)."""
    rel = pts - pts[0]
    y = x - pts[0]

    def clearance(q):
        return point_phi(prim.type, rel[:, None, :] - q[None], r)

    inside = np.zeros(len(x), dtype=bool)
    touch = np.zeros(len(x), dtype=bool)          # clearance <= 0: 1 from the hull itself
    near = np.flatnonzero(maybe_inside(prim.type, rel, r, y))
    if near.size:
        phi = clearance(y[near])
        inside[near] = phi < 0.0
        touch[near] = phi <= 0.0
    f, (rows, cov) = hull_solve(prim.type, pts, r, light, x, normals, inside=touch,
                                bounded=bounded)
    if cells is not None:
        cells.keep(prim, light, len(x), rows, cov)
    if np.any(inside):
        _all, surface = surface_normals(clearance, y[inside], float(np.max(r)))
        f[inside] = half_space_density(light, x[inside], surface,
                                       None if normals is None else normals[inside])
    return f


def hull_point_bounds(prim, light, x, *, falloff: bool = False, normals=None):
    """Model.point_bounds of ``physical``: (zero, one) (N,) bool, True where a segment's or
    triangle's ``density`` at x (N, 3) is exactly 0, exactly 1. Both come from
    hull_bound.classify (the quadrature's value there), less the points that may lie inside the
    hull (their density is the surface's). With ``normals`` its "one" holds only where the whole
    light is above the horizon, so ``density`` keeps the 1 there. Both all False for spheres
    (the planner's tiles test those) and with falloff (a mean over radii)."""
    x = vec.as_points(x)
    none = np.zeros(len(x), dtype=bool)
    if falloff or prim.type not in ("segment", "triangle") or len(x) == 0:
        return none, none
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    r = np.asarray(prim.radii, dtype=np.float64).reshape(-1)
    zero, one = classify(prim.type, pts[:, None, :] - x[None], r, light, x, normals)
    at = np.flatnonzero(zero | one)
    if at.size:
        maybe = at[maybe_inside(prim.type, pts - pts[0], r, x[at] - pts[0])]
        zero[maybe] = one[maybe] = False
    return zero, one


def half_space_density(light, x, surface, normals=None):
    """Occluded fraction (N,) of the light at x (N, 3) by the half-space behind the plane
    through x with outward unit normal ``surface``: the cap-cap fraction with a hemisphere;
    with the receivers' unit ``normals``, the cosine-weighted fraction (the half-space is one
    more cap of radius pi/2, about -surface)."""
    axis, a, omc_a, _sx, _rs = light_cap(light, x)
    c = _angle(axis, -surface)
    f = cap_fraction(a, np.full(len(x), 0.5 * np.pi), c, omc_a, np.ones(len(x)))
    if normals is None or len(x) == 0:
        return f
    ones = np.ones(len(x))
    if area.is_emitter(light):     # the true emitter cut by the tangent plane (area.py)
        sx = np.asarray(light.center, dtype=np.float64) - x
        ls = length(sx)
        rc = area.bounding_radius(light)
        kc = np.where(ls > rc, rc / np.where(ls > 0, ls, 1.0), 1.0)
        f_bound = cap_fraction(np.arcsin(kc), np.full(len(x), 0.5 * np.pi),
                               _angle(sx, -surface), one_minus_cos(kc), ones)
        return area.sphere_fraction(light, x, normals, -surface, ones, ones, f_bound)
    return _cosine_partial(f, axis, np.sin(a), omc_a, -surface, ones, ones, normals)


def density(prim, light, x, *, samples: int = 0, falloff: bool = False,
            normals=None, cells=None, bounded: bool = False) -> np.ndarray:
    """Model.density_fn of ``physical`` (``samples`` is unused: the quadrature is fixed);
    ``normals`` (N, 3) unit: the irradiance fraction (module docstring); ``cells``: a
    hull_union.CellRecord that gets a hull's cell coverage (none with falloff), or None;
    ``bounded``: x are points that ``hull_point_bounds`` left undecided (not tested again)."""
    if cells is not None:
        cells.clear()
    x = vec.as_points(x)
    if len(x) == 0:
        return np.zeros(0)
    if normals is not None:
        normals = vec.as_points(normals)
    radii = np.asarray(prim.radii, dtype=np.float64).reshape(-1)
    if not falloff:
        f = _density_at_radii(prim, radii, light, x, normals, cells, bounded)
    else:
        fr = np.maximum(np.asarray(prim.falloff_radii, dtype=np.float64).reshape(-1), radii)
        f = np.mean([_density_at_radii(prim, radii + u * (fr - radii), light, x, normals)
                     for u in falloff_nodes()], axis=0)
    if normals is not None:         # nothing of the light above the horizon: E = 0, lit
        pos = np.flatnonzero(f >= 1.0)  # (partial values give 0 there already)
        if pos.size:
            f[pos[~above_horizon(light, x[pos], normals[pos])]] = 0.0
    return np.minimum(np.fmax(f, 0.0), 1.0)      # NaN -> 0 (fmax drops it), clipped to [0, 1]


def _union(centers, radii, light, x, members, fvals, normals=None):
    """Model.union of ``physical``: the exact union of balls' caps (models/union.py)."""
    from .union import sphere_union  # union.py reads light_cap from here
    return sphere_union(centers, radii, light, x, members, fvals, normals, tiny=TINY_LIGHT)


# blend_falloff=False: inside blend groups the section-5 halo measured 2.5x worse against the
# marched soft-object isosurface than the primitives' own radii (docs/method.md)
MODEL = Model("physical", density, blend_falloff=False, umbra_fn=physical_sphere_umbra,
              takes_normals=True, union_fn=_union, cell_record=CellRecord,
              point_bounds_fn=hull_point_bounds,
              description="occluded solid-angle fraction (irradiance fraction with normals): "
                          "exact for spheres, smooth quadrature for segments and triangles")
MODEL.hull_fold = fold    # segments and triangles combined per cell (accumulate.py)
density.many = sphere_density_many       # a chunk's spheres in one call (Model.density_many)
