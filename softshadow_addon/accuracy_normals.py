"""The accuracy table with receiver normals (``python -m softshadow_addon accuracy --normals``).

What docs/method.md's table "With normals" holds: ``physical`` with normals (the irradiance
fraction) against a converged ``reference`` with the same normals (``truth_samples`` cosine-
weighted samples), on spheres, segments and triangles under sphere lights (small, large, low),
a sun, a 4:1 rectangle area light (rotated about its normal and tilted) and a disk. Receivers:
a grid on the floor z = 0, half of them with the floor's normal +z, half tilted by up to 60
degrees (fixed pattern), so that lights straddling the horizon are in the table. The columns:
max, RMS and mean (bias) error of ``physical`` with normals, and of ``physical`` without
normals (the solid-angle fraction) against the same cosine-weighted truth, for comparison.
Where ``physical`` is exact (spheres under sphere lights and suns) its error is the truth's own
sampling error: that is the truth's error bar. Errors in density units; numpy only.
"""

from __future__ import annotations

import time

import numpy as np

from .evaluate import evaluate
from .scene import parse_scene

TRUTH_SAMPLES = 16384
GRID = 12

_RECT = {"name": "Panel", "type": "area", "position": [0.4, 0.2, 5.0],
         "direction": [0.35, 0.0, -1.0], "shape": "RECTANGLE", "size": 2.4, "size_y": 0.6,
         "tangent": [1.0, 1.0, 0.0]}
_DISK = {"name": "Disk", "type": "area", "position": [0.0, 0.0, 5.0], "direction": [0, 0, -1.0],
         "shape": "DISK", "size": 1.6}
_LIGHTS = {
    "sphere light r 1.2 at 6": {"name": "L", "type": "sphere", "position": [0, 0, 6.0],
                                "radius": 1.2},
    "big light (26 deg)": {"name": "L", "type": "sphere", "position": [0, 0, 4.0],
                           "radius": 1.75},
    "low light (grazing)": {"name": "L", "type": "sphere", "position": [3.0, 0, 1.5],
                            "radius": 0.5},
    "sun 10 deg": {"name": "Sun", "type": "sun", "direction": [0.3, 0.1, -1.0],
                   "angle": float(np.radians(10.0))},
    "rectangle 4:1, rotated, tilted": _RECT,
    "disk 1.6": _DISK,
}
_PRIMS = {
    "sphere": {"type": "sphere", "center": [0.0, 0.0, 1.5], "radius": 0.6},
    "segment": {"type": "segment", "p": [-1.0, -0.3, 1.3], "q": [1.0, 0.4, 1.6],
                "radius_p": 0.25, "radius_q": 0.15},
    "triangle": {"type": "triangle", "vertices": [[-1, -0.6, 1.3], [1, -0.2, 1.5], [0, 0.9, 1.4]],
                 "radii": [0.1, 0.15, 0.1]},
}
#: (primitive, light) rows of the table
ROWS = tuple((p, ln) for ln in _LIGHTS for p in _PRIMS
             if not (ln in ("big light (26 deg)", "low light (grazing)", "sun 10 deg")
                     and p == "triangle"))


def receivers(n: int = GRID):
    """(points (n*n, 3), normals (n*n, 3)): the floor grid over [-2.5, 2.5]^2 and its normals
    (every other one +z, the rest tilted up to 60 degrees in a fixed pattern)."""
    g = np.linspace(-2.5, 2.5, n)
    xs, ys = np.meshgrid(g, g, indexing="ij")
    pts = np.stack([xs.ravel(), ys.ravel(), np.zeros(n * n)], axis=1)
    k = np.arange(n * n)
    tilt = np.where(k % 2 == 0, 0.0, np.radians(60.0) * ((k * 0.618034) % 1.0))
    turn = 2.0 * np.pi * ((k * 0.7548777) % 1.0)
    normals = np.stack([np.sin(tilt) * np.cos(turn), np.sin(tilt) * np.sin(turn),
                        np.cos(tilt)], axis=1)
    return pts, normals


def _lowered(prim: dict, drop: float) -> dict:
    """``prim`` moved down by ``drop`` (the low light's casters sit near the floor)."""
    out = dict(prim)
    for key in ("center", "p", "q"):
        if key in out:
            out[key] = [out[key][0], out[key][1], out[key][2] - drop]
    if "vertices" in out:
        out["vertices"] = [[v[0], v[1], v[2] - drop] for v in out["vertices"]]
    return out


def _errors(f, truth) -> tuple[float, float, float]:
    d = f - truth
    return float(np.abs(d).max()), float(np.sqrt(np.mean(d * d))), float(np.mean(d))


def measure(truth_samples: int = TRUTH_SAMPLES, grid: int = GRID) -> list[dict]:
    """One dict per row of ROWS: errors of physical with and without normals against the
    cosine-weighted reference, and the seconds of each."""
    pts, normals = receivers(grid)
    out = []
    for prim, light in ROWS:
        scene = parse_scene({"format": "softshadow-scene", "version": 2,
                             "lights": [_LIGHTS[light]],
                             "primitives": [_lowered(_PRIMS[prim], 1.0 if "low" in light
                                                     else 0.0)]})
        start = time.perf_counter()
        truth = evaluate(scene, pts, model="reference", samples=truth_samples,
                         normals=normals)[0]
        t_truth = time.perf_counter() - start
        start = time.perf_counter()
        cos = evaluate(scene, pts, model="physical", normals=normals)[0]
        t_cos = time.perf_counter() - start
        solid = evaluate(scene, pts, model="physical")[0]
        out.append({"primitive": prim, "light": light, "cosine": _errors(cos, truth),
                    "solid_angle": _errors(solid, truth), "seconds": t_cos,
                    "truth_seconds": t_truth, "penumbra": int(np.sum((truth > 0.01)
                                                                    & (truth < 0.99)))})
    return out


def table(rows: list[dict], truth_samples: int, grid: int) -> str:
    """The markdown table of ``measure``'s rows."""
    lines = [f"physical with normals against reference with normals ({truth_samples} samples), "
             f"{grid}x{grid} floor receivers, half tilted up to 60 degrees "
             "(`python -m softshadow_addon accuracy --normals`):", "",
             "| primitive | light | penumbra pts | max | RMS | bias | solid angle: max | RMS "
             "| bias |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        c, s = r["cosine"], r["solid_angle"]
        lines.append(f"| {r['primitive']} | {r['light']} | {r['penumbra']} | {c[0]:.4f} | "
                     f"{c[1]:.4f} | {c[2]:+.4f} | {s[0]:.4f} | {s[1]:.4f} | {s[2]:+.4f} |")
    return "\n".join(lines)


def run(quick: bool = False, out=None) -> int:
    """Print (and with ``out`` also write) the table; returns 0."""
    samples, grid = (1024, 6) if quick else (TRUTH_SAMPLES, GRID)
    text = table(measure(samples, grid), samples, grid)
    print(text)
    if out:
        with open(out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    return 0
