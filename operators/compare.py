"""Compare the bake with Cycles' own soft shadows: ground truth, contenders, errors, time.

``compare_scene(blend, out_dir, ...)`` opens a .blend (without running its scripts; it is never
saved) and measures, at one frame and resolution:

1. **Ground truth.** Cycles renders the primitives' generated geometry (``generated.py``; metaball
   primitives are their own geometry) with real soft shadows at the reference sample count, as
   two halves with different seeds. Sphere lights are true spheres (``use_soft_falloff`` off);
   no denoising, no adaptive sampling, direct light only (``max_bounces = 0``), a 1-pixel box
   pixel filter (the bake's ``--aa`` is a box filter too). Each soft-shadowed light has its own
   light group. The true density of light i at a receiver pixel is
   ``1 - L_i(shadows) / L_i(no primitive shadows)`` (``report.true_density``); the shadowless
   render shares the seed, so lit and umbra pixels are exact and only penumbrae carry noise.
   Receiver pixels: not background (Depth), not a caster's own pixel (Object Index, dilated by
   one pixel), unshadowed light above 1e-3 of the light's level. The reference's own noise is
   RMS(half a - half b) / 2 (``report.reference_noise``); it is printed and stored.
2. **Cycles contenders** at each ``spp`` (other seeds): seconds of the render; density
   ``1 - L_i / L_i(reference, no shadows)``; final-image error against the reference image.
3. **Bake contenders** for each model and ``aa``: ``bake.bake_scene`` with Cycles (its own
   shadowless render at ``bake_spp``); seconds in total (wall clock of the whole bake) and of
   the density evaluation alone (``bake.json`` ``timings_s.bake``); its shadow-density EXRs and
   composite against the truth.
4. Outputs in DIR: ``compare.json``, ``side_by_side.png``, ``heatmaps/<row>.png``,
   ``accuracy_vs_time.png``, ``report.md`` (see ``report.py``).

What the primitives stand in for is taken out of the picture: meshes linked as ``shadow_of``
and primitive objects that render a surface of their own (curves, TRIANGLES meshes) lose every
Cycles ray visibility, since the generated geometry shows them instead. Every row is measured
in this run; nothing is copied from elsewhere.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from . import compat, export, generated, render, report

DEFAULT_SPP = (1, 4, 16, 64, 256)
DEFAULT_MODELS = ("paper", "exact_tangent", "smooth", "physical", "reference")
DEFAULT_AA = (1, 2)
DEFAULT_REFERENCE_SPP = 1024
DEFAULT_BAKE_SPP = 16          # samples of the bake's own (shadowless) Cycles render
REFERENCE_SEEDS = (1009, 2003)  # the two half-sample reference renders
CONTENDER_SEED = 31            # Cycles contender k renders with seed CONTENDER_SEED + k
CASTER_INDEX = 7301            # Object pass index given to the casters (to mask their pixels)
LIGHTGROUP_PREFIX = "sscmp_"
RAY_VISIBILITY = ("visible_camera", "visible_diffuse", "visible_glossy", "visible_transmission",
                  "visible_volume_scatter", "visible_shadow")

DEMO_SAMPLE = Path(__file__).resolve().parents[1] / "sample_blends" / "spheres.blend"


class CompareError(ValueError):
    """Bad input for a comparison; the message names the file, object or option."""


@dataclass
class Setup:
    """What ``prepare_scene`` arranged: the lights (object names, light-group names, engine
    description order), the casters whose shadows are switched, the resolution in pixels."""

    lights: list[str]
    lightgroups: list[str]
    casters: list[str]
    hidden: list[str]
    resolution: tuple[int, int]
    description: dict = field(default_factory=dict)
    quiet: bool = False          # hide Blender's own lines ("Saved: ...") while rendering


@contextmanager
def blender_output_hidden(enabled: bool):
    """While active, what Blender writes to stdout (file descriptor 1: a "Saved: ..." line per
    pass file) goes to a temporary file; it is replayed on stderr if the block raises."""
    if not enabled:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield
        except BaseException:
            sys.stdout.flush()
            os.dup2(saved, 1)
            sink.seek(0)
            sys.stderr.write(sink.read().decode(errors="replace")[-4000:])
            raise
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


# ------------------------------------------------------------------------------ scene setup


def prepare_scene(scene, resolution=None) -> Setup:
    """Arrange ``scene`` (an opened file that is never saved) for the comparison renders.

    Makes the generated geometry, switches sphere lights to true spheres, sets Cycles CPU with
    no denoising, no adaptive sampling, direct light only and a 1 px box filter, adds one light
    group per soft-shadowed light, marks the casters with an object pass index and takes the
    meshes the primitives stand in for out of every ray. Raises CompareError for scenes the
    comparison cannot handle (no camera, no soft-shadowed light, no primitive).
    """
    if scene.camera is None:
        raise CompareError(f"scene {scene.name!r} has no camera (set Scene > Camera)")
    try:
        desc = export.scene_description(scene, bpy.context.evaluated_depsgraph_get())
    except export.ExportError as exc:
        raise CompareError(str(exc)) from None
    if not desc["primitives"]:
        raise CompareError(f"scene {scene.name!r} has no soft-shadow primitive")
    built = generated.update_geometry(scene, bpy.context.evaluated_depsgraph_get())
    if built["errors"]:
        name, msg = next(iter(built["errors"].items()))
        raise CompareError(f"Object '{name}': no geometry can be made for it: {msg}")

    r = scene.render
    if resolution is None:
        resolution = (r.resolution_x * r.resolution_percentage // 100,
                      r.resolution_y * r.resolution_percentage // 100)
    r.resolution_x, r.resolution_y = int(resolution[0]), int(resolution[1])
    r.resolution_percentage = 100
    r.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.use_denoising = False
    c.use_adaptive_sampling = False
    c.use_animated_seed = False
    c.max_bounces = 0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    r.film_transparent = False
    if hasattr(c, "time_limit"):
        c.time_limit = 0.0

    light_objs = export.light_objects(scene)
    for obj in light_objs:
        if obj.data.type in ("POINT", "SPOT"):
            obj.data.use_soft_falloff = False

    view_layer = scene.view_layers[0]
    lightgroups = []
    for i, obj in enumerate(light_objs):
        name = f"{LIGHTGROUP_PREFIX}{i}"
        if view_layer.lightgroups.get(name) is None:
            view_layer.lightgroups.add(name=name)
        obj.lightgroup = name
        lightgroups.append(name)
    render.enable_passes(view_layer, depth=True)
    view_layer.use_pass_object_index = True

    generated = [o for o in scene.objects if export.is_generated(o)]
    metaballs = [o for o in export.primitive_objects(scene) if o.type == "META"]
    casters = generated + metaballs
    keep = {o.name for o in casters}
    hidden = [o for o in export.shadow_casters_to_hide(scene) if o.name not in keep]
    for obj in hidden:
        for flag in RAY_VISIBILITY:
            setattr(obj, flag, False)
    for obj in casters:
        obj.hide_render = False
        obj.visible_camera = True
        obj.pass_index = CASTER_INDEX
    return Setup(lights=[o.name for o in light_objs], lightgroups=lightgroups,
                 casters=[o.name for o in casters], hidden=[o.name for o in hidden],
                 resolution=(r.resolution_x, r.resolution_y), description=desc)


def set_shadows(scene, setup: Setup, on: bool) -> None:
    """Switch the casters' Cycles shadows on (ground truth) or off (shadowless)."""
    for name in setup.casters:
        scene.objects[name].visible_shadow = on


