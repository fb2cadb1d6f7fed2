import bpy


def test_addon_registers(addon, scene):
    assert addon.operators is not None
    assert scene is bpy.context.scene
