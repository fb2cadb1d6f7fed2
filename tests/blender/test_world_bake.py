"""The bake's world pass (operators/bake/world_pass.py, issue 15), real bpy, tiny renders
(32x24, 4 samples): a floor, one sphere primitive (with a UV-sphere mesh as the mesh it stands
in for), a uniform grey world, ``world_shadows`` on. Cycles and EEVEE: the world density pass
exists, is in [0, 1], dark under the sphere and about 0 far away; the world's own light is not
shadowed by the mesh (its shadow is the baked one); the composite is darker under the sphere
than without the toggle; toggle off (or a black world) gives the bake as without the world;
every setting is restored, also after an error; a refused world node is named; the linked
compositor gives the bake's composite with the world and unlink restores everything."""

import importlib.util
from pathlib import Path

import bmesh
import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

GREY = 0.5
TOLERANCE = 1e-3


@pytest.fixture
def mods(addon):
    from softshadow.operators import bake, compat, compositor_link, render

    return bake, compositor_link, render, compat


def grey_world(scene, grey=GREY):
    """A world of one Background node of colour ``grey`` (strength 1)."""
    world = bpy.data.worlds.new("Grey Sky")
    if world.node_tree is None:  # 4.x: a new world has no nodes yet
        world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (grey, grey, grey, 1)
    scene.world = world
    return world


def world_scene(engine="CYCLES", mesh=False):
    """The floor, a sphere primitive at (0, 0, 1) of radius 0.6 (``mesh``: standing in for a
    UV-sphere mesh there), one soft-shadowed point light, a grey world, world shadows on."""
    from softshadow.operators import compat

    scene = sb.one_light_scene()
    scene.objects["Lamp"].data.energy = 100.0
    grey_world(scene)
    scene.render.engine = compat.render_engine_id(engine)
    scene.softshadow.engine = engine
    scene.softshadow.world_shadows = True
    if mesh:
        add_ball_mesh(scene)
    return scene


def add_ball_mesh(scene):
    """A UV-sphere mesh where the primitive "Ball" is, which the primitive stands in for
    (``shadow_of``): a caster the bake takes out of the render's own shadows."""
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=24, v_segments=12, radius=0.6)
    mesh = bpy.data.meshes.new("BallMesh")
    bm.to_mesh(mesh)
    bm.free()
    ball_mesh = bpy.data.objects.new("BallMesh", mesh)
    ball_mesh.location = (0.0, 0.0, 1.0)
    scene.collection.objects.link(ball_mesh)
    scene.objects["Ball"].softshadow.shadow_of = ball_mesh
    return ball_mesh


def floor_regions(render, out_dir, entry):
    """(under, far): masks of floor pixels within 0.35 of the point under the sphere (seen
    beside the mesh) and beyond 3.5 of it, from the bake's position file."""
    pos = render.read_exr(Path(out_dir) / entry["position"])
    floor = (pos[..., 3] > 0.5) & (np.abs(pos[..., 2]) < 1e-3)
    r = np.hypot(pos[..., 0], pos[..., 1])
    return floor & (r < 0.35), floor & (r > 3.5)


def read(render, out_dir, name):
    return render.read_exr(Path(out_dir) / name)


