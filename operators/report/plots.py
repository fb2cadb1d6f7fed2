"""The accuracy-against-time plot of a comparison: matplotlib when it can be imported (Blender
does not ship it), otherwise a plain raster plot with the same content.

``rows`` are compare.json rows: ``method`` ("cycles", "eevee" or "bake"), ``seconds``, the
error named by ``key``; Cycles rows carry ``spp``, EEVEE rows ``taa`` and ``device``, bake rows
``model``, ``aa``, ``render_samples`` and ``curve`` (see ``curves``). One line per curve:
Cycles' by spp, EEVEE's by TAA samples, each bake setting's by its render samples. Both axes
are logarithmic; one panel per error key.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .curves import CYCLES, curves, is_eevee
from .font import draw_text
from .png import write_png


def plot_accuracy_vs_time(rows, path, *, key: str = "shadow_rmse", noise: float | None = None,
                          title: str = "", keys=None) -> tuple[Path, str]:
    """Log-log plot of an error against seconds: one line per curve (``curves.curves``: Cycles
    by spp, each bake (model, aa[, point lights]) by its render samples; a bake row without a
    sweep is a single point). ``keys``: one panel per error key, side by side (default
    ``(key,)``); ``noise`` (the truth's penumbra noise) is drawn on the ``shadow_rmse`` panel.
    Uses matplotlib when importable; otherwise draws a plain raster plot with the same content.
    Returns ``(path, how)`` where ``how`` says which of the two was drawn and why."""
    keys = tuple(keys or (key,))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        _raster_plot(rows, path, keys=keys, noise=noise, title=title)
        return Path(path), (f"matplotlib is not importable here ({exc}); wrote a plain raster "
                            f"plot instead: {path}")
    fig, axes = plt.subplots(1, len(keys), figsize=(7.0 * len(keys), 4.8), dpi=100,
                             squeeze=False)
    markers = "sD^vP*Xh<>"
    for ax, k in zip(axes[0], keys, strict=True):
        for i, (name, pts) in enumerate(curves(rows).items()):
            xs = [loggable(r["seconds"]) for r in pts]
            ys = [loggable(r[k]) for r in pts]
            if name == CYCLES:
                ax.plot(xs, ys, "o-", color="black", label="Cycles (spp)", linewidth=2)
                labels = [str(r.get("spp")) for r in pts]
            elif is_eevee(name):
                ax.plot(xs, ys, "v--", color="tab:orange", label=name)
                labels = [str(r.get("taa")) for r in pts]
            else:
                ax.plot(xs, ys, markers[i % len(markers)] + "-", label=f"bake {name}",
                        markersize=5, linewidth=1)
                labels = [f"{r['render_samples']}" if r.get("render_samples") else ""
                          for r in pts] if len(pts) > 1 else [""] * len(pts)
            for x, y, text in zip(xs, ys, labels, strict=True):
                if text:
                    ax.annotate(text, (x, y), textcoords="offset points", xytext=(3, 3),
                                fontsize=6)
        if noise and k == "shadow_rmse":
            ax.axhline(loggable(noise), color="grey", linestyle=":", label="reference noise")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("seconds (bake: total incl. its shadowless render; labels: samples)")
        ax.set_ylabel(k.replace("_", " "))
        ax.set_title((title + ": " if title else "") + f"{k.replace('_', ' ')} vs seconds")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return Path(path), f"plot drawn with matplotlib: {path}"


def loggable(v, floor: float = 1e-6) -> float:
    """A value usable on a log axis (errors of exactly 0 are drawn at ``floor``)."""
    v = float(v) if v is not None and math.isfinite(float(v)) else floor
    return max(v, floor)


EEVEE_COLOUR = (255, 127, 14)
PALETTE = [(214, 39, 40), (31, 119, 180), (44, 160, 44), (148, 103, 189), (255, 127, 14),
           (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def _raster_plot(rows, path, *, keys, noise, title, size=(640, 440)):
    """One raster panel of ``size`` per key, side by side, written as one PNG."""
    panels = [_raster_panel(rows, key=k, noise=noise if k == "shadow_rmse" else None,
                            title=(title + ": " if title else "") + k.replace("_", " "),
                            size=size) for k in keys]
    write_png(path, np.concatenate(panels, axis=1))


def _line(img, a, b, colour):
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)
    h, w = img.shape[:2]
    for t in np.linspace(0.0, 1.0, n + 1):
        y, x = int(round(a[1] + t * (b[1] - a[1]))), int(round(a[0] + t * (b[0] - a[0])))
        if 0 <= y < h and 0 <= x < w:
            img[y, x] = colour


def _raster_panel(rows, *, key, noise, title, size):
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    x0, y0, x1, y1 = 70, 30, w - 20, h - 50
    pts = [(loggable(r["seconds"]), loggable(r[key])) for r in rows]
    if noise:
        pts.append((pts[0][0] if pts else 1.0, loggable(noise)))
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
    draw_text(img, title.upper()[:90], x0, 8)
    if noise:
        _, py = to_px(10.0 ** xlo, loggable(noise))
        img[py, x0:x1:4] = (120, 120, 120)
    legend = 0
    for i, (name, pts) in enumerate(curves(rows).items()):
        col = ((0, 0, 0) if name == CYCLES else EEVEE_COLOUR if is_eevee(name)
               else PALETTE[i % len(PALETTE)])
        prev = None
        for r in pts:
            p = to_px(loggable(r["seconds"]), loggable(r[key]))
            if prev is not None:
                _line(img, prev, p, col)
            half = 2 if name == CYCLES else 3
            img[max(p[1] - half, 0):p[1] + half + 1, max(p[0] - half, 0):p[0] + half + 1] = col
            if name == CYCLES or is_eevee(name):
                draw_text(img, f"{r.get('spp') or r.get('taa')}", p[0] + 4, p[1] - 10,
                          colour=col)
            prev = p
        text = ("CYCLES (SPP)" if name == CYCLES else name if is_eevee(name)
                else f"BAKE {name}")
        draw_text(img, text.upper()[:30], x1 - 170, y0 + 8 + 10 * legend, colour=col)
        legend += 1
    return img
