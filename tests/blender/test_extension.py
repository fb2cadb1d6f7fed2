"""The built extension: ``./softshadow build`` makes a zip that validates (tags checked), holds
only the add-on, installs into the user repository, enables, leaves nothing registered once
disabled, and whose every command works from the installed copy.

The zip is built with this Blender version's extension CLI (``--blender X.Y``). Install, enable,
disable and the command runs happen in child processes (tests/blender/installed_child.py) with
this same venv's python and fresh user folders: the installed copy is the package
``bl_ext.user_default.softshadow`` and must never meet the checkout copy ``softshadow`` that the
``addon`` fixture registers in this process. The commands are the ones the installed add-on
registers for ``blender -c softshadow`` (asked, not listed here): each prints its ``--help``,
``export-scene`` and (if shipped) ``compare`` run for real at a tiny size, and the engine's
``python -m softshadow_addon accuracy`` runs from the installed folder if it offers it.
"""

import ast
import json
import os
import re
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
DEVELOPER_TOOLS = ("docs/accuracy_tables.py", "docs/scripts", "tests/reliability_table.py",
                   "launcher", "softshadow", "sample_blends/make_samples.py")
SAMPLE = REPO / "sample_blends" / "spheres.blend"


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
    # Every module and data file of the checkout's packages ships (the engine's data, e.g.
    # softshadow_addon/data/*.json, is read by commands the zip offers).
    for package in ("operators", "softshadow_addon"):
        for src in (REPO / package).rglob("*"):
            if src.suffix in PACKAGE_SUFFIXES and "__pycache__" not in src.parts:
                rel = src.relative_to(REPO).as_posix()
                assert rel in names, f"{rel} is missing from the zip"


def test_zip_keeps_out_tests_docs_samples_and_dev_files(built_zip):
    names = _names(built_zip)
    for name in names:
        top = name.split("/", 1)[0]
        assert top not in {"tests", "docs", "sample_blends", "dist", ".ci", ".venv", ".venvs",
                           ".git", "launcher"}, name
        assert name not in {"softshadow", "README.md", "pyproject.toml", "requirements-dev.txt",
                            ".gitignore"}, name
        assert not name.endswith((".blend", ".exr", ".blend1")), name
    # Developer-only tools (table makers, doc scripts, the launcher) stay out.
    for tool in DEVELOPER_TOOLS:
        if (REPO / tool).exists():
            assert not [n for n in names if n == tool or n.startswith(tool + "/")], tool


# The child process (a program file): install, then run the installed copy's commands.
CHILD = Path(__file__).resolve().with_name("installed_child.py")
CHILD_TIMEOUT_S = 900


def _child(*args, cwd):
    proc = subprocess.run([sys.executable, str(CHILD), *map(str, args)], capture_output=True,
                          text=True, timeout=CHILD_TIMEOUT_S, cwd=cwd)
    return proc.returncode, proc.stdout + proc.stderr


@pytest.fixture(scope="session")
def install_report(built_zip, tmp_path_factory):
    """Install the zip into fresh user folders; the report says what was registered when. The
    installed files stay there (``report["installed"]``) for the command runs below."""
    user = tmp_path_factory.mktemp("user")
    report_path = tmp_path_factory.mktemp("install") / "report.json"
    code, output = _child("install", built_zip, user, report_path, cwd=user)
    assert code == 0 and report_path.is_file(), output
    report = json.loads(report_path.read_text())
    report["output"] = output
    report["user"] = str(user)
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


# ------------------------------------------------------------------- the installed copy's commands

@pytest.fixture(scope="session")
def commands_report(install_report, tmp_path_factory):
    """Every command the installed add-on registers, with ``--help``, and one real run of
    ``export-scene`` and of ``compare`` (tiny: 24x18, 8-spp truth, 1 spp, one model, one aa)."""
    out = tmp_path_factory.mktemp("installed-commands")
    plan = [
        ["export-scene", str(SAMPLE), "-o", str(out / "scene.json")],
        ["compare", str(SAMPLE), "-o", str(out / "compare"), "--resolution", "24x18",
         "--reference-spp", "8", "--spp", "1", "--models", "physical", "--aa", "1",
         "--render-samples", "1"],
    ]
    plan_path = out / "plan.json"
    plan_path.write_text(json.dumps(plan))
    report_path = out / "report.json"
    code, output = _child("commands", install_report["user"], plan_path, report_path, cwd=out)
    assert code == 0 and report_path.is_file(), output
    report = json.loads(report_path.read_text())
    report["output"], report["out"] = output, out
    return report


def _run(report, command):
    runs = [r for r in report["runs"] if r["argv"][0] == command]
    assert len(runs) == 1, f"{command} did not run: {report['output']}"
    run = runs[0]
    assert run["code"] == 0, f"{run['argv']}: exit {run['code']}\n{run['stdout']}{run['stderr']}"
    return run


def test_installed_copy_registers_its_blender_command(commands_report):
    assert commands_report["enabled"]
    assert commands_report["cli_ids"] == ["softshadow"], commands_report["output"]
    assert commands_report["cli_module"].startswith(MODULE + "."), commands_report["cli_module"]
    assert {"bake", "export-scene"} <= set(commands_report["subcommands"])


def test_every_registered_command_prints_its_help(commands_report):
    assert set(commands_report["help"]) == set(commands_report["subcommands"])
    for name, run in commands_report["help"].items():
        assert run["code"] == 0, f"{name} --help: exit {run['code']}\n{run['stderr']}"
        assert f"usage: softshadow {name}" in run["stdout"], run["stdout"]
        assert "Traceback" not in run["stderr"], run["stderr"]


def test_registered_commands_read_only_shipped_files(commands_report, install_report):
    """An option's default that is an absolute path (a file the command reads) exists in the
    installed copy: a command whose input the zip leaves out must not be registered."""
    missing = {name: [p for p in paths if not Path(p).exists()]
               for name, paths in commands_report["absolute_defaults"].items()}
    missing = {name: paths for name, paths in missing.items() if paths}
    assert not missing, f"commands of the zip that read files it does not ship: {missing}"


def test_export_scene_runs_from_the_installed_copy(commands_report):
    _run(commands_report, "export-scene")
    scene = json.loads((commands_report["out"] / "scene.json").read_text())
    assert scene["format"] == "softshadow-scene"
    assert scene["lights"] and scene["primitives"]


def test_compare_runs_from_the_installed_copy(commands_report):
    assert "compare" in commands_report["subcommands"]
    _run(commands_report, "compare")
    out = commands_report["out"] / "compare"
    result = json.loads((out / "compare.json").read_text())
    assert result
    assert (out / "report.md").is_file()


def _engine(installed, *args, timeout=900):
    """``python -m softshadow_addon ARGS`` run in the installed folder (its engine, not ours)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "softshadow_addon", *args], cwd=installed,
                          env=env, capture_output=True, text=True, timeout=timeout)


def test_engine_accuracy_works_from_the_installed_copy_or_is_not_offered(install_report,
                                                                           tmp_path):
    installed = Path(install_report["installed"])
    assert (installed / "softshadow_addon" / "__main__.py").is_file(), installed
    usage = _engine(installed, "--help")
    assert usage.returncode == 0, usage.stderr
    offered = re.search(r"\{([^}]*)\}", usage.stdout)
    assert offered, usage.stdout
    if "accuracy" not in offered.group(1).split(","):
        return  # not offered by the installed engine: nothing to run
    table = tmp_path / "accuracy.md"
    proc = _engine(installed, "accuracy", "--quick", "--out", str(table))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert table.read_text().lstrip().startswith("| "), table.read_text()
