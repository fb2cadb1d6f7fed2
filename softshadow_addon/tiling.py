"""Point order and tiles: the receivers cut into compact runs for the planner's culling.

Tiles are 16 x 16 pixel blocks for an (H, W) image (pixels row-major inside a block, blocks in
the Morton order of their (block row, block column)); for (N, 3) input, the cells of an octree
of the points' bounding box in Morton order, cut into runs of at most ``TILE_POINTS``. Each tile
has a bounding ball (centre, radius) in world units; consecutive tiles are spatially close, so
runs of them (chunks, ``chunk_ranges``) are compact too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .vectors import length

TILE_POINTS = 256  # points per tile of a point list
IMAGE_BLOCK = 16  # an image's tiles are IMAGE_BLOCK x IMAGE_BLOCK pixels
SUB_BLOCK = 4  # a whole image tile's sub-tiles (the finer umbra test) are 4 x 4 pixels

_SPREAD = {  # stride -> ((shift, mask), ...): the classic bit-interleaving steps
    2: ((16, 0x0000FFFF0000FFFF), (8, 0x00FF00FF00FF00FF), (4, 0x0F0F0F0F0F0F0F0F),
        (2, 0x3333333333333333), (1, 0x5555555555555555)),
    3: ((32, 0x001F00000000FFFF), (16, 0x001F0000FF0000FF), (8, 0x100F00F00F00F00F),
        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)),
}
_SPREAD_BITS = {2: 0xFFFFFFFF, 3: 0x1FFFFF}  # how many low bits each stride keeps (32, 21)


def _spread_bits(v: np.ndarray, stride: int) -> np.ndarray:
    """Spread the low bits of ``v`` so that ``stride - 1`` zero bits separate them (uint64)."""
    out = v.astype(np.uint64) & np.uint64(_SPREAD_BITS[stride])
    for shift, mask in _SPREAD[stride]:
        out = (out | (out << np.uint64(shift))) & np.uint64(mask)
    return out


def morton_order(points: np.ndarray, finite: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the finite rows of ``points`` (N, 3) in Morton order, and their sorted codes.

    The code is that of the position quantised to a 1024^3 grid over the points' bounding box.
    """
    idx = np.flatnonzero(finite)
    if idx.size == 0:
        return idx, np.zeros(0, dtype=np.uint64)
    pts = points[idx]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    cells = np.clip(((pts - lo) / span * 1023.0).astype(np.int64), 0, 1023)
    code = (_spread_bits(cells[:, 0], 3) | (_spread_bits(cells[:, 1], 3) << np.uint64(1))
            | (_spread_bits(cells[:, 2], 3) << np.uint64(2)))
    order = np.argsort(code, kind="stable")
    return idx[order], code[order]


