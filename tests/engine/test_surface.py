"""Receivers inside an occluder are read on its surface (softshadow_addon/models/surface.py).

A render shows a primitive's surface, whose tessellated stand-in lies a little inside the implicit
shape: such pixels must not turn to umbra on the lit side."""

import numpy as np
import pytest

from softshadow_addon.lights import sphere_light, sun_light
from softshadow_addon.models import MODELS
from softshadow_addon.models.hull import point_phi
from softshadow_addon.models.surface import to_surface
from softshadow_addon.types import Primitive

PHYSICAL_MODELS = ("physical", "reference")


def prim(kind, points, radii):
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    return Primitive(kind, points, radii, 2 * radii)


PRIMS = {
    "sphere": prim("sphere", [[0, 0, 0]], [1.0]),
    "segment": prim("segment", [[-1, 0, 0], [1, 0, 0]], [1.0, 0.8]),
    "triangle": prim("triangle", [[-1, -1, 0], [1, -1, 0], [0, 1, 0]], [0.9, 0.9, 0.9]),
}
LIGHTS = {"sphere": sphere_light([0.0, 0.0, 10.0], 1.0), "sun": sun_light([0.0, 0.0, -1.0], 0.2)}


def density(name, pr, light, x):
    return MODELS[name].density(pr, light, np.asarray(x, dtype=np.float64), samples=4096)


@pytest.mark.parametrize("name", PHYSICAL_MODELS)
@pytest.mark.parametrize("kind", sorted(PRIMS))
@pytest.mark.parametrize("light_kind", sorted(LIGHTS))
def test_lit_side_stays_lit_and_far_side_is_umbra(name, kind, light_kind):
    pr, light = PRIMS[kind], LIGHTS[light_kind]
    top = pr.radii.max()
    inside_lit = [[0.0, 0.0, top * 0.97], [0.0, 0.0, top * 0.5]]
    inside_far = [[0.0, 0.0, -top * 0.97], [0.0, 0.0, -top * 0.5]]
    f = density(name, pr, light, inside_lit + inside_far)
    assert np.all(f[:2] <= 1e-9) and np.all(f[2:] >= 1 - 1e-9)


@pytest.mark.parametrize("name", PHYSICAL_MODELS)
@pytest.mark.parametrize("kind", sorted(PRIMS))
def test_continuous_across_the_surface(name, kind):
    """Just inside and just outside a point of the terminator give nearly the same density."""
    pr, light = PRIMS[kind], LIGHTS["sphere"]
    rng = np.random.default_rng(3)
    dirs = rng.normal(size=(40, 3))
    dirs[:, 2] *= 0.3                                   # around the terminator band
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    centre = pr.points.mean(axis=0)
    # march each ray from far out to the surface by bisection on the clearance
    lo, hi = np.zeros(40), np.full(40, 5.0)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        phi = point_phi(pr.type, pr.points[:, None, :] - (centre + mid[:, None] * dirs)[None],
                        pr.radii)
        lo, hi = np.where(phi < 0, mid, lo), np.where(phi < 0, hi, mid)
    eps = 1e-7   # the exact density has an infinite slope at the surface (b -> pi/2)
    outside = density(name, pr, light, centre + (hi + eps)[:, None] * dirs)
    inside = density(name, pr, light, centre + (lo - eps)[:, None] * dirs)
    tol = 0.03 if name == "physical" else 0.05          # reference: sampling noise
    assert np.max(np.abs(outside - inside)) < tol


def test_to_surface_lands_just_outside_and_leaves_outside_points_alone():
    pr = PRIMS["segment"]

    def clearance(y):
        return point_phi(pr.type, pr.points[:, None, :] - y[None], pr.radii)

    x = np.array([[0.0, 0, 0.2], [0.3, 0.1, -0.4], [0.0, 0, 0.0], [5.0, 5, 5]])
    fallback = np.array([0.0, 0.0, 1.0])
    y = to_surface(clearance, x, 1.0, fallback)
    phi = clearance(y)
    assert np.all(phi[:3] > 0) and np.all(phi[:3] < 1e-4)
    assert np.array_equal(y[3], x[3])
    assert np.all(np.isfinite(y))


def test_inside_a_blend_group_is_read_on_the_blended_surface():
    ref = MODELS["reference"]
    a = prim("sphere", [[-0.5, 0, 0]], [1.0])
    b = prim("sphere", [[0.5, 0, 0]], [1.0])
    light = LIGHTS["sphere"]
    x = np.array([[0.0, 0, 0.9], [0.0, 0, -0.9]])      # inside the blend, lit side / far side
    f = ref.joint_density([a, b], light, x, samples=1024, blend="sum")
    assert f[0] <= 1e-9 and f[1] >= 1 - 1e-9
