"""Shadow densities of a scene at world positions: ``evaluate(scene, points) -> (L, ...)``.

Result convention: float64 in [0, 1], one row per light in file order, 0 = lit, 1 = umbra.
Rows of ``points`` with a non-finite coordinate get 0 (their count is in
``Evaluation.non_finite``); points a light cannot reach at all (outside a spot's cone, behind
an area light: ``lights.lit_mask``) get 0 for that light; a light of energy 0 shadows nothing
(its row is 0). These rules hold with and without planning.

Composition (see compose.py): primitives without a group form the scene's union; each blend
group is folded with its blend rule (``sum`` and ``smooth`` evaluate their primitives with
``falloff=True``, paper section 5); then the union and the groups, in the order of
``scene.groups``, are combined with ``scene.combine``. A joint model (``reference``) gets the
whole union and each whole group in one ``joint_density`` call instead.

Planning (planner.py) skips lights, culls primitives per tile and point, and stops
evaluating a point once its result is 1; it never changes a result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import compose, planner
from .types import MAX_MAGNITUDE, Light, Scene

DEFAULT_MODEL = "physical"  # the model docs/method.md recommends
DEFAULT_CHUNK = 65536  # points per chunk: bounds the memory of the models' temporaries
FALLOFF_BLENDS = ("sum", "smooth")  # blends whose primitives use their falloff radii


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


def _model_radius(model_light) -> float:
    """The radius of the ball a mapped light presents to models (0 when it has none)."""
    radius = getattr(model_light, "radius", 0.0)
    try:
        radius = float(radius)
    except (TypeError, ValueError):
        return 0.0
    return radius if np.isfinite(radius) else 0.0


def _clean(f, n: int) -> np.ndarray:
    """A model's output as (n,) float64 in [0, 1] with NaN as 0 (defence in depth)."""
    f = np.asarray(f, dtype=np.float64).reshape(n)
    return np.clip(np.nan_to_num(f, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)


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


class _Accumulator:
    """Per-point accumulation of the union and the groups for one light, in file order."""

    def __init__(self, scene: Scene, n: int):
        self.scene = scene
        self.union = np.zeros(n)
        self.groups = {name: np.zeros(n) for name in scene.groups}
        self.done = np.zeros(n, dtype=bool)

    def rule(self, group: str | None) -> str:
        return self.scene.combine if group is None else self.scene.groups[group].blend

    def add(self, group: str | None, idx: np.ndarray, f: np.ndarray) -> None:
        acc = self.union if group is None else self.groups[group]
        acc[idx] = compose.combine(self.rule(group), acc[idx], f)
        self.done[idx] |= acc[idx] >= 1.0

    def result(self) -> np.ndarray:
        out = self.union
        for name in self.scene.groups:
            out = compose.combine(self.scene.combine, out, self.groups[name])
        return np.clip(out, 0.0, 1.0)


def _falloff(scene: Scene, group: str | None, model) -> bool:
    """Evaluate a primitive of ``group`` with its falloff radii (paper section 5)? Only in
    blend groups, and only for models that keep that remedy (``Model.blend_falloff``)."""
    return (group is not None and scene.groups[group].blend in FALLOFF_BLENDS
            and getattr(model, "blend_falloff", True))


def _joint_sets(scene: Scene):
    """((group or None, primitive indices), ...): the union first, then each group."""
    sets = [(None, [j for j, p in enumerate(scene.primitives) if p.group is None])]
    sets += [(g, [j for j, p in enumerate(scene.primitives) if p.group == g]) for g in scene.groups]
    return [(g, idx) for g, idx in sets if idx]


def _joint_rows(scene, model, ml, x, samples, keep_sets) -> np.ndarray:
    """Joint-model densities at x (n, 3): one call per set; ``keep_sets`` lists the kept indices."""
    acc = _Accumulator(scene, len(x))
    for group, idx in keep_sets:
        if not idx or len(x) == 0:
            continue
        blend = None if group is None else scene.groups[group].blend
        f = model.joint_density([scene.primitives[j] for j in idx], ml, x, samples=samples,
                                blend=blend)
        if group is None:
            acc.union = _clean(f, len(x))
        else:
            acc.groups[group] = _clean(f, len(x))
    return acc.result()


def _naive_light(scene, model, ml, x, samples, chunk, stats) -> np.ndarray:
    """Every primitive on every point, in chunks; no culling, no early exit."""
    out = np.zeros(len(x))
    for a in range(0, len(x), chunk):
        xc = x[a:a + chunk]
        if getattr(model, "joint", False):
            out[a:a + chunk] = _joint_rows(scene, model, ml, xc, samples, _joint_sets(scene))
            stats["evaluations"] += len(xc) * len(scene.primitives)
            continue
        acc = _Accumulator(scene, len(xc))
        every = np.arange(len(xc))
        for prim in scene.primitives:
            fo = _falloff(scene, prim.group, model)
            f = model.density(prim, ml, xc, samples=samples, falloff=fo)
            acc.add(prim.group, every, _clean(f, len(xc)))
            stats["evaluations"] += len(xc)
        out[a:a + chunk] = acc.result()
    return out


def _tile_indices(first: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenated ``arange(first[i], first[i] + lengths[i])`` for every i (vectorised)."""
    ends = np.cumsum(lengths)
    return np.arange(ends[-1]) + np.repeat(first - (ends - lengths), lengths)


@dataclass(frozen=True, eq=False)
class _LightJob:
    """What every chunk of one planned light needs: the scene, the model and its mapped light
    ``ml``, the light's culling ``bound``, the primitives' bounding balls (``centers`` (P, 3),
    ``radii`` (P,)) and the light samples of sampling models."""

    scene: Scene
    model: object
    ml: object
    bound: planner.LightBound
    centers: np.ndarray
    radii: np.ndarray
    samples: int


@dataclass(frozen=True, eq=False)
class _ChunkResult:
    """One chunk's densities (n,), which primitives may shadow one of its tiles (P,) bool, the
    evaluations done and the points that stopped early (their result reached 1)."""

    densities: np.ndarray
    used: np.ndarray
    evaluations: int
    early_exits: int


def _planned_chunk(job: _LightJob, xs, tiling, tiles, keep) -> _ChunkResult:
    """Densities at the sorted points ``xs`` of tile range ``tiles`` (a, b) for the kept primitives.

    ``keep`` (P,) marks the primitives that may shadow the chunk; they are culled per tile and
    per point, evaluated in file order, and points stop once their result is 1.
    """
    scene, model = job.scene, job.model
    a, b = tiles
    counts = np.diff(tiling.starts[a:b + 1])
    cand = np.flatnonzero(keep)
    tile_keep = planner.may_shadow(job.centers[cand], job.radii[cand], tiling.centers[a:b],
                                   tiling.radii[a:b], job.bound)
    used = np.zeros(len(scene.primitives), dtype=bool)
    used[cand[tile_keep.any(axis=0)]] = True
    if getattr(model, "joint", False):
        used_idx = np.flatnonzero(used)
        pts = np.repeat(tile_keep.any(axis=1), counts)
        used_set = set(used_idx.tolist())
        sets = [(g, [j for j in idx if j in used_set]) for g, idx in _joint_sets(scene)]
        out = np.zeros(len(xs))
        evaluations = 0
        if used_idx.size and pts.any():
            out[pts] = _joint_rows(scene, model, job.ml, xs[pts], job.samples, sets)
            evaluations = int(pts.sum()) * int(used_idx.size)
        return _ChunkResult(out, used, evaluations, 0)
    acc = _Accumulator(scene, len(xs))
    first = tiling.starts[a:b] - tiling.starts[a]
    evaluations = 0
    for col, j in enumerate(cand):
        kept = np.flatnonzero(tile_keep[:, col])
        if kept.size == 0:
            continue
        idx = _tile_indices(first[kept], counts[kept])
        idx = idx[~acc.done[idx]]
        if idx.size == 0:
            continue
        idx = idx[planner.point_keep(xs[idx], job.centers[j], job.radii[j], job.bound)]
        if idx.size == 0:
            continue
        prim = scene.primitives[j]
        fo = _falloff(scene, prim.group, model)
        f = model.density(prim, job.ml, xs[idx], samples=job.samples, falloff=fo)
        acc.add(prim.group, idx, _clean(f, idx.size))
        evaluations += int(idx.size)
    return _ChunkResult(acc.result(), used, evaluations, int(acc.done.sum()))


def _planned_light(scene, light, model, ml, x, receivers, image, samples, chunk, report):
    """One light's densities at all points (N,), planned. ``receivers``: the points it lights;
    ``image``: (H, W) when the points are an image's pixels in row-major order."""
    centers, radii = planner.primitive_balls(
        scene.primitives, [_falloff(scene, p.group, model) for p in scene.primitives])
    job = _LightJob(scene, model, ml, planner.light_bound(light, extra_radius=_model_radius(ml)),
                    centers, radii, samples)
    tiling = planner.make_tiling(x, receivers, image)
    chunks = planner.chunk_ranges(tiling, chunk)
    chunk_keep = planner.cull_chunks(tiling, chunks, centers, radii, job.bound)
    report["tiles"] = tiling.count
    used_any = np.zeros(len(scene.primitives), dtype=bool)
    out = np.zeros(len(x))
    for (a, b), keep in zip(chunks, chunk_keep, strict=True):
        if not keep.any():
            continue
        sel = tiling.order[tiling.starts[a]:tiling.starts[b]]
        res = _planned_chunk(job, x[sel], tiling, (a, b), keep)
        out[sel] = res.densities
        used_any |= res.used
        report["evaluations"] += res.evaluations
        report["early_exits"] += res.early_exits
    report["primitives_culled"] = int((~used_any).sum())
    if not used_any.any():
        report["skipped"] = "no caster"
    return out


def evaluate_detailed(scene: Scene, points, *, model=DEFAULT_MODEL, samples: int = 64,
                      plan: bool = True, chunk: int = DEFAULT_CHUNK) -> Evaluation:
    """Shadow densities of every light of ``scene`` at ``points``, with counts and the report.

    ``points``: (N, 3) or (H, W, 3) world positions, any real dtype (float32 is converted to
    float64). ``model``: a name of ``models.MODELS`` or a model object. ``samples``: light
    samples of sampling models. ``chunk``: points per chunk (memory bound). Points with a
    non-finite coordinate, or one beyond +-MAX_MAGNITUDE (1e12), get 0 and are counted as
    ``non_finite``.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples: must be an integer >= 1, got {samples!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk: must be an integer >= 1, got {chunk!r}")
    x, lead, image = _as_points(points)
    model_obj = resolve_model(model)
    name = model if isinstance(model, str) else getattr(model_obj, "name", type(model_obj).__name__)
    # a point beyond MAX_MAGNITUDE is as unusable as a non-finite one (its squares overflow)
    with np.errstate(invalid="ignore"):
        finite = np.all(np.abs(x) <= MAX_MAGNITUDE, axis=1)
    non_finite = len(x) - int(np.count_nonzero(finite))
    if non_finite:
        x = np.where(finite[:, None], x, 0.0)
    stats = planner.new_stats(scene, name, plan, len(x), non_finite)
    stats["evaluations_naive"] = len(scene.lights) * int(finite.sum()) * len(scene.primitives)
    from .lights import lit_mask, model_light

    rows = np.zeros((len(scene.lights), len(x)))
    for i, light in enumerate(scene.lights):
        ml = model_light(light)
        receivers = finite & lit_mask(ml, x)
        rows[i] = _light_row(scene, light, model_obj, ml, x, receivers, image, samples, chunk,
                             plan, stats)
    rows = np.clip(np.nan_to_num(rows, nan=0.0), 0.0, 1.0)
    return Evaluation(rows.reshape((len(scene.lights),) + lead), non_finite, stats)


def _light_row(scene, light: Light, model, ml, x, receivers, image, samples, chunk, plan, stats):
    """One light's row (N,): the rules of the module docstring, planned or naive.

    ``ml`` is the mapped light (lights.model_light); ``receivers`` (N,) the finite points it
    reaches at all (lights.lit_mask: inside a spot's cone, in front of an area light)."""
    report = {"light": light.name, "skipped": None, "hard": planner.is_hard(light),
              "evaluations": 0, "early_exits": 0}
    stats["per_light"].append(report)
    out = np.zeros(len(x))
    if light.energy == 0.0:
        report["skipped"] = "zero energy"
    if report["skipped"] is None and plan:
        report["skipped"] = planner.skip_reason(light, scene, int(receivers.sum()))
    if report["skipped"] is None:
        if plan:
            out = _planned_light(scene, light, model, ml, x, receivers, image, samples, chunk,
                                 report)
        else:
            idx = np.flatnonzero(receivers)
            out[idx] = _naive_light(scene, model, ml, x[idx], samples, chunk, report)
    if report["skipped"] is not None:
        stats["lights_skipped"].append({"light": light.name, "reason": report["skipped"]})
    if report["hard"]:
        stats["hard_lights"].append(light.name)
    stats["evaluations"] += report["evaluations"]
    stats["early_exits"] += report["early_exits"]
    return np.where(receivers, out, 0.0)


def evaluate(scene: Scene, points, *, model=DEFAULT_MODEL, samples: int = 64, plan: bool = True,
             chunk: int = DEFAULT_CHUNK) -> np.ndarray:
    """Shadow densities ((L,) + points.shape[:-1], float64 in [0, 1]); see evaluate_detailed."""
    return evaluate_detailed(scene, points, model=model, samples=samples, plan=plan,
                             chunk=chunk).densities
