"""The planned evaluation of one light: tiles, the three culling levels, umbra tiles, models.

``planned_light`` cuts the light's receivers into tiles (tiling.make_tiling), groups the tiles
into chunks of about ``chunk`` points (the memory bound: models never see more at once), culls
chunk x primitive, then per chunk tile x primitive and point x primitive (planner.py), and
evaluates the survivors in file order with the early exit of accumulate.py. A model that can
prove a tile wholly in umbra (``Model.umbra``: density exactly 1 at every point of the tile's
ball) gets those tiles filled with 1 instead of evaluated, which is the value the model would
give there, so planning still never changes a result; the whole tiles left are then tested
again one level finer, as 16 sub-tiles (``tiling.sub_offsets``: 4 x 4 pixel blocks), so that
the tiles an umbra's edge crosses are mostly filled too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import planner, planner_parts
from .accumulate import Accumulator, UnionBatch, clean, joint_rows, joint_sets, uses_falloff
from .stages import Stages
from .tiling import TILE_POINTS, chunk_ranges, index_runs, make_tiling, sub_offsets
from .types import Scene
from .vectors import length

#: rows per point_keep call: its working arrays stay in cache (one call over the 400,000
#: point x primitive rows of a chunk: 83 ms; in blocks of 16,384: 21 ms)
POINT_BLOCK = 16384


@dataclass(frozen=True, eq=False)
class LightJob:
    """What every chunk of one planned light needs: the scene, the model and its mapped light
    ``ml``, the light's culling ``bound``, the primitives' bounding balls (``centers`` (P, 3),
    ``radii`` (P,)), which primitives use their falloff radii (``falloff`` (P,) bool), the light
    samples of sampling models, the stage timer and the segments' and triangles' smaller
    covering balls (``parts``: planner_parts.scene_parts)."""

    scene: Scene
    model: object
    ml: object
    bound: planner.LightBound
    centers: np.ndarray
    radii: np.ndarray
    falloff: np.ndarray
    samples: int
    stages: Stages
    parts: tuple


@dataclass(frozen=True, eq=False)
class ChunkResult:
    """One chunk's densities (n,), which primitives may shadow one of its tiles (P,) bool, the
    evaluations done and the points that stopped early (their result reached 1); ``pending``:
    the exact-union request left to the caller (``Accumulator.deferred``), or None."""

    densities: np.ndarray
    used: np.ndarray
    evaluations: int
    early_exits: int
    pending: tuple | None = None


class ChunkPoints:
    """One chunk's rows of ``x`` (N, 3) (points or normals) in tile order, ``sel`` (n,) their
    indices into x, gathered only where asked (``take``, or indexing by an index array): the
    planner reads a small part of most chunks, so the chunk is never copied whole."""

    __slots__ = ("x", "sel")

    def __init__(self, x: np.ndarray, sel: np.ndarray):
        self.x, self.sel = x, sel

    def __len__(self) -> int:
        return len(self.sel)

    def take(self, idx) -> np.ndarray:
        """The rows (len(idx), 3) at chunk-local indices ``idx`` (take: 3x faster than
        fancy indexing on (n, 3))."""
        return np.take(self.x, np.take(self.sel, idx), axis=0)

    __getitem__ = take


def _joint_chunk(job: LightJob, xs, tile_keep, counts, used, ns=None) -> ChunkResult:
    """A joint model's chunk: one call per set of the kept primitives on the kept points."""
    used_idx = np.flatnonzero(used)
    pts = np.repeat(tile_keep.any(axis=1), counts)
    used_set = set(used_idx.tolist())
    sets = [(g, [j for j in idx if j in used_set]) for g, idx in joint_sets(job.scene)]
    out = np.zeros(len(xs))
    evaluations = 0
    if used_idx.size and pts.any():
        with job.stages("model"):
            at = np.flatnonzero(pts)
            out[at] = joint_rows(job.scene, job.model, job.ml, xs.take(at), job.samples, sets,
                                 None if ns is None else ns.take(at))
        evaluations = int(pts.sum()) * int(used_idx.size)
    return ChunkResult(out, used, evaluations, 0)


def _fill_by_group(job: LightJob, acc, which: np.ndarray, sizes, points: np.ndarray) -> None:
    """Fill with 1 the chunk-local ``points``: runs of ``sizes`` (R,) points (an int: all alike)
    that primitive ``which`` (R,) proves in umbra, one fill per blend group (the order does not
    matter: 1 absorbs)."""
    prims = job.scene.primitives
    groups = sorted({prims[j].group for j in np.unique(which)}, key=str)
    if len(groups) == 1:
        acc.fill_umbra(groups[0], points[~acc.done[points]])
        return
    owners = np.unique(which)
    for group in groups:
        of_group = np.zeros(len(prims), dtype=bool)
        of_group[[j for j in owners if prims[j].group == group]] = True
        sel = points[np.repeat(of_group[which], sizes)]
        acc.fill_umbra(group, sel[~acc.done[sel]])


