"""Numbers too large to compute with (beyond types.MAX_MAGNITUDE) are refused or masked."""

import warnings

import numpy as np
import pytest

from softshadow_addon import SceneError, parse_scene
from softshadow_addon.evaluate import evaluate_detailed
from softshadow_addon.models import MODELS
from softshadow_addon.types import MAX_MAGNITUDE

SCENE = {"format": "softshadow-scene", "version": 1,
         "lights": [{"name": "L", "type": "sphere", "position": [0, 0, 10], "radius": 1.0},
                    {"name": "S", "type": "sun", "direction": [0.3, 0, -1], "angle": 0.1}],
         "primitives": [{"type": "sphere", "center": [0, 0, 0], "radius": 1.0},
                        {"type": "segment", "p": [3, 0, 0], "q": [5, 0, 0], "radius_p": 1,
                         "radius_q": 0.5},
                        {"type": "triangle", "vertices": [[0, 5, 0], [2, 5, 0], [0, 7, 0]],
                         "radii": [0.5, 0.5, 0.5]}]}


def test_reader_refuses_a_coordinate_beyond_the_limit_naming_it():
    bad = {**SCENE, "primitives": [{"type": "sphere", "center": [0, 1e300, 0], "radius": 1}]}
    with pytest.raises(SceneError, match=r"^primitives\[0\]\.center\[1\]: must be within"):
        parse_scene(bad)


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("plan", [True, False])
def test_huge_points_get_zero_without_warnings(model, plan):
    pts = np.array([[1e300, 0, 0], [0, -1e300, 1e300], [2 * MAX_MAGNITUDE, 0, 0],
                    [0.0, 0.0, -5.0], [np.inf, 0, 0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = evaluate_detailed(parse_scene(SCENE), pts, model=model, samples=16, plan=plan)
    assert res.non_finite == 4
    assert np.all(res.densities[:, [0, 1, 2, 4]] == 0.0)
    assert res.densities[0, 3] == 1.0                     # the umbra under the sphere