def morton_tiles(codes: np.ndarray, tile_points: int = TILE_POINTS) -> np.ndarray:
    """Tile starts for points sorted by Morton ``codes``: tiles never straddle a grid cell.

    A run of consecutive Morton codes can jump across the box, so tiles are the cells of the
    finest octree level whose mean occupancy is at least tile_points / 4, each cell cut into
    runs of at most ``tile_points``; every tile then lies inside one cell.
    """
    n = codes.size
    if n == 0:
        return np.zeros(1, dtype=np.int64)
    for level in range(11):
        cell = codes >> np.uint64(3 * level)
        new = np.concatenate([[True], cell[1:] != cell[:-1]])
        if np.count_nonzero(new) * (tile_points // 4) <= n:
            break
    first = np.flatnonzero(new)
    group = np.cumsum(new) - 1
    pos = np.arange(n) - first[group]
    split = new | (pos % tile_points == 0)
    return np.append(np.flatnonzero(split), n).astype(np.int64)


def image_order(finite: np.ndarray, shape: tuple[int, int], block: int = IMAGE_BLOCK):
    """Pixels (row-major indices) of an (H, W) image cut into ``block`` x ``block`` tiles.

    Returns (order, starts): the finite pixels tile by tile, tiles in the Morton order of their
    (block row, block column), pixels row-major inside a tile; tile i is
    ``order[starts[i]:starts[i + 1]]`` (empty tiles left out).
    """
    height, width = shape
    hb, wb = -(-height // block), -(-width // block)
    _brow, _bcol, by_code = _block_morton(height, width, block)
    grid = np.full((hb * block, wb * block), -1, dtype=np.int64)
    grid[:height, :width] = np.arange(height * width).reshape(height, width)
    tiles = grid.reshape(hb, block, wb, block).transpose(0, 2, 1, 3).reshape(hb * wb, -1)
    tiles = tiles[by_code]
    keep = tiles >= 0
    keep[keep] = finite[tiles[keep]]
    order = tiles[keep]
    counts = keep.sum(axis=1)
    starts = np.concatenate([[0], np.cumsum(counts[counts > 0])]).astype(np.int64)
    return order, starts


@dataclass(frozen=True)
class Tiling:
    """Points cut into tiles of consecutive (Morton-ordered) points.

    Tile i holds ``starts[i + 1] - starts[i]`` points, ``points_of(i, i + 1)`` (indices into
    the caller's flattened points), and lies in the ball (``centers[i]``, ``radii[i]``).
    ``order`` (n,) lists the tiles' points one tile after the other; for a whole image it is
    None and ``blocks`` (T, 2) (block row, block column) and ``shape`` (H, W) give each tile's
    pixels on demand (no image-sized index array).
    """

    order: np.ndarray | None
    starts: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    blocks: np.ndarray | None = None
    shape: tuple[int, int] | None = None

    @property
    def count(self) -> int:
        return len(self.starts) - 1

    def points_of(self, a: int, b: int) -> np.ndarray:
        """Indices of the points of tiles a..b-1, tile after tile (row-major in a block)."""
        if self.order is not None:
            return self.order[self.starts[a]:self.starts[b]]
        return block_pixels(self.blocks[a:b], self.shape)


def block_pixels(blocks: np.ndarray, shape: tuple[int, int], block: int = IMAGE_BLOCK):
    """Row-major pixel indices of the ``block`` x ``block`` tiles ``blocks`` (k, 2) of an
    (H, W) image, tile after tile, row-major inside a tile (pixels off the image left out)."""
    height, width = shape
    step = np.arange(block)
    rows = blocks[:, 0, None] * block + step                  # (k, block)
    cols = blocks[:, 1, None] * block + step
    idx = rows[:, :, None] * width + cols[:, None, :]         # (k, block, block)
    if rows.size and rows.max() < height and cols.max() < width:
        return idx.reshape(-1)                                # whole tiles: no mask
    inside = (rows < height)[:, :, None] & (cols < width)[:, None, :]
    return idx[inside]


def tile_bounds(sorted_points: np.ndarray, starts: np.ndarray):
    """Bounding balls (centres, radii) of the runs ``sorted_points[starts[i]:starts[i+1]]``."""
    if len(starts) < 2:
        return np.zeros((0, 3)), np.zeros(0)
    lo = np.minimum.reduceat(sorted_points, starts[:-1], axis=0)
    hi = np.maximum.reduceat(sorted_points, starts[:-1], axis=0)
    return 0.5 * (lo + hi), 0.5 * length(hi - lo)


def _block_morton(height: int, width: int, block: int = IMAGE_BLOCK):
    """(block rows, block columns, their order by Morton code) of an image's tiles."""
    hb, wb = -(-height // block), -(-width // block)
    brow, bcol = np.divmod(np.arange(hb * wb), wb)
    by_code = np.argsort(_spread_bits(brow, 2) | (_spread_bits(bcol, 2) << np.uint64(1)))
    return brow, bcol, by_code


def _block_reduce(arr: np.ndarray, ufunc, block: int, axis: int) -> np.ndarray:
    """``ufunc`` over consecutive runs of ``block`` along ``axis`` (0 or 1) of an (H, W, 3)
    array, the last run shorter where the size is not a multiple: whole runs by a reshape (one
    streaming pass, unlike reduceat along a leading axis), the rest apart."""
    size = arr.shape[axis]
    whole = size - size % block
    head = arr[:whole] if axis == 0 else arr[:, :whole]
    shape = list(arr.shape)
    shape[axis:axis + 1] = [whole // block, block]
    parts = [ufunc.reduce(head.reshape(shape), axis=axis + 1)]
    if whole < size:
        tail = arr[whole:] if axis == 0 else arr[:, whole:]
        parts.append(ufunc.reduce(tail, axis=axis, keepdims=True))
    return np.concatenate(parts, axis=axis) if len(parts) > 1 else parts[0]


def image_tiling(points: np.ndarray, shape: tuple[int, int], block: int = IMAGE_BLOCK) -> Tiling:
    """The tiling of :func:`image_order` for an image whose every pixel is a receiver, without
    gathering the points: the blocks' bounds are reduced straight from the (H, W, 3) image."""
    height, width = shape
    img = points.reshape(height, width, 3)
    lo = _block_reduce(_block_reduce(img, np.minimum, block, 0), np.minimum, block, 1)
    hi = _block_reduce(_block_reduce(img, np.maximum, block, 0), np.maximum, block, 1)
    lo, hi = lo.reshape(-1, 3), hi.reshape(-1, 3)
    brow, bcol, by_code = _block_morton(height, width, block)
    lo, hi = lo[by_code], hi[by_code]
    blocks = np.stack([brow[by_code], bcol[by_code]], axis=1)
    counts = (np.minimum(block, height - blocks[:, 0] * block)
              * np.minimum(block, width - blocks[:, 1] * block))
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return Tiling(None, starts, 0.5 * (lo + hi), 0.5 * length(hi - lo), blocks, (height, width))


def make_tiling(points: np.ndarray, finite: np.ndarray | None, image_shape=None,
                tile_points: int = TILE_POINTS) -> Tiling:
    """Order the finite points and cut them into tiles.

    ``image_shape`` (H, W): the points are an image's pixels, row-major; tiles are 16 x 16
    blocks (:func:`image_order`; :func:`image_tiling` when every pixel counts). Otherwise tiles
    are runs of ``tile_points`` points in Morton order (:func:`morton_order`). Only rows with
    ``finite`` True are tiled (``finite`` None: every row).
    """
    if image_shape is not None and finite is None:
        return image_tiling(points, image_shape)
    if finite is None:
        finite = np.ones(len(points), dtype=bool)
    if image_shape is not None:
        order, starts = image_order(finite, image_shape)
    else:
        order, codes = morton_order(points, finite)
        starts = morton_tiles(codes, tile_points)
    if order.size == 0:
        starts = np.zeros(1, dtype=np.int64)
    centers, radii = tile_bounds(points[order], starts)
    return Tiling(order, starts, centers, radii)


def chunk_ranges(tiling: Tiling, chunk_points: int) -> list[tuple[int, int]]:
    """Consecutive tile ranges [a, b) holding about ``chunk_points`` points each (>= 1 tile)."""
    per = max(1, chunk_points // max(1, int(np.max(np.diff(tiling.starts), initial=1))))
    return [(a, min(a + per, tiling.count)) for a in range(0, tiling.count, per)]


def sub_offsets(tiling: Tiling) -> np.ndarray:
    """(S, s) int: the offsets, inside a whole tile (``TILE_POINTS`` = IMAGE_BLOCK^2 points, in
    the tiling's order), of the points of each of its S sub-tiles: the ``SUB_BLOCK`` x
    ``SUB_BLOCK`` pixel blocks of an image's tile (pixels row-major inside the tile), else runs
    of TILE_POINTS / S consecutive points (compact too: Morton order)."""
    per = IMAGE_BLOCK // SUB_BLOCK
    idx = np.arange(TILE_POINTS)
    if tiling.blocks is None:
        return idx.reshape(per * per, -1)
    return (idx.reshape(per, SUB_BLOCK, per, SUB_BLOCK).transpose(0, 2, 1, 3)
            .reshape(per * per, SUB_BLOCK * SUB_BLOCK))


def index_runs(first: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenated ``arange(first[i], first[i] + lengths[i])`` for every i (vectorised)."""
    if lengths.size and np.all(lengths == lengths[0]):   # whole tiles alike: one broadcast add
        return (first[:, None] + np.arange(lengths[0])).ravel()
    ends = np.cumsum(lengths)
    return np.arange(ends[-1]) + np.repeat(first - (ends - lengths), lengths)
