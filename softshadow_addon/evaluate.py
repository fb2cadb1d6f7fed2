"""Shadow densities of a scene at world positions: ``evaluate(scene, points) -> (L, ...)``.

Result convention: float64 in [0, 1], one row per light in file order, 0 = lit, 1 = umbra
(``world=True``, a scene with a world and normals: one more row, last, the world's density).
Rows of ``points`` with a non-finite coordinate get 0 (their count is in
``Evaluation.non_finite``); points a light cannot reach at all (outside a spot's cone, behind
an area light: ``lights.lit_mask``) get 0 for that light; a light of energy 0 shadows nothing
(its row is 0). These rules hold with and without planning.

Normals (``normals=``, the points' shape): world-space normals of the receivers, pointing out of
the visible side. A model with ``takes_normals`` then gives the irradiance fraction
1 - E_occluded / E_unoccluded of a Lambertian receiver, counting only the part of the light
above the receiver's horizon; a receiver with the whole light below its horizon gets 0
(``lights.above_horizon``: it receives nothing). A row of zero length or with a non-finite
component falls back to the solid-angle fraction at that point. Other models ignore normals.
Normals are chunked, tiled and culled with their points (the same rows everywhere).

Composition (see compose.py): primitives without a group form the scene's union; each blend
group is folded with its blend rule (``sum`` and ``smooth`` evaluate their primitives with
``falloff=True``, paper section 5); then the union and the groups, in the order of
``scene.groups``, are combined with ``scene.combine``. A joint model (``reference``) gets the
whole union and each whole group in one ``joint_density`` call instead.

Planning (planner.py, planned.py) skips lights, culls primitives per tile and point, fills
tiles a model proves wholly in umbra, and stops evaluating a point once its result is 1; it
never changes a result. ``profile=True`` adds the seconds of each stage (stages.py) to the
report as ``stats["stage_seconds"]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import planner
from .accumulate import Accumulator, UnionBatch, clean, joint_rows, joint_sets, uses_falloff
from .planned import planned_light
from .stages import Stages
from .tiling import image_tiling
from .types import MAX_MAGNITUDE, Light, Scene

DEFAULT_MODEL = "physical"  # the model docs/method.md recommends
DEFAULT_CHUNK = 65536  # points per chunk: bounds the memory of the models' temporaries


@dataclass(frozen=True)
class Evaluation:
    """The densities ((L,) + points.shape[:-1], float64), non-finite row count and the report."""

    densities: np.ndarray
    non_finite: int
    stats: dict


def resolve_model(model):
    """A model object from a name of ``models.MODELS`` (or a model object, returned as is)."""
    if not isinstance(model, str):
        return model
    from .models import MODELS

    if model not in MODELS:
        raise ValueError(f"model: must be one of {', '.join(sorted(MODELS))}, got {model!r}")
    return MODELS[model]


def _as_points(points) -> tuple[np.ndarray, tuple, tuple | None]:
    """(N, 3) float64 copy-or-view, the leading shape, and (H, W) for image input."""
    arr = np.asarray(points)
    if arr.ndim < 1 or arr.shape[-1] != 3 or not np.issubdtype(arr.dtype, np.number) \
            or np.iscomplexobj(arr):
        raise ValueError(f"points: must be a real (N, 3) or (H, W, 3) array, got {arr.dtype} "
                         f"{arr.shape}")
    lead = arr.shape[:-1]
    image = lead if arr.ndim == 3 else None
    return arr.reshape(-1, 3).astype(np.float64, copy=False), lead, image


def _as_normals(normals, lead: tuple) -> np.ndarray | None:
    """(N, 3) float64 unit normals, zero rows where a normal is not usable (zero length, a
    non-finite component, beyond MAX_MAGNITUDE); None for None. ValueError naming ``normals``
    unless the shape is the points' shape."""
    if normals is None:
        return None
    arr = np.asarray(normals)
    if arr.shape != lead + (3,) or not np.issubdtype(arr.dtype, np.number) \
            or np.iscomplexobj(arr):
        raise ValueError(f"normals: must be a real array of the points' shape {lead + (3,)}, "
                         f"got {arr.dtype} {arr.shape}")
    n = arr.reshape(-1, 3).astype(np.float64, copy=False)
    with np.errstate(invalid="ignore", over="ignore"):
        sq = n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1] + n[:, 2] * n[:, 2]
        plain = (sq > 1e-200) & (sq < 1e200)        # False for NaN and inf
    if np.all(plain):               # the usual case: one division, no rescaling
        return n / np.sqrt(sq)[:, None]
    n = n.copy()
    with np.errstate(invalid="ignore", over="ignore"):
        ok = np.all(np.isfinite(n) & (np.abs(n) <= MAX_MAGNITUDE), axis=1)
        n[~ok] = 0.0
        scale = np.max(np.abs(n), axis=1)
        n = n / np.where(scale > 0, scale, 1.0)[:, None]
        size = np.sqrt(np.sum(n * n, axis=1))
    return n / np.where(size > 0, size, 1.0)[:, None]


