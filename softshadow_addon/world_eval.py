"""The world's shadow density at receivers: ``evaluate_world(scene, points, normals)``.

Result: float64 in [0, 1] of the points' leading shape, the fraction of each receiver's world
irradiance (cosine-weighted over its normal's hemisphere, radiance-weighted) that the scene's
primitives block (models/world.py; docs/world.md). 0 = the whole sky reaches it.

The world needs normals: ``normals=None`` is refused (ValueError naming ``normals``). A row of
zero length or with a non-finite component, and a point with a non-finite coordinate, gets 0
(counted in the report as ``unusable``). Every primitive counts, whatever its group: blend groups
and ``scene.combine`` are for lights; the world folds its primitives by ``combine``
(models/world.py COMBINES; default DEFAULT_COMBINE, the most accurate measured).

Planning (``plan=True``): nothing is computed when ``planner.world_skip_reason`` gives a reason
(no world, disabled, black, no caster, no receiver); else the receivers are cut into tiles
(tiling.py) and a primitive is dropped at a tile where ``planner.world_keep`` proves its density
below WORLD_CULL (1/512) at every point. So planned and naive differ at a point by at most the
sum of the culled primitives' densities there, each < 1/512 (``sum`` and ``multiply`` change by
at most that sum, ``max`` by at most the largest).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import planner
from .evaluate import _as_normals, _as_points, _usable_rows
from .models import world as model
from .models.world_sh import irradiance, radiance_bound
from .tiling import chunk_ranges, make_tiling
from .types import Scene

DEFAULT_CHUNK = 16384  # points per chunk (the hull quadrature holds chunk x samples directions)
#: (point, sphere) pairs per chunk of the batched spheres: 2^17 measured fastest on the bench's
#: world (2^16: the per-chunk planning costs more; 2^18: the (P, N) buffers leave the cache)
SPHERE_BLOCK = 131072
IMAGE_TILE = 256  # the fewest points per chunk (one tile)


@dataclass(frozen=True)
class WorldEvaluation:
    """``density`` (points' leading shape, float64 in [0, 1]) and the report ``stats``."""

    density: np.ndarray
    stats: dict


def _balls(prims):
    centers = np.zeros((len(prims), 3))
    radii = np.zeros(len(prims))
    for j, prim in enumerate(prims):
        centers[j], radii[j] = model.bounding_ball(prim)
    return centers, radii


def evaluate_world(scene: Scene, points, normals, *, plan: bool = True,
                   combine: str = model.DEFAULT_COMBINE, samples: int = model.DEFAULT_SAMPLES,
                   chunk: int = DEFAULT_CHUNK) -> WorldEvaluation:
    """The world's density at ``points`` ((N, 3) or (H, W, 3) world positions) with receiver
    ``normals`` (the points' shape, world space, out of the visible side); module docstring.
    ``samples``: directions of a segment's or triangle's quadrature."""
    if normals is None:
        raise ValueError("normals: the world light needs receiver normals (its density is the "
                         "blocked part of each receiver's cosine-weighted sky); pass normals=")
    if combine not in model.COMBINES:
        raise ValueError(f"combine: must be one of {', '.join(model.COMBINES)}, "
                         f"got {combine!r}")
    x, lead, image = _as_points(points)
    early = planner.world_skip_reason(scene, None) if plan else None
    if early is not None:        # no world, disabled, black, no caster: nothing is computed
        if np.shape(normals) != lead + (3,):
            _as_normals(normals, lead)                   # the same message for a bad shape
        return WorldEvaluation(np.zeros(lead), {
            "world": None if scene.world is None else scene.world.type, "planned": plan,
            "points": len(x), "unusable": 0, "skipped": early, "combine": combine,
            "evaluations": 0, "evaluations_naive": 0, "culled": 0})
    n = _as_normals(normals, lead)
    finite, _tiling = _usable_rows(x, image)
    usable = np.any(n != 0.0, axis=1)
    if finite is not None:
        usable &= finite
    out = np.zeros(len(x))
    stats = {"world": None if scene.world is None else scene.world.type, "planned": plan,
             "points": len(x), "unusable": int(len(x) - np.count_nonzero(usable)),
             "skipped": None, "combine": combine, "evaluations": 0,
             "evaluations_naive": int(np.count_nonzero(usable)) * len(scene.primitives),
             "culled": 0}
    reason = planner.world_skip_reason(scene, int(np.count_nonzero(usable)))
    if reason is None and not plan and (scene.world is None or not scene.world.enabled):
        reason = "disabled"
    stats["skipped"] = reason
    if reason is None:
        world = scene.world
        e0 = np.zeros(len(x))
        rows = np.flatnonzero(usable)
        e0[rows] = irradiance(world, n[rows])
        run = _planned if plan else _naive
        run(scene, world, x, n, e0, usable, image, combine, samples, chunk, out, stats)
    return WorldEvaluation(out.reshape(lead), stats)


def _apply(world, prim, idx, x, n, e0, combine, samples, out):
    f = model.density(world, prim, x[idx], n[idx], e0[idx], samples)
    out[idx] = model.fold(combine, [out[idx], f], len(idx)) if combine != "sum" else \
        np.minimum(out[idx] + f, 1.0)


def _batched(scene, world) -> np.ndarray:
    """(P,) bool: the primitives evaluated together (``world.uniform_spheres``): the spheres
    under a uniform world; the others one by one."""
    return np.array([world.type == "uniform" and p.type == "sphere" for p in scene.primitives],
                    dtype=bool)


def _spheres(centers, radii, idx, x, n, combine, out, keep=None):
    """Fold the batched spheres (bounding balls ``centers`` (P_b, 3), ``radii`` (P_b,);
    ``keep`` (P_b, len(idx)) bool, or all) into out[idx]."""
    f = model.uniform_spheres(centers, radii, x[idx], n[idx], keep)
    out[idx] = model.fold(combine, [out[idx], model.REDUCE[combine](f)], len(idx))


def _naive(scene, world, x, n, e0, usable, image, combine, samples, chunk, out, stats):
    """Every primitive on every usable point, in chunks."""
    rows = np.flatnonzero(usable)
    batched = _batched(scene, world)
    batch = np.flatnonzero(batched)
    centers, radii = _balls([scene.primitives[j] for j in batch])
    step = max(1, chunk // max(1, len(batch) // 16))       # (P, N) temporaries stay small
    for a in range(0, len(rows), step):
        idx = rows[a:a + step]
        if batch.size:
            _spheres(centers, radii, idx, x, n, combine, out)
            stats["evaluations"] += len(idx) * len(batch)
        for j in np.flatnonzero(~batched):
            _apply(world, scene.primitives[j], idx, x, n, e0, combine, samples, out)
            stats["evaluations"] += len(idx)


def _columns(a, idx):
    """The rows ``idx`` of an (N, 3) array as three contiguous (len(idx),) columns."""
    return tuple(a[idx, k] for k in range(3))


def _planned(scene, world, x, n, e0, usable, image, combine, samples, chunk, out, stats):
    """Tiles of usable points; per tile the primitives ``planner.world_keep`` keeps. Chunks of
    tiles hold about SPHERE_BLOCK (point, sphere) pairs: a batched sphere kept at every tile of
    the chunk goes through ``world.fold_spheres`` (reused buffers, no mask), one kept at some
    of its tiles through ``world.uniform_spheres`` with the tiles' mask."""
    tiling = make_tiling(x, None if np.all(usable) else usable, image)
    if tiling.count == 0:
        return
    centers, radii = _balls(scene.primitives)
    lbound = radiance_bound(world)
    batched = _batched(scene, world)
    batch_all = np.flatnonzero(batched)
    hulls = np.flatnonzero(~batched)
    per = min(chunk, max(IMAGE_TILE, SPHERE_BLOCK // max(1, len(batch_all))))
    for a, b in chunk_ranges(tiling, per):
        idx = tiling.points_of(a, b)
        sizes = np.diff(tiling.starts[a:b + 1])
        first = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        lit = e0[idx]
        low = np.minimum.reduceat(np.where(lit > 0, lit, np.inf), first)
        with np.errstate(divide="ignore"):
            kappa = np.where(np.isfinite(low), np.pi * lbound / low, 0.0)
        keep = planner.world_keep(centers, radii, tiling.centers[a:b], tiling.radii[a:b],
                                  kappa)
        stats["culled"] += int(np.sum(~keep * sizes[:, None]))
        tile_of = None
        if batch_all.size:
            kb = keep[:, batch_all]
            every, some = kb.all(axis=0), kb.any(axis=0)
            full, part = batch_all[every], batch_all[some & ~every]
            f = model.fold_spheres(centers[full], radii[full], _columns(x, idx),
                                   _columns(n, idx), combine)
            if part.size:
                tile_of = np.repeat(np.arange(b - a), sizes)
                rest = model.uniform_spheres(centers[part], radii[part], x[idx], n[idx],
                                             keep[:, part].T[:, tile_of])
                f = model.fold(combine, [f, model.REDUCE[combine](rest)], len(idx))
            out[idx] = model.fold(combine, [out[idx], f], len(idx))
            stats["evaluations"] += int(np.sum(kb * sizes[:, None]))
        for j in hulls[keep[:, hulls].any(axis=0)]:
            if tile_of is None:
                tile_of = np.repeat(np.arange(b - a), sizes)
            sel = idx[keep[tile_of, j]]
            _apply(world, scene.primitives[j], sel, x, n, e0, combine, samples, out)
            stats["evaluations"] += len(sel)
