"""The bake's options and limits, and the input checks that refuse a bake before it starts.

Limits (one owner each: the command line, the scene property and the pipeline import them):

- ``MAX_AA``: the largest k of k x k sub-pixel evaluation (``aa`` in 1..MAX_AA);
- ``MAX_POINTS``: evaluated positions per frame (width x height x aa^2); over it a bake is
  refused (about 5 GB of float64 work);
- ``MAX_RESOLUTION``: width and height in pixels, each 1..MAX_RESOLUTION (Blender's own limit);
- ``ENGINES``: the render engines of the passes.

Every check raises ``BakeInputError`` naming the field; nothing has been changed or written then.
"""

from __future__ import annotations

import re

import numpy as np

from .. import render

ENGINES = ("CYCLES", "EEVEE")
MAX_AA = 4
MAX_POINTS = 64_000_000
MAX_RESOLUTION = 65536


class BakeInputError(ValueError):
    """Bad input (scene, option or output folder); the message names it. Nothing was changed."""


def safe_name(name: str) -> str:
    """A file-name-safe form of a Blender name: letters, digits, ``_ - .`` kept, others ``_``."""
    out = re.sub(r"[^A-Za-z0-9_.-]", "_", name).strip(".")
    return out or "light"


def unique_names(names) -> list[str]:
    """``safe_name`` of each name, made unique ignoring case (``_2``, ``_3``, ... appended)."""
    seen, out = set(), []
    for name in names:
        base, k, cand = safe_name(name), 1, safe_name(name)
        while cand.lower() in seen:
            k += 1
            cand = f"{base}_{k}"
        seen.add(cand.lower())
        out.append(cand)
    return out


def _int_option(value, field, low, high=None):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low or (
            high is not None and value > high):
        rng = f">= {low}" if high is None else f"in {low}..{high}"
        raise BakeInputError(f"{field}: must be an integer {rng}, got {value!r}")
    return int(value)


def engine_model(model):
    """The engine's model object for the name ``model``; BakeInputError for an unknown name."""
    from ...softshadow_addon.evaluate import resolve_model

    try:
        return resolve_model(model)
    except ValueError as exc:
        raise BakeInputError(str(exc)) from None


def _normals(model: str, normals) -> bool:
    """Whether the bake renders the Normal pass and hands normals to the engine: by default
    when the model takes them (``Model.takes_normals``); False turns them off; True for a model
    that does not take them is refused."""
    takes = bool(engine_model(model).takes_normals)
    if normals is None:
        return takes
    if not isinstance(normals, bool):
        raise BakeInputError(f"normals: must be True, False or None, got {normals!r}")
    if normals and not takes:
        raise BakeInputError(f"normals: model {model!r} does not take normals (its density is "
                             "the same with or without them)")
    return normals


def _resolution(scene, resolution, aa) -> list[int]:
    if resolution is None:
        resolution = render.effective_resolution(scene)
    try:
        w, h = (int(v) for v in resolution)
    except (TypeError, ValueError):
        raise BakeInputError(f"resolution: must be (width, height), got {resolution!r}") from None
    if w < 1 or h < 1 or w > MAX_RESOLUTION or h > MAX_RESOLUTION:
        raise BakeInputError(
            f"resolution: width and height must be 1..{MAX_RESOLUTION}, got {w}x{h}")
    if w * h * aa * aa > MAX_POINTS:
        raise BakeInputError(
            f"resolution {w}x{h} with aa {aa}: {w * h * aa * aa} positions per frame is over "
            f"the limit of {MAX_POINTS}; lower the resolution or the anti-aliasing")
    return [w, h]


def _frames(scene, frames) -> list[int]:
    if frames is None:
        frames = (scene.frame_current, scene.frame_current)
    try:
        first, last = (int(v) for v in frames)
    except (TypeError, ValueError):
        raise BakeInputError(f"frames: must be (first, last), got {frames!r}") from None
    if first > last:
        raise BakeInputError(f"frames: first frame {first} is after last frame {last}")
    return [first, last]


def _passes_only(scene, engine: str, passes_only) -> bool:
    """Whether the bake renders only the data passes (``passes.data_render``): default the
    scene's ``passes_only``; only with Cycles (the linked compositor takes each light's
    contribution from Cycles' light groups; EEVEE has none)."""
    if passes_only is None:
        settings = getattr(scene, "softshadow", None)
        passes_only = bool(getattr(settings, "passes_only", False))
    if not isinstance(passes_only, bool):
        raise BakeInputError(f"passes_only: must be True, False or None, got {passes_only!r}")
    if passes_only and engine != "CYCLES":
        raise BakeInputError(f"passes_only: needs engine CYCLES, got {engine} (the linked "
                             "compositor takes each light's contribution from Cycles' light "
                             "groups; EEVEE has none: bake EEVEE with its per-light renders)")
    return passes_only


def _world(scene, world) -> bool:
    """Whether the bake has the world pass (bake/world_pass.py): default the scene's
    ``world_shadows`` (off)."""
    if world is None:
        world = bool(getattr(getattr(scene, "softshadow", None), "world_shadows", False))
    if not isinstance(world, bool):
        raise BakeInputError(f"world: must be True, False or None, got {world!r}")
    return world


def resolve_options(scene, *, engine=None, model=None, samples=None, resolution=None,
                    frames=None, aa=None, render_samples=None, normals=None,
                    passes_only=None, point_lights=None, world=None) -> dict:
    """The bake's options, defaults from ``scene.softshadow`` and the render settings; raises
    BakeInputError naming the field for bad values.

    Returns {engine: 'CYCLES' | 'EEVEE', model, samples, render_samples, resolution: [W, H]
    pixels, aa: k, frames: [first, last] inclusive, normals: bool (the Normal pass rendered and
    handed to the engine; default: when the model takes normals)}, and ``passes_only: True``
    for a data-pass bake, ``point_lights: True`` when the shadowless render takes its
    soft-shadowed point, spot and sun lights as points, ``world: True`` with the world pass
    (the keys only then, so other bakes' settings are as before): what bake.json's
    ``settings`` records (without ``frames``).
    """
    settings = getattr(scene, "softshadow", None)
    engine = engine or (settings.engine if settings else "CYCLES")
    if str(engine).upper() not in ENGINES:
        raise BakeInputError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")
    model = model or (settings.model if settings else "physical")
    normals = _normals(model, normals)
    samples = _int_option(samples if samples is not None else settings.samples, "samples", 1)
    render_samples = _int_option(render_samples if render_samples is not None
                                 else settings.render_samples, "render_samples", 1)
    aa = _int_option(aa if aa is not None else settings.aa, "aa", 1, MAX_AA)
    engine = str(engine).upper()
    options = {"engine": engine, "model": model, "samples": samples,
               "render_samples": render_samples, "resolution": _resolution(scene, resolution, aa),
               "aa": aa, "frames": _frames(scene, frames), "normals": normals}
    if _passes_only(scene, engine, passes_only):
        options["passes_only"] = True
    if point_lights:
        options["point_lights"] = True
    if _world(scene, world):
        options["world"] = True
    return options


def check_scene(scene) -> None:
    """BakeInputError for a scene that cannot be baked (no camera)."""
    if scene.camera is None:
        raise BakeInputError(f"Scene '{scene.name}': has no camera")
