"""What the models see of a light: a sphere light or a sun (``ModelLight``), plus emitter facts.

Models only ever see two kinds (``ModelLight.kind``):

- ``"sphere"``: a spherical light, centre ``center`` (3,) and radius ``radius`` >= 0
  (0 = a hard point light);
- ``"sun"``: a light at infinity, unit ``direction`` (3,) in which its light *travels* (from the
  sun towards the scene) and half-angle ``theta`` = angle / 2 >= 0 (radians; 0 = hard).

Blender's light types map as follows (``model_light``):

- point / sphere -> sphere (position, radius);
- spot -> sphere plus a cone (``cone_axis``, unit, the way the spot points; ``cone_half_angle`` =
  spot_size / 2); ``lit_mask`` says which points lie inside the cone;
- sun -> sun (theta = angle / 2, as Blender's ``angle`` is the full angular diameter);
- area -> an *equal-area* sphere light at the light's position: a sphere whose silhouette disk has
  the emitter's area, radius sqrt(area / pi) (square of side a: a / sqrt(pi); rectangle a x b:
  sqrt(a b / pi); disk of diameter a: a / 2; ellipse of diameters a, b: sqrt(a b) / 2). This is
  exact for a disk seen face on and ignores the foreshortening of the emitter seen at a slant and
  the corners of rectangles; its error against ``reference`` is listed in docs/method.md.
  The true emitter is kept (``emitter``, ``emitter_axes``, ``emitter_half_sizes``,
  ``emitter_normal``) for the ``reference`` model to sample, and for ``physical`` with receiver
  normals, which computes the emitter exactly (models/area.py); ``lit_mask`` removes the points
  behind an area light (it emits only to its front).

An area light's rotation about its normal: scene format version 2 carries it as ``tangent``
(``types.Light.tangent``, unit, perpendicular to the normal: the emitter's local +X axis, along
``size``); ``emitter_axes`` are (tangent, normal x tangent), ``size_y`` along the second. A
light without one (version 1 files) gets ``vectors.perpendicular_basis(normal)[0]``, the axes
earlier versions used. Both emitter shapes are symmetric about both axes, so the sign of the
second axis changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import vectors as vec
from .types import Light

#: ModelLight.kind values
KINDS = ("sphere", "sun")
#: ModelLight.emitter values: the true shape for the reference model to sample
EMITTERS = ("sphere", "sun", "rectangle", "ellipse")


@dataclass(frozen=True, eq=False)
class ModelLight:
    """A light as the models see it (see the module docstring).

    kind: "sphere" or "sun". center (3,) and radius (>= 0) for spheres; direction (3,), unit,
    the direction of travel, and theta (half-angle, radians, >= 0) for suns.
    emitter: the real shape ("sphere", "sun", "rectangle", "ellipse"); for rectangle/ellipse,
    emitter_axes (2, 3) unit in-plane axes, emitter_half_sizes (2,) half extents along them,
    emitter_normal (3,) unit, the side it emits to. cone_axis (3,) unit and cone_half_angle
    (radians) for spots, None otherwise. name is for messages.
    """

    kind: str
    center: np.ndarray | None = None
    radius: float = 0.0
    direction: np.ndarray | None = None
    theta: float = 0.0
    emitter: str = "sphere"
    emitter_axes: np.ndarray | None = None
    emitter_half_sizes: np.ndarray | None = None
    emitter_normal: np.ndarray | None = None
    cone_axis: np.ndarray | None = None
    cone_half_angle: float | None = None
    name: str = ""


def sphere_light(center, radius: float, name: str = "") -> ModelLight:
    """A sphere light at ``center`` (3,) with ``radius`` >= 0 (world units)."""
    return ModelLight(kind="sphere", center=_vec(center), radius=float(radius), name=name)


def sun_light(direction, angle: float, name: str = "") -> ModelLight:
    """A sun whose light travels along ``direction`` (normalised here), full angle ``angle``."""
    d = vec.safe_normalize(_vec(direction), fallback=(0.0, 0.0, -1.0))
    return ModelLight(kind="sun", direction=d, theta=0.5 * float(angle), emitter="sun", name=name)


def _vec(v) -> np.ndarray:
    return np.asarray(v, dtype=np.float64).reshape(3).copy()


def area_equivalent_radius(shape: str, size: float, size_y: float) -> float:
    """Radius of the sphere light whose silhouette has the area of the emitter (see module)."""
    a = float(size)
    b = float(size_y) if shape in ("RECTANGLE", "ELLIPSE") else a
    if shape in ("DISK", "ELLIPSE"):
        return 0.5 * float(np.sqrt(a * b))
    return float(np.sqrt(a * b / np.pi))


def _map_point(light: Light) -> ModelLight:
    return sphere_light(light.position, light.radius, light.name)


def _map_spot(light: Light) -> ModelLight:
    axis = vec.safe_normalize(_vec(light.direction), fallback=(0.0, 0.0, -1.0))
    return ModelLight(kind="sphere", center=_vec(light.position), radius=float(light.radius),
                      cone_axis=axis, cone_half_angle=0.5 * float(light.spot_size),
                      name=light.name)


def _map_sun(light: Light) -> ModelLight:
    return sun_light(light.direction, light.angle, light.name)


def _map_area(light: Light) -> ModelLight:
    shape = light.shape
    normal = vec.safe_normalize(_vec(light.direction), fallback=(0.0, 0.0, -1.0))
    u = (vec.perpendicular_basis(normal)[0] if light.tangent is None
         else vec.safe_normalize(_vec(light.tangent)))
    v = np.cross(normal, u)                    # (u, v, normal) right-handed, as perpendicular_basis
    a = float(light.size)
    b = float(light.size_y) if shape in ("RECTANGLE", "ELLIPSE") else a
    emitter = "ellipse" if shape in ("DISK", "ELLIPSE") else "rectangle"
    return ModelLight(kind="sphere", center=_vec(light.position),
                      radius=area_equivalent_radius(shape, a, b), emitter=emitter,
                      emitter_axes=np.stack([u, v]), emitter_half_sizes=np.array([a, b]) / 2,
                      emitter_normal=normal, name=light.name)


#: types.Light.type -> mapping function (point lights arrive as "sphere")
_MAPPERS = {"sphere": _map_point, "point": _map_point, "spot": _map_spot, "sun": _map_sun,
            "area": _map_area}


def model_light(light: Light) -> ModelLight:
    """Map a scene ``types.Light`` to the ModelLight the models see (table in the module doc)."""
    try:
        mapper = _MAPPERS[light.type]
    except KeyError:
        raise ValueError(f"light {light.name!r}: unknown type {light.type!r}") from None
    return mapper(light)


def reaches_everywhere(light: ModelLight) -> bool:
    """True when ``lit_mask`` is True at every point: a sun, or a sphere light without a cone
    (or with one of half-angle pi) that is not a one-sided emitter."""
    if light.kind == "sun":
        return True
    cone = (light.cone_axis is not None and light.cone_half_angle is not None
            and light.cone_half_angle < np.pi)
    one_sided = light.emitter in ("rectangle", "ellipse") and light.emitter_normal is not None
    return not (cone or one_sided)


def lit_mask(light: ModelLight, x) -> np.ndarray:
    """(N,) bool: True where the light can reach x at all (ignoring occluders).

    False outside a spot's cone (angle between x - center and the cone axis > cone_half_angle)
    and behind an area light's plane ((x - center) . emitter_normal <= 0). What a point outside
    gets is the caller's choice (it receives none of this light's energy either way).
    """
    x = vec.as_points(x)
    mask = np.ones(len(x), dtype=bool)
    if reaches_everywhere(light):
        return mask
    if light.cone_axis is not None and light.cone_half_angle is not None:
        if light.cone_half_angle < np.pi:
            rel = x - light.center
            along = vec.dot(rel, light.cone_axis)
            across = vec.norm(np.cross(rel, light.cone_axis))
            mask &= np.arctan2(across, along) <= light.cone_half_angle
    if light.emitter in ("rectangle", "ellipse") and light.emitter_normal is not None:
        e = np.asarray(light.emitter_normal, dtype=np.float64)
        c = np.asarray(light.center, dtype=np.float64)
        # (x - c) . e > 0 written x . e > c . e: no (N, 3) difference over the whole image
        mask &= vec.dot(x, e) > float(c @ e)
    return mask


def above_horizon(light: ModelLight, x, normals) -> np.ndarray:
    """(N,) bool: True where some part of the light lies above the horizon of a receiver at x
    (N, 3) with unit normal ``normals`` (N, 3) (the open half-space n . (y - x) > 0), and where
    the normal row is zero (no usable normal: the solid-angle fraction, the whole light counts).

    Sphere light (centre s, radius r): n . (s - x) + r > 0. Sun (travel d, half-angle theta):
    n . (-d) > -sin(theta). Area light (the true emitter, centre c, half sizes h along axes
    e1, e2): n . (c - x) + |h1 n.e1| + |h2 n.e2| > 0 (rectangle), n . (c - x) +
    sqrt((h1 n.e1)^2 + (h2 n.e2)^2) > 0 (ellipse). Where it is False the receiver gets none of
    the light's irradiance: E_unoccluded = 0, and its density is 0 (``evaluate`` never
    evaluates it, like a point outside a spot's cone).
    """
    x = vec.as_points(x)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if light.kind == "sun":
        none = (n[:, 0] == 0.0) & (n[:, 1] == 0.0) & (n[:, 2] == 0.0)   # 4x faster than any()
        up = vec.dot(n, -np.asarray(light.direction, dtype=np.float64))
        return none | (up > -np.sin(min(float(light.theta), 0.5 * np.pi)))
    c = np.asarray(light.center, dtype=np.float64).reshape(3)
    # n . (c - x) on the columns: no (N, 3) temporary (bit for bit vec.dot(n, c - x))
    height = n[:, 0] * (c[0] - x[:, 0]) + n[:, 1] * (c[1] - x[:, 1]) + n[:, 2] * (c[2] - x[:, 2])
    up = height > 0.0           # the centre above: up whatever the reach (>= 0), normal nonzero
    if np.all(up):
        return up
    low = np.flatnonzero(~up)
    n, height = n[low], height[low]
    none = (n[:, 0] == 0.0) & (n[:, 1] == 0.0) & (n[:, 2] == 0.0)   # 4x faster than any(axis=1)
    if light.emitter in ("rectangle", "ellipse") and light.emitter_axes is not None:
        h = np.asarray(light.emitter_half_sizes, dtype=np.float64)
        ax = np.asarray(light.emitter_axes, dtype=np.float64)
        s1, s2 = h[0] * vec.dot(n, ax[0]), h[1] * vec.dot(n, ax[1])
        reach = (np.abs(s1) + np.abs(s2) if light.emitter == "rectangle"
                 else np.sqrt(s1 * s1 + s2 * s2))
    else:
        reach = float(light.radius)
    up[low] = none | (height + reach > 0.0)
    return up
