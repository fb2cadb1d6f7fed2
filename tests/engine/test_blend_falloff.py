"""Which models use the falloff radii (paper section 5) inside blend groups."""

import numpy as np

from softshadow_addon import evaluate, parse_scene
from softshadow_addon.models import MODELS


def _scene(group):
    prims = [{"type": "sphere", "center": [x, 0, 3], "radius": 0.5, "falloff_radius": 1.2}
             for x in (-0.4, 0.4)]
    for p in prims:
        if group:
            p["group"] = "blob"
    return parse_scene({"format": "softshadow-scene", "version": 1,
                        "lights": [{"name": "L", "type": "sphere", "position": [0, 0, 10],
                                    "radius": 1.0}],
                        "primitives": prims,
                        "groups": {"blob": {"blend": "sum"}} if group else {}})


POINTS = np.stack([np.linspace(-3, 3, 61), np.zeros(61), np.zeros(61)], axis=1)


def test_paper_family_widens_the_penumbra_with_the_falloff_radius():
    for name in ("paper", "exact_tangent", "smooth"):
        assert MODELS[name].blend_falloff
        grouped = evaluate(_scene(True), POINTS, model=name)[0]
        alone = np.max([MODELS[name].density(p, _ml(), POINTS) for p in _scene(True).primitives],
                       axis=0)
        assert np.count_nonzero(grouped > 0) > np.count_nonzero(alone > 0)


def test_physical_keeps_its_radii_in_blend_groups():
    assert not MODELS["physical"].blend_falloff
    sc = _scene(True)
    grouped = evaluate(sc, POINTS, model="physical")[0]
    summed = np.clip(sum(MODELS["physical"].density(p, _ml(), POINTS) for p in sc.primitives),
                     0, 1)
    np.testing.assert_allclose(grouped, summed, atol=1e-12)


def _ml():
    from softshadow_addon.lights import model_light

    return model_light(_scene(False).lights[0])
