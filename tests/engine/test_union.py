"""``physical``'s exact union of balls (models/union.py, accumulate.py's exact union).

Against exact identities (one ball is the cap-cap fraction; a ball twice is one ball; a ball
inside another is the larger; caps that do not meet add up; with normals, inclusion-exclusion
of the intersections ``irradiance.weighted_area`` gives in closed form), and against
``reference`` at high sample counts through ``evaluate``: tangent caps, nested, identical,
straddling the horizon, three and four overlapping, planned == naive, no NaN, in [0, 1].
"""

import numpy as np
import pytest

from softshadow_addon import evaluate, parse_scene
from softshadow_addon.models.caps import cap_fraction, one_minus_cos
from softshadow_addon.models.irradiance import cap, cosine_fraction, horizon_cap, weighted_area
from softshadow_addon.models.union import union_fraction

RNG = np.random.default_rng(20261216)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _caps(n, a_range=(0.05, 0.6), b_range=(0.03, 0.5), k=2, spread=0.8):
    """n receivers: a light cap about +z and k occluder caps near it (axes, sin, 1 - cos)."""
    a = RNG.uniform(*a_range, n)
    light = cap(np.tile([0.0, 0.0, 1.0], (n, 1)), np.sin(a), one_minus_cos(np.sin(a)))
    axes = _unit(np.concatenate([RNG.normal(0, spread, (n, k, 2)), np.ones((n, k, 1))], axis=2))
    b = RNG.uniform(*b_range, (n, k))
    return light, (axes, np.sin(b), one_minus_cos(np.sin(b))), a, b


def _normals(n, tilt=1.2):
    t = RNG.uniform(0, tilt, n)
    p = RNG.uniform(0, 2 * np.pi, n)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=1)


def _one(occ, i):
    return tuple(x[:, i] for x in occ)


def test_one_ball_is_the_cap_cap_fraction():
    light, occ, a, b = _caps(400, k=1)
    present = np.ones((400, 1), bool)
    c = np.arccos(np.clip(occ[0][:, 0, 2], -1, 1))
    want = cap_fraction(a, b[:, 0], c)
    assert np.allclose(union_fraction(light, occ, present), want, atol=1e-9)
    n = _normals(400)
    want_n = cosine_fraction(n, light, [_one(occ, 0)])
    assert np.allclose(union_fraction(light, occ, present, n), want_n, atol=1e-9)


def test_normals_match_inclusion_exclusion_of_the_intersections():
    """Two and three caps, the light straddling the horizon for many rows: n . Phi of the union
    against the alternating sum of weighted_area over the subsets (closed form, independent)."""
    for k in (2, 3):
        light, occ, _a, _b = _caps(300, k=k, a_range=(0.2, 0.9))
        n = _normals(300, tilt=1.5)
        got = union_fraction(light, occ, np.ones((300, k), bool), n)
        h = horizon_cap(n)
        den = weighted_area(n, [light, h])
        num = np.zeros(300)
        for mask in range(1, 2 ** k):
            sub = [_one(occ, i) for i in range(k) if mask >> i & 1]
            num += (-1) ** (len(sub) + 1) * weighted_area(n, [light, h] + sub)
        ok = den > 1e-9
        want = np.clip(num[ok] / den[ok], 0, 1)
        assert np.allclose(got[ok], want, atol=1e-9)
        assert np.all(np.isfinite(got)) and np.all((got >= 0) & (got <= 1))


