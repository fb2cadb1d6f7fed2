"""The model contract: ``Model``, a named penumbra model (see models/__init__.py for the contract).

``density_fn(prim, light, x, *, samples, falloff)`` gives (N,) float64 in [0, 1] (0 = lit,
1 = umbra) for one primitive; a joint model's ``joint_fn(prims, light, x, *, samples, blend)``
gives the same for a whole set at once. An optional ``umbra_fn(prim, light, t, rho, *,
falloff)`` lets the planner skip tiles: (T,) bool, True only where ``density_fn`` gives exactly 1
at every point of the ball (t[i] (3,), rho[i]) (None: it cannot tell; False is always safe);
``Model.umbra_many`` asks it for many primitives at once (``umbra_fn.many`` where the function
has one: one call per chunk instead of one per primitive, the same answers).

Normals. A model with ``takes_normals`` also takes ``normals=`` (n, 3) float64 world-space unit
normals of the receivers (pointing out of the receiver's visible side) in ``density_fn`` and
``joint_fn``; it then gives the irradiance fraction 1 - E_occluded / E_unoccluded of a
Lambertian receiver (only the part of the light above the receiver's horizon counts). Rows of
zero length mark receivers without a usable normal: ``Model.density`` hands those rows to the
model without normals (the solid-angle fraction), so ``density_fn`` only ever sees unit
normals. Models without ``takes_normals`` (the paper's family) ignore normals: ``Model.density``
never passes them on. ``quantity(with_normals)`` names what a model computes, for manifests.

An optional ``point_bounds_fn(prim, light, x, *, falloff, normals=None)``
(``Model.point_bounds``) tells per point what needs no evaluation: (zero, one), (N,) bool each,
True only where ``density_fn`` gives exactly 0, exactly 1 at x[i]. The planner asks it before
the primitives are evaluated: a point in the umbra of a primitive later in file order is then
never evaluated for those before it, and a primitive is not evaluated where it gives 0.

An optional ``union_fn(centers, radii, light, x, members, fvals, normals)`` (``Model.union``,
``has_union``) gives the exact union of several balls at once; accumulate.py then uses it in
place of ``max`` where two or more balls shadow a point partly (``physical``: models/union.py).

An optional ``cell_record`` (a class; ``Model.cell_record()`` makes one, None without) lets the
model hand what a density call computed its densities from to the caller's Accumulator, for the
union of segments and triangles (``physical``: models/hull_union.CellRecord). The caller makes
one per Accumulator and passes it explicitly, ``density(..., cells=rec)`` then
``Accumulator.add(..., cells=rec)``: no module-level state, so evaluations may run at once.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

DensityFn = Callable[..., np.ndarray]


class Model:
    """A named penumbra model (see the module docstring for the contract).

    ``density_fn(prim, light, x, *, samples, falloff)`` and, for joint models,
    ``joint_fn(prims, light, x, *, samples, blend)`` do the work; ``description`` is one line
    for command-line help. ``blend_falloff``: evaluate inside "sum"/"smooth" blend groups with
    ``falloff=True`` (the paper's section-5 remedy); False where that measured worse.
    ``umbra_fn``: the optional umbra test of the module docstring. ``takes_normals``: the
    model weighs the light by the receiver's cosine when given normals; ``quantity`` and
    ``normals_quantity``: what it computes without and with normals (short phrases).
    """

    def __init__(self, name: str, density_fn: DensityFn, *, joint: bool = False,
                 joint_fn: DensityFn | None = None, description: str = "",
                 blend_falloff: bool = True, umbra_fn: Callable | None = None,
                 takes_normals: bool = False, quantity: str = "solid-angle fraction",
                 normals_quantity: str | None = None, union_fn: Callable | None = None,
                 cell_record: Callable | None = None, point_bounds_fn: Callable | None = None):
        self.name = name
        self._point_bounds_fn = point_bounds_fn
        self._cell_record = cell_record
        self._union_fn = union_fn
        self.has_union = union_fn is not None
        self.joint = bool(joint)
        self.blend_falloff = bool(blend_falloff)
        self.description = description
        self.takes_normals = bool(takes_normals)
        self._quantity = quantity
        self._normals_quantity = normals_quantity or (
            "irradiance fraction" if takes_normals else f"{quantity} (normals ignored)")
        self._density_fn = density_fn
        self._joint_fn = joint_fn
        self._umbra_fn = umbra_fn

    def quantity(self, with_normals: bool) -> str:
        """What the densities are, with or without receiver normals (e.g. "irradiance
        fraction", "solid-angle fraction"): one short phrase for the bake's manifest."""
        return self._normals_quantity if with_normals else self._quantity

    def cell_record(self):
        """A fresh record for ``density(..., cells=)`` and ``Accumulator.add(..., cells=)``
        (module docstring), or None where the model keeps none."""
        return None if self._cell_record is None else self._cell_record()

    def _split(self, fn, x, normals, whole=None, **kwargs) -> np.ndarray:
        """``fn`` on the rows with a unit normal (given ``normals=``) and on the rows of zero
        normal without (the solid-angle fraction); one call when all rows are alike, which
        alone also gets the keywords ``whole``."""
        one = {**kwargs, **(whole or {})}
        if normals is None or not self.takes_normals:
            return fn(x=x, **one)
        normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        n0, n1, n2 = normals[:, 0], normals[:, 1], normals[:, 2]
        has = n0 * n0 + n1 * n1 + n2 * n2 > 0.0      # zero rows: no usable normal
        if np.all(has):
            return fn(x=x, normals=normals, **one)
        if not np.any(has):
            return fn(x=x, **one)
        x = np.asarray(x)
        out = np.zeros(len(x))
        out[~has] = fn(x=x[~has], **kwargs)
        out[has] = fn(x=x[has], normals=normals[has], **kwargs)
        return out

    def density(self, prim, light, x, *, samples: int = 64, falloff: bool = False,
                normals=None, cells=None, bounded: bool = False) -> np.ndarray:
        """(N,) shadow density of one primitive under one ModelLight at points x (N, 3);
        ``normals`` (N, 3) unit or zero rows (module docstring), or None; ``cells``: the
        caller's ``cell_record()`` (emptied, then filled by the model where it can: one call
        on all of x), or None; ``bounded``: every point of x is one that ``point_bounds``
        (same ``falloff`` and normals) left undecided, so the model need not test it again."""
        extra = {"bounded": True} if bounded and self._point_bounds_fn is not None else {}

        def fn(x, **kw):
            return self._density_fn(prim, light, x, samples=samples, falloff=falloff,
                                    **extra, **kw)
        if cells is None or self._cell_record is None:
            return self._split(fn, x, normals)
        cells.clear()
        return self._split(fn, x, normals, whole={"cells": cells})

    @property
    def has_density_many(self) -> bool:
        """Whether ``density_many`` may evaluate many primitives in one call."""
        return getattr(self._density_fn, "many", None) is not None

    def density_many(self, prims, which, light, x, falloff, normals=None) -> np.ndarray | None:
        """(n,) ``density`` of ``prims[which[k]]`` at x[k] (x (n, 3); ``falloff`` (P,) bool per
        primitive; ``normals`` (n, 3) unit or zero rows, or None) in one call, the same values
        as one primitive at a time, or None where the model has no such kernel or it does not
        apply to these primitives (the caller then evaluates them one by one)."""
        many = getattr(self._density_fn, "many", None)
        if many is None or len(which) == 0:
            return None
        if normals is None or not self.takes_normals:
            return many(prims, which, light, x, falloff)
        return many(prims, which, light, x, falloff, normals=normals)

    def umbra(self, prim, light, t, rho, *, falloff: bool = False) -> np.ndarray | None:
        """(T,) bool: the balls (t (T, 3), rho (T,)) where the density is exactly 1 at every
        point; None where the model has no such test."""
        if self._umbra_fn is None:
            return None
        return self._umbra_fn(prim, light, t, rho, falloff=falloff)

    def umbra_many(self, prims, which, light, t, rho, falloff) -> np.ndarray | None:
        """(B,) bool: ``umbra`` of ball i (t[i], rho[i]) against ``prims[which[i]]`` (with
        ``falloff[which[i]]``), False where the model cannot tell; None without a test."""
        if self._umbra_fn is None:
            return None
        many = getattr(self._umbra_fn, "many", None)
        if many is not None:
            return np.asarray(many(prims, which, light, t, rho, falloff), dtype=bool)
        out = np.zeros(len(which), dtype=bool)
        for j in np.unique(which):
            sel = np.flatnonzero(which == j)
            sure = self._umbra_fn(prims[j], light, t[sel], rho[sel], falloff=bool(falloff[j]))
            if sure is not None:
                out[sel] = np.asarray(sure, dtype=bool)
        return out

    @property
    def has_point_bounds(self) -> bool:
        """Whether ``point_bounds`` can prove single points lit or in umbra."""
        return self._point_bounds_fn is not None

    def point_bounds(self, prim, light, x, *, falloff: bool = False, normals=None):
        """(zero, one) (N,) bool: the points x (N, 3) where ``density`` is exactly 0, exactly
        1, proved without computing it (False where the model cannot tell); ``normals`` as in
        ``density``. None where the model has no such test."""
        if self._point_bounds_fn is None:
            return None
        normals = None if normals is None or not self.takes_normals else np.asarray(
            normals, dtype=np.float64).reshape(-1, 3)
        has = None if normals is None else np.einsum("ij,ij->i", normals, normals) > 0.0
        if has is None or np.all(has):      # as ``_split``: zero rows go without normals
            return self._point_bounds_fn(prim, light, x, falloff=falloff, normals=normals)
        x = np.asarray(x)
        zero, one = np.zeros(len(x), dtype=bool), np.zeros(len(x), dtype=bool)
        for rows, n in ((~has, None), (has, normals)):
            if rows.any():
                zero[rows], one[rows] = self._point_bounds_fn(
                    prim, light, x[rows], falloff=falloff, normals=None if n is None else n[rows])
        return zero, one

    def umbra_reach(self, prims, which, light, t, rho, falloff) -> np.ndarray:
        """(B,) bool, False only where no ball centred inside ball i (t[i], rho[i]) can pass
        ``umbra`` against ``prims[which[i]]``: the planner then skips ball i's finer umbra
        tests (their answer would be False). True wherever the model cannot tell."""
        reach = getattr(self._umbra_fn, "reach", None)
        if reach is None:
            return np.ones(len(which), dtype=bool)
        return np.asarray(reach(prims, which, light, t, rho, falloff), dtype=bool)

    def union(self, centers, radii, light, x, members, fvals, normals=None) -> np.ndarray:
        """(M,) the exact union at x (M, 3) of the balls ``members`` (M, K) (indices into
        ``centers`` (B, 3), ``radii`` (B,); -1: none) whose own densities there are ``fvals``
        (M, K); ``normals`` unit or zero rows, or None (models/union.py). Only models with
        ``has_union`` (accumulate.py combines their balls with it)."""
        if self._union_fn is None:
            raise TypeError(f"model {self.name!r} has no exact union")
        return self._union_fn(centers, radii, light, x, members, fvals, normals)

    def joint_density(self, prims: Sequence, light, x, *, samples: int = 64,
                      blend: str | None = None, normals=None) -> np.ndarray:
        """(N,) density of a whole set of primitives at once (joint models only)."""
        if not self.joint or self._joint_fn is None:
            raise TypeError(f"model {self.name!r} has no joint_density")

        def fn(x, **kw):
            return self._joint_fn(prims, light, x, samples=samples, blend=blend, **kw)
        return self._split(fn, x, normals)

    def __repr__(self) -> str:
        return f"Model({self.name!r}, joint={self.joint})"