# ------------------------------------------------------------------------------ rendering


@dataclass
class Frame:
    """One Cycles render: arrays with row 0 at the *top*; ``seconds`` of the render call."""

    image: np.ndarray            # (H, W, 4) linear Combined
    lights: list[np.ndarray]     # per soft-shadowed light (H, W, 4) Combined_<group>
    depth: np.ndarray            # (H, W)
    index: np.ndarray            # (H, W) object pass index (point-sampled)
    seconds: float


def render_frame(scene, setup: Setup, work_dir, *, spp: int, seed: int, shadows: bool) -> Frame:
    """Render the current frame with Cycles at ``spp`` samples and ``seed`` and read its passes.

    ``seconds`` is the wall clock of the render call alone (the passes it writes included,
    reading them back excluded)."""
    scene.cycles.samples = int(spp)
    scene.cycles.seed = int(seed)
    set_shadows(scene, setup, shadows)
    slots = [render.IMAGE, render.DEPTH, ("index", "FLOAT", compat.object_index_socket())]
    slots += [render.light_pass(f"light{i}", g) for i, g in enumerate(setup.lightgroups)]
    folder = Path(tempfile.mkdtemp(prefix="frame-", dir=work_dir))
    with blender_output_hidden(setup.quiet):
        t0 = time.perf_counter()
        paths = render.render_passes(scene, folder, slots)
        seconds = time.perf_counter() - t0

    def read(name):
        return np.ascontiguousarray(render.read_exr(paths[name])[::-1]).astype(np.float64)

    frame = Frame(image=read("image"), depth=read("depth")[..., 0], index=read("index")[..., 0],
                  lights=[read(f"light{i}") for i in range(len(setup.lightgroups))],
                  seconds=seconds)
    shutil.rmtree(folder, ignore_errors=True)
    return frame


