"""The ground truth: Cycles' own soft shadows at the reference sample count, per light.

The reference renders as two halves with different seeds, each with and without the casters'
shadows (the shadowless render shares the seed, so lit and umbra pixels are exact and only
penumbrae carry noise). The true density of light i at a receiver pixel is
``1 - L_i(shadows) / L_i(no primitive shadows)`` (``report.true_density``). Receiver pixels: not
background (Depth), not a caster's own pixel (Object Index, dilated by one pixel), unshadowed
light above 1e-3 of the light's level. The reference's own noise is RMS(half a - half b) / 2
(``report.reference_noise``), per light with the standard error of its penumbra mean
(``report.light_noise``, ``noise["lights"]``). With ``per_render`` (samples), each half is the
mean of several renders of at most that many samples with their own seeds (tests keep every
render tiny). Arrays have row 0 at the top; densities are 0 lit .. 1 umbra.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import render, report
from .scene import CASTER_INDEX, Setup, dilate, render_frame
from .world import WORLD_ROW, render_world

REFERENCE_SEEDS = (1009, 2003)  # the two half-sample reference renders
SEED_STEP = 7919                # render j of a half (``per_render``) has seed + j * SEED_STEP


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
    casters: np.ndarray | None = None    # (H, W) bool: the casters' own pixels (Object Index)
    names: list[str] | None = None       # the rows: the lights, then world.WORLD_ROW if any


def _half(scene, setup, work_dir, spp, seed, shadows, per_render, render=render_frame):
    """One half of the reference: one render of ``spp`` samples, or the mean of renders of at
    most ``per_render`` samples (seeds seed + j SEED_STEP), weighted by their samples.
    ``render``: ``render_frame`` (``shadows``: with the casters' shadows) or
    ``world.render_world`` (``shadows``: with the casters)."""
    key = "shadows" if render is render_frame else "casters"

    def one(n, s):
        return render(scene, setup, work_dir, spp=n, seed=s, **{key: shadows})

    if not per_render or per_render >= spp:
        return one(spp, seed)
    counts = [per_render] * (spp // per_render) + ([spp % per_render] if spp % per_render else [])
    frames = [one(n, seed + j * SEED_STEP) for j, n in enumerate(counts)]
    w = np.array(counts, float) / spp
    first = frames[0]
    first.image = sum(wi * f.image for wi, f in zip(w, frames, strict=True))
    first.lights = [sum(wi * f.lights[i] for wi, f in zip(w, frames, strict=True))
                    for i in range(len(first.lights))]
    first.seconds = sum(f.seconds for f in frames)
    return first


def ground_truth(scene, setup: Setup, work_dir, reference_spp: int, log=print, *,
                 per_render: int | None = None) -> Truth:
    """Reference renders (two halves x with / without the casters' shadows) and the truth."""
    half = max(1, reference_spp // 2)
    lit, unlit, t0 = [], [], time.perf_counter()
    for k, seed in enumerate(REFERENCE_SEEDS):
        log(f"reference: half {k + 1}/2, {half} spp, with shadows")
        lit.append(_half(scene, setup, work_dir, half, seed, True, per_render))
        log(f"reference: half {k + 1}/2, {half} spp, without the primitives' shadows")
        unlit.append(_half(scene, setup, work_dir, half, seed, False, per_render))
    world_lit, world_unlit = [], []
    if setup.world is not None:
        for k, seed in enumerate(REFERENCE_SEEDS):
            for casters, out in ((True, world_lit), (False, world_unlit)):
                log(f"reference: half {k + 1}/2, {half} spp, world only, "
                    f"{'with' if casters else 'without'} the casters")
                out.append(_half(scene, setup, work_dir, half, seed, casters, per_render,
                                 render=render_world))
    seconds = time.perf_counter() - t0
    fg = render.foreground_mask(lit[0].depth, scene.camera)
    casters = np.round(lit[0].index) == CASTER_INDEX
    receiver = fg & ~dilate(casters)
    receiver &= ~dilate(~fg)
    dens, valid, un_mean, halves = [], [], [], []
    rows = [(lit, unlit, i) for i in range(len(setup.lights))]
    rows += [(world_lit, world_unlit, 0)] if world_lit else []
    names = list(setup.lights) + ([WORLD_ROW] if world_lit else [])
    for with_, without, i in rows:
        lit_i = 0.5 * (with_[0].lights[i] + with_[1].lights[i])
        un_i = 0.5 * (without[0].lights[i] + without[1].lights[i])
        d, v = report.true_density(lit_i, un_i, receiver)
        da, _ = report.true_density(with_[0].lights[i], without[0].lights[i], v)
        db, _ = report.true_density(with_[1].lights[i], without[1].lights[i], v)
        dens.append(d)
        valid.append(v)
        un_mean.append(un_i)
        halves.append((da, db))
    density, valid_arr = np.stack(dens), np.stack(valid)
    half_a, half_b = np.stack([h[0] for h in halves]), np.stack([h[1] for h in halves])
    penumbra = report.penumbra_mask(density, valid_arr)
    noise = report.reference_noise(half_a, half_b, valid_arr, penumbra)
    noise["lights"] = [{"light": name, **n} for name, n in
                       zip(names, report.light_noise(half_a, half_b, valid_arr, penumbra),
                           strict=True)]
    image = 0.5 * (lit[0].image + lit[1].image)
    return Truth(density=density, valid=valid_arr, image=image, unlit=un_mean, receiver=receiver,
                 noise=noise, seconds=seconds, spp=2 * half,
                 casters=casters & ~dilate(~casters), names=names)
