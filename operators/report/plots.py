"""The accuracy-against-time plot of a comparison: matplotlib when it can be imported (Blender
does not ship it), otherwise a plain raster plot with the same content.

``rows`` are compare.json rows: ``method`` ("cycles", "eevee" or "bake"), ``seconds``, the
error named by ``key``; Cycles rows carry ``spp``, EEVEE rows ``taa`` and ``device``, bake rows
``model`` and ``aa``. Both axes are logarithmic.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .font import draw_text
from .png import write_png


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
        ax.plot([loggable(r["seconds"]) for r in cyc], [loggable(r[key]) for r in cyc], "o-",
                color="black", label="Cycles (spp)")
        for r in cyc:
            ax.annotate(str(r["spp"]), (loggable(r["seconds"]), loggable(r[key])),
                        textcoords="offset points", xytext=(4, 4), fontsize=8)
    eevee = sorted((r for r in rows if r["method"] == "eevee"), key=lambda r: r["seconds"])
    if eevee:
        ax.plot([loggable(r["seconds"]) for r in eevee], [loggable(r[key]) for r in eevee],
                "v--", color="tab:orange", label=eevee_label(eevee))
        for r in eevee:
            ax.annotate(str(r["taa"]), (loggable(r["seconds"]), loggable(r[key])),
                        textcoords="offset points", xytext=(4, 4), fontsize=8)
    markers = "sD^vP*Xh<>"
    models = sorted({r["model"] for r in rows if r["method"] == "bake"})
    for i, m in enumerate(models):
        pts = sorted((r for r in rows if r["method"] == "bake" and r["model"] == m),
                     key=lambda r: r["aa"])
        ax.plot([loggable(r["seconds"]) for r in pts], [loggable(r[key]) for r in pts],
                markers[i % len(markers)], linestyle="none", label=f"bake {m}", markersize=7)
        for r in pts:
            ax.annotate(f"aa{r['aa']}", (loggable(r["seconds"]), loggable(r[key])),
                        textcoords="offset points", xytext=(4, -10), fontsize=7)
    if noise:
        ax.axhline(loggable(noise), color="grey", linestyle=":", label="reference noise")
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


def eevee_label(rows) -> str:
    """The plot legend of the EEVEE rows: 'EEVEE (TAA)', with their device when it is not a
    GPU (e.g. 'EEVEE (TAA, CPU-emulated)')."""
    devices = sorted({r.get("device") for r in rows if r.get("device") not in (None, "GPU")})
    return "EEVEE (TAA" + "".join(f", {d}" for d in devices) + ")"


def loggable(v, floor: float = 1e-6) -> float:
    """A value usable on a log axis (errors of exactly 0 are drawn at ``floor``)."""
    v = float(v) if v is not None and math.isfinite(float(v)) else floor
    return max(v, floor)


def _raster_plot(rows, path, *, key, noise, title, size=(640, 440)):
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
    draw_text(img, (title or key).upper()[:90], x0, 8)
    if noise:
        _, py = to_px(10.0 ** xlo, loggable(noise))
        img[py, x0:x1:4] = (120, 120, 120)
    cyc = sorted((r for r in rows if r["method"] == "cycles"), key=lambda r: r["seconds"])
    prev = None
    for r in cyc:
        p = to_px(loggable(r["seconds"]), loggable(r[key]))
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
                p = to_px(loggable(r["seconds"]), loggable(r[key]))
                img[p[1] - 3:p[1] + 4, p[0] - 3:p[0] + 4] = col
        draw_text(img, f"BAKE {m}", x1 - 150, y0 + 8 + 10 * i, colour=col)
    draw_text(img, "CYCLES (SPP)", x1 - 150, y0 + 8 + 10 * len(models))
    eevee = [r for r in rows if r["method"] == "eevee"]
    for r in eevee:
        p = to_px(loggable(r["seconds"]), loggable(r[key]))
        img[p[1] - 3:p[1] + 4, p[0] - 3:p[0] + 4] = (255, 127, 14)
        draw_text(img, f"{r['taa']}", p[0] + 4, p[1] - 10, colour=(255, 127, 14))
    if eevee:
        draw_text(img, eevee_label(eevee).upper(), x1 - 150, y0 + 18 + 10 * len(models),
                  colour=(255, 127, 14))
    write_png(path, img)
