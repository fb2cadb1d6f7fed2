"""Planning: decide, before evaluating, what each light and primitive must compute.

Everything here is conservative: a primitive is dropped for a set of points only when no model
can give it a density there, so planning never changes a result (the tests compare
``plan=True`` with ``plan=False`` on random scenes, for every model).

The test. Let B(c, R) be a ball that holds a primitive (with its falloff radii where it is
evaluated with them, paper section 5), and let the light lie in the ball (s, r) (a sun: arrive
from directions within theta of the way to the sun). Seen from a receiver x, the light is a cap
of angular radius asin(r / |s - x|) about s - x and B a cap of radius asin(R / |c - x|) about
c - x. Every model (the exact occluded fraction, the paper's cones, the quadrature of
``physical``, the rays of ``reference``) gives 0 unless

- the two caps overlap, the light's cap first widened by LIGHT_WIDEN (``physical`` smooths
  the cap's edge by one quadrature cell, at most 0.18 of its radius), and
- B's nearest point is nearer than the light's farthest: |c - x| - R < |s - x| + r (suns:
  always).

For a tile of points in the ball (t, rho), every ray from a point x of the tile, moved by
t - x, is a ray from t that meets the balls grown by rho; so the tile is skipped when the test
fails at t for B(c, R + rho) and the light ball (s, r + rho) (:func:`may_shadow`). With r = 0
(a point light, a sun of angle 0) the test is the exact shadow cone of B: the hard-shadow path.

Points are cut into tiles (16 x 16 pixel blocks for (H, W, 3) input; for (N, 3) input, octree
cells of the points' bounding box in Morton order, cut into runs of at most 256 points), tiles
in Morton order are grouped into chunks; culling runs chunk against primitive, then tile
against the surviving primitives, then point against the surviving primitives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .types import Light, Scene
from .vectors import cross_length_of, length, length_of

TILE_POINTS = 256  # points per tile of a point list
IMAGE_BLOCK = 16  # an image's tiles are IMAGE_BLOCK x IMAGE_BLOCK pixels
MARGIN_REL = 1e-7  # relative slack of every culling test (covers rounding)
LIGHT_WIDEN = 1.25  # lights are widened by this factor in angle (asin(k sin a) >= k a)
POINT_SLACK = 1e-10  # slack of the point test's cosine comparison, relative to |q| |v|


# ---- light and primitive bounds -----------------------------------------------------------------

@dataclass(frozen=True)
class LightBound:
    """What culling needs of a light.

    ``kind`` "ball": the light lies in the ball (``position``, ``radius``). ``kind`` "sun": the
    light arrives from directions within ``half_angle`` (radians) of ``to_light`` (unit, from
    the scene towards the sun). ``hard`` is True for a point light or a sun of angle 0.
    """

    kind: str
    position: np.ndarray
    radius: float
    to_light: np.ndarray
    half_angle: float
    hard: bool


def _ball(position, radius: float) -> LightBound:
    return LightBound("ball", np.asarray(position, dtype=np.float64), float(radius),
                      np.zeros(3), 0.0, radius == 0.0)


# light type -> its bound (area lights: the ball through the corners of the rectangle)
_LIGHT_BOUNDS = {
    "sphere": lambda lt: _ball(lt.position, lt.radius),
    "spot": lambda lt: _ball(lt.position, lt.radius),
    "area": lambda lt: _ball(lt.position, 0.5 * float(np.hypot(lt.size, lt.size_y))),
    "sun": lambda lt: LightBound("sun", np.zeros(3), 0.0, -np.asarray(lt.direction, float),
                                 min(0.5 * lt.angle, 0.5 * np.pi), lt.angle == 0.0),
}


def model_radius(model_light) -> float:
    """The radius of the ball a mapped light (lights.ModelLight) presents to models (0 when it
    has none, or a non-finite one): culling widens the light's ball to at least this."""
    radius = getattr(model_light, "radius", 0.0)
    try:
        radius = float(radius)
    except (TypeError, ValueError):
        return 0.0
    return radius if np.isfinite(radius) else 0.0


