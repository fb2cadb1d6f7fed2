"""softshadow: soft shadows by function evaluation (van Overveld, Tigges, Wyvill 1999).

The extension's root. Blender imports this package as ``bl_ext.<repo>.softshadow``; everything
that touches bpy lives in ``operators/``, the numpy engine in ``softshadow_addon/``. Importing this
file does not import bpy, so the engine's tests can run without Blender.
"""


def register():
    from . import operators

    operators.register()


def unregister():
    from . import operators

    operators.unregister()
