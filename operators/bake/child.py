"""The UI bake's child process: a background bake started, read and stopped without waiting.

``command(args)`` is the one place where real Blender and the bpy module differ: real Blender
runs ``child_boot.py`` as ``bpy.app.binary_path -b --python child_boot.py -- ADDON_DIR ARGS``
(with the user's preferences, as a render manager runs it: render devices, the installed
add-on); the bpy module (``bpy.app.binary_path`` is empty there) as ``sys.executable -P
child_boot.py ADDON_DIR ARGS``. ``ARGS`` are operators/cli.py's (``bake FILE -o DIR ...``).

``Child(argv)`` starts it (its stdin a pipe only this process writes to: the child dies with
it) and reads its stdout and stderr in two daemon threads, so no call here ever blocks:
``progress`` is the last ``softshadow: [ 42%] frame 3: evaluate`` line as (fraction in [0, 1],
text), ``returncode`` None while it runs. ``stop()`` asks it to stop (SIGINT: it finishes the
step it is in, keeps finished frames and exits 130); ``poll()`` escalates to terminate and kill
when it has not stopped STOP_GRACE_S seconds later. ``error_line()`` is its one line to report.
"""

from __future__ import annotations

import collections
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import bpy

BOOT = Path(__file__).with_name("child_boot.py")
ADDON_DIR = Path(__file__).resolve().parents[2]  # the extension's root (its __init__.py)
PROGRESS = re.compile(r"softshadow: \[\s*(\d+)%\] (.*)")
#: seconds after a stop request before the next signal of STOP_SIGNALS is sent
STOP_GRACE_S = 10.0
#: what stop() sends, in turn, while the child is still running (POSIX: SIGINT is Ctrl-C)
STOP_SIGNALS = ((signal.SIGINT if os.name == "posix" else signal.SIGTERM), signal.SIGTERM,
                getattr(signal, "SIGKILL", signal.SIGTERM))
READ_GRACE_S = 2.0  # seconds poll() waits, over ticks, for the child's last lines after it exits
ERROR_MARK = re.compile(r"\berror: ")
STDERR_LINES = 200  # the child's last stderr lines kept for its error report
STDOUT_LINES = 1000  # and stdout lines (a render prints many)


def command(args) -> list[str]:
    """The child's command line for cli.py's ``args`` (the one real Blender / bpy module
    difference, above)."""
    if bpy.app.binary_path:  # real Blender: its own binary in background mode
        return [bpy.app.binary_path, "--background", "--python-exit-code", "1",
                "--python", str(BOOT), "--", str(ADDON_DIR), *map(str, args)]
    return [sys.executable, "-P", str(BOOT), str(ADDON_DIR), *map(str, args)]


class Child:
    """One child process (see the module docstring). ``lines``: its last stdout lines."""

    def __init__(self, argv, *, env=None):
        self.argv = list(argv)
        self.progress = (0.0, "starting the bake process")
        self.lines: collections.deque = collections.deque(maxlen=STDOUT_LINES)
        self.stderr: collections.deque = collections.deque(maxlen=STDERR_LINES)
        self._stops: list[float] = []  # when each of STOP_SIGNALS was sent
        self._exited = None  # when poll() first saw it gone
        self._proc = subprocess.Popen(
            self.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True, encoding="utf-8", errors="replace", bufsize=1, env=env)
        self._readers = [threading.Thread(target=self._read, args=(stream, sink), daemon=True,
                                          name=f"softshadow-child-{name}")
                         for name, stream, sink in (("out", self._proc.stdout, self._out),
                                                    ("err", self._proc.stderr,
                                                     self.stderr.append))]
        for reader in self._readers:
            reader.start()

    @property
    def pid(self) -> int:
        return self._proc.pid

    @staticmethod
    def _read(stream, sink) -> None:
        for line in stream:
            sink(line.rstrip("\n"))

    def _out(self, line: str) -> None:
        self.lines.append(line)
        match = PROGRESS.fullmatch(line.strip())
        if match:
            self.progress = (min(int(match.group(1)), 100) / 100.0, match.group(2))

    @property
    def stopping(self) -> bool:
        return bool(self._stops)

    def stop(self) -> None:
        """Ask the child to stop (the first of STOP_SIGNALS); returns at once."""
        if not self._stops:
            self._signal(0)

    def _signal(self, index: int) -> None:
        self._stops.append(time.monotonic())
        if self._proc.poll() is None:
            try:
                self._proc.send_signal(STOP_SIGNALS[index])
            except OSError:  # gone meanwhile
                pass

    def poll(self):
        """The exit code, or None while it runs; after ``stop()``, the next of STOP_SIGNALS
        once STOP_GRACE_S has passed since the last. Never waits."""
        code = self._proc.poll()
        if code is None and self._stops and len(self._stops) < len(STOP_SIGNALS) \
                and time.monotonic() - self._stops[-1] > STOP_GRACE_S:
            self._signal(len(self._stops))
        if code is not None:
            self._close_stdin()
            self._exited = self._exited or time.monotonic()
            if any(r.is_alive() for r in self._readers) \
                    and time.monotonic() - self._exited < READ_GRACE_S:
                return None  # its last lines are on their way
        return code

    @property
    def returncode(self):
        return self._proc.returncode

    def error_line(self) -> str:
        """The child's one line to report: its last ``error:`` line on stderr, else its last
        stderr line, else how it ended."""
        lines = [line.strip() for line in self.stderr if line.strip()]
        marked = [line for line in lines if ERROR_MARK.search(line)]
        if marked:
            return marked[-1]
        if lines:
            return lines[-1]
        code = self._proc.returncode
        return f"the bake process ended with {'signal ' + str(-code) if code < 0 else code}"

    def _close_stdin(self) -> None:
        if self._proc.stdin and not self._proc.stdin.closed:
            try:
                self._proc.stdin.close()
            except OSError:
                pass

    def kill(self, wait_s: float = 2.0) -> None:
        """Kill the child now (the operator is gone: file loaded, Blender closing) and reap
        it, waiting up to ``wait_s`` seconds."""
        if self._proc.poll() is None:
            self._proc.kill()
        self._close_stdin()
        try:
            self._proc.wait(wait_s)
        except subprocess.TimeoutExpired:
            pass
