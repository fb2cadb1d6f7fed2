"""The per-cell union of segments, triangles and balls sharing a penumbra (``physical``).

Where two or more primitives of one set folded by ``max`` shadow a point partly and one of them
is a segment or a triangle, accumulate.py asks for their union in the light's cells (docs/method.md,
"A union, cell by cell"): per cell the largest coverage of the members (hull_cover.cover), so a
direction blocked by two primitives counts once; a member with the point inside it (its density
read on the surface, physical.py) folds in by max instead.

The members' cell coverages are those their own densities were computed from, handed over
explicitly: the caller that owns the Accumulator makes a ``CellRecord`` (``Model.cell_record``),
gives it to the density call (``cells=``), where ``physical`` keeps the hull's (rows, cov) in it,
keyed by the primitive, the light and the number of points, and then to ``Accumulator.add``,
which takes them with the partial densities; the union reuses them instead of computing them
again (a cell's coverage depends on the receiver, the light and the primitive only). Nothing is
kept at module level: two evaluations at once (threads, a re-entrant call) each have their own
record. Members without a recorded coverage (balls, a call split by receiver normals, a density
with falloff) are computed here as before.
"""

from __future__ import annotations

import numpy as np

from . import hull_cells
from .hull import point_phi
from .hull_cover import CHUNK, _fraction, cover


class CellRecord:
    """One density call's cell coverage, from the model (``keep``) to the accumulator
    (``take``): (primitive, light, n, rows, cov) or nothing. One per Accumulator (or per call);
    never shared between evaluations."""

    __slots__ = ("_last",)

    def __init__(self):
        self._last = None

    def clear(self) -> None:
        """Nothing recorded (a density call starts with this)."""
        self._last = None

    def keep(self, prim, light, n: int, rows, cov) -> None:
        """Keep the cell coverage ``cov`` (m, len(rows)) of ``prim`` at the receivers ``rows``
        of the n points of the density call being made (``cov`` None: keep nothing)."""
        self._last = None if cov is None else (prim, light, n, rows, cov)

    def take(self, prim, light, n: int, part):
        """The kept coverage (m, len(part)) at the call's points ``part`` (indices), with their
        columns (len(part),) (-1: not kept there), if the density call was ``prim``'s under
        ``light`` on n points; else None. The record is used up."""
        last, self._last = self._last, None
        if last is None or last[0] is not prim or last[1] is not light or last[2] != n:
            return None
        _p, _l, _n, rows, cov = last
        where = np.full(n, -1)
        where[rows] = np.arange(len(rows))
        at = where[part]
        have = at >= 0
        if not have.any():
            return None
        return np.take(cov, at[have], axis=1), np.where(have, np.cumsum(have) - 1, -1)


def _cap_fraction(cov):
    """hull_cover._fraction for cap cells without normals (weights 1/m, every receiver lit)."""
    m = cov.shape[0]
    f = np.minimum(np.sum(cov * np.full(cov.shape, 1.0 / m), axis=0), 1.0)
    return np.where(np.min(cov, axis=0) >= 1.0, 1.0, f)


