"""The world as a light: the fraction of a receiver's world irradiance a primitive blocks.

For a receiver at x with unit normal n (world space, out of its visible side) and the world's
radiance L(w) >= 0 (world_sh.py), the unoccluded irradiance is E0 = integral over the
hemisphere H of n of L(w) n.w dw, and one primitive P's world density is

    f_P = (integral over H & dirs(P) of L(w) n.w dw) / E0     in [0, 1],

dirs(P) the directions from x whose rays meet P (rays are infinite: the world is at infinity).
0 = P blocks nothing of the sky, 1 = it hides the whole hemisphere. E0 = 0 (nothing lights the
receiver): 0. A receiver inside P: 1.

- A sphere (centre c, radius R, d = |c - x|) is the cap of axis (c - x) / d and angular radius
  a = asin(R / d). Uniform world: f = n . Phi(cap & H) / pi, exact and closed form
  (irradiance.two_caps: the cosine-weighted solid angle of the cap clipped by the horizon).
  SH world: the same exact n . Phi(cap & H) times the cap's radiance-weighted mean radiance,
  sum_k L(w_k) max(0, n.w_k) / sum_k max(0, n.w_k) over CAP_POINTS fixed directions w_k of the
  cap, divided by E0.
- Segments and triangles (the hulls of hull.py): a quadrature over the cap of their bounding
  ball: ``samples`` directions uniform in solid angle (a fixed stratified grid, cell centres),
  each weighted by L(w) max(0, n.w) |cap| / samples and kept where its ray meets the hull
  (hull.ray_meets: the exact test of reference.ray_blocked for rays with no far end, in scalar
  dot products; the joint truth ``reference_density`` keeps ray_blocked itself). A receiver
  inside the bounding ball (not the hull): the same over n's hemisphere with
  cosine-distributed directions.

Several primitives: ``combine`` folds their densities (COMBINES; compose.py's rules). The default
``DEFAULT_COMBINE`` (multiply) is the most accurate measured against the joint Monte-Carlo
``reference_density`` (docs/world.md: mean RMSE over the several-blocker cases).
"""

from __future__ import annotations

import numpy as np

from .. import compose
from .. import vectors as vec
from .hull import point_phi, ray_meets
from .irradiance import horizon_cap, two_caps
from .reference import _basis, _cap_dirs, ray_blocked
from .world_sh import irradiance, radiance

#: folds of several primitives' world densities (measured in docs/world.md)
COMBINES = ("multiply", "sum", "max")
DEFAULT_COMBINE = "multiply"
#: directions of a segment's or triangle's cap quadrature (a side x side grid)
DEFAULT_SAMPLES = 256
#: directions of a sphere's cap used for an SH world's radiance weighting (a side x side grid)
CAP_POINTS = 16
#: receivers per block of the hull quadrature: its (block, samples) arrays stay in cache
HULL_BLOCK = 512


def _grid(samples: int) -> np.ndarray:
    """(side^2, 2) cell centres of a side x side grid of [0, 1)^2 (side = round(sqrt))."""
    side = max(1, int(round(np.sqrt(max(int(samples), 1)))))
    i, k = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    return (np.stack([i, k], axis=-1).reshape(-1, 2) + 0.5) / side


def _hemisphere_dirs(n, u) -> np.ndarray:
    """(N, S, 3) cosine-distributed directions about unit normals n (N, 3), grid u (S, 2)."""
    e1, e2 = _basis(n)
    r, phi = np.sqrt(u[:, 0]), 2.0 * np.pi * u[:, 1]
    z = np.sqrt(np.maximum(1.0 - r * r, 0.0))
    return ((r * np.cos(phi))[None, :, None] * e1[:, None, :]
            + (r * np.sin(phi))[None, :, None] * e2[:, None, :] + z[None, :, None] * n[:, None, :])


def bounding_ball(prim) -> tuple[np.ndarray, float]:
    """(centre (3,), radius): a ball holding the primitive (its own radii, no falloff)."""
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    mid = pts.mean(axis=0)
    return mid, float(np.max(vec.length(pts - mid) + np.asarray(prim.radii)))


