"""Per-point accumulation of one light's densities over the primitives, in file order.

Primitives without a group fold into the scene's union with ``scene.combine``; each blend group
folds with its own rule; ``result`` combines the union and the groups (in the order of
``scene.groups``) with ``scene.combine`` (compose.py). A point is ``done`` once its union or any
group reaches 1: every rule keeps 1 at 1, so later primitives cannot change it (early exit).
Densities are float64 in [0, 1], 0 = lit, 1 = umbra.

Exact union (a model with ``Model.union``, i.e. ``physical``): in a set folded by ``max`` (the
scene's union with ``combine`` "max", a group with blend "union"), the balls' partial
densities (0 < f < 1) are kept per point; where two or more balls shadow a point partly,
``result`` replaces their max by the model's exact union of their caps (models/union.py),
folded by max with the set's other primitives (segments, triangles). Points where at most one
ball is partial cost nothing more. Without groups, the planned and naive evaluations take each
chunk's request (``Accumulator.deferred``) into a ``UnionBatch``, which computes the unions of
many chunks of a light in one call (``union_values``): the union's cost is mostly per call.
Memory stays bounded: a batch is computed once it holds ``UNION_BATCH`` member slots, and
``union_values`` works on slices of at most ``UNION_SLICE`` member pairs.
"""

from __future__ import annotations

import numpy as np

from . import compose
from .types import Scene

FALLOFF_BLENDS = ("sum", "smooth")  # blends whose primitives use their falloff radii
EXACT_RULES = ("max", "union")      # rules whose balls the model's exact union replaces
#: member slots (points x balls) a UnionBatch holds before it computes them
UNION_BATCH = 1 << 18
#: member pairs (points x balls^2) one model.union call works on
UNION_SLICE = 1 << 20


def clean(f, n: int) -> np.ndarray:
    """A model's output as (n,) float64 in [0, 1] with NaN as 0 (defence in depth)."""
    f = np.asarray(f, dtype=np.float64).reshape(n)
    return np.minimum(np.fmax(f, 0.0), 1.0)      # fmax drops NaN (-> 0); +inf -> 1, -inf -> 0


def member_table(js, pts, fs, extra=None):
    """Per point, its primitives as table rows: ``js`` primitive indices, ``pts`` point indices,
    ``fs`` densities (one entry per (point, primitive) pair, any order). Returns (rows (M,) the
    distinct points ascending, members (M, K) their primitives in the pairs' order (-1: none),
    fvals (M, K) the matching densities (0 where none)); with ``extra`` (one int per pair: the
    hulls' recorded coverage columns), also its (M, K) table (-1 where none)."""
    order = np.argsort(pts, kind="stable")
    js, pts, fs = js[order], pts[order], fs[order]
    rows, first, per = np.unique(pts, return_index=True, return_counts=True)
    slot = np.arange(len(pts)) - np.repeat(first, per)
    members = np.full((len(rows), int(per.max())), -1)
    fvals = np.zeros(members.shape)
    line = np.repeat(np.arange(len(rows)), per)
    members[line, slot] = js
    fvals[line, slot] = fs
    if extra is None:
        return rows, members, fvals
    table = np.full(members.shape, -1)
    table[line, slot] = extra[order]
    return rows, members, fvals, table