def union_density(prims, light, x, members, fvals, normals=None, cols=None, covs=None):
    """The union (M,) at x (M, 3) of the primitives ``members`` (M, K) (indices into ``prims``,
    -1: none) whose own densities there are ``fvals`` (M, K): per cell the largest coverage of
    the members (module docstring). ``cols`` (M, K) the columns of ``covs`` (m, E) holding a
    member's recorded coverage there (-1: compute it here), or None."""
    out = np.zeros(len(x))
    if covs is not None:                          # column E: a zero coverage for "none"
        covs = np.concatenate([covs, np.zeros((covs.shape[0], 1))], axis=1)
    for lo in range(0, len(x), CHUNK):
        xs = x[lo:lo + CHUNK]
        mem = members[lo:lo + CHUNK]
        todo = mem >= 0
        best = None
        if cols is not None:
            col = cols[lo:lo + CHUNK]
            todo &= col < 0
            at = np.where(col >= 0, col, covs.shape[1] - 1)
            for k in range(at.shape[1]):
                got = np.take(covs, at[:, k], axis=1)
                best = got if best is None else np.maximum(best, got, out=best)
        cells = None
        if todo.any() or normals is not None:
            cells = hull_cells.light_cells(light, xs,
                                           None if normals is None else normals[lo:lo + CHUNK])
            if best is None:
                best = np.zeros(cells.h.shape)
        held = np.zeros(len(xs))
        for j in np.unique(mem[todo]):
            hit = (mem == j) & todo
            rows = np.flatnonzero(np.any(hit, axis=1))
            p = prims[j]
            pts = np.asarray(p.points, dtype=np.float64).reshape(-1, 3)
            rad = np.asarray(p.radii, dtype=np.float64).reshape(-1)
            rel = pts[:, None, :] - xs[rows][None]
            inside = point_phi(p.type, rel[:, :, None, :], rad)[:, 0] <= 0
            if np.any(inside):
                f_j = np.max(np.where(hit, fvals[lo:lo + CHUNK], 0.0), axis=1)[rows]
                held[rows[inside]] = np.maximum(held[rows[inside]], f_j[inside])
                rows, rel = rows[~inside], rel[:, ~inside]
            if rows.size == 0:
                continue
            sub = cells if rows.size == len(xs) else cells.rows(rows)
            best[:, rows] = np.maximum(best[:, rows], cover(p.type, sub, rel, rad))
        f = _cap_fraction(best) if cells is None else _fraction(cells, best)
        out[lo:lo + CHUNK] = np.maximum(f, held)
    return np.clip(out, 0.0, 1.0)


def fold(acc, group, values) -> None:
    """accumulate.py's hook: where two or more primitives of ``group`` shadow a point partly
    and one of them is a segment or triangle, replace ``values`` there by ``union_density`` of
    all of them (balls included, in the same cells) and leave those points out of the balls'
    exact union. ``acc``: the Accumulator (its ``hulls`` entries (j, points, densities,
    recorded coverage or None, its columns), ``kept``, ``done``, ``exact`` and
    ``member_table``)."""
    hulls = acc.hulls.pop(group, None)
    if not hulls:
        return
    balls = acc.kept.get(group, [])
    entries = [h[:3] for h in hulls] + balls
    js = np.concatenate([np.full(len(i), j) for j, i, _f in entries])
    pts = np.concatenate([i for _j, i, _f in entries])
    fs = np.concatenate([f for _j, _i, f in entries])
    n_hull = sum(len(h[1]) for h in hulls)
    count = np.bincount(pts, minlength=len(acc.done))
    with_hull = np.bincount(pts[:n_hull], minlength=len(acc.done)) > 0
    sel = (count[pts] >= 2) & with_hull[pts] & ~acc.done[pts]
    if not np.any(sel):
        return
    covs, col, base = [], [], 0
    for _j, i, _f, cov, at in hulls:
        if cov is None:
            col.append(np.full(len(i), -1))
            continue
        col.append(np.where(at >= 0, at + base, -1))
        covs.append(cov)
        base += cov.shape[1]
    col.append(np.full(len(pts) - n_hull, -1))
    col = np.concatenate(col)[sel]
    rows, members, fvals, cols = acc.member_table(js[sel], pts[sel], fs[sel], col)
    covs = None if not covs else np.concatenate(covs, axis=1)
    _model, light, x, normals = acc.exact
    values[rows] = union_density(acc.scene.primitives, light, x[rows], members, fvals,
                                 None if normals is None else normals[rows],
                                 None if covs is None else cols, covs)
    if balls:
        taken = np.zeros(len(acc.done), bool)
        taken[rows] = True
        acc.kept[group] = [(j, i[~taken[i]], f[~taken[i]]) for j, i, f in balls]
