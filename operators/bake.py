"""The bake: export -> render passes -> engine densities -> per-light EXRs -> composite -> JSON.

``bake_scene(scene, out_dir, ...)`` runs it synchronously (batch, scripts, tests);
``bake_steps(...)`` is the same bake as a generator of progress steps, which the modal operator
``SOFTSHADOW_OT_bake`` drives from a timer (closing the generator cancels cleanly).

Per frame F (``####`` = F, 4 digits) the output folder DIR gets

- ``composite_####.exr`` (32-bit RGBA, scene linear) and ``composite_####.png`` (view transform):
  each soft-shadowed light's direct contribution x (1 - strength x f_sd) + everything else;
- ``shadow_density_<light>_####.exr``: R = G = B = f_sd of that light (0 lit, 1 umbra), A = 1;
- ``position_####.exr``: RGB = the world positions the densities were evaluated at (the Position
  pass, or positions rebuilt from Depth for EEVEE; at k x resolution with anti-aliasing k > 1),
  A = 1 where a pixel shows geometry (evaluated) and 0 for background (f_sd = 0 there);
- ``combined_####.exr`` (the render) and ``light_<light>_####.exr`` (that light's contribution);
- ``bake.json``: see ``MANIFEST_FORMAT`` and docs/bake.md.

Files are written to ``DIR/.softshadow-tmp-<pid>/`` and renamed into place when a frame is
complete, so a killed bake never leaves a half-written file under a final name. Every scene setting
the bake changes is restored afterwards (``scene_state``), after success, error or cancel.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import time
from contextlib import contextmanager
from pathlib import Path

import bpy
import numpy as np

from . import compat, compositor, filecheck, render

MANIFEST_FORMAT = "softshadow-bake"
MANIFEST_VERSION = 1
ENGINES = ("CYCLES", "EEVEE")
MAX_AA = 8
MAX_POINTS = 64_000_000  # evaluated positions per frame (pixels x aa^2): ~5 GB of float64 work
LIGHTGROUP_PREFIX = "softshadow_"
TMP_PREFIX = ".softshadow-tmp-"


class BakeInputError(ValueError):
    """Bad input (scene, option or output folder); the message names it. Nothing was changed."""


class BakeCancelled(Exception):
    """The bake was cancelled; finished frames are kept and listed in bake.json."""


# ----------------------------------------------------------------------------------- state

def _object_flags(scene):
    out = {}
    for obj in scene.objects:
        flags = {"hide_render": obj.hide_render, "visible_shadow": obj.visible_shadow}
        if hasattr(obj, "lightgroup"):
            flags["lightgroup"] = obj.lightgroup
        out[obj.name] = flags
    return out


def _compositor_signature(scene):
    if compat.VERSION >= (5, 0):
        tree = scene.compositing_node_group
        head = {"group": tree.name if tree is not None else None}
    else:
        tree = scene.node_tree
        head = {"use_nodes": scene.use_nodes}
    if tree is None or len(tree.nodes) == 0:  # 4.x: an empty tree left by use_nodes = no tree
        return head
    head["nodes"] = sorted((n.name, n.bl_idname, n.mute) for n in tree.nodes)
    head["links"] = sorted((lk.from_node.name, lk.from_socket.identifier, lk.to_node.name,
                            lk.to_socket.identifier) for lk in tree.links)
    return head


RENDER_KEYS = ("engine", "resolution_x", "resolution_y", "resolution_percentage",
               "use_compositing", "use_sequencer", "use_border", "use_crop_to_border",
               "filepath")
CYCLES_KEYS = ("samples", "use_denoising", "use_adaptive_sampling")


def state_signature(scene) -> dict:
    """Every setting the bake may change, as plain values (compare before and after a bake):
    render engine, resolution, compositing flags, Cycles/EEVEE samples, frame, world, passes and
    light groups of every view layer, the objects' hide_render / visible_shadow / lightgroup,
    and the compositor's nodes, mute flags and links."""
    r = scene.render
    return {
        "render": {k: getattr(r, k) for k in RENDER_KEYS},
        "cycles": {k: getattr(scene.cycles, k) for k in CYCLES_KEYS},
        "eevee_samples": getattr(scene.eevee, compat.eevee_samples_attr()),
        "frame": (scene.frame_current, scene.frame_subframe),
        "world": scene.world.name if scene.world else None,
        "view_layers": {vl.name: {"position": vl.use_pass_position, "z": vl.use_pass_z,
                                  "use": vl.use,
                                  "lightgroups": [lg.name for lg in vl.lightgroups]}
                        for vl in scene.view_layers},
        "objects": _object_flags(scene),
        "compositor": _compositor_signature(scene),
    }


