"""One comparison from start to end: open the file, arrange it, the truth, the contenders, the
pictures, compare.json and report.md.

Outputs in DIR: ``compare.json`` (the settings of the run and one row per contender: method,
setting, seconds, errors; see ``contenders.py``), ``side_by_side.png``, ``heatmaps/<row>.png``,
``accuracy_vs_time.png`` and ``report.md`` (see ``report``). Seconds are wall clock; errors are
in shadow density (0 lit .. 1 umbra) or relative image RMSE.
"""

from __future__ import annotations

import os
import platform
import shutil
import sys
import tempfile
from pathlib import Path

import bpy

from .. import report
from . import coverage
from .contenders import Bench, bake_contenders, cycles_contenders
from .eevee import DEFAULT_EEVEE, add_eevee_rows
from .options import (
    DEFAULT_AA,
    DEFAULT_MODELS,
    DEFAULT_REFERENCE_SPP,
    DEFAULT_RENDER_SAMPLES,
    DEFAULT_SPP,
    CompareError,
    check_options,
)
from .pictures import write_pictures
from .scene import prepare_scene, render_frame
from .truth import ground_truth
from .world import WORLD_ROW


def compare_scene(blend_path, out_dir, *, spp=DEFAULT_SPP, models=DEFAULT_MODELS,
                  reference_spp=DEFAULT_REFERENCE_SPP, resolution=None, aa=DEFAULT_AA,
                  render_samples=DEFAULT_RENDER_SAMPLES, samples=None, scene_name=None,
                  repeat: int = 1, quiet: bool = False, reference_per_render=None,
                  eevee=DEFAULT_EEVEE, log=print, point_lights=(False,),
                  image_targets=report.IMAGE_TARGETS, world: bool | None = None) -> dict:
    """Compare the bake with Cycles on ``blend_path``; write the outputs into ``out_dir``.

    ``spp``: Cycles contender sample counts; ``models``: engine model names; ``aa``: the bake's
    k x k sub-pixel factors; ``reference_spp``: samples of the ground truth (two halves);
    ``resolution``: (W, H) pixels (default: the file's); ``render_samples``: samples of the
    bake's own Cycles render, one int or a sweep (a sequence: each bake setting is a curve over
    them, default DEFAULT_RENDER_SAMPLES); ``samples``: light samples of the engine's reference
    model (default: the scene's setting); ``repeat``: timed runs per contender, the fastest kept (a
    shared machine only adds time); ``quiet``: hide Blender's own stdout lines while rendering;
    ``reference_per_render``: at most this many samples per truth render (each half is then the
    mean of several renders with their own seeds; default: one render per half); ``eevee``:
    TAA sample counts of EEVEE's own soft shadows (``eevee.py``; empty: none);
    ``point_lights``: the forms of the bake's shadowless render (False: its lights as they are;
    True: its soft-shadowed lights as points, ``bake_scene(point_lights=True)``), each a curve;
    ``image_targets``: the image RMSEs whose time to reach per curve is listed (printed, in
    compare.json's ``time_to_image`` and report.md); ``world``: a world that lights the scene
    is one more row, "World" (``world.py``; False: none; None, the default: as the scene's
    World Shadows toggle says, so compare measures the bake the artist set up).
    Returns the content of compare.json. Raises CompareError for bad input.
    """
    blend_path = Path(blend_path).resolve()
    out_dir = Path(out_dir).resolve()
    check_options(spp, models, reference_spp, aa, render_samples, repeat)
    from ..cli import CliError, open_blend

    try:
        scene = open_blend(blend_path, scene_name)
    except CliError as exc:
        raise CompareError(str(exc)) from None
    if world is None:
        world = bool(getattr(scene.softshadow, "world_shadows", False))
    setup = prepare_scene(scene, resolution, world=world, log=log)
    setup.quiet = bool(quiet)
    log(f"compare {blend_path.name}: {setup.resolution[0]}x{setup.resolution[1]} px, "
        f"{len(setup.lights)} soft-shadowed light(s), "
        f"{len(setup.description['primitives'])} primitives, casters {setup.casters}"
        + (f", the world ({setup.world['type']}) as the row {WORLD_ROW!r}" if setup.world else ""))
    out_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".compare-work-", dir=out_dir))
    try:
        # warm-up: Cycles loads its kernels and builds the scene once, outside every timing
        render_frame(scene, setup, work, spp=1, seed=1, shadows=True)
        geometry = coverage.geometry_bias(scene, setup, work, setup.geometry, log)
        truth = ground_truth(scene, setup, work, reference_spp, log,
                             per_render=reference_per_render)
        if not truth.valid.any():
            raise CompareError(f"{blend_path}: no receiver pixel is lit by a soft-shadowed light "
                               "in the camera's view")
        log(f"reference noise ({truth.spp} spp, shadow density RMS): "
            f"{truth.noise['rms']:.5f} over receivers, {truth.noise['penumbra_rms']:.5f} in "
            f"penumbrae (max {truth.noise['max']:.4f})")
        for n in truth.noise["lights"]:
            if n["light"] == WORLD_ROW:
                log(f"reference noise of the world row: {n['rms']:.5f} over its receivers, "
                    f"{n['penumbra_rms']:.5f} in its penumbrae")
        bench = Bench(scene=scene, setup=setup, work_dir=work, truth=truth, repeat=int(repeat),
                      log=log)
        rows, pictures = cycles_contenders(bench, spp)
        add_eevee_rows(bench, eevee, rows, pictures)
        if models and aa:
            brows, bpics = bake_contenders(bench, models, aa, render_samples=render_samples,
                                           samples=samples, point_lights=point_lights)
            rows += brows
            pictures.update(bpics)
        images = write_pictures(out_dir, setup, truth, rows, pictures)
        _, how = report.plot_accuracy_vs_time(rows, out_dir / "accuracy_vs_time.png",
                                              noise=truth.noise["penumbra_rms"] or None,
                                              title=blend_path.name,
                                              keys=("shadow_rmse", "image_rmse"))
        log(how)
        images["shadow and image error against time (log-log)"] = "accuracy_vs_time.png"
        targets = tuple(float(x) for x in image_targets)
        to_image = report.times_to_error(rows, targets, "image_rmse")
        for line in report.time_lines(to_image, targets):
            log(line)
        meta = {
            "format": "softshadow-compare", "version": 1, "scene": blend_path.name,
            "frame": scene.frame_current, "resolution": list(setup.resolution),
            "reference_spp": truth.spp, "reference_seconds": truth.seconds,
            "reference_noise": truth.noise, "receiver_pixels": int(truth.valid.any(0).sum()),
            "penumbra_pixels": int(report.penumbra_mask(truth.density, truth.valid).sum()),
            "lights": setup.lights, "world": setup.world,
            "rows_of_truth": list(truth.names or setup.lights),
            "world_truth": (None if setup.world is None else
                            "Cycles world-only (every lamp hide_render), with and without the "
                            "casters (hide_render), the lights' bounces and seeds"),
            "casters": setup.casters, "hidden": setup.hidden,
            "truth_geometry": geometry,
            "render_samples": (int(render_samples) if isinstance(render_samples, (int, float))
                               else [int(v) for v in render_samples]),
            "point_lights": [bool(v) for v in point_lights],
            "image_targets": list(targets),
            "time_to_image": [{**e, "times": [{"image_rmse": x, **t}
                                              for x, t in e["times"].items()]}
                              for e in to_image],
            "repeat": int(repeat),
            "blender": bpy.app.version_string, "cpus": os.cpu_count(),
            "machine": platform.machine(), "python": sys.version.split()[0],
            "settings": {"max_bounces": 0, "pixel_filter": "BOX 1px", "denoising": False,
                         "adaptive_sampling": False, "use_soft_falloff": False,
                         "penumbra": list(report.PENUMBRA), "heat_max": report.HEAT_MAX},
            "pictures": images,
        }
        result = {**meta, "rows": rows}
        report.write_json(out_dir / "compare.json", result)
        report.write_report(out_dir, meta, rows, images)
        log(f"pictures: {out_dir / 'side_by_side.png'}, {out_dir / 'accuracy_vs_time.png'}, "
            f"{out_dir / 'heatmaps'}; table: {out_dir / 'report.md'}")
        return result
    finally:
        shutil.rmtree(work, ignore_errors=True)