def _usable_rows(x: np.ndarray, image) -> tuple[np.ndarray | None, object]:
    """(rows, tiling): ``rows`` (N,) bool marks the rows with every coordinate finite and within
    +-MAX_MAGNITUDE, None when all are. Decided from bounds first, with no (N, 3) temporaries:
    for an image, from its tiles' bounding balls (NaN propagates into them), which are then
    kept as ``tiling`` for every light that reaches every pixel; else from the extremes."""
    if x.size == 0:
        return None, None
    if image is not None:
        tiling = image_tiling(x, image)
        with np.errstate(invalid="ignore"):
            reach = np.abs(tiling.centers) + tiling.radii[:, None]
            if np.all(reach <= MAX_MAGNITUDE):      # False for NaN
                return None, tiling
    else:
        lo, hi = x.min(), x.max()    # NaN propagates into both
        if -MAX_MAGNITUDE <= lo and hi <= MAX_MAGNITUDE:
            return None, None
    with np.errstate(invalid="ignore"):
        return np.all(np.abs(x) <= MAX_MAGNITUDE, axis=1), None


def _naive_light(scene, model, ml, x, samples, chunk, stats, normals=None) -> np.ndarray:
    """Every primitive on every point, in chunks; no culling, no early exit."""
    out = np.zeros(len(x))
    unions = UnionBatch(model, ml, scene, out)  # the exact unions, a few calls for the light
    for a in range(0, len(x), chunk):
        xc = x[a:a + chunk]
        nc = None if normals is None else normals[a:a + chunk]
        if getattr(model, "joint", False):
            out[a:a + chunk] = joint_rows(scene, model, ml, xc, samples, joint_sets(scene), nc)
            stats["evaluations"] += len(xc) * len(scene.primitives)
            continue
        acc = Accumulator(scene, len(xc), exact=(model, ml, xc, nc))
        cells = model.cell_record()     # density -> acc hand-off (models/contract.py)
        every = np.arange(len(xc))
        for j, prim in enumerate(scene.primitives):
            fo = uses_falloff(scene, prim.group, model)
            f = model.density(prim, ml, xc, samples=samples, falloff=fo, normals=nc, cells=cells)
            acc.add(prim.group, every, clean(f, len(xc)), j, cells=cells)
            stats["evaluations"] += len(xc)
        req = acc.deferred()
        out[a:a + chunk] = acc.result()
        if req is not None:
            unions.add(a + req[0], req[1:])
    unions.flush()
    return out