@contextmanager
def scene_state(scene):
    """Snapshot what the bake may change; restore it at exit (success, error or cancel)."""
    r = scene.render
    render_vals = {k: getattr(r, k) for k in RENDER_KEYS}
    cycles_vals = {k: getattr(scene.cycles, k) for k in CYCLES_KEYS}
    eevee_samples = getattr(scene.eevee, compat.eevee_samples_attr())
    frame = (scene.frame_current, scene.frame_subframe)
    world = scene.world
    layers = {vl.name: (vl.use_pass_position, vl.use_pass_z, vl.use,
                        [lg.name for lg in vl.lightgroups]) for vl in scene.view_layers}
    flags = _object_flags(scene)
    try:
        yield
    finally:
        for name, (pos, z, use, groups) in layers.items():
            vl = scene.view_layers.get(name)
            if vl is None:
                continue
            vl.use_pass_position, vl.use_pass_z, vl.use = pos, z, use
            for lg in [lg.name for lg in vl.lightgroups if lg.name not in groups]:
                compat.remove_lightgroup(scene, vl, lg)
        for name, values in flags.items():
            obj = scene.objects.get(name)
            if obj is None:
                continue
            for key, value in values.items():
                if getattr(obj, key) != value:
                    setattr(obj, key, value)
        scene.world = world
        setattr(scene.eevee, compat.eevee_samples_attr(), eevee_samples)
        for k, v in cycles_vals.items():
            setattr(scene.cycles, k, v)
        for k, v in render_vals.items():
            if getattr(r, k) != v:
                setattr(r, k, v)
        if (scene.frame_current, scene.frame_subframe) != frame:
            scene.frame_set(frame[0], subframe=frame[1])


# ------------------------------------------------------------------------------- options

def safe_name(name: str) -> str:
    """A file-name-safe form of a Blender name: letters, digits, ``_ - .`` kept, others ``_``."""
    out = re.sub(r"[^A-Za-z0-9_.-]", "_", name).strip(".")
    return out or "light"


def _unique_names(names):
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


