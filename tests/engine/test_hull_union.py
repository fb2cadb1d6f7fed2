"""The hulls' speed-ups change no density (issue 13, branch hullfast).

- the per-cell union (hull_union.py) reuses the cell coverages the members' densities were
  computed from: with the record switched off (every coverage computed again in the union, as
  before) the densities are the same; the record is passed explicitly (one per accumulator), so
  two evaluations interleaved cannot mix their coverages;
- ``hull_bound.maybe_inside`` never calls a receiver inside the hull outside (its clearance is
  then computed; elsewhere it is not needed);
- cap cells in each receiver's frame: ``Cells.dots`` / ``along`` equal the dot products with the
  world rows w, A, B.
"""

from __future__ import annotations

import numpy as np
import pytest

from softshadow_addon import evaluate
from softshadow_addon.accumulate import Accumulator, clean
from softshadow_addon.lights import ModelLight, model_light, sphere_light
from softshadow_addon.models import hull_cells, physical
from softshadow_addon.models.hull import point_phi
from softshadow_addon.models.hull_bound import maybe_inside
from softshadow_addon.models.hull_union import CellRecord
from softshadow_addon.scene import parse_scene
from softshadow_addon.types import Scene


def _scene(rng, light):
    prims = []
    for i in range(9):
        cx, cy = rng.uniform(-1.5, 1.5, size=2)
        z = rng.uniform(1.0, 2.5)
        kind = ("segment", "triangle", "sphere")[i % 3]
        if kind == "segment":
            d = rng.normal(size=3) * 0.6
            prims.append({"type": "segment", "p": [cx, cy, z],
                          "q": [cx + d[0], cy + d[1], z + d[2]],
                          "radius_p": rng.uniform(0.05, 0.3), "radius_q": rng.uniform(0.05, 0.3)})
        elif kind == "triangle":
            v = rng.normal(size=(3, 3)) * 0.5 + [cx, cy, z]
            prims.append({"type": "triangle", "vertices": v.tolist(),
                          "radii": rng.uniform(0.03, 0.2, size=3).tolist()})
        else:
            prims.append({"type": "sphere", "center": [cx, cy, z],
                          "radius": rng.uniform(0.1, 0.4)})
    # one receiver grid crosses the lowest primitives (receivers inside them)
    prims.append({"type": "triangle", "vertices": [[-1, -1, 0.05], [1, -1, 0.1], [0, 1, 0.0]],
                  "radii": [0.1, 0.15, 0.12]})
    return parse_scene({"format": "softshadow-scene", "version": 2, "lights": [light],
                        "primitives": prims})


LIGHTS = [
    {"name": "Key", "type": "sphere", "position": [0.3, -0.4, 6.0], "radius": 0.8},
    {"name": "Sun", "type": "sun", "direction": [0.2, 0.1, -1.0], "angle": 0.15},
]


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("light", LIGHTS, ids=["sphere", "sun"])
@pytest.mark.parametrize("with_normals", [False, True])
def test_the_union_with_recorded_coverages_equals_the_union_recomputed(seed, light,
                                                                      with_normals,
                                                                      monkeypatch):
    rng = np.random.default_rng(seed)
    scene = _scene(rng, light)
    g = np.linspace(-3.0, 3.0, 41)
    gx, gy = np.meshgrid(g, g)
    x = np.stack([gx, gy, np.zeros_like(gx)], axis=-1)
    normals = np.broadcast_to([0.0, 0.0, 1.0], x.shape) if with_normals else None
    taken = []
    take = CellRecord.take

    def counting(self, *args):
        got = take(self, *args)
        taken.append(got is not None)
        return got

    monkeypatch.setattr(CellRecord, "take", counting)
    fast = evaluate(scene, x, normals=normals)
    assert any(taken)                        # the union did reuse recorded coverages
    naive = evaluate(scene, x, normals=normals, plan=False)
    monkeypatch.setattr(CellRecord, "take", lambda self, *args: None)
    slow = evaluate(scene, x, normals=normals)
    partial = (slow > 0) & (slow < 1)
    assert partial.mean() > 0.05
    assert np.abs(fast - slow).max() <= 1e-12
    assert np.abs(naive - slow).max() <= 1e-6


def _hull_scene():
    """Segments and triangles only (no ball union left to the caller), overlapping penumbrae."""
    rng = np.random.default_rng(11)
    scene = _scene(rng, LIGHTS[0])
    prims = [p for p in scene.primitives if p.type != "sphere"]
    return Scene(lights=scene.lights, primitives=tuple(prims), groups=scene.groups,
                 combine=scene.combine)


