"""Planning: decide, before evaluating, what each light and primitive must compute.

Everything here is conservative: a primitive is dropped for a set of points only when it
provably cannot shadow any of them, so planning never changes a result (the tests compare
``plan=True`` with ``plan=False``).

The test. Let B(c, R) be a ball that holds a primitive including its falloff radii (section 5
of the paper), and let the light be held by a ball (s, r) (or, for a sun, be the cone of
directions of half-angle theta around the way to the sun). A point x can be shadowed only if
some segment (for a sun: ray) from x to the light meets B, i.e. only if the distance from c to
the convex hull H(x) of x and the light is <= R. For every x in a ball (t, rho) a segment from x
that meets B(c, R) becomes, moved by t - x, a segment from t that meets B(c, R + rho); so a
whole tile of points with bounding ball (t, rho) can be skipped when
``dist(c, H(t)) > R + rho``. H(t) is a round cone (apex t, radius 0; end ball (s, r)) or, for
a sun, an infinite cone; :func:`hull_distance` gives the exact distance to it, vectorised.

Points are put in a spatially coherent order (Morton order of the pixel grid for (H, W, 3)
input, of the quantised positions for (N, 3) input), cut into tiles of consecutive points, and
tiles into chunks; culling runs chunk against primitive, then tile against the surviving
primitives, then point against the surviving primitives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .types import Light, Scene

TILE_POINTS = 256  # points per tile (a 16 x 16 block of an image)
MARGIN_REL = 1e-7  # relative slack of every culling test (covers rounding)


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


def light_bound(light: Light, extra_radius: float = 0.0) -> LightBound:
    """The bound of ``light``; ``extra_radius`` widens a ball bound (never narrows it)."""
    bound = _LIGHT_BOUNDS[light.type](light)
    if bound.kind == "ball" and extra_radius > bound.radius:
        return _ball(bound.position, extra_radius)
    return bound


def primitive_balls(prims) -> tuple[np.ndarray, np.ndarray]:
    """Bounding balls (centres (P, 3), radii (P,)) of primitives including their falloff radii."""
    if not prims:
        return np.zeros((0, 3)), np.zeros(0)
    centers = np.array([p.points.mean(axis=0) for p in prims])
    radii = np.array([
        float(np.max(np.linalg.norm(p.points - c, axis=1) + np.maximum(p.radii, p.falloff_radii)))
        for p, c in zip(prims, centers, strict=True)])
    return centers, radii


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def hull_distance(c: np.ndarray, t: np.ndarray, bound: LightBound) -> np.ndarray:
    """Distance from points ``c`` to the convex hull of point ``t`` and the light (broadcast).

    ``c`` and ``t`` are (..., 3) and broadcast against each other; negative values mean inside.
    """
    q = c - t
    qn = _norm(q)
    if bound.kind == "sun":
        w = bound.to_light
        a = q @ w
        b = _norm(np.cross(q, w))
        sin_p, cos_p = np.sin(bound.half_angle), np.cos(bound.half_angle)
        k = a * cos_p + b * sin_p
        return np.where(k <= 0.0, qn, b * cos_p - a * sin_p)
    s, r = bound.position, bound.radius
    v = s - t
    length = _norm(v)
    to_ball = _norm(c - s) - r
    with np.errstate(divide="ignore", invalid="ignore"):
        u = v / length[..., None]
        a = np.einsum("...i,...i->...", q, u)
        b = _norm(np.cross(q, u))
        sin_p = np.minimum(r / length, 1.0)
    cos_p = np.sqrt(np.maximum(1.0 - sin_p * sin_p, 0.0))
    k = a * cos_p + b * sin_p
    side = np.where(k <= 0.0, qn, np.where(k >= length * cos_p, to_ball, b * cos_p - a * sin_p))
    inside_light = ~(length > r)  # t in the light ball (or length 0 / NaN): the hull is the ball
    return np.where(inside_light, to_ball, side)


def may_shadow(centers, radii, t, rho, bound: LightBound) -> np.ndarray:
    """Boolean (T, P): may the ball (centers[j], radii[j]) shadow a point of ball (t[i], rho[i])?"""
    c = centers[None, :, :]
    tt = t[:, None, :]
    dist = hull_distance(c, tt, bound)
    scale = radii[None, :] + rho[:, None]
    slack = MARGIN_REL * (scale + _norm(c) + _norm(tt) + bound.radius) + 1e-12
    return dist <= scale + slack


# ---- point order and tiles ----------------------------------------------------------------------

def _spread_bits(v: np.ndarray, stride: int) -> np.ndarray:
    """Spread the low bits of ``v`` (uint64) so that ``stride - 1`` zero bits separate them."""
    v = v.astype(np.uint64)
    out = np.zeros_like(v)
    for bit in range(64 // stride):
        out |= ((v >> np.uint64(bit)) & np.uint64(1)) << np.uint64(bit * stride)
    return out


def morton_order(points: np.ndarray, finite: np.ndarray, image_shape=None) -> np.ndarray:
    """Indices of the finite rows of ``points`` (N, 3) in a spatially coherent (Morton) order.

    With ``image_shape`` (H, W) the rows are pixels in row-major order and are ordered by the
    Morton code of their (row, column); otherwise by the code of their positions quantised to
    a 1024^3 grid over their bounding box.
    """
    idx = np.flatnonzero(finite)
    if idx.size == 0:
        return idx
    if image_shape is not None:
        rows, cols = np.divmod(idx, image_shape[1])
        code = _spread_bits(rows, 2) | (_spread_bits(cols, 2) << np.uint64(1))
    else:
        pts = points[idx]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = np.where(hi > lo, hi - lo, 1.0)
        cells = np.clip(((pts - lo) / span * 1023.0).astype(np.int64), 0, 1023)
        code = (_spread_bits(cells[:, 0], 3) | (_spread_bits(cells[:, 1], 3) << np.uint64(1))
                | (_spread_bits(cells[:, 2], 3) << np.uint64(2)))
    return idx[np.argsort(code, kind="stable")]


@dataclass(frozen=True)
class Tiling:
    """Finite points cut into tiles of consecutive (Morton-ordered) points.

    ``order`` (n,) indexes the caller's flattened points; tile i holds
    ``order[starts[i]:starts[i + 1]]`` and lies in the ball (``centers[i]``, ``radii[i]``).
    """

    order: np.ndarray
    starts: np.ndarray
    centers: np.ndarray
    radii: np.ndarray

    @property
    def count(self) -> int:
        return len(self.starts) - 1


def tile_bounds(sorted_points: np.ndarray, starts: np.ndarray):
    """Bounding balls (centres, radii) of the runs ``sorted_points[starts[i]:starts[i+1]]``."""
    if len(starts) < 2:
        return np.zeros((0, 3)), np.zeros(0)
    lo = np.minimum.reduceat(sorted_points, starts[:-1], axis=0)
    hi = np.maximum.reduceat(sorted_points, starts[:-1], axis=0)
    return 0.5 * (lo + hi), 0.5 * _norm(hi - lo)


def make_tiling(points: np.ndarray, finite: np.ndarray, image_shape=None,
                tile_points: int = TILE_POINTS) -> Tiling:
    """Order the finite points and cut them into tiles of ``tile_points`` points."""
    order = morton_order(points, finite, image_shape)
    starts = np.append(np.arange(0, order.size, tile_points), order.size).astype(np.int64)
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


def spot_mask(light: Light, points: np.ndarray) -> np.ndarray:
    """Boolean (N,): points inside a spot light's cone (all True for other light types)."""
    if light.type != "spot":
        return np.ones(len(points), dtype=bool)
    v = points - light.position
    along = v @ light.direction
    across = _norm(np.cross(v, light.direction))
    half = 0.5 * light.spot_size
    # angle(v, direction) <= half, written without acos; the apex itself counts as inside
    return (np.arctan2(across, along) <= half + 1e-12) | (across + np.abs(along) == 0.0)


def cull_chunks(tiling: Tiling, chunks, centers, radii, bound: LightBound) -> np.ndarray:
    """Boolean (C, P): may primitive j shadow any point of chunk i?"""
    if not chunks or len(centers) == 0:
        return np.zeros((len(chunks), len(centers)), dtype=bool)
    c, r = tiling.centers, tiling.radii[:, None]
    lo = np.array([np.min(c[a:b] - r[a:b], axis=0) for a, b in chunks])
    hi = np.array([np.max(c[a:b] + r[a:b], axis=0) for a, b in chunks])
    return may_shadow(centers, radii, 0.5 * (lo + hi), 0.5 * _norm(hi - lo), bound)


def point_keep(points: np.ndarray, center: np.ndarray, radius: float,
               bound: LightBound) -> np.ndarray:
    """Boolean (n,): may the ball (center, radius) shadow each point?"""
    dist = hull_distance(center[None, :], points, bound)
    slack = MARGIN_REL * (radius + _norm(center) + _norm(points) + bound.radius) + 1e-12
    return dist <= radius + slack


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
