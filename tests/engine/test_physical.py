"""The ``physical`` model: exact cap-cap fractions, agreement with ``reference``, continuity.

Exact values come from an independent 1-D quadrature of the cap intersection (``cap_area``
below: rings about the light's axis, each cut by the occluder's cap in closed form).
"""

import numpy as np
import pytest

from softshadow_addon import accuracy
from softshadow_addon.lights import sphere_light, sun_light
from softshadow_addon.models import MODELS
from softshadow_addon.models.caps import cap_fraction
from softshadow_addon.scene import parse_scene
from softshadow_addon.types import Primitive

pytestmark = pytest.mark.filterwarnings("error")
PHYS = MODELS["physical"]
REF = MODELS["reference"]


def prim(kind, pts, radii, falloff=None):
    pts = np.asarray(pts, float).reshape(-1, 3)
    radii = np.asarray(radii, float).reshape(-1)
    fall = 2 * radii if falloff is None else np.asarray(falloff, float)
    return Primitive(kind, pts, radii, fall, name=kind)


XG, WG = np.polynomial.legendre.leggauss(400)


def cap_area_fraction(a, b, c):
    """Independent: occluded fraction by Gauss-Legendre over the polar angle rho in [0, a],
    split where a ring about the light's axis starts or stops meeting the occluder's cap."""
    cuts = sorted({0.0, a, *[k for k in (abs(b - c), b + c) if 0 < k < a]})
    pieces = list(zip(cuts, cuts[1:], strict=False))
    rho = np.concatenate([0.5 * (hi - lo) * (XG + 1) + lo for lo, hi in pieces])
    w = np.concatenate([0.5 * (hi - lo) * WG for lo, hi in pieces])
    with np.errstate(divide="ignore", invalid="ignore"):
        cosphi = (np.cos(b) - np.cos(rho) * np.cos(c)) / (np.sin(rho) * np.sin(c))
    arc = np.where(np.isfinite(cosphi), 2 * np.arccos(np.clip(cosphi, -1, 1)),
                   np.where(rho < b, 2 * np.pi, 0.0))
    return float(np.sum(w * arc * np.sin(rho)) / (2 * np.pi * (1 - np.cos(a))))


# ---- the cap-cap intersection ---------------------------------------------------------------

def test_concentric_antumbra_is_the_ratio_of_caps():
    a, b = 0.3, 0.1
    expected = (1 - np.cos(b)) / (1 - np.cos(a))          # ~ (b / a)^2 for small caps
    assert cap_fraction(a, b, 0.0) == pytest.approx(expected, rel=1e-12)
    assert cap_fraction(a, b, 0.0) == pytest.approx((b / a) ** 2, rel=0.02)
    assert cap_fraction(0.1, 0.3, 0.05) == 1.0              # light cap inside the occluder's
    assert cap_fraction(0.1, 0.3, 0.4) == 0.0               # disjoint (tangent)
    assert cap_fraction(0.1, 0.3, 0.41) == 0.0


@pytest.mark.parametrize("a,b", [(0.05, 0.2), (0.2, 0.05), (0.3, 0.3), (0.5, 1.2), (1e-3, 0.5),
                                 (0.52, 0.02)])
def test_cap_fraction_matches_independent_quadrature(a, b):
    for c in np.linspace(abs(a - b) + 1e-3, a + b - 1e-3, 9):
        assert cap_fraction(a, b, c) == pytest.approx(cap_area_fraction(a, b, c), abs=2e-6)


def test_cap_fraction_is_continuous_at_the_branch_borders():
    a, b = 0.2, 0.07
    for c0 in (a + b, a - b):
        cs = c0 + np.array([-1e-9, -1e-12, 0.0, 1e-12, 1e-9])
        f = cap_fraction(a, b, cs)
        assert np.ptp(f) < 1e-4
    # tiny light against a big occluder (straight-edge limit) joins the general form
    b = 0.5
    for a in (0.9e-6 * b, 1.1e-6 * b):
        assert cap_fraction(a, b, b) == pytest.approx(0.5, abs=1e-5)
    assert cap_fraction(0.0, 0.2, 0.1) == 1.0 and cap_fraction(0.0, 0.2, 0.3) == 0.0


def test_sphere_density_is_the_exact_solid_angle_fraction():
    light = sphere_light([0.3, -0.2, 10.0], 1.2)
    occ = prim("sphere", [0, 0, 5], 0.9)
    x = np.array([[0.0, 0, 0], [1.1, 0.2, 0], [1.9, -0.4, 0.5], [2.6, 1.0, 0], [0.2, 2.4, 0]])
    f = PHYS.density(occ, light, x)
    for xi, fi in zip(x, f, strict=True):
        u, v = light.center - xi, occ.points[0] - xi
        a = np.arcsin(light.radius / np.linalg.norm(u))
        b = np.arcsin(occ.radii[0] / np.linalg.norm(v))
        c = np.arctan2(np.linalg.norm(np.cross(u, v)), u @ v)
        assert fi == pytest.approx(cap_area_fraction(a, b, c), abs=1e-3 * 0.01)