def _umbra_tiles(job: LightJob, acc, tile_keep, cand, a: int, first, counts, tiling):
    """The whole-tile umbra test of every candidate primitive at once (``Model.umbra_many``):
    the tiles proved in umbra are filled with 1; returns the pending [(j, chunk-local tiles)]
    in file order (every kept tile where there is no umbra test)."""
    cols, rows = np.nonzero(tile_keep.T)           # per primitive, its tiles ascending
    if rows.size == 0:
        return []
    which = cand[cols]
    sure = None
    if getattr(job.model, "umbra", None) is not None:
        with job.stages("umbra"):      # the scene's sphere table is cached (models/umbra.py)
            sure = job.model.umbra_many(job.scene.primitives, which, job.ml,
                                        tiling.centers[a + rows], tiling.radii[a + rows],
                                        job.falloff)
    if sure is not None and sure.any():
        with job.stages("compose"):
            hit = np.flatnonzero(sure)
            _fill_by_group(job, acc, which[hit], counts[rows[hit]],
                           index_runs(first[rows[hit]], counts[rows[hit]]))
        rows, cols = rows[~sure], cols[~sure]
    bounds = np.searchsorted(cols, np.arange(len(cand) + 1))
    return [(int(cand[c]), rows[bounds[c]:bounds[c + 1]]) for c in range(len(cand))
            if bounds[c + 1] > bounds[c]]


def _umbra_sub_tiles(job: LightJob, xs, acc, pending, a: int, first, counts,
                     tiling) -> None:
    """The umbra test one level finer: the sub-tiles (``tiling.sub_offsets``) of the whole
    tiles still ``pending`` ((j, chunk-local tiles) per primitive) that primitive j proves
    wholly in umbra are filled with 1, like whole tiles (the value the model gives there), so
    the points of a tile that an umbra's edge crosses are mostly never evaluated. One
    ``Model.umbra_many`` call for every primitive's sub-tiles."""
    whole = counts == TILE_POINTS
    if getattr(job.model, "umbra", None) is None or not pending or not whole.any():
        return
    tiles = [kept[whole[kept]] for _j, kept in pending]
    local = np.concatenate([np.full(len(t), c) for c, t in enumerate(tiles)])
    owners = np.array([j for j, _k in pending])
    tiles = np.concatenate(tiles)
    if tiles.size == 0:
        return
    # the tiles that hold no point a sub-tile test could prove in umbra: not split (one test
    # per tile instead of 16; their sub-tiles' answer would be False)
    prims = job.scene.primitives            # the balls' primitives: prims[owners[local]]
    reach = job.model.umbra_reach(prims, owners[local], job.ml, tiling.centers[a + tiles],
                                  tiling.radii[a + tiles], job.falloff)
    tiles, local = tiles[reach], local[reach]
    if tiles.size == 0:
        return
    which = owners[local]
    need = np.unique(tiles)
    off = sub_offsets(tiling)
    # gathered point-in-sub-tile first, (s, T, S, 3): the bounds reduce over the leading axis
    # (streaming; a reduce over an inner axis is several times slower)
    pts = xs.take((first[need][None, :, None] + off.T[:, None, :]).reshape(-1))
    pts = pts.reshape(off.shape[1], need.size, off.shape[0], 3)
    lo, hi = np.minimum.reduce(pts, axis=0), np.maximum.reduce(pts, axis=0)
    centers, radii = 0.5 * (lo + hi), 0.5 * length(hi - lo)          # (T, S, 3), (T, S)
    slot = np.searchsorted(need, tiles)
    per = off.shape[0]
    sure = job.model.umbra_many(prims, np.repeat(which, per), job.ml,
                                centers[slot].reshape(-1, 3), radii[slot].reshape(-1),
                                job.falloff)
    if sure is None:
        return
    ball = np.flatnonzero(sure)
    if ball.size:
        tile, sub = np.divmod(ball, per)
        filled = (first[tiles[tile]][:, None] + off[sub]).reshape(-1)
        _fill_by_group(job, acc, which[tile], off.shape[1], filled)


