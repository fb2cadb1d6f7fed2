"""The hulls' speed-ups change no density (issue 13, branch hullfast).

- the per-cell union (hull_union.py) reuses the cell coverages the members' densities were
  computed from: with the record switched off (every coverage computed again in the union, as
  before) the densities are the same;
- ``hull_bound.maybe_inside`` never calls a receiver inside the hull outside (its clearance is
  then computed; elsewhere it is not needed);
- cap cells in each receiver's frame: ``Cells.dots`` / ``along`` equal the dot products with the
  world rows w, A, B.
"""

from __future__ import annotations

import numpy as np
import pytest

from softshadow_addon import evaluate
from softshadow_addon.lights import ModelLight, sphere_light
from softshadow_addon.models import hull_cells, physical
from softshadow_addon.models.hull import point_phi
from softshadow_addon.models.hull_bound import maybe_inside
from softshadow_addon.scene import parse_scene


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
    recorded = physical.MODEL.hull_recorded

    def counting(*args):
        got = recorded(*args)
        taken.append(got is not None)
        return got

    monkeypatch.setattr(physical.MODEL, "hull_recorded", counting)
    fast = evaluate(scene, x, normals=normals)
    assert any(taken)                        # the union did reuse recorded coverages
    naive = evaluate(scene, x, normals=normals, plan=False)
    monkeypatch.setattr(physical.MODEL, "hull_recorded", None)
    slow = evaluate(scene, x, normals=normals)
    partial = (slow > 0) & (slow < 1)
    assert partial.mean() > 0.05
    assert np.abs(fast - slow).max() <= 1e-12
    assert np.abs(naive - slow).max() <= 1e-6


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
