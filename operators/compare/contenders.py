"""The contenders measured against the truth: Cycles at each sample count, the bake per model
and anti-aliasing factor. Each is a small frozen object; what they are all measured on travels
together as one :class:`Bench`.

- :class:`CyclesContender`: one Cycles render with the casters' shadows (its own seed); seconds
  of the render call; density ``1 - L_i / L_i(reference, no shadows)``; final-image error
  against the reference image.
- :class:`BakeContender`: ``bake.bake_scene`` with Cycles (its own shadowless render at
  ``render_samples``); seconds of the whole bake (wall clock) and of the density evaluation
  alone (``bake.json`` ``timings_s.bake``); its shadow-density EXRs and composite against the
  truth. ``bake_contenders`` sweeps the render samples: each (model, aa[, point lights]) is a
  curve of rows, one per render sample count. ``point_lights``: the bake's shadowless render
  takes its soft-shadowed lights as points (``bake_scene(point_lights=True)``); the truth is
  unchanged.

With a world that lights the scene (``Setup.world``), each density stack has one more row, the
world's (``world.py``): a Cycles contender renders world-only at its spp and seed (with the
casters; density against the truth's world-only render without them), a bake contender's world
density is its own world pass (``density_world``) or, when the scene's World Shadows are off,
``evaluate_world`` at the bake's receiver positions and normals. Their seconds are
the row's ``world_seconds``: not in a Cycles row's ``seconds``; in a bake's when its own world
pass ran (``timings_s.world``), else not. A contender without a world density (a bake
without normals, EEVEE) is measured on the lights' rows only.

With ``repeat`` > 1 the same contender (same seed, same pixels) runs that many times and its row
keeps the fastest wall clock (other work on a shared machine only ever adds time). Every row is
measured in this run; nothing is copied from elsewhere.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import render, report
from .options import CompareError
from .scene import Setup, blender_output_hidden, render_frame
from .truth import Truth
from .world import bake_world_density, render_world

CONTENDER_SEED = 31            # Cycles contender k renders with seed CONTENDER_SEED + k
BAKE_SEED = CONTENDER_SEED + 100  # the Cycles seed of every bake's own render


@dataclass(frozen=True)
class Bench:
    """What every contender is measured on: the prepared scene and what ``prepare_scene``
    arranged in it, a work folder for temporary files, the truth, timed runs per contender (the
    fastest kept) and where progress lines go."""

    scene: object
    setup: Setup
    work_dir: Path
    truth: Truth
    repeat: int = 1
    log: Callable[[str], None] = print


def measured_row(method, setting, seconds, truth: Truth, density, image, **extra) -> dict:
    """A compare.json row: errors of ``density`` ((L, H, W)) and ``image`` against ``truth``;
    ``lights``: per light its penumbra RMSE, mean penumbra bias and penumbra pixels. A
    ``density`` with fewer rows than the truth (no world row) is measured on its rows."""
    rows = len(density)
    true, valid = truth.density[:rows], truth.valid[:rows]
    m = report.density_metrics(true, density, valid)
    per_light = report.light_metrics(true, density, valid)
    names = [n["light"] for n in truth.noise.get("lights", [])][:rows] or \
        list(range(len(per_light)))
    row = {"method": method, "setting": setting, "seconds": float(seconds),
           "bake_seconds": None, **m,
           "lights": [{"light": name, **x} for name, x in zip(names, per_light, strict=True)],
           "image_rmse": report.image_rmse(truth.image, image),
           "image_rmse_receivers": report.image_rmse(truth.image, image, truth.receiver),
           "image_rmse_casters": (report.image_rmse(truth.image, image, truth.casters)
                                  if truth.casters is not None and truth.casters.any() else None)}
    row.update(extra)
    return row


@dataclass(frozen=True)
class CyclesContender:
    """Cycles at ``spp`` samples per pixel with ``seed``, the casters' shadows on."""

    spp: int
    seed: int

    @property
    def setting(self) -> str:
        return f"spp={self.spp}"

    def measure(self, bench: Bench):
        """``(row, (density (L, H, W), image (H, W, 4)))`` of the fastest of ``repeat`` runs."""
        runs = [render_frame(bench.scene, bench.setup, bench.work_dir, spp=self.spp,
                             seed=self.seed, shadows=True) for _ in range(max(1, bench.repeat))]
        f = min(runs, key=lambda fr: fr.seconds)
        truth = bench.truth
        dens = []
        for i in range(len(bench.setup.lights)):
            d, _ = report.true_density(f.lights[i], truth.unlit[i], truth.valid[i])
            dens.append(d)
        extra = {}
        if bench.setup.world is not None:
            w = render_world(bench.scene, bench.setup, bench.work_dir, spp=self.spp,
                             seed=self.seed, casters=True)
            d, _ = report.true_density(w.image, truth.unlit[-1], truth.valid[-1])
            dens.append(d)
            extra["world_seconds"] = float(w.seconds)
        dens = np.stack(dens)
        row = measured_row("cycles", self.setting, f.seconds, truth, dens, f.image,
                           spp=int(self.spp), model=None, aa=None, **extra)
        bench.log(f"cycles {self.spp} spp: {f.seconds:.3f} s, shadow RMSE "
                  f"{row['shadow_rmse']:.4f}, image RMSE {row['image_rmse']:.4f}")
        return row, (dens, f.image)