def _cap(c_rel, radius):
    """(axis (N, 3), sin a, 1 - cos a, inside (N,)) of a ball seen from the receivers."""
    d = vec.length(c_rel)
    inside = d <= radius
    k = np.where(inside, 1.0, radius / np.where(inside, 1.0, d))
    axis = c_rel / np.where(d > 0, d, 1.0)[:, None]
    omc = k * k / (1.0 + np.sqrt(np.maximum(1.0 - k * k, 0.0)))
    return axis, k, omc, inside


def _sphere(world, prim, x, n, e0):
    c = prim.points[0] - x
    axis, sin_a, omc, inside = _cap(c, float(prim.radii[0]))
    up = vec.dot(n, axis)
    # wholly above the horizon: n . Phi(cap) = pi sin^2 a (n . axis); wholly below: 0
    area = np.where(up >= sin_a, np.pi * sin_a * sin_a * up, 0.0)
    cut = np.flatnonzero((np.abs(up) < sin_a) & ~inside)
    if cut.size:
        area[cut] = np.maximum(two_caps(n[cut], (axis[cut], sin_a[cut], omc[cut]),
                                        horizon_cap(n[cut])), 0.0)
    if world.type == "uniform":
        blocked = area * (e0 / np.pi)
    else:
        dirs = _cap_dirs(axis, omc, _grid(CAP_POINTS))
        cosine = np.maximum(vec.dot(dirs, n[:, None, :]), 0.0)
        top = np.sum(radiance(world, dirs) * cosine, axis=1)
        bottom = np.sum(cosine, axis=1)
        mean = np.where(bottom > 0, top / np.where(bottom > 0, bottom, 1.0),
                        radiance(world, axis))
        blocked = area * mean
    return np.where(inside, 1.0, _ratio(blocked, e0))


def _ratio(blocked, e0):
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(e0 > 0, blocked / np.where(e0 > 0, e0, 1.0), 0.0)
    return np.clip(np.nan_to_num(f, nan=0.0), 0.0, 1.0)


def _hull(world, prim, x, n, e0, samples):
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    r = np.asarray(prim.radii, dtype=np.float64).reshape(-1)
    c = pts[:, None, None, :] - x[None, :, None, :]                     # (k, N, 1, 3)
    inside = point_phi(prim.type, c[:, :, 0, :], r) <= 0
    mid, big = bounding_ball(prim)
    axis, _sin, omc, near = _cap(mid - x, big)
    u = _grid(samples)
    blocked = np.zeros(len(x))
    groups = ((np.flatnonzero(~near & ~inside), False), (np.flatnonzero(near & ~inside), True))
    for sel, hemi in ((g[i:i + HULL_BLOCK], hemi) for g, hemi in groups
                      for i in range(0, len(g), HULL_BLOCK)):
        ns = n[sel]
        if hemi:
            dirs = _hemisphere_dirs(ns, u)
            w = np.full(dirs.shape[:2], np.pi / len(u))
        else:
            dirs = _cap_dirs(axis[sel], omc[sel], u)
            w = (2.0 * np.pi * omc[sel] / len(u))[:, None] * np.maximum(
                vec.dot(dirs, ns[:, None, :]), 0.0)
        w = w * radiance(world, dirs)
        hit = ray_meets(prim.type, c[:, sel], r, dirs)
        blocked[sel] = np.sum(np.where(hit, w, 0.0), axis=1)
    return np.where(inside, 1.0, _ratio(blocked, e0))


def density(world, prim, x, n, e0=None, samples: int = DEFAULT_SAMPLES) -> np.ndarray:
    """f_P (N,) in [0, 1] of one primitive at receivers x (N, 3) with unit normals n (N, 3)
    (module docstring); ``e0``: ``world_sh.irradiance(world, n)`` when the caller has it."""
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(n, dtype=np.float64).reshape(-1, 3)
    if len(x) == 0:
        return np.zeros(0)
    e0 = irradiance(world, n) if e0 is None else e0
    if prim.type == "sphere":
        return _sphere(world, prim, x, n, e0)
    return _hull(world, prim, x, n, e0, samples)