class Accumulator:
    """Per-point accumulation of the union and the groups for one light, in file order."""

    member_table = staticmethod(member_table)  # for the model's hull fold (hull_union.fold)

    def __init__(self, scene: Scene, n: int, exact=None):
        """``exact``: (model, light, x (n, 3), normals (n, 3) or None) to combine balls by the
        model's exact union (module docstring), or None (the rules alone)."""
        self.scene = scene
        self.union = np.zeros(n)
        self.groups = {name: np.zeros(n) for name in scene.groups}
        self.done = np.zeros(n, dtype=bool)
        ok = exact is not None and getattr(exact[0], "has_union", False)
        self.exact = exact if ok else None
        self.kept = {}      # set -> [(primitive index, point indices, partial densities)]
        self.rest = {}      # set -> max of the set's densities other than balls'
        self.hulls = {}     # set -> [(primitive index, point indices, partial densities,
        #                         their recorded cell coverage or None, its columns)]

    def rule(self, group: str | None) -> str:
        return self.scene.combine if group is None else self.scene.groups[group].blend

    def add(self, group: str | None, idx: np.ndarray, f: np.ndarray, j: int | None = None,
            cells=None) -> None:
        """Fold densities ``f`` (len(idx),) of one primitive of ``group`` (scene index ``j``,
        for the exact union) into points ``idx``; ``cells``: the record (``Model.cell_record``)
        the density call that gave ``f`` filled, or None."""
        acc = self.union if group is None else self.groups[group]
        if self.exact is not None and j is not None and self.rule(group) in EXACT_RULES:
            if self.scene.primitives[j].type == "sphere":
                part = (f > 0.0) & (f < 1.0)
                if np.any(part):
                    self.kept.setdefault(group, []).append((j, idx[part], f[part]))
            else:
                rest = self.rest.setdefault(group, np.zeros(len(acc)))
                rest[idx] = np.maximum(rest[idx], f)
                part = (f > 0.0) & (f < 1.0)            # segtri's hook: hull_union.fold
                if getattr(self.exact[0], "hull_fold", None) is not None and np.any(part):
                    self.hulls.setdefault(group, []).append(
                        (j, idx[part], f[part]) + self._recorded(j, len(f), part, cells))
        new = compose.combine(self.rule(group), acc[idx], f)
        acc[idx] = new
        self.done[idx] |= new >= 1.0

    def add_many(self, group: str | None, owners: np.ndarray, idx: np.ndarray,
                 f: np.ndarray) -> bool:
        """``add`` of several sphere primitives of ``group`` at once (``owners`` (m,) their
        scene indices, ``idx`` (m,) points, ``f`` (m,) densities, in file order), where the
        rule is a max ("max", "union"): the same values as ``add`` of each in turn (the max is
        order-free; a point done before a primitive's turn is at 1 already, and it is left out
        of the balls' exact union like any point done at the end). False: not applicable,
        nothing folded."""
        if self.rule(group) not in EXACT_RULES:
            return False
        acc = self.union if group is None else self.groups[group]
        if self.exact is not None:
            part = (f > 0.0) & (f < 1.0)
            if np.any(part):        # one entry of many primitives: _request reads arrays too
                self.kept.setdefault(group, []).append((owners[part], idx[part], f[part]))
        np.maximum.at(acc, idx, f)
        self.done[idx] |= acc[idx] >= 1.0
        return True

    def _recorded(self, j, n, part, cells):
        """(cov, columns) of primitive j's cells at the partial points, taken from ``cells``
        (hull_union.CellRecord.take: the coverages its density was computed from), or
        (None, None)."""
        got = None if cells is None else cells.take(self.scene.primitives[j], self.exact[1], n,
                                                    np.flatnonzero(part))
        return (None, None) if got is None else got

    def fill_umbra(self, group: str | None, idx: np.ndarray) -> None:
        """Points ``idx`` where a primitive of ``group`` has density exactly 1 (every rule then
        gives 1): the same as ``add(group, idx, ones)``, without the rule's arithmetic."""
        acc = self.union if group is None else self.groups[group]
        acc[idx] = 1.0
        self.done[idx] = True

    def _request(self, group):
        """(rows, members (M, K), fvals (M, K), rest (M,) or None) for the points where two or
        more kept balls of ``group`` shadow partly (not yet done), or None."""
        kept = self.kept.get(group)
        if not kept or (len(kept) < 2 and np.ndim(kept[0][0]) == 0):   # (add_many: arrays)
            return None
        js = np.concatenate([np.full(len(i), j) for j, i, _f in kept])
        pts = np.concatenate([i for _j, i, _f in kept])
        fs = np.concatenate([f for _j, _i, f in kept])
        count = np.bincount(pts, minlength=len(self.done))
        sel = (count[pts] >= 2) & ~self.done[pts]
        if not np.any(sel):
            return None
        rows, members, fvals = member_table(js[sel], pts[sel], fs[sel])
        rest = self.rest.get(group)
        return rows, members, fvals, None if rest is None else rest[rows]

    def _exact_union(self, group, acc) -> None:
        """Replace the max of the kept balls by the model's exact union where two or more of
        them shadow a point partly (module docstring)."""
        req = self._request(group)
        if req is None:
            return
        rows = req[0]
        _model, _light, x, normals = self.exact
        acc[rows] = union_values(self.exact[0], self.exact[1], self.scene,
                                 [(x[rows], None if normals is None else normals[rows]) + req[1:]])

    def deferred(self):
        """The union's exact-union request for ``union_values`` (the caller folds it in later,
        batched with other chunks'; ``result`` then leaves those points at their max): (rows,
        x, normals, members, fvals, rest), or None. Only without groups (their rules need the
        union's final values)."""
        if self.groups:
            return None
        self._fold_hulls(None, self.union)
        if None not in self.kept:
            return None
        req = self._request(None)
        del self.kept[None]
        if req is None:
            return None
        rows = req[0]
        _model, _light, x, normals = self.exact
        return (rows, x[rows], None if normals is None else normals[rows]) + req[1:]

    def _fold_hulls(self, group, values) -> None:
        """Segments and triangles sharing a point's penumbra with other primitives: the
        model's cell union there (``Model.hull_fold``, models/hull_union.fold)."""
        if self.hulls.get(group):
            self.exact[0].hull_fold(self, group, values)

    def result(self) -> np.ndarray:
        for group in list(self.hulls):
            self._fold_hulls(group, self.union if group is None else self.groups[group])
        for group in list(self.kept):
            self._exact_union(group, self.union if group is None else self.groups[group])
            del self.kept[group]
        if not self.groups:   # the union alone: every rule keeps values of [0, 1] in [0, 1]
            return self.union
        out = self.union
        for name in self.scene.groups:
            out = compose.combine(self.scene.combine, out, self.groups[name])
        return np.clip(out, 0.0, 1.0)


