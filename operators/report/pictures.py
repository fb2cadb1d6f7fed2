"""The comparison's pictures: sRGB images, density greys, error heatmaps, labels and grids.

Inputs are float arrays with row 0 at the *top*, linear radiance or densities (0 lit .. 1
umbra); outputs are uint8 (H, W, 3) sRGB arrays, ready for :func:`png.write_png`. NaN and inf
are drawn as 0.
"""

from __future__ import annotations

import math

import numpy as np

from .font import draw_text, wrap

#: The heatmaps map |error| 0 .. HEAT_MAX linearly onto the colour ramp (larger errors saturate).
HEAT_MAX = 0.25


def to_srgb8(linear, exposure: float = 1.0) -> np.ndarray:
    """Linear (H, W) or (H, W, 3|4) radiance -> (H, W, 3) uint8 sRGB (clipped, no tone map)."""
    a = np.nan_to_num(np.asarray(linear, dtype=np.float64)) * exposure
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    a = np.clip(a[..., :3], 0.0, 1.0)
    s = np.where(a <= 0.0031308, 12.92 * a, 1.055 * np.power(a, 1.0 / 2.4) - 0.055)
    return np.round(np.clip(s, 0.0, 1.0) * 255.0).astype(np.uint8)


def density_image(density, valid=None) -> np.ndarray:
    """A density as grey (H, W, 3) uint8: 0 (lit) white, 1 (umbra) black; invalid blue-grey."""
    d = np.clip(np.nan_to_num(np.asarray(density, dtype=np.float64)), 0.0, 1.0)
    g = np.round((1.0 - d) * 255.0).astype(np.uint8)
    out = np.repeat(g[..., None], 3, axis=2)
    if valid is not None:
        out[~np.asarray(valid, bool)] = (70, 80, 100)
    return out


# Colour ramp for |error|: black -> purple -> orange -> pale yellow (an inferno-like ramp).
_RAMP = np.array([[0, 0, 4], [87, 16, 110], [188, 55, 84], [249, 142, 9], [252, 255, 164]],
                 dtype=np.float64)


def heatmap(error, valid=None, vmax: float = HEAT_MAX) -> np.ndarray:
    """|error| (H, W) as (H, W, 3) uint8 on the ramp above, 0 .. ``vmax``; invalid pixels grey."""
    e = np.abs(np.nan_to_num(np.asarray(error, dtype=np.float64)))
    u = np.clip(e / vmax, 0.0, 1.0) * (len(_RAMP) - 1)
    i = np.minimum(u.astype(int), len(_RAMP) - 2)
    f = (u - i)[..., None]
    out = np.round(_RAMP[i] * (1.0 - f) + _RAMP[i + 1] * f).astype(np.uint8)
    if valid is not None:
        out[~np.asarray(valid, bool)] = (128, 128, 128)
    return out


def colour_bar(width: int, vmax: float = HEAT_MAX) -> np.ndarray:
    """A labelled horizontal bar of the heatmap ramp, ``width`` pixels wide."""
    ramp = heatmap(np.tile(np.linspace(0.0, vmax, width), (10, 1)), vmax=vmax)
    return label(ramp, f"|ERROR| 0 .. {vmax:g}")


def label(img, text: str, scale: int = 1, min_lines: int = 1) -> np.ndarray:
    """``img`` (uint8 (H, W, 3)) with a white strip above it holding ``text`` in black, wrapped
    onto several lines when it is wider than the image (at least ``min_lines`` lines high, so
    that tiles of one row line up)."""
    img = np.asarray(img, np.uint8)
    lines = wrap(text, img.shape[1], scale)
    n = max(len(lines), min_lines)
    strip = np.full((9 * scale * n + 4, img.shape[1], 3), 255, np.uint8)
    for i, line in enumerate(lines):
        draw_text(strip, line, 2, 2 + 9 * scale * i, scale=scale)
    return np.concatenate([strip, img], axis=0)


def grid(tiles, cols: int, gap: int = 4) -> np.ndarray:
    """Tile uint8 (h, w, 3) images (any sizes) into rows of ``cols``, white gaps between."""
    tiles = [np.asarray(t, np.uint8) for t in tiles]
    if not tiles:
        return np.full((1, 1, 3), 255, np.uint8)
    th = max(t.shape[0] for t in tiles)
    tw = max(t.shape[1] for t in tiles)
    rows = math.ceil(len(tiles) / cols)
    out = np.full((rows * (th + gap) + gap, min(cols, len(tiles)) * (tw + gap) + gap, 3), 255,
                  np.uint8)
    for k, t in enumerate(tiles):
        r, c = divmod(k, cols)
        y, x = gap + r * (th + gap), gap + c * (tw + gap)
        out[y:y + t.shape[0], x:x + t.shape[1]] = t
    return out