@pytest.mark.parametrize("engine", ["CYCLES", "EEVEE"])
def test_the_world_pass_darkens_under_the_sphere_only(mods, scene, tmp_path, engine):
    bake, _link, render, _compat = mods
    scene = world_scene(engine)
    before = bake.state_signature(scene)
    manifest = bake.bake_scene(scene, tmp_path / "on", render_samples=4)
    assert bake.state_signature(scene) == before
    assert scene.world.lightgroup == ""
    entry = manifest["frames"][0]
    assert manifest["settings"]["world"] is True
    world = entry["world"]
    assert world["shadow_density"] == "density_world_0001.exr"
    assert world["contribution"] == "world_0001.exr"
    assert world["quantity"] == "world irradiance fraction" and world["normals"] is True
    assert world["strength"] == 1.0 and world["stats"]["skipped"] is None
    assert "World" not in entry["lights"]  # the lights are as before
    density = read(render, tmp_path / "on", world["shadow_density"])[..., 0]
    assert np.isfinite(density).all() and density.min() >= 0.0 and density.max() <= 1.0
    under, far = floor_regions(render, tmp_path / "on", entry)
    assert under.sum() >= 2 and far.sum() >= 20
    assert density[under].min() > 0.2     # 0.36 right under the centre of the ball
    assert density[far].max() < 0.01      # R^2 / d^2 < 0.03 at 3.5, below 0.01 by 4
    sky = read(render, tmp_path / "on", world["contribution"])[..., 0]
    # the composite: darker under the sphere than without the toggle, the same far away
    scene.softshadow.world_shadows = False
    off = bake.bake_scene(scene, tmp_path / "off", render_samples=4)
    assert "world" not in off["settings"] and "world" not in off["frames"][0]
    assert not list((tmp_path / "off").glob("*world*"))
    lit = read(render, tmp_path / "off", off["frames"][0]["composite"]["exr"])[..., 0]
    dark = read(render, tmp_path / "on", entry["composite"]["exr"])[..., 0]
    assert (lit[under] - dark[under]).min() > 0.05
    expected = sky * density
    assert np.abs((lit - dark) - expected)[far].max() < 0.01


@pytest.mark.parametrize("engine", ["CYCLES", "EEVEE"])
def test_the_mesh_a_primitive_stands_in_for_hides_no_sky(mods, scene, tmp_path, engine):
    """visible_shadow = False does not stop a mesh blocking the sky (Cycles); the world pass
    takes it out of the world's occlusion so that its shadow is the baked one only."""
    bake, _link, render, _compat = mods
    scene = world_scene(engine, mesh=True)
    before = bake.state_signature(scene)
    entry = bake.bake_scene(scene, tmp_path / "on", render_samples=4)["frames"][0]
    assert bake.state_signature(scene) == before
    under, far = floor_regions(render, tmp_path / "on", entry)
    sky = read(render, tmp_path / "on", entry["world"]["contribution"])[..., 0]
    # medians: a pixel beside the mesh's edge also holds some of the mesh. Shadowed by the
    # mesh, the floor right under it gets 0.358 of the sky's 0.405 (5.0.1, measured)
    assert abs(np.median(sky[under]) - np.median(sky[far])) < 0.04 * np.median(sky[far])


def test_toggle_off_and_a_black_world_bake_as_without_the_world(mods, scene, tmp_path):
    bake, _link, render, _compat = mods
    scene = world_scene()
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.softshadow.world_shadows = False
    off = bake.bake_scene(scene, tmp_path / "off", render_samples=4)
    scene.softshadow.world_shadows = True
    black = bake.bake_scene(scene, tmp_path / "black", render_samples=4)
    assert black["settings"] == {**off["settings"], "world": True}
    assert black["frames"][0]["world"] == {"skipped": "black"}
    assert sorted(p.name for p in (tmp_path / "black").glob("*.exr")) == sorted(
        p.name for p in (tmp_path / "off").glob("*.exr"))
    for path in (tmp_path / "off").glob("*.exr"):
        assert np.array_equal(render.read_exr(path),
                              render.read_exr(tmp_path / "black" / path.name)), path.name
    assert off["frames"][0]["stats"] == black["frames"][0]["stats"]


def test_every_setting_is_restored_after_an_error(mods, scene, tmp_path, monkeypatch):
    bake, _link, _render, _compat = mods
    from softshadow.operators.bake import world_pass

    scene = world_scene(mesh=True)
    before = bake.state_signature(scene)

    def fail(*_args, **_kwargs):
        raise RuntimeError("injected")

    monkeypatch.setattr(world_pass, "density", fail)
    with pytest.raises(RuntimeError, match="injected"):
        bake.bake_scene(scene, tmp_path / "x", render_samples=1)
    assert bake.state_signature(scene) == before
    assert scene.world.lightgroup == ""
    ball = scene.objects["BallMesh"]
    assert ball.visible_diffuse and ball.visible_glossy and ball.visible_shadow
    assert [lg.name for lg in scene.view_layers[0].lightgroups] == []


