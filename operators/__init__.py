"""Everything that touches bpy. One registry of classes for the whole extension.

Each module listed in MODULES exposes ``classes`` (registered in order) and may define
``register()`` / ``unregister()`` for extra work (properties, handlers, CLI commands).
"""

import importlib

MODULE_NAMES = (
    "properties",
    "primitives",
    "geometry",
    "bake",
    "compare",
    "ui",
    "cli",
)


def _modules():
    out = []
    for name in MODULE_NAMES:
        try:
            out.append(importlib.import_module(f".{name}", __name__))
        except ModuleNotFoundError as exc:  # a module not written yet
            if exc.name != f"{__name__}.{name}":
                raise
    return out


def register():
    import bpy

    for mod in _modules():
        for cls in getattr(mod, "classes", ()):
            bpy.utils.register_class(cls)
        if hasattr(mod, "register"):
            mod.register()


def unregister():
    import bpy

    for mod in reversed(_modules()):
        if hasattr(mod, "unregister"):
            mod.unregister()
        for cls in reversed(getattr(mod, "classes", ())):
            bpy.utils.unregister_class(cls)
