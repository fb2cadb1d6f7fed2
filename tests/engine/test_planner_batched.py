"""The planner's batched tests (issue 13): one call for every primitive of a chunk gives the
same answers as one call per primitive, bit for bit, and the union's sorting network sorts."""

import numpy as np
import pytest

from softshadow_addon.lights import model_light, sun_light
from softshadow_addon.models import MODELS
from softshadow_addon.models.union import _network, _sort_columns
from softshadow_addon.planner import LightBound, light_bound, point_keep
from softshadow_addon.types import Light, Primitive

UMBRA_MODELS = [name for name, m in MODELS.items() if not m.joint]


def _lights(rng):
    return [model_light(Light("L", "sphere", position=np.array([0, 0, 12.0]),
                              radius=float(rng.uniform(0.0, 1.5)))),
            sun_light(rng.normal([0, 0, -1], 0.2), float(rng.uniform(0.0, 0.3)))]


def _prims(rng, count=6):
    """Spheres (one of them twice, one with its centre at the light's) and a segment."""
    prims = []
    for _ in range(count):
        c = rng.uniform([-1, -1, 2], [1, 1, 6])
        r = float(rng.uniform(0.3, 1.5))
        prims.append(Primitive("sphere", c[None], np.array([r]), np.array([2 * r])))
    prims.append(prims[0])
    prims.append(Primitive("sphere", np.array([[0.0, 0.0, 12.0]]), np.array([0.5]),
                           np.array([1.0])))
    prims.append(Primitive("segment", np.array([[0.0, 0.0, 3.0], [1.0, 0.0, 3.0]]),
                           np.array([0.3, 0.3]), np.array([0.6, 0.6])))
    return prims


def _balls(rng, prims, n):
    """n test balls for the umbra tests: owners (n,) among ``prims``, centres t (n, 3) over
    the floor's neighbourhood, radii rho (n,) up to 0.6."""
    which = rng.integers(0, len(prims), n)
    t = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n),
                         rng.uniform(-0.5, 0.5, n)])
    return which, t, rng.uniform(0.0, 0.6, n)


@pytest.mark.parametrize("model", UMBRA_MODELS)
@pytest.mark.parametrize("seed", range(3))
def test_umbra_many_equals_umbra_per_primitive(model, seed):
    rng = np.random.default_rng(seed)
    m = MODELS[model]
    prims = _prims(rng)
    falloff = rng.uniform(size=len(prims)) < 0.3
    for ml in _lights(rng):
        which, t, rho = _balls(rng, prims, 2000)
        many = m.umbra_many(prims, which, ml, t, rho, falloff)
        if m.umbra(prims[0], ml, t[:1], rho[:1]) is None and many is None:
            continue
        for j, prim in enumerate(prims):
            sel = np.flatnonzero(which == j)
            one = m.umbra(prim, ml, t[sel], rho[sel], falloff=bool(falloff[j]))
            want = np.zeros(sel.size, bool) if one is None else np.asarray(one, bool)
            assert np.array_equal(many[sel], want), (model, j)


@pytest.mark.parametrize("seed", range(4))
def test_point_keep_per_point_balls_equals_one_ball_at_a_time(seed):
    rng = np.random.default_rng(seed)
    lights = [Light("L", "sphere", position=np.array([0, -4, 20.0]), radius=1.0),
              Light("S", "sun", direction=np.array([0.2, 0.3, -1.0]) / np.sqrt(1.13),
                    angle=0.1)]
    x = np.column_stack([rng.uniform(-8, 8, 3000), rng.uniform(-8, 8, 3000),
                         np.zeros(3000)])
    centers = rng.uniform([-6, -6, 1], [6, 6, 4], (12, 3))
    radii = rng.uniform(0.2, 1.2, 12)
    owner = rng.integers(0, 12, 3000)
    for light in lights:
        bound: LightBound = light_bound(light)
        many = point_keep(x, centers[owner], radii[owner], bound)
        for j in range(12):
            sel = np.flatnonzero(owner == j)
            assert np.array_equal(many[sel], point_keep(x[sel], centers[j], radii[j], bound))


@pytest.mark.parametrize("n", range(1, 13))
def test_sorting_network_sorts_with_inf_last(n):
    rng = np.random.default_rng(n)
    assert all(i < j < n for i, j in _network(n))
    cols = [np.where(rng.uniform(size=400) < 0.3, np.inf, rng.uniform(0, 7, 400))
            for _ in range(n)]
    cols[0][:5] = cols[-1][:5]                      # ties
    want = np.sort(np.stack(cols, axis=1), axis=1)
    got = np.stack(_sort_columns([c.copy() for c in cols]), axis=1)
    assert np.array_equal(got, want)


