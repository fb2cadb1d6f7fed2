"""The world as a light (issue 15): the scene's world block, its densities and hard cases."""

import numpy as np
import pytest

from softshadow_addon import SceneError, parse_scene, scene_to_dict
from softshadow_addon.models import world as model
from softshadow_addon.models import world_sh
from softshadow_addon.types import Primitive, World
from softshadow_addon.world_eval import evaluate_world

UNIFORM = {"version": 1, "type": "uniform", "color": [0.8, 0.9, 1.0], "strength": 2.0}
SH = {"version": 1, "type": "sh", "order": 2, "strength": 1.0,
      "coefficients": [[1.0, 1.0, 1.0], [0.1, 0.1, 0.1], [0.6, 0.6, 0.6], [0.2, 0.2, 0.2]]}
#: an SH world whose radiance goes negative below the horizon (ringing of a projection)
NEGATIVE = {"version": 1, "type": "sh", "order": 2, "strength": 1.0,
            "coefficients": [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [1.5, 1.5, 1.5],
                             [0.0, 0.0, 0.0]]}


def scene(prims, world=UNIFORM):
    obj = {"format": "softshadow-scene", "version": 2, "lights": [], "primitives": prims}
    if world is not None:
        obj["world"] = world
    return parse_scene(obj)


def sphere(c, r):
    return {"type": "sphere", "center": list(c), "radius": r}


def floor(k=9, half=2.0):
    g = np.linspace(-half, half, k)
    gx, gy = np.meshgrid(g, g)
    x = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    return x, np.tile([0.0, 0.0, 1.0], (len(x), 1))


# ---- the scene format ----------------------------------------------------------------------

def test_world_block_round_trips():
    for block in (UNIFORM, SH):
        s = scene([], block)
        assert parse_scene(scene_to_dict(s)) == s
        assert parse_scene(scene_to_dict(s)).world == s.world
    assert "world" not in scene_to_dict(scene([], None))


@pytest.mark.parametrize("block, message", [
    ({**UNIFORM, "version": 2}, "world.version: must be 1"),
    ({k: v for k, v in UNIFORM.items() if k != "version"}, "world.version: missing"),
    ({**UNIFORM, "color": [1, -1, 1]}, "world.color[1]: must be >= 0"),
    ({**UNIFORM, "strength": -1}, "world.strength: must be >= 0"),
    ({**UNIFORM, "enabled": 1}, "world.enabled: must be true or false"),
    ({**UNIFORM, "type": "hdri"}, "world.type: must be one of uniform, sh"),
    ({**SH, "order": 4}, "world.order: must be 2 or 3"),
    ({**SH, "order": 3}, "world.coefficients: must have 9 items, has 4"),
    ({**SH, "coefficients": [[1, 1, 1], [0, 0], [0, 0, 0], [0, 0, 0]]},
     "world.coefficients[1]: must have 3 items"),
])
def test_world_block_errors_name_the_path(block, message):
    with pytest.raises(SceneError, match=message.replace("[", r"\[").replace("]", r"\]")):
        scene([], block)


def test_version_one_files_ignore_a_world_key():
    obj = {"format": "softshadow-scene", "version": 1, "lights": [], "primitives": [],
           "world": {"junk": True}}
    assert parse_scene(obj).world is None


# ---- densities -----------------------------------------------------------------------------

def test_sphere_uniform_is_the_form_factor():
    """A sphere straight above a receiver facing it blocks sin^2 a = (R / d)^2 of a uniform sky."""
    x, n = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]])
    f = evaluate_world(scene([sphere((0, 0, 2.0), 0.5)]), x, n).density
    assert f[0] == pytest.approx(0.25 ** 2, rel=1e-12)


def test_sphere_tilted_matches_the_reference():
    x, n = floor(7)
    tilt = np.tile([np.sin(1.2), 0.0, np.cos(1.2)], (len(x), 1))
    prims = scene([sphere((0.4, 0.0, 0.5), 0.4)]).primitives
    world = scene([]).world
    f = model.density(world, prims[0], x, tilt)
    truth = model.reference_density(world, prims, x, tilt, samples=40000)
    assert np.sqrt(np.mean((f - truth) ** 2)) < 0.004


@pytest.mark.parametrize("block", [UNIFORM, SH])
@pytest.mark.parametrize("prim", [
    {"type": "segment", "p": [-0.8, 0.0, 0.6], "q": [0.8, 0.3, 1.0], "radius_p": 0.3,
     "radius_q": 0.15},
    {"type": "triangle", "vertices": [[-0.8, -0.5, 0.7], [0.8, -0.4, 0.9], [0.0, 0.9, 1.2]],
     "radii": [0.1, 0.1, 0.2]},
    sphere((0.3, 0.0, 0.8), 0.5),
])
def test_accuracy_against_monte_carlo(block, prim):
    x, n = floor(9)
    s = scene([prim], block)
    f = evaluate_world(s, x, n).density
    truth = model.reference_density(s.world, s.primitives, x, n, samples=20000)
    assert np.sqrt(np.mean((f - truth) ** 2)) < 0.01


# ---- hard cases ------------------------------------------------------------------------------

def test_receiver_inside_a_primitive_is_fully_shadowed():
    x = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.7]])
    n = np.tile([0.0, 0.0, 1.0], (2, 1))
    for prim in (sphere((0, 0, 1), 0.5),
                 {"type": "segment", "p": [0, 0, 0.5], "q": [0, 0, 1.5], "radius_p": 0.4,
                  "radius_q": 0.4}):
        assert np.all(evaluate_world(scene([prim]), x, n).density == 1.0)