def _near_points(job: LightJob, xs, acc, pending, first, counts, gather=False):
    """([(j, chunk-local point indices)], batch): the points of primitive j's pending tiles,
    not done yet, that it may shadow (planner.point_keep), every primitive in one call. Points
    done later (by an earlier primitive's evaluation) are dropped at j's turn: the test is per
    point, so the order of the two filters does not matter. ``gather``: batch is (points (m,
    3), their primitives (m,), the ends (len(near),) of each entry's run in them, their
    chunk-local indices (m,)), else None."""
    if not pending:
        return [], None
    idx = [index_runs(first[kept], counts[kept]) for _j, kept in pending]
    idx = [i[~acc.done[i]] for i in idx]
    sizes = np.array([len(i) for i in idx])
    flat = np.concatenate(idx)
    if flat.size == 0:
        return [], None
    owner = np.repeat(np.array([j for j, _k in pending]), sizes)
    pts = xs.take(flat)
    keep = np.empty(len(flat), dtype=bool)
    for lo in range(0, len(flat), POINT_BLOCK):
        s = slice(lo, lo + POINT_BLOCK)
        keep[s] = planner.point_keep(pts[s], np.take(job.centers, owner[s], axis=0),
                                     np.take(job.radii, owner[s]), job.bound)
    ends = np.cumsum(sizes)
    near = [(j, i[keep[e - len(i):e]]) for (j, _k), i, e in zip(pending, idx, ends, strict=True)
            if len(i)]
    if not gather:
        return near, None
    at = np.flatnonzero(keep)
    return near, (np.take(pts, at, axis=0), owner[at], np.cumsum([len(i) for _j, i in near]),
                  flat[at])


def _batched(job: LightJob, acc, near, batch, ns=None) -> int:
    """The kept primitives' densities at their near points from one ``Model.density_many``
    call (``batch`` of ``_near_points``), folded in file order as one call each would be (the
    points done by the primitives before j are left out at j's turn): the same rows. Returns
    the evaluations done, or -1 where the model's kernel does not apply (nothing folded)."""
    pts, owners, ends, flat = batch
    with job.stages("model"):
        values = job.model.density_many(job.scene.primitives, owners, job.ml, pts, job.falloff,
                                        None if ns is None else ns.take(flat))
    if values is None:
        return -1
    prims = job.scene.primitives
    with job.stages("compose"):
        groups = {prims[j].group for j, _i in near}
        # one group with a max rule: one fold for all (``Accumulator.add_many``)
        if len(groups) == 1 and acc.add_many(groups.pop(), owners, flat,
                                             clean(values, values.size)):
            return int(values.size)
        for (j, idx), e in zip(near, ends, strict=True):
            live = ~acc.done[idx]
            if not live.any():
                continue
            f = values[e - len(idx):e][live]
            acc.add(job.scene.primitives[j].group, idx[live], clean(f, f.size), j)
    return int(values.size)


def _point_bounds(job: LightJob, xs, acc, near, ns=None) -> list:
    """The per-point test (``Model.point_bounds``) of every primitive at its near points,
    before any is evaluated: the points one proves in umbra are filled with 1 (the value it
    would give; 1 absorbs under every rule), so that those a primitive later in file order
    shadows wholly are not evaluated for the ones before it, and the points where it gives
    exactly 0 (the identity of every rule) are dropped from its own. Returns ``near`` less
    those."""
    prims = job.scene.primitives
    out = []
    for j, idx in near:
        idx = idx[~acc.done[idx]]
        if idx.size == 0:
            continue
        got = job.model.point_bounds(prims[j], job.ml, xs.take(idx),
                                     falloff=bool(job.falloff[j]),
                                     normals=None if ns is None else ns.take(idx))
        if got is not None:
            zero, one = got
            if one.any():
                acc.fill_umbra(prims[j].group, idx[one])
            idx = idx[~(zero | one)]
        out.append((j, idx))
    return out


