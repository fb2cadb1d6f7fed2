"""The sub-pixel composite: with anti-aliasing k > 1 (Cycles), every sub-pixel is shadowed
with its own light and its own density, and only then averaged into a pixel.

A pixel on a silhouette holds two surfaces: a caster lit by the light and the floor behind it,
say, in its shadow. Shadowing the pixel's mean light with its mean density gets such a pixel
wrong by up to half the light's contrast (at 160 x 120, 4 of crowd.blend's 10 x 10 x 2 casters'
pixels in 10 are such edges). So with k > 1 the bake's main render is made at k x the
resolution, with the pixel's render samples shared out over its k x k sub-pixels (at least one
each, ``samples_per_subpixel``), and the composite is formed per sub-pixel and box-filtered: the
image of a pixel is the mean over its sub-pixels of (their light - their light x their density),
as a renderer would shade each sample.

The files a bake writes stay at the output resolution: the combined render and each light's
contribution box-filtered, and each light's density the contribution-weighted mean of its
sub-pixels' densities (``weighted_density``), so that a compositor that shades a pixel's light by
it (the linked "Soft Shadows" group) gives the sub-pixel composite again. EEVEE, whose TAA
samples are not sub-pixels of their own, keeps the box-filtered density of the older bake.

Units: densities are f_sd in [0, 1] (0 lit, 1 umbra); images are (H, W, 4) scene-linear RGBA.
"""

from __future__ import annotations

import math

import numpy as np

from .. import compositor, render

#: a pixel whose sub-pixels' summed light weight is at most this gets the plain mean density
#: (no light reaches it: any density composites to the same image)
TINY_WEIGHT = 1e-12
#: output rows composed at a time (``compose``): at 1920 wide and k = 4 a band's float64
#: temporaries are about 125 MB each
BAND_ROWS = 256


def wanted(options) -> bool:
    """Does this bake composite per sub-pixel? Cycles, k > 1, and a composite to make."""
    return (options["engine"] == "CYCLES" and int(options["aa"]) > 1
            and not options.get("passes_only"))


def samples_per_subpixel(options) -> int:
    """Render samples of each sub-pixel: the pixel's samples shared out over k x k sub-pixels,
    rounded up, at least 1 (so a pixel gets at least its render samples)."""
    k = int(options["aa"])
    return max(1, math.ceil(int(options["render_samples"]) / (k * k)))


def weighted_density(density, contribution, k: int) -> np.ndarray:
    """(H, W) float32 in [0, 1]: per pixel the mean of its k x k sub-pixels' ``density``
    ((H k, W k)) weighted by their light (the mean of R, G, B of ``contribution``,
    (H k, W k, >= 3), negative values as 0); where a pixel gets no light, the plain mean."""
    d = np.asarray(density, dtype=np.float64)
    w = np.clip(np.asarray(contribution, dtype=np.float64)[..., :3].mean(axis=-1), 0.0, None)
    num = render.box_filter(w * d, k)
    den = render.box_filter(w, k)
    plain = render.box_filter(d, k)
    lit = den > TINY_WEIGHT
    out = np.where(lit, num / np.where(lit, den, 1.0), plain)
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def compose(combined, lights, k: int, band: int = BAND_ROWS) -> dict:
    """The sub-pixel composite and the files at the output resolution.

    ``combined``: (H k, W k, 4) render; ``lights``: as ``compositor.composite_array`` takes them
    (``contribution`` (H k, W k, 4), ``density`` (H k, W k), ``strength``). Returns
    {"composite": (H, W, 4) float32, "combined": (H, W, 4) float32, "lights": per light in order
    (contribution (H, W, 4) float32, weighted density (H, W) float32)}. Computed ``band``
    output rows at a time, so that its float64 temporaries stay a band's size."""
    h, w = combined.shape[0] // k, combined.shape[1] // k
    out = {"composite": np.empty((h, w, 4), np.float32),
           "combined": np.empty((h, w, 4), np.float32),
           "lights": [(np.empty((h, w, 4), np.float32), np.empty((h, w), np.float32))
                      for _ in lights]}
    for y0 in range(0, h, band):
        rows = slice(y0, min(h, y0 + band))
        sub = slice(rows.start * k, rows.stop * k)
        part = [{**light, "contribution": light["contribution"][sub],
                 "density": light["density"][sub]} for light in lights]
        out["composite"][rows] = render.box_filter(
            compositor.composite_array(combined[sub], part).astype(np.float64), k)
        out["combined"][rows] = render.box_filter(np.asarray(combined[sub], np.float64), k)
        for (contribution, density), light in zip(out["lights"], part, strict=True):
            c = np.asarray(light["contribution"], dtype=np.float64)
            contribution[rows] = render.box_filter(c, k)
            density[rows] = weighted_density(light["density"], c, k)
    return out
