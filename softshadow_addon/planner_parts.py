"""Smaller balls that cover a segment or a triangle: culling tighter than its one ball (issue 13).

planner.primitive_balls bounds a primitive by one ball; a segment of length 1.8 and radius 0.54
gets a ball of radius 1.44, whose shadow is much wider than the capsule's. Here a segment or
triangle is also covered by a few smaller balls (its *parts*), and the planner drops a tile or
point that the primitive's ball keeps when no part's cap meets the (widened) light's cap.

Parts. The hull of the balls (c_i, r_i) of a segment or triangle is the union over barycentric
weights l of the balls (sum l_i c_i, sum l_i r_i) (the hull of a union of convex sets is the
union of their convex combinations, and a convex combination of balls is the ball of the
combined centre and radius). Cut the simplex of weights into the n^k-1 sub-simplices of its
regular grid of order n (a segment: n pieces; a triangle: n^2 sub-triangles). Over one
sub-simplex the centre stays in the hull of its grid vertices v and the radius below their
largest radius, so its balls lie in the ball about the mean m of the v of radius
max |v - m| + max r_v (+ a slack for rounding): the parts' union holds the primitive (with its
falloff radii where it is evaluated with them, as primitive_balls).

Why the parts may replace the ball in the cap test. Every model's density at x is 0 unless the
primitive's own directions from x (or those of a ball inside it: the paper family's
interpolated sphere, physical's closest ball of a cell) meet the light's cap widened by
planner.LIGHT_WIDEN, or x lies in the primitive, or in the widened light (planner.py's module
doc: the one bounding ball only stands in for those directions). The parts hold the
primitive, so their caps hold its directions. Hence the kept set is the ball's test AND
(x in a part, or in the widened light, or some part's cap meets the light's cap): the "near"
half of the ball's test (its nearest point nearer than the light's farthest) is left to the
primitive's ball, which holds every part of the primitive, so nothing is dropped that the
ball's test with any ball inside the primitive would keep. Spheres have no parts (their ball
is exact): their culling is unchanged.
"""

from __future__ import annotations

import numpy as np

from .planner import LightBound, support
from .tiling import index_runs

#: the grid order n per primitive type (a segment: n pieces; a triangle: n^2 sub-triangles)
ORDER = {"segment": 4, "triangle": 3}
#: relative slack of a part's radius (the rounding of its grid vertices)
PART_SLACK = 1e-12


def _grid(order: int, k: int):
    """The sub-simplices of the regular grid of order ``order`` on the simplex of ``k`` weights
    (k = 2, 3): (s, k, k) barycentric weights of each sub-simplex's vertices."""
    n = order
    if k == 2:
        a = np.arange(n)
        lo = np.stack([1.0 - a / n, a / n], axis=1)
        hi = np.stack([1.0 - (a + 1) / n, (a + 1) / n], axis=1)
        return np.stack([lo, hi], axis=1)

    def w(i, j):
        return (1.0 - (i + j) / n, i / n, j / n)

    simplices = []
    for i in range(n):
        for j in range(n - i):
            simplices.append((w(i, j), w(i + 1, j), w(i, j + 1)))          # pointing up
            if i + j < n - 1:
                simplices.append((w(i + 1, j), w(i, j + 1), w(i + 1, j + 1)))
    return np.array(simplices)


def primitive_parts(prim, falloff: bool) -> tuple[np.ndarray, np.ndarray]:
    """The parts of one primitive: centres (m, 3) and radii (m,), m = 0 for a sphere (module
    doc). ``falloff``: the parts hold the balls of the falloff radii too."""
    if prim.type not in ORDER:
        return np.zeros((0, 3)), np.zeros(0)
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(prim.radii, dtype=np.float64).reshape(-1)
    if falloff:
        radii = np.maximum(radii, np.asarray(prim.falloff_radii, dtype=np.float64).reshape(-1))
    weights = _grid(ORDER[prim.type], len(pts))                       # (s, k, k)
    origin = pts[0]
    verts = np.einsum("svk,kd->svd", weights, pts - origin)           # (s, k, 3) about pts[0]
    vr = np.einsum("svk,k->sv", weights, radii)
    mid = verts.mean(axis=1)
    spread = np.sqrt(np.sum((verts - mid[:, None, :]) ** 2, axis=2)).max(axis=1)
    scale = float(np.max(np.abs(pts))) + float(radii.max())
    rad = (spread + vr.max(axis=1)) * (1.0 + PART_SLACK) + PART_SLACK * scale
    return mid + origin, rad


def scene_parts(prims, falloff) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every primitive's parts: centres (M, 3), radii (M,) and ``starts`` (P + 1,): the parts
    of primitive j are rows starts[j]:starts[j + 1] (none for a sphere)."""
    each = [primitive_parts(p, bool(f)) for p, f in zip(prims, falloff, strict=True)]
    counts = np.array([len(r) for _c, r in each], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)])
    if starts[-1] == 0:
        return np.zeros((0, 3)), np.zeros(0), starts
    return (np.concatenate([c for c, _r in each]), np.concatenate([r for _c, r in each]),
            starts)


def parts_meet(parts, owner: np.ndarray, t: np.ndarray, rho, bound: LightBound) -> np.ndarray:
    """(n,) bool: may a part of primitive ``owner[i]`` shadow a point of the ball (t[i],
    rho[i]) (planner.support without its depth half, the tile argument of planner.py)? True
    wherever the owner has no parts (a sphere): the caller ANDs this with the primitive's own
    ball test (module doc)."""
    centers, radii, starts = parts
    owner = np.asarray(owner, dtype=np.int64)
    out = np.ones(len(owner), dtype=bool)
    counts = starts[owner + 1] - starts[owner]
    rows = np.flatnonzero(counts)
    if rows.size == 0:
        return out
    counts = counts[rows]
    part = index_runs(starts[owner[rows]], counts)
    row = np.repeat(rows, counts)
    hit = support(np.take(centers, part, axis=0), np.take(radii, part),
                  np.take(t, row, axis=0), np.take(rho, row), bound, near=False)
    out[rows] = np.logical_or.reduceat(hit, np.concatenate([[0], np.cumsum(counts)[:-1]]))
    return out