def planned_chunk(job: LightJob, xs, tiling, tiles, keep, ns=None) -> ChunkResult:
    """Densities at the points ``xs`` of tile range ``tiles`` (a, b) for the kept primitives.

    ``xs`` are the chunk's points in tile order (``ChunkPoints`` of ``tiling.points_of(a,
    b)``), ``ns`` their normals in the same order (or None); ``keep`` (P,)
    marks the primitives that may shadow the chunk; they are culled per tile and per point,
    evaluated in file order, and points stop once their result is 1.
    """
    scene, model, stages = job.scene, job.model, job.stages
    a, b = tiles
    counts = np.diff(tiling.starts[a:b + 1])
    cand = np.flatnonzero(keep)
    with stages("cull_tiles"):
        tile_keep = planner.may_shadow(job.centers[cand], job.radii[cand], tiling.centers[a:b],
                                       tiling.radii[a:b], job.bound)
        rows, cols = np.nonzero(tile_keep)      # the segments' and triangles' parts
        tile_keep[rows, cols] = planner_parts.parts_meet(
            job.parts, cand[cols], tiling.centers[a + rows], tiling.radii[a + rows], job.bound)
    used = np.zeros(len(scene.primitives), dtype=bool)
    used[cand[tile_keep.any(axis=0)]] = True
    if getattr(model, "joint", False):
        return _joint_chunk(job, xs, tile_keep, counts, used, ns)
    acc = Accumulator(scene, len(xs), exact=(model, job.ml, xs, ns))
    cells = model.cell_record()     # this chunk's density -> acc hand-off (models/contract.py)
    first = tiling.starts[a:b] - tiling.starts[a]
    evaluations = 0
    # umbra first: a density of exactly 1 from any primitive makes the point's result 1 under
    # every rule, whatever comes before or after it, so these tiles are filled before anything
    # is evaluated and the points in them are never evaluated at all
    pending = _umbra_tiles(job, acc, tile_keep, cand, a, first, counts, tiling)
    with stages("umbra"):
        _umbra_sub_tiles(job, xs, acc, pending, a, first, counts, tiling)
    if pending and acc.done.any():      # tiles whose every point is done already: not listed
        full = np.logical_and.reduceat(acc.done, first)
        pending = [(j, kept[~full[kept]]) for j, kept in pending]
        pending = [(j, kept) for j, kept in pending if kept.size]
    batched = model.has_density_many
    with stages("cull_points"):
        near, batch = _near_points(job, xs, acc, pending, first, counts, gather=batched)
    if batch is not None:       # every primitive's points in one kernel call
        done = _batched(job, acc, near, batch, ns)
        if done >= 0:
            evaluations, near = done, []
    bounded = bool(near) and model.has_point_bounds
    if bounded:
        with stages("umbra"):
            near = _point_bounds(job, xs, acc, near, ns)
    for j, idx in near:
        prim = scene.primitives[j]
        with stages("cull_points"):
            idx = idx[~acc.done[idx]]       # points done by the primitives before j
            if idx.size:
                pts = xs.take(idx)
        if idx.size == 0:
            continue
        with stages("model"):
            f = model.density(prim, job.ml, pts, samples=job.samples,
                              falloff=bool(job.falloff[j]),
                              normals=None if ns is None else ns.take(idx),
                              cells=cells, bounded=bounded)
        with stages("compose"):
            acc.add(prim.group, idx, clean(f, idx.size), j, cells=cells)
        evaluations += int(idx.size)
    with stages("compose"):
        pending = acc.deferred()
        return ChunkResult(acc.result(), used, evaluations, int(acc.done.sum()), pending)


def planned_light(scene, light, model, ml, x, receivers, image, samples, chunk, report,
                  stages: Stages, out: np.ndarray, tiling=None, normals=None) -> None:
    """One light's densities at all points, planned, written into ``out`` (N,) (zeros where
    nothing shadows). ``receivers``: (N,) bool, the points it lights, or None for all of them;
    ``image``: (H, W) when the points are an image's pixels in row-major order; ``tiling``: the
    receivers' tiling when the caller already has it (tiling.make_tiling otherwise);
    ``normals``: (N, 3) unit or zero rows beside ``x`` (gathered with the same rows), or None."""
    falloff = np.array([uses_falloff(scene, p.group, model) for p in scene.primitives], bool)
    centers, radii = planner.primitive_balls(scene.primitives, falloff)
    bound = planner.light_bound(light, extra_radius=planner.model_radius(ml))
    job = LightJob(scene, model, ml, bound, centers, radii, falloff, samples, stages,
                   planner_parts.scene_parts(scene.primitives, falloff))
    with stages("tiling"):
        if tiling is None:
            tiling = make_tiling(x, receivers, image)
        chunks = chunk_ranges(tiling, chunk)
    with stages("cull_chunks"):
        chunk_keep = planner.cull_chunks(tiling, chunks, centers, radii, bound)
    report["tiles"] = tiling.count
    used_any = np.zeros(len(scene.primitives), dtype=bool)
    unions = UnionBatch(model, ml, scene, out)  # the exact unions, a few calls for the light
    for (a, b), keep in zip(chunks, chunk_keep, strict=True):
        if not keep.any():
            continue
        with stages("compose"):
            sel = tiling.points_of(a, b)
            xs = ChunkPoints(x, sel)
            ns = None if normals is None else ChunkPoints(normals, sel)
        res = planned_chunk(job, xs, tiling, (a, b), keep, ns)
        with stages("compose"):
            hit = np.flatnonzero(res.densities)     # out is zero on entry: the rest stays
            out[sel[hit]] = res.densities[hit]
            if res.pending is not None:
                unions.add(sel[res.pending[0]], res.pending[1:])
        used_any |= res.used
        report["evaluations"] += res.evaluations
        report["early_exits"] += res.early_exits
    with stages("compose"):
        unions.flush()
    report["primitives_culled"] = int((~used_any).sum())
    if not used_any.any():
        report["skipped"] = "no caster"
