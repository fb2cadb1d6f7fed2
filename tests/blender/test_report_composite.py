"""The bake's composite computed in numpy (``compositor.COMPOSE = "numpy"``, the default) equals
the "Soft Shadows" node group's within 1e-6, EXR and PNG alike, on hand-made arrays."""

import numpy as np


def _arrays(h=36, w=48, lights=2, seed=3):
    rng = np.random.default_rng(seed)
    combined = rng.uniform(0.0, 3.0, (h, w, 4)).astype(np.float32)
    combined[..., 3] = rng.uniform(0.2, 1.0, (h, w))
    out = []
    for i in range(lights):
        contribution = rng.uniform(0.0, 1.5, (h, w, 4)).astype(np.float32)
        density = rng.uniform(0.0, 1.0, (h, w)).astype(np.float32)
        density[: h // 3] = 0.0                       # lit rows
        density[-h // 4:] = 1.0                       # umbra rows
        out.append({"name": f"Lamp {i}", "contribution": contribution, "density": density,
                    "strength": (1.0, 0.6)[i % 2]})
    return combined, out


def test_numpy_composite_equals_the_node_group(addon, scene, tmp_path):
    ops = addon.operators
    combined, lights = _arrays()
    nodes_exr, nodes_png = ops.compositor.composite(scene, tmp_path / "nodes", combined, lights,
                                                    compose="nodes")
    numpy_exr, numpy_png = ops.compositor.composite(scene, tmp_path / "numpy", combined, lights,
                                                    compose="numpy")
    a, b = ops.render.read_exr(nodes_exr), ops.render.read_exr(numpy_exr)
    assert a.shape == b.shape == (36, 48, 4)
    assert np.abs(a - b).max() <= 1e-6
    # the formula itself: image - sum strength x light x density; alpha the image's
    want = combined[..., :3].astype(np.float64) - sum(
        x["strength"] * x["contribution"][..., :3] * x["density"][..., None] for x in lights)
    np.testing.assert_allclose(b[..., :3], want, atol=1e-6)
    np.testing.assert_array_equal(b[..., 3], combined[..., 3])
    pa = ops.render.read_exr(nodes_png)
    pb = ops.render.read_exr(numpy_png)
    assert np.abs(pa - pb).max() <= 1.0 / 255.0 + 1e-6     # the same 8-bit PNG
    assert ops.compositor.COMPOSE == "numpy"                  # the bake's default


def test_a_bake_composed_in_numpy_equals_the_node_group_bake(addon, scene, tmp_path,
                                                              monkeypatch):
    """The same bake (same seed) with the composite in numpy, written in the densities'
    compositor run, and with the node group: composites equal within 1e-6."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "scene_builders", Path(__file__).with_name("scene_builders.py"))
    sb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sb)
    ops = addon.operators
    scene = sb.two_light_scene()
    out = {}
    for how in ("nodes", "numpy"):
        monkeypatch.setattr(ops.compositor, "COMPOSE", how)
        manifest = ops.bake.bake_scene(scene, str(tmp_path / how), engine="CYCLES",
                                       model="physical", render_samples=2)
        entry = manifest["frames"][0]
        out[how] = [ops.render.read_exr(tmp_path / how / entry["composite"][k])
                    for k in ("exr", "png")]
        assert set(entry["timings_s"]) == {"render", "bake", "composite"}
    assert np.abs(out["nodes"][0] - out["numpy"][0]).max() <= 1e-6
    assert np.abs(out["nodes"][1] - out["numpy"][1]).max() <= 1.0 / 255.0 + 1e-6
