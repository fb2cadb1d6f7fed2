"""An equirectangular environment image projected into the world's SH block (issue 15):
softshadow_addon/world_project.py against hand-made images whose SH is known."""

import math

import numpy as np
import pytest

from softshadow_addon import parse_scene, world_project
from softshadow_addon.models import world_sh
from softshadow_addon.scene_world import read_world
from softshadow_addon.world_project import project_coefficients, project_equirect

H, W = 64, 128


def blender_directions(height=H, width=W):
    """Pixel centres' directions written out from Blender's formula (the module docstring),
    row 0 at the bottom: u = 0.5 - atan2(y, x) / 2 pi, v = 0.5 + asin(z) / pi."""
    out = np.empty((height, width, 3))
    for j in range(height):
        elevation = ((j + 0.5) / height - 0.5) * math.pi
        for i in range(width):
            phi = (0.5 - (i + 0.5) / width) * 2.0 * math.pi
            out[j, i] = (math.cos(elevation) * math.cos(phi),
                         math.cos(elevation) * math.sin(phi), math.sin(elevation))
    return out


DIRS = blender_directions()


def image_of(function, alpha=False):
    rgb = function(DIRS)
    if alpha:
        return np.concatenate([rgb, np.full((H, W, 1), 0.25)], axis=-1)
    return rgb


def world_of(block):
    return read_world(block)


def test_a_constant_image_is_a_uniform_world():
    radiance = np.array([0.5, 1.0, 2.0])
    result = project_equirect(np.broadcast_to(radiance, (H, W, 3)).copy(), order=3)
    block = result.block
    assert block["version"] == 1 and block["type"] == "sh" and block["order"] == 3
    assert len(block["coefficients"]) == 9 and block["strength"] == 1.0
    c = np.array(block["coefficients"])
    assert c[0] == pytest.approx(radiance * 0.282095 * 4 * math.pi, rel=1e-5)
    assert np.abs(c[1:]).max() < 1e-3 * c[0].max()
    assert not result.negative and result.minimum > 0
    world = world_of(block)
    normals = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [0.6, 0.0, 0.8]], dtype=float)
    lum = float(radiance @ world_sh.LUMA)
    assert world_sh.irradiance(world, normals) == pytest.approx(math.pi * lum, rel=1e-3)
    assert world_sh.radiance(world, normals) == pytest.approx(lum, rel=1e-3)


def test_the_row_weights_are_the_pixels_solid_angles():
    weights = world_project.row_solid_angles(H, W)
    assert weights.sum() * W == pytest.approx(4 * math.pi, rel=1e-12)
    theta = math.pi * (1 - (np.arange(H) + 0.5) / H)       # polar angle, row 0 at the nadir
    exact = (2 * math.pi / W) * (np.cos(theta - math.pi / (2 * H))
                                 - np.cos(theta + math.pi / (2 * H)))
    assert weights == pytest.approx(exact, rel=1e-12)
    assert weights == pytest.approx(weights[0] / math.sin(theta[0]) * np.sin(theta), rel=1e-12)


@pytest.mark.parametrize("order", [2, 3])
def test_a_low_order_function_reprojects_to_its_coefficients(order):
    rng = np.random.default_rng(7)
    known = rng.uniform(-0.3, 0.3, (order * order, 3))
    known[0] = [2.0, 2.5, 3.0]                              # positive everywhere
    image = image_of(lambda w: world_sh.sh_basis(order, w) @ known, alpha=True)
    got = project_coefficients(image, order=order)
    assert got.shape == (order * order, 3)
    assert np.abs(got - known).max() < 2e-3
    result = project_equirect(image, order=order, strength=1.7)
    assert not result.negative and result.block["strength"] == 1.7
    assert np.array(result.block["coefficients"]) == pytest.approx(got)


