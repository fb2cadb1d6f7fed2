"""Scene reader: every error names the JSON path and value; round trip; files."""

import copy
import json

import numpy as np
import pytest

from softshadow_addon.scene import SceneError, load_scene, parse_scene, scene_to_dict

BASE = {
    "format": "softshadow-scene", "version": 1,
    "lights": [{"name": "Key", "type": "sphere", "position": [0, 0, 10], "radius": 1.0},
               {"name": "Sun", "type": "sun", "direction": [0.3, 0, -1], "angle": 0.05},
               {"name": "Spot", "type": "spot", "position": [0, 0, 8], "radius": 0.2,
                "direction": [0, 0, -1], "spot_size": 0.8, "energy": 100},
               {"name": "Area", "type": "area", "position": [0, 0, 9], "direction": [0, 0, -1],
                "shape": "RECTANGLE", "size": 1.0, "size_y": 0.5}],
    "primitives": [{"type": "sphere", "center": [0, 0, 5], "radius": 1.0, "group": "blob"},
                   {"type": "segment", "p": [0, 0, 3], "q": [1, 0, 3], "radius_p": 0.3,
                    "radius_q": 0.1},
                   {"type": "triangle", "vertices": [[0, 0, 2], [1, 0, 2], [0, 1, 2]],
                    "radii": [0.1, 0.1, 0.1]},
                   {"type": "sphere", "center": [2, 0, 5], "radius": 0.5}],
    "groups": {"blob": {"blend": "sum"}},
}


def _set(obj, path, value):
    """Set (or with value ... delete) obj at a path of keys and indices."""
    *head, last = path
    for key in head:
        obj = obj[key]
    if value is ...:
        del obj[last]
    else:
        obj[last] = value


# (path to change, new value or ... to delete, exact error message)
CASES = [
    (("primitives", 3, "radius"), -1, "primitives[3].radius: must be > 0, got -1"),
    (("primitives", 3, "radius"), 0, "primitives[3].radius: must be > 0, got 0"),
    (("primitives", 3, "radius"), float("nan"), "primitives[3].radius: must be > 0, got NaN"),
    (("primitives", 3, "radius"), "1", 'primitives[3].radius: must be a number, got "1"'),
    (("primitives", 3, "radius"), True, "primitives[3].radius: must be a number, got true"),
    (("primitives", 3, "radius"), ..., "primitives[3].radius: missing"),
    (("primitives", 0, "center", 1), float("inf"),
     "primitives[0].center[1]: must be finite, got Infinity"),
    (("primitives", 0, "center"), [0, 0], "primitives[0].center: must have 3 items, has 2, "
                                          "got [0, 0]"),
    (("primitives", 0, "center"), 5, "primitives[0].center: must be a list, got 5"),
    (("primitives", 0, "type"), "cube",
     'primitives[0].type: must be one of sphere, segment, triangle, got "cube"'),
    (("primitives", 0, "type"), ..., "primitives[0].type: missing"),
    (("primitives", 0, "group"), "nope",
     'primitives[0].group: unknown group (groups: blob), got "nope"'),
    (("primitives", 1, "radius_q"), -0.5, "primitives[1].radius_q: must be > 0, got -0.5"),
    (("primitives", 1, "q"), ..., "primitives[1].q: missing"),
    (("primitives", 2, "vertices"), [[0, 0, 2], [1, 0, 2]],
     "primitives[2].vertices: must have 3 items, has 2, got [[0, 0, 2], [1, 0, 2]]"),
    (("primitives", 2, "vertices", 2, 0), None, "primitives[2].vertices[2][0]: must be a number, "
                                                "got null"),
    (("primitives", 2, "radii"), [0.1, 0.1], "primitives[2].radii: must have 3 items, has 2, "
                                             "got [0.1, 0.1]"),
    (("primitives", 2, "radii", 1), -2, "primitives[2].radii[1]: must be > 0, got -2"),
    (("primitives", 3, "falloff_radius"), 0.2,
     "primitives[3].falloff_radius: must be >= the radius 0.5, got 0.2"),
    (("primitives", 1, "falloff_radius"), [1.0],
     "primitives[1].falloff_radius: must have 2 items, has 1, got [1.0]"),
    (("primitives", 0), "sphere", 'primitives[0]: must be an object, got "sphere"'),
    (("primitives",), {}, "primitives: must be a list, got {}"),
    (("primitives",), ..., "primitives: missing"),
    (("lights", 0, "type"), "laser",
     'lights[0].type: must be one of sphere, sun, spot, area, got "laser"'),
    (("lights", 0, "position"), ..., "lights[0].position: missing"),
    (("lights", 0, "radius"), -1, "lights[0].radius: must be >= 0, got -1"),
    (("lights", 0, "name"), 3, "lights[0].name: must be a string, got 3"),
    (("lights", 0, "energy"), -5, "lights[0].energy: must be >= 0, got -5"),
    (("lights", 1, "direction"), [0, 0, 0], "lights[1].direction: must be a non-zero vector, "
                                            "got [0, 0, 0]"),
    (("lights", 1, "angle"), 4.0, "lights[1].angle: must be <= pi (radians), got 4.0"),
    (("lights", 2, "spot_size"), 0, "lights[2].spot_size: must be > 0, got 0"),
    (("lights", 2, "direction"), ..., "lights[2].direction: missing"),
    (("lights", 3, "shape"), "TRIANGLE",
     'lights[3].shape: must be one of SQUARE, RECTANGLE, DISK, ELLIPSE, got "TRIANGLE"'),
    (("lights", 3, "size"), ..., "lights[3].size: missing"),
    (("lights",), None, "lights: must be a list, got null"),
    (("groups", "blob", "blend"), "xor", 'groups.blob.blend: must be one of sum, smooth, union, '
                                        'got "xor"'),
    (("groups", "blob"), 1, "groups.blob: must be an object, got 1"),
    (("format",), "other", 'format: must be "softshadow-scene", got "other"'),
    (("format",), ..., "format: missing"),
    (("version",), 3, "version: must be 1 or 2 (the versions this engine reads), got 3"),
    (("version",), True, "version: must be 1 or 2 (the versions this engine reads), got true"),
    (("combine",), "min", 'combine: must be one of max, multiply, got "min"'),
]


