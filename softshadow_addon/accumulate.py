"""Per-point accumulation of one light's densities over the primitives, in file order.

Primitives without a group fold into the scene's union with ``scene.combine``; each blend group
folds with its own rule; ``result`` combines the union and the groups (in the order of
``scene.groups``) with ``scene.combine`` (compose.py). A point is ``done`` once its union or any
group reaches 1: every rule keeps 1 at 1, so later primitives cannot change it (early exit).
Densities are float64 in [0, 1], 0 = lit, 1 = umbra.
"""

from __future__ import annotations

import numpy as np

from . import compose
from .types import Scene

FALLOFF_BLENDS = ("sum", "smooth")  # blends whose primitives use their falloff radii


def clean(f, n: int) -> np.ndarray:
    """A model's output as (n,) float64 in [0, 1] with NaN as 0 (defence in depth)."""
    f = np.asarray(f, dtype=np.float64).reshape(n)
    return np.minimum(np.fmax(f, 0.0), 1.0)      # fmax drops NaN (-> 0); +inf -> 1, -inf -> 0


class Accumulator:
    """Per-point accumulation of the union and the groups for one light, in file order."""

    def __init__(self, scene: Scene, n: int):
        self.scene = scene
        self.union = np.zeros(n)
        self.groups = {name: np.zeros(n) for name in scene.groups}
        self.done = np.zeros(n, dtype=bool)

    def rule(self, group: str | None) -> str:
        return self.scene.combine if group is None else self.scene.groups[group].blend

    def add(self, group: str | None, idx: np.ndarray, f: np.ndarray) -> None:
        """Fold densities ``f`` (len(idx),) of one primitive of ``group`` into points ``idx``."""
        acc = self.union if group is None else self.groups[group]
        new = compose.combine(self.rule(group), acc[idx], f)
        acc[idx] = new
        self.done[idx] |= new >= 1.0

    def fill_umbra(self, group: str | None, idx: np.ndarray) -> None:
        """Points ``idx`` where a primitive of ``group`` has density exactly 1 (every rule then
        gives 1): the same as ``add(group, idx, ones)``, without the rule's arithmetic."""
        acc = self.union if group is None else self.groups[group]
        acc[idx] = 1.0
        self.done[idx] = True

    def result(self) -> np.ndarray:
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
