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

Points are cut into tiles (tiling.py: 16 x 16 pixel blocks for (H, W, 3) input; for (N, 3)
input, octree cells of the points' bounding box in Morton order, cut into runs of at most 256
points), tiles in Morton order are grouped into chunks; culling runs chunk against primitive,
then tile against the surviving primitives, then point against the surviving primitives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .tiling import Tiling
from .types import Light, Scene
from .vectors import cross_length_of, length, length_of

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


def support(c: np.ndarray, radius, t: np.ndarray, rho, bound: LightBound,
            near: bool = True) -> np.ndarray:
    """May the ball (c, radius) shadow some point of the ball (t, rho)? (see the module doc)

    ``c`` and ``t`` are (..., 3); ``radius`` and ``rho`` broadcast with their leading shapes.
    ``near`` False: the depth half of the test (the ball's nearest point nearer than the
    light's farthest) is left out, only the caps' overlap is tested (planner_parts.py).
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
    overlap = angle <= reach * (1.0 + MARGIN_REL) + _tiny(scale)
    if near:
        overlap &= lc - big <= ls + light_r + MARGIN_REL * scale
    return inside | (ls <= light_r) | overlap


def may_shadow(centers, radii, t, rho, bound: LightBound) -> np.ndarray:
    """Boolean (T, P): may the ball (centers[j], radii[j]) shadow a point of ball (t[i], rho[i])?"""
    return support(centers[None, :, :], radii[None, :], t[:, None, :], rho[:, None], bound)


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


def point_keep(points: np.ndarray, center: np.ndarray, radius,
               bound: LightBound) -> np.ndarray:
    """Boolean (n,): may the ball (center (3,), radius), or per point the balls (center
    (n, 3), radius (n,): one call for many primitives, the same arithmetic), shadow each
    point? (the test of :func:`support` with rho = 0, in its algebraic form: no inverse
    trigonometry per point).

    Caps of radii alpha = asin(R / |q|) and beta (the widened light's) about q = c - x and v
    overlap when angle(q, v) <= alpha + beta (<= pi), i.e. when cos(angle) >= cos(alpha + beta):
    q.v + R l_r >= sqrt(|q|^2 - R^2) sqrt(|v|^2 - l_r^2) for a light ball of radius l_r at
    distance |v| (suns: q.w >= sqrt(|q|^2 - R^2) cos beta - R sin beta). Both sides are kept
    with a slack of POINT_SLACK |q| |v|, far above their rounding, so the test keeps every point
    that :func:`support` keeps up to that slack.
    """
    x = points
    center = np.asarray(center, dtype=np.float64)
    q = [center[..., i] - x[:, i] for i in range(3)]
    lc2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2]
    big = np.asarray(radius, dtype=np.float64)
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


# ---- the world as a light (issue 15; the bound: docs/world.md) -----------------------------

#: a primitive whose world density is provably below this at every point of a tile is culled
WORLD_CULL = 1.0 / 512.0
#: slack of the world bound for the hulls' cap quadrature (relative)
WORLD_SLACK = 0.01


def world_skip_reason(scene: Scene, receivers: int | None) -> str | None:
    """Why the world needs no evaluation at all (None: it does): the world's density is then 0
    everywhere at no cost. ``receivers`` None: not known yet (that reason is left out)."""
    from .models.world_sh import is_dark

    world = scene.world
    table = (
        (world is None, "no world"),
        (world is not None and not world.enabled, "disabled"),
        (world is not None and world.enabled and is_dark(world), "black"),
        (not scene.primitives, "no caster"),
        (receivers is not None and receivers == 0, "no receiver"),
    )
    return next((reason for cond, reason in table if cond), None)


def world_keep(centers, radii, t, rho, kappa) -> np.ndarray:
    """Boolean (T, P): may the ball (centers[j], radii[j]) block WORLD_CULL or more of the world
    irradiance of some point of the tile ball (t[i], rho[i])?

    The bound: seen from x at distance d > R from the centre, the ball is a cap of sin a = R / d,
    whose cosine-weighted solid angle above any horizon is at most pi sin^2 a (the sphere's form
    factor is largest facing it), so f <= kappa (R / d)^2 with kappa = pi L_max / E0 (1 for a
    uniform world); over the tile d >= |c - t| - rho. Kept: the tile reaches into the ball, or
    kappa (R / (|c - t| - rho))^2 (1 + WORLD_SLACK) >= WORLD_CULL. ``kappa`` (T,) per tile."""
    q = _components(centers[None, :, :], t[:, None, :])
    d = length_of(*q) - rho[:, None]
    near = d <= radii[None, :] * (1.0 + MARGIN_REL)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.asarray(kappa)[:, None] * (radii[None, :] / np.where(near, 1.0, d)) ** 2
    return near | (bound * (1.0 + WORLD_SLACK) >= WORLD_CULL)
