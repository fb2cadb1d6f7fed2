"""Penumbra models by name: ``MODELS[name].density(prim, light, x, samples=..., falloff=...)``.

Contract (docs/architecture.md): ``prim`` is a ``types.Primitive``, ``light`` a
``lights.ModelLight`` (sphere or sun only), ``x`` an (N, 3) array of world positions (finite;
float32 is accepted and promoted). The result is (N,) float64 in [0, 1] (0 = lit, 1 = umbra),
never NaN. ``falloff=True`` uses ``prim.falloff_radii`` for the penumbra border d2 (paper
section 5). ``samples`` is only used by sampling models. Joint models (``joint=True``) also give
``joint_density(prims, light, x, samples=..., blend=...)`` for a whole set of primitives at once.

Registered here: ``paper``, ``exact_tangent``, ``smooth`` (models/paper.py, exact_tangent.py,
smooth.py). ``physical`` and ``reference`` are found automatically: a module
``models/<name>.py`` for a name in ``EXTRA_MODELS`` that defines ``MODEL`` (a ``Model``) is
added to ``MODELS`` when it exists.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable, Sequence

import numpy as np

DensityFn = Callable[..., np.ndarray]


class Model:
    """A named penumbra model (see the module docstring for the contract).

    ``density_fn(prim, light, x, *, samples, falloff)`` and, for joint models,
    ``joint_fn(prims, light, x, *, samples, blend)`` do the work; ``description`` is one line
    for command-line help. ``blend_falloff``: evaluate inside "sum"/"smooth" blend groups with
    ``falloff=True`` (the paper's section-5 remedy); False where that measured worse.
    """

    def __init__(self, name: str, density_fn: DensityFn, *, joint: bool = False,
                 joint_fn: DensityFn | None = None, description: str = "",
                 blend_falloff: bool = True):
        self.name = name
        self.joint = bool(joint)
        self.blend_falloff = bool(blend_falloff)
        self.description = description
        self._density_fn = density_fn
        self._joint_fn = joint_fn

    def density(self, prim, light, x, *, samples: int = 64, falloff: bool = False) -> np.ndarray:
        """(N,) shadow density of one primitive under one ModelLight at points x (N, 3)."""
        return self._density_fn(prim, light, x, samples=samples, falloff=falloff)

    def joint_density(self, prims: Sequence, light, x, *, samples: int = 64,
                      blend: str | None = None) -> np.ndarray:
        """(N,) density of a whole set of primitives at once (joint models only)."""
        if not self.joint or self._joint_fn is None:
            raise TypeError(f"model {self.name!r} has no joint_density")
        return self._joint_fn(prims, light, x, samples=samples, blend=blend)

    def __repr__(self) -> str:
        return f"Model({self.name!r}, joint={self.joint})"


def _own_models() -> dict[str, Model]:
    from .exact_tangent import MODEL as exact_tangent
    from .paper import MODEL as paper
    from .smooth import MODEL as smooth

    return {m.name: m for m in (paper, exact_tangent, smooth)}


MODELS: dict[str, Model] = _own_models()

# ---------------------------------------------------------------------------------------------
# Models of the physical / reference engineer: models/physical.py and models/reference.py each
# define ``MODEL = Model(...)``; they are registered here as soon as the module exists (an
# import error inside such a module is NOT swallowed). Add further names to EXTRA_MODELS.
EXTRA_MODELS: tuple[str, ...] = ("physical", "reference")

for _name in EXTRA_MODELS:
    if importlib.util.find_spec(f"{__name__}.{_name}") is not None:
        _model = importlib.import_module(f"{__name__}.{_name}").MODEL
        MODELS[_model.name] = _model
# ---------------------------------------------------------------------------------------------