def light_bound(light: Light, extra_radius: float = 0.0) -> LightBound:
    """The bound of ``light``; ``extra_radius`` widens a ball bound (never narrows it)."""
    bound = _LIGHT_BOUNDS[light.type](light)
    if bound.kind == "ball" and extra_radius > bound.radius:
        return _ball(bound.position, extra_radius)
    return bound


def primitive_balls(prims, falloff) -> tuple[np.ndarray, np.ndarray]:
    """Bounding balls (centres (P, 3), radii (P,)) of primitives.

    ``falloff`` (P,) bool: the primitive is evaluated with its falloff radii (blend groups), so
    its ball holds the balls of those radii too.
    """
    centers = np.zeros((len(prims), 3))
    radii = np.zeros(len(prims))
    by_count: dict[int, list[int]] = {}
    for j, prim in enumerate(prims):
        by_count.setdefault(len(prim.radii), []).append(j)
    for idx in by_count.values():  # vectorised per vertex count (1, 2, 3)
        pts = np.stack([prims[j].points for j in idx])  # (m, k, 3)
        own = np.stack([prims[j].radii for j in idx])
        wide = np.maximum(own, np.stack([prims[j].falloff_radii for j in idx]))
        use = np.where(np.asarray([falloff[j] for j in idx], dtype=bool)[:, None], wide, own)
        mid = pts.mean(axis=1)
        centers[idx] = mid
        radii[idx] = np.max(length(pts - mid[:, None, :]) + use, axis=1)
    return centers, radii


def _components(c: np.ndarray, t: np.ndarray):
    """The three broadcast components of ``c - t`` (both (..., 3))."""
    return [c[..., i] - t[..., i] for i in range(3)]


def _tiny(scale):
    """Angular slack (radians) for the rounding of coordinates of size ``scale``."""
    return 1e-15 * scale + 1e-12


