"""The ``reference`` model: exact ray tests, convergence, unions, blend isosurfaces, area lights."""

import numpy as np
import pytest

from softshadow_addon.lights import model_light, sphere_light, sun_light
from softshadow_addon.models import MODELS
from softshadow_addon.models.caps import cap_fraction
from softshadow_addon.models.hull import point_phi
from softshadow_addon.models.reference import ray_blocked
from softshadow_addon.types import Light, Primitive

pytestmark = pytest.mark.filterwarnings("error")
REF = MODELS["reference"]


def prim(kind, pts, radii, falloff=None, group=None):
    pts = np.asarray(pts, float).reshape(-1, 3)
    radii = np.asarray(radii, float).reshape(-1)
    fall = 2 * radii if falloff is None else np.asarray(falloff, float)
    return Primitive(kind, pts, radii, fall, group=group, name=kind)


def brute_phi(kind, pts, radii, y, n=201):
    """min over a dense skeleton grid of |y - c| - r (upper bound converging to the clearance)."""
    pts = np.asarray(pts, float)
    if kind == "segment":
        t = np.linspace(0, 1, n)
        c = pts[0] + t[:, None] * (pts[1] - pts[0])
        r = radii[0] + t * (radii[1] - radii[0])
    else:
        u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
        ok = u + v <= 1
        q = np.stack([1 - u[ok] - v[ok], u[ok], v[ok]], axis=1)
        c, r = q @ pts, q @ np.asarray(radii)
    return float(np.min(np.linalg.norm(y - c, axis=1) - r))


@pytest.mark.parametrize("kind", ["segment", "triangle"])
def test_point_clearance_matches_brute_force(kind):
    rng = np.random.default_rng(3)
    for _ in range(20):
        k = 2 if kind == "segment" else 3
        pts = rng.normal(size=(k, 3))
        radii = rng.uniform(0.05, 0.6, k)
        y = rng.normal(size=3) * 1.5
        exact = float(point_phi(kind, (pts - y)[:, None, :], radii)[0])
        brute = brute_phi(kind, pts, radii, y)
        assert exact <= brute + 1e-12
        assert exact == pytest.approx(brute, abs=5e-3)


@pytest.mark.parametrize("kind", ["sphere", "segment", "triangle"])
def test_ray_test_matches_marching_the_clearance(kind):
    rng = np.random.default_rng(5)
    k = {"sphere": 1, "segment": 2, "triangle": 3}[kind]
    pts = rng.normal(size=(k, 3)) * 0.8 + [0, 0, 3]
    radii = rng.uniform(0.2, 0.5, k)
    x = np.zeros((1, 3))
    w = rng.normal(size=(1, 300, 3)) * [0.5, 0.5, 1] + [0, 0, 2]
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    tl = rng.uniform(1.0, 6.0, (1, 300))
    hits = ray_blocked(kind, (pts - x)[:, None, None, :], radii, w, tl)[0]
    s = np.linspace(0, 1, 400)
    for j in range(300):
        ys = (s * tl[0, j])[:, None] * w[0, j]
        phi = point_phi(kind, pts[:, None, :] - ys[None], radii)
        marched = bool(np.any(phi <= 0))
        if abs(np.min(phi)) > 0.02:             # away from grazing rays the tests must agree
            assert hits[j] == marched


def test_converges_to_the_exact_sphere_fraction():
    light = sphere_light([0, 0, 10], 1.0)
    occ = prim("sphere", [0, 0, 5], 1.0)
    x = np.array([[1.6, 0.0, 0.0], [2.0, 0.3, 0.0], [2.6, 0.0, 0.0]])
    u, v = light.center - x, occ.points[0] - x
    a = np.arcsin(light.radius / np.linalg.norm(u, axis=1))
    b = np.arcsin(occ.radii[0] / np.linalg.norm(v, axis=1))
    c = np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.sum(u * v, axis=1))
    exact = cap_fraction(a, b, c)
    errs = [np.max(np.abs(REF.density(occ, light, x, samples=n) - exact))
            for n in (16, 256, 16384)]
    assert errs[2] < 2e-3
    assert errs[2] < errs[0]
    assert errs[1] < 0.05


def test_concentric_antumbra_and_hand_cases():
    light = sphere_light([0, 0, 10], 2.0)
    occ = prim("sphere", [0, 0, 5], 0.2)
    a, b = np.arcsin(0.2), np.arcsin(0.2 / 5)
    f = REF.density(occ, light, [[0.0, 0, 0]], samples=16384)[0]
    assert f == pytest.approx((1 - np.cos(b)) / (1 - np.cos(a)), abs=2e-3)   # ~ (b / a)^2
    # inside: read on the surface (models/surface.py): lit side lit, far side umbra
    assert REF.density(occ, light, [[0.0, 0, 5.1]], samples=16)[0] == 0.0
    assert REF.density(occ, light, [[0.0, 0, 4.9]], samples=16)[0] == 1.0
    beyond = prim("sphere", [0, 0, 14], 1.0)
    assert REF.density(beyond, light, [[0.0, 0, 0]], samples=256)[0] == 0.0     # beyond the light
    sun = sun_light([0, 0, -1], 0.0)
    assert REF.density(occ, sun, [[0.0, 0, 0], [0.3, 0, 0]], samples=4).tolist() == [1.0, 0.0]


