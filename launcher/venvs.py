"""The virtual environments: the one table of them, Python 3.11, stamps, ``./softshadow setup``.

All are Python 3.11 (the bpy wheels are cp311 only). Each holds a stamp file
(``.softshadow-stamp``) with a hash of what it was built from (its pinned packages and
requirements-dev.txt). A matching stamp means nothing to do and no network. A venv without a
stamp whose installed versions already match is adopted (stamp written, nothing installed).
Otherwise the pinned set is pip-installed into it (the venv is made first if missing).
"""

from __future__ import annotations

import argparse
import contextlib
import glob
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from . import REPO, LauncherError, say, system

REQUIREMENTS_DEV = REPO / "requirements-dev.txt"
STAMP_NAME = ".softshadow-stamp"
STAMP_FORMAT = 1
PYTHON_VERSION = (3, 11)

# name -> (folder relative to the repo, pinned packages). The one table of environments.
VENVS = {
    "blender-5.0": (".venv", ("bpy==5.0.1", "numpy==1.26.4")),
    "blender-4.5": (".venvs/blender-4.5", ("bpy==4.5.15", "numpy==1.26.4")),
    "blender-4.2": (".venvs/blender-4.2", ("bpy==4.2.23", "numpy==1.26.4")),
    "numpy2": (".venvs/numpy2", ("numpy==2.4.6",)),
}
BLENDER_VERSIONS = ("4.2", "4.5", "5.0")
DEFAULT_BLENDER = "5.0"


# --------------------------------------------------------------------------- Python 3.11


