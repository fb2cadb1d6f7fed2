"""./softshadow and its package launcher/: argument routing, summaries, stamps and exit codes.

The command-line tests run ./softshadow itself; the tests of internals import the module that
holds them (launcher.venvs, launcher.system, launcher.testrun, launcher.blender, launcher.main).
Nothing here installs anything or uses the network: stamps are checked against fake
environments in tmp_path.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from launcher import LauncherError, blender, exit_code, main, system, testrun, venvs

REPO = Path(__file__).resolve().parents[2]
LAUNCHER = REPO / "softshadow"


def run(*args, cwd=REPO):
    return subprocess.run([sys.executable, str(LAUNCHER), *args], capture_output=True,
                          text=True, cwd=cwd)


# ------------------------------------------------------------------------------- arguments

def test_paths_go_only_to_their_runs():
    engine, blender, other, options = testrun._split_pytest_args(
        ["-x", "tests/engine/test_layout.py::test_manifest_names_the_extension",
         str(REPO / "tests" / "blender"), "-k", "nothing_by_this_name", "-q"])
    assert engine == [str(REPO / "tests/engine/test_layout.py") +
                      "::test_manifest_names_the_extension"]
    assert blender == [str(REPO / "tests" / "blender")]
    assert other == []
    assert options == ["-x", "-k", "nothing_by_this_name", "-q"]


def test_blender_option_is_taken_from_anywhere():
    assert blender._take_blender_option(["bake", "f.blend", "--blender", "4.2", "-o", "d"]) == (
        "4.2", ["bake", "f.blend", "-o", "d"])
    assert blender._take_blender_option(["--blender=4.5", "x"]) == ("4.5", ["x"])
    assert blender._take_blender_option(["x"]) == ("5.0", ["x"])
    with pytest.raises(LauncherError, match="needs a version"):
        blender._take_blender_option(["x", "--blender"])


def test_unknown_blender_version_is_refused():
    with pytest.raises(LauncherError, match="3.6"):
        venvs.blender_venv("3.6")
    proc = run("test", "--blender", "3.6")
    assert proc.returncode == 2
    assert "--blender 3.6" in proc.stderr


def test_unknown_command_is_named():
    proc = run("frobnicate")
    assert proc.returncode == 2
    assert "frobnicate" in proc.stderr


def test_signals_become_shell_exit_codes():
    assert exit_code(-11) == 139
    assert exit_code(2) == 2
    assert exit_code(0) == 0


# ------------------------------------------------------------------------------- summaries

def test_junit_counts(tmp_path):
    xml = tmp_path / "r.xml"
    xml.write_text('<testsuites><testsuite name="pytest" tests="7" failures="1" errors="1" '
                   'skipped="2"/></testsuites>')
    assert testrun._read_junit(xml) == (3, 2, 2)
    assert testrun._read_junit(tmp_path / "missing.xml") is None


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
def fake_repo(tmp_path, monkeypatch):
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
    monkeypatch.setattr(venvs, "REPO", tmp_path)
    monkeypatch.setattr(venvs, "REQUIREMENTS_DEV", requirements)
    monkeypatch.setattr(venvs, "VENVS",
                        {"fake": (".venvs/fake", (f"pytest=={pytest_version}",))})
    return tmp_path


def test_matching_venv_is_adopted_then_trusted(fake_repo):
    spec = venvs.venv_spec("fake")
    assert not venvs._stamp_ok("fake", spec)
    assert venvs._mismatches("fake", spec) == []
    venvs.ensure_venv("fake")  # adopts: writes the stamp, installs nothing
    stamp = fake_repo / ".venvs" / "fake" / venvs.STAMP_NAME
    assert json.loads(stamp.read_text())["hash"] == spec["hash"]
    assert venvs._stamp_ok("fake", spec)


def test_comments_do_not_change_the_stamp_but_pins_do(fake_repo):
    before = venvs.venv_spec("fake")["hash"]
    requirements = fake_repo / "requirements-dev.txt"
    requirements.write_text(requirements.read_text() + "\n# another comment\n")
    assert venvs.venv_spec("fake")["hash"] == before
    requirements.write_text(requirements.read_text() + "no-such-package-here==1.0\n")
    spec = venvs.venv_spec("fake")
    assert spec["hash"] != before
    assert not venvs._stamp_ok("fake", spec)
    assert venvs._mismatches("fake", spec) == ["no-such-package-here==1.0 (have none)"]


def test_missing_requirements_file_is_named(fake_repo):
    (fake_repo / "requirements-dev.txt").unlink()
    with pytest.raises(LauncherError, match="requirements-dev.txt"):
        venvs.venv_spec("fake")


def test_every_venv_is_stamped_here():
    """The checkout's environments carry a matching stamp once any command has run."""
    for name in venvs.VENVS:
        if venvs.venv_python(name).exists():
            stamp = venvs.venv_dir(name) / venvs.STAMP_NAME
            if stamp.exists():
                assert venvs._stamp_ok(name, venvs.venv_spec(name)), name


