"""Area lights as their real shapes for ``physical`` with normals (docs/method.md, "Area lights").

A Cycles area light is a one-sided Lambertian emitter of uniform radiance L: a receiver at x
with unit normal n gets E = L * integral over the emitter's solid angle of max(0, n . w) dw (the
emitter's own cosine is in the uniform radiance already), so its shadow density is the
cosine-weighted occluded fraction of the emitter's solid angle, the part above the horizon only.

- Seen from x in front of it, a rectangle is a convex spherical polygon (its four corners'
  directions joined by great arcs): the intersection of four great-circle caps, one per edge
  (the plane through x and the edge). The exact cosine-weighted area of polygon & horizon &
  occluder cap comes from the same boundary integral as for caps (irradiance.polygon_area;
  for one cap above the horizon, on coordinate columns and without sorting: area_columns.py).
- A disk or an ellipse is read as the inscribed-rotated regular polygon of ELLIPSE_EDGES edges
  with the ellipse's area (its vertices at sqrt(2 pi / (M sin(2 pi / M))) times the ellipse's
  radii); its bias against the true ellipse is measured in docs/method.md.
- Segment and triangle occluders: the quadrature cells are laid on the emitter itself (a grid
  of about QUAD_POINTS rectangles on a rectangle, a sunflower of squares on an ellipse), each
  weighted by its solid angle (area x emitter cosine / distance^2) times the receiver's mean
  cosine over it; each cell's half-axes on the emitter (``cells(..., with_axes=True)``) give its
  parallelogram of directions for the antialiased coverage (hull_cells.py).

Without normals the models keep reading an area light as the equal-area sphere light of
``lights.py`` (unchanged solid-angle results). The emitter's axes and half sizes are
``ModelLight.emitter_axes`` / ``emitter_half_sizes`` (from the scene's ``tangent``).
"""

from __future__ import annotations

import numpy as np

from ..vectors import dot
from . import area_columns as cols
from .irradiance import cap, horizon_cap, polygon_area, polygon_arrays

#: edges of the polygon that stands for a disk or an ellipse
ELLIPSE_EDGES = 16
#: cells laid on the emitter for segment and triangle occluders
QUAD_POINTS = 32
_GOLDEN = np.pi * (3.0 - np.sqrt(5.0))


def is_emitter(light) -> bool:
    """True for an area light's ModelLight (its true shape is known)."""
    return light.kind == "sphere" and light.emitter in ("rectangle", "ellipse") \
        and light.emitter_axes is not None


def _outline(light) -> np.ndarray:
    """(M, 2) outline in the emitter's (e1, e2) plane, in world units, ordered so that seen
    from the front (the side it emits to) the polygon is counter-clockwise on the sphere."""
    h = np.asarray(light.emitter_half_sizes, dtype=np.float64)
    if light.emitter == "rectangle":
        return np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]]) * h
    m = ELLIPSE_EDGES
    grow = np.sqrt(2.0 * np.pi / (m * np.sin(2.0 * np.pi / m)))    # area of the ellipse
    phi = -2.0 * np.pi * np.arange(m) / m
    return grow * np.stack([np.cos(phi), np.sin(phi)], axis=1) * h


def corners(light) -> np.ndarray:
    """(M, 3) world positions of the emitter's polygon (``_outline``)."""
    ax = np.asarray(light.emitter_axes, dtype=np.float64)
    out = _outline(light)
    return np.asarray(light.center, dtype=np.float64) + out[:, :1] * ax[0] + out[:, 1:] * ax[1]


def bounding_radius(light) -> float:
    """The radius of the ball about the emitter's centre that holds its polygon."""
    return float(np.max(np.hypot(*_outline(light).T)))


def polygon(light, x) -> np.ndarray:
    """(N, M, 3) unit directions from x (N, 3) to the emitter's corners."""
    rel = corners(light)[None, :, :] - x[:, None, :]
    return rel / np.sqrt(dot(rel, rel))[..., None]


