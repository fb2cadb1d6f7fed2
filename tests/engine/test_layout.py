"""The project's layout rules, checked on the source (no bpy needed).

- The engine (softshadow_addon/) imports only numpy, the standard library and itself, and
  importing every engine module never imports bpy.
- The extension's root __init__.py imports no bpy when imported.
- The add-on's modules (operators/) import only Blender's modules, numpy and the standard
  library (anything else only inside ``try: ... except ImportError``), and reach their own
  package by relative imports (Blender imports it as ``bl_ext.<repo>.softshadow``).
- Version differences live only in operators/compat.py.
- Every operators/ module with ``classes`` is in the registry's MODULE_NAMES.
- The launcher is a small executable Python 3 script over the package launcher/ (modules under
  450 lines), both standard library only except launcher/boot.py (it runs inside Blender); the
  zip leaves launcher/ out.
"""

import ast
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ENGINE = REPO / "softshadow_addon"
OPERATORS = REPO / "operators"
STDLIB = set(sys.stdlib_module_names)
# Modules that ship with Blender itself (the add-on may use them at runtime).
BLENDER_MODULES = {"bpy", "mathutils", "bmesh", "bpy_extras", "gpu", "gpu_extras", "addon_utils",
                   "bl_math", "blf", "idprop", "imbuf", "aud", "bl_ui", "bpy_types", "bl_operators"}
GUARDS = {"ImportError", "ModuleNotFoundError", "Exception"}


def _sources(root: Path):
    return sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)


