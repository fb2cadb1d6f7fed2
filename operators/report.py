"""Metrics, pictures and the report of a comparison with Cycles (numpy only; no bpy).

Conventions:
- A shadow density f_sd is 0 where a receiver pixel is fully lit by a light and 1 in its umbra.
- Images are float arrays of shape (H, W) or (H, W, 3|4) with row 0 at the *top* (the caller
  flips Blender's bottom-up buffers before they get here); radiance is linear (scene-referred).
- ``valid`` masks are boolean (H, W) or (L, H, W) arrays: True marks a receiver pixel of that light
  (not background, not a primitive's own surface, lit by it when unshadowed).
- Every function returns finite values: NaN and inf never leave this module.

The pictures are written by a tiny PNG writer (zlib only), with a 5x7 bitmap font for labels, so
they work inside Blender, which ships no matplotlib. The accuracy-vs-time plot uses matplotlib when
it can be imported and otherwise draws a plain raster plot and says so.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from pathlib import Path

import numpy as np

#: Rec. 709 luminance weights for linear RGB.
LUMA = np.array([0.2126, 0.7152, 0.0722])

#: A pixel counts as penumbra when its true density lies strictly between these.
PENUMBRA = (0.02, 0.98)

#: Unshadowed direct light below this fraction of the light's 99th percentile is not a receiver.
LIGHT_FLOOR = 1e-3

#: The heatmaps map |error| 0 .. HEAT_MAX linearly onto the colour ramp (larger errors saturate).
HEAT_MAX = 0.25


# ----------------------------------------------------------------------------------- metrics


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


# ----------------------------------------------------------------------------------- pictures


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


def write_png(path, img) -> Path:
    """Write an (H, W), (H, W, 3) or (H, W, 4) uint8 (or float in [0, 1]) array as an 8-bit RGB
    PNG, row 0 at the top. Returns the path."""
    a = np.asarray(img)
    if a.dtype != np.uint8:
        a = np.round(np.clip(np.nan_to_num(a.astype(np.float64)), 0.0, 1.0) * 255).astype(np.uint8)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    a = np.ascontiguousarray(a[..., :3])
    h, w = a.shape[:2]
    raw = np.concatenate([np.zeros((h, 1), np.uint8), a.reshape(h, w * 3)], axis=1).tobytes()

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(png)
    return path


def read_png(path) -> np.ndarray:
    """Read back an 8-bit RGB, non-interlaced PNG as written by ``write_png`` (for tests)."""
    data = Path(path).read_bytes()
    pos, idat, w, h = 8, b"", 0, 0
    while pos < len(data):
        n = struct.unpack(">I", data[pos:pos + 4])[0]
        tag, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        if tag == b"IHDR":
            w, h = struct.unpack(">II", body[:8])
            if body[8:10] != b"\x08\x02":
                raise ValueError(f"{path}: only 8-bit RGB PNGs are read here")
        elif tag == b"IDAT":
            idat += body
        pos += 12 + n
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 3 * w)
    if rows[:, 0].any():
        raise ValueError(f"{path}: filtered rows are not supported by this reader")
    return rows[:, 1:].reshape(h, w, 3).copy()


# 5x7 bitmap font: each glyph is 7 rows of 5 columns ('#' = ink). Lower case prints as upper.
_GLYPHS = {
    "A": (".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"),
    "B": ("####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."),
    "C": (".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."),
    "D": ("####.", "#...#", "#...#", "#...#", "#...#", "#...#", "####."),
    "E": ("#####", "#....", "#....", "####.", "#....", "#....", "#####"),
    "F": ("#####", "#....", "#....", "####.", "#....", "#....", "#...."),
    "G": (".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"),
    "H": ("#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"),
    "I": (".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "J": ("..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."),
    "K": ("#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"),
    "L": ("#....", "#....", "#....", "#....", "#....", "#....", "#####"),
    "M": ("#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"),
    "N": ("#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"),
    "O": (".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."),
    "P": ("####.", "#...#", "#...#", "####.", "#....", "#....", "#...."),
    "Q": (".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"),
    "R": ("####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"),
    "S": (".####", "#....", "#....", ".###.", "....#", "....#", "####."),
    "T": ("#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."),
    "U": ("#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."),
    "V": ("#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."),
    "W": ("#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."),
    "X": ("#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"),
    "Y": ("#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."),
    "Z": ("#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"),
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    " ": (".....",) * 7,
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    ",": (".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."),
    ":": (".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."),
    "-": (".....", ".....", ".....", "#####", ".....", ".....", "....."),
    "+": (".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."),
    "_": (".....", ".....", ".....", ".....", ".....", ".....", "#####"),
    "=": (".....", ".....", "#####", ".....", "#####", ".....", "....."),
    "/": (".....", "....#", "...#.", "..#..", ".#...", "#....", "....."),
    "(": ("...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."),
    ")": (".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."),
    "%": ("##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"),
    "|": ("..#..",) * 7,
    "?": (".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."),
}
_GLYPH_BITS = {k: np.array([[c == "#" for c in row] for row in v]) for k, v in _GLYPHS.items()}


def text_mask(text: str, scale: int = 1) -> np.ndarray:
    """Boolean (7*scale, 6*scale*len) mask of ``text`` in the 5x7 font (unknown characters: '?')."""
    cols = []
    for ch in text.upper():
        g = _GLYPH_BITS.get(ch, _GLYPH_BITS["?"])
        cols.append(np.pad(g, ((0, 0), (0, 1))))
    m = np.concatenate(cols, axis=1) if cols else np.zeros((7, 0), bool)
    return np.kron(m, np.ones((scale, scale), dtype=bool)).astype(bool)


def draw_text(img: np.ndarray, text: str, x: int, y: int, colour=(0, 0, 0), scale: int = 1):
    """Draw ``text`` into the uint8 (H, W, 3) ``img`` in place, top-left corner at (x, y); clips."""
    m = text_mask(text, scale)
    h, w = img.shape[:2]
    y0, x0 = max(y, 0), max(x, 0)
    y1, x1 = min(y + m.shape[0], h), min(x + m.shape[1], w)
    if y1 <= y0 or x1 <= x0:
        return img
    sub = m[y0 - y:y1 - y, x0 - x:x1 - x]
    img[y0:y1, x0:x1][sub] = colour
    return img


def wrap(text: str, width_px: int, scale: int = 1) -> list[str]:
    """``text`` broken at spaces and underscores into lines of at most ``width_px`` pixels."""
    per_line = max(1, (width_px - 4) // (6 * scale))
    words = text.replace("_", "_ ").split()
    lines, cur = [], ""
    for w in words:
        join = cur + ("" if cur.endswith("_") or not cur else " ") + w
        if cur and len(join) > per_line:
            lines.append(cur)
            cur = w
        else:
            cur = join
    lines.append(cur)
    return [ln[i:i + per_line] for ln in lines for i in range(0, max(len(ln), 1), per_line)]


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


# ----------------------------------------------------------------------------- accuracy vs time


def plot_accuracy_vs_time(rows, path, *, key: str = "shadow_rmse", noise: float | None = None,
                          title: str = "") -> tuple[Path, str]:
    """Log-log plot of ``key`` against seconds: the Cycles rows as one curve (by spp), each bake row
    as a point. Uses matplotlib when importable; otherwise draws a plain raster plot with the same
    content. Returns ``(path, how)`` where ``how`` says which of the two was drawn and why."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        _raster_plot(rows, path, key=key, noise=noise, title=title)
        return Path(path), (f"matplotlib is not importable here ({exc}); wrote a plain raster "
                            f"plot instead: {path}")
    fig, ax = plt.subplots(figsize=(7.0, 4.8), dpi=100)
    cyc = sorted((r for r in rows if r["method"] == "cycles"), key=lambda r: r["seconds"])
    if cyc:
        ax.plot([_pos(r["seconds"]) for r in cyc], [_pos(r[key]) for r in cyc], "o-",
                color="black", label="Cycles (spp)")
        for r in cyc:
            ax.annotate(str(r["spp"]), (_pos(r["seconds"]), _pos(r[key])),
                        textcoords="offset points", xytext=(4, 4), fontsize=8)
    markers = "sD^vP*Xh<>"
    models = sorted({r["model"] for r in rows if r["method"] == "bake"})
    for i, m in enumerate(models):
        pts = sorted((r for r in rows if r["method"] == "bake" and r["model"] == m),
                     key=lambda r: r["aa"])
        ax.plot([_pos(r["seconds"]) for r in pts], [_pos(r[key]) for r in pts],
                markers[i % len(markers)], linestyle="none", label=f"bake {m}", markersize=7)
        for r in pts:
            ax.annotate(f"aa{r['aa']}", (_pos(r["seconds"]), _pos(r[key])),
                        textcoords="offset points", xytext=(4, -10), fontsize=7)
    if noise:
        ax.axhline(_pos(noise), color="grey", linestyle=":", label="reference noise")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("seconds (bake: total incl. its shadowless render)")
    ax.set_ylabel(key.replace("_", " "))
    ax.set_title(title or f"{key} against time")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return Path(path), f"plot drawn with matplotlib: {path}"