def test_a_refused_world_node_is_named_and_nothing_is_written(mods, scene, tmp_path):
    bake, _link, _render, _compat = mods
    scene = world_scene()
    tree = scene.world.node_tree
    sky = tree.nodes.new("ShaderNodeTexSky")
    sky.name = "Daylight"
    tree.links.new(sky.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    before = bake.state_signature(scene)
    with pytest.raises(bake.BakeInputError, match="Daylight"):
        bake.bake_scene(scene, tmp_path / "x", render_samples=1)
    assert not (tmp_path / "x").exists() or not list((tmp_path / "x").iterdir())
    assert bake.state_signature(scene) == before
    scene.softshadow.world_shadows = False  # the toggle off: the world is not read
    bake.bake_scene(scene, tmp_path / "y", render_samples=1)


_lspec = importlib.util.spec_from_file_location(
    "compositor_link_tests", Path(__file__).with_name("test_compositor_link.py"))
lt = importlib.util.module_from_spec(_lspec)
_lspec.loader.exec_module(lt)


@pytest.mark.parametrize("engine", ["CYCLES", "EEVEE"])
def test_the_linked_compositor_takes_the_world_pass_and_unlink_gives_all_back(
        mods, scene, tmp_path, engine):
    bake, link, render, compat = mods
    scene = world_scene(engine, mesh=True)
    manifest = bake.bake_scene(scene, tmp_path / "bake", render_samples=4)
    entry = manifest["frames"][0]
    lt.user_tree(scene, compat)
    before = lt.tree_signature(scene, compat)
    ray_vis = {o.name: tuple(getattr(o, a) for a in ("visible_diffuse", "visible_glossy"))
               for o in scene.objects}
    record = link.link(scene, tmp_path / "bake", bake.read_manifest(tmp_path / "bake"))
    if engine == "CYCLES":
        assert scene.world.lightgroup == "softshadow_link_world"
        assert "softshadow_link_world" in record["lightgroups"]
    assert scene.objects["BallMesh"].visible_diffuse is False  # hides no sky, as baked
    group = bpy.data.node_groups["Soft Shadows"]
    names = {s.name for s in group.interface.items_tree if getattr(s, "in_out", "") == "INPUT"}
    assert {"World Light", "World Density", "World Strength"} <= names
    link.unlink(scene)  # the user's tree, the world's light group, the ray visibilities back
    assert lt.tree_signature(scene, compat) == before
    assert scene.world.lightgroup == ""
    assert {o.name: tuple(getattr(o, a) for a in ("visible_diffuse", "visible_glossy"))
            for o in scene.objects} == ray_vis
    # with no chain of the user's (an empty tree): F12 gives the bake's composite within 1e-3
    tree = compat.scene_compositor(scene)
    for node in list(tree.nodes):
        tree.nodes.remove(node)
    link.link(scene, tmp_path / "bake", bake.read_manifest(tmp_path / "bake"))
    image = lt.f12(scene, render, compat, tmp_path / "plain")[scene.frame_current]
    expected = render.read_exr(tmp_path / "bake" / entry["composite"]["exr"])
    assert np.abs(image - expected).max() <= TOLERANCE
    link.unlink(scene)
    assert scene.world.lightgroup == ""


def test_a_data_pass_bake_writes_the_world_density_and_links_it(mods, scene, tmp_path):
    bake, link, render, compat = mods
    scene = world_scene(mesh=True)
    full = bake.bake_scene(scene, tmp_path / "full", render_samples=4)["frames"][0]
    data = bake.bake_scene(scene, tmp_path / "data", render_samples=4, passes_only=True)
    world = data["frames"][0]["world"]
    assert "contribution" not in world and world["shadow_density"] == "density_world_0001.exr"
    assert np.array_equal(read(render, tmp_path / "data", world["shadow_density"]),
                          read(render, tmp_path / "full", full["world"]["shadow_density"]))
    link.link(scene, tmp_path / "data", bake.read_manifest(tmp_path / "data"))
    scene.cycles.samples = 4  # the full bake's render samples
    image = lt.f12(scene, render, compat, tmp_path / "f12")[scene.frame_current]
    link.unlink(scene)
    expected = render.read_exr(tmp_path / "full" / full["composite"]["exr"])
    assert np.abs(image - expected).max() <= TOLERANCE