def dilate(mask: np.ndarray, px: int = 1) -> np.ndarray:
    """Boolean ``mask`` grown by ``px`` pixels (8-neighbourhood)."""
    out = np.asarray(mask, bool).copy()
    for _ in range(px):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        grown[1:, 1:] |= out[:-1, :-1]
        grown[:-1, :-1] |= out[1:, 1:]
        grown[1:, :-1] |= out[:-1, 1:]
        grown[:-1, 1:] |= out[1:, :-1]
        out = grown
    return out


@dataclass
class Truth:
    """The ground truth: per light density and validity (L, H, W), the final image, noise."""

    density: np.ndarray
    valid: np.ndarray
    image: np.ndarray
    unlit: list[np.ndarray]
    receiver: np.ndarray
    noise: dict
    seconds: float
    spp: int


def ground_truth(scene, setup: Setup, work_dir, reference_spp: int, log=print) -> Truth:
    """Reference renders (two halves x with / without the casters' shadows) and the truth."""
    half = max(1, reference_spp // 2)
    lit, unlit, t0 = [], [], time.perf_counter()
    for k, seed in enumerate(REFERENCE_SEEDS):
        log(f"reference: half {k + 1}/2, {half} spp, with shadows")
        lit.append(render_frame(scene, setup, work_dir, spp=half, seed=seed, shadows=True))
        log(f"reference: half {k + 1}/2, {half} spp, without the primitives' shadows")
        unlit.append(render_frame(scene, setup, work_dir, spp=half, seed=seed, shadows=False))
    seconds = time.perf_counter() - t0
    fg = render.foreground_mask(lit[0].depth, scene.camera)
    receiver = fg & ~dilate(np.round(lit[0].index) == CASTER_INDEX)
    receiver &= ~dilate(~fg)
    dens, valid, un_mean, halves = [], [], [], []
    for i in range(len(setup.lights)):
        lit_i = 0.5 * (lit[0].lights[i] + lit[1].lights[i])
        un_i = 0.5 * (unlit[0].lights[i] + unlit[1].lights[i])
        d, v = report.true_density(lit_i, un_i, receiver)
        da, _ = report.true_density(lit[0].lights[i], unlit[0].lights[i], v)
        db, _ = report.true_density(lit[1].lights[i], unlit[1].lights[i], v)
        dens.append(d)
        valid.append(v)
        un_mean.append(un_i)
        halves.append((da, db))
    density, valid_arr = np.stack(dens), np.stack(valid)
    noise = report.reference_noise(np.stack([h[0] for h in halves]),
                                   np.stack([h[1] for h in halves]), valid_arr,
                                   report.penumbra_mask(density, valid_arr))
    image = 0.5 * (lit[0].image + lit[1].image)
    return Truth(density=density, valid=valid_arr, image=image, unlit=un_mean, receiver=receiver,
                 noise=noise, seconds=seconds, spp=2 * half)


# ------------------------------------------------------------------------------ contenders


def _row(method, setting, seconds, truth: Truth, density, image, **extra) -> dict:
    m = report.density_metrics(truth.density, density, truth.valid)
    row = {"method": method, "setting": setting, "seconds": float(seconds),
           "bake_seconds": None, **m,
           "image_rmse": report.image_rmse(truth.image, image),
           "image_rmse_receivers": report.image_rmse(truth.image, image, truth.receiver)}
    row.update(extra)
    return row


def cycles_contenders(scene, setup, work_dir, truth: Truth, spps, log=print, repeat: int = 1):
    """One row per spp: a Cycles render with the casters' shadows (its own seed). With
    ``repeat`` > 1 the same render (same seed, same pixels) runs that many times and the row
    keeps the fastest wall clock (other work on a shared machine only ever adds time)."""
    rows, pictures = [], {}
    for k, spp in enumerate(spps):
        runs = [render_frame(scene, setup, work_dir, spp=spp, seed=CONTENDER_SEED + k,
                             shadows=True) for _ in range(max(1, repeat))]
        f = min(runs, key=lambda fr: fr.seconds)
        dens = []
        for i in range(len(setup.lights)):
            d, _ = report.true_density(f.lights[i], truth.unlit[i], truth.valid[i])
            dens.append(d)
        dens = np.stack(dens)
        row = _row("cycles", f"spp={spp}", f.seconds, truth, dens, f.image, spp=int(spp),
                   model=None, aa=None)
        log(f"cycles {spp} spp: {f.seconds:.3f} s, shadow RMSE {row['shadow_rmse']:.4f}, "
            f"image RMSE {row['image_rmse']:.4f}")
        rows.append(row)
        pictures[row["setting"]] = (dens, f.image)
    return rows, pictures


def _bake_frame_entry(meta: dict) -> dict:
    """The first frame's entry of a bake.json (tolerant of a list or a {frame: entry} dict)."""
    frames = meta.get("frames")
    if isinstance(frames, dict):
        return next(iter(frames.values()))
    if isinstance(frames, list) and frames:
        return frames[0]
    raise CompareError("bake.json lists no frame")


def _light_density_path(entry: dict, light: str):
    dens = entry.get("shadow_density")
    if isinstance(dens, dict):
        if light in dens:
            return dens[light]
        for v in dens.values():
            if isinstance(v, dict) and v.get("light") == light:
                return v.get("path")
    if isinstance(entry.get("lights"), dict) and light in entry["lights"]:
        v = entry["lights"][light]
        return v.get("shadow_density") if isinstance(v, dict) else v
    raise CompareError(f"bake.json has no shadow_density for light {light!r}")


def _composite_path(entry: dict):
    comp = entry.get("composite")
    if isinstance(comp, dict):
        return comp.get("exr")
    return comp


def bake_contenders(scene, setup, work_dir, truth: Truth, models, aas, *, bake_spp: int,
                    model_samples: int | None, log=print, repeat: int = 1):
    """One row per (model, aa): a whole bake with Cycles, timed; with ``repeat`` > 1 the same
    bake runs that many times and the row keeps the fastest (its evaluation time with it)."""
    from . import bake

    rows, pictures = [], {}
    samples = int(model_samples or scene.softshadow.samples)
    frame = scene.frame_current
    scene.cycles.seed = CONTENDER_SEED + 100
    for model in models:
        for k in aas:
            best = None
            for _ in range(max(1, repeat)):
                run_dir = Path(tempfile.mkdtemp(prefix=f"bake-{model}-{k}-", dir=work_dir))
                with blender_output_hidden(setup.quiet):
                    t0 = time.perf_counter()
                    bake.bake_scene(scene, str(run_dir), progress=None, engine="CYCLES",
                                    model=model, samples=samples, resolution=setup.resolution,
                                    frames=(frame, frame), aa=int(k),
                                    render_samples=int(bake_spp))
                    seconds = time.perf_counter() - t0
                if best is None or seconds < best[0]:
                    if best is not None:
                        shutil.rmtree(best[1], ignore_errors=True)
                    best = (seconds, run_dir)
                else:
                    shutil.rmtree(run_dir, ignore_errors=True)
            total, out = best
            meta = json.loads((out / "bake.json").read_text())
            entry = _bake_frame_entry(meta)
            timings = entry.get("timings_s") or meta.get("timings_s") or {}
            dens = []
            for name in setup.lights:
                arr = render.read_exr(out / _light_density_path(entry, name))[::-1, :, 0]
                dens.append(np.clip(np.nan_to_num(arr.astype(np.float64)), 0.0, 1.0))
            dens = np.stack(dens)
            image = render.read_exr(out / _composite_path(entry))[::-1].astype(np.float64)
            row = _row("bake", f"{model} aa={k}", total, truth, dens, image, model=model,
                       aa=int(k), spp=int(bake_spp), samples=samples,
                       bake_seconds=float(timings.get("bake", float("nan"))),
                       timings_s={key: float(v) for key, v in timings.items()
                                  if isinstance(v, (int, float))})
            log(f"bake {model} aa={k}: {total:.3f} s total, {row['bake_seconds']:.3f} s "
                f"evaluation, shadow RMSE {row['shadow_rmse']:.4f}, "
                f"image RMSE {row['image_rmse']:.4f}")
            rows.append(row)
            pictures[row["setting"]] = (dens, image)
            shutil.rmtree(out, ignore_errors=True)
    return rows, pictures


# ------------------------------------------------------------------------------ pictures


def _slug(setting: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in setting).strip("_")


def write_pictures(out_dir: Path, setup: Setup, truth: Truth, rows, pictures) -> dict:
    """side_by_side.png and heatmaps/<row>.png; returns {caption: path relative to out_dir}."""
    level = np.percentile(report.luminance(truth.image), 99)
    exposure = 0.9 / level if level > 0 else 1.0
    cyc = [r for r in rows if r["method"] == "cycles"]
    picks = [cyc[i] for i in sorted({0, len(cyc) // 2, len(cyc) - 1})] if cyc else []
    bakes = [r for r in rows if r["method"] == "bake"]
    best_aa = max((r["aa"] for r in bakes), default=1)
    shown = picks + [r for r in bakes if r["aa"] == best_aa]
    names = [f"TRUTH {truth.spp} SPP"] + [_short(r) for r in shown]
    n = max(len(report.wrap(t, truth.image.shape[1])) for t in names)
    tiles_img = [report.label(report.to_srgb8(truth.image, exposure), names[0], min_lines=n)]
    tiles_img += [report.label(report.to_srgb8(pictures[r["setting"]][1], exposure),
                               _short(r), min_lines=n) for r in shown]
    blocks = [report.label(report.grid(tiles_img, cols=4), "FINAL IMAGE", scale=2)]
    for i, name in enumerate(setup.lights):
        tiles = [report.label(report.density_image(truth.density[i], truth.valid[i]), names[0],
                              min_lines=n)]
        tiles += [report.label(report.density_image(pictures[r["setting"]][0][i], truth.valid[i]),
                               _short(r), min_lines=n) for r in shown]
        blocks.append(report.label(report.grid(tiles, cols=4),
                                   f"SHADOW DENSITY: {name}", scale=2))
    width = max(b.shape[1] for b in blocks)
    sheet = np.concatenate([np.pad(b, ((0, 4), (0, width - b.shape[1]), (0, 0)),
                                   constant_values=255) for b in blocks], axis=0)
    report.write_png(out_dir / "side_by_side.png", sheet)
    images = {"side by side (top: final images; below: shadow density per light, white = lit, "
              "black = umbra, blue-grey = not a receiver)": "side_by_side.png"}
    for r in rows:
        dens = pictures[r["setting"]][0]
        tiles = [report.label(report.heatmap(dens[i] - truth.density[i], truth.valid[i]),
                              f"{name[:18]}") for i, name in enumerate(setup.lights)]
        tiles.append(report.colour_bar(max(120, tiles[0].shape[1])))
        rel = f"heatmaps/{_slug(r['setting'])}.png"
        report.write_png(out_dir / rel, report.label(report.grid(tiles, cols=len(tiles)),
                                                     f"{r['method']} {r['setting']} "
                                                     f"RMSE {r['shadow_rmse']:.4f}"))
        r["heatmap"] = rel
    return images


def _short(row) -> str:
    if row["method"] == "cycles":
        return f"CYCLES {row['spp']} SPP"
    return f"{row['model']} AA{row['aa']}"


# ------------------------------------------------------------------------------ the pipeline


def compare_scene(blend_path, out_dir, *, spp=DEFAULT_SPP, models=DEFAULT_MODELS,
                  reference_spp=DEFAULT_REFERENCE_SPP, resolution=None, aa=DEFAULT_AA,
                  bake_spp=DEFAULT_BAKE_SPP, model_samples=None, scene_name=None,
                  repeat: int = 1, quiet: bool = False, log=print) -> dict:
    """Compare the bake with Cycles on ``blend_path``; write the outputs into ``out_dir``.

    ``spp``: Cycles contender sample counts; ``models``: engine model names; ``aa``: the bake's
    k x k sub-pixel factors; ``reference_spp``: samples of the ground truth (two halves);
    ``resolution``: (W, H) pixels (default: the file's); ``bake_spp``: samples of the bake's own
    Cycles render; ``model_samples``: light samples of the engine's reference model (default:
    the scene's setting); ``repeat``: timed runs per contender, the fastest kept (a shared
    machine only adds time); ``quiet``: hide Blender's own stdout lines while rendering.
    Returns the content of compare.json. Raises CompareError for bad
    input.
    """
    blend_path = Path(blend_path).resolve()
    out_dir = Path(out_dir).resolve()
    _check_options(spp, models, reference_spp, aa, bake_spp, repeat)
    from .cli import CliError, open_blend

    try:
        scene = open_blend(blend_path, scene_name)
    except CliError as exc:
        raise CompareError(str(exc)) from None
    setup = prepare_scene(scene, resolution)
    setup.quiet = bool(quiet)
    log(f"compare {blend_path.name}: {setup.resolution[0]}x{setup.resolution[1]} px, "
        f"{len(setup.lights)} soft-shadowed light(s), "
        f"{len(setup.description['primitives'])} primitives, casters {setup.casters}")
    out_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".compare-work-", dir=out_dir))
    try:
        # warm-up: Cycles loads its kernels and builds the scene once, outside every timing
        render_frame(scene, setup, work, spp=1, seed=1, shadows=True)
        truth = ground_truth(scene, setup, work, reference_spp, log)
        if not truth.valid.any():
            raise CompareError(f"{blend_path}: no receiver pixel is lit by a soft-shadowed light "
                               "in the camera's view")
        log(f"reference noise ({truth.spp} spp, shadow density RMS): "
            f"{truth.noise['rms']:.5f} over receivers, {truth.noise['penumbra_rms']:.5f} in "
            f"penumbrae (max {truth.noise['max']:.4f})")
        rows, pictures = cycles_contenders(scene, setup, work, truth, spp, log, repeat)
        if models and aa:
            brows, bpics = bake_contenders(scene, setup, work, truth, models, aa,
                                           bake_spp=bake_spp, model_samples=model_samples,
                                           log=log, repeat=repeat)
            rows += brows
            pictures.update(bpics)
        images = write_pictures(out_dir, setup, truth, rows, pictures)
        _, how = report.plot_accuracy_vs_time(rows, out_dir / "accuracy_vs_time.png",
                                              noise=truth.noise["penumbra_rms"] or None,
                                              title=f"{blend_path.name}: shadow RMSE vs seconds")
        log(how)
        images["accuracy against time (log-log)"] = "accuracy_vs_time.png"
        meta = {
            "format": "softshadow-compare", "version": 1, "scene": blend_path.name,
            "frame": scene.frame_current, "resolution": list(setup.resolution),
            "reference_spp": truth.spp, "reference_seconds": truth.seconds,
            "reference_noise": truth.noise, "receiver_pixels": int(truth.valid.any(0).sum()),
            "penumbra_pixels": int(report.penumbra_mask(truth.density, truth.valid).sum()),
            "lights": setup.lights, "casters": setup.casters, "hidden": setup.hidden,
            "bake_spp": int(bake_spp), "repeat": int(repeat), "blender": bpy.app.version_string,
            "cpus": os.cpu_count(), "machine": platform.machine(),
            "python": sys.version.split()[0],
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


def _check_options(spp, models, reference_spp, aa, bake_spp, repeat=1):
    for name, values, low in (("--spp", spp, 1), ("--aa", aa, 1)):
        bad = [v for v in values if int(v) < low]
        if bad:
            raise CompareError(f"{name}: values must be at least {low}, got {bad}")
    if int(reference_spp) < 2:
        raise CompareError(f"--reference-spp must be at least 2, got {reference_spp}")
    if int(repeat) < 1:
        raise CompareError(f"--repeat must be at least 1, got {repeat}")
    if int(bake_spp) < 1:
        raise CompareError(f"--bake-spp must be at least 1, got {bake_spp}")
    try:
        from ..softshadow_addon.models import MODELS
    except ImportError:
        MODELS = {m: None for m in DEFAULT_MODELS}
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise CompareError(f"--models: unknown model(s) {unknown}; known: {sorted(MODELS)}")


# ------------------------------------------------------------------------------ command line


def _int_list(text: str) -> tuple[int, ...]:
    import argparse

    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected whole numbers separated by commas, got "
                                         f"{text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected numbers >= 1, got {text!r}")
    return values


def _name_list(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(",") if v.strip())


def _add_compare_arguments(parser):
    from .cli import resolution_arg

    parser.add_argument("file", metavar="FILE.blend", help="the .blend file to compare on")
    parser.add_argument("-o", "--output", metavar="DIR", required=True,
                        help="output folder: compare.json, report.md and the pictures")
    parser.add_argument("--spp", type=_int_list, default=DEFAULT_SPP, metavar="N,N,...",
                        help="Cycles sample counts to time (default 1,4,16,64,256)")
    parser.add_argument("--models", type=_name_list, default=DEFAULT_MODELS, metavar="M,M,...",
                        help="engine models to bake (default: all five)")
    parser.add_argument("--reference-spp", type=int, default=DEFAULT_REFERENCE_SPP, metavar="N",
                        help=f"samples of the ground truth (default {DEFAULT_REFERENCE_SPP})")
    parser.add_argument("--resolution", type=resolution_arg, metavar="WxH",
                        help="pixels (default: the file's)")
    parser.add_argument("--aa", type=_int_list, default=DEFAULT_AA, metavar="K,K",
                        help="the bake's k x k sub-pixel factors (default 1,2)")
    parser.add_argument("--bake-spp", type=int, default=DEFAULT_BAKE_SPP, metavar="N",
                        help=f"samples of the bake's own Cycles render (default "
                             f"{DEFAULT_BAKE_SPP})")
    parser.add_argument("--model-samples", type=int, metavar="N",
                        help="light samples of the reference model (default: the scene's)")
    parser.add_argument("--repeat", type=int, default=1, metavar="N",
                        help="timed runs per contender; the fastest is kept (default 1)")
    parser.add_argument("--scene", metavar="NAME", help="scene (default: the file's active)")
    parser.add_argument("--verbose", action="store_true",
                        help="show Blender's own output while rendering")


def _run_compare(args) -> int:
    from .cli import CliError, check_blend_path, check_output_dir

    path = check_blend_path(args.file)
    out = check_output_dir(args.output)
    try:
        compare_scene(path, out, spp=args.spp, models=args.models,
                      reference_spp=args.reference_spp, resolution=args.resolution, aa=args.aa,
                      bake_spp=args.bake_spp, model_samples=args.model_samples,
                      scene_name=args.scene, repeat=args.repeat, quiet=not args.verbose,
                      log=_log)
    except CompareError as exc:
        raise CliError(str(exc), prog="softshadow compare") from None
    return 0


#: The demo: the default sample at 320x240 against a 1024-spp truth: 122 s on 2 cores (measured).
DEMO = {"resolution": (320, 240), "spp": (1, 4, 16, 64, 256), "reference_spp": 1024,
        "models": DEFAULT_MODELS, "aa": (1, 2), "bake_spp": 16}


def _add_demo_arguments(parser):
    parser.add_argument("-o", "--output", metavar="DIR", default="out/demo",
                        help="output folder (default out/demo)")
    parser.add_argument("--file", metavar="FILE.blend", default=str(DEMO_SAMPLE),
                        help="the sample to use (default sample_blends/spheres.blend)")
    parser.add_argument("--verbose", action="store_true",
                        help="show Blender's own output while rendering")


def _run_demo(args) -> int:
    from .cli import CliError, check_blend_path, check_output_dir

    path = check_blend_path(args.file)
    out = check_output_dir(args.output)
    t0 = time.perf_counter()
    try:
        compare_scene(path, out, log=_log, quiet=not args.verbose, **DEMO)
    except CompareError as exc:
        raise CliError(str(exc), prog="softshadow demo") from None
    _log(f"demo done in {time.perf_counter() - t0:.0f} s. Pictures: {out / 'side_by_side.png'} "
         f"(truth, Cycles, each model), {out / 'accuracy_vs_time.png'}, heatmaps in "
         f"{out / 'heatmaps'}; the table: {out / 'report.md'}")
    return 0


def _log(text: str) -> None:
    print(f"softshadow: {text}", flush=True)


CLI_COMMANDS = {
    "compare": ("compare the bake with Cycles' own soft shadows: errors, pictures, time",
                _add_compare_arguments, _run_compare),
    "demo": ("bake and compare the default sample at 320x240 (about 2 minutes on 2 cores)",
             _add_demo_arguments, _run_demo),
}
