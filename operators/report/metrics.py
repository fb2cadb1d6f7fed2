"""Shadow-density and image errors of a comparison with Cycles (numpy only).

Conventions:
- A shadow density f_sd is 0 where a receiver pixel is fully lit by a light and 1 in its umbra.
- Images are float arrays of shape (H, W) or (H, W, 3|4) with row 0 at the *top* (the caller
  flips Blender's bottom-up buffers before they get here); radiance is linear (scene-referred).
- ``valid`` masks are boolean (H, W) or (L, H, W) arrays: True marks a receiver pixel of that light
  (not background, not a primitive's own surface, lit by it when unshadowed).
- Every function returns finite values: NaN and inf never leave this module.
"""

from __future__ import annotations

import numpy as np

#: Rec. 709 luminance weights for linear RGB.
LUMA = np.array([0.2126, 0.7152, 0.0722])

#: A pixel counts as penumbra when its true density lies strictly between these.
PENUMBRA = (0.02, 0.98)

#: Unshadowed direct light below this fraction of the light's 99th percentile is not a receiver.
LIGHT_FLOOR = 1e-3


def luminance(img) -> np.ndarray:
    """Linear luminance (H, W) of an (H, W) or (H, W, 3|4) image; non-finite values become 0."""
    a = np.asarray(img, dtype=np.float64)
    if a.ndim == 3:
        a = a[..., :3] @ LUMA
    return np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)


def true_density(lit, unlit, receiver=None, *, floor: float = LIGHT_FLOOR):
    """True shadow density of one light from its direct-light passes.

    ``lit``: the light's direct light *with* the primitives' shadows; ``unlit``: the same light
    with them removed (both (H, W) or (H, W, 3|4), linear). f_sd = 1 - lit / unlit, clipped to
    [0, 1]. ``receiver`` (bool (H, W), optional) masks out the background and the primitives' own
    pixels; pixels where ``unlit`` is below ``floor`` times its 99th percentile over the receiver
    (facing away, out of the light's reach) are not valid either.

    Returns ``(density, valid)``: float64 (H, W) in [0, 1] (0 where not valid) and bool (H, W).
    """
    lum_lit = luminance(lit)
    lum_un = luminance(unlit)
    valid = np.ones(lum_un.shape, dtype=bool) if receiver is None else np.asarray(receiver, bool)
    valid = valid & (lum_un > 0.0)
    if valid.any():
        level = float(np.percentile(lum_un[valid], 99))
        valid &= lum_un > floor * level
    density = np.zeros(lum_un.shape)
    density[valid] = 1.0 - lum_lit[valid] / lum_un[valid]
    return np.clip(density, 0.0, 1.0), valid


def penumbra_mask(truth, valid, bounds=PENUMBRA) -> np.ndarray:
    """Valid pixels whose true density lies strictly inside ``bounds`` (default 0.02 .. 0.98)."""
    t = np.asarray(truth, dtype=np.float64)
    return np.asarray(valid, bool) & (t > bounds[0]) & (t < bounds[1])


def _rms(x) -> float:
    x = np.asarray(x, dtype=np.float64)
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def density_metrics(truth, estimate, valid, penumbra=None) -> dict:
    """Errors of a shadow-density estimate against the truth, over the valid pixels only.

    ``truth``, ``estimate``: (H, W) or (L, H, W) densities; ``valid``: bool, same shape;
    ``penumbra``: bool, same shape (default ``penumbra_mask(truth, valid)``).
    Returns ``shadow_rmse``, ``max_error`` (largest |error|), ``penumbra_rmse`` (RMSE inside
    penumbrae only), ``mean_error`` (signed, estimate - truth: > 0 means too dark) and the pixel
    counts ``pixels`` and ``penumbra_pixels``. Empty masks give 0 errors.
    """
    t = np.nan_to_num(np.asarray(truth, dtype=np.float64))
    e = np.nan_to_num(np.asarray(estimate, dtype=np.float64))
    v = np.asarray(valid, bool)
    p = penumbra_mask(t, v) if penumbra is None else (np.asarray(penumbra, bool) & v)
    err = e - t
    return {
        "shadow_rmse": _rms(err[v]),
        "max_error": float(np.abs(err[v]).max()) if v.any() else 0.0,
        "penumbra_rmse": _rms(err[p]),
        "mean_error": float(err[v].mean()) if v.any() else 0.0,
        "pixels": int(v.sum()),
        "penumbra_pixels": int(p.sum()),
    }