def uniform_spheres(centers, radii, x, n, mask=None) -> np.ndarray:
    """(P, N) densities of P spheres (centres (P, 3), radii (P,)) under a uniform world at
    receivers x (N, 3) with unit normals n, at once: R^2 n.(c - x) / d^3 (= sin^2 a n.axis) for
    a cap wholly above the horizon, 0 wholly below, 1 inside, irradiance.two_caps / pi where
    the horizon cuts it (those pairs only). ``mask`` (P, N) bool: pairs left 0 where False."""
    xc = [np.ascontiguousarray(x[:, k]) for k in range(3)]   # columns, not strided (N, 3)
    nc = [np.ascontiguousarray(n[:, k]) for k in range(3)]
    qx, qy, qz = (centers[:, k, None] - xc[k] for k in range(3))
    d2, t = qx * qx, qy * qy                            # in place: no (P, N) temporaries
    d2 += t
    d2 += np.multiply(qz, qz, out=t)
    up = qx * nc[0]
    up += np.multiply(qy, nc[1], out=t)
    up += np.multiply(qz, nc[2], out=t)                 # n . (c - x)
    r = radii[:, None]
    inside = d2 <= r * r
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        np.sqrt(d2, out=t)
        t *= d2                                         # d^3
        f = np.maximum(up, 0.0)
        f *= r * r
        f /= t
    f[inside] = 1.0
    cut = (np.abs(up) < r) & ~inside
    if mask is not None:
        f = np.where(mask, f, 0.0)
        cut &= mask
    pj, pi = np.nonzero(cut)
    if pj.size:
        d = np.sqrt(d2[pj, pi])
        axis = np.stack([qx[pj, pi], qy[pj, pi], qz[pj, pi]], axis=1) / d[:, None]
        k = radii[pj] / d
        omc = k * k / (1.0 + np.sqrt(np.maximum(1.0 - k * k, 0.0)))
        f[pj, pi] = np.clip(two_caps(n[pi], (axis, k, omc), horizon_cap(n[pi])) / np.pi,
                            0.0, 1.0)
    return np.clip(f, 0.0, 1.0, out=f)          # outside, R^2 n.(c - x) / d^3 <= (R / d)^2 < 1


#: combine -> the fold of (P, N) densities along P
REDUCE = {"sum": lambda f: np.minimum(np.sum(f, axis=0), 1.0),
          "multiply": lambda f: 1.0 - np.prod(1.0 - f, axis=0),
          "max": lambda f: np.max(f, axis=0, initial=0.0)}

#: combine -> (what a pair that adds nothing holds, the fold of those (P, N) terms along P,
#: the (N,) folded density from it): the terms are the densities f, or 1 - f for multiply
_FOLD_TERMS = {
    "sum": (0.0, lambda t: np.sum(t, axis=0), lambda s: np.minimum(s, 1.0)),
    "multiply": (1.0, lambda t: np.prod(t, axis=0), lambda p: 1.0 - p),
    "max": (0.0, lambda t: np.max(t, axis=0, initial=0.0), lambda m: m),
}