@pytest.mark.parametrize("with_normals", [False, True])
def test_identical_nested_apart_and_tangent_caps(with_normals):
    m = 200
    light, occ, _a, _b = _caps(m, k=1, b_range=(0.05, 0.3))
    n = _normals(m) if with_normals else None
    single = union_fraction(light, occ, np.ones((m, 1), bool), n)
    twice = tuple(np.repeat(x, 2, axis=1) for x in occ)
    assert np.allclose(union_fraction(light, twice, np.ones((m, 2), bool), n), single, atol=1e-9)
    # a smaller cap about the same axis lies inside: the union is the larger cap
    sb = occ[1][:, 0] * 0.5
    inner = (occ[0], sb[:, None], one_minus_cos(sb)[:, None])
    nested = tuple(np.concatenate([x, y], axis=1) for x, y in zip(occ, inner, strict=True))
    assert np.allclose(union_fraction(light, nested, np.ones((m, 2), bool), n), single, atol=1e-9)
    # an absent ball changes nothing
    assert np.allclose(union_fraction(light, nested, np.array([[True, False]] * m), n), single,
                       atol=1e-12)


@pytest.mark.parametrize("with_normals", [False, True])
def test_caps_that_do_not_meet_add_up_also_when_tangent(with_normals):
    """Two caps of radius b on either side of the light's axis, gap 2 g between them (g = 0:
    tangent at the axis): the union is the sum of the two fractions."""
    m = 60
    a = np.full(m, 0.4)
    light = cap(np.tile([0.0, 0, 1], (m, 1)), np.sin(a), one_minus_cos(np.sin(a)))
    b = np.full(m, 0.25)
    g = np.repeat([0.0, 1e-9, 1e-3, 0.05], m // 4)
    t = b + g
    axes = np.stack([np.stack([np.sin(t), 0 * t, np.cos(t)], 1),
                     np.stack([-np.sin(t), 0 * t, np.cos(t)], 1)], axis=1)
    occ = (axes, np.sin(b)[:, None].repeat(2, 1), one_minus_cos(np.sin(b))[:, None].repeat(2, 1))
    n = _normals(m) if with_normals else None
    got = union_fraction(light, occ, np.ones((m, 2), bool), n)
    want = sum(union_fraction(light, tuple(x[:, i:i + 1] for x in occ), np.ones((m, 1), bool), n)
               for i in range(2))
    assert np.allclose(got, want, atol=1e-9)


# ---- through evaluate, against reference -------------------------------------------------

def _scene(spheres, light=None):
    light = light or {"name": "L", "type": "sphere", "position": [0, 0, 6], "radius": 1.5}
    return parse_scene({"format": "softshadow-scene", "version": 2, "lights": [light],
                        "primitives": [{"name": f"s{i}", "type": "sphere", "center": list(c),
                                        "radius": r} for i, (c, r) in enumerate(spheres)]})


CASES = {
    "three overlapping": [((0, 0, 1.2), 0.5), ((0.7, 0.1, 1.5), 0.4), ((0.2, 0.6, 1.0), 0.3)],
    "four overlapping": [((0, 0, 1.2), 0.4), ((0.6, 0.1, 1.5), 0.4), ((0.2, 0.6, 1.0), 0.3),
                         ((-0.5, 0.3, 1.4), 0.35)],
    "identical": [((0.2, 0, 1.2), 0.5), ((0.2, 0, 1.2), 0.5), ((0.9, 0, 1.2), 0.3)],
    "one inside another": [((0, 0, 1.2), 0.6), ((0.1, 0.1, 1.2), 0.3), ((0.8, 0, 1.1), 0.3)],
    "tangent": [((-0.4, 0, 1.2), 0.4), ((0.4, 0, 1.2), 0.4)],
}


def _floor(n, half=1.8):
    xy = np.stack(np.meshgrid(np.linspace(-half, half, n), np.linspace(-half, half, n)), -1)
    return np.concatenate([xy.reshape(-1, 2), np.zeros((n * n, 1))], axis=1)


@pytest.mark.parametrize("name", sorted(CASES))
def test_union_matches_reference_planned_equals_naive(name):
    scene = _scene(CASES[name])
    x = _floor(9)
    normals = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    normals[::4] = [0.5, 0.3, 0.4]          # tilted: part of the light below the horizon
    normals[1::7] = 0.0                     # no usable normal: the solid-angle fraction
    normals[2::11] = np.nan
    for nm in (None, normals):
        planned = evaluate(scene, x, normals=nm)
        naive = evaluate(scene, x, normals=nm, plan=False)
        assert np.array_equal(planned, naive)
        assert np.all(np.isfinite(planned)) and np.all((planned >= 0) & (planned <= 1))
        ref = evaluate(scene, x, model="reference", samples=90000, normals=nm)
        assert np.max(np.abs(planned - ref)) < 1.5e-3, name


def test_half_and_half_gives_the_sum_not_the_max():
    """Two balls each hiding one half of the light (the grazing scene's failure): the union
    hides all of it where max said one half (fails on the old max combine)."""
    scene = _scene([((-0.5, 0, 3.0), 0.5), ((0.5, 0, 3.0), 0.5)],
                   {"name": "L", "type": "sphere", "position": [0, 0, 6], "radius": 1.0})
    x = np.array([[0.0, 0.0, 0.0]])
    for nm in (None, np.array([[0.0, 0.0, 1.0]])):
        got = evaluate(scene, x, normals=nm)[0, 0]
        ref = evaluate(scene, x, model="reference", samples=250000, normals=nm)[0, 0]
        assert abs(got - ref) < 1e-3 and got > 0.7       # max: about 0.39


def test_sun_union_matches_reference():
    scene = _scene(CASES["three overlapping"],
                   {"name": "S", "type": "sun", "direction": [0.1, 0, -1], "angle": 0.5})
    x = _floor(7)
    got = evaluate(scene, x)
    ref = evaluate(scene, x, model="reference", samples=90000)
    assert np.max(np.abs(got - ref)) < 1.5e-3


def test_other_combines_keep_their_rules_and_a_union_group_is_exact():
    """``combine`` "multiply" and a "sum" group fold the per-ball densities as before; a group
    with blend "union" gets the exact union, as the scene's default union does."""
    spheres = CASES["three overlapping"]
    base = _scene(spheres)
    x = _floor(9)
    prims = [{"name": f"s{i}", "type": "sphere", "center": list(c), "radius": r}
             for i, (c, r) in enumerate(spheres)]
    light = {"name": "L", "type": "sphere", "position": [0, 0, 6], "radius": 1.5}

    def scene(combine="max", blend=None):
        ps = [dict(p, group="g") for p in prims] if blend else prims
        return parse_scene({"format": "softshadow-scene", "version": 2, "lights": [light],
                            "primitives": ps, "combine": combine,
                            "groups": {"g": {"blend": blend}} if blend else {}})

    singles = [evaluate(_scene([s]), x)[0] for s in spheres]
    multiply = 1 - np.prod([1 - f for f in singles], axis=0)
    assert np.allclose(evaluate(scene("multiply"), x)[0], multiply, atol=1e-12)
    summed = np.minimum(np.sum(singles, axis=0), 1.0)
    assert np.allclose(evaluate(scene(blend="sum"), x)[0], summed, atol=1e-12)
    exact = evaluate(base, x)[0]
    assert np.allclose(evaluate(scene(blend="union"), x)[0], exact, atol=1e-12)
    assert np.max(exact - np.max(singles, axis=0)) > 0.05       # the union is not the max


def test_small_union_batches_and_slices_give_the_same_values(monkeypatch):
    """Memory is bounded by computing a light's unions a batch at a time, in slices
    (accumulate.UNION_BATCH, UNION_SLICE): the values do not depend on those bounds."""
    from softshadow_addon import accumulate

    scene = _scene(CASES["four overlapping"])
    x = _floor(15)
    normals = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    whole = [evaluate(scene, x, normals=nm, plan=plan)
             for nm in (None, normals) for plan in (True, False)]
    monkeypatch.setattr(accumulate, "UNION_BATCH", 3)
    monkeypatch.setattr(accumulate, "UNION_SLICE", 5)
    small = [evaluate(scene, x, normals=nm, plan=plan)
             for nm in (None, normals) for plan in (True, False)]
    for a, b in zip(whole, small, strict=True):
        assert np.array_equal(a, b)