def union_values(model, light, scene, requests) -> np.ndarray:
    """The exact unions (M,) of all ``requests`` ((x, normals, members, fvals, rest) each, as
    ``Accumulator.deferred`` gives without its rows) concatenated, in one call of
    ``model.union``: the union folded by max with the set's other primitives (``rest``)."""
    width = max(r[2].shape[1] for r in requests)

    def pad(a, fill):
        return np.pad(a, ((0, 0), (0, width - a.shape[1])), constant_values=fill)

    x = np.concatenate([r[0] for r in requests])
    normals = None if requests[0][1] is None else np.concatenate([r[1] for r in requests])
    members = np.concatenate([pad(r[2], -1) for r in requests])
    fvals = np.concatenate([pad(r[3], 0.0) for r in requests])
    rest = np.concatenate([np.zeros(len(r[0])) if r[4] is None else r[4] for r in requests])
    prims = scene.primitives
    centers = np.array([np.asarray(p.points, dtype=np.float64).reshape(-1, 3)[0] for p in prims])
    radii = np.array([float(np.asarray(p.radii, dtype=np.float64).reshape(-1)[0]) for p in prims])
    u = np.empty(len(x))
    step = max(1, UNION_SLICE // (width * width))
    for a in range(0, len(x), step):
        s = slice(a, a + step)
        u[s] = model.union(centers, radii, light, x[s], members[s], fvals[s],
                           None if normals is None else normals[s])
    return clean(np.maximum(u, rest), len(x))


class UnionBatch:
    """The exact-union requests of one light's chunks (``Accumulator.deferred``), computed
    together into ``out`` (the light's densities) once they hold ``UNION_BATCH`` member slots,
    and at ``flush``."""

    def __init__(self, model, light, scene, out: np.ndarray):
        self.model, self.light, self.scene, self.out = model, light, scene, out
        self.pending, self.slots = [], 0

    def add(self, rows, request) -> None:
        """Queue ``request`` ((x, normals, members, fvals, rest)) for the points ``rows`` of
        ``out``."""
        self.pending.append((rows, request))
        self.slots += request[2].size
        if self.slots >= UNION_BATCH:
            self.flush()

    def flush(self) -> None:
        if self.pending:
            self.out[np.concatenate([g for g, _r in self.pending])] = union_values(
                self.model, self.light, self.scene, [r for _g, r in self.pending])
        self.pending, self.slots = [], 0


def uses_falloff(scene: Scene, group: str | None, model) -> bool:
    """Evaluate a primitive of ``group`` with its falloff radii (paper section 5)? Only in
    blend groups, and only for models that keep that remedy (``Model.blend_falloff``)."""
    return (group is not None and scene.groups[group].blend in FALLOFF_BLENDS
            and getattr(model, "blend_falloff", True))


def joint_sets(scene: Scene):
    """((group or None, primitive indices), ...): the union first, then each group."""
    sets = [(None, [j for j, p in enumerate(scene.primitives) if p.group is None])]
    sets += [(g, [j for j, p in enumerate(scene.primitives) if p.group == g]) for g in scene.groups]
    return [(g, idx) for g, idx in sets if idx]


def joint_rows(scene, model, ml, x, samples, keep_sets, normals=None) -> np.ndarray:
    """Joint-model densities at x (n, 3): one call per set; ``keep_sets`` lists the kept indices;
    ``normals`` (n, 3) the receivers' unit (or zero) normals, or None."""
    acc = Accumulator(scene, len(x))
    for group, idx in keep_sets:
        if not idx or len(x) == 0:
            continue
        blend = None if group is None else scene.groups[group].blend
        f = model.joint_density([scene.primitives[j] for j in idx], ml, x, samples=samples,
                                blend=blend, normals=normals)
        if group is None:
            acc.union = clean(f, len(x))
        else:
            acc.groups[group] = clean(f, len(x))
    return acc.result()
