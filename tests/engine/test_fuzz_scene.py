"""Fuzzing: the reader lets only SceneError escape; evaluate never gives NaN or leaves [0, 1]."""

import copy
import json

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softshadow_addon import evaluate, parse_scene, scene_to_dict
from softshadow_addon.models import MODELS
from softshadow_addon.scene import SceneError
from tests.engine.scenes_random import random_scene

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True)
    | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                 max_size=4),
    max_leaves=8,
)


def _paths(obj, prefix=()):
    """Every (path) to a value inside obj."""
    yield prefix
    if isinstance(obj, dict):
        for key, value in obj.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            yield from _paths(value, (*prefix, i))


def _mutate(obj, path, value, delete):
    if not path:
        return value
    target = obj
    for key in path[:-1]:
        target = target[key]
    if delete and isinstance(target, dict):
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return obj


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 50), pick=st.integers(0, 10_000), value=json_values,
       delete=st.booleans())
def test_reader_raises_only_scene_error(seed, pick, value, delete):
    obj = random_scene(seed)
    paths = list(_paths(obj))
    obj = _mutate(copy.deepcopy(obj), paths[pick % len(paths)], value, delete)
    try:
        scene = parse_scene(obj)
    except SceneError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(exc.path)
        return
    again = parse_scene(json.loads(json.dumps(scene_to_dict(scene))))
    assert scene_to_dict(again) == scene_to_dict(scene)


@settings(max_examples=200, deadline=None)
@given(value=json_values)
def test_reader_on_arbitrary_json(value):
    try:
        parse_scene(value)
    except SceneError:
        pass


coords = st.floats(-1e4, 1e4, allow_nan=False) | st.sampled_from([np.nan, np.inf, -np.inf, 0.0])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), model=st.sampled_from(sorted(MODELS)),
       pts=st.lists(st.tuples(coords, coords, coords), min_size=1, max_size=30),
       float32=st.booleans(), plan=st.booleans())
def test_evaluate_is_finite_and_in_unit_interval(seed, model, pts, float32, plan):
    scene = parse_scene(random_scene(seed, max_prims=4))
    points = np.array(pts, dtype=np.float32 if float32 else np.float64)
    out = evaluate(scene, points, model=model, samples=4, plan=plan)
    assert out.shape == (len(scene.lights), len(points)) and out.dtype == np.float64
    assert np.isfinite(out).all() and out.min() >= 0.0 and out.max() <= 1.0
    bad = ~np.isfinite(points.astype(np.float64)).all(axis=1)
    assert not out[:, bad].any()