def test_gl_check_names_debian_packages():
    missing = system.missing_gl_packages()
    assert set(missing) <= {"libegl1", "libegl-mesa0", "libgl1-mesa-dri"}


def test_ci_script_is_valid_bash():
    ci = REPO / ".ci" / "run"
    assert os.access(ci, os.X_OK)
    assert subprocess.run(["bash", "-n", str(ci)]).returncode == 0


def test_missing_bpy_libraries_map_to_debian_packages(fake_repo, monkeypatch):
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

    monkeypatch.setattr(system.subprocess, "run", FakeRun)
    monkeypatch.setattr(system.shutil, "which", lambda name: "/usr/bin/" + name)
    monkeypatch.setattr(system.sys, "platform", "linux")
    assert system.missing_bpy_libraries(venvs.site_packages("fake")) == (
        ["libxi6", "libxkbcommon0"], ["libweird.so.9"])


def test_a_folder_above_the_tests_stands_for_both():
    engine, blender, other, options = testrun._split_pytest_args([str(REPO / "tests"), "-q"])
    assert engine == [str(REPO / "tests" / "engine")]
    assert blender == [str(REPO / "tests" / "blender")]
    assert other == [] and options == ["-q"]


def test_readme_opens_with_demo_and_test_and_names_only_real_commands():
    import re

    readme = (REPO / "README.md").read_text()
    first_block = readme.split("```sh", 1)[1].split("```", 1)[0]
    assert [line.split("#")[0].strip() for line in first_block.strip().splitlines()] == [
        "./softshadow demo", "./softshadow test"]
    known = set(main.COMMANDS) | set(blender.CLI_COMMANDS)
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


# ------------------------------------------------------------------------------- the package

def test_help_prints_the_usage_and_no_command_is_an_error():
    proc = run("--help")
    assert proc.returncode == 0
    assert proc.stdout.strip() == main.__doc__.strip()
    for command in list(main.COMMANDS) + list(blender.CLI_COMMANDS):
        assert f"./softshadow {command}" in proc.stdout or f"| {command}" in proc.stdout, command
    assert run().returncode == 2


def test_the_boot_is_a_real_file_handing_argv_to_the_cli():
    """launcher/boot.py runs inside the bpy venv: ``export-scene --help`` exits 0 with the CLI's
    usage; missing arguments exit 2 with one error line (operators/cli.py's codes, passed on)."""
    assert blender.BOOT.is_file() and blender.BOOT.parent == REPO / "launcher"
    proc = run("export-scene", "--help")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "usage: softshadow export-scene" in proc.stdout
    proc = run("export-scene")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "softshadow export-scene: error:" in proc.stderr


def test_the_launcher_names_no_unwritten_code():
    words = ("not there yet", "not written yet", "placeholder")
    for path in [LAUNCHER, *sorted((REPO / "launcher").glob("*.py"))]:
        text = path.read_text().lower()
        assert not [w for w in words if w in text], path
