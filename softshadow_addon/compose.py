"""Combining shadow densities of several primitives (paper section 2.2).

Every function takes and returns float64 arrays of shadow density in [0, 1] (0 = lit, 1 = umbra)
and treats a density of 0 as "this primitive casts nothing here": 0 is the identity of every
rule below, so a primitive culled by the planner (density 0) never changes a result, and once an
accumulated value reaches 1 it stays 1 (the early exit of the paper's footnote).

Rules, applied in file order:

- ``max`` (union, the paper's rule): ``max(f1, f2)``.
- ``multiply`` (union of independent occluders): ``1 - (1 - f1)(1 - f2)``.
- ``sum`` (soft-object blend group): ``min(1, f1 + f2)``.
- ``smooth`` (smooth blend): ``min(1, max(f1, f2) + min(f1, f2) * w(|f1 - f2|))`` with
  ``w(t) = (1 - t / SMOOTH_WIDTH)^2`` for ``t < SMOOTH_WIDTH`` and 0 beyond: the polynomial
  smooth-max weight. The added term is positive, decreases with ``|f1 - f2|`` and vanishes when
  either density is 0, so the result lies between ``max`` (the union) and ``sum``: it equals the
  sum where the two densities agree and the max where they differ by SMOOTH_WIDTH or more.
- ``union`` (a group that is a plain union): ``max``.
"""

from __future__ import annotations

import numpy as np

SMOOTH_WIDTH = 0.5  # densities further apart than this blend as a plain max


def union_max(acc: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``max(acc, f)``."""
    return np.maximum(acc, f)


def union_multiply(acc: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``1 - (1 - acc)(1 - f)``: the union of independent occluders."""
    return np.clip(1.0 - (1.0 - acc) * (1.0 - f), 0.0, 1.0)


def blend_sum(acc: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``min(1, acc + f)``: soft objects add their field values, so their shadows add."""
    return np.minimum(acc + f, 1.0)


def blend_smooth(acc: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Max plus ``min * w(|acc - f|)`` (see the module docstring), clamped to [0, 1]."""
    hi = np.maximum(acc, f)
    lo = np.minimum(acc, f)
    h = np.maximum(1.0 - (hi - lo) / SMOOTH_WIDTH, 0.0)
    return np.minimum(hi + lo * h * h, 1.0)


# name -> pairwise rule (accumulated value, new density) -> new accumulated value
RULES = {
    "max": union_max,
    "multiply": union_multiply,
    "sum": blend_sum,
    "smooth": blend_smooth,
    "union": union_max,
}


def combine(name: str, acc: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Apply the rule ``name`` (a key of RULES) to an accumulated value and a new density."""
    return RULES[name](acc, f)


def fold(name: str, densities) -> np.ndarray:
    """Fold a non-empty sequence of equally shaped density arrays with the rule ``name``."""
    densities = list(densities)
    acc = np.asarray(densities[0], dtype=np.float64)
    for f in densities[1:]:
        acc = RULES[name](acc, np.asarray(f, dtype=np.float64))
    return np.clip(acc, 0.0, 1.0)
