"""One frame of a bake: render the passes, evaluate the densities, composite, name the files.

``bake_frame(job, frame, tick, commit)`` is a generator: it yields ``tick(step)`` after each
step (``evaluate``, ``composite``, ``done``) and returns the frame's bake.json entry. Every file
is written under ``job.work_root/<frame>/`` and renamed into ``job.out_dir`` only once all of the
frame's files exist and are complete (``files.check_complete``): a failed or killed frame never
leaves a file under a final name. The renames and ``commit(entry)`` (which lists the frame) come
after the last yield, with Ctrl-C held (``interrupts.sigint_held``): a cancel either finds the
frame listed with all of its files or none of them in place.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import compositor, export, files, render, signals
from . import interrupts, passes, subpixel, world_pass
from .options import BakeInputError, engine_model, unique_names


@dataclass(frozen=True)
class BakeJob:
    """What every frame of one bake shares."""

    scene: object
    options: dict          # resolve_options' dict
    out_dir: Path          # the checked output folder
    work_root: Path        # this process's work folder in out_dir
    view_layer: object
    _names: dict = field(default_factory=dict, compare=False)

    def light_files(self, names) -> list[str]:
        """File-name forms of the light names, unique, the same for the same names."""
        key = tuple(names)
        if key not in self._names:
            self._names[key] = unique_names(names)
        return self._names[key]


def describe(scene, with_world=False) -> dict:
    """The engine's scene description of the current frame (``with_world``: with the world's
    block, docs/world.md); BakeInputError for bad data (a refused world names its node)."""
    try:
        return export.scene_description(scene, with_world=with_world)
    except export.ExportError as exc:
        raise BakeInputError(str(exc)) from None


def _light_objects(scene, desc):
    objs = []
    for entry in desc["lights"]:
        obj = scene.objects.get(entry.get("object", entry.get("name", "")))
        if obj is None:
            raise BakeInputError(f"light '{entry.get('object')}': not found in the scene")
        objs.append(obj)
    return objs


def _evaluate(desc, points, normals, model, samples):
    """(L, N) densities and the engine's report for world points (N, 3) and their normals
    ((N, 3), or None: the solid-angle fraction)."""
    from ... import softshadow_addon as engine

    extra = {} if normals is None else {"normals": normals}
    result = engine.evaluate_detailed(engine.parse_scene(desc), points, model=model,
                                      samples=samples, **extra)
    return np.asarray(result.densities), dict(result.stats)


def _densities(job, desc, pos, normals, mask, n_lights, k):
    """Per light the density image (H, W) float32 in [0, 1] (k x k box-filtered), and the
    engine's report. ``normals``: (H, W, 3) at the positions' pixels, or None."""
    options = job.options
    points = pos[mask]
    point_normals = None if normals is None else normals[mask]
    dens_pts, report = _evaluate(desc, points, point_normals, options["model"],
                                 options["samples"])
    densities = []
    for i in range(n_lights):
        full = np.zeros(mask.shape, dtype=np.float64)
        full[mask] = dens_pts[i] if len(points) else 0.0
        densities.append(np.clip(render.box_filter(full, k), 0.0, 1.0).astype(np.float32))
    return densities, report


def _write_subpixel(scene, directory, combined, comp_lights, arrays, k):
    """The sub-pixel composite (``subpixel.compose``) of the (H k, W k) ``combined`` and
    ``comp_lights``, written with ``arrays`` in one compositor run; the densities of
    ``arrays`` are replaced by the lights' weighted ones, and the combined render and the
    lights' contributions (keys "combined", "light<i>", "world") are written at the output
    resolution too. Returns (written {name: path}, composite exr, composite png)."""
    parts = subpixel.compose(combined, comp_lights, k)
    arrays["combined"] = parts["combined"]
    for i, (light, (contribution, density)) in enumerate(
            zip(comp_lights, parts["lights"], strict=True)):
        world = light.get("key") == "world"
        arrays["world" if world else f"light{i}"] = contribution
        arrays["density_world" if world else f"density{i}"] = density
    written = render.write_exrs(scene, directory, {**arrays, "composite": parts["composite"]},
                                png=("composite",))
    return written, written["composite"], written["composite.png"]


def density_quantity(options) -> str:
    """What a density of this bake is (``Model.quantity``), e.g. 'irradiance fraction'."""
    return str(engine_model(options["model"]).quantity(bool(options["normals"])))


def _strength(light_obj) -> float:
    return round(float(getattr(getattr(light_obj.data, "softshadow", None), "strength", 1.0)), 6)


def _stats(options, desc, mask, n_lights, report, non_finite) -> dict:
    w, h = options["resolution"]
    skipped = [{"light": pl.get("light"), "reason": pl["skipped"]}
               for pl in report.get("per_light", []) if pl.get("skipped")]
    non_finite += int(report.get("non_finite_points", 0))
    if non_finite:
        skipped.append({"reason": "non-finite positions", "count": non_finite})
    return {"pixels": int(w * h), "positions": int(mask.size), "evaluated": int(mask.sum()),
            "evaluations": int(report.get("evaluations", mask.sum() * len(desc["primitives"])
                                           * n_lights)),
            "primitives": len(desc["primitives"]), "lights": n_lights, "skipped": skipped}


def _move_into_place(final: dict, out_dir: Path) -> None:
    """Rename each {key: (work file, final name)} into ``out_dir``, once all are complete."""
    for src, _dst in final.values():  # a full disk truncates files silently: none gets a name
        files.check_complete(src)
    for src, dst in final.values():
        os.replace(src, out_dir / dst)


def bake_frame(job: BakeJob, frame: int, tick, commit):
    """Generator: bake ``frame`` into ``job.work_root/<frame>``, then rename its files into
    ``job.out_dir`` and ``commit(entry)`` (no yield between, Ctrl-C held). Yields
    ``tick(step name)``; returns the frame's bake.json entry."""
    scene, options = job.scene, job.options
    work = job.work_root / f"{frame:04d}"
    # frame_set and the evaluated depsgraph run the add-on's depsgraph handler, where Blender
    # would print and drop a KeyboardInterrupt (signals.held_during_blender)
    with signals.held_during_blender():
        scene.frame_set(frame)
        desc = describe(scene, with_world=world_pass.wanted(options))
    world_skip = world_pass.skip_reason(options, desc)
    options = world_pass.frame_options(options, world_skip)  # "world" only with a world pass
    lights = _light_objects(scene, desc)
    names = [obj.name for obj in lights]
    tag = f"{frame:04d}"
    t0 = time.perf_counter()
    main, contrib, pos_files, k = passes.render_frame(
        scene, options, lights, work, job.view_layer, export.shadow_casters_to_hide(scene))
    t_render = time.perf_counter() - t0
    yield tick("evaluate")

    t0 = time.perf_counter()
    pos, mask, non_finite = passes.positions(scene, options, pos_files)
    normals = passes.normals(scene, options, pos_files, mask)
    sub = subpixel.wanted(options)  # densities per sub-pixel, filtered with the composite
    densities, report = _densities(job, desc, pos, normals if options["normals"] else None,
                                   mask, len(lights), 1 if sub else k)
    world_on = world_pass.wanted(options)
    t_world = time.perf_counter()
    if world_on:
        world_density, world_stats = world_pass.density(desc, pos, normals, mask,
                                                        1 if sub else k)
    t_world = time.perf_counter() - t_world
    arrays = {"position": np.concatenate([pos, mask[..., None].astype(np.float64)], axis=-1)}
    if normals is not None:
        valid = np.any(normals != 0.0, axis=-1)
        arrays["normal"] = np.concatenate([normals, valid[..., None].astype(np.float64)], axis=-1)
    arrays.update((f"density{i}", dens) for i, dens in enumerate(densities))
    if world_on:
        arrays["density_world"] = world_density
    passes_only = bool(options.get("passes_only"))  # no composite: the user's render makes it
    comp_lights = [{"name": names[i], "strength": _strength(lights[i])}
                   for i in range(len(lights))]
    if world_on:  # one more entry of the composite: strength x world light x world density
        comp_lights.append({"name": world_pass.label(names),
                            "strength": world_pass.strength(scene), "key": "world"})
    one_run = not passes_only and (sub or compositor.COMPOSE == "numpy")
    if not one_run:  # the densities written now; the node group's composite (if any) after
        written = render.write_exrs(scene, work / "out", arrays)
    t_bake = time.perf_counter() - t0
    yield tick("composite")

    t0 = time.perf_counter()
    if not passes_only:
        for i, light in enumerate(comp_lights):
            if light.get("key") == "world":
                light.update(contribution=render.read_exr(contrib["world"]),
                             density=world_density)
            else:
                light.update(contribution=render.read_exr(contrib[i]), density=densities[i])
        combined = render.read_exr(main["image"])
        if sub:
            written, exr, png = _write_subpixel(scene, work / "out", combined, comp_lights,
                                                arrays, k)
        elif one_run:  # composed in numpy, written in one compositor run with the densities
            exr, png, written = compositor.composite(scene, work / "out", combined,
                                                     comp_lights, also=arrays)
        else:
            exr, png = compositor.composite(scene, work / "comp", combined, comp_lights)
    final = {"position": (written["position"], f"position_{tag}.exr")}
    if not passes_only:
        final.update(composite_exr=(exr, f"composite_{tag}.exr"),
                     composite_png=(png, f"composite_{tag}.png"),
                     combined=(written["combined"] if sub else main["image"],
                               f"combined_{tag}.exr"))
    t_comp = time.perf_counter() - t0
    if normals is not None:
        final["normal"] = (written["normal"], f"normal_{tag}.exr")
    for i, safe in enumerate(job.light_files(names)):
        final[f"density{i}"] = (written[f"density{i}"], f"shadow_density_{safe}_{tag}.exr")
        if not passes_only:
            final[f"light{i}"] = (written[f"light{i}"] if sub else contrib[i],
                                  f"light_{safe}_{tag}.exr")
    if world_on:
        final["density_world"] = (written["density_world"], f"density_world_{tag}.exr")
        if not passes_only:
            final["world"] = (written["world"] if sub else contrib["world"],
                              f"world_{tag}.exr")
    stats = _stats(options, desc, mask, len(lights), report, non_finite)
    quantity = density_quantity(options)
    yield tick("done")  # the last yield: a cancel here leaves no file of this frame in place
    entry = {"frame": frame, "status": "done"}
    if not passes_only:
        entry["composite"] = {"exr": final["composite_exr"][1], "png": final["composite_png"][1]}
    entry["position"] = final["position"][1]
    if not passes_only:
        entry["combined"] = final["combined"][1]
    entry.update({
        "lights": {names[i]: {"shadow_density": final[f"density{i}"][1],
                              **({} if passes_only else
                                 {"contribution": final[f"light{i}"][1]}),
                              "strength": comp_lights[i]["strength"],
                              "quantity": quantity, "normals": bool(options["normals"])}
                   for i in range(len(lights))},
        "timings_s": {"render": round(t_render, 4), "bake": round(t_bake, 4),
                      "composite": round(t_comp, 4),
                      **({"world": round(t_world, 4)} if world_on else {})},
        "stats": stats,
    })
    if normals is not None:
        entry["normal"] = final["normal"][1]
    if world_on:
        entry["world"] = world_pass.entry(final["density_world"][1],
                                          final["world"][1] if "world" in final else None,
                                          comp_lights[-1]["strength"], world_stats)
    elif world_skip != "off":
        entry["world"] = {"skipped": world_skip}
    with interrupts.sigint_held():
        _move_into_place(final, job.out_dir)
        commit(entry)
    shutil.rmtree(work, ignore_errors=True)
    return entry