@pytest.mark.parametrize("model", UMBRA_MODELS)
@pytest.mark.parametrize("seed", range(3))
def test_density_many_equals_density_per_primitive(model, seed):
    """Model.density_many (a chunk's spheres in one call) gives each primitive's own density,
    bit for bit (receivers inside balls and falloff radii included), or None (with normals:
    the next test)."""
    rng = np.random.default_rng(seed)
    m = MODELS[model]
    spheres = [p for p in _prims(rng) if p.type == "sphere"]
    ran = 0
    for prims in (tuple(spheres), tuple(spheres[:-1])):     # with / without one at the light
        for ml in _lights(rng):
            for falloff in (np.zeros(len(prims), bool), rng.uniform(size=len(prims)) < 0.4):
                which = np.sort(rng.integers(0, len(prims), 3000))
                x = rng.uniform([-4, -4, -0.5], [4, 4, 6], (3000, 3))
                many = m.density_many(prims, which, ml, x, falloff)
                if many is None:
                    continue
                ran += 1
                for j, prim in enumerate(prims):
                    sel = np.flatnonzero(which == j)
                    one = m.density(prim, ml, x[sel], falloff=bool(falloff[j]))
                    assert np.array_equal(many[sel], one), (model, j)
    assert ran > 0 or not m.has_density_many


@pytest.mark.parametrize("model", UMBRA_MODELS)
@pytest.mark.parametrize("seed", range(3))
def test_umbra_reach_false_only_where_no_point_is_proved_umbra(model, seed):
    """Model.umbra_reach may skip a tile's sub-tiles only where the umbra test fails at every
    point of the tile's ball (a sub-tile's ball is centred inside it)."""
    rng = np.random.default_rng(seed)
    m = MODELS[model]
    prims = tuple(_prims(rng))
    falloff = rng.uniform(size=len(prims)) < 0.3
    for ml in _lights(rng):
        which, t, rho = _balls(rng, prims, 4000)
        reach = m.umbra_reach(prims, which, ml, t, rho, falloff)
        u = rng.normal(size=(4000, 3))
        u *= (rho * rng.uniform(0, 1, 4000) ** (1 / 3) / np.linalg.norm(u, axis=1))[:, None]
        inner = t + u                                   # a point of each ball
        for size in (0.0, 0.05):
            sure = m.umbra_many(prims, which, ml, inner, np.minimum(rho, size), falloff)
            if sure is None:
                continue
            assert not np.any(sure & ~reach), model


def _area_light(shape):
    """A tilted, rotated area light of ``shape`` above the primitives (its true emitter)."""
    from softshadow_addon.scene import parse_scene

    light = {"name": "A", "type": "area", "position": [0.3, -0.2, 10.0],
             "direction": [0.1, 0.25, -1.0], "shape": shape, "size": 3.2, "size_y": 0.8,
             "tangent": [1.0, 1.0, 0.0]}
    scene = parse_scene({"format": "softshadow-scene", "version": 2, "lights": [light],
                         "primitives": [{"type": "sphere", "center": [0, 0, 1], "radius": 1}]})
    return model_light(scene.lights[0])


@pytest.mark.parametrize("seed", range(3))
def test_physical_density_many_with_normals_equals_density_per_primitive(seed):
    """``physical``'s batched kernel with receiver normals (round 9: the sphere light, the sun
    and an area light's true emitter, rectangle and ellipse) gives each primitive's own
    density, bit for bit but for the ellipse's 16-edge polygon (within 1e-15: measured 2e-16
    at one point of the three seeds): tilted, facing-away and zero normals, receivers inside
    balls."""
    from softshadow_addon.models import area

    rng = np.random.default_rng(seed)
    m = MODELS["physical"]
    prims = tuple(p for p in _prims(rng) if p.type == "sphere")
    lights = _lights(rng) + [_area_light("RECTANGLE"), _area_light("ELLIPSE")]
    assert all(area.is_emitter(ml) for ml in lights[2:])
    for ml in lights:
        which = np.sort(rng.integers(0, len(prims), 3000))
        x = rng.uniform([-4, -4, -0.5], [4, 4, 6], (3000, 3))
        n = rng.normal([0.0, 0.0, 1.0], 0.5, (3000, 3))
        n[::37] = [0.0, 0.0, -1.0]
        n[::53] = 0.0
        length = np.linalg.norm(n, axis=1)
        n = np.where(length[:, None] > 0, n / np.where(length > 0, length, 1.0)[:, None], 0.0)
        falloff = np.zeros(len(prims), bool)
        many = m.density_many(prims, which, ml, x, falloff, normals=n)
        assert many is not None
        for j, prim in enumerate(prims):
            sel = np.flatnonzero(which == j)
            one = m.density(prim, ml, x[sel], normals=n[sel])
            if getattr(ml, "emitter", None) == "ellipse":   # 16 edges: rounding of row sums
                np.testing.assert_allclose(many[sel], one, rtol=0, atol=1e-15)
            else:
                assert np.array_equal(many[sel], one), (ml.kind, getattr(ml, "emitter", None), j)