def test_sun_sphere_and_hand_cases():
    sun = sun_light([0, 0, -1], np.radians(10))
    occ = prim("sphere", [0, 0, 3], 1.0)
    x = np.array([[0.0, 0, 0], [0.0, 0, 3.5], [0.0, 0, 5.0], [50.0, 0, 0], [0.0, 0, 2.5]])
    f = PHYS.density(occ, sun, x)
    assert f[0] == 1.0          # umbra
    assert f[1] == 0.0          # inside, lit side: read on the surface (models/surface.py)
    assert f[2] == 0.0          # above it: the occluder is behind x
    assert f[3] == 0.0
    assert f[4] == 1.0          # inside, far side: the whole light is behind the tangent plane
    light = sphere_light([0, 0, 5], 0.5)
    beyond = prim("sphere", [0, 0, 10], 1.0)
    assert PHYS.density(beyond, light, [[0.0, 0, 0]])[0] == 0.0   # occluder beyond the light


# ---- agreement with reference ------------------------------------------------------------------

def _configs(kind):
    return [c for c in accuracy.load_configs() if c["kind"] == kind]


@pytest.mark.parametrize("cfg", _configs("model"), ids=lambda c: c["name"])
def test_physical_agrees_with_reference_on_the_fixed_configs(cfg):
    scene = parse_scene(cfg["scene"])
    cfg = dict(cfg, receiver=dict(cfg["receiver"], n=7))
    x = accuracy.receiver_points(cfg)
    ml = accuracy.model_light(scene.lights[0])
    p = scene.primitives[0]
    truth = REF.density(p, ml, x, samples=4096)
    f = PHYS.density(p, ml, x)
    # reference at 4096 stratified samples is itself within ~0.005 of the truth
    tol = 0.01 if p.type == "sphere" else 0.03
    assert np.max(np.abs(f - truth)) <= tol


# ---- continuity ---------------------------------------------------------------------------------

CASES = [
    ("sphere", [[0, 0, 3]], [0.8], sphere_light([0, 0, 8], 1.0)),
    ("segment", [[-2, -0.3, 3], [2, 0.4, 3.4]], [0.2, 0.5], sphere_light([0.5, 0, 9], 1.5)),
    ("segment", [[-2, -0.3, 1.5], [2, 0.4, 3.4]], [0.05, 0.3], sun_light([0.2, 0, -1], 0.6)),
    ("triangle", [[-1, -1, 3], [1.5, -0.8, 3.5], [0, 1.2, 2.6]], [0.1, 0.3, 0.2],
     sphere_light([0, 0, 9], 1.5)),
    ("triangle", [[-1, -1, 2], [1.5, -0.8, 2.5], [0, 1.2, 2.6]], [0.05, 0.05, 0.2],
     sun_light([0.1, 0.2, -1], 1.0)),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[3].kind}")
def test_physical_has_no_jumps_along_a_line(case):
    kind, pts, radii, light = case
    p = prim(kind, pts, radii)
    t = np.linspace(-5, 5, 20001)                         # step 5e-4
    x = np.stack([t, 0.37 * t + 0.1, np.zeros_like(t)], axis=1)
    f = PHYS.density(p, light, x)
    assert np.max(np.abs(np.diff(f))) < 0.01
    assert f.max() > 0.2                                   # the line crosses the shadow


def test_sphere_straddling_the_light_or_behind_x_is_continuous():
    light = sphere_light([0, 0, 5], 1.0)
    # move the occluder from in front of the light through it to beyond it
    z = np.linspace(2.0, 9.0, 7001)
    f = np.array([PHYS.density(prim("sphere", [0.2, 0, zi], 0.6), light, [[0.0, 0, 0]])[0]
                  for zi in z[::10]])
    assert np.max(np.abs(np.diff(f))) < 0.05 and f[0] == 1.0 and f[-1] == 0.0
    # the occluder's centre behind x (below the receiver) but the ball reaching above it
    occ = prim("sphere", [1.0, 0, -0.5], 0.8)
    sun = sun_light([0.6, 0, -1], 0.3)
    t = np.linspace(-0.5, 2.5, 3001)
    x = np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    ok = np.linalg.norm(x - occ.points[0], axis=1) > occ.radii[0]
    f = PHYS.density(occ, sun, x[ok])
    fr = REF.density(occ, sun, x[ok][::50], samples=4096)
    assert np.max(np.abs(f[::50] - fr)) < 0.01


