"""The model contract: ``Model``, a named penumbra model (see models/__init__.py for the contract).

``density_fn(prim, light, x, *, samples, falloff)`` gives (N,) float64 in [0, 1] (0 = lit,
1 = umbra) for one primitive; a joint model's ``joint_fn(prims, light, x, *, samples, blend)``
gives the same for a whole set at once. An optional ``umbra_fn(prim, light, t, rho, *,
falloff)`` lets the planner skip tiles: (T,) bool, True only where ``density_fn`` gives exactly 1
at every point of the ball (t[i] (3,), rho[i]) (None: it cannot tell; False is always safe).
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
    ``umbra_fn``: the optional umbra test of the module docstring.
    """

    def __init__(self, name: str, density_fn: DensityFn, *, joint: bool = False,
                 joint_fn: DensityFn | None = None, description: str = "",
                 blend_falloff: bool = True, umbra_fn: Callable | None = None):
        self.name = name
        self.joint = bool(joint)
        self.blend_falloff = bool(blend_falloff)
        self.description = description
        self._density_fn = density_fn
        self._joint_fn = joint_fn
        self._umbra_fn = umbra_fn

    def density(self, prim, light, x, *, samples: int = 64, falloff: bool = False) -> np.ndarray:
        """(N,) shadow density of one primitive under one ModelLight at points x (N, 3)."""
        return self._density_fn(prim, light, x, samples=samples, falloff=falloff)

    def umbra(self, prim, light, t, rho, *, falloff: bool = False) -> np.ndarray | None:
        """(T,) bool: the balls (t (T, 3), rho (T,)) where the density is exactly 1 at every
        point; None where the model has no such test."""
        if self._umbra_fn is None:
            return None
        return self._umbra_fn(prim, light, t, rho, falloff=falloff)

    def joint_density(self, prims: Sequence, light, x, *, samples: int = 64,
                      blend: str | None = None) -> np.ndarray:
        """(N,) density of a whole set of primitives at once (joint models only)."""
        if not self.joint or self._joint_fn is None:
            raise TypeError(f"model {self.name!r} has no joint_density")
        return self._joint_fn(prims, light, x, samples=samples, blend=blend)

    def __repr__(self) -> str:
        return f"Model({self.name!r}, joint={self.joint})"
