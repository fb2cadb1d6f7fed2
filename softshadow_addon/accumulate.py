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
ball is partial cost nothing more.
"""

from __future__ import annotations

import numpy as np

from . import compose
from .types import Scene

FALLOFF_BLENDS = ("sum", "smooth")  # blends whose primitives use their falloff radii
EXACT_RULES = ("max", "union")      # rules whose balls the model's exact union replaces


def clean(f, n: int) -> np.ndarray:
    """A model's output as (n,) float64 in [0, 1] with NaN as 0 (defence in depth)."""
    f = np.asarray(f, dtype=np.float64).reshape(n)
    return np.minimum(np.fmax(f, 0.0), 1.0)      # fmax drops NaN (-> 0); +inf -> 1, -inf -> 0


class Accumulator:
    """Per-point accumulation of the union and the groups for one light, in file order."""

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

    def rule(self, group: str | None) -> str:
        return self.scene.combine if group is None else self.scene.groups[group].blend

    def add(self, group: str | None, idx: np.ndarray, f: np.ndarray, j: int | None = None) -> None:
        """Fold densities ``f`` (len(idx),) of one primitive of ``group`` (scene index ``j``,
        for the exact union) into points ``idx``."""
        acc = self.union if group is None else self.groups[group]
        if self.exact is not None and j is not None and self.rule(group) in EXACT_RULES:
            if self.scene.primitives[j].type == "sphere":
                part = (f > 0.0) & (f < 1.0)
                if np.any(part):
                    self.kept.setdefault(group, []).append((j, idx[part], f[part]))
            else:
                rest = self.rest.setdefault(group, np.zeros(len(acc)))
                rest[idx] = np.maximum(rest[idx], f)
        new = compose.combine(self.rule(group), acc[idx], f)
        acc[idx] = new
        self.done[idx] |= new >= 1.0

    def fill_umbra(self, group: str | None, idx: np.ndarray) -> None:
        """Points ``idx`` where a primitive of ``group`` has density exactly 1 (every rule then
        gives 1): the same as ``add(group, idx, ones)``, without the rule's arithmetic."""
        acc = self.union if group is None else self.groups[group]
        acc[idx] = 1.0
        self.done[idx] = True

    def _exact_union(self, group, acc) -> None:
        """Replace the max of the kept balls by the model's exact union where two or more of
        them shadow a point partly (module docstring)."""
        kept = self.kept.get(group)
        if not kept or len(kept) < 2:
            return
        js = np.concatenate([np.full(len(i), j) for j, i, _f in kept])
        pts = np.concatenate([i for _j, i, _f in kept])
        fs = np.concatenate([f for _j, _i, f in kept])
        count = np.bincount(pts, minlength=len(acc))
        sel = (count[pts] >= 2) & ~self.done[pts]
        if not np.any(sel):
            return
        js, pts, fs = js[sel], pts[sel], fs[sel]
        order = np.argsort(pts, kind="stable")
        js, pts, fs = js[order], pts[order], fs[order]
        rows, first, per = np.unique(pts, return_index=True, return_counts=True)
        slot = np.arange(len(pts)) - np.repeat(first, per)
        members = np.full((len(rows), int(per.max())), -1)
        fvals = np.zeros(members.shape)
        line = np.repeat(np.arange(len(rows)), per)
        members[line, slot] = js
        fvals[line, slot] = fs
        model, light, x, normals = self.exact
        prims = self.scene.primitives
        centers = np.array([np.asarray(p.points, dtype=np.float64).reshape(-1, 3)[0]
                            for p in prims])
        radii = np.array([float(np.asarray(p.radii, dtype=np.float64).reshape(-1)[0])
                          for p in prims])
        u = model.union(centers, radii, light, x[rows], members, fvals,
                        None if normals is None else normals[rows])
        rest = self.rest.get(group)
        acc[rows] = clean(u if rest is None else np.maximum(u, rest[rows]), len(rows))

    def result(self) -> np.ndarray:
        for group in list(self.kept):
            self._exact_union(group, self.union if group is None else self.groups[group])
            del self.kept[group]
        if not self.groups:   # the union alone: every rule keeps values of [0, 1] in [0, 1]
            return self.union
        out = self.union
        for name in self.scene.groups:
            out = compose.combine(self.scene.combine, out, self.groups[name])
        return np.clip(out, 0.0, 1.0)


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
