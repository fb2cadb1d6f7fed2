"""Scene format version 2: the area light's ``tangent`` and ``spread`` (docs/scene_format.md)."""

import copy
import json
import math

import numpy as np
import pytest

from softshadow_addon.lights import model_light
from softshadow_addon.scene import VERSION, SceneError, parse_scene, scene_to_dict
from softshadow_addon.vectors import perpendicular_basis

AREA = {"name": "Panel", "type": "area", "position": [0, 0, 4], "direction": [0, 0.6, -0.8],
        "shape": "RECTANGLE", "size": 2.0, "size_y": 0.5}


def _scene(version=2, **area):
    return parse_scene({"format": "softshadow-scene", "version": version,
                        "lights": [{**AREA, **area}], "primitives": []})


def test_writers_write_version_2_and_both_versions_read():
    assert VERSION == 2
    for version in (1, 2):
        assert scene_to_dict(_scene(version))["version"] == 2


def test_tangent_defaults_to_the_axis_version_1_implied():
    d = np.array(AREA["direction"], dtype=float)
    for version in (1, 2):
        light = _scene(version).lights[0]
        np.testing.assert_allclose(light.tangent, perpendicular_basis(d / np.linalg.norm(d))[0])
        assert light.spread == math.pi


def test_tangent_is_made_unit_and_perpendicular_to_the_direction():
    light = _scene(tangent=[3.0, 1.0, 1.0]).lights[0]
    d = light.direction
    assert abs(float(np.dot(light.tangent, d))) < 1e-15
    assert abs(float(np.linalg.norm(light.tangent)) - 1.0) < 1e-15
    # the emitter's axes follow it: size along the tangent, size_y along direction x tangent
    ml = model_light(light)
    np.testing.assert_allclose(ml.emitter_axes[0], light.tangent)
    np.testing.assert_allclose(ml.emitter_axes[1], np.cross(d, light.tangent))
    np.testing.assert_allclose(ml.emitter_half_sizes, [1.0, 0.25])


def test_round_trip_keeps_the_tangent():
    scene = _scene(tangent=[1.0, 2.0, 0.5])
    out = scene_to_dict(scene)
    again = parse_scene(json.loads(json.dumps(out)))
    np.testing.assert_array_equal(again.lights[0].tangent, scene.lights[0].tangent)
    assert scene_to_dict(again) == out


@pytest.mark.parametrize("key, value, message", [
    ("tangent", [0, 0.6, -0.8], "lights[0].tangent: must be a non-zero vector not parallel to "
                                "direction, got [0, 0.6, -0.8]"),
    ("tangent", [0, 0, 0], "lights[0].tangent: must be a non-zero vector not parallel to "
                           "direction, got [0, 0, 0]"),
    ("tangent", [0, 1], "lights[0].tangent: must have 3 items, has 2, got [0, 1]"),
    ("spread", 1.0, "lights[0].spread: light 'Panel': a spread below pi (180 degrees) is not "
                    "modelled by the engine; use pi, got 1.0"),
    ("spread", 4.0, "lights[0].spread: must be <= pi (radians), got 4.0"),
    ("spread", 0, "lights[0].spread: must be > 0, got 0"),
])
def test_bad_tangent_or_spread_names_the_light_and_field(key, value, message):
    with pytest.raises(SceneError) as err:
        _scene(**{key: value})
    assert str(err.value) == message


def test_spread_of_180_degrees_in_float32_is_pi():
    spread = float(np.float32(math.pi))
    assert spread != math.pi
    assert _scene(spread=spread).lights[0].spread == math.pi


def test_version_1_ignores_the_version_2_keys():
    light = _scene(1, tangent=[0, 0.6, -0.8], spread=0.5).lights[0]   # refused in version 2
    assert light.spread == math.pi


def test_scene_copy_is_unchanged_by_reading():
    obj = {"format": "softshadow-scene", "version": 2, "lights": [copy.deepcopy(AREA)],
           "primitives": []}
    before = copy.deepcopy(obj)
    parse_scene(obj)
    assert obj == before
