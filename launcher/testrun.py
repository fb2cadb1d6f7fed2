"""``./softshadow test``: the engine tests on numpy 1.26 and numpy 2, then the Blender tests
once per Blender version, each run (one venv's pytest) in its own process group.

A test path goes only to the runs it belongs to (tests/engine or tests/blender). The summary
ends with one line ``N passed, N failed, N skipped`` (from each run's JUnit XML); the exit code
is 1 when anything failed or no test ran.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from . import REPO, LauncherError
from .venvs import BLENDER_VERSIONS, VENVS, blender_venv, ensure, venv_python

# The engine's test runs: (label, venv name).
ENGINE_RUNS = (("numpy 1.26", "blender-5.0"), ("numpy 2", "numpy2"))


class Part:
    """One pytest run: a label, a venv and the test paths it gets."""

    def __init__(self, label: str, venv: str, paths: list[str]):
        self.label, self.venv, self.paths = label, venv, paths
        self.passed = self.failed = self.skipped = 0
        self.status = "not run"
        self.seconds = 0.0


def _split_pytest_args(extra: list[str]):
    """Split pytest args into (engine paths, blender paths, other paths, options).

    A path argument (optionally ``path::test``) under tests/engine or tests/blender goes to those
    runs only; a folder above them (``tests``, ``.``) stands for both; paths are made absolute
    since pytest runs from the repository root.
    """
    engine, blender, other, options = [], [], [], []
    for arg in extra:
        base = arg.split("::", 1)[0]
        if arg.startswith("-") or not base or not os.path.exists(base):
            options.append(arg)
            continue
        full = Path(base).resolve()
        absolute = str(full) + arg[len(base):]
        roots = ((REPO / "tests" / "engine", engine), (REPO / "tests" / "blender", blender))
        for root, bucket in roots:
            if full == root or root in full.parents:
                bucket.append(absolute)
                break
        else:
            above = [(root, bucket) for root, bucket in roots if full in root.parents]
            if above:  # e.g. `tests` or `.`: each run gets its own folder
                for root, bucket in above:
                    bucket.append(str(root))
            else:
                other.append(absolute)
    return engine, blender, other, options


def _read_junit(path: Path) -> tuple[int, int, int] | None:
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return None
    suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
    tests = failed = skipped = 0
    for suite in suites:
        tests += int(suite.get("tests", 0))
        failed += int(suite.get("failures", 0)) + int(suite.get("errors", 0))
        skipped += int(suite.get("skipped", 0))
    return tests - failed - skipped, failed, skipped


def _kill_group(proc: subprocess.Popen, first: int, grace_s: float) -> None:
    """Send ``first`` to the child's process group, then SIGKILL after ``grace_s``."""
    for sig, wait_s in ((first, grace_s), (signal.SIGKILL, None)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
        try:
            proc.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def run_group(cmd: list[str], timeout: float | None = None) -> int | None:
    """Run ``cmd`` from the repository root in its own process group; its exit code, or None
    when it ran past ``timeout`` seconds (then it and everything it started are killed).
    Ctrl-C or SIGTERM here stops the whole group too, then propagates."""
    proc = subprocess.Popen(cmd, cwd=REPO, start_new_session=True)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        _kill_group(proc, signal.SIGTERM, 10.0)
        return None
    except KeyboardInterrupt:
        _kill_group(proc, signal.SIGINT, 10.0)
        raise


def run_part(part: Part, options: list[str], workdir: Path,
             timeout: float | None = None) -> None:
    python = venv_python(part.venv)
    junit = workdir / (re.sub(r"\W+", "_", part.label) + ".xml")
    cmd = [str(python), "-m", "pytest", *part.paths, *options, f"--junitxml={junit}"]
    print(f"\n=== {part.label} ({VENVS[part.venv][0]}) ===", flush=True)
    print("$ " + " ".join(cmd), flush=True)
    start = time.monotonic()
    rc = run_group(cmd, timeout=timeout)
    part.seconds = time.monotonic() - start
    counts = _read_junit(junit)
    if counts is not None:
        part.passed, part.failed, part.skipped = counts
    # pytest exit codes: 0 ok, 1 tests failed, 5 none collected; others broke the run.
    if rc is None:
        part.status = f"TIMED OUT after {timeout:.0f} s"
        part.failed = max(part.failed, 1)
    elif rc == 0:
        part.status = "ok"
    elif rc == 5:
        part.status = "no tests"
    elif rc == 1:
        part.status = "FAILED"
        part.failed = max(part.failed, 1)
    else:
        part.status = f"BROKEN (pytest exit code {rc})"
        part.failed = max(part.failed, 1)


def cmd_test(args: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="softshadow test", allow_abbrev=False,
        description="Engine tests on numpy 1.26 and numpy 2, then the Blender tests on each "
                    "Blender version. Other arguments go to pytest; test paths go only to the "
                    "runs they belong to.")
    parser.add_argument("--blender", action="append", metavar="X.Y",
                        help=f"Blender versions to test ({', '.join(BLENDER_VERSIONS)}; "
                             f"repeatable; default all)")
    parser.add_argument("--engine-only", action="store_true", help="no Blender tests")
    parser.add_argument("--no-engine", action="store_true", help="no engine tests")
    parser.add_argument("--part-timeout", type=float, metavar="S",
                        help="stop a run (one venv's pytest) after S seconds, count it as "
                             "failed and go on with the next (default: no limit)")
    opts, extra = parser.parse_known_args(args)
    versions = opts.blender or list(BLENDER_VERSIONS)
    for version in versions:
        blender_venv(version)
    engine_paths, blender_paths, other_paths, options = _split_pytest_args(extra)
    any_paths = engine_paths or blender_paths or other_paths
    if not any_paths:
        engine_paths = [str(REPO / "tests" / "engine")]
        blender_paths = [str(REPO / "tests" / "blender")]
    parts = []
    if not opts.no_engine and (engine_paths or other_paths):
        for label, venv in ENGINE_RUNS:
            parts.append(Part(f"engine, {label}", venv, engine_paths + other_paths))
    if not opts.engine_only and (blender_paths or other_paths):
        for version in versions:
            parts.append(Part(f"blender {version}", blender_venv(version),
                              blender_paths + other_paths))
    if not parts:
        raise LauncherError("nothing to run: the options and paths given select no tests")
    ensure(sorted({p.venv for p in parts}))
    interrupted = None
    with tempfile.TemporaryDirectory(prefix="softshadow-test-") as tmp:
        for part in parts:
            try:
                run_part(part, options, Path(tmp), timeout=opts.part_timeout)
            except KeyboardInterrupt as exc:
                part.status = "interrupted"
                interrupted = exc
                break
    passed = sum(p.passed for p in parts)
    failed = sum(p.failed for p in parts)
    skipped = sum(p.skipped for p in parts)
    print("\n=== softshadow test summary ===")
    for p in parts:
        print(f"  {p.label:18s} {p.status:10s} {p.passed:5d} passed, {p.failed:3d} failed, "
              f"{p.skipped:3d} skipped  {p.seconds:7.1f} s")
    bad = interrupted is not None or any(p.status not in ("ok", "no tests") for p in parts)
    if passed + failed == 0:
        print("  no test ran: that counts as a failure")
        bad = True
    print(f"{passed} passed, {failed} failed, {skipped} skipped", flush=True)
    if interrupted is not None:
        raise interrupted
    return 1 if bad else 0
