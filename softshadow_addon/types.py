"""Plain data types shared by the whole engine.

Conventions (everything in world units, float64):
- positions are (3,) arrays; a sun's ``direction`` is the unit direction its light *travels*
  (from the sun towards the scene);
- angles are radians; ``Light.angle`` is a sun's *full* angular diameter, as in Blender;
- shadow density f_sd: 0 = fully lit, 1 = umbra.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: largest magnitude of a coordinate, radius or other number the engine takes (world units):
#: beyond it squares and products of positions would overflow float64 in the models; the scene
#: reader refuses such numbers and ``evaluate`` treats such points like non-finite ones (0)
MAX_MAGNITUDE = 1e12

LIGHT_TYPES = ("sphere", "sun", "spot", "area")
PRIMITIVE_TYPES = ("sphere", "segment", "triangle")
BLEND_MODES = ("sum", "smooth", "union")
COMBINES = ("max", "multiply")


@dataclass(frozen=True)
class Light:
    """A light as the scene file gives it (``type`` one of LIGHT_TYPES).

    sphere/spot: ``position`` and ``radius`` (0 = hard point light). spot adds ``direction``
    (unit, the way the cone points) and ``spot_size`` (full cone angle). sun: ``direction``
    (unit, travel) and ``angle`` (full angular diameter, 0 = hard). area: ``position``,
    ``direction`` (unit, the way it emits), ``shape`` and ``size``/``size_y``, ``tangent``
    (unit, perpendicular to ``direction``: the emitter's local +X axis, along ``size``; None
    means ``vectors.perpendicular_basis(direction)[0]``) and ``spread`` (radians; pi, the only
    value the engine models: a Lambertian emitter).
    ``energy`` is informational (0 lets the planner skip the light).
    """

    name: str
    type: str
    position: np.ndarray | None = None
    radius: float = 0.0
    direction: np.ndarray | None = None
    angle: float = 0.0
    spot_size: float = np.pi
    shape: str = "SQUARE"
    size: float = 0.0
    size_y: float = 0.0
    tangent: np.ndarray | None = None
    spread: float = np.pi
    energy: float = 1.0


@dataclass(frozen=True)
class Primitive:
    """One implicit primitive; ``type`` is one of PRIMITIVE_TYPES.

    ``points`` is (k, 3): k = 1 (sphere centre), 2 (segment p, q) or 3 (triangle vertices);
    ``radii`` is (k,) and > 0. ``falloff_radii`` (k,) are the paper's r_ss (section 5), used
    for the penumbra border inside blend groups; they default to 2 x radii.
    ``group`` is None for the scene's union. ``name`` is for messages only.
    """

    type: str
    points: np.ndarray
    radii: np.ndarray
    falloff_radii: np.ndarray
    group: str | None = None
    name: str = ""


@dataclass(frozen=True)
class Group:
    """A soft-object blend group: ``blend`` is one of BLEND_MODES."""

    name: str
    blend: str = "sum"


#: World.type values: a uniform colour, or low-order real spherical harmonics (docs/world.md)
WORLD_TYPES = ("uniform", "sh")


@dataclass(frozen=True)
class World:
    """The world (the sky / an environment) as a light: ``type`` one of WORLD_TYPES.

    ``color`` (r, g, b) >= 0: a uniform world's radiance (linear, Blender's Background colour);
    ``coefficients``: an SH world's ((r, g, b), ...) of order**2 items, real SH in the order
    (l, m) = (0, 0), (1, -1), (1, 0), (1, 1), (2, -2) ... (2, 2) over world directions (z up);
    ``order`` 2 (l <= 1, 4 items) or 3 (l <= 2, 9 items). ``strength`` >= 0 scales either.
    ``enabled`` False: the world is ignored (it costs nothing). ``version``: of the world block.
    """

    type: str = "uniform"
    color: tuple = (0.0, 0.0, 0.0)
    order: int = 0
    coefficients: tuple = ()
    strength: float = 1.0
    enabled: bool = True
    version: int = 1


@dataclass(frozen=True)
class Scene:
    """A parsed, validated scene description (see docs/scene_format.md)."""

    lights: tuple[Light, ...]
    primitives: tuple[Primitive, ...]
    groups: dict[str, Group] = field(default_factory=dict)
    combine: str = "max"
    version: int = 2
    world: World | None = None