def cycles_contenders(bench: Bench, spps):
    """One row per spp (contender k renders with seed CONTENDER_SEED + k); returns
    ``(rows, {setting: (density, image)})``."""
    rows, pictures = [], {}
    for k, spp in enumerate(spps):
        contender = CyclesContender(spp=int(spp), seed=CONTENDER_SEED + k)
        row, picture = contender.measure(bench)
        rows.append(row)
        pictures[row["setting"]] = picture
    return rows, pictures


# ------------------------------------------------------------------------ reading bake.json
# The shapes operators/bake.py writes: "frames" is a list of entries; an entry has
# "composite": {"exr", "png"}, "lights": {light name: {"shadow_density": file, ...}} and
# "timings_s": {"render", "bake", "composite"}. File names are relative to the output folder.


def _bake_frame_entry(out_dir: Path) -> dict:
    """The first done frame's entry of the bake.json in ``out_dir`` (read by the bake's own
    reader)."""
    from .. import bake

    done = bake.done_entries(bake.read_manifest(out_dir))
    if done:
        return done[0]
    raise CompareError(f"{out_dir / 'bake.json'}: lists no done frame")


def _light_density_path(entry: dict, light: str):
    lights = entry.get("lights")
    if isinstance(lights, dict) and isinstance(lights.get(light), dict):
        return lights[light]["shadow_density"]
    raise CompareError(f"bake.json has no shadow_density for light {light!r}")


def _composite_path(entry: dict):
    return entry["composite"]["exr"]


@dataclass(frozen=True)
class BakeContender:
    """One whole bake with Cycles (the bake's names): engine ``model``, ``aa`` x ``aa``
    sub-pixel positions, ``samples`` light samples of the reference model, ``render_samples``
    samples of the bake's own shadowless Cycles render."""

    model: str
    aa: int
    samples: int
    render_samples: int
    swept: bool = False          # True: the setting names the render samples (a sweep)
    point_lights: bool = False   # the shadowless render's soft-shadowed lights as points

    @property
    def curve(self) -> str:
        """The name of the curve this row is a point of: model, aa and the lights' form."""
        return f"{self.model} aa={self.aa}" + (" point" if self.point_lights else "")

    @property
    def setting(self) -> str:
        return self.curve + (f" rs={self.render_samples}" if self.swept else "")

    def _timed_bake(self, bench: Bench):
        """``(seconds, output folder)`` of the fastest of ``repeat`` bakes (the others'
        folders removed)."""
        from .. import bake

        frame = bench.scene.frame_current
        best = None
        for _ in range(max(1, bench.repeat)):
            run_dir = Path(tempfile.mkdtemp(prefix=f"bake-{self.model}-{self.aa}-",
                                            dir=bench.work_dir))
            with blender_output_hidden(bench.setup.quiet):
                t0 = time.perf_counter()
                bake.bake_scene(bench.scene, str(run_dir), progress=None, engine="CYCLES",
                                model=self.model, samples=self.samples,
                                resolution=bench.setup.resolution, frames=(frame, frame),
                                aa=self.aa, render_samples=self.render_samples,
                                **({"point_lights": True} if self.point_lights else {}))
                seconds = time.perf_counter() - t0
            if best is None or seconds < best[0]:
                if best is not None:
                    shutil.rmtree(best[1], ignore_errors=True)
                best = (seconds, run_dir)
            else:
                shutil.rmtree(run_dir, ignore_errors=True)
        return best

    def measure(self, bench: Bench):
        """``(row, (density (L, H, W), image (H, W, 4)))`` of the fastest of ``repeat`` bakes;
        the bake's output folder is removed afterwards."""
        total, out = self._timed_bake(bench)
        entry = _bake_frame_entry(out)
        timings = entry.get("timings_s") or {}
        dens = []
        for name in bench.setup.lights:
            dens.append(_density_file(out / _light_density_path(entry, name)))
        world = _bake_world(bench.setup, out, entry) if bench.setup.world else None
        if world is not None:
            dens.append(world[0])
        dens = np.stack(dens)
        image = render.read_exr(out / _composite_path(entry))[::-1].astype(np.float64)
        row = measured_row("bake", self.setting, total, bench.truth, dens, image,
                           model=self.model, aa=self.aa, render_samples=self.render_samples,
                           samples=self.samples, curve=self.curve,
                           point_lights=self.point_lights,
                           bake_seconds=float(timings.get("bake", float("nan"))),
                           timings_s={key: float(v) for key, v in timings.items()
                                      if isinstance(v, (int, float))},
                           **({} if world is None else {"world_seconds": world[1]}))
        bench.log(f"bake {self.setting}: {total:.3f} s total, "
                  f"{row['bake_seconds']:.3f} s evaluation, shadow RMSE "
                  f"{row['shadow_rmse']:.4f}, image RMSE {row['image_rmse']:.4f}")
        shutil.rmtree(out, ignore_errors=True)
        return row, (dens, image)