def fold_spheres(centers, radii, xc, nc, combine: str = DEFAULT_COMBINE) -> np.ndarray:
    """(N,) the densities of P spheres (centres (P, 3), radii (P,)) under a uniform world,
    folded along P by ``combine``, at receivers given as contiguous columns ``xc`` = (x, y, z)
    and unit normals ``nc`` = (n_x, n_y, n_z), each (N,) float64. Equal to
    ``REDUCE[combine](uniform_spheres(...))`` within rounding (about 1e-16 times the chunk's
    distances |c - x| over R), at a fraction of the cost: each (P, N) term is one pass into
    reused buffers; R^2 n.(c - x) is one (P, 4) x (4, N) einsum (rows R^2 (c - o, 1),
    columns (n, -n.(x - o)), o the first receiver); and a sphere whose cap every receiver sees
    wholly above its horizon (min over the receivers of n.(c - x) > R: then no receiver is
    inside it and the horizon cuts no cap) needs only the closed form R^2 n.(c - x) / d^3 (no
    two_caps, no masks). The other spheres go through ``uniform_spheres``."""
    size = len(xc[0])
    if len(radii) == 0 or size == 0:
        return np.zeros(size)
    empty, reduce, finish = _FOLD_TERMS[combine]
    radii = np.asarray(radii, dtype=np.float64)
    r2 = radii * radii
    # about the first receiver o: R^2 n.(c - x) = R^2 (c - o).n - R^2 n.(x - o), so that its
    # rounding is of the chunk's own distances, not of the coordinates' size
    o = np.array([float(c[0]) for c in xc])
    o = np.where(np.isfinite(o), o, 0.0)
    rows = np.empty((len(radii), 4))
    np.multiply(centers - o, r2[:, None], out=rows[:, :3])
    rows[:, 3] = r2
    cols = np.empty((4, size))
    cols[0], cols[1], cols[2] = nc
    np.multiply(nc[0], xc[0] - o[0], out=cols[3])
    cols[3] += nc[1] * (xc[1] - o[1])
    cols[3] += nc[2] * (xc[2] - o[2])
    np.negative(cols[3], out=cols[3])
    # R^2 n . (c - x); einsum, not matmul: numpy's matmul is a BLAS call whose threads took
    # twice the CPU of the single-threaded sum for no wall time at 1920 x 1080, and spun on
    # into the caller's next work
    up = np.einsum("pk,kn->pn", rows, cols)
    q, d2 = np.empty((len(radii), size)), np.empty((len(radii), size))
    for k in range(3):                          # d2 = |c - x|^2
        np.subtract(centers[:, k, None], xc[k], out=q)
        if k == 0:
            np.multiply(q, q, out=d2)
            continue
        q *= q
        d2 += q
    other = np.flatnonzero(up.min(axis=1) <= r2 * radii)   # some receiver cut, below or inside
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        np.sqrt(d2, out=q)
        q *= d2                                         # d^3
        up /= q                                         # f = R^2 n.(c - x) / d^3, in [0, 1)
    if combine == "multiply":
        np.subtract(1.0, up, out=up)
    if other.size:
        up[other] = empty
    folded = finish(reduce(up))
    if other.size:
        x = np.stack(xc, axis=1)
        rest = uniform_spheres(centers[other], radii[other], x, np.stack(nc, axis=1))
        folded = compose.combine(combine, folded, REDUCE[combine](rest))
    return np.clip(folded, 0.0, 1.0)


def fold(combine: str, densities, size: int) -> np.ndarray:
    """The primitives' densities folded by ``combine`` (one of COMBINES); zeros for none."""
    if combine not in COMBINES:
        raise ValueError(f"combine: must be one of {', '.join(COMBINES)}, got {combine!r}")
    out = np.zeros(size)
    for f in densities:
        out = compose.combine(combine, out, f)
    return out


def reference_density(world, prims, x, n, samples: int = 16384, seed: int = 15,
                      chunk: int = 64) -> np.ndarray:
    """The joint truth (N,): cosine-distributed random directions over n's hemisphere (seeded),
    weight L(w), a direction blocked when any primitive's exact hull meets its ray; the ratio
    of blocked to all weights (Monte Carlo, error ~ 1 / sqrt(samples)); inside any: 1."""
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(n, dtype=np.float64).reshape(-1, 3)
    u = np.random.default_rng(seed).random((int(samples), 2))
    out = np.zeros(len(x))
    for a in range(0, len(x), chunk):
        xs, ns = x[a:a + chunk], n[a:a + chunk]
        dirs = _hemisphere_dirs(ns, u)
        w = radiance(world, dirs)
        hit = np.zeros(dirs.shape[:2], dtype=bool)
        inside = np.zeros(len(xs), dtype=bool)
        for prim in prims:
            pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
            r = np.asarray(prim.radii, dtype=np.float64).reshape(-1)
            c = pts[:, None, None, :] - xs[None, :, None, :]
            inside |= point_phi(prim.type, c[:, :, 0, :], r) <= 0
            hit |= ray_blocked(prim.type, c, r, dirs, np.full(dirs.shape[:2], np.inf))
        tot = w.sum(axis=1)
        f = np.where(tot > 0, np.sum(np.where(hit, w, 0.0), axis=1) / np.where(tot > 0, tot, 1),
                     0.0)
        out[a:a + chunk] = np.where(inside, 1.0, f)
    return np.clip(out, 0.0, 1.0)