def image_rmse(truth, estimate, mask=None) -> float:
    """Relative RMSE of a final image: RMS of (estimate - truth) over the RGB channels of the
    pixels in ``mask`` (all by default), divided by the mean of the truth there (dimensionless;
    0.01 = 1 % of the mean pixel value)."""
    t = np.nan_to_num(np.asarray(truth, dtype=np.float64))
    e = np.nan_to_num(np.asarray(estimate, dtype=np.float64))
    if t.ndim == 3:
        t, e = t[..., :3], e[..., :3]
    if mask is not None:
        m = np.asarray(mask, bool)
        t, e = t[m], e[m]
    scale = float(np.mean(np.abs(t))) if t.size else 0.0
    if scale <= 0.0:
        return 0.0
    return _rms(e - t) / scale


def reference_noise(density_a, density_b, valid, penumbra=None) -> dict:
    """Noise of a reference made as the mean of two independent half-sample renders a and b.

    Each half has variance s^2 per pixel; (a - b) has variance 2 s^2 and the mean (a + b)/2 has
    s^2 / 2, so the reference's own RMS noise is RMS(a - b) / 2. Returned over all valid pixels
    (``rms``) and inside penumbrae (``penumbra_rms``; fully lit and umbra pixels are exact when
    the shadowed and unshadowed renders share a seed).
    """
    a = np.asarray(density_a, dtype=np.float64)
    b = np.asarray(density_b, dtype=np.float64)
    v = np.asarray(valid, bool)
    mean = 0.5 * (a + b)
    p = penumbra_mask(mean, v) if penumbra is None else (np.asarray(penumbra, bool) & v)
    d = 0.5 * (a - b)
    return {"rms": _rms(d[v]), "penumbra_rms": _rms(d[p]),
            "max": float(np.abs(d[v]).max()) if v.any() else 0.0}


def light_metrics(truth, estimate, valid, penumbra=None) -> list[dict]:
    """Per light (first axis of (L, H, W) arrays): ``penumbra_rmse``, ``penumbra_bias`` (the mean
    signed error estimate - truth over the light's penumbra pixels: > 0 means too dark),
    ``penumbra_pixels``, and ``rmse`` and ``bias`` over all the light's valid (receiver) pixels
    (the world row's figure: its density is rarely exactly 0 or 1). Empty masks give 0."""
    t = np.nan_to_num(np.asarray(truth, dtype=np.float64))
    e = np.nan_to_num(np.asarray(estimate, dtype=np.float64))
    v = np.asarray(valid, bool)
    p = penumbra_mask(t, v) if penumbra is None else (np.asarray(penumbra, bool) & v)
    out = []
    for i in range(t.shape[0]):
        err = (e[i] - t[i])[p[i]]
        every = (e[i] - t[i])[v[i]]
        out.append({"penumbra_rmse": _rms(err),
                    "penumbra_bias": float(err.mean()) if err.size else 0.0,
                    "penumbra_pixels": int(err.size), "rmse": _rms(every),
                    "bias": float(every.mean()) if every.size else 0.0})
    return out


def light_noise(density_a, density_b, valid, penumbra=None) -> list[dict]:
    """Per light, the noise of a reference made of two halves a and b (see
    :func:`reference_noise`): ``rms``, ``penumbra_rms`` and ``penumbra_mean_se``, the standard
    error of the reference's own mean over the penumbra pixels, penumbra_rms / sqrt(pixels)
    (pixels' noise is independent: each pixel has its own samples)."""
    a = np.asarray(density_a, dtype=np.float64)
    b = np.asarray(density_b, dtype=np.float64)
    v = np.asarray(valid, bool)
    p = penumbra_mask(0.5 * (a + b), v) if penumbra is None else (np.asarray(penumbra, bool) & v)
    out = []
    for i in range(a.shape[0]):
        n = reference_noise(a[i], b[i], v[i], p[i])
        count = int(p[i].sum())
        out.append({"rms": n["rms"], "penumbra_rms": n["penumbra_rms"],
                    "penumbra_pixels": count,
                    "penumbra_mean_se": n["penumbra_rms"] / np.sqrt(count) if count else 0.0})
    return out