def test_tends_to_the_hard_step_as_the_light_shrinks():
    hard_light = sphere_light([0.2, 0, 8], 1e-9)
    for kind, pts, radii, _light in CASES:
        p = prim(kind, pts, radii)
        t = np.linspace(-4, 4, 401)
        x = np.stack([t, 0.37 * t + 0.1, np.zeros_like(t)], axis=1)
        f = PHYS.density(p, hard_light, x)
        step = REF.density(p, hard_light, x, samples=1)    # one ray to the light = the step
        assert np.mean(f != step) < 0.02                      # differs only at the edge itself


def test_falloff_keeps_the_umbra_and_ends_at_the_falloff_penumbra():
    light = sphere_light([0, 0, 10], 1.0)
    core = prim("segment", [[-1, 0, 4], [1, 0, 4]], [0.3, 0.3], falloff=[0.9, 0.9])
    halo = prim("segment", [[-1, 0, 4], [1, 0, 4]], [0.9, 0.9])
    t = np.linspace(0, 4, 801)
    x = np.stack([np.zeros_like(t), t, np.zeros_like(t)], axis=1)
    f0 = PHYS.density(core, light, x)
    f1 = PHYS.density(core, light, x, falloff=True)
    fh = PHYS.density(halo, light, x)
    assert np.all(f1 >= f0 - 1e-12)
    assert np.all(f1[f0 == 1.0] == 1.0)
    assert np.all(f1[fh == 0.0] == 0.0)
    assert np.max(np.abs(np.diff(f1))) < 0.02


@pytest.mark.parametrize("scale", [1e-6, 1e4])
def test_scale_and_translation_invariance(scale):
    kind, pts, radii, light = CASES[3]
    t = np.linspace(-3, 3, 61)
    x = np.stack([t, 0.37 * t, np.zeros_like(t)], axis=1)
    base = PHYS.density(prim(kind, pts, radii), light, x)
    scaled_light = sphere_light(light.center * scale, light.radius * scale)
    f = PHYS.density(prim(kind, np.asarray(pts) * scale, np.asarray(radii) * scale),
                     scaled_light, x * scale)
    assert np.max(np.abs(f - base)) < 1e-9
    off = np.array([1e5, -1e5, 1e5])
    moved = sphere_light(light.center + off, light.radius)
    f = PHYS.density(prim(kind, np.asarray(pts) + off, radii), moved, x + off)
    assert np.max(np.abs(f - base)) < 1e-6
    f32 = PHYS.density(prim(kind, pts, radii), light, x.astype(np.float32))
    assert np.max(np.abs(f32 - base)) < 1e-4


# ---- the accuracy table -----------------------------------------------------------------------

def test_committed_configs_are_the_default_set():
    assert accuracy.load_configs() == json_roundtrip(accuracy.default_configs())


def test_configs_are_package_data_that_the_extension_ships():
    """``accuracy`` must work from the installed zip: its configurations live inside the engine
    package, and no exclusion of blender_manifest.toml's [build] matches them."""
    import fnmatch
    import tomllib
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    rel = accuracy.CONFIGS.relative_to(repo).as_posix()
    assert rel.startswith("softshadow_addon/") and accuracy.CONFIGS.is_file()
    manifest = tomllib.loads((repo / "blender_manifest.toml").read_text())
    parts = rel.split("/")
    prefixes = ["/" + "/".join(parts[:k]) for k in range(1, len(parts) + 1)]
    for pattern in manifest["build"]["paths_exclude_pattern"]:
        pat = pattern.rstrip("/")
        if pat.startswith("/"):
            assert not any(fnmatch.fnmatch(pre, pat) for pre in prefixes), pattern
        else:
            assert not any(fnmatch.fnmatch(part, pat) for part in parts), pattern


def json_roundtrip(obj):
    import json

    return json.loads(json.dumps(obj))


def test_accuracy_table_on_two_configs():
    cfgs = [c for c in accuracy.load_configs() if c["name"] in ("segment/capsule",
                                                                "combine/separated")]
    for c in cfgs:
        c["receiver"]["n"] = 4
    rows = accuracy.measure(cfgs, truth_samples=256, reference_samples=(16,), timing=False)
    text = accuracy.table(rows)
    assert "| segment/sphere-light | physical |" in text
    assert "| combine separated | physical, sum |" in text
    phys = [r for r in rows if r["model"] == "physical"][0]
    assert phys["max"] < 0.1


def test_no_jump_where_the_segment_points_at_the_light():
    """The cell pattern's orientation falls back to a fixed frame on the line through the light
    parallel to pq; crossing it must not show a step (docs/method.md, "physical")."""
    light = sphere_light([0, 0, 10], 1.5)
    for r in (0.3, 0.05):
        p = prim("segment", [[0, 0, 3], [0, 0, 5]], [r, r])
        t = np.linspace(-0.5, 0.5, 2001)
        x = np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)
        f = PHYS.density(p, light, x)
        assert np.max(np.abs(np.diff(f))) < 0.002
