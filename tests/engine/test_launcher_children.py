"""launcher/children.py without bpy: signals forwarded and waited for, death with the launcher
(prctl, and the parent pipe that launcher/boot.py watches), temporary folders (issue 17 item 4).

A small driver program stands for the launcher: it runs ``children.run`` on a Python child and
prints how that ended; the tests signal or SIGKILL the driver. ``./softshadow test`` itself is
signalled too (SIGTERM gives 130 and one line). The same cases with a real bpy child and a bake
are in tests/blender/test_reliability_launcher.py.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from launcher import children

REPO = Path(__file__).resolve().parents[2]
LAUNCHER = REPO / "softshadow"
pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="POSIX signals and /proc (Linux)")

DRIVER = """\
import sys
sys.path.insert(0, {repo!r})
from launcher import children
try:
    code = children.run([sys.executable, {child!r}], watch_pipe={pipe}, hold_signals={hold},
                        die_with_parent={prctl})
    print("returned", code, flush=True)
except children.Interrupted as exc:
    print("interrupted", exc.signum, exc.returncode, flush=True)
"""

# A child that stops cleanly on SIGINT/SIGTERM: it takes 0.5 s to clean up, then says so.
CLEAN_CHILD = """\
import os, signal, sys, time
got = []
sleep_first = {sleep_first}
open({pidfile!r}, "w").write(str(os.getpid()))
time.sleep(sleep_first)                     # handlers not there yet: the launcher holds signals
for sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(sig, lambda s, f: got.append(s))
signal.pthread_sigmask(signal.SIG_UNBLOCK, (signal.SIGINT, signal.SIGTERM))
open({readyfile!r}, "w").write("ready")
while not got:
    time.sleep(0.05)
