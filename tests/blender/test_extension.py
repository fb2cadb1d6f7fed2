"""The built extension: ``./softshadow build`` makes a zip that validates (tags checked), holds
only the add-on, installs into the user repository, enables, and leaves nothing registered once
disabled.

The zip is built with this Blender version's extension CLI (``--blender X.Y``). Install, enable
and disable run in a child process with this same venv's python and fresh user folders: the
installed copy is the package ``bl_ext.user_default.softshadow`` and must never meet the checkout
copy ``softshadow`` that the ``addon`` fixture registers in this process.
"""

import ast
import json
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import bpy
import pytest

REPO = Path(__file__).resolve().parents[2]
VERSION = "%d.%d" % bpy.app.version[:2]
MODULE = "bl_ext.user_default.softshadow"
SCRIPTS = Path(bpy.utils.system_resource("SCRIPTS"))
EXT_CLI = SCRIPTS / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
TAGS = SCRIPTS / "modules" / "_bpy_internal" / "extensions" / "tags.py"

# What the zip may hold at its top level, and what it must hold.
ALLOWED_TOP = {"blender_manifest.toml", "__init__.py", "operators", "softshadow_addon", "LICENSE"}
REQUIRED = {"blender_manifest.toml", "__init__.py", "operators/__init__.py"}
PACKAGE_SUFFIXES = {".py", ".json"}


@pytest.fixture(scope="session")
def built_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run(
        [sys.executable, str(REPO / "softshadow"), "build", "--blender", VERSION, "-o", str(out)],
        capture_output=True, text=True, cwd=REPO,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    path = out / f"softshadow-{manifest['version']}.zip"
    assert path.is_file(), proc.stdout
    return path


def _names(zip_path):
    with zipfile.ZipFile(zip_path) as zf:
        return [n for n in zf.namelist() if not n.endswith("/")]


def _valid_addon_tags():
    tree = ast.parse(TAGS.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and node.targets[0].id == "addons":
            return ast.literal_eval(node.value)
    raise AssertionError(f"no `addons` set in {TAGS}")


def test_zip_validates_with_tags_checked(built_zip):
    proc = subprocess.run([sys.executable, str(EXT_CLI), "validate", f"--valid-tags={TAGS}",
                           str(built_zip)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_manifest_fields():
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert manifest["id"] == "softshadow"
    assert manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0"
    assert manifest["permissions"]["files"]
    assert set(manifest["tags"]) <= _valid_addon_tags()


def test_zip_holds_the_addon_and_nothing_else(built_zip):
    names = _names(built_zip)
    assert REQUIRED <= set(names)
    tops = {n.split("/", 1)[0] for n in names}
    assert tops <= ALLOWED_TOP, f"unexpected in the zip: {sorted(tops - ALLOWED_TOP)}"
    for name in names:
        parts = name.split("/")
        assert "__pycache__" not in parts and not name.endswith(".pyc"), name
        if len(parts) > 1:
            assert Path(name).suffix in PACKAGE_SUFFIXES, f"not add-on code: {name}"
    # Every module of the checkout ships.
    for package in ("operators", "softshadow_addon"):
        for src in (REPO / package).rglob("*.py"):
            if "__pycache__" not in src.parts:
                rel = src.relative_to(REPO).as_posix()
                assert rel in names, f"{rel} is missing from the zip"


def test_zip_keeps_out_tests_docs_samples_and_dev_files(built_zip):
    names = _names(built_zip)
    for name in names:
        top = name.split("/", 1)[0]
        assert top not in {"tests", "docs", "sample_blends", "dist", ".ci", ".venv", ".venvs",
                           ".git"}, name
        assert name not in {"softshadow", "README.md", "pyproject.toml", "requirements-dev.txt",
                            ".gitignore"}, name
        assert not name.endswith((".blend", ".exr", ".blend1")), name


# The child: install the zip, enable, record what is registered, disable, record again.
_CHILD = r"""
import json, os, shutil, sys, tempfile
zip_path, report_path = sys.argv[1], sys.argv[2]
user = tempfile.mkdtemp(prefix="softshadow-install-")
for var, sub in (("BLENDER_USER_CONFIG", "config"), ("BLENDER_USER_SCRIPTS", "scripts"),
                 ("BLENDER_USER_EXTENSIONS", "extensions"),
                 ("BLENDER_USER_DATAFILES", "datafiles")):
    os.makedirs(os.path.join(user, sub))
    os.environ[var] = os.path.join(user, sub)
import bpy
import addon_utils

MODULE = "bl_ext.user_default.softshadow"


def snapshot(classes):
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


report = {}
bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                         enable_on_install=True)
registry = sys.modules.get(MODULE + ".operators")
classes = registry.all_classes() if registry else []
report["classes"] = sorted(c.__name__ for c in classes)
report["operators"] = sorted(c.bl_idname for c in classes if hasattr(c, "bl_idname")
                             and issubclass(c, bpy.types.Operator))
report["modules"] = sorted(m.__name__ for m in registry.modules()) if registry else []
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
with open(report_path, "w") as fh:
    json.dump(report, fh)
shutil.rmtree(user, ignore_errors=True)
sys.stdout.flush()
sys.stderr.flush()
os._exit(0)  # bpy's teardown crashes (4.2) or hangs (4.5) at exit: see conftest.py
"""


@pytest.fixture(scope="session")
def install_report(built_zip, tmp_path_factory):
    report_path = tmp_path_factory.mktemp("install") / "report.json"
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(built_zip), str(report_path)],
                          capture_output=True, text=True, timeout=600)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0 and report_path.is_file(), output
    report = json.loads(report_path.read_text())
    report["output"] = output
    return report


def test_install_enables_the_extension(install_report):
    state = install_report["enabled"]
    assert state["enabled"], install_report["output"]
    assert install_report["classes"], "the installed registry lists no classes"
    assert state["registered"] == install_report["classes"]
    assert "Traceback" not in install_report["output"], install_report["output"]


def test_installed_operators_and_settings_exist(install_report):
    state = install_report["enabled"]
    for idname in install_report["operators"]:
        prefix, name = idname.split(".", 1)
        assert prefix == "softshadow", f"operator {idname} is outside the softshadow namespace"
        assert name in state["ops"], f"bpy.ops.{idname} is missing after install"
    if f"{MODULE}.operators.properties" in install_report["modules"]:
        assert install_report["scene_settings"], "Scene.softshadow missing after install"
        assert "Scene.softshadow" in state["id_props"]


def test_disable_leaves_nothing_registered(install_report):
    state = install_report["disabled"]
    assert not state["enabled"]
    assert state["registered"] == []
    assert state["types"] == []
    assert state["ops"] == []
    assert state["id_props"] == []
    assert state["handlers"] == []
    assert state["keymap_items"] == []
    assert "duplicate command" not in install_report["output"], install_report["output"]


def test_enable_again_after_disable(install_report):
    state = install_report["re_enabled"]
    assert state["enabled"]
    assert state["registered"] == install_report["classes"]
    assert state["ops"] == install_report["enabled"]["ops"]
