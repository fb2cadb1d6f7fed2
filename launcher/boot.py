"""The in-Blender boot: run by a bpy venv's python as ``python -P boot.py REPO COMMAND ARGS``.

Loads the add-on from the checkout ``REPO`` as package ``softshadow`` (through a symlink in a
temporary folder), with Blender's user folders in that temporary folder too, registers it, then
hands ``COMMAND ARGS`` to ``softshadow.operators.cli.main`` and exits with its code.

The temporary folder is ``$SOFTSHADOW_RUN_DIR`` when the launcher made one (launcher/blender.py:
the launcher removes it too), else one of its own, ``softshadow-run-PID-*``. It is removed on
the way out. ``$SOFTSHADOW_PARENT_PIPE`` (launcher/children.py) names the read end of a pipe
whose one write end the launcher holds: at its end of file (the launcher died, SIGKILL
included) this process group is killed, so no frame starts after the launcher is gone.

Signals: SIGTERM is handled like Ctrl-C. The launcher starts this program with both blocked
(one that comes during Python's own start-up stays pending); one that comes before or while
bpy and the add-on load is held until they have loaded (an interrupt inside bpy's start-up
prints its tracebacks and loads on half-broken), then acted on. An interrupt prints one line
(``softshadow: interrupted``, or cli.main's own) and exits 130, never a traceback.

Unlike the rest of ``launcher/``, this file imports bpy and the add-on: it is a program, never
imported by the launcher. ``-P`` keeps launcher/ off ``sys.path`` (its module names must not
shadow anything bpy imports). It ends with ``os._exit``: bpy's own teardown at exit can segfault
(4.2) or hang (4.5). Exit codes: cli.main's, 130 Ctrl-C or SIGTERM, 1 for a traceback.
"""

import os
import shutil
import signal
import stat
import sys
import tempfile
import threading
import traceback

USER_FOLDERS = (("BLENDER_USER_CONFIG", "config"), ("BLENDER_USER_SCRIPTS", "scripts"),
                ("BLENDER_USER_EXTENSIONS", "extensions"), ("BLENDER_USER_DATAFILES", "datafiles"))
RUN_DIR_ENV = "SOFTSHADOW_RUN_DIR"  # launcher/blender.py
PARENT_PIPE_ENV = "SOFTSHADOW_PARENT_PIPE"  # launcher/children.py
INTERRUPTED_LINE = "softshadow: interrupted"
STOPPING = (signal.SIGINT, signal.SIGTERM)


class HeldSignal:
    """A signal handler that only notes the first signal (``signum``), acted on later."""

    def __init__(self):
        self.signum = None

    def __call__(self, signum, frame):
        if self.signum is None:
            self.signum = signum


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def watch_parent(fd: int) -> bool:
    """Kill this process's group (or this process, if it leads none) once ``fd``, a pipe's read
    end, reads end of file. Starts a daemon thread; False (nothing started) when ``fd`` is not
    an open pipe."""
    try:
        if not stat.S_ISFIFO(os.fstat(fd).st_mode):
            return False
    except OSError:
        return False

    def wait():
        try:
            while os.read(fd, 512):
                pass
        except OSError:
            pass
        if os.getpgrp() == os.getpid():
            os.killpg(os.getpgrp(), signal.SIGKILL)
        os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=wait, name="softshadow-parent-watch", daemon=True).start()
    return True


def load(repo: str, tmp: str):
    """Register the checkout's add-on with user folders under ``tmp``; returns its cli module."""
    for var, sub in USER_FOLDERS:
        os.makedirs(os.path.join(tmp, sub))
        os.environ[var] = os.path.join(tmp, sub)
    pkg = os.path.join(tmp, "pkg")
    os.makedirs(pkg)
    os.symlink(repo, os.path.join(pkg, "softshadow"), target_is_directory=True)
    sys.path.insert(0, pkg)
    import bpy  # noqa: F401  (after the user folders above)
    import softshadow

    softshadow.register()
    from softshadow.operators import cli

    return cli


def main() -> None:
    held = HeldSignal()
    for sig in STOPPING:
        signal.signal(sig, held)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOPPING)  # the launcher starts it with them held
    pipe = os.environ.pop(PARENT_PIPE_ENV, "")
    if pipe.isdigit():
        watch_parent(int(pipe))
    repo, argv = sys.argv[1], sys.argv[2:]
    tmp = os.environ.pop(RUN_DIR_ENV, "") or tempfile.mkdtemp(
        prefix=f"softshadow-run-{os.getpid()}-")
    code = 1
    try:
        cli = load(repo, tmp)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, _interrupt)
        if held.signum is not None:
            raise KeyboardInterrupt(signal.Signals(held.signum).name)
        code = cli.main(argv)
        code = 0 if code is None else int(code)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except KeyboardInterrupt:
        print(INTERRUPTED_LINE, file=sys.stderr, flush=True)
        code = 130
    except BaseException:
        traceback.print_exc()
        code = 1
    finally:
        for sig in STOPPING:  # nothing below may be interrupted
            signal.signal(sig, signal.SIG_IGN)
        shutil.rmtree(tmp, ignore_errors=True)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # skip bpy's teardown: it can segfault (4.2) or hang (4.5) at exit


if __name__ == "__main__":
    main()