def _imports(path: Path, *, skip_guarded: bool):
    """(top-level module, level, line) for each import; ``level`` > 0 for relative imports.

    With ``skip_guarded``, imports inside ``try`` blocks that catch ImportError are left out
    (optional dependencies)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []

    def guarded(node: ast.Try) -> bool:
        for handler in node.handlers:
            if handler.type is None:
                return True
            names = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
            if any(isinstance(n, ast.Name) and n.id in GUARDS for n in names):
                return True
        return False

    def visit(node, in_guard: bool):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append((alias.name.split(".")[0], 0, node.lineno, in_guard))
        elif isinstance(node, ast.ImportFrom):
            found.append(((node.module or "").split(".")[0], node.level, node.lineno, in_guard))
        if isinstance(node, ast.Try) and guarded(node):
            for child in node.body:
                visit(child, True)
            for child in node.handlers + node.orelse + node.finalbody:
                visit(child, in_guard)
            return
        for child in ast.iter_child_nodes(node):
            visit(child, in_guard)

    visit(tree, False)
    return [(mod, level, line) for mod, level, line, g in found if not (skip_guarded and g)]


def _rel(path: Path) -> str:
    return path.relative_to(REPO).as_posix()


def test_engine_imports_only_numpy_and_the_standard_library():
    bad = []
    for path in _sources(ENGINE):
        for mod, level, line in _imports(path, skip_guarded=False):
            if level == 0 and mod not in STDLIB and mod not in {"numpy", "softshadow_addon"}:
                bad.append(f"{_rel(path)}:{line}: imports {mod}")
    assert not bad, "the engine is numpy only:\n" + "\n".join(bad)


def _poisoned_env(tmp_path: Path) -> dict:
    """An environment where ``import bpy`` (or mathutils) fails loudly."""
    poison = tmp_path / "poison"
    poison.mkdir()
    for name in ("bpy", "mathutils", "bmesh"):
        (poison / f"{name}.py").write_text(f"raise ImportError('{name} imported')\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(poison), str(REPO)])
    return env


def test_importing_every_engine_module_never_imports_bpy(tmp_path):
    script = (
        "import importlib, pkgutil, sys\n"
        "import softshadow_addon as pkg\n"
        "names = [m.name for m in pkgutil.walk_packages(pkg.__path__, 'softshadow_addon.')]\n"
        "for name in names:\n"
        "    if not name.endswith('__main__'):\n"
        "        importlib.import_module(name)\n"
        "bad = [m for m in ('bpy', 'mathutils', 'bmesh') if m in sys.modules]\n"
        "assert not bad, bad\n"
        "print(len(names))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], env=_poisoned_env(tmp_path),
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout.split()[-1]) >= 1


def test_extension_root_imports_no_bpy(tmp_path):
    links = tmp_path / "pkg"
    links.mkdir()
    (links / "softshadow").symlink_to(REPO, target_is_directory=True)
    env = _poisoned_env(tmp_path)
    env["PYTHONPATH"] = os.pathsep.join([env["PYTHONPATH"], str(links)])
    script = ("import sys, softshadow\n"
              "assert callable(softshadow.register) and callable(softshadow.unregister)\n"
              "assert 'bpy' not in sys.modules\n")
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


def test_addon_modules_import_only_what_blender_ships():
    allowed = STDLIB | BLENDER_MODULES | {"numpy"}
    bad = []
    for path in _sources(OPERATORS) + [REPO / "__init__.py"]:
        for mod, level, line in _imports(path, skip_guarded=True):
            if level == 0 and mod not in allowed:
                bad.append(f"{_rel(path)}:{line}: imports {mod}")
    assert not bad, ("the add-on runs on what Blender ships (bpy, mathutils, numpy, the "
                     "standard library); guard optional imports with try/except ImportError:\n"
                     + "\n".join(bad))


def test_addon_modules_reach_their_package_relatively():
    own = {"softshadow", "softshadow_addon", "operators", "bl_ext"}
    bad = []
    for path in _sources(OPERATORS) + [REPO / "__init__.py"]:
        for mod, level, line in _imports(path, skip_guarded=False):
            if level == 0 and mod in own:
                bad.append(f"{_rel(path)}:{line}: absolute import of {mod}")
    assert not bad, ("use relative imports (from ..softshadow_addon import ...): Blender "
                     "imports the package as bl_ext.<repo>.softshadow\n" + "\n".join(bad))


# Comparing versions (bpy.app.version; reporting bpy.app.version_string is fine) or naming a
# version-specific engine id.
VERSION_MARKERS = (re.compile(r"bpy\.app\.version\b"), re.compile(r"\bBLENDER_EEVEE_NEXT\b"))


def test_version_differences_live_only_in_compat():
    bad = []
    for path in _sources(OPERATORS):
        if path.name == "compat.py":
            continue
        for number, text in enumerate(path.read_text().splitlines(), 1):
            code = text.split("#", 1)[0]
            for marker in VERSION_MARKERS:
                if marker.search(code):
                    bad.append(f"{_rel(path)}:{number}: {text.strip()}")
    assert not bad, ("version differences go in operators/compat.py:\n" + "\n".join(bad))


def _defines_classes(path: Path) -> bool:
    tree = ast.parse(path.read_text())
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else (
            [node.target] if isinstance(node, ast.AnnAssign) else [])
        if any(isinstance(t, ast.Name) and t.id == "classes" for t in targets):
            return True
    return False


def _module_names() -> tuple:
    tree = ast.parse((OPERATORS / "__init__.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "MODULE_NAMES" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError("operators/__init__.py has no MODULE_NAMES")


def test_every_module_with_classes_is_registered():
    names = _module_names()
    missing = [p.stem for p in sorted(OPERATORS.glob("*.py"))
               if p.stem != "__init__" and _defines_classes(p) and p.stem not in names]
    assert not missing, f"operators modules with `classes` not in MODULE_NAMES: {missing}"


LAUNCHER_PACKAGE = REPO / "launcher"
# The one launcher file that runs inside a bpy venv (a program, never imported by the launcher).
BOOT = LAUNCHER_PACKAGE / "boot.py"


def test_launcher_is_an_executable_standard_library_script():
    """./softshadow and launcher/ run before any venv exists: the standard library only (and
    launcher/ itself); launcher/boot.py runs inside a bpy venv: bpy and the add-on too."""
    launcher = REPO / "softshadow"
    assert os.access(launcher, os.X_OK), "./softshadow is not executable"
    assert launcher.read_text().splitlines()[0] == "#!/usr/bin/env python3"
    allowed = {launcher: STDLIB | {"launcher"}, BOOT: STDLIB | {"bpy", "softshadow"}}
    bad = []
    for path in [launcher, *_sources(LAUNCHER_PACKAGE)]:
        for mod, level, line in _imports(path, skip_guarded=True):
            if level == 0 and mod not in allowed.get(path, STDLIB):
                bad.append(f"{_rel(path)}:{line}: imports {mod}")
    assert not bad, "\n".join(bad)


def test_launcher_is_a_small_script_over_small_modules():
    script = len((REPO / "softshadow").read_text().splitlines())
    assert script < 60, f"./softshadow has {script} lines: its work belongs in launcher/"
    assert BOOT.is_file(), "the in-Blender boot is launcher/boot.py"
    big = [f"{_rel(p)}: {n} lines" for p in _sources(LAUNCHER_PACKAGE)
           if (n := len(p.read_text().splitlines())) >= 450]
    assert not big, big


def test_launcher_stays_out_of_the_zip():
    """launcher/ is a developer tool: the manifest's build excludes keep it out of the zip."""
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert "/launcher/" in manifest["build"]["paths_exclude_pattern"]


