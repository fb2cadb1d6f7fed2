"""hull.ray_meets (the world's rays, no far end) against reference.ray_blocked with tl = inf:
the same booleans on random primitives, receivers and directions, and on the degenerate cases
on purpose: zero-length segments, tiny and equal radii, collinear and coincident triangle
centres, receivers in the triangle's plane, directions along an edge and through a centre."""

from __future__ import annotations

import numpy as np
import pytest

from softshadow_addon.models.hull import ray_meets
from softshadow_addon.models.reference import ray_blocked

KINDS = {"sphere": 1, "segment": 2, "triangle": 3}


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _both(kind, centres, radii, x, w):
    c = centres[:, None, None, :] - x[None, :, None, :]
    old = ray_blocked(kind, c, radii, w, np.full(w.shape[:2], np.inf))
    new = ray_meets(kind, c, radii, w)
    return old, new


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", range(6))
def test_ray_meets_is_ray_blocked_without_a_far_end(kind, seed):
    rng = np.random.default_rng(seed)
    scale = [0.01, 1.0, 100.0][seed % 3]
    centres = rng.normal(size=(KINDS[kind], 3)) * scale
    radii = rng.uniform(0.0, 0.5, size=KINDS[kind]) * scale
    x = rng.normal(size=(40, 3)) * 2.0 * scale
    w = _unit(rng.normal(size=(40, 128, 3)))
    aim = centres.mean(axis=0) - x                     # half the rays near the primitive
    w[:, :64] = _unit(aim[:, None, :] + rng.normal(size=(40, 64, 3)) * 0.3 * scale)
    old, new = _both(kind, centres, radii, x, w)
    assert old.any() and (~old).any()                 # both outcomes are tested
    assert np.array_equal(old, new)


DEGENERATE = {
    "zero-length segment": ("segment", [[0, 0, 1], [0, 0, 1]], [0.3, 0.3]),
    "segment, one end a point": ("segment", [[0, 0, 1], [1, 0, 1]], [0.0, 0.4]),
    "segment, steep cone": ("segment", [[0, 0, 1], [0.1, 0, 1]], [0.05, 0.6]),
    "collinear triangle": ("triangle", [[0, 0, 1], [1, 0, 1], [2, 0, 1]], [0.2, 0.3, 0.2]),
    "coincident centres": ("triangle", [[0, 0, 1], [0, 0, 1], [0, 0, 1]], [0.2, 0.2, 0.2]),
    "triangle of points": ("triangle", [[0, 0, 1], [1, 0, 1], [0, 1, 1]], [0.0, 0.0, 0.0]),
    "receivers in the plane": ("triangle", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [0.1, 0.2, 0.3]),
}


@pytest.mark.parametrize("case", DEGENERATE)
def test_ray_meets_on_degenerate_primitives(case):
    kind, centres, radii = DEGENERATE[case]
    centres, radii = np.asarray(centres, dtype=float), np.asarray(radii, dtype=float)
    rng = np.random.default_rng(7)
    x = rng.normal(size=(30, 3)) * 2.0
    if case == "receivers in the plane":
        x[:, 2] = 0.0
    x[0] = [3.0, 0.0, centres[0, 2]]                   # on the line of the first edge
    w = _unit(rng.normal(size=(30, 96, 3)))
    w[:, 0] = _unit(centres[0] - x)                    # through the first centre
    edge = centres[-1] - centres[0]
    if np.any(edge != 0.0):
        w[:, 1] = _unit(np.broadcast_to(edge, x.shape))  # along the edge
    old, new = _both(kind, centres, radii, x, w)
    # a ray through a ball of radius 0, or along an edge between such balls, only touches the
    # hull: either answer is right there (rounding); everywhere else they are the same
    touching = 2 if radii[0] == 0.0 else 0
    assert np.array_equal(old[:, touching:], new[:, touching:])
    assert touching or np.all(new[:, 0])               # a ray through a ball's centre meets it