def polygon_fraction(light, x, normals, occluders, verts=None, edges=None) -> np.ndarray:
    """Cosine-weighted occluded fraction (N,) of the emitter seen from x (N, 3) by the caps
    ``occluders`` (list of ``irradiance.cap``), only the part above the horizon of the unit
    ``normals`` counting (the horizon left out where every corner is above it); 0 where
    nothing of it is above. ``verts``, ``edges``: ``polygon(light, x)`` and
    ``irradiance.polygon_arrays(verts)`` when the caller has them."""
    verts = polygon(light, x) if verts is None else verts
    edges = polygon_arrays(verts) if edges is None else edges
    above = np.all(dot(verts, normals[:, None, :]) > 0.0, axis=1)
    out = np.zeros(len(x))
    for sel, with_h in ((np.flatnonzero(above), False), (np.flatnonzero(~above), True)):
        if sel.size == 0:
            continue
        whole = sel.size == len(x)
        ns = normals if whole else normals[sel]
        es = edges if whole else _rows(edges, sel)
        base = [horizon_cap(ns)] if with_h else []
        occ = occluders if whole else [(c[0][sel], c[1][sel], c[2][sel]) for c in occluders]
        den = polygon_area(ns, es, base)
        num = polygon_area(ns, es, base + occ)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[sel] = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return np.clip(np.nan_to_num(out, nan=0.0), 0.0, 1.0)


def _rows(poly, sel):
    """``irradiance.polygon_arrays`` output restricted to the rows ``sel``."""
    return tuple(a[sel] for a in poly)


def sphere_fraction(light, x, normals, occ_axis, kb, omc_b, f_bound) -> np.ndarray:
    """The occluded fraction (N,) of the emitter by a ball's cap (axis, sin, 1 - cos), given
    ``f_bound``, the cap-cap fraction of the emitter's bounding cap: 0 stays 0 (the ball misses
    the emitter), 1 stays 1 (it hides all of it). Of the rest, a cap wholly outside one edge's
    half-space misses the polygon (0), a cap (at most a hemisphere) holding every corner hides
    it (1); what is left is ``polygon_fraction``, on coordinate columns (area_columns.py) where
    every corner is above the horizon (the horizon left out: Lambert's formula over the clip
    by the one cap), by ``polygon_fraction`` itself where the horizon cuts the polygon."""
    out = f_bound.copy()
    sel = np.flatnonzero((f_bound > 0.0) & (f_bound < 1.0))
    if sel.size == 0:
        return out
    poly = cols.polygon(corners(light), cols.columns(x, sel))
    oc = cols.columns(occ_axis, sel)
    ks, omcs = np.take(kb, sel), np.take(omc_b, sel)
    along = (cols.cdot(poly.ring, oc), cols.cdot(poly.axes, oc))    # corners, edge axes . c
    misses = np.any(along[1] <= -ks, axis=0)
    covers = (omcs <= 1.0) & np.all(along[0][:-1] >= 1.0 - omcs, axis=0)
    out[sel[misses]] = 0.0
    out[sel[covers & ~misses]] = 1.0
    keep = np.flatnonzero(~(misses | covers))
    if keep.size == 0:
        return out
    if keep.size < sel.size:
        poly, oc = poly.take(keep), tuple(c[keep] for c in oc)
        ks, omcs, along = ks[keep], omcs[keep], tuple(a.take(keep, axis=1) for a in along)
    rest = sel[keep]
    ns = cols.columns(normals, rest)
    above = np.all(cols.cdot(poly.verts, ns) > 0.0, axis=0)
    f = np.zeros(rest.size)
    up = np.flatnonzero(above)
    if up.size:
        pu, nu, ou, ku, mu, au = ((poly, ns, oc, ks, omcs, along) if up.size == rest.size else
                                  (poly.take(up), tuple(c[up] for c in ns),
                                   tuple(c[up] for c in oc), ks[up], omcs[up],
                                   tuple(a.take(up, axis=1) for a in along)))
        facing = cols.cdot(pu.axes, nu)
        den = cols.lambert(nu, pu, facing)
        num = cols.cap_area(nu, pu, ou, ku, mu, facing, au)
        with np.errstate(divide="ignore", invalid="ignore"):
            f[up] = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    low = np.flatnonzero(~above)
    if low.size:
        sub = poly.take(low)
        verts = cols.rows(sub.verts, slice(None))
        edges = tuple(cols.rows(c, slice(None)) for c in (sub.axes, sub.verts, sub.frames(),
                                                           sub.lengths))
        f[low] = polygon_fraction(light, x[rest[low]], normals[rest[low]],
                                  [cap(cols.rows(oc, low), ks[low], omcs[low])], verts, edges)
    out[rest] = np.clip(np.nan_to_num(f, nan=0.0), 0.0, 1.0)
    return out