def test_a_finer_image_reprojects_closer():
    known = np.zeros((9, 3))
    known[0], known[6], known[8] = 2.0, 0.4, -0.3
    errors = []
    for height in (16, 32, 64):
        dirs = blender_directions(height, 2 * height)
        got = project_coefficients(world_sh.sh_basis(3, dirs) @ known, order=3)
        errors.append(np.abs(got - known).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < errors[0] / 8                        # second order in the pixel size


@pytest.mark.parametrize("axis, index, column", [
    ((1, 0, 0), 3, W // 2),          # Y11 = x: the centre column looks along +X
    ((0, 1, 0), 1, W // 4),          # Y1-1 = y: a quarter of the way across, +Y
    ((0, -1, 0), 1, 3 * W // 4),     # three quarters: -Y
])
def test_the_image_centre_looks_along_plus_x(axis, index, column):
    image = np.zeros((H, W, 3))
    image[H // 2 - 2:H // 2 + 2, column - 1:column + 1] = 1.0
    c = project_coefficients(image, order=2)[:, 0]
    lobe = np.array(axis, dtype=float) @ np.array([c[3], c[1], c[2]])
    assert lobe > 0.9 * np.linalg.norm([c[3], c[1], c[2]])


def test_row_zero_is_the_bottom_unless_told_top():
    image = np.zeros((H, W, 3))
    image[:4] = 1.0                                          # the first four rows
    bottom = project_coefficients(image, order=2)[:, 0]
    top = project_coefficients(image, order=2, first_row="top")[:, 0]
    assert bottom[2] < 0 < top[2]                            # Y10 = z: nadir vs zenith
    assert bottom[2] == pytest.approx(-top[2])
    assert project_coefficients(image[::-1], order=2, first_row="top") == pytest.approx(
        project_coefficients(image, order=2))


def test_a_bright_blob_rings_negative_and_the_clamp_is_reported():
    sun = np.array([0.3, -0.4, 0.866])
    sun /= np.linalg.norm(sun)
    blob = np.where((DIRS @ sun) > math.cos(math.radians(3.0)), 5000.0, 0.0)
    image = 0.05 + blob[..., None] * np.array([1.0, 0.9, 0.7])
    result = project_equirect(image, order=3)
    assert result.negative and result.minimum < 0
    world = world_of(result.block)
    assert world_sh.clamps(world)                            # the engine clamps it
    desc = {"format": "softshadow-scene", "version": 2, "lights": [], "primitives": [],
            "world": result.block}
    assert parse_scene(desc).world.type == "sh"
    assert world_sh.radiance(world, -sun[None]).min() >= 0.0


def test_long_images_project_in_chunks_alike(monkeypatch):
    image = image_of(lambda w: 1.0 + np.maximum(w, 0.0) ** 3)
    whole = project_coefficients(image, order=3)
    monkeypatch.setattr(world_project, "CHUNK_PIXELS", 3 * W + 5)
    assert project_coefficients(image, order=3) == pytest.approx(whole, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("image, message", [
    (np.ones((H, W)), r"image: must be an \(H, W, 3\) or \(H, W, 4\) image, got shape \(64, 128\)"),
    (np.ones((H, W, 2)), r"got shape \(64, 128, 2\)"),
    (np.ones((1, W, 3)), r"needs at least 2 x 2 pixels, got 128 x 1"),
    (np.array([["a", "b"]] * 2, dtype=object).reshape(2, 1, 2), r"pixels must be numbers"),
])
def test_bad_shapes_are_refused(image, message):
    with pytest.raises(ValueError, match=message):
        project_equirect(image)


@pytest.mark.parametrize("value, message", [
    (np.nan, r"image: pixel \(row 3, column 5\) channel 1 is nan \(not finite\)"),
    (np.inf, r"pixel \(row 3, column 5\) channel 1 is inf"),
    (-0.5, r"pixel \(row 3, column 5\) channel 1 is -0.5: radiance must be >= 0"),
])
def test_bad_pixels_are_refused_naming_the_pixel(value, message):
    image = np.ones((H, W, 4))
    image[3, 5, 1] = value
    with pytest.raises(ValueError, match=message):
        project_equirect(image)


def test_a_negative_or_nan_alpha_is_ignored():
    image = np.ones((H, W, 4))
    image[..., 3] = np.nan
    assert not project_equirect(image).negative


@pytest.mark.parametrize("kwargs, message", [
    ({"order": 4}, r"order: must be 2 or 3"),
    ({"order": True}, r"order: must be 2 or 3"),
    ({"strength": -1.0}, r"strength: must be a finite number >= 0, got -1.0"),
    ({"strength": float("nan")}, r"strength: must be a finite number >= 0"),
    ({"strength": "1"}, r"strength: must be a finite number >= 0"),
    ({"first_row": "left"}, r"first_row: must be one of bottom, top, got 'left'"),
])
def test_bad_arguments_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        project_equirect(np.ones((H, W, 3)), **kwargs)


def test_float32_and_integer_pixels_project_in_float64():
    image = image_of(lambda w: 1.0 + 0.5 * w)
    f32 = project_coefficients(image.astype(np.float32))
    assert f32.dtype == np.float64
    assert f32 == pytest.approx(project_coefficients(image), rel=1e-6, abs=1e-6)
    ones = project_coefficients(np.ones((H, W, 3), dtype=np.uint8))
    assert ones[0] == pytest.approx(0.282095 * 4 * math.pi, rel=1e-6)