def _chunk(side, lo, hi):
    g = np.linspace(lo, hi, side)
    gx, gy = np.meshgrid(g, g)
    return np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)


def test_two_interleaved_evaluations_keep_their_own_coverages():
    # two chunks of the same size (a record keyed by primitive, light and size alone could not
    # tell them apart): each primitive's density on A, then on B, then A's fold, then B's
    scene = _hull_scene()
    model = physical.MODEL
    ml = model_light(scene.lights[0])
    xa, xb = _chunk(30, -3.0, 1.0), _chunk(30, -1.0, 3.0)
    accs = [Accumulator(scene, len(x), exact=(model, ml, x, None)) for x in (xa, xb)]
    cells = [model.cell_record(), model.cell_record()]
    every = np.arange(len(xa))
    for j, prim in enumerate(scene.primitives):
        fs = [model.density(prim, ml, x, cells=c) for x, c in zip((xa, xb), cells, strict=True)]
        for acc, f, c in zip(accs, fs, cells, strict=True):
            acc.add(prim.group, every, clean(f, len(every)), j, cells=c)
    assert any(h[3] is not None for h in accs[0].hulls[None])   # coverages were handed over
    got = [acc.result() for acc in accs]
    assert all(acc.deferred() is None for acc in accs)
    for x, g in zip((xa, xb), got, strict=True):
        alone = evaluate(scene, x, plan=False)[0]
        assert np.array_equal(g, alone)
        assert ((g > 0) & (g < 1)).mean() > 0.05


def test_a_record_from_another_call_is_not_taken():
    scene = _hull_scene()
    model = physical.MODEL
    ml = model_light(scene.lights[0])
    x = _chunk(20, -2.0, 2.0)
    a, b = scene.primitives[:2]
    rec = model.cell_record()
    model.density(a, ml, x, cells=rec)
    assert rec.take(b, ml, len(x), np.arange(len(x))) is None       # another primitive
    model.density(a, ml, x, cells=rec)
    assert rec.take(a, ml, len(x) - 1, np.arange(len(x) - 1)) is None  # another call's size
    model.density(a, ml, x, cells=rec)
    assert rec.take(a, ml, len(x), np.arange(len(x))) is not None
    assert rec.take(a, ml, len(x), np.arange(len(x))) is None        # used up
    model.density(a, ml, x, falloff=True, cells=rec)                 # not this density's cells
    assert rec.take(a, ml, len(x), np.arange(len(x))) is None


@pytest.mark.parametrize("kind", ["segment", "triangle"])
def test_maybe_inside_never_misses_a_receiver_inside(kind):
    rng = np.random.default_rng(7)
    k = 2 if kind == "segment" else 3
    for _ in range(30):
        c = rng.normal(size=(k, 3)) * rng.uniform(0.1, 2.0)
        r = rng.uniform(0.01, 0.8, size=k)
        y = rng.normal(size=(4000, 3)) * 1.5
        phi = point_phi(kind, c[:, None, :] - y[None], r)
        maybe = maybe_inside(kind, c, r, y)
        assert np.all(maybe[phi <= 0.0])
        assert not np.all(maybe)             # it does prove some receivers outside


@pytest.mark.parametrize("light", [sphere_light(np.array([0.5, -1.0, 8.0]), 1.5),
                                   ModelLight(kind="sun", direction=np.array([0.0, 0.6, -0.8]),
                                              theta=0.3)], ids=["sphere", "sun"])
def test_frame_dots_equal_the_world_rows(light):
    rng = np.random.default_rng(3)
    x = rng.normal(size=(200, 3)) * [3.0, 3.0, 0.2]
    if light.kind == "sphere":
        x[0] = [-4.5, -1.0, 8.0 + 1e-8]           # the axis within 1e-6 of world X
    cells = hull_cells.cap_cells(light, x)
    c = rng.normal(size=(200, 3))
    got = cells.dots(c)
    for rows, value in zip((cells.w, cells.a, cells.b), got, strict=True):
        want = sum(rows[i] * c[:, i] for i in range(3))
        assert np.abs(value - want).max() <= 1e-14
    v = np.array([0.3, -0.2, 0.9])
    assert np.abs(cells.along(v) - sum(cells.w[i] * v[i] for i in range(3))).max() <= 1e-14
    sub = cells.rows(np.arange(0, 200, 3))
    assert np.abs(sub.dots(c[::3])[1] - got[1][:, ::3]).max() == 0.0
