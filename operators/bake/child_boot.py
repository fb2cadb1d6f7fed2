"""The program the UI bake's child process runs (``child.py`` starts it; never imported).

    python -P child_boot.py ADDON_DIR bake FILE.blend -o DIR ...            (the bpy module)
    blender -b --python child_boot.py -- ADDON_DIR bake ...                 (real Blender)

Takes the add-on at ``ADDON_DIR`` (the extension's root folder, the one holding its
``__init__.py``): the copy Blender already enabled from there at start-up (real Blender with the
user's preferences, where the add-on is installed), else that folder loaded under the package
name ``softshadow_child`` and registered (the bpy module). Hands the rest of the line to
``operators.cli.main`` and exits with its code (cli.py: 0 done, 1 failure, 2 bad
input, 130 interrupted). SIGINT is Python's KeyboardInterrupt here (the bake then stops after
the current step, keeps its finished frames and exits 130), set once bpy has loaded (bpy 4.5
sets a handler of its own as it loads); one that comes while it loads is acted on then.

The child dies with its parent: the parent holds the one write end of this process's stdin
pipe, and at its end of file (the parent gone, SIGKILL and crashes included) this process
kills itself, so no bake goes on for a Blender that is gone. Standard library only until the
add-on loads; ends with ``os._exit`` (the bpy module's teardown at exit can crash or hang).
"""

import importlib
import importlib.util
import os
import signal
import sys
import threading
import traceback

PACKAGE = "softshadow_child"


def _die_with_parent() -> None:
    """Kill this process once stdin reads end of file (the parent holds its write end)."""
    def wait():
        try:
            while os.read(0, 512):
                pass
        except OSError:
            pass
        os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=wait, name="softshadow-child-parent", daemon=True).start()


def _enabled(addon_dir: str):
    """The name of the package Blender enabled from ``addon_dir`` at start-up, or None."""
    import bpy

    if not hasattr(bpy.types.Scene, "softshadow"):  # registered: its settings exist
        return None
    want = os.path.realpath(os.path.join(addon_dir, "__init__.py"))
    for name, module in list(sys.modules.items()):
        path = getattr(module, "__file__", None)
        if path and os.path.realpath(path) == want:
            return name
    return None


def _load(addon_dir: str):
    """The add-on at ``addon_dir``, enabled (``_enabled``) or imported as PACKAGE and
    registered; returns its cli module."""
    name = _enabled(addon_dir)
    if name is not None:
        return importlib.import_module(f"{name}.operators.cli")
    spec = importlib.util.spec_from_file_location(
        PACKAGE, os.path.join(addon_dir, "__init__.py"), submodule_search_locations=[addon_dir])
    module = importlib.util.module_from_spec(spec)
    sys.modules[PACKAGE] = module
    spec.loader.exec_module(module)
    module.register()
    return importlib.import_module(f"{PACKAGE}.operators.cli")


def main() -> None:
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    held = []  # a SIGINT while bpy and the add-on load is acted on once they have
    signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    _die_with_parent()
    code = 1
    try:
        cli = _load(argv[0])
        signal.signal(signal.SIGINT, signal.default_int_handler)  # after bpy: it sets its own
        if held:
            raise KeyboardInterrupt
        code = int(cli.main(argv[1:]) or 0)
    except KeyboardInterrupt:
        print("softshadow: interrupted", file=sys.stderr, flush=True)
        code = 130
    except BaseException:
        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    main()