def _pos(v, floor: float = 1e-6) -> float:
    """A value usable on a log axis (errors of exactly 0 are drawn at ``floor``)."""
    v = float(v) if v is not None and math.isfinite(float(v)) else floor
    return max(v, floor)


def _raster_plot(rows, path, *, key, noise, title, size=(640, 440)):
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    x0, y0, x1, y1 = 70, 30, w - 20, h - 50
    pts = [(_pos(r["seconds"]), _pos(r[key])) for r in rows]
    if noise:
        pts.append((pts[0][0] if pts else 1.0, _pos(noise)))
    xs = np.log10([p[0] for p in pts] or [1.0])
    ys = np.log10([p[1] for p in pts] or [1.0])
    xlo, xhi = math.floor(xs.min()), math.ceil(xs.max() + 1e-9)
    ylo, yhi = math.floor(ys.min()), math.ceil(ys.max() + 1e-9)
    xhi, yhi = max(xhi, xlo + 1), max(yhi, ylo + 1)

    def to_px(sec, val):
        u = (math.log10(sec) - xlo) / (xhi - xlo)
        v = (math.log10(val) - ylo) / (yhi - ylo)
        return int(round(x0 + u * (x1 - x0))), int(round(y1 - v * (y1 - y0)))

    img[y0:y1 + 1, x0] = img[y0:y1 + 1, x1] = 0
    img[y0, x0:x1 + 1] = img[y1, x0:x1 + 1] = 0
    for d in range(xlo, xhi + 1):
        px = int(round(x0 + (d - xlo) / (xhi - xlo) * (x1 - x0)))
        img[y0:y1, px] = np.minimum(img[y0:y1, px], 225)
        draw_text(img, f"1E{d}", px - 10, y1 + 6)
    for d in range(ylo, yhi + 1):
        py = int(round(y1 - (d - ylo) / (yhi - ylo) * (y1 - y0)))
        img[py, x0:x1] = np.minimum(img[py, x0:x1], 225)
        draw_text(img, f"1E{d}", 8, py - 3)
    draw_text(img, "SECONDS (LOG)", (x0 + x1) // 2 - 40, h - 20)
    draw_text(img, (title or key).upper()[:90], x0, 8)
    if noise:
        _, py = to_px(10.0 ** xlo, _pos(noise))
        img[py, x0:x1:4] = (120, 120, 120)
    cyc = sorted((r for r in rows if r["method"] == "cycles"), key=lambda r: r["seconds"])
    prev = None
    for r in cyc:
        p = to_px(_pos(r["seconds"]), _pos(r[key]))
        if prev is not None:
            n = max(abs(p[0] - prev[0]), abs(p[1] - prev[1]), 1)
            for t in np.linspace(0.0, 1.0, n + 1):
                img[int(round(prev[1] + t * (p[1] - prev[1]))),
                    int(round(prev[0] + t * (p[0] - prev[0])))] = 0
        img[p[1] - 2:p[1] + 3, p[0] - 2:p[0] + 3] = 0
        draw_text(img, f"{r['spp']}", p[0] + 4, p[1] - 10)
        prev = p
    palette = [(214, 39, 40), (31, 119, 180), (44, 160, 44), (148, 103, 189), (255, 127, 14)]
    models = sorted({r["model"] for r in rows if r["method"] == "bake"})
    for i, m in enumerate(models):
        col = palette[i % len(palette)]
        for r in rows:
            if r["method"] == "bake" and r["model"] == m:
                p = to_px(_pos(r["seconds"]), _pos(r[key]))
                img[p[1] - 3:p[1] + 4, p[0] - 3:p[0] + 4] = col
        draw_text(img, f"BAKE {m}", x1 - 150, y0 + 8 + 10 * i, colour=col)
    draw_text(img, "CYCLES (SPP)", x1 - 150, y0 + 8 + 10 * len(models))
    write_png(path, img)


# ------------------------------------------------------------------------------------ report


_COLUMNS = (("method", "method", "{}"), ("setting", "setting", "{}"),
            ("seconds", "seconds", "{:.3f}"), ("bake_seconds", "bake s", "{:.3f}"),
            ("shadow_rmse", "shadow RMSE", "{:.4f}"), ("max_error", "max error", "{:.3f}"),
            ("penumbra_rmse", "penumbra RMSE", "{:.4f}"), ("image_rmse", "image RMSE", "{:.4f}"),
            ("image_rmse_receivers", "image RMSE receivers", "{:.4f}"))


def markdown_table(rows) -> str:
    """The rows as a Markdown table (columns as in compare.json; '-' where a row has no value)."""
    head = "| " + " | ".join(c[1] for c in _COLUMNS) + " |"
    sep = "| " + " | ".join("---" for _ in _COLUMNS) + " |"
    lines = [head, sep]
    for r in rows:
        cells = []
        for key, _, fmt in _COLUMNS:
            v = r.get(key)
            cells.append("-" if v is None else fmt.format(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def equal_error_ratios(rows, key: str = "shadow_rmse") -> list[dict]:
    """For each bake row: the Cycles time needed for the same error, interpolated log-log along
    the measured Cycles curve, and its ratio to the bake's total seconds. ``cycles_seconds`` is
    None (and ``note`` says why) when the bake's error lies outside the measured Cycles range."""
    cyc = sorted((r for r in rows if r["method"] == "cycles"), key=lambda r: r["seconds"])
    out = []
    for r in (r for r in rows if r["method"] == "bake"):
        err = _pos(r[key])
        sec = None
        note = ""
        for a, b in zip(cyc, cyc[1:], strict=False):
            ea, eb = _pos(a[key]), _pos(b[key])
            if min(ea, eb) <= err <= max(ea, eb) and ea != eb:
                t = (math.log(err) - math.log(ea)) / (math.log(eb) - math.log(ea))
                sec = math.exp(math.log(_pos(a["seconds"]))
                               + t * (math.log(_pos(b["seconds"])) - math.log(_pos(a["seconds"]))))
                break
        if sec is None and cyc:
            best = min(_pos(c[key]) for c in cyc)
            worst = max(_pos(c[key]) for c in cyc)
            note = ("more accurate than every Cycles run measured" if err < best else
                    "less accurate than every Cycles run measured" if err > worst else
                    "Cycles curve not monotone here")
        out.append({"setting": r["setting"], "error": r[key], "bake_seconds": r["seconds"],
                    "cycles_seconds": sec,
                    "time_ratio": (sec / r["seconds"]) if sec and r["seconds"] > 0 else None,
                    "note": note})
    return out



def ratio_table(ratios, header, *, digits=3) -> list[str]:
    """Markdown lines (ending with a blank) of an equal-error table: ``ratios`` from
    ``equal_error_ratios``, ``header`` its five column titles, seconds to ``digits`` places."""
    lines = ["| " + " | ".join(header) + " |", "| --- | --- | --- | --- | --- |"]
    for q in ratios:
        cs = "-" if q["cycles_seconds"] is None else f"{q['cycles_seconds']:.{digits}f}"
        ratio = (q["note"] or "-") if q["time_ratio"] is None else f"{q['time_ratio']:.2f}x"
        lines.append(f"| {q['setting']} | {q['error']:.4f} | {q['bake_seconds']:.{digits}f} | "
                     f"{cs} | {ratio} |")
    return lines + [""]

def write_report(out_dir, meta: dict, rows, images: dict) -> Path:
    """Write ``DIR/report.md``: what was measured, the table, equal-error time ratios and the
    pictures (``images``: caption -> path relative to DIR). Returns the path."""
    out_dir = Path(out_dir)
    noise = meta.get("reference_noise", {})
    lines = [f"# Soft shadows against Cycles: {meta.get('scene', '')}", ""]
    lines.append(
        f"Resolution {meta.get('resolution')}, reference {meta.get('reference_spp')} spp "
        f"(two halves of {meta.get('reference_spp', 0) // 2} spp, different seeds); reference "
        f"noise (RMS, density): {noise.get('rms', 0):.4f} overall, "
        f"{noise.get('penumbra_rms', 0):.4f} in penumbrae. Blender {meta.get('blender')}, "
        f"{meta.get('cpus')} CPU threads. Every row is a measurement of this run.")
    lines += ["", "Errors are in shadow density (0 lit .. 1 umbra) on receiver pixels; image RMSE "
              "is relative to the mean pixel value, over the whole frame and over the receiver "
              "pixels only (without the casters' own surfaces). Bake seconds: `seconds` is "
              "the total (its shadowless render, density evaluation and composite), "
              "`bake s` the density evaluation alone.", "", markdown_table(rows), ""]
    ratios = equal_error_ratios(rows)
    if ratios:
        lines += ["## Equal shadow error: Cycles time against bake time", ""]
        lines += ratio_table(ratios, ("bake", "shadow RMSE", "bake s", "Cycles s at that error",
                                      "ratio"), digits=3)
    for caption, rel in images.items():
        lines += [f"### {caption}", "", f"![{caption}]({rel})", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON (numpy scalars converted; non-finite floats become null)."""

    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, Path):
            return str(v)
        return v

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(clean(obj), indent=2))
    return path
