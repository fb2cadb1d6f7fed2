"""EEVEE's own soft shadows as a compare contender: jittered shadows over a sweep of TAA samples,
against the same Cycles truth and the same exact-geometry casters (issue 12 item 4).

EEVEE has no light groups, so the density of light i is ``1 - L_i(shadows) / L_i(no primitive
shadows)`` from two renders with light i alone (the other lights ``hide_render``, no world), the
casters' shadows switched by ``visible_shadow`` as for Cycles (``scene.set_shadows``). The row's
image is one render with every light, the world and the shadows on: its ``seconds`` are that
render call's wall clock, which is what EEVEE costs an artist at that TAA count; the per-light
renders are the measurement's own and are not timed. Before the first timed render, one untimed
warm-up render compiles EEVEE's shaders (``shader_warmup_seconds`` in the rows).

On a machine without a GPU EEVEE renders through Mesa's software OpenGL on the CPU: every EEVEE
row says ``"device": CPU_EMULATED`` there (``eevee_device``), and report.md / the plot label
the rows with it (their ``setting``). Arrays have row 0 at the top; densities 0 lit .. 1 umbra.

Settings per version (the engine id through ``compat.eevee_engine_id``): 4.2, 4.5 and 5.0 all
have ``Light.use_shadow_jitter`` (jittered soft shadows, on for every light here),
``SceneEEVEE.use_shadows`` and ``taa_render_samples`` (``compat.eevee_samples_attr``).
"""

from __future__ import annotations

import glob
import time
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from .. import compat, render, report
from .contenders import Bench, measured_row
from .options import CompareError
from .scene import blender_output_hidden, set_shadows

#: the default TAA sweep of ``--eevee`` (an empty tuple: no EEVEE rows)
DEFAULT_EEVEE = ()
CPU_EMULATED = "CPU-emulated"
#: GL renderer names of Mesa's CPU rasterisers (EEVEE then runs on the CPU)
SOFTWARE_GL = ("llvmpipe", "softpipe", "swrast", "lavapipe")
#: device nodes of a GPU that EGL can render on (none: Mesa renders on the CPU)
GPU_NODES = ("/dev/dri/renderD*", "/dev/nvidia[0-9]*")


def eevee_device() -> str:
    """``CPU_EMULATED`` where EEVEE renders through a software OpenGL (Mesa on the CPU), else
    ``"GPU"``. The ``gpu`` module names the renderer where it is available; in background mode
    it is not, and a machine with no GPU device node (``GPU_NODES``) renders on the CPU."""
    try:
        import gpu

        name = gpu.platform.renderer_get().lower()
    except Exception:  # background mode: no gpu module
        return "GPU" if any(glob.glob(pattern) for pattern in GPU_NODES) else CPU_EMULATED
    return CPU_EMULATED if any(s in name for s in SOFTWARE_GL) else "GPU"


def check_taa(values) -> tuple[int, ...]:
    """The TAA sample counts as ints; CompareError naming ``--eevee`` for a bad one."""
    values = tuple(int(v) for v in values or ())
    bad = [v for v in values if v < 1]
    if bad:
        raise CompareError(f"--eevee: TAA samples must be at least 1, got {bad}")
    return values


@contextmanager
def eevee_engine(scene, setup):
    """While active: EEVEE renders ``scene`` with jittered soft shadows on every soft-shadowed
    light; on leaving, the engine, samples and light switches are as before."""
    r, ee = scene.render, scene.eevee
    attr = compat.eevee_samples_attr()
    lights = [scene.objects[name].data for name in setup.lights]
    saved = (r.engine, getattr(ee, attr), ee.use_shadows,
             [(d.use_shadow, d.use_shadow_jitter) for d in lights])
    r.engine = compat.eevee_engine_id()
    ee.use_shadows = True
    for d in lights:
        d.use_shadow, d.use_shadow_jitter = True, True
    try:
        yield
    finally:
        r.engine, engine_samples, ee.use_shadows, switches = saved
        setattr(ee, attr, engine_samples)
        for d, (shadow, jitter) in zip(lights, switches, strict=True):
            d.use_shadow, d.use_shadow_jitter = shadow, jitter


