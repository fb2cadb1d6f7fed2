"""The launcher's children: their own process group, signals forwarded, death with the launcher,
and the temporary folders the launcher makes for them.

:func:`run` starts a command in its own session (so its process group is its own and a terminal's
Ctrl-C reaches the launcher only), and:

- forwards SIGINT and SIGTERM to the child's process group and waits for it; a second signal, or
  a child still running :data:`GRACE_S` seconds after the first, gets SIGKILL. Once the child
  is gone it raises :class:`Interrupted` (a KeyboardInterrupt) holding the child's exit code;
- makes the child die with the launcher, even when the launcher gets SIGKILL: on Linux the
  child asks the kernel for SIGKILL at the launcher's death (``prctl(PR_SET_PDEATHSIG)``, set
  between fork and exec); with ``watch_pipe`` the child also gets the read end of a pipe whose
  only write end the launcher holds, named by ``$SOFTSHADOW_PARENT_PIPE`` (launcher/boot.py
  watches it and kills its group at end of file: platforms without prctl);
- stops the child's group when the launcher stops on Ctrl-Z (SIGTSTP) and goes on with it;
- runs it past ``timeout`` seconds at most (then SIGTERM, SIGKILL 10 s later; returns None).

:func:`temp_folder` makes ``$TMPDIR/softshadow-KIND-PID-XXXXXXXX`` (PID: the launcher's) and
removes it on every exit path the launcher controls; what a killed launcher leaves,
:func:`sweep_stale` (run before each new folder is made) removes once its owner PID is gone.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from . import say

#: Seconds a child may take to stop after the first forwarded signal before it gets SIGKILL.
GRACE_S = 20.0
#: Seconds a child past its timeout may take to stop after SIGTERM before it gets SIGKILL.
TIMEOUT_GRACE_S = 10.0
#: The signals forwarded to the child's process group.
FORWARDED = (signal.SIGINT, signal.SIGTERM)
#: The environment variable naming the child's end of the parent pipe (a file descriptor).
PARENT_PIPE_ENV = "SOFTSHADOW_PARENT_PIPE"
#: A temporary folder of the launcher's: ``softshadow-KIND-PID-XXXXXXXX``.
TEMP_NAME = re.compile(r"softshadow-(run|test)-(\d+)-[a-z0-9_]+")
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM reached the launcher while a child ran; the child has ended.

    ``returncode``: the child's (130: it stopped itself and said so in one line)."""

    def __init__(self, signum: int, returncode: int):
        super().__init__(signal.Signals(signum).name)
        self.signum, self.returncode = signum, returncode


# ------------------------------------------------------------------------ dying with the parent

def _prctl():
    """Linux's prctl from the C library, or None (not Linux, no ctypes)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def _preexec(die_with_parent: bool, hold_signals: bool):
    """The ``preexec_fn`` (between fork and exec) of a child: with ``die_with_parent`` it asks
    Linux for SIGKILL when the launcher dies (``PR_SET_PDEATHSIG``); with ``hold_signals`` it
    blocks SIGINT and SIGTERM, so that one forwarded before the child installed its handlers
    waits, pending, until it unblocks them (launcher/boot.py does). None when it has no work."""
    prctl = _prctl() if die_with_parent else None
    if prctl is None and not hold_signals:
        return None
    parent = os.getpid()

    def preexec():
        if hold_signals:
            signal.pthread_sigmask(signal.SIG_BLOCK, FORWARDED)
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
            if os.getppid() != parent:  # the launcher died before the prctl took effect
                os._exit(128 + signal.SIGKILL)

    return preexec


# ------------------------------------------------------------------------ running one child

def _kill_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _stop_for_timeout(proc: subprocess.Popen) -> None:
    """SIGTERM to the child's group, then SIGKILL after TIMEOUT_GRACE_S."""
    _kill_group(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=TIMEOUT_GRACE_S)
    except subprocess.TimeoutExpired:
        _kill_group(proc.pid, signal.SIGKILL)
        proc.wait()