def test_deterministic_and_chunk_independent():
    light = sphere_light([0.5, 0, 9], 1.5)
    p = prim("triangle", [[-1, -1, 3], [1.5, -0.8, 3.5], [0, 1.2, 2.6]], [0.1, 0.3, 0.2])
    x = np.stack([np.linspace(-3, 3, 50), np.zeros(50), np.zeros(50)], axis=1)
    f1 = REF.density(p, light, x, samples=64)
    f2 = REF.density(p, light, x, samples=64)
    f3 = REF.density(p, light, x[::7], samples=64)
    assert np.array_equal(f1, f2) and np.array_equal(f1[::7], f3)


def test_joint_union_lies_between_max_and_sum():
    light = sphere_light([0, 0, 10], 1.0)
    a = prim("sphere", [-1.05, 0, 5], 1.0)
    b = prim("sphere", [1.05, 0, 5], 1.0)
    x = np.stack([np.linspace(-3, 3, 41), np.zeros(41), np.zeros(41)], axis=1)
    fa = REF.density(a, light, x, samples=1024)
    fb = REF.density(b, light, x, samples=1024)
    fj = REF.joint_density([a, b], light, x, samples=1024)
    assert np.all(fj >= np.maximum(fa, fb) - 1e-12)
    assert np.all(fj <= np.minimum(fa + fb, 1.0) + 1e-12)
    assert np.max(fj - np.maximum(fa, fb)) > 0.1          # side by side: closer to the sum


def test_blend_isosurface_of_a_lone_primitive_is_its_shape():
    light = sphere_light([0, 0, 10], 1.0)
    p = prim("segment", [[-1, 0, 4], [1, 0.3, 4]], [0.4, 0.4], group="g")
    x = np.stack([np.zeros(31), np.linspace(-2.5, 2.5, 31), np.zeros(31)], axis=1)
    hard = REF.joint_density([p], light, x, samples=256, blend=None)
    soft = REF.joint_density([p], light, x, samples=256, blend="sum")
    assert np.max(np.abs(hard - soft)) < 0.02


def test_blend_of_two_balls_shadows_more_than_their_union():
    light = sphere_light([0, 0, 10], 0.5)
    a = prim("sphere", [-0.55, 0, 5], 0.5)
    b = prim("sphere", [0.55, 0, 5], 0.5)
    x = np.stack([np.linspace(-1, 1, 21), np.zeros(21), np.zeros(21)], axis=1)
    union = REF.joint_density([a, b], light, x, samples=256)
    for blend in ("sum", "smooth"):
        blended = REF.joint_density([a, b], light, x, samples=256, blend=blend)
        assert np.all(blended >= union - 0.02)
    summed = REF.joint_density([a, b], light, x, samples=256, blend="sum")
    assert summed[10] > union[10] + 0.2                  # the blend's neck casts a shadow


def test_area_light_samples_the_real_emitter():
    square = Light("A", "area", position=np.array([0.0, 0, 8]), direction=np.array([0.0, 0, -1]),
                   shape="SQUARE", size=2.0)
    ml = model_light(square)
    big = prim("sphere", [0, 0, 4], 2.0)
    f = REF.density(big, ml, [[0.0, 0, 0], [0.0, 0, 9]], samples=256)
    assert f[0] == 1.0 and f[1] == 0.0                   # covered; behind the emitter: no light
    # far away, a small face-on disk and its equal-area sphere cast the same shadow
    disk = Light("D", "area", position=np.array([0.0, 0, 40]), direction=np.array([0.0, 0, -1]),
                 shape="DISK", size=2.0)
    md = model_light(disk)
    occ = prim("sphere", [0, 0, 20], 0.5)
    x = np.stack([np.linspace(0, 1.5, 16), np.zeros(16), np.zeros(16)], axis=1)
    f_disk = REF.density(occ, md, x, samples=4096)
    f_sphere = REF.density(occ, sphere_light(md.center, md.radius), x, samples=4096)
    assert np.max(np.abs(f_disk - f_sphere)) < 0.02


def test_sun_samples_the_cone_of_directions():
    sun = sun_light([0, 0, -1], np.radians(20))
    occ = prim("sphere", [0, 0, 3], 1.0)
    x = np.array([[0.8, 0, 0]])
    theta = np.radians(10)
    v = occ.points[0] - x[0]
    exact = cap_fraction(theta, np.arcsin(1 / np.linalg.norm(v)),
                         np.arctan2(np.linalg.norm(np.cross([0, 0, 1], v)), v[2]))
    assert REF.density(occ, sun, x, samples=16384)[0] == pytest.approx(exact, abs=3e-3)