def _reach(size, dist):
    """asin(size / dist), pi/2 where dist <= size (the ball holds the viewer)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(dist > size, size / dist, 1.0)
    return np.arcsin(np.clip(ratio, 0.0, 1.0))


def support(c: np.ndarray, radius, t: np.ndarray, rho, bound: LightBound) -> np.ndarray:
    """May the ball (c, radius) shadow some point of the ball (t, rho)? (see the module doc)

    ``c`` and ``t`` are (..., 3); ``radius`` and ``rho`` broadcast with their leading shapes.
    """
    q = _components(c, t)
    lc = length_of(*q)
    big = radius + rho
    inside = lc <= big
    if bound.kind == "sun":
        w = bound.to_light
        along = q[0] * w[0] + q[1] * w[1] + q[2] * w[2]
        angle = np.arctan2(cross_length_of(q, w), along)
        reach = _reach(big, lc) + min(LIGHT_WIDEN * bound.half_angle, 0.5 * np.pi)
        return inside | (angle <= reach * (1.0 + MARGIN_REL) + _tiny(lc + big))
    v = _components(bound.position, t)
    ls = length_of(*v)
    light_r = LIGHT_WIDEN * bound.radius + rho
    along = q[0] * v[0] + q[1] * v[1] + q[2] * v[2]
    angle = np.arctan2(cross_length_of(q, v), along)
    reach = _reach(big, lc) + _reach(light_r, ls)
    scale = lc + ls + big + light_r
    near = lc - big <= ls + light_r + MARGIN_REL * scale
    overlap = angle <= reach * (1.0 + MARGIN_REL) + _tiny(scale)
    return inside | (ls <= light_r) | (overlap & near)


def may_shadow(centers, radii, t, rho, bound: LightBound) -> np.ndarray:
    """Boolean (T, P): may the ball (centers[j], radii[j]) shadow a point of ball (t[i], rho[i])?"""
    return support(centers[None, :, :], radii[None, :], t[:, None, :], rho[:, None], bound)


# ---- point order and tiles ----------------------------------------------------------------------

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


# ---- per light decisions ------------------------------------------------------------------------

def is_hard(light: Light) -> bool:
    """True for lights of zero size: hard shadows, culled with the exact point/ray test."""
    return light_bound(light).hard


def skip_reason(light: Light, scene: Scene, receivers: int) -> str | None:
    """Why ``light`` needs no evaluation at all (None: it does). ``receivers``: points it lights."""
    table = (
        (light.energy == 0.0, "zero energy"),
        (not scene.primitives, "no caster"),
        (receivers == 0, "no receiver"),
    )
    return next((reason for cond, reason in table if cond), None)


def cull_chunks(tiling: Tiling, chunks, centers, radii, bound: LightBound) -> np.ndarray:
    """Boolean (C, P): may primitive j shadow any point of chunk i?"""
    if not chunks or len(centers) == 0:
        return np.zeros((len(chunks), len(centers)), dtype=bool)
    c, r = tiling.centers, tiling.radii[:, None]
    lo = np.array([np.min(c[a:b] - r[a:b], axis=0) for a, b in chunks])
    hi = np.array([np.max(c[a:b] + r[a:b], axis=0) for a, b in chunks])
    return may_shadow(centers, radii, 0.5 * (lo + hi), 0.5 * length(hi - lo), bound)


def point_keep(points: np.ndarray, center: np.ndarray, radius: float,
               bound: LightBound) -> np.ndarray:
    """Boolean (n,): may the ball (center, radius) shadow each point? (the test of
    :func:`support` with rho = 0, in its algebraic form: no inverse trigonometry per point).

    Caps of radii alpha = asin(R / |q|) and beta (the widened light's) about q = c - x and v
    overlap when angle(q, v) <= alpha + beta (<= pi), i.e. when cos(angle) >= cos(alpha + beta):
    q.v + R l_r >= sqrt(|q|^2 - R^2) sqrt(|v|^2 - l_r^2) for a light ball of radius l_r at
    distance |v| (suns: q.w >= sqrt(|q|^2 - R^2) cos beta - R sin beta). Both sides are kept
    with a slack of POINT_SLACK |q| |v|, far above their rounding, so the test keeps every point
    that :func:`support` keeps up to that slack.
    """
    x = points
    q = [center[i] - x[:, i] for i in range(3)]
    lc2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2]
    big = float(radius)
    big2 = big * big
    if bound.kind == "sun":
        w = bound.to_light
        beta = min(LIGHT_WIDEN * bound.half_angle, 0.5 * np.pi)
        lc = np.sqrt(lc2)
        along = q[0] * w[0] + q[1] * w[1] + q[2] * w[2]
        need = np.sqrt(np.maximum(lc2 - big2, 0.0)) * np.cos(beta) - big * np.sin(beta)
        return (lc2 <= big2) | (along + POINT_SLACK * lc >= need)
    s = bound.position
    v = [s[i] - x[:, i] for i in range(3)]
    ls2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    light_r = LIGHT_WIDEN * bound.radius
    lr2 = light_r * light_r
    lc, ls = np.sqrt(lc2), np.sqrt(ls2)
    along = q[0] * v[0] + q[1] * v[1] + q[2] * v[2]
    need = np.sqrt(np.maximum(lc2 - big2, 0.0) * np.maximum(ls2 - lr2, 0.0)) - big * light_r
    overlap = along + POINT_SLACK * lc * ls + _tiny(lc + ls) * (lc + ls) >= need
    near = lc - big <= ls + light_r + MARGIN_REL * (lc + ls + big + light_r)
    return (lc2 <= big2) | (ls2 <= lr2) | (overlap & near)


def new_stats(scene: Scene, model_name: str, planned: bool, n_points: int, non_finite: int) -> dict:
    """The report skeleton filled in by evaluate (a plain, JSON-ready dict)."""
    return {
        "model": model_name,
        "planned": planned,
        "points": n_points,
        "non_finite_points": non_finite,
        "lights": len(scene.lights),
        "primitives": len(scene.primitives),
        "lights_skipped": [],
        "hard_lights": [],
        "per_light": [],
        "evaluations": 0,
        "evaluations_naive": 0,
        "early_exits": 0,
    }
