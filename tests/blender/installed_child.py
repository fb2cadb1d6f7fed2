"""The child process of tests/blender/test_extension.py: the built zip, installed and used as a
user would, in fresh Blender user folders, never meeting the checkout's copy of the add-on.

    python installed_child.py install ZIP USER REPORT.json
    python installed_child.py commands USER PLAN.json REPORT.json

``install``: install ZIP into the user repository of the user folders under USER
(enable_on_install), record what is registered, disable, record again, enable again, record,
disable. The installed files stay under USER for ``commands``.

``commands``: enable the installed add-on (``bl_ext.user_default.softshadow``), recording the
Blender command-line commands it registers (``bpy.utils.register_cli_command`` is wrapped: the
real one is called, its arguments kept). Ask the installed CLI (the module of the function it
registered) for its subcommands, run each with ``--help``, then each run of PLAN.json (a list of
argument lists) whose subcommand is registered, as ``blender -c softshadow ARGS`` would: the
registered function gets ARGS. REPORT.json is written after every step.

Run with a bpy venv's python. Ends with ``os._exit``: bpy's own teardown at exit can crash (4.2)
or hang (4.5), see conftest.py.
"""

import argparse
import contextlib
import importlib
import io
import json
import os
import sys

MODULE = "bl_ext.user_default.softshadow"
USER_FOLDERS = (("BLENDER_USER_CONFIG", "config"), ("BLENDER_USER_SCRIPTS", "scripts"),
                ("BLENDER_USER_EXTENSIONS", "extensions"), ("BLENDER_USER_DATAFILES", "datafiles"))


def use_user_folders(user):
    """Blender's user folders under ``user`` (made if missing); call before importing bpy."""
    for var, sub in USER_FOLDERS:
        os.makedirs(os.path.join(user, sub), exist_ok=True)
        os.environ[var] = os.path.join(user, sub)


def blender():
    """(bpy, addon_utils): bpy first, it puts Blender's script modules on sys.path."""
    import bpy

    return bpy, importlib.import_module("addon_utils")


def write(report, path):
    with open(path, "w") as fh:
        json.dump(report, fh, indent=1)


# ------------------------------------------------------------------------------------ install

def snapshot(classes):
    """What of the add-on Blender holds now: classes, types, operators, properties, handlers."""
    import bpy

    id_types = [t for t in (getattr(bpy.types, n) for n in dir(bpy.types))
                if isinstance(t, type) and issubclass(t, bpy.types.ID)]
    handlers = []
    for name in dir(bpy.app.handlers):
        funcs = getattr(bpy.app.handlers, name)
        if isinstance(funcs, list):
            handlers += [f"{name}:{getattr(f, '__module__', '')}.{getattr(f, '__name__', f)}"
                         for f in funcs
                         if "softshadow" in (getattr(f, "__module__", None) or "")]
    keymap_items = []
    kc = bpy.context.window_manager.keyconfigs.addon
    if kc is not None:
        for km in kc.keymaps:
            keymap_items += [kmi.idname for kmi in km.keymap_items
                             if kmi.idname.startswith("softshadow.")]
    return {
        "enabled": MODULE in bpy.context.preferences.addons,
        "registered": sorted(c.__name__ for c in classes if c.is_registered),
        "types": sorted(n for n in dir(bpy.types) if n.upper().startswith("SOFTSHADOW")),
        "ops": sorted(dir(bpy.ops.softshadow)),
        "id_props": sorted(f"{t.__name__}.softshadow" for t in id_types
                           if "softshadow" in t.bl_rna.properties),
        "handlers": handlers,
        "keymap_items": keymap_items,
    }


def install(zip_path, user, report_path):
    use_user_folders(user)
    bpy, addon_utils = blender()

    report = {}
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                             enable_on_install=True)
    registry = sys.modules.get(MODULE + ".operators")
    classes = registry.all_classes() if registry else []
    report["classes"] = sorted(c.__name__ for c in classes)
    report["operators"] = sorted(c.bl_idname for c in classes if hasattr(c, "bl_idname")
                                 and issubclass(c, bpy.types.Operator))
    report["modules"] = sorted(m.__name__ for m in registry.modules()) if registry else []
    report["installed"] = os.path.dirname(sys.modules[MODULE].__file__) if registry else None
    report["enabled"] = snapshot(classes)
    report["scene_settings"] = hasattr(bpy.context.scene, "softshadow")
    addon_utils.disable(MODULE, default_set=True)
    report["disabled"] = snapshot(classes)
    # A CLI command left registered makes Blender warn about a duplicate when one is added again.
    probe = bpy.utils.register_cli_command("softshadow", lambda argv: 0)
    bpy.utils.unregister_cli_command(probe)
    addon_utils.enable(MODULE, default_set=True)
    report["re_enabled"] = snapshot(classes)
    addon_utils.disable(MODULE, default_set=True)
    write(report, report_path)


# ----------------------------------------------------------------------------------- commands

def subcommands(parser):
    """{name: subparser} of an argparse parser's subcommands."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def absolute_defaults(parser):
    """Option defaults of ``parser`` that are absolute paths (files the command reads)."""
    return sorted(a.default for a in parser._actions
                  if isinstance(a.default, str) and os.path.isabs(a.default))


def call(execute, argv):
    """``execute(argv)`` as Blender runs a command: its exit code and what it printed."""
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = execute(list(argv))
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except Exception:  # reported, and the next command still runs
        import traceback

        code = 1
        err.write(traceback.format_exc())
    return {"argv": list(argv), "code": 0 if code is None else int(code),
            "stdout": out.getvalue(), "stderr": err.getvalue()}


def commands(user, plan_path, report_path):
    use_user_folders(user)
    bpy, addon_utils = blender()

    with open(plan_path) as fh:
        plan = json.load(fh)
    if MODULE in bpy.context.preferences.addons:  # enabled from saved preferences: again
        addon_utils.disable(MODULE, default_set=True)
    registered = {}
    real_register = bpy.utils.register_cli_command

    def recording_register(cli_id, execute):
        handle = real_register(cli_id, execute)
        registered[cli_id] = execute
        return handle

    bpy.utils.register_cli_command = recording_register
    try:
        addon_utils.enable(MODULE, default_set=True)
    finally:
        bpy.utils.register_cli_command = real_register
    report = {"cli_ids": sorted(registered), "enabled": MODULE in bpy.context.preferences.addons,
              "help": {}, "runs": [], "absolute_defaults": {}}
    write(report, report_path)
    execute = registered.get("softshadow")
    if execute is None:
        return
    cli = sys.modules[execute.__module__]
    report["cli_module"] = cli.__name__
    parsers = subcommands(cli.build_parser())
    report["subcommands"] = list(parsers)
    for name, sub in parsers.items():
        report["absolute_defaults"][name] = absolute_defaults(sub)
        report["help"][name] = call(execute, [name, "--help"])
        write(report, report_path)
    for argv in plan:
        if argv[0] in parsers:
            report["runs"].append(call(execute, argv))
            write(report, report_path)
    addon_utils.disable(MODULE, default_set=True)
    write(report, report_path)


def main():
    mode, args = sys.argv[1], sys.argv[2:]
    status = 1
    try:
        {"install": install, "commands": commands}[mode](*args)
        status = 0
    except BaseException:
        import traceback

        traceback.print_exc()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)


if __name__ == "__main__":
    main()
