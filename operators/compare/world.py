"""Compare's world row (issue 15): the world as one more light, named :data:`WORLD_ROW`.

- Whether there is a row (:func:`lighting_world`): the scene's world block
  (``export.world_block``; docs/world.md) when the engine would evaluate it
  (``planner.world_skip_reason`` gives no reason: not absent, not disabled, not black). A world the
  export refuses (e.g. an Environment Texture it cannot read) gives no row and one log line.
- Truth (:func:`render_world`): Cycles world-only renders, every lamp ``hide_render``, with the
  casters and without them. Without them means ``hide_render`` on the exact-geometry casters:
  for world light Cycles' ``visible_shadow = False`` does not stop a caster blocking the sky
  (../shared/notes/blender.md). The meshes the primitives stand in for (``Setup.hidden``) are
  ``hide_render`` in both. Same bounces, filter and seeds as the lights' truth (``truth.py``):
  density = 1 - L(with) / L(without) on the receivers.
- Engine side (:func:`bake_world_density`): the bake's own world pass
  (``bake/world_pass.density``: ``evaluate_world``) on the bake's receiver positions and
  normals (its ``position_*.exr`` and ``normal_*.exr``, at ``aa`` x ``aa`` sub-pixels),
  box-filtered to pixels as the lights' densities are. A bake without normals (a model that
  takes none) has no world density.

Densities are 0 (the whole sky reaches the receiver) .. 1; arrays row 0 at the top.
"""

from __future__ import annotations

import dataclasses
import time
from contextlib import contextmanager

import numpy as np

from ... import softshadow_addon as engine
from ...softshadow_addon import planner
from .. import export, render
from ..bake import world_pass
from ..export.world import world_block
from .scene import Frame, Setup, render_frame

WORLD_ROW = "World"


def lighting_world(scene, description: dict, log=print) -> dict | None:
    """The world block of ``scene`` when its world lights the primitives' receivers, else None
    (no world, disabled, black, or refused by the export: then logged)."""
    try:
        block = world_block(scene)
    except export.ExportError as exc:
        log(f"world: no World row ({exc})")
        return None
    if block is None:
        return None
    parsed = engine.parse_scene({**description, "world": block})
    return None if planner.world_skip_reason(parsed, None) is not None else block


@contextmanager
def world_only(scene, setup: Setup, casters: bool):
    """While active: every lamp, the stand-in meshes and (``casters`` False) the exact-geometry
    casters are ``hide_render``; restored afterwards."""
    gone = [o for o in scene.objects if o.type == "LIGHT"]
    gone += [scene.objects[n] for n in setup.hidden if n in scene.objects]
    if not casters:
        gone += [scene.objects[n] for n in setup.casters]
    saved = [(o, o.hide_render) for o in gone]
    for obj in gone:
        obj.hide_render = True
    try:
        yield
    finally:
        for obj, hidden in saved:
            obj.hide_render = hidden


def render_world(scene, setup: Setup, work_dir, *, spp: int, seed: int, casters: bool) -> Frame:
    """One Cycles world-only render; its ``lights`` is ``[Combined]`` (the world's light)."""
    bare = dataclasses.replace(setup, lightgroups=[])
    with world_only(scene, setup, casters):
        frame = render_frame(scene, bare, work_dir, spp=spp, seed=seed, shadows=True)
    frame.lights = [frame.image]
    return frame


def bake_world_density(setup: Setup, out_dir, entry: dict):
    """``(density (H, W) float64 in [0, 1] row 0 at the top, seconds)`` of the world at the bake's
    receivers (``entry``: its bake.json frame entry in ``out_dir``), or None without normals:
    the bake's own world pass (``bake/world_pass.density``) on its positions and normals."""
    if not entry.get("normal") or not entry.get("position"):
        return None
    pos = render.read_exr(out_dir / entry["position"]).astype(np.float64)
    nrm = render.read_exr(out_dir / entry["normal"]).astype(np.float64)
    mask = pos[..., 3] > 0.5
    normals = np.where((nrm[..., 3] > 0.5)[..., None], nrm[..., :3], 0.0)
    k = max(1, mask.shape[0] // setup.resolution[1])
    t0 = time.perf_counter()
    dens, _stats = world_pass.density({**setup.description, "world": setup.world},
                                      pos[..., :3], normals, mask, k)
    seconds = time.perf_counter() - t0
    return np.ascontiguousarray(dens[::-1], dtype=np.float64), seconds
