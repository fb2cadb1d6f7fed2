"""The truth's geometric bias: what Cycles covers of each primitive kind against the exact shape.

For each kind the truth renders (``exact.py``), the casters of that kind alone (everything else
hidden, transparent film) give Cycles' coverage per pixel (Alpha, 1-pixel box filter); the exact
coverage of the same pixels is the fraction of ``SUBPIXELS`` x ``SUBPIXELS`` stratified camera
rays that meet the primitives' hulls (``softshadow_addon.models.reference.ray_blocked``, the
engine's own exact ray test). Blend groups are measured against the union of their members'
hulls (the engine's blended surface is not a hull: that difference is part of what is stated).

The bias of a kind, in pixels of the compare resolution: ``area_bias_px`` = sum(alpha - exact)
(> 0: the truth's casters are too big), ``abs_diff_px`` = sum |alpha - exact|,
``mismatch_px`` = pixels where they differ by more than 0.5, ``area_px`` = the exact area and
``fraction`` = abs_diff_px / area_px. Arrays have row 0 at the top.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np
from mathutils import Vector

from ...softshadow_addon.models.reference import ray_blocked
from ...softshadow_addon.scene import parse_scene
from .. import render

SUBPIXELS = 8           # exact coverage: 8 x 8 stratified rays per pixel
COVERAGE_SPP = 64       # Cycles samples of the coverage renders (Alpha only)
_CHUNK = 200_000        # rays per exact test


def camera_rays(scene, width: int, height: int, sub: int = SUBPIXELS):
    """World-space rays through ``sub`` x ``sub`` stratified points of every pixel of the
    scene camera: ``(origins, dirs)``, each (height * width * sub * sub, 3), pixel-major with
    row 0 at the top. Perspective and orthographic cameras."""
    cam = scene.camera
    frame = [Vector(v) for v in cam.data.view_frame(scene=scene)]  # TR, BR, BL, TL (local)
    right, left = frame[0].x, frame[2].x
    top, bottom = frame[0].y, frame[1].y
    depth = frame[0].z
    u = (np.arange(sub) + 0.5) / sub
    ix = (np.arange(width)[:, None] + u[None]).reshape(-1) / width          # (W sub)
    iy = (np.arange(height)[:, None] + u[None]).reshape(-1) / height        # (H sub)
    x = left + ix * (right - left)
    y = top - iy * (top - bottom)
    gx = np.broadcast_to(x.reshape(1, 1, width, sub), (height, sub, width, sub))
    gy = np.broadcast_to(y.reshape(height, sub, 1, 1), (height, sub, width, sub))
    local = np.stack([gx, gy, np.full(gx.shape, depth)], axis=-1)
    local = local.transpose(0, 2, 1, 3, 4).reshape(-1, 3)                  # pixel-major
    m = np.array(cam.matrix_world, dtype=np.float64)
    rot, loc = m[:3, :3], m[:3, 3]
    if cam.data.type == "ORTHO":
        origins = local.copy()
        origins[:, 2] = 0.0
        origins = origins @ rot.T + loc
        dirs = np.broadcast_to(rot @ np.array([0.0, 0.0, -1.0]), origins.shape).copy()
    else:
        dirs = local @ rot.T
        origins = np.broadcast_to(loc, dirs.shape).copy()
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    return origins, dirs


def exact_coverage(primitives, origins, dirs, shape) -> np.ndarray:
    """Fraction (H, W) of each pixel's rays that meet any of ``primitives`` (engine
    ``Primitive`` objects) in front of the camera; ``shape`` = (H, W)."""
    hit = np.zeros(len(dirs), dtype=bool)
    for start in range(0, len(dirs), _CHUNK):
        o = origins[start:start + _CHUNK]
        d = dirs[start:start + _CHUNK][:, None, :]
        tl = np.full(d.shape[:2], np.inf)
        got = hit[start:start + _CHUNK]
        for prim in primitives:
            c = np.asarray(prim.points, float)[:, None, None, :] - o[None, :, None, :]
            got |= ray_blocked(prim.type, c, np.asarray(prim.radii, float), d, tl)[:, 0]
    h, w = shape
    return hit.reshape(h, w, -1).mean(axis=2)


def render_alpha(scene, objects, work_dir, spp: int = COVERAGE_SPP) -> np.ndarray:
    """Cycles' coverage (H, W) of ``objects`` alone (every other object hidden from render,
    transparent film), row 0 at the top; the scene's settings are restored afterwards."""
    keep = set(objects) | {scene.camera.name}
    hidden = [o for o in scene.objects if o.name not in keep and not o.hide_render]
    saved = (scene.render.film_transparent, scene.cycles.samples)
    folder = Path(tempfile.mkdtemp(prefix="coverage-", dir=work_dir))
    try:
        for o in hidden:
            o.hide_render = True
        scene.render.film_transparent = True
        scene.cycles.samples = int(spp)
        paths = render.render_passes(scene, folder, [render.ALPHA])
        return np.ascontiguousarray(render.read_exr(paths["alpha"])[::-1, :, 0]).astype(float)
    finally:
        for o in hidden:
            o.hide_render = False
        scene.render.film_transparent, scene.cycles.samples = saved
        shutil.rmtree(folder, ignore_errors=True)


def bias(alpha, exact) -> dict:
    """The coverage difference of Cycles' ``alpha`` against the ``exact`` coverage (pixels)."""
    diff = np.asarray(alpha, float) - np.asarray(exact, float)
    area = float(np.sum(exact))
    return {"area_px": area, "area_bias_px": float(diff.sum()),
            "abs_diff_px": float(np.abs(diff).sum()),
            "mismatch_px": int((np.abs(diff) > 0.5).sum()),
            "fraction": float(np.abs(diff).sum() / area) if area > 0 else 0.0}


def kind_primitives(description) -> dict:
    """The engine's primitives of a scene description by what the truth renders them as:
    {'sphere' | 'segment' | 'triangle' (union) | 'group': [Primitive]}."""
    out = {}
    for prim in parse_scene(description).primitives:
        out.setdefault("group" if prim.group else prim.type, []).append(prim)
    return out


def geometry_bias(scene, setup, work_dir, made: dict, log=print) -> dict:
    """Per kind present: how the truth renders it, how many primitives, and its coverage bias at
    the compare resolution (``made``: {kind: [object names]}, the blend groups' metaballs under
    'group')."""
    from .exact import made_with

    width, height = setup.resolution
    origins, dirs = camera_rays(scene, width, height)
    out = {}
    for kind, prims in kind_primitives(setup.description).items():
        names = made.get(kind, [])
        entry = {"made_with": made_with(kind), "primitives": len(prims), "objects": names}
        if names:
            exact = exact_coverage(prims, origins, dirs, (height, width))
            entry["coverage"] = bias(render_alpha(scene, names, work_dir), exact)
            c = entry["coverage"]
            log(f"truth geometry, {kind}: {entry['made_with']}; coverage against the exact "
                f"hulls {c['area_bias_px']:+.1f} px area, {c['abs_diff_px']:.1f} px |diff| "
                f"({100 * c['fraction']:.2f} % of {c['area_px']:.0f} px)")
        out[kind] = entry
    return out
