"""compare's truth with exact geometry (issue 11 item 4): what Cycles covers of each primitive kind
against the exact hull, on every version; the truth and the bake show the same casters.

Coverage: the caster alone under an orthographic camera looking straight down (96 x 72 pixels,
12 x 9 world units), Cycles Alpha at 64 spp against 8 x 8 stratified exact rays per pixel
(``compare.coverage``). The bounds are stated per kind below; the old 96-point hulls fail them.
"""

import math

import pytest

W, H = 96, 72
SCALE = 12.0           # the ortho camera shows x in [-6, 6], y in [-4.5, 4.5]
PIXEL = SCALE / W      # world units per pixel


def _ortho_scene(scene):
    import bpy

    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = SCALE
    cam.location = (0.0, 0.0, 10.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    data = bpy.data.lights.new("Lamp", "POINT")
    data.energy = 1000.0
    data.shadow_soft_size = 0.3
    data.softshadow.enabled = True
    lamp = bpy.data.objects.new("Lamp", data)
    lamp.location = (3.0, 0.0, 6.0)
    scene.collection.objects.link(lamp)
    scene.render.resolution_x, scene.render.resolution_y = W, H
    scene.render.resolution_percentage = 100
    return scene


def _sphere(scene, center, radius):
    import bpy

    ball = bpy.data.objects.new("Ball", None)
    ball.empty_display_type = "SPHERE"
    ball.empty_display_size = radius
    ball.location = center
    ball.softshadow.kind = "SPHERE"
    scene.collection.objects.link(ball)


def _curve(scene, name, points, kind, cyclic=False):
    """A poly curve primitive: ``points`` [(x, y, z, radius)], bevel 1 (radius = point radius)."""
    import bpy

    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = 1.0
    spline = curve.splines.new("POLY")
    spline.points.add(len(points) - 1)
    for point, (x, y, z, r) in zip(spline.points, points, strict=True):
        point.co = (x, y, z, 1.0)
        point.radius = r
    spline.use_cyclic_u = cyclic
    obj = bpy.data.objects.new(name, curve)
    obj.softshadow.kind = kind
    scene.collection.objects.link(obj)


def _build(scene, kind):
    if kind == "sphere":
        _sphere(scene, (0.3, -0.2, 1.0), 2.0)
    elif kind == "segment":
        _curve(scene, "Rod", [(-3.0, -1.0, 1.0, 1.2), (3.0, 1.5, 1.5, 0.5)], "SEGMENTS")
    elif kind == "segment end-on":    # seen along its axis: the curve alone renders nothing
        _curve(scene, "Post", [(0.5, 0.5, 0.5, 1.5), (0.5, 0.5, 3.0, 1.1)], "SEGMENTS")
    else:
        _curve(scene, "Leaf", [(-3.5, -2.5, 1.0, 0.4), (3.0, -1.5, 1.4, 0.8),
                                (-0.5, 3.0, 0.8, 0.6)], "TRIANGLES", cyclic=True)


# Largest coverage difference allowed, per edge pixel (a perimeter's pixels, roughly): the
# area bias |sum(alpha - exact)| below 0.05 px per edge pixel and sum |alpha - exact| below 0.1
# (the edge pixels' own Monte-Carlo noise at 64 spp). Measured (area bias px / |diff| px):
#   case            5.0.1          4.5.15 and 4.2.23 (the same)
#   sphere          -0.13 / 1.97   -0.11 / 1.61     (area 804 px, ~100 edge px)
#   segment         -0.14 / 2.17   -4.00 / 4.72     (area 881 px; 4.x: no end caps, balls added)
#   segment end-on  -0.33 / 1.20   -0.09 / 1.03     (area 453 px; the curve alone: -453 on 5.0)
#   triangle        +0.13 / 2.63   -0.97 / 2.94     (area 1834 px)
# The 96-point hull of the same ball (the old truth): -25.4 px (below).
ABS_DIFF_PX = {"sphere": 0.05, "segment": 0.05, "triangle": 0.05}  # per edge pixel


@pytest.mark.parametrize("case", ["sphere", "segment", "segment end-on", "triangle"])
def test_exact_geometry_covers_the_exact_hull(addon, scene, tmp_path, case):
    compare = addon.operators.compare
    kind = case.split()[0]
    _build(_ortho_scene(scene), case)
    setup = compare.prepare_scene(scene)
    assert set(setup.geometry) == {kind}
    bias = compare.coverage.geometry_bias(scene, setup, tmp_path, setup.geometry,
                                          log=lambda _t: None)[kind]
    c = bias["coverage"]
    edge_px = max(1.0, 2.0 * math.sqrt(math.pi * c["area_px"]))   # a perimeter's pixels, roughly
    print(case, c, edge_px)
    assert c["area_px"] > 400
    assert abs(c["area_bias_px"]) < ABS_DIFF_PX[kind] * edge_px
    assert c["abs_diff_px"] < 2 * ABS_DIFF_PX[kind] * edge_px
    assert "made_with" in bias and bias["primitives"] >= 1


def test_the_old_96_point_hull_fails_the_sphere_bound(addon, scene, tmp_path):
    """The bound above discriminates: the generated 96-point hull mesh of the same ball (what
    the truth rendered before) covers too little."""
    compare = addon.operators.compare
    _build(_ortho_scene(scene), "sphere")
    setup = compare.prepare_scene(scene)
    generated = addon.operators.generated
    for name in setup.geometry["sphere"]:
        scene.objects[name].hide_render = True
    hull = generated.build_hull_mesh("Hull", setup.description["primitives"])
    import bpy

    obj = bpy.data.objects.new("Hull", hull)
    scene.collection.objects.link(obj)
    prims = compare.coverage.kind_primitives(setup.description)["sphere"]
    origins, dirs = compare.coverage.camera_rays(scene, W, H)
    exact = compare.coverage.exact_coverage(prims, origins, dirs, (H, W))
    c = compare.coverage.bias(compare.coverage.render_alpha(scene, ["Hull"], tmp_path), exact)
    edge_px = 2.0 * math.sqrt(math.pi * c["area_px"])
    print("hull", c)
    assert abs(c["area_bias_px"]) > ABS_DIFF_PX["sphere"] * edge_px


def test_tangent_solid_touches_the_three_balls(addon):
    """The 6 points lie on their balls, and each triple spans a plane tangent to all three
    balls with every ball on the same side (so flat faces there are the hull's own)."""
    import numpy as np

    exact = addon.operators.compare.exact
    c = np.array([(-3.5, -2.5, 1.0), (3.0, -1.5, 1.4), (-0.5, 3.0, 0.8)])
    r = np.array([0.4, 0.8, 0.6])
    pts = exact.triangle_slab(c, r)
    assert pts.shape == (6, 3)
    for side in (pts[:3], pts[3:]):
        np.testing.assert_allclose(np.linalg.norm(side - c, axis=1), r, atol=1e-12)
        n = np.cross(side[1] - side[0], side[2] - side[0])
        n /= np.linalg.norm(n)
        d = (c - side[0]) @ n            # signed distances of the centres to the plane
        assert np.all(d > 0) or np.all(d < 0)
        np.testing.assert_allclose(np.abs(d), r, atol=1e-12)
    # no tangent planes when the radii change faster than the triangle: its edge capsules only
    assert exact.triangle_slab(c, np.array([0.1, 9.0, 0.1])) is None
    assert exact.triangle_slab(np.zeros((3, 3)), r) is None
    # a segment whose bigger ball holds the smaller is that ball alone
    balls, curves = exact.segment_parts((0, 0, 0), 1.0, (0.2, 0, 0), 0.5)
    assert curves == [] and len(balls) == 1 and balls[0][1] == 1.0
