"""Signals to the launcher with a real bpy child (issue 17 item 4): ``./softshadow bake`` of
sample_blends/crowd.blend (16x12, frames 1-12) on this test's Blender version, signalled as a
farm, a service manager or a terminal would.

- SIGKILL to the launcher's PID: the bpy child dies with it within seconds, no frame starts
  after, and the next run sweeps the temporary folder it left;
- SIGINT or SIGTERM to the launcher's PID: forwarded to the child's process group and waited
  for; exit 130 with the bake's line, finished frames kept, no traceback, nothing left in $TMPDIR;
- Ctrl-C (SIGINT to the launcher's process group, as a terminal sends it) at several moments of
  the start-up (the launcher loading, bpy importing, the add-on registering, the .blend opening):
  exit 130, one line, never a traceback, nothing left in $TMPDIR. The moments count from when
  ./softshadow's own first lines ran (it catches SIGTERM from then on: /proc's SigCgt shows
  it): before that the Python interpreter is still starting (here a pyenv shim and site's .pth
  imports), where no code of the project runs yet.

Each run gets its own $TMPDIR, so the folders counted are this run's only. The delays say when
a signal is sent, never how long anything takes.
"""

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import bpy
import pytest

REPO = Path(__file__).resolve().parents[2]
CROWD = REPO / "sample_blends" / "crowd.blend"
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="POSIX signals and /proc (Linux)")
STARTED = re.compile(r"frame (\d+): render")
INTERRUPT_LINE = re.compile(r"^softshadow: (bake )?interrupted")


@pytest.fixture
def run_env(tmp_path):
    """A private $TMPDIR for the launcher and its child."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    return tmp, dict(os.environ, TMPDIR=str(tmp), PYTHONUNBUFFERED="1")


def _argv(out, frames="1-12", command="bake"):
    return [str(REPO / "softshadow"), command, str(CROWD), "-o", str(out), "--resolution",
            "16x12", "--samples", "2", "--render-samples", "1", "--frames", frames,
            "--blender", "{}.{}".format(*bpy.app.version[:2])]


def _children(pid):
    try:
        return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:  # no such file: scan every process's parent
        found = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(stat.parent.name))
        return found


def _alive(pid):
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _run_dirs(tmp):
    return sorted(n for n in os.listdir(tmp) if n.startswith("softshadow-run-"))


def _wait_until_the_launcher_runs(pid, seconds=60.0):
    """Until ./softshadow's first lines ran: it catches SIGTERM (SigCgt in /proc/PID/status)."""
    bit = 1 << (signal.SIGTERM - 1)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:
            break
        caught = re.search(r"^SigCgt:\s*([0-9a-f]+)", status, re.M)
        if caught and int(caught.group(1), 16) & bit:
            return
        time.sleep(0.005)
    raise AssertionError("./softshadow never started its own code")


def _sigint_as_at_a_terminal():
    """preexec_fn: SIGINT back to its default in the launcher these tests signal (a suite run in
    the background of a non-interactive shell inherits it ignored, and Python keeps it so)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(argv, env):
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True,
                            preexec_fn=_sigint_as_at_a_terminal)


def _until_frame_2(proc):
    """Read the bake's progress up to frame 2's render step; the lines read."""
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if "frame 2: render" in line:
            return lines
    raise AssertionError("the bake never reached frame 2:\n" + "".join(lines[-20:]))


def test_sigkill_of_the_launcher_takes_its_bpy_child_along(tmp_path, run_env, happened):
    tmp, env = run_env
    proc = _start(_argv(tmp_path / "out"), env)
    child = []
    try:
        _until_frame_2(proc)
        child = _children(proc.pid)
        assert child, "the launcher runs no child"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        killed = time.monotonic()
        while any(_alive(c) for c in child) and time.monotonic() - killed < 5.0:
            time.sleep(0.05)
        survivors = [c for c in child if _alive(c)]
        rest = proc.stdout.read()  # the child held the pipe too: its end means the child's
    finally:
        for c in child:
            if _alive(c):
                os.kill(c, signal.SIGKILL)
    assert not survivors, "the bpy child outlived the launcher's SIGKILL"
    started_after = sorted({int(m.group(1)) for m in STARTED.finditer(rest)})
    assert started_after == [], f"frames started after the launcher died: {started_after}"
    left = _run_dirs(tmp)
    assert len(left) == 1  # the killed launcher's: nothing removed it yet
    res = subprocess.run(_argv(tmp_path / "again", frames="1"), capture_output=True, text=True,
                         env=env, timeout=600)
    assert res.returncode == 0, res.stderr
    assert _run_dirs(tmp) == [], "the next run did not sweep the dead launcher's folder"
    happened(f"the bpy child was gone within 5 s of the launcher's SIGKILL, no frame started "
             f"after frame 2; the next bake swept the folder it left ({left[0]})")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_or_sigterm_to_the_launcher_stops_the_bake_cleanly(tmp_path, run_env, happened,
                                                                  sig):
    tmp, env = run_env
    out = tmp_path / "out"
    proc = _start(_argv(out), env)
    try:
        _until_frame_2(proc)
        child = _children(proc.pid)
        os.kill(proc.pid, sig)
        rest, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in rest + err
    said = [line for line in err.splitlines() if INTERRUPT_LINE.match(line)]
    assert len(said) == 1, err
    assert not any(_alive(c) for c in child)
    assert _run_dirs(tmp) == []
    assert not [int(m.group(1)) for m in STARTED.finditer(rest) if int(m.group(1)) > 2]
    frames = json.loads((out / "bake.json").read_text())["frames"]
    assert [(f["frame"], f["status"]) for f in frames if f["status"] == "done"] == [(1, "done")]
    happened(f"{signal.Signals(sig).name} after frame 1: exit 130, stderr said {said[0]!r}, "
             "frame 1 kept, no frame after 2 started, no temporary folder left")


DELAYS = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.3)
#: frames enough that the bake outlasts the last delay: 1-3 took 1.47 s in all on a quiet
#: machine (5.0), and a clean-clone run saw the Ctrl-C at 1.3 s come after it had ended (exit 0);
#: 1-50 take about 6 s, and each run is stopped at its Ctrl-C anyway
STARTUP_FRAMES = "1-50"


def test_ctrl_c_at_any_moment_prints_one_line_and_no_traceback(tmp_path, run_env, happened):
    """SIGINT to the launcher's process group (a terminal's Ctrl-C) ``delay`` s after its own
    code started."""
    tmp, env = run_env
    seen = []
    for delay in DELAYS:
        proc = _start(_argv(tmp_path / f"out{delay}", frames=STARTUP_FRAMES), env)
        try:
            _wait_until_the_launcher_runs(proc.pid)
            time.sleep(delay)
            assert proc.poll() is None, f"the bake ended before the Ctrl-C at {delay} s"
            os.killpg(proc.pid, signal.SIGINT)
            out, err = proc.communicate(timeout=120)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
        said = [line for line in err.splitlines() if INTERRUPT_LINE.match(line)]
        assert proc.returncode == 130, (delay, out[-2000:], err[-4000:])
        assert "Traceback" not in out + err, (delay, err[-4000:])
        assert len(said) == 1, (delay, err[-4000:])
        assert _run_dirs(tmp) == [], delay
        seen.append(f"{delay} s: {said[0]!r}")
    happened("Ctrl-C at " + "; ".join(seen) + "; exit 130 each time, no traceback, no "
             "temporary folder left")