time.sleep(0.5)
open({donefile!r}, "w").write(str(got[0]))
sys.exit(130)
"""

# A child that runs until killed; with the parent pipe it watches it as launcher/boot.py does.
LONG_CHILD = """\
import os, sys, time
sys.path.insert(0, {launcher_dir!r})
import boot
watching = boot.watch_parent(int(os.environ.get(boot.PARENT_PIPE_ENV, "-1")))
open({pidfile!r}, "w").write(str(os.getpid()))
time.sleep(120)
"""


def _wait_for(path, seconds=30.0):
    deadline = time.monotonic() + seconds
    while not path.exists() or not path.read_text():
        assert time.monotonic() < deadline, f"{path.name} never appeared"
        time.sleep(0.02)
    return path.read_text()


def _alive(pid):
    """True while ``pid`` runs (a zombie counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _gone_within(pid, seconds):
    deadline = time.monotonic() + seconds
    while _alive(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def _sigint_as_at_a_terminal():
    """preexec_fn: SIGINT back to its default in the process these tests signal. A suite run in
    the background of a non-interactive shell inherits SIGINT ignored, and Python then leaves
    it ignored: the SIGINT the tests send (as Ctrl-C would) would be lost."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _driver(tmp_path, child_source, pipe=False, hold=False, prctl=True):
    child = tmp_path / "child.py"
    child.write_text(child_source)
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER.format(repo=str(REPO), child=str(child), pipe=pipe, hold=hold,
                                    prctl=prctl))
    return subprocess.Popen([sys.executable, str(driver)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_sigint_as_at_a_terminal)


def _clean_child(tmp_path, sleep_first=0.0):
    names = {n: str(tmp_path / n) for n in ("pidfile", "readyfile", "donefile")}
    return CLEAN_CHILD.format(sleep_first=sleep_first, **names)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_is_forwarded_and_the_child_waited_for(tmp_path, sig):
    """The signal reaches the child's process group; the launcher waits out its clean-up (0.5 s,
    longer than subprocess.run's 0.25 s before its SIGKILL) and then reports it."""
    proc = _driver(tmp_path, _clean_child(tmp_path))
    _wait_for(tmp_path / "readyfile")
    os.kill(proc.pid, sig)
    out, err = proc.communicate(timeout=60)
    assert (tmp_path / "donefile").read_text() == str(int(sig)), "the child did not clean up"
    assert out.split() == ["interrupted", str(int(sig)), "130"], out + err
    assert "Traceback" not in err


def test_a_signal_before_the_child_has_its_handlers_waits_for_them(tmp_path):
    """With ``hold_signals`` the child starts with SIGINT blocked: one forwarded while it is
    still starting (as bpy loads) is delivered once it unblocks, not lost, and does not kill it
    with a traceback."""
    proc = _driver(tmp_path, _clean_child(tmp_path, sleep_first=1.0), hold=True)
    _wait_for(tmp_path / "pidfile")
    assert not (tmp_path / "readyfile").exists()
    os.kill(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert (tmp_path / "donefile").read_text() == str(int(signal.SIGINT)), out + err
    assert out.split() == ["interrupted", str(int(signal.SIGINT)), "130"], out + err


@pytest.mark.parametrize("pipe, prctl", [(False, True), (True, False)],
                         ids=["prctl", "parent-pipe"])
def test_the_child_dies_with_a_killed_launcher(tmp_path, pipe, prctl):
    """SIGKILL to the launcher (the driver) alone: its child goes too, by PR_SET_PDEATHSIG or,
    without it, by launcher/boot.py's watch of the parent pipe."""
    proc = _driver(tmp_path, LONG_CHILD.format(launcher_dir=str(REPO / "launcher"),
                                               pidfile=str(tmp_path / "pidfile")),
                   pipe=pipe, prctl=prctl)
    child = int(_wait_for(tmp_path / "pidfile"))
    try:
        assert _alive(child)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        assert _gone_within(child, 10.0), "the child outlived the launcher"
    finally:
        if _alive(child):
            os.kill(child, signal.SIGKILL)


def test_without_prctl_or_pipe_the_child_would_be_orphaned(tmp_path):
    """The control: neither mechanism, and the child outlives the killed driver."""
    proc = _driver(tmp_path, LONG_CHILD.format(launcher_dir=str(REPO / "launcher"),
                                               pidfile=str(tmp_path / "pidfile")),
                   pipe=False, prctl=False)
    child = int(_wait_for(tmp_path / "pidfile"))
    try:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        assert not _gone_within(child, 1.0)
    finally:
        os.kill(child, signal.SIGKILL)


def test_watch_parent_refuses_what_is_not_a_pipe(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("boot", REPO / "launcher" / "boot.py")
    boot = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(boot)
    with open(tmp_path / "f", "w") as fh:
        assert boot.watch_parent(fh.fileno()) is False
    assert boot.watch_parent(987654) is False


# ------------------------------------------------------------------------ temporary folders

def _dead_pid():
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def test_stale_folders_are_swept_and_live_ones_kept(tmp_path):
    dead, live = _dead_pid(), os.getppid()
    stale = [tmp_path / f"softshadow-run-{dead}-abc_12", tmp_path / f"softshadow-test-{dead}-x1"]
    kept = [tmp_path / f"softshadow-run-{live}-abc", tmp_path / "softshadow-run-abcdefgh",
            tmp_path / "softshadow-test-user-zz", tmp_path / f"other-run-{dead}-abc"]
    for path in stale + kept:
        (path / "sub").mkdir(parents=True)
        (path / "sub" / "f").write_text("x")
    (tmp_path / f"softshadow-run-{dead}-file").write_text("not a folder")
    assert sorted(children.sweep_stale(str(tmp_path))) == sorted(str(p) for p in stale)
    assert not any(p.exists() for p in stale)
    assert all(p.exists() for p in kept)
    assert (tmp_path / f"softshadow-run-{dead}-file").exists()


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_the_temp_folder_goes_on_every_exit_path(tmp_path, monkeypatch, error):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(children.tempfile, "tempdir", None)  # re-read TMPDIR
    with pytest.raises(error):
        with children.temp_folder("run") as tmp:
            assert Path(tmp).parent == tmp_path
            assert Path(tmp).name.startswith(f"softshadow-run-{os.getpid()}-")
            (Path(tmp) / "f").write_text("x")
            raise error()
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------------ ./softshadow itself

SLOW_TEST = """\
import os, time

def test_slow():
    open(os.environ["SOFTSHADOW_TEST_MARK"], "w").write("started")
    time.sleep(120)
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_softshadow_test_stopped_by_a_signal_exits_130_with_one_line(tmp_path, sig):
    """``./softshadow test`` gets SIGTERM (was exit 143) or SIGINT on its PID alone: pytest gets
    it, is waited for, the summary says interrupted, one line ``softshadow: interrupted``, exit
    130; its softshadow-test-* folder is removed and a stale one of a dead PID swept."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    stale = tmp / f"softshadow-test-{_dead_pid()}-old"
    stale.mkdir()
    test = tmp_path / "test_slow.py"
    test.write_text(SLOW_TEST)
    mark = tmp_path / "mark"
    env = dict(os.environ, TMPDIR=str(tmp), SOFTSHADOW_TEST_MARK=str(mark))
    proc = subprocess.Popen([sys.executable, str(LAUNCHER), "test", "--engine-only", str(test),
                             "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True, preexec_fn=_sigint_as_at_a_terminal)
    try:
        _wait_for(mark, 120)
        os.kill(proc.pid, sig)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, out + err
    assert err.splitlines().count("softshadow: interrupted") == 1, err
    assert "interrupted" in out  # the summary's status of the run
    assert os.listdir(tmp) == [], "a temporary folder was left or not swept"


def _state(pid):
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]


def _until_state(pid, states, seconds=10.0):
    deadline = time.monotonic() + seconds
    while _state(pid) not in states:
        assert time.monotonic() < deadline, f"{pid} stays in state {_state(pid)}"
        time.sleep(0.02)


def test_ctrl_z_stops_the_child_with_the_launcher_and_fg_resumes_both(tmp_path):
    """The child has its own process group, so a terminal's Ctrl-Z (SIGTSTP) reaches only the
    launcher: it stops the child's group, then itself; SIGCONT (``fg``) resumes both."""
    proc = _driver(tmp_path, LONG_CHILD.format(launcher_dir=str(REPO / "launcher"),
                                               pidfile=str(tmp_path / "pidfile")))
    child = int(_wait_for(tmp_path / "pidfile"))
    try:
        os.killpg(proc.pid, signal.SIGTSTP)  # the launcher's group, as a terminal sends it
        _until_state(proc.pid, {"T"})
        _until_state(child, {"T"})
        os.killpg(proc.pid, signal.SIGCONT)
        _until_state(child, {"S", "R"})
        _until_state(proc.pid, {"S", "R"})
    finally:
        os.kill(child, signal.SIGKILL)
        proc.wait(timeout=30)
