"""Receivers inside an occluder: read them as lying on its surface (numpy only, float64).

A renderer only ever shows a primitive's surface, and the surface it shows (a tessellated
stand-in, a metaball, the mesh a proxy stands in for) lies a little inside the implicit shape or
crosses it. Read literally, every such pixel is inside the occluder and so in umbra, which turns
a primitive's lit side black. The physical models (``physical``, ``reference``) therefore move a
receiver that lies inside an occluder out to the occluder's surface, along the outward normal,
before they look at the light. There the occluder hides exactly the part of the light behind the
tangent plane: 0 on the lit side, a smooth terminator, 1 on the far side, continuous with the
values just outside. (The paper's models need no such step: lambda <= 0 already leaves the lit
side unshadowed.)

``clearance`` functions take points (M, 3) and return (M,) values that are < 0 inside and > 0
outside (world units for the hulls; any smooth function for a soft-object field).
"""

from __future__ import annotations

import numpy as np

from ..vectors import dot, length

#: Newton steps from inside to the surface (each costs 6 clearance evaluations per point)
STEPS = 4
#: where a moved point ends: this far outside the surface, relative to the occluder's size
MARGIN = 1e-7


def _gradient(clearance, y, h):
    """Central-difference gradient (M, 3) of ``clearance`` at y (M, 3), step h (M,)."""
    g = np.empty_like(y)
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        step = h[:, None] * e
        g[:, k] = (clearance(y + step) - clearance(y - step)) / (2.0 * h)
    return g


def to_surface(clearance, x, scale, fallback):
    """x (N, 3) with the points inside (clearance < 0) moved just outside the surface.

    ``scale`` (float, world units) is the occluder's size (its largest radius): the finite
    difference step is 1e-6 x scale and the final clearance about MARGIN x scale. ``fallback``
    (N, 3) unit directions are used where the gradient vanishes (the skeleton of a ball: any way
    out is as good; callers pass the direction towards the light). Points outside are returned
    unchanged, and so is x when none is inside.
    Give x and ``clearance`` relative to the occluder (e.g. its first point), not in world
    coordinates: far from the origin, world coordinates would round the finite differences.
    """
    x = np.asarray(x, dtype=np.float64)
    phi = clearance(x)
    inside = phi < 0.0
    if not np.any(inside):
        return x
    idx = np.nonzero(inside)[0]
    y = x[idx].copy()
    fb = np.asarray(fallback, dtype=np.float64)
    fb = np.broadcast_to(fb, x.shape)[idx] if fb.ndim > 1 else np.broadcast_to(fb, y.shape)
    target = MARGIN * scale
    h = np.full(len(y), 1e-6 * scale)
    py = phi[idx]
    # a fixed number of steps for every point (no early stop), so that a scaled or translated
    # scene takes the same steps and lands on the same relative spot (scale invariance to 1e-9)
    for _ in range(STEPS):
        g = _gradient(clearance, y, h)
        gg = dot(g, g)
        flat = ~(gg > 1e-12)
        # Newton on the clearance: y += (target - phi) g / |g|^2; a flat gradient (a ball's
        # centre): walk along the fallback by the clearance's magnitude (there, the radius)
        gs = np.where(flat[:, None], fb, g / np.where(flat, 1.0, gg)[:, None])
        y = y + (target - py)[:, None] * gs
        py = clearance(y)
    out = x.copy()
    out[idx] = y
    return out


def surface_normals(clearance, x, scale):
    """(inside (N,) bool, normals (N, 3)): which points of x lie inside (clearance < 0) and, for
    those, the outward unit normal of the level set through the surface point reached from
    them (zeros elsewhere). Same relative-coordinates rule as ``to_surface``."""
    x = np.asarray(x, dtype=np.float64)
    inside = clearance(x) < 0.0
    normals = np.zeros_like(x)
    if np.any(inside):
        fallback = np.array([0.0, 0.0, 1.0])
        y = to_surface(clearance, x[inside], scale, fallback)
        g = _gradient(clearance, y, np.full(len(y), 1e-6 * scale))
        gn = length(g)
        ok = gn > 1e-12
        normals[inside] = np.where(ok[:, None], g / np.where(ok, gn, 1.0)[:, None], fallback)
    return inside, normals