def resolve_options(scene, *, engine=None, model=None, samples=None, resolution=None,
                    frames=None, aa=None, render_samples=None) -> dict:
    """The bake's options, defaults from ``scene.softshadow`` and the render settings; raises
    BakeInputError naming the field for bad values."""
    settings = getattr(scene, "softshadow", None)
    engine = engine or (settings.engine if settings else "CYCLES")
    if str(engine).upper() not in ENGINES:
        raise BakeInputError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")
    model = model or (settings.model if settings else "physical")
    try:
        from ..softshadow_addon.evaluate import resolve_model

        resolve_model(model)
    except ValueError as exc:
        raise BakeInputError(str(exc)) from None
    samples = _int_option(samples if samples is not None else settings.samples, "samples", 1)
    render_samples = _int_option(render_samples if render_samples is not None
                                 else settings.render_samples, "render_samples", 1)
    aa = _int_option(aa if aa is not None else settings.aa, "aa", 1, MAX_AA)
    if resolution is None:
        pct = scene.render.resolution_percentage
        resolution = (scene.render.resolution_x * pct // 100,
                      scene.render.resolution_y * pct // 100)
    try:
        w, h = (int(v) for v in resolution)
    except (TypeError, ValueError):
        raise BakeInputError(f"resolution: must be (width, height), got {resolution!r}") from None
    if w < 1 or h < 1 or w > 65536 or h > 65536:
        raise BakeInputError(f"resolution: width and height must be 1..65536, got {w}x{h}")
    if w * h * aa * aa > MAX_POINTS:
        raise BakeInputError(
            f"resolution {w}x{h} with aa {aa}: {w * h * aa * aa} positions per frame is over "
            f"the limit of {MAX_POINTS}; lower the resolution or the anti-aliasing")
    if frames is None:
        frames = (scene.frame_current, scene.frame_current)
    try:
        first, last = (int(v) for v in frames)
    except (TypeError, ValueError):
        raise BakeInputError(f"frames: must be (first, last), got {frames!r}") from None
    if first > last:
        raise BakeInputError(f"frames: first frame {first} is after last frame {last}")
    return {"engine": str(engine).upper(), "model": model, "samples": samples,
            "render_samples": render_samples, "resolution": [w, h], "aa": aa,
            "frames": [first, last]}


def check_output_dir(out_dir) -> Path:
    """The output folder as an absolute Path, made if missing; BakeInputError when it cannot be
    written (or has a '#', which File Output nodes read as a frame number)."""
    path = Path(bpy.path.abspath(str(out_dir))).resolve()
    if "#" in str(path):
        raise BakeInputError(f"output folder {path}: must not contain '#'")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f"{TMP_PREFIX}probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise BakeInputError(f"output folder {path}: cannot be written ({exc.strerror or exc})") \
            from None
    return path


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists but belongs to someone else
        return True
    return True


def remove_stale_work(out_dir: Path) -> list[str]:
    """Remove ``.softshadow-tmp-<pid>`` work folders (and ``.softshadow-tmp-bake.json.<pid>``
    files) of bakes whose process is gone (killed); returns their names. Work of a running bake
    is left alone."""
    removed = []
    for entry in out_dir.iterdir():
        m = re.fullmatch(re.escape(TMP_PREFIX) + r"(?:bake\.json\.)?(\d+)", entry.name)
        if m and (int(m.group(1)) == os.getpid() or not _pid_alive(int(m.group(1)))):
            if entry.is_dir():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)
            removed.append(entry.name)
    return removed


def check_scene(scene) -> None:
    """BakeInputError for a scene that cannot be baked (no camera)."""
    if scene.camera is None:
        raise BakeInputError(f"Scene '{scene.name}': has no camera")


# ------------------------------------------------------------------------------ manifest

def _write_json_atomic(path: Path, data: dict) -> None:
    tmp = path.with_name(f"{TMP_PREFIX}{path.name}.{os.getpid()}")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2, allow_nan=False)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:  # a full disk: no half-written temporary left behind
        tmp.unlink(missing_ok=True)
        raise


