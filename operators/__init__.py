"""Everything that touches bpy. One registry of classes for the whole extension.

Each module listed in MODULE_NAMES exposes ``classes`` (registered in order) and may define
``register()`` / ``unregister()`` for extra work (properties, handlers, CLI commands). Modules are
registered in MODULE_NAMES order and unregistered in reverse. If registering fails part way,
what was already registered is unregistered again before the error propagates, so a failed
enable leaves nothing behind; unregistering goes on past a module that fails and re-raises the
first error at the end.
"""

import importlib

MODULE_NAMES = (
    "properties",
    "primitives",
    "generated",
    "bake",
    "compare",
    "compositor_operators",
    "ui",
    "compare_operator",
    "compare_panel",
    "cli",
)


def _modules():
    return [importlib.import_module(f".{name}", __name__) for name in MODULE_NAMES]


def modules():
    """The registered modules of ``operators/``, in registration order."""
    return _modules()


def all_classes():
    """Every class the registry registers, in registration order."""
    return [cls for mod in _modules() for cls in getattr(mod, "classes", ())]


def _unregister_module(mod, classes) -> None:
    import bpy

    if hasattr(mod, "unregister"):
        mod.unregister()
    for cls in reversed(classes):
        if cls.is_registered:
            bpy.utils.unregister_class(cls)


def register():
    import bpy

    done = []  # (module, its classes registered so far)
    try:
        for mod in _modules():
            classes = []
            done.append((mod, classes))
            for cls in getattr(mod, "classes", ()):
                bpy.utils.register_class(cls)
                classes.append(cls)
            if hasattr(mod, "register"):
                mod.register()
    except Exception:
        for mod, classes in reversed(done):
            try:
                _unregister_module(mod, classes)
            except Exception:  # best effort: the first error is the one to report
                pass
        raise


def unregister():
    """Unregister every module, in reverse; one module's error does not stop the others."""
    first_error = None
    for mod in reversed(_modules()):
        try:
            _unregister_module(mod, list(getattr(mod, "classes", ())))
        except Exception as exc:
            first_error = first_error or exc
    if first_error is not None:
        raise first_error
