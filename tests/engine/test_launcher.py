"""./softshadow, the launcher: argument routing, summaries, stamps and exit codes.

Loaded as a module from its file (it has no .py suffix). Nothing here installs anything or uses
the network: stamps are checked against fake environments in tmp_path.
"""

import importlib.machinery
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LAUNCHER = REPO / "softshadow"


@pytest.fixture(scope="module")
def launcher():
    loader = importlib.machinery.SourceFileLoader("softshadow_launcher", str(LAUNCHER))
    spec = importlib.util.spec_from_loader("softshadow_launcher", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def run(*args, cwd=REPO):
    return subprocess.run([sys.executable, str(LAUNCHER), *args], capture_output=True,
                          text=True, cwd=cwd)


# ------------------------------------------------------------------------------- arguments

def test_paths_go_only_to_their_runs(launcher):
    engine, blender, other, options = launcher._split_pytest_args(
        ["-x", "tests/engine/test_layout.py::test_manifest_names_the_extension",
         str(REPO / "tests" / "blender"), "-k", "nothing_by_this_name", "-q"])
    assert engine == [str(REPO / "tests/engine/test_layout.py") +
                      "::test_manifest_names_the_extension"]
    assert blender == [str(REPO / "tests" / "blender")]
    assert other == []
    assert options == ["-x", "-k", "nothing_by_this_name", "-q"]


def test_blender_option_is_taken_from_anywhere(launcher):
    assert launcher._take_blender_option(["bake", "f.blend", "--blender", "4.2", "-o", "d"]) == (
        "4.2", ["bake", "f.blend", "-o", "d"])
    assert launcher._take_blender_option(["--blender=4.5", "x"]) == ("4.5", ["x"])
    assert launcher._take_blender_option(["x"]) == ("5.0", ["x"])
    with pytest.raises(launcher.LauncherError, match="needs a version"):
        launcher._take_blender_option(["x", "--blender"])


def test_unknown_blender_version_is_refused(launcher):
    with pytest.raises(launcher.LauncherError, match="3.6"):
        launcher.blender_venv("3.6")
    proc = run("test", "--blender", "3.6")
    assert proc.returncode == 2
    assert "--blender 3.6" in proc.stderr


def test_unknown_command_is_named():
    proc = run("frobnicate")
    assert proc.returncode == 2
    assert "frobnicate" in proc.stderr


def test_signals_become_shell_exit_codes(launcher):
    assert launcher._exit_code(-11) == 139
    assert launcher._exit_code(2) == 2
    assert launcher._exit_code(0) == 0


# ------------------------------------------------------------------------------- summaries

def test_junit_counts(launcher, tmp_path):
    xml = tmp_path / "r.xml"
    xml.write_text('<testsuites><testsuite name="pytest" tests="7" failures="1" errors="1" '
                   'skipped="2"/></testsuites>')
    assert launcher._read_junit(xml) == (3, 2, 2)
    assert launcher._read_junit(tmp_path / "missing.xml") is None


def test_no_test_run_is_a_failure():
    proc = run("test", "--engine-only", "tests/engine/test_layout.py", "-k",
               "nothing_by_this_name")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert proc.stdout.rstrip().splitlines()[-1] == "0 passed, 0 failed, 0 skipped"


def test_summary_line_counts_both_numpy_runs():
    proc = run("test", "--engine-only", "tests/engine/test_layout.py", "-k",
               "manifest_names_the_extension", "-q")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.rstrip().splitlines()
    assert lines[-1] == "2 passed, 0 failed, 0 skipped"
    assert any(line.strip().startswith("engine, numpy 1.26") for line in lines)
    assert any(line.strip().startswith("engine, numpy 2") for line in lines)


def test_selecting_nothing_is_an_error():
    proc = run("test", "--engine-only", "tests/blender")
    assert proc.returncode == 2
    assert "nothing to run" in proc.stderr


# ------------------------------------------------------------------------------- stamps

@pytest.fixture
def fake_repo(launcher, tmp_path, monkeypatch):
    """A repository in tmp_path whose one venv ``fake`` runs this very interpreter."""
    import importlib.metadata as md

    pytest_version = md.version("pytest")
    iniconfig_version = md.version("iniconfig")
    venv = tmp_path / ".venvs" / "fake"
    (venv / "bin").mkdir(parents=True)
    wrapper = venv / "bin" / "python"
    wrapper.write_text(f'#!/bin/sh\nexec "{sys.executable}" "$@"\n')
    wrapper.chmod(0o755)
    requirements = tmp_path / "requirements-dev.txt"
    requirements.write_text(f"# comment\niniconfig=={iniconfig_version}\n")
    monkeypatch.setattr(launcher, "REPO", tmp_path)
    monkeypatch.setattr(launcher, "REQUIREMENTS_DEV", requirements)
    monkeypatch.setattr(launcher, "VENVS",
                        {"fake": (".venvs/fake", (f"pytest=={pytest_version}",))})
    return tmp_path


def test_matching_venv_is_adopted_then_trusted(launcher, fake_repo):
    spec = launcher.venv_spec("fake")
    assert not launcher._stamp_ok("fake", spec)
    assert launcher._mismatches("fake", spec) == []
    launcher.ensure_venv("fake")  # adopts: writes the stamp, installs nothing
    stamp = fake_repo / ".venvs" / "fake" / launcher.STAMP_NAME
    assert json.loads(stamp.read_text())["hash"] == spec["hash"]
    assert launcher._stamp_ok("fake", spec)


def test_comments_do_not_change_the_stamp_but_pins_do(launcher, fake_repo):
    before = launcher.venv_spec("fake")["hash"]
    requirements = fake_repo / "requirements-dev.txt"
    requirements.write_text(requirements.read_text() + "\n# another comment\n")
    assert launcher.venv_spec("fake")["hash"] == before
    requirements.write_text(requirements.read_text() + "no-such-package-here==1.0\n")
    spec = launcher.venv_spec("fake")
    assert spec["hash"] != before
    assert not launcher._stamp_ok("fake", spec)
    assert launcher._mismatches("fake", spec) == ["no-such-package-here==1.0 (have none)"]


def test_missing_requirements_file_is_named(launcher, fake_repo):
    (fake_repo / "requirements-dev.txt").unlink()
    with pytest.raises(launcher.LauncherError, match="requirements-dev.txt"):
        launcher.venv_spec("fake")


def test_every_venv_is_stamped_here(launcher):
    """The checkout's environments carry a matching stamp once any command has run."""
    for name in launcher.VENVS:
        if launcher.venv_python(name).exists():
            stamp = launcher.venv_dir(name) / launcher.STAMP_NAME
            if stamp.exists():
                assert launcher._stamp_ok(name, launcher.venv_spec(name)), name


def test_gl_check_names_debian_packages(launcher):
    missing = launcher.missing_gl_packages()
    assert set(missing) <= {"libegl1", "libegl-mesa0", "libgl1-mesa-dri"}


def test_ci_script_is_valid_bash():
    ci = REPO / ".ci" / "run"
    assert os.access(ci, os.X_OK)
    assert subprocess.run(["bash", "-n", str(ci)]).returncode == 0


def test_missing_bpy_libraries_map_to_debian_packages(launcher, fake_repo, monkeypatch):
    site = fake_repo / ".venvs" / "fake" / "lib" / "python3.11" / "site-packages" / "bpy"
    site.mkdir(parents=True)
    (site / "__init__.so").write_bytes(b"")
    ldd = ("\tlibX11.so.6 => /lib/x86_64-linux-gnu/libX11.so.6 (0x1)\n"
           "\tlibXi.so.6 => not found\n"
           "\tlibxkbcommon.so.0 => not found\n"
           "\tlibweird.so.9 => not found\n")

    class FakeRun:
        def __init__(self, cmd, **kwargs):
            assert cmd[0] == "ldd"
            self.stdout, self.returncode = ldd, 0

    monkeypatch.setattr(launcher.subprocess, "run", FakeRun)
    monkeypatch.setattr(launcher.shutil, "which", lambda name: "/usr/bin/" + name)
    monkeypatch.setattr(launcher.sys, "platform", "linux")
    assert launcher.missing_bpy_libraries("fake") == (["libxi6", "libxkbcommon0"],
                                                      ["libweird.so.9"])


def test_a_folder_above_the_tests_stands_for_both(launcher):
    engine, blender, other, options = launcher._split_pytest_args([str(REPO / "tests"), "-q"])
    assert engine == [str(REPO / "tests" / "engine")]
    assert blender == [str(REPO / "tests" / "blender")]
    assert other == [] and options == ["-q"]


def test_readme_opens_with_demo_and_test_and_names_only_real_commands(launcher):
    import re

    readme = (REPO / "README.md").read_text()
    first_block = readme.split("```sh", 1)[1].split("```", 1)[0]
    assert [line.split("#")[0].strip() for line in first_block.strip().splitlines()] == [
        "./softshadow demo", "./softshadow test"]
    known = set(launcher.COMMANDS) | set(launcher.CLI_COMMANDS)
    used = set(re.findall(r"\./softshadow ([a-z][a-z-]*)", readme))
    assert used and used <= known, f"README names unknown commands: {sorted(used - known)}"
    for link in re.findall(r"\]\(([^)#]+)\)", readme):
        if "://" not in link:
            assert (REPO / link).exists(), f"README links to a missing {link}"


def test_a_run_past_its_timeout_is_stopped_and_failed(tmp_path):
    test = tmp_path / "test_slow.py"
    test.write_text("import time\n\ndef test_slow():\n    time.sleep(120)\n")
    proc = run("test", "--engine-only", str(test), "--part-timeout", "2", "-q")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = proc.stdout.rstrip().splitlines()
    assert sum("TIMED OUT" in line for line in lines) == 2
    assert lines[-1] == "0 passed, 2 failed, 0 skipped"