def run(cmd: list[str], *, env: dict | None = None, cwd=None, timeout: float | None = None,
        watch_pipe: bool = False, hold_signals: bool = False,
        die_with_parent: bool = True) -> int | None:
    """Run ``cmd`` as described in the module docstring; its return code (negative: killed by
    that signal), or None when it ran past ``timeout`` seconds and was stopped. Raises
    :class:`Interrupted` after the child ended when SIGINT or SIGTERM came meanwhile.
    ``hold_signals``: the child starts with SIGINT and SIGTERM blocked (see :func:`_preexec`);
    ``die_with_parent=False`` leaves out the prctl (the parent pipe alone: a test's knob)."""
    received: list[int] = []  # the signals that came, in order
    first_at = [0.0]
    child = []  # the Popen, once started
    sent = [0]  # how many were passed on

    def pass_on():
        if child and sent[0] < len(received):  # a second signal: no more waiting
            _kill_group(child[0].pid, received[0] if len(received) == 1 else signal.SIGKILL)
            sent[0] = len(received)

    def forward(signum, frame):
        received.append(signum)
        if len(received) == 1:
            first_at[0] = time.monotonic()
        pass_on()

    def suspend(signum, frame):  # Ctrl-Z: the child's group stops and goes on with the launcher
        if child:
            _kill_group(child[0].pid, signal.SIGSTOP)
        os.kill(os.getpid(), signal.SIGSTOP)
        if child:
            _kill_group(child[0].pid, signal.SIGCONT)

    # A signal the launcher ignores (SIGINT of a background job in a script) stays ignored.
    before = {sig: signal.signal(sig, forward) for sig in FORWARDED
              if signal.getsignal(sig) != signal.SIG_IGN}
    if signal.getsignal(signal.SIGTSTP) == signal.SIG_DFL:
        before[signal.SIGTSTP] = signal.signal(signal.SIGTSTP, suspend)
    read_end = write_end = None
    try:
        env = dict(os.environ if env is None else env)
        pass_fds = ()
        if watch_pipe:
            read_end, write_end = os.pipe()
            env[PARENT_PIPE_ENV] = str(read_end)
            pass_fds = (read_end,)
        else:
            env.pop(PARENT_PIPE_ENV, None)
        proc = subprocess.Popen(cmd, env=env, cwd=cwd, start_new_session=True, pass_fds=pass_fds,
                                preexec_fn=_preexec(die_with_parent, hold_signals))
        child.append(proc)
        if read_end is not None:
            os.close(read_end)
            read_end = None
        pass_on()  # what came while it started
        started, killed = time.monotonic(), False
        while True:
            try:
                code = proc.wait(timeout=0.1)
                break
            except subprocess.TimeoutExpired:
                pass
            now = time.monotonic()
            if received and not killed and now - first_at[0] > GRACE_S:
                say(f"the child did not stop within {GRACE_S:.0f} s of "
                    f"{signal.Signals(received[0]).name}: killed")
                _kill_group(proc.pid, signal.SIGKILL)
                killed = True
            elif not received and timeout is not None and now - started > timeout:
                _stop_for_timeout(proc)
                code = None
                break
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)
        for fd in (read_end, write_end):
            if fd is not None:
                os.close(fd)
    if received:
        raise Interrupted(received[0], code)
    return code


# ------------------------------------------------------------------------ temporary folders

def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def sweep_stale(parent: str | None = None) -> list[str]:
    """Remove the launcher's temporary folders in ``parent`` ($TMPDIR by default) whose owner
    PID is gone (left by a launcher that was killed); returns the paths removed."""
    parent = parent or tempfile.gettempdir()
    try:
        names = os.listdir(parent)
    except OSError:
        return []
    removed = []
    for name in names:
        m = TEMP_NAME.fullmatch(name)
        if not m or int(m.group(2)) == os.getpid() or _pid_alive(int(m.group(2))):
            continue
        path = os.path.join(parent, name)
        try:
            st = os.lstat(path)
        except OSError:
            continue
        if not os.path.isdir(path) or os.path.islink(path) or st.st_uid != os.getuid():
            continue
        shutil.rmtree(path, ignore_errors=True)
        if not os.path.lexists(path):
            removed.append(path)
    return removed


@contextlib.contextmanager
def temp_folder(kind: str):
    """``$TMPDIR/softshadow-KIND-PID-XXXXXXXX`` (KIND ``run`` or ``test``), removed on leaving
    (returns, exceptions, Ctrl-C, SIGTERM); stale ones are swept first."""
    sweep_stale()
    path = tempfile.mkdtemp(prefix=f"softshadow-{kind}-{os.getpid()}-")
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)