def _python_version(exe: str) -> tuple[int, int] | None:
    try:
        out = subprocess.run(
            [exe, "-c", "import sys; print(sys.version_info[0], sys.version_info[1])"],
            capture_output=True, text=True, timeout=60,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    try:
        major, minor = (int(v) for v in out.stdout.split())
    except ValueError:
        return None
    return major, minor


def find_python311() -> str:
    """A working Python 3.11 (with venv); as root with apt-get, installs it when missing."""
    try:
        return _find_python311()
    except LauncherError:
        want = "%d.%d" % PYTHON_VERSION
        if system.apt_install([f"python{want}", f"python{want}-venv"], "the bpy wheels"):
            return _find_python311()
        raise


def _find_python311() -> str:
    """The path of a working Python 3.11: $SOFTSHADOW_PYTHON, python3.11, pyenv's, this one."""
    want = "%d.%d" % PYTHON_VERSION
    candidates = []
    if os.environ.get("SOFTSHADOW_PYTHON"):
        candidates.append(os.environ["SOFTSHADOW_PYTHON"])
    on_path = shutil.which(f"python{want}")
    if on_path:
        candidates.append(on_path)
    pyenv_root = os.environ.get("PYENV_ROOT", os.path.expanduser("~/.pyenv"))
    candidates += sorted(glob.glob(os.path.join(pyenv_root, "versions", f"{want}*", "bin",
                                                f"python{want}")), reverse=True)
    candidates += [f"/usr/local/bin/python{want}", f"/usr/bin/python{want}"]
    if sys.version_info[:2] == PYTHON_VERSION:
        candidates.append(sys.executable)
    for exe in candidates:
        if os.path.exists(exe) or os.sep not in exe:
            if _python_version(exe) == PYTHON_VERSION:
                return exe
    raise LauncherError(
        f"Python {want} not found (tried $SOFTSHADOW_PYTHON, python{want} on PATH, "
        f"{pyenv_root}/versions/{want}*, /usr/local/bin, /usr/bin). The bpy wheels exist only "
        f"for Python {want}: install it (e.g. `pyenv install {want}` or your system's "
        f"python{want} and python{want}-venv packages), or point SOFTSHADOW_PYTHON at it."
    )


# --------------------------------------------------------------------------- stamps


def _requirement_lines() -> list[str]:
    if not REQUIREMENTS_DEV.is_file():
        raise LauncherError(f"{REQUIREMENTS_DEV} is missing")
    lines = []
    for raw in REQUIREMENTS_DEV.read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if line:
            lines.append(line)
    return lines


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def venv_spec(name: str) -> dict:
    """What venv ``name`` is built from; its hash goes into the stamp."""
    folder, pins = VENVS[name]
    spec = {
        "format": STAMP_FORMAT,
        "name": name,
        "python": "%d.%d" % PYTHON_VERSION,
        "pins": list(pins),
        "requirements_dev": _requirement_lines(),
    }
    spec["hash"] = hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()
    return spec


def venv_dir(name: str) -> Path:
    return REPO / VENVS[name][0]


def venv_python(name: str) -> Path:
    return venv_dir(name) / "bin" / "python"


def site_packages(name: str) -> Path:
    """The site-packages folder of venv ``name``."""
    return venv_dir(name) / "lib" / ("python%d.%d" % PYTHON_VERSION) / "site-packages"


def _stamp_ok(name: str, spec: dict) -> bool:
    stamp = venv_dir(name) / STAMP_NAME
    if not stamp.is_file() or not venv_python(name).exists():
        return False
    try:
        return json.loads(stamp.read_text()).get("hash") == spec["hash"]
    except (OSError, ValueError):
        return False


def _write_stamp(name: str, spec: dict) -> None:
    stamp = venv_dir(name) / STAMP_NAME
    tmp = stamp.with_name(stamp.name + f".{os.getpid()}")
    tmp.write_text(json.dumps(spec, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, stamp)


_LIST_INSTALLED = (
    "import json, importlib.metadata as m\n"
    "print(json.dumps({d.metadata['Name']: d.version for d in m.distributions() "
    "if d.metadata['Name']}))"
)


def _mismatches(name: str, spec: dict) -> list[str]:
    """Pinned packages (name==version) that venv ``name`` lacks or holds at another version."""
    out = subprocess.run([str(venv_python(name)), "-c", _LIST_INSTALLED],
                         capture_output=True, text=True)
    if out.returncode != 0:
        return ["(its python does not run)"]
    installed = {_norm(k): v for k, v in json.loads(out.stdout).items()}
    wrong = []
    for req in spec["pins"] + spec["requirements_dev"]:
        if "==" not in req:
            wrong.append(f"{req} (not an exact pin: cannot check without pip)")
            continue
        pkg, version = (s.strip() for s in req.split("==", 1))
        have = installed.get(_norm(pkg.split("[", 1)[0]))
        if have != version:
            wrong.append(f"{pkg}=={version} (have {have or 'none'})")
    return wrong


# --------------------------------------------------------------------------- making them


@contextlib.contextmanager
def _setup_lock():
    """One setup at a time across processes (engineers share this checkout)."""
    (REPO / ".venvs").mkdir(exist_ok=True)
    lock_path = REPO / ".venvs" / ".setup.lock"
    with open(lock_path, "w") as fh:
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            yield
            return
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def run_checked(cmd: list[str], what: str) -> None:
    """Run ``cmd`` (echoed first); LauncherError naming ``what`` if it fails."""
    say(" ".join(str(c) for c in cmd))
    rc = subprocess.run(cmd).returncode
    if rc != 0:
        raise LauncherError(f"{what} failed (exit code {rc}); see the output above")


def _make_venv(folder: Path) -> None:
    """``python3.11 -m venv folder``; as root, installs python3.11-venv if that is missing."""
    python = find_python311()
    cmd = [python, "-m", "venv", str(folder)]
    say(" ".join(cmd))
    if subprocess.run(cmd).returncode == 0:
        return
    shutil.rmtree(folder, ignore_errors=True)
    want = "%d.%d" % PYTHON_VERSION
    if system.apt_install([f"python{want}-venv"], "making virtual environments"):
        run_checked(cmd, f"making the virtual environment {folder}")
        return
    raise LauncherError(f"could not make the virtual environment {folder} with {python}; on "
                        f"Debian/Ubuntu install python{want}-venv")


def ensure_venv(name: str, force: bool = False) -> Path:
    """Make venv ``name`` match its spec; returns its python. Network only when installing."""
    spec = venv_spec(name)
    if not force and _stamp_ok(name, spec):
        return venv_python(name)
    with _setup_lock():
        if not force and _stamp_ok(name, spec):  # another process finished it meanwhile
            return venv_python(name)
        folder = venv_dir(name)
        python = venv_python(name)
        usable = python.exists() and _python_version(str(python)) == PYTHON_VERSION
        if usable and not force:
            wrong = _mismatches(name, spec)
            if not wrong:
                _write_stamp(name, spec)
                say(f"{VENVS[name][0]}: already has {', '.join(spec['pins'])} and the dev "
                    f"requirements; stamp written")
                return python
            say(f"{VENVS[name][0]}: out of date: {'; '.join(wrong)}")
        if force or not usable:
            if folder.exists():
                say(f"{VENVS[name][0]}: removing it to make it afresh")
                shutil.rmtree(folder)
            folder.parent.mkdir(parents=True, exist_ok=True)
            _make_venv(folder)
        run_checked([str(python), "-m", "pip", "install", "--disable-pip-version-check",
                     "--no-input", *spec["pins"], "-r", str(REQUIREMENTS_DEV)],
                    f"installing {', '.join(spec['pins'])} and requirements-dev.txt into "
                    f"{VENVS[name][0]} (needs network access to the package index)")
        wrong = _mismatches(name, spec)
        if wrong:
            raise LauncherError(f"{VENVS[name][0]}: after installing, still wrong: "
                                f"{'; '.join(wrong)}")
        _write_stamp(name, spec)
        say(f"{VENVS[name][0]}: ready")
        return python


def _bpy_sites(names) -> list[Path]:
    return [site_packages(name) for name in names if name.startswith("blender-")]


def ensure(names) -> None:
    """Implied setup: the named venvs and, when any holds bpy, the system libraries."""
    for name in names:
        ensure_venv(name)
    sites = _bpy_sites(names)
    if sites:
        system.ensure_system_libraries(sites)


def blender_venv(version: str) -> str:
    """The venv name of Blender ``version`` (X.Y); LauncherError for an unsupported one."""
    if version not in BLENDER_VERSIONS:
        raise LauncherError(f"--blender {version}: not supported; pick one of "
                            f"{', '.join(BLENDER_VERSIONS)}")
    return f"blender-{version}"


def cmd_setup(args: list[str]) -> int:
    """``./softshadow setup [--force] [--only NAME ...]``."""
    parser = argparse.ArgumentParser(prog="softshadow setup", allow_abbrev=False,
                                     description="Make or check the virtual environments.")
    parser.add_argument("--force", action="store_true",
                        help="remove and remake the environments (downloads everything)")
    parser.add_argument("--only", action="append", choices=sorted(VENVS),
                        help="only this environment (repeatable)")
    opts = parser.parse_args(args)
    names = opts.only or list(VENVS)
    for name in names:
        ensure_venv(name, force=opts.force)
    system.ensure_system_libraries(_bpy_sites(names))
    for name in names:
        say(f"{name:12s} {VENVS[name][0]:20s} {', '.join(VENVS[name][1])}: ok")
    return 0