def _cell_layout(light, m: int = QUAD_POINTS):
    """The emitter's cells in its (e1, e2) plane: (pu, pv) (m,) centres, half sizes (du, dv)
    along e1 and e2 (world units; a sunflower cell is the square of its area), and the cell
    area. A rectangle: a grid of nu x nv cells near square; an ellipse: a sunflower."""
    h = np.asarray(light.emitter_half_sizes, dtype=np.float64)
    if light.emitter == "rectangle":
        nu = int(np.clip(round(np.sqrt(m * h[0] / max(h[1], 1e-300 + 1e-9 * h[0]))), 1, m))
        nv = max(1, int(round(m / nu)))
        gu = (np.arange(nu) + 0.5) / nu * 2.0 - 1.0
        gv = (np.arange(nv) + 0.5) / nv * 2.0 - 1.0
        pu, pv = (g.ravel() for g in np.meshgrid(gu * h[0], gv * h[1], indexing="ij"))
        return pu, pv, h[0] / nu, h[1] / nv, 4.0 * h[0] * h[1] / (nu * nv)
    j = np.arange(m, dtype=np.float64)
    rr = np.sqrt((j + 0.5) / m)
    pu, pv = rr * np.cos(j * _GOLDEN) * h[0], rr * np.sin(j * _GOLDEN) * h[1]
    area = np.pi * h[0] * h[1] / m
    return pu, pv, 0.5 * np.sqrt(area), 0.5 * np.sqrt(area), area


def cell_offsets(light, m: int = QUAD_POINTS) -> np.ndarray:
    """(m, 3) world offsets of the emitter's cell centres from the light's centre."""
    ax = np.asarray(light.emitter_axes, dtype=np.float64)
    pu, pv, _du, _dv, _area = _cell_layout(light, m)
    return pu[:, None] * ax[0] + pv[:, None] * ax[1]


def cells(light, x, m: int = QUAD_POINTS, with_axes: bool = False):
    """Quadrature cells on the emitter seen from x (N, 3): (dirs (N, m, 3) unit, h (N, m) each
    cell's angular radius (of the disk of its solid angle), solid angles (N, m); 0 for cells
    seen edge-on or from behind); ``with_axes``: and the cells' two half-axis vectors on the
    emitter ((m, 3) each, world units)."""
    ax = np.asarray(light.emitter_axes, dtype=np.float64)
    pu, pv, du, dv, area = _cell_layout(light, m)
    pts = np.asarray(light.center, dtype=np.float64) + pu[:, None] * ax[0] + pv[:, None] * ax[1]
    rel = pts[None, :, :] - x[:, None, :]
    dist2 = dot(rel, rel)
    dist = np.sqrt(dist2)
    dirs = rel / np.where(dist > 0, dist, 1.0)[..., None]
    cos_e = np.maximum(-dot(dirs, np.asarray(light.emitter_normal, dtype=np.float64)), 0.0)
    solid = area * cos_e / np.where(dist2 > 0, dist2, np.inf)
    h = np.sqrt(np.minimum(solid, np.pi) / np.pi)
    if not with_axes:
        return dirs, h, solid
    ones = np.ones((len(pu), 1))
    return dirs, h, solid, (du * ones * ax[0], dv * ones * ax[1])