def evaluate_detailed(scene: Scene, points, *, model=DEFAULT_MODEL, samples: int = 64,
                      plan: bool = True, chunk: int = DEFAULT_CHUNK,
                      profile: bool = False, normals=None, world: bool = False) -> Evaluation:
    """Shadow densities of every light of ``scene`` at ``points``, with counts and the report.

    ``points``: (N, 3) or (H, W, 3) world positions, any real dtype (float32 is converted to
    float64). ``model``: a name of ``models.MODELS`` or a model object. ``samples``: light
    samples of sampling models. ``chunk``: points per chunk (memory bound). Points with a
    non-finite coordinate, or one beyond +-MAX_MAGNITUDE (1e12), get 0 and are counted as
    ``non_finite``. ``profile``: also report the seconds per stage (``stage_seconds``).
    ``normals``: None, or the receivers' normals in the points' shape (module docstring).
    ``world``: when the scene has a world and ``normals`` are given, one more row after the
    lights' with the world's density (``world_eval.evaluate_world``, docs/world.md); the
    report then says ``world_row`` (that row's index, or None) and ``world`` (its report).
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples: must be an integer >= 1, got {samples!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk: must be an integer >= 1, got {chunk!r}")
    stages = Stages(profile)
    with stages("prepare"):
        x, lead, image = _as_points(points)
        n = _as_normals(normals, lead)
        model_obj = resolve_model(model)
        if not getattr(model_obj, "takes_normals", False):
            n = None                     # the paper's family keeps its definitions
        name = model if isinstance(model, str) else getattr(model_obj, "name",
                                                            type(model_obj).__name__)
    with stages("tiling" if image is not None else "prepare"):
        finite, tiling = _usable_rows(x, image)
    with stages("prepare"):
        # a point beyond MAX_MAGNITUDE is as unusable as a non-finite one (its squares overflow)
        usable = len(x) if finite is None else int(np.count_nonzero(finite))
        non_finite = len(x) - usable
        if non_finite:
            x = np.where(finite[:, None], x, 0.0)
    stats = planner.new_stats(scene, name, plan, len(x), non_finite)
    stats["evaluations_naive"] = len(scene.lights) * usable * len(scene.primitives)
    from .lights import above_horizon, lit_mask, model_light, reaches_everywhere

    rows = np.zeros((len(scene.lights), len(x)))
    for i, light in enumerate(scene.lights):
        with stages("prepare"):
            ml = model_light(light)
            receivers = finite
            if not reaches_everywhere(ml):
                lit = lit_mask(ml, x)
                if not np.all(lit):  # all lit: the image's tiling serves this light too
                    receivers = lit if finite is None else finite & lit
            if n is not None:
                up = above_horizon(ml, x, n)
                if not np.all(up):
                    receivers = up if receivers is None else receivers & up
        _light_row(scene, light, model_obj, ml, x, receivers, image, samples, chunk, plan,
                   stats, stages, rows[i], tiling if receivers is None else None, n)
    if profile:
        stats["stage_seconds"] = stages.report()
    out = rows.reshape((len(scene.lights),) + lead)
    if world:
        out = _world_row(scene, points, normals, plan, out, stats)
    return Evaluation(out, non_finite, stats)


def _world_row(scene: Scene, points, normals, plan: bool, rows, stats) -> np.ndarray:
    """``rows`` with the world's density appended (a scene with a world, normals given),
    else unchanged; ``stats`` gains ``world_row`` and ``world``."""
    stats["world_row"], stats["world"] = None, None
    if scene.world is None or normals is None:
        return rows
    from .world_eval import evaluate_world  # world_eval imports this module

    result = evaluate_world(scene, points, normals, plan=plan)
    stats["world_row"], stats["world"] = len(rows), result.stats
    return np.concatenate([rows, result.density[None]], axis=0)


def _light_row(scene, light: Light, model, ml, x, receivers, image, samples, chunk, plan, stats,
               stages, out, tiling=None, normals=None):
    """One light's row, written into ``out`` (N,, zeros on entry): the rules of the module
    docstring, planned or naive.

    ``ml`` is the mapped light (lights.model_light); ``receivers`` (N,) the finite points it
    reaches at all (lights.lit_mask: inside a spot's cone, in front of an area light), or None
    for every point; ``tiling``: the image's tiling when it is already made; ``normals``: (N, 3)
    unit or zero rows, or None. Non-receivers are never evaluated, so they keep their 0."""
    report = {"light": light.name, "skipped": None, "hard": planner.is_hard(light),
              "evaluations": 0, "early_exits": 0}
    stats["per_light"].append(report)
    if light.energy == 0.0:
        report["skipped"] = "zero energy"
    if report["skipped"] is None and plan:
        count = len(x) if receivers is None else int(receivers.sum())
        report["skipped"] = planner.skip_reason(light, scene, count)
    if report["skipped"] is None:
        if plan:
            planned_light(scene, light, model, ml, x, receivers, image, samples, chunk, report,
                          stages, out, tiling, normals)
        else:
            idx = np.arange(len(x)) if receivers is None else np.flatnonzero(receivers)
            out[idx] = _naive_light(scene, model, ml, x[idx], samples, chunk, report,
                                    None if normals is None else normals[idx])
    if report["skipped"] is not None:
        stats["lights_skipped"].append({"light": light.name, "reason": report["skipped"]})
    if report["hard"]:
        stats["hard_lights"].append(light.name)
    stats["evaluations"] += report["evaluations"]
    stats["early_exits"] += report["early_exits"]


def evaluate(scene: Scene, points, *, model=DEFAULT_MODEL, samples: int = 64, plan: bool = True,
             chunk: int = DEFAULT_CHUNK, normals=None, world: bool = False) -> np.ndarray:
    """Shadow densities ((L,) + points.shape[:-1], float64 in [0, 1], one more row for the
    world with ``world=True``); see evaluate_detailed."""
    return evaluate_detailed(scene, points, model=model, samples=samples, plan=plan,
                             chunk=chunk, normals=normals, world=world).densities