def test_normal_pointing_down_sees_nothing_above():
    x, n = floor(5)
    f = evaluate_world(scene([sphere((0, 0, 1.0), 0.5)]), x, -n).density
    assert np.all(f == 0.0)


def test_primitive_touching_the_receiver():
    """A sphere resting on the floor at the receiver hides its whole hemisphere; nearby
    receivers get less, continuously, never NaN."""
    x = np.array([[0.0, 0.0, 0.0], [1e-9, 0.0, 0.0], [0.05, 0.0, 0.0], [0.5, 0.0, 0.0]])
    n = np.tile([0.0, 0.0, 1.0], (4, 1))
    f = evaluate_world(scene([sphere((0, 0, 0.5), 0.5)]), x, n).density
    assert f[0] == pytest.approx(1.0, abs=1e-9)
    assert np.all(np.isfinite(f)) and np.all(np.diff(f) <= 1e-12) and f[-1] < 0.5


@pytest.mark.parametrize("block, reason", [
    (None, "no world"),
    ({**UNIFORM, "enabled": False}, "disabled"),
    ({**UNIFORM, "color": [0, 0, 0]}, "black"),
    ({**UNIFORM, "strength": 0}, "black"),
    ({**SH, "coefficients": [[-1, -1, -1], [0, 0, 0], [0, 0, 0], [0, 0, 0]]}, "black"),
])
def test_black_or_disabled_world_costs_nothing(block, reason):
    x, n = floor(5)
    for plan in (True, False):
        r = evaluate_world(scene([sphere((0, 0, 1.0), 0.5)], block), x, n, plan=plan)
        assert np.all(r.density == 0.0) and r.stats["evaluations"] == 0
        assert r.stats["skipped"] == reason


def test_negative_sh_radiance_is_clamped():
    world = scene([], NEGATIVE).world
    assert world_sh.clamps(world)
    down = np.array([[0.0, 0.0, -1.0]])
    assert world_sh.radiance(world, down)[0] == 0.0          # 0.28 - 0.73: clamped, not < 0
    # a receiver facing down sees only the clamped (black) lower sky near its pole
    e0 = world_sh.irradiance(world, down)
    assert e0[0] >= 0.0
    x, n = floor(7)
    s = scene([sphere((0.2, 0.0, 0.8), 0.4)], NEGATIVE)
    for normals in (n, -n, np.tile([1.0, 0.0, 0.0], (len(x), 1))):
        f = evaluate_world(s, x, normals).density
        truth = model.reference_density(s.world, s.primitives, x, normals, samples=20000)
        assert np.all((f >= 0) & (f <= 1)) and np.sqrt(np.mean((f - truth) ** 2)) < 0.01


def test_sh_closed_form_irradiance_matches_quadrature():
    world = scene([], SH).world
    n = world_sh.fibonacci_sphere(64)
    dirs = world_sh.fibonacci_sphere(100000)
    quad = np.maximum(n @ dirs.T, 0.0) @ world_sh.radiance(world, dirs) * 4 * np.pi / len(dirs)
    assert np.allclose(world_sh.irradiance(world, n), quad, atol=1e-4)


def test_no_normals_is_refused_and_unusable_rows_get_zero():
    x, n = floor(3)
    s = scene([sphere((0, 0, 1.0), 0.5)])
    with pytest.raises(ValueError, match="normals: the world light needs receiver normals"):
        evaluate_world(s, x, None)
    n = n.copy()
    n[0] = 0.0
    n[1] = np.nan
    x = x.copy()
    x[2] = np.inf
    r = evaluate_world(s, x, n)
    assert np.all(r.density[:3] == 0.0) and r.stats["unusable"] == 3 and r.density[4] > 0


def test_random_scenes_nan_free_in_unit_range_planned_close_to_naive():
    rng = np.random.default_rng(5)
    for _ in range(4):
        prims = [sphere(rng.uniform(-2, 2, 3) * [1, 1, 0.5] + [0, 0, 0.6],
                        float(rng.uniform(0.1, 0.6))) for _ in range(6)]
        prims.append({"type": "segment", "p": list(rng.uniform(-1, 1, 3) + [0, 0, 1]),
                      "q": list(rng.uniform(-1, 1, 3) + [0, 0, 1]), "radius_p": 0.2,
                      "radius_q": 0.1})
        x = rng.uniform(-3, 3, (300, 3)) * [1, 1, 0.3]
        n = rng.normal(size=(300, 3))
        for block in (UNIFORM, SH, NEGATIVE):
            s = scene(prims, block)
            planned = evaluate_world(s, x, n).density
            naive = evaluate_world(s, x, n, plan=False).density
            assert np.all(np.isfinite(planned)) and planned.min() >= 0 and planned.max() <= 1
            # each culled primitive is below 1/512 (test_world_cull.py); 7 primitives at most
            assert np.abs(planned - naive).max() <= 7 / 512


def test_world_type_dataclass_defaults():
    w = World()
    assert w.type == "uniform" and w.enabled and world_sh.is_dark(w)
    prim = Primitive("sphere", np.zeros((1, 3)), np.ones(1), 2 * np.ones(1))
    assert model.bounding_ball(prim)[1] == 1.0


def test_bench_prints_the_world_line(capsys):
    from softshadow_addon.bench import floor_points, world_cost

    ns = world_cost(floor_points(32, 18))
    assert set(ns) == {"sphere light", "world", "world disabled"}
    assert "world disabled" in capsys.readouterr().out
