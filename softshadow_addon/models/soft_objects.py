"""Wyvill's soft-object field, the one owner of that polynomial (numpy only, float64).

C(z) = 1 - 4/9 z^6 + 17/9 z^4 - 22/9 z^2 for z = r / R in [0, 1] (r the distance from the
primitive's skeleton, R its falloff radius), 0 for z >= 1: C(0) = 1, C(1/2) = 0.5 (the iso-value
of a lone primitive's surface), C(1) = 0, with zero slope at both ends. ``reference`` marches
its isosurface; ``physical`` reads its halo's opacity from it.
"""

from __future__ import annotations

import numpy as np


def wyvill(z) -> np.ndarray:
    """Wyvill's field C(z), z = r / R (clipped to [0, 1]): 1 at 0, 0.5 at 1/2, 0 at 1."""
    z = np.clip(z, 0.0, 1.0)
    z2 = z * z
    return 1.0 - (4.0 / 9.0) * z2 ** 3 + (17.0 / 9.0) * z2 * z2 - (22.0 / 9.0) * z2