@contextmanager
def light_alone(scene, name):
    """While active: only light ``name`` renders (the other lights hidden, no world)."""
    others = [o for o in scene.objects if o.type == "LIGHT" and o.name != name
              and not o.hide_render]
    world, scene.world = scene.world, None
    for o in others:
        o.hide_render = True
    try:
        yield
    finally:
        for o in others:
            o.hide_render = False
        scene.world = world


def _render_image(bench: Bench, taa: int, tag: str):
    """One EEVEE render at ``taa`` samples: ``(image (H, W, 4) float64, row 0 at the top,
    seconds of the render call)``."""
    setattr(bench.scene.eevee, compat.eevee_samples_attr(), int(taa))
    folder = bench.work_dir / f"eevee-{tag}"
    with blender_output_hidden(bench.setup.quiet):
        t0 = time.perf_counter()
        paths = render.render_passes(bench.scene, folder, [render.IMAGE])
        seconds = time.perf_counter() - t0
    image = np.ascontiguousarray(render.read_exr(paths["image"])[::-1]).astype(np.float64)
    return image, seconds


@dataclass(frozen=True)
class EeveeContender:
    """EEVEE at ``taa`` render samples with jittered soft shadows."""

    taa: int
    device: str = CPU_EMULATED

    @property
    def setting(self) -> str:
        suffix = f" ({self.device})" if self.device == CPU_EMULATED else ""
        return f"taa={self.taa}{suffix}"

    def measure(self, bench: Bench, warmup_seconds: float = 0.0):
        """``(row, (density (L, H, W), image (H, W, 4)))``: the fastest of ``repeat`` timed
        full renders, then two untimed renders per light for its density."""
        scene, setup, truth = bench.scene, bench.setup, bench.truth
        set_shadows(scene, setup, True)
        runs = [_render_image(bench, self.taa, f"{self.taa}-full-{k}")
                for k in range(max(1, bench.repeat))]
        image, seconds = min(runs, key=lambda run: run[1])
        dens = []
        for i, name in enumerate(setup.lights):
            with light_alone(scene, name):
                lit, _ = _render_image(bench, self.taa, f"{self.taa}-light{i}-lit")
                set_shadows(scene, setup, False)
                unlit, _ = _render_image(bench, self.taa, f"{self.taa}-light{i}-unlit")
                set_shadows(scene, setup, True)
            d, _ = report.true_density(lit, unlit, truth.valid[i])
            dens.append(d)
        dens = np.stack(dens)
        row = measured_row("eevee", self.setting, seconds, truth, dens, image,
                           taa=int(self.taa), model=None, aa=None, device=self.device,
                           shader_warmup_seconds=float(warmup_seconds),
                           engine=compat.eevee_engine_id())
        bench.log(f"eevee {self.taa} TAA ({self.device}): {seconds:.3f} s, shadow RMSE "
                  f"{row['shadow_rmse']:.4f}, penumbra RMSE {row['penumbra_rmse']:.4f}, "
                  f"image RMSE {row['image_rmse']:.4f}")
        return row, (dens, image)


def eevee_contenders(bench: Bench, taas):
    """One row per TAA count, after one untimed warm-up render (shader compilation). Returns
    ``(rows, {setting: (density, image)})``; nothing for an empty ``taas``."""
    taas = check_taa(taas)
    if not taas:
        return [], {}
    device = eevee_device()
    rows, pictures = [], {}
    with eevee_engine(bench.scene, bench.setup):
        set_shadows(bench.scene, bench.setup, True)
        _, warmup = _render_image(bench, 1, "warmup")
        bench.log(f"eevee: shader compilation and first render {warmup:.1f} s ({device}; "
                  "not in any timing)")
        for taa in taas:
            row, picture = EeveeContender(taa=taa, device=device).measure(bench, warmup)
            rows.append(row)
            pictures[row["setting"]] = picture
    return rows, pictures


def add_eevee_rows(bench: Bench, taas, rows: list, pictures: dict) -> None:
    """Append the EEVEE rows and pictures of ``taas`` to compare's ``rows`` and ``pictures``
    (the one call compare's pipeline makes)."""
    more_rows, more_pictures = eevee_contenders(bench, taas)
    rows += more_rows
    pictures.update(more_pictures)