def test_ci_script_calls_the_readme_test_command():
    ci = (REPO / ".ci" / "run").read_text()
    assert os.access(REPO / ".ci" / "run", os.X_OK)
    assert "./softshadow test" in ci
    readme = REPO / "README.md"
    if not readme.exists():
        pytest.skip("README.md not written yet")
    assert "./softshadow test" in readme.read_text()


def test_manifest_names_the_extension():
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert manifest["id"] == "softshadow"
    assert manifest["blender_version_min"] == "4.2.0"
    assert "files" in manifest["permissions"]
    assert (REPO / "__init__.py").is_file()


# ------------------------------------------------------------------ the layout, stated
# Every source module of the shipped packages and the launcher, by folder. A module added,
# renamed or removed changes this table and docs/architecture.md (which names each one).
LAYOUT = {
    "softshadow_addon": {"__init__", "__main__", "accumulate", "accuracy", "accuracy_normals",
                         "atomic", "bench",
                         "compose", "evaluate", "lights", "planned", "planner", "planner_parts",
                         "points_io",
                         "primitive_columns", "scene", "scene_values", "scene_world", "stages",
                         "tiling", "types", "vectors", "world_accuracy", "world_eval",
                         "world_project"},
    "softshadow_addon/models": {"__init__", "area", "area_columns", "caps", "common", "contract",
                                "exact_tangent", "irradiance", "hull", "hull_bound", "hull_cells",
                                "hull_cover", "hull_kernels", "hull_union", "paper", "physical",
                                "reference", "smooth",
                                "soft_objects", "sphere_columns", "surface", "umbra", "union",
                                "world", "world_sh"},
    "operators": {"__init__", "cli", "cli_commands", "cli_farm", "compat", "compare_operator",
                  "compare_panel", "compositor",
                  "compositor_link", "compositor_operators", "files",
                  "generated", "kinds", "primitives", "properties", "render", "signals", "standins",
                  "ui"},
    "operators/bake": {"__init__", "child", "child_bake", "child_boot", "claims", "frame",
                       "interrupts", "manifest", "modal", "operator", "options", "passes",
                       "pipeline", "records",
                       "state", "subpixel", "workdir", "world_pass"},
    "operators/compare": {"__init__", "commands", "contenders", "coverage", "eevee", "exact",
                          "options",
                          "pictures", "pipeline", "scene", "truth", "world"},
    "operators/export": {"__init__", "checks", "lights", "missing", "primitives", "scene",
                         "world", "world_image"},
    "operators/report": {"__init__", "curves", "font", "metrics", "pictures", "plots", "png",
                         "writer"},
    "launcher": {"__init__", "blender", "boot", "build", "children", "flamenco", "main", "system",
                 "testrun", "venvs"},
}

