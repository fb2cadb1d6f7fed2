"""An equirectangular environment image projected into the world's SH block (pure numpy).

Blender's convention (its Environment Texture node, default Equirectangular projection, the
world direction w unit, z up, as Cycles samples it; checked by rendering on 5.0.1):

    u = 0.5 - atan2(w_y, w_x) / (2 pi)      (column: u = (i + 0.5) / W, i = 0 .. W-1)
    v = 0.5 + asin(w_z) / pi                (row:    v = (j + 0.5) / H, j = 0 .. H-1)

so the image's centre column looks along +X, u = 0.25 along +Y, u = 0.75 along -Y, its left
and right edges along -X; ``v = 1`` is the zenith (+Z), ``v = 0`` the nadir. Rows come as
Blender's ``Image.pixels`` gives them: **row 0 is the bottom of the image (the nadir side)**
(``first_row="top"`` for images read top row first, as most image libraries give them).
Pixels are linear radiance (scene-linear RGB, Blender's float buffer); a 4th channel (alpha)
is ignored, as the Background's Color ignores it.

Projection: c_lm,c = sum over pixels of L_c(w) Y_lm(w) dOmega, w at the pixel's centre,
Y_lm ``models.world_sh.sh_basis`` (the engine's real SH, its constants), dOmega the pixel's
exact solid angle (2 pi / W) (cos theta_top - cos theta_bottom) = (2 pi / W) 2 sin(pi / 2H)
sin(theta): the sin(theta) weight per row (theta the polar angle of the row's centre); the
weights sum to 4 pi. Order 2 (4 coefficients) or 3 (9).

A low-order SH of an image with a bright, small source rings: its radiance goes negative on
some directions. The engine clamps it at 0 per channel (``models.world_sh``, docs/world.md);
:func:`project_equirect` reports it (``Projection.negative``, ``Projection.minimum``) and the
block itself is unchanged (the clamp is the engine's, applied where it evaluates).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .models.world_sh import channels, fibonacci_sphere, sh_basis
from .scene_world import SH_ORDERS, WORLD_VERSION
from .types import World

#: how the image's rows are ordered: Blender's Image.pixels (bottom first) or top first
FIRST_ROWS = ("bottom", "top")
#: pixels projected per step (bounds the working memory to a few tens of MB)
CHUNK_PIXELS = 1 << 18


class Projection(NamedTuple):
    """``block``: the world block (version 1, type "sh", JSON-ready, ``scene_world.read_world``
    reads it); ``negative``: True when the projected radiance of some channel goes below 0 on
    some direction (the engine clamps it at 0); ``minimum``: the lowest per-channel radiance of
    the projection over the engine's 8192 Fibonacci directions (before strength)."""

    block: dict
    negative: bool
    minimum: float


def _pixels(image, what: str) -> np.ndarray:
    try:
        arr = np.asarray(image)
    except Exception as exc:  # a ragged list and the like
        raise ValueError(f"{what}: not an array of pixels ({exc})") from None
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{what}: pixels must be numbers, got dtype {arr.dtype}")
    if arr.ndim != 3 or arr.shape[2] not in (3, 4):
        raise ValueError(f"{what}: must be an (H, W, 3) or (H, W, 4) image, got shape "
                         f"{arr.shape}")
    if arr.shape[0] < 2 or arr.shape[1] < 2:
        raise ValueError(f"{what}: needs at least 2 x 2 pixels, got {arr.shape[1]} x "
                         f"{arr.shape[0]} (W x H)")
    rgb = arr[..., :3]
    finite = np.isfinite(rgb)
    if not finite.all():
        j, i, c = np.argwhere(~finite)[0]
        raise ValueError(f"{what}: pixel (row {j}, column {i}) channel {c} is "
                         f"{rgb[j, i, c]} (not finite); {int((~finite).sum())} such values")
    if (rgb < 0).any():
        j, i, c = np.argwhere(rgb < 0)[0]
        raise ValueError(f"{what}: pixel (row {j}, column {i}) channel {c} is "
                         f"{float(rgb[j, i, c])!r}: radiance must be >= 0")
    return rgb