def _bake_world(setup, out: Path, entry: dict):
    """``(density (H, W) row 0 at the top, seconds)`` of the world at the bake's pixels: the
    bake's own world pass when it ran one (its ``density_world`` file, weighted by the world's
    light at --aa > 1 as the composite uses it; ``timings_s.world``), else the same evaluation
    here on its receivers (``bake_world_density``), or None without normals."""
    baked = (entry.get("world") or {}).get("shadow_density")
    if baked is None:
        return bake_world_density(setup, out, entry)
    return (_density_file(out / baked),
            float((entry.get("timings_s") or {}).get("world", float("nan"))))


def _density_file(path: Path) -> np.ndarray:
    """A baked density EXR as (H, W) float64 in [0, 1], row 0 at the top."""
    arr = render.read_exr(path)[::-1, :, 0]
    return np.clip(np.nan_to_num(arr.astype(np.float64)), 0.0, 1.0)


def bake_contenders(bench: Bench, models, aas, *, render_samples,
                    samples: int | None = None, point_lights=(False,)):
    """One row per (model, aa, point lights, render samples), in that order (models
    outermost). ``render_samples``: one int (settings ``"paper aa=1"``, as before the sweep) or
    a sequence of them (a sweep: settings ``"paper aa=1 rs=4"``); ``point_lights``: the forms
    of the shadowless render's lights to bake (False: as they are; True: as points);
    ``samples`` defaults to the scene's setting. A count that gives the same samples per
    sub-pixel as a smaller one of the sweep (aa 4: 1, 4 and 16 are all one sample each,
    ``bake.subpixel``) is the same bake again: it is left out of the curve, and logged.
    Returns ``(rows, {setting: (density, image)})``."""
    from ..bake import subpixel
    from .options import sample_counts

    swept = not isinstance(render_samples, (int, float, str))
    counts = sample_counts(render_samples)
    samples = int(samples or bench.scene.softshadow.samples)
    bench.scene.cycles.seed = BAKE_SEED
    rows, pictures = [], {}
    for model in models:
        for k in aas:
            for point in point_lights:
                per_subpixel = set()
                for rs in counts:
                    per = subpixel.samples_per_subpixel({"aa": int(k), "render_samples": rs})
                    if per in per_subpixel:
                        bench.log(f"bake {model} aa={k} rs={rs}: {per} sample(s) per "
                                  "sub-pixel, as a smaller count of the sweep: not baked again")
                        continue
                    per_subpixel.add(per)
                    contender = BakeContender(model=model, aa=int(k), samples=samples,
                                              render_samples=rs, swept=swept,
                                              point_lights=bool(point))
                    row, picture = contender.measure(bench)
                    rows.append(row)
                    pictures[row["setting"]] = picture
    return rows, pictures