# The Blender side in layers: a unit (a module or a package of operators/) imports only units
# of lower layers, so data and calls flow one way. cli reaches the commands of layer 7 by name
# (cli.COMMAND_MODULES), the one sanctioned reach upwards.
OPERATOR_LAYERS = (
    {"compat", "kinds", "files", "report",
     "signals"},                                 # no Blender state: shims, tables, files, metrics
    {"render", "export"},                        # passes and EXRs; the scene as the engine's JSON
    {"compositor", "generated", "standins"},     # node groups; generated meshes; stand-ins
    {"compositor_link"},                         # a bake linked into the scene's compositor
    {"bake"},                                    # the bake pipeline and its operator
    {"properties", "primitives", "ui", "compositor_operators",
     "compare_operator"},                        # what the artist sees
    {"cli", "compare_panel"},                    # the parser and checks; the Compare panel
    {"cli_commands", "cli_farm", "compare"},     # its commands
)
MAX_LINES = 450
PLACEHOLDER = re.compile(r"not (written|there) yet|find_spec|\bthe \w+ engineer\b"
                         r"|placeholder", re.IGNORECASE)


def _tracked_sources():
    listed = subprocess.run(["git", "ls-files", "*.py"], cwd=REPO, capture_output=True,
                            text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    paths = [REPO / p for p in listed.stdout.split()]
    return [p for p in paths if p.parts[len(REPO.parts)] != "tests"] + [REPO / "softshadow"]


def test_the_layout_is_the_stated_one():
    found = {}
    for folder in LAYOUT:
        found[folder] = {p.stem for p in (REPO / folder).glob("*.py")}
    assert found == LAYOUT
    packages = {p.parent.relative_to(REPO).as_posix()
                for root in ("softshadow_addon", "operators", "launcher")
                for p in (REPO / root).rglob("__init__.py") if "__pycache__" not in p.parts}
    assert packages == set(LAYOUT), "a package the table does not state"


def test_architecture_doc_names_every_module():
    doc = (REPO / "docs" / "architecture.md").read_text()
    missing = [f"{folder}/{name}.py" for folder, names in LAYOUT.items() for name in names
               if name != "__init__" and f"{name}.py" not in doc and f"{name}/" not in doc]
    assert not missing, f"docs/architecture.md does not name: {missing}"


def test_no_source_file_outside_tests_is_long():
    long = [f"{_rel(p)}: {n} lines" for p in _tracked_sources()
            if (n := len(p.read_text().splitlines())) > MAX_LINES]
    assert not long, f"over {MAX_LINES} lines (cut by job):\n" + "\n".join(long)


def test_no_placeholder_for_unwritten_code_remains():
    bad = [f"{_rel(p)}:{i}: {line.strip()}" for p in _tracked_sources()
           for i, line in enumerate(p.read_text().splitlines(), 1) if PLACEHOLDER.search(line)]
    assert not bad, "\n".join(bad)


def _operator_unit_imports(path: Path) -> set:
    """The operators/ units that ``path`` (a module of operators/) imports, lazily or not."""
    depth = len(path.relative_to(OPERATORS).parts) - 1  # 1 inside a package of operators/
    units = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level - 1 == depth:  # reaches operators/
            units.update([node.module.split(".")[0]] if node.module else
                         [a.name for a in node.names])
    return units


def test_operators_import_one_way_down_the_layers():
    rank = {unit: i for i, layer in enumerate(OPERATOR_LAYERS) for unit in layer}
    units = {p.relative_to(OPERATORS).parts[0].removesuffix(".py")
             for p in _sources(OPERATORS)} - {"__init__"}
    assert units == set(rank), "every operators/ unit has a layer in OPERATOR_LAYERS"
    bad = []
    for path in _sources(OPERATORS):
        unit = path.relative_to(OPERATORS).parts[0].removesuffix(".py")
        if unit == "__init__":
            continue
        for dep in _operator_unit_imports(path) - {unit}:
            if dep in rank and rank[dep] >= rank[unit]:
                bad.append(f"{_rel(path)}: {unit} (layer {rank[unit]}) imports {dep} "
                           f"(layer {rank[dep]})")
    assert not bad, "imports must go down the layers:\n" + "\n".join(bad)


def test_the_engine_never_reaches_the_blender_side():
    bad = [f"{_rel(p)}:{line}" for p in _sources(ENGINE)
           for mod, level, line in _imports(p, skip_guarded=False)
           if mod in {"operators", "launcher", "bpy"}]
    assert not bad, "the engine never imports operators/ or the launcher:\n" + "\n".join(bad)
