"""Measure the error of mapping an area light to its equal-area sphere light (lights.py).

For each emitter shape, a sphere and a segment occluder, and receivers on the ground across the
penumbra (along x and along y, so a rectangle's orientation shows), it compares
``reference`` on the true emitter with ``reference`` on the equal-area sphere (the error of the
approximation alone) and with ``physical`` / ``smooth`` on the sphere (what evaluate gives).
Two light poses: facing straight down, and tilted 45 degrees about y (foreshortened emitter).

Run from the repository root:
    PYTHONPATH=. .venv/bin/python docs/scripts/area_light_error.py [--samples N]
Prints a Markdown table (max / RMS absolute error of the shadow density, 0..1).
"""

from __future__ import annotations

import argparse

import numpy as np

from softshadow_addon.lights import model_light, sphere_light
from softshadow_addon.models import MODELS
from softshadow_addon.types import Light, Primitive

SHAPES = (("SQUARE", 2.0, 0.0), ("RECTANGLE", 3.0, 1.0), ("DISK", 2.0, 0.0),
          ("ELLIPSE", 3.0, 1.0))
POSES = (("down", np.array([0.0, 0.0, -1.0])),
         ("tilted 45", np.array([np.sin(np.pi / 4), 0.0, -np.cos(np.pi / 4)])))
OCCLUDERS = (
    Primitive("sphere", np.array([[0.0, 0.0, 5.0]]), np.array([0.6]), np.array([1.2]), name="ball"),
    Primitive("segment", np.array([[-3.0, 0.0, 5.0], [3.0, 0.5, 5.0]]), np.array([0.3, 0.3]),
              np.array([0.6, 0.6]), name="capsule"),
)


def receivers() -> np.ndarray:
    s = np.linspace(-3.0, 3.0, 121)
    zeros = np.zeros_like(s)
    return np.concatenate([np.column_stack([s, zeros, zeros]), np.column_stack([zeros, s, zeros])])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1024)
    args = ap.parse_args()
    x = receivers()
    ref = MODELS["reference"]
    rows = []
    for shape, a, b in SHAPES:
        for pose, normal in POSES:
            light = Light("A", "area", position=np.array([0.0, 0.0, 10.0]), direction=normal,
                          shape=shape, size=a, size_y=b)
            ml = model_light(light)
            eq = sphere_light(ml.center, ml.radius)
            for prim in OCCLUDERS:
                truth = ref.density(prim, ml, x, samples=args.samples)
                errs = {"reference(sphere)": ref.density(prim, eq, x, samples=args.samples)}
                for name in ("physical", "smooth"):
                    if name in MODELS:
                        errs[name] = MODELS[name].density(prim, eq, x, samples=args.samples)
                cells = []
                for f in errs.values():
                    e = f - truth
                    cells.append(f"{np.max(np.abs(e)):.3f} / {np.sqrt(np.mean(e * e)):.3f}")
                rows.append((f"{shape} {a:g}x{b or a:g}", pose, prim.name, *cells))
                header = ("emitter", "pose", "occluder", *errs)
    print("| " + " | ".join(header) + " |")
    print("|" + " --- |" * len(header))
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