def equirect_directions(height: int, width: int, first_row: str = "bottom") -> np.ndarray:
    """(height, width, 3) unit world directions of the pixel centres (module docstring)."""
    v = (np.arange(height) + 0.5) / height
    if first_row == "top":
        v = v[::-1]
    u = (np.arange(width) + 0.5) / width
    elevation = (v - 0.5) * np.pi
    phi = (0.5 - u) * 2.0 * np.pi
    ce = np.cos(elevation)[:, None]
    return np.stack([ce * np.cos(phi)[None, :], ce * np.sin(phi)[None, :],
                     np.broadcast_to(np.sin(elevation)[:, None], (height, width))], axis=-1)


def row_solid_angles(height: int, width: int, first_row: str = "bottom") -> np.ndarray:
    """(height,) the solid angle of one pixel of each row (sr); sum * width = 4 pi."""
    theta = np.pi * (1.0 - (np.arange(height) + 0.5) / height)  # polar angle, row 0 at nadir
    if first_row == "top":
        theta = theta[::-1]
    return (2.0 * np.pi / width) * 2.0 * np.sin(np.pi / (2.0 * height)) * np.sin(theta)


def project_coefficients(image, order: int = 3, first_row: str = "bottom") -> np.ndarray:
    """(order**2, 3) float64 SH coefficients of an equirectangular image (module docstring).
    ValueError for a bad shape, a non-finite or a negative pixel, a bad order or row order."""
    if isinstance(order, bool) or order not in SH_ORDERS:
        raise ValueError(f"order: must be 2 or 3 (SH bands), got {order!r}")
    if first_row not in FIRST_ROWS:
        raise ValueError(f"first_row: must be one of {', '.join(FIRST_ROWS)}, got "
                         f"{first_row!r}")
    rgb = _pixels(image, "image")
    height, width = rgb.shape[:2]
    weights = row_solid_angles(height, width, first_row)
    dirs = equirect_directions(height, width, first_row)
    out = np.zeros((order * order, 3))
    step = max(1, CHUNK_PIXELS // width)
    for a in range(0, height, step):
        basis = sh_basis(order, dirs[a:a + step]).reshape(-1, order * order)
        weighted = rgb[a:a + step].astype(np.float64) * weights[a:a + step, None, None]
        out += basis.T @ weighted.reshape(-1, 3)
    return out


def sh_block(coefficients, strength: float = 1.0) -> dict:
    """The JSON-ready world block (version 1, type "sh") of (order**2, 3) coefficients."""
    coefficients = np.asarray(coefficients, dtype=np.float64)
    order = int(round(np.sqrt(len(coefficients))))
    return {"version": WORLD_VERSION, "type": "sh", "order": order,
            "coefficients": [[float(v) for v in rgb] for rgb in coefficients],
            "strength": float(strength), "enabled": True}


def project_equirect(image, order: int = 3, strength: float = 1.0,
                     first_row: str = "bottom") -> Projection:
    """An equirectangular (H, W, 3|4) linear radiance image as the world's SH block.

    ``strength`` >= 0 (Blender's Background Strength) goes into the block's ``strength`` (the
    engine scales the radiance by it). Returns a :class:`Projection`; ValueError naming what is
    wrong for a bad image, order, strength or row order.
    """
    if (isinstance(strength, bool) or not isinstance(strength, (int, float, np.number))
            or not np.isfinite(strength) or strength < 0):
        raise ValueError(f"strength: must be a finite number >= 0, got {strength!r}")
    coefficients = project_coefficients(image, order, first_row)
    world = World(type="sh", order=order, coefficients=tuple(map(tuple, coefficients)))
    minimum = float(np.min(channels(world, fibonacci_sphere())))
    return Projection(sh_block(coefficients, strength), minimum < 0.0, minimum)
