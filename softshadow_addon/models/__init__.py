"""Penumbra models by name: ``MODELS[name].density(prim, light, x, samples=..., falloff=...)``.

Contract (docs/architecture.md): ``prim`` is a ``types.Primitive``, ``light`` a
``lights.ModelLight`` (sphere or sun only), ``x`` an (N, 3) array of world positions (finite;
float32 is accepted and promoted). The result is (N,) float64 in [0, 1] (0 = lit, 1 = umbra),
never NaN. ``falloff=True`` uses ``prim.falloff_radii`` for the penumbra border d2 (paper
section 5). ``samples`` is only used by sampling models. Joint models (``joint=True``) also give
``joint_density(prims, light, x, samples=..., blend=...)`` for a whole set of primitives at once.

The models, one module each defining ``MODEL`` (a ``contract.Model``): ``paper``,
``exact_tangent``, ``smooth`` (models/paper.py, exact_tangent.py, smooth.py, sharing
models/common.py), ``physical`` (models/physical.py) and ``reference`` (models/reference.py).
"""

from __future__ import annotations

from .contract import DensityFn, Model
from .exact_tangent import MODEL as _exact_tangent
from .paper import MODEL as _paper
from .physical import MODEL as _physical
from .reference import MODEL as _reference
from .smooth import MODEL as _smooth

#: every model by name
MODELS: dict[str, Model] = {m.name: m for m in (_paper, _exact_tangent, _smooth, _physical,
                                                  _reference)}

__all__ = ["MODELS", "DensityFn", "Model"]