def read_manifest(out_dir) -> dict | None:
    """DIR/bake.json as a dict, or None when missing or unreadable."""
    try:
        with open(Path(out_dir) / "bake.json", encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("format") == MANIFEST_FORMAT else None


def _frame_files(entry: dict):
    yield entry["composite"]["exr"]
    yield entry["composite"]["png"]
    yield entry["position"]
    for light in entry["lights"].values():
        yield light["shadow_density"]


def _done_frames(manifest, options, out_dir) -> dict:
    """Frames of an earlier bake.json that are done, made with the same settings, and whose files
    all exist and are complete (filecheck; what --resume keeps)."""
    if not manifest:
        return {}
    if manifest.get("settings", {}) != {k: v for k, v in options.items() if k != "frames"}:
        return {}
    out = {}
    frames = manifest.get("frames")
    for entry in frames if isinstance(frames, list) else []:
        if not isinstance(entry, dict) or entry.get("status") != "done":
            continue
        try:
            if all(filecheck.is_complete(out_dir / p) for p in _frame_files(entry)):
                out[int(entry["frame"])] = entry
        except (KeyError, TypeError, ValueError):  # a damaged entry is baked again
            continue
    return out


def _totals(frames) -> tuple[dict, dict]:
    timings = {"render": 0.0, "bake": 0.0, "composite": 0.0}
    stats = {"pixels": 0, "evaluations": 0, "primitives": 0, "lights": 0, "skipped": []}
    for entry in frames:
        if entry.get("status") != "done":
            continue
        for k in timings:
            timings[k] += entry["timings_s"][k]
        s = entry["stats"]
        stats["pixels"] += s["pixels"]
        stats["evaluations"] += s["evaluations"]
        stats["primitives"] = max(stats["primitives"], s["primitives"])
        stats["lights"] = max(stats["lights"], s["lights"])
        stats["skipped"].extend({"frame": entry["frame"], **sk} for sk in s["skipped"])
    return {k: round(v, 4) for k, v in timings.items()}, stats


def _manifest(scene, options, frames) -> dict:
    frames = sorted(frames, key=lambda e: e["frame"])
    timings, stats = _totals(frames)
    return {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "blender": bpy.app.version_string,
        "blend_file": bpy.path.basename(bpy.data.filepath),
        "scene": scene.name,
        "settings": {k: v for k, v in options.items() if k != "frames"},
        "frame_range": options["frames"],
        "frames": frames,
        "timings_s": timings,
        "stats": stats,
    }


# ------------------------------------------------------------------------------ one frame

def _evaluate(desc, points, model, samples):
    """(L, N) densities and the engine's report for world points (N, 3)."""
    from .. import softshadow_addon as engine

    result = engine.evaluate_detailed(engine.parse_scene(desc), points, model=model,
                                      samples=samples)
    return np.asarray(result.densities), dict(result.stats)


def _light_objects(scene, desc):
    objs = []
    for entry in desc["lights"]:
        obj = scene.objects.get(entry.get("object", entry.get("name", "")))
        if obj is None:
            raise BakeInputError(f"light '{entry.get('object')}': not found in the scene")
        objs.append(obj)
    return objs


def _set_samples(scene, options, samples):
    if options["engine"] == "CYCLES":
        scene.cycles.samples = samples
    else:
        setattr(scene.eevee, compat.eevee_samples_attr(), samples)


def _view_layer(scene):
    vl = bpy.context.view_layer
    if vl is not None and scene.view_layers.get(vl.name) == vl:
        return vl
    return scene.view_layers[0]


def _positions(scene, options, files):
    """World positions (H, W, 3) float64 (0 outside the mask), the foreground mask, and how
    many pixels showed geometry but had a NaN/inf position (masked out, f_sd = 0 there).

    Cycles: its Position pass (float32, pixel centres). EEVEE: its Position pass is float16, so
    positions are rebuilt from its float32 Depth and the camera, at the sub-pixel offset where
    EEVEE sampled (``render.sample_offset``, fitted to the float16 pass)."""
    depth = render.read_exr(files["depth"])[..., 0]
    pos = render.read_exr(files["position"])[..., :3].astype(np.float64)
    if options["engine"] == "EEVEE":
        mask = render.foreground_mask(depth, scene.camera)
        offset = render.sample_offset(scene, scene.camera, pos, mask)
        pos = render.positions_from_depth(scene, scene.camera, depth, offset)
    mask = render.foreground_mask(depth, scene.camera, pos)
    non_finite = int((render.foreground_mask(depth, scene.camera) & ~mask).sum())
    pos = np.where(mask[..., None], pos, 0.0)
    return pos, mask, non_finite


def _render_step(scene, options, desc, lights, work, view_layer):
    """Render the passes of one frame; returns (main files, per-light contribution files,
    position files, k of the position render)."""
    w, h = options["resolution"]
    aa = options["aa"]
    eevee = options["engine"] == "EEVEE"
    r = scene.render
    r.engine = compat.render_engine_id(options["engine"])
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.use_border = False
    view_layer.use = True
    render.enable_passes(view_layer, position=True, depth=True)
    for obj in _casters_to_hide(scene):
        obj.visible_shadow = False
    _set_samples(scene, options, options["render_samples"])
    slots = [render.DEPTH, render.IMAGE, render.POSITION]
    if not eevee:
        for i, obj in enumerate(lights):
            name = f"{LIGHTGROUP_PREFIX}{i}"
            if view_layer.lightgroups.get(name) is None:
                view_layer.lightgroups.add(name=name)
            obj.lightgroup = name
            slots.append(render.light_pass(f"light{i}", name))
    main = render.render_passes(scene, work / "main", slots, view_layer=view_layer)
    contrib = {i: main[f"light{i}"] for i in range(len(lights))} if not eevee else {}
    if eevee:  # no light groups in EEVEE: one render of each light alone, no world
        all_lights = [o for o in scene.objects if o.type == "LIGHT" and not o.hide_render]
        world = scene.world
        scene.world = None
        for i, obj in enumerate(lights):
            for other in all_lights:
                other.hide_render = other is not obj
            files = render.render_passes(scene, work / f"light{i}", [render.IMAGE],
                                         view_layer=view_layer)
            contrib[i] = files["image"]
        if _has_emission(scene):  # emission is in every light-alone render: take it out once
            for other in all_lights:
                other.hide_render = True
            files = render.render_passes(scene, work / "emission", [render.IMAGE],
                                         view_layer=view_layer)
            contrib = _minus_emission(scene, work / "net", contrib, render.read_exr(files["image"]))
        for other in all_lights:
            other.hide_render = False
        scene.world = world
    pos_files, k = main, 1
    if aa > 1 or (eevee and options["render_samples"] > 1):
        # positions only, at k x resolution, one sample: Cycles' Position and Depth come from
        # sample 0 anyway; EEVEE's from its (jittered) TAA sample, centred with one sample
        r.resolution_x, r.resolution_y = w * aa, h * aa
        _set_samples(scene, options, 1)
        render.enable_passes(view_layer, position=True, depth=True)
        pos_files = render.render_passes(scene, work / "positions",
                                         [render.DEPTH, render.POSITION], view_layer=view_layer)
        r.resolution_x, r.resolution_y = w, h
        _set_samples(scene, options, options["render_samples"])
        k = aa
    return main, contrib, pos_files, k


#: node types that emit, with their (strength, colour) input names; a linked input counts as
#: emitting (its value is unknown here)
EMITTERS = {"EMISSION": ("Strength", "Color"),
            "BSDF_PRINCIPLED": ("Emission Strength", "Emission Color")}


def _emits(node) -> bool:
    strength, colour = (node.inputs.get(name) for name in EMITTERS[node.type])
    if strength is None or colour is None:
        return False
    if strength.is_linked or colour.is_linked:
        return True
    return strength.default_value > 0 and max(colour.default_value[:3]) > 0


def _has_emission(scene) -> bool:
    """Does a rendered object's material emit light? (EEVEE bakes then render the emission
    alone once and subtract it from each light's render, so baked shadows leave it alone.)"""
    for obj in scene.objects:
        if obj.hide_render or not hasattr(obj, "material_slots"):
            continue
        for slot in obj.material_slots:
            mat = slot.material
            # (use_nodes is not read: 5.0 deprecates it; a tree that is off only costs a render)
            if mat is None or mat.node_tree is None:
                continue
            if any(n.type in EMITTERS and _emits(n) for n in mat.node_tree.nodes):
                return True
    return False


def _minus_emission(scene, work, contrib, emission):
    """Each light-alone render (EXR paths by light index) minus the emission-only render, as new
    EXRs in ``work``: what each light itself contributes. Alpha is kept."""
    arrays = {}
    for i, path in contrib.items():
        arr = render.read_exr(path).astype(np.float32)
        arr[..., :3] = np.maximum(arr[..., :3] - emission[..., :3], 0.0)
        arrays[f"net{i}"] = arr
    written = render.write_exrs(scene, work, arrays)
    return {i: written[f"net{i}"] for i in contrib}


def _casters_to_hide(scene):
    from . import export

    return export.shadow_casters_to_hide(scene)


def _export(scene):
    from . import export

    try:
        return export.scene_description(scene)
    except export.ExportError as exc:
        raise BakeInputError(str(exc)) from None


def _bake_frame(scene, options, frame, out_dir, work, light_files, view_layer):
    """Generator: bake one frame into ``work``, then rename its files into ``out_dir``.
    Yields step names; returns the frame's bake.json entry."""
    scene.frame_set(frame)
    desc = _export(scene)
    lights = _light_objects(scene, desc)
    names = [obj.name for obj in lights]
    tag = f"{frame:04d}"
    t0 = time.perf_counter()
    main, contrib, pos_files, k = _render_step(scene, options, desc, lights, work, view_layer)
    t_render = time.perf_counter() - t0
    yield "evaluate"

    t0 = time.perf_counter()
    pos, mask, non_finite = _positions(scene, options, pos_files)
    points = pos[mask]
    dens_pts, report = _evaluate(desc, points, options["model"], options["samples"])
    w, h = options["resolution"]
    densities = []
    for i in range(len(lights)):
        full = np.zeros(mask.shape, dtype=np.float64)
        full[mask] = dens_pts[i] if len(points) else 0.0
        densities.append(np.clip(render.box_filter(full, k), 0.0, 1.0).astype(np.float32))
    pos_rgba = np.concatenate([pos, mask[..., None].astype(np.float64)], axis=-1)
    arrays = {"position": pos_rgba}
    for i, dens in enumerate(densities):
        arrays[f"density{i}"] = dens
    written = render.write_exrs(scene, work / "out", arrays)
    t_bake = time.perf_counter() - t0
    yield "composite"

    t0 = time.perf_counter()
    combined = render.read_exr(main["image"])
    comp_lights = [{"name": names[i], "contribution": render.read_exr(contrib[i]),
                    "density": densities[i],
                    "strength": round(float(getattr(getattr(lights[i].data, "softshadow", None),
                                                    "strength", 1.0)), 6)}
                   for i in range(len(lights))]
    exr, png = compositor.composite(scene, work / "comp", combined, comp_lights)
    t_comp = time.perf_counter() - t0

    # all files of the frame exist: rename them into place
    final = {"composite_exr": (exr, f"composite_{tag}.exr"),
             "composite_png": (png, f"composite_{tag}.png"),
             "position": (written["position"], f"position_{tag}.exr"),
             "combined": (main["image"], f"combined_{tag}.exr")}
    for i, safe in enumerate(light_files(names)):
        final[f"density{i}"] = (written[f"density{i}"], f"shadow_density_{safe}_{tag}.exr")
        final[f"light{i}"] = (contrib[i], f"light_{safe}_{tag}.exr")
    for src, _dst in final.values():  # a full disk truncates files silently: none gets a name
        filecheck.check_complete(src)
    for src, dst in final.values():
        os.replace(src, out_dir / dst)
    shutil.rmtree(work, ignore_errors=True)

    skipped = [{"light": pl.get("light"), "reason": pl["skipped"]}
               for pl in report.get("per_light", []) if pl.get("skipped")]
    non_finite += int(report.get("non_finite_points", 0))
    if non_finite:
        skipped.append({"reason": "non-finite positions", "count": non_finite})
    stats = {"pixels": int(w * h), "positions": int(mask.size), "evaluated": int(mask.sum()),
             "evaluations": int(report.get("evaluations", mask.sum() * len(desc["primitives"])
                                           * len(lights))),
             "primitives": len(desc["primitives"]), "lights": len(lights), "skipped": skipped}
    yield "done"
    return {
        "frame": frame,
        "status": "done",
        "composite": {"exr": final["composite_exr"][1], "png": final["composite_png"][1]},
        "position": final["position"][1],
        "combined": final["combined"][1],
        "lights": {names[i]: {"shadow_density": final[f"density{i}"][1],
                              "contribution": final[f"light{i}"][1],
                              "strength": comp_lights[i]["strength"]}
                   for i in range(len(lights))},
        "timings_s": {"render": round(t_render, 4), "bake": round(t_bake, 4),
                      "composite": round(t_comp, 4)},
        "stats": stats,
    }


# ------------------------------------------------------------------------------ the bake

STEPS_PER_FRAME = 4  # render, evaluate, composite, done


def bake_steps(scene, out_dir, *, engine=None, model=None, samples=None, resolution=None,
               frames=None, aa=None, resume=False, render_samples=None):
    """The bake as a generator: yields (fraction in [0, 1], message) after each step and returns
    the bake.json dict. Closing it (``.close()``) cancels: state is restored, finished frames
    stay in bake.json. Arguments as in ``bake_scene``."""
    check_scene(scene)
    options = resolve_options(scene, engine=engine, model=model, samples=samples,
                              resolution=resolution, frames=frames, aa=aa,
                              render_samples=render_samples)
    _export(scene)  # bad primitive or light data: refuse before making or writing anything
    out_dir = check_output_dir(out_dir)
    first, last = options["frames"]
    todo = list(range(first, last + 1))
    kept = _done_frames(read_manifest(out_dir), options, out_dir) if resume else {}
    entries = dict(kept)  # done frames outside this range stay listed too (same settings)
    total = len(todo) * STEPS_PER_FRAME
    manifest_path = out_dir / "bake.json"
    work_root = out_dir / f"{TMP_PREFIX}{os.getpid()}"
    remove_stale_work(out_dir)
    yield 0.0, f"bake {len(todo)} frame(s) of '{scene.name}' with {options['engine']} into " \
               f"{out_dir}"
    names_cache = {}

    def light_files(names):
        key = tuple(names)
        if key not in names_cache:
            names_cache[key] = _unique_names(names)
        return names_cache[key]

    try:
        with scene_state(scene):
            view_layer = _view_layer(scene)
            for n, frame in enumerate(todo):
                base = n * STEPS_PER_FRAME
                if frame in entries:
                    yield (base + STEPS_PER_FRAME) / total, f"frame {frame}: done before, skipped"
                    continue
                yield base / total, f"frame {frame}: render"
                steps = _bake_frame(scene, options, frame, out_dir, work_root / f"{frame:04d}",
                                    light_files, view_layer)
                try:
                    i = 1
                    while True:
                        step = next(steps)
                        yield (base + i) / total, f"frame {frame}: {step}"
                        i += 1
                except StopIteration as stop:
                    entries[frame] = stop.value
                except BaseException as exc:
                    steps.close()
                    if isinstance(exc, Exception):  # not a cancel (GeneratorExit, Ctrl-C)
                        entries[frame] = {"frame": frame, "status": "failed",
                                          "error": f"{type(exc).__name__}: {exc}"}
                    try:  # keep the finished frames listed; never mask the error itself
                        _write_json_atomic(manifest_path, _manifest(scene, options,
                                                                    entries.values()))
                    except OSError:
                        pass
                    raise
                _write_json_atomic(manifest_path, _manifest(scene, options, entries.values()))
    finally:
        shutil.rmtree(work_root, ignore_errors=True)
    manifest = _manifest(scene, options, entries.values())
    _write_json_atomic(manifest_path, manifest)
    return manifest


def bake_scene(scene, out_dir, *, engine=None, model=None, samples=None, resolution=None,
               frames=None, aa=None, progress=None, resume=False, render_samples=None,
               cancel=None) -> dict:
    """Bake soft shadows of ``scene`` into the folder ``out_dir``; returns the bake.json dict.

    - ``engine``: 'CYCLES' or 'EEVEE' (default ``scene.softshadow.engine``);
    - ``model``: an engine model name (default ``scene.softshadow.model``);
    - ``samples``: the engine's light samples (sampling models), default scene.softshadow.samples;
    - ``resolution``: (width, height) in pixels (default: the scene's, after its percentage);
    - ``frames``: (first, last), inclusive (default: the current frame only);
    - ``aa``: k for k x k sub-pixel evaluation, 1..8 (default ``scene.softshadow.aa``);
    - ``progress``: called as ``progress(fraction, text)``, fraction in [0, 1], per step;
    - ``resume``: keep frames an earlier bake.json in ``out_dir`` lists as done (same settings,
      files present) and bake only the others;
    - ``render_samples``: render samples (default ``scene.softshadow.render_samples``);
    - ``cancel``: called before each step; True cancels (raises BakeCancelled).

    Raises BakeInputError (nothing changed, nothing written) for bad input, BakeCancelled when
    cancelled (``cancel`` or Ctrl-C); any other error in a frame marks it failed in bake.json
    (finished frames kept) and propagates. Scene settings are restored in every case.
    """
    steps = bake_steps(scene, out_dir, engine=engine, model=model, samples=samples,
                       resolution=resolution, frames=frames, aa=aa, resume=resume,
                       render_samples=render_samples)
    try:
        while True:
            if cancel is not None and cancel():
                steps.close()
                raise BakeCancelled("cancelled; finished frames are listed in bake.json")
            fraction, text = next(steps)
            if progress is not None:
                progress(fraction, text)
    except StopIteration as stop:
        if progress is not None:
            progress(1.0, "bake finished")
        return stop.value
    except KeyboardInterrupt:  # Ctrl-C in a batch bake: state restored, finished frames kept
        raise BakeCancelled("interrupted; finished frames are listed in bake.json") from None
    finally:  # restore the scene now, not when the generator is collected (progress raised)
        steps.close()


# ------------------------------------------------------------------------ modal operator

class SOFTSHADOW_OT_bake(bpy.types.Operator):
    """Bake primitive soft shadows: render passes, evaluate the shadow densities, composite"""

    bl_idname = "softshadow.bake"
    bl_label = "Bake Soft Shadows"
    bl_options = {"REGISTER"}

    _timer = None
    _steps = None

    def _out_dir(self, context):
        return bpy.path.abspath(context.scene.softshadow.output_dir or "//softshadow/")

    def execute(self, context):
        """Synchronous bake (background mode and scripts): one progress line per step."""
        try:
            manifest = bake_scene(context.scene, self._out_dir(context),
                                  progress=lambda f, t: print(f"softshadow: [{100 * f:3.0f}%] {t}",
                                                              flush=True))
        except BakeInputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._load_results(context, manifest)
        return {"FINISHED"}

    def invoke(self, context, event):
        if bpy.app.background or context.window_manager is None or context.window is None:
            return self.execute(context)
        try:
            self._steps = bake_steps(context.scene, self._out_dir(context))
            next(self._steps)  # validates the input before anything changes
        except BakeInputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.progress_begin(0.0, 1.0)
        wm.modal_handler_add(self)
        context.workspace.status_text_set("Soft Shadows: baking (Esc cancels)")
        return {"RUNNING_MODAL"}

    def _finish(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            self._steps.close()
            self._finish(context)
            self.report({"WARNING"}, "Soft Shadows bake cancelled; finished frames kept")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"RUNNING_MODAL"}
        try:
            fraction, text = next(self._steps)
        except StopIteration as stop:
            self._finish(context)
            self._load_results(context, stop.value)
            self.report({"INFO"}, "Soft Shadows bake finished")
            return {"FINISHED"}
        except Exception as exc:  # the frame is marked failed in bake.json; state restored
            self._finish(context)
            self.report({"ERROR"}, f"Soft Shadows bake failed: {exc}")
            return {"CANCELLED"}
        context.window_manager.progress_update(fraction)
        context.workspace.status_text_set(f"Soft Shadows: {100 * fraction:.0f}% {text} "
                                          "(Esc cancels)")
        return {"RUNNING_MODAL"}

    def _load_results(self, context, manifest):
        """Load the last frame's composite and densities as images; show the composite in an
        Image Editor when the screen has one."""
        done = [e for e in manifest["frames"] if e["status"] == "done"]
        if not done:
            return
        out_dir = Path(self._out_dir(context))
        entry = done[-1]
        composite = bpy.data.images.load(str(out_dir / entry["composite"]["exr"]),
                                         check_existing=True)
        composite.reload()
        for light in entry["lights"].values():
            img = bpy.data.images.load(str(out_dir / light["shadow_density"]),
                                       check_existing=True)
            img.colorspace_settings.is_data = True
            img.reload()
        screen = context.screen
        for area in (screen.areas if screen else ()):
            if area.type == "IMAGE_EDITOR":
                area.spaces.active.image = composite
                break


classes = (SOFTSHADOW_OT_bake,)