@pytest.mark.parametrize("path, value, message", CASES, ids=[m.split(":")[0] + ":" + str(v)[:12]
                                                             for _p, v, m in CASES])
def test_error_names_path_and_value(path, value, message):
    obj = copy.deepcopy(BASE)
    _set(obj, path, value)
    with pytest.raises(SceneError) as info:
        parse_scene(obj)
    assert str(info.value) == message
    assert info.value.path == message.split(": ")[0]
    assert "\n" not in str(info.value)


def test_root_must_be_object():
    with pytest.raises(SceneError, match=r"^scene: must be an object, got \[\]$"):
        parse_scene([])


def test_scene_error_is_value_error():
    assert issubclass(SceneError, ValueError)


def test_defaults_and_extra_keys():
    obj = copy.deepcopy(BASE)
    obj["extra"] = {"anything": [1, 2]}
    obj["lights"][0]["color"] = [1, 1, 1]
    obj["primitives"][0]["material"] = "x"
    obj["groups"]["blob"] = {}
    scene = parse_scene(obj)
    assert scene.combine == "max"
    assert scene.groups["blob"].blend == "sum"
    assert scene.lights[0].energy == 1.0 and scene.lights[2].energy == 100.0
    np.testing.assert_allclose(scene.lights[1].direction, np.array([0.3, 0, -1]) / np.hypot(0.3, 1))
    np.testing.assert_array_equal(scene.primitives[3].falloff_radii, [1.0])
    assert scene.primitives[3].group is None
    assert scene.lights[3].size_y == 0.5 and scene.lights[3].shape == "RECTANGLE"


def test_optional_values_parsed():
    obj = copy.deepcopy(BASE)
    obj["combine"] = "multiply"
    obj["groups"]["soft"] = {"blend": "smooth"}
    obj["primitives"][1]["falloff_radius"] = [0.5, 0.4]
    obj["primitives"][3]["falloff_radius"] = 0.75
    obj["primitives"][3]["group"] = "soft"
    obj["lights"][3]["shape"] = "disk"
    del obj["lights"][3]["size_y"]
    scene = parse_scene(obj)
    assert scene.combine == "multiply"
    np.testing.assert_array_equal(scene.primitives[1].falloff_radii, [0.5, 0.4])
    np.testing.assert_array_equal(scene.primitives[3].falloff_radii, [0.75])
    assert scene.lights[3].shape == "DISK" and scene.lights[3].size_y == 1.0


def test_round_trip():
    obj = copy.deepcopy(BASE)
    obj["combine"] = "multiply"
    scene = parse_scene(obj)
    out = scene_to_dict(scene)
    again = parse_scene(json.loads(json.dumps(out)))
    assert scene_to_dict(again) == out
    assert out["primitives"][1]["p"] == [0.0, 0.0, 3.0]
    assert out["primitives"][0]["group"] == "blob"
    assert out["combine"] == "multiply"


def test_empty_scene_is_valid():
    scene = parse_scene({"format": "softshadow-scene", "version": 1, "lights": [],
                         "primitives": []})
    assert scene.lights == () and scene.primitives == ()


def test_load_scene_reads_file(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(BASE))
    assert len(load_scene(path).primitives) == 4


def test_load_scene_malformed_json_names_file_line_and_column(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"format": "softshadow-scene",\n "version": 1\n "lights": []}')
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value).startswith(f"{path}: invalid JSON at line 3 column 2: ")
    assert info.value.path == str(path)


def test_load_scene_rejects_nan_literal(tmp_path):
    path = tmp_path / "nan.json"
    path.write_text('{"format": "softshadow-scene", "version": 1, "lights": [], '
                    '"primitives": [{"type": "sphere", "center": [0, 0, 0], "radius": NaN}]}')
    with pytest.raises(SceneError, match="invalid JSON"):
        load_scene(path)


def test_load_scene_missing_file(tmp_path):
    path = tmp_path / "none.json"
    with pytest.raises(SceneError, match=r"none\.json: cannot read"):
        load_scene(path)
