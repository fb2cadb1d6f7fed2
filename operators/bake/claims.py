"""Claims in a shared output folder: which bake process owns a frame, or bake.json's lock.

Any number of bake processes, on one machine or on several sharing the folder over NFS-like
storage, may write into one output folder. What they share is kept in ``DIR/.softshadow-farm/``
(``FARM_DIR``) as small files; no fcntl/flock lock is used (not reliable over NFS).

- **Owner.** A process is named ``<host>-<pid>`` (``owner_name``): pids alone collide between
  machines. Its presence file ``bakes/<owner>.json`` holds the bake set it joined (``records``).
- **Claim.** A claim is a file made with ``O_CREAT | O_EXCL`` (atomic on local disks and on
  NFS v3 and later), holding its owner's host, pid and a random token. Whoever made the file
  holds the claim; releasing it removes the file (only when the token is still ours).
- **Heartbeat.** A daemon thread (``Heartbeat``) touches every claim and the presence file the
  process holds every ``heartbeat_s`` seconds (a Python thread runs during Blender's renders).
- **Stale.** A claim is stale when its owner is on this host and its pid is gone (or a zombie),
  or when its modification time is older than ``stale_timeout()`` seconds (default
  ``DEFAULT_STALE_S``; ``$SOFTSHADOW_CLAIM_TIMEOUT``). The age is measured against the mtime of
  the shared folder, touched just before (``Folder.server_now``), so the
  clocks of the machines never matter: only the storage's own clock.
- **Take-over.** A stale claim is broken by whoever first makes ``<claim>.break`` with
  ``O_EXCL``; it checks again that the claim is the same stale one (same token), removes it and
  makes its own. A ``.break`` file left by a process killed while breaking is itself stale
  after the timeout.

Times are seconds; no bpy here.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import socket
import threading
import time
from pathlib import Path

#: the folder of the shared files in an output folder
FARM_DIR = ".softshadow-farm"
#: the stale timeout (s) without $SOFTSHADOW_CLAIM_TIMEOUT: a heartbeat missed for this long
DEFAULT_STALE_S = 300.0
STALE_ENV = "SOFTSHADOW_CLAIM_TIMEOUT"
#: how often a waiting process looks again (s)
POLL_S = 0.5
SUBDIRS = ("claims", "records", "bakes")


def host_name() -> str:
    """This machine's name, made safe for file names ([A-Za-z0-9._] kept, others '_')."""
    return re.sub(r"[^A-Za-z0-9._]", "_", socket.gethostname() or "host")


def owner_name(pid: int | None = None) -> str:
    """``<host>-<pid>`` of this process (or of ``pid`` on this host)."""
    return f"{host_name()}-{os.getpid() if pid is None else pid}"


def parse_owner(name: str) -> tuple[str, int] | None:
    """(host, pid) of an owner name ``<host>-<pid>``, or None."""
    m = re.fullmatch(r"(.+)-(\d+)", name)
    return (m.group(1), int(m.group(2))) if m else None


def stale_timeout() -> float:
    """Seconds without a heartbeat after which a claim is stale ($SOFTSHADOW_CLAIM_TIMEOUT)."""
    try:
        value = float(os.environ.get(STALE_ENV, DEFAULT_STALE_S))
    except ValueError:
        return DEFAULT_STALE_S
    return value if value > 0 else DEFAULT_STALE_S


def pid_alive(pid: int) -> bool:
    """Is process ``pid`` of this machine still running? A zombie (killed, not yet reaped by
    its new parent: seconds, on some systems) has stopped writing for good and counts as gone."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists but belongs to someone else
        pass
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:  # no /proc (not Linux), or gone meanwhile: trust kill()
        return True
    return stat.rsplit(")", 1)[-1].split()[:1] != ["Z"]


def _make_exclusive(path: Path, data: dict) -> bool:
    """Make ``path`` holding ``data`` as JSON if it does not exist (O_EXCL); False if it does.
    Its folder is made again if the last bake out of the folder removed it meanwhile."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL
    try:
        fd = os.open(path, flags, 0o644)
    except FileExistsError:
        return False
    except FileNotFoundError:
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(path, flags, 0o644)
        except FileExistsError:
            return False
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh)
    except BaseException:  # a full disk: no claim left that nobody holds
        path.unlink(missing_ok=True)
        raise
    return True


def read_claim(path: Path) -> dict | None:
    """A claim file's content with its ``mtime`` (s), or None when it is gone; an unreadable
    or half-written one reads as ``{"mtime": ...}`` (judged by its age only)."""
    try:
        st = os.stat(path)
        text = Path(path).read_text(encoding="utf-8")
    except OSError:
        return None
    try:
        data = json.loads(text)
    except ValueError:
        data = {}
    return {**(data if isinstance(data, dict) else {}), "mtime": st.st_mtime}


class Folder:
    """The shared files of one output folder for this process: claims, locks, presence."""

    def __init__(self, out_dir: Path):
        self.root = Path(out_dir) / FARM_DIR
        self.owner = owner_name()
        self.host = host_name()
        self.timeout = stale_timeout()
        self.make_dirs()
        self.presence = self.root / "bakes" / f"{self.owner}.json"
        self.held: dict[Path, str] = {}  # claim path -> our token
        self._guard = threading.Lock()

    def make_dirs(self) -> None:
        for sub in SUBDIRS:
            (self.root / sub).mkdir(parents=True, exist_ok=True)

    def live_owners(self, now: float | None = None) -> dict[str, dict]:
        """{owner: presence content} of the other bakes at work in the folder."""
        now = self.server_now() if now is None else now
        out = {}
        for path in (self.root / "bakes").glob("*.json"):
            owner = path.name[:-len(".json")]
            if owner != self.owner and self.owner_live(owner, now):
                out[owner] = read_claim(path) or {}
        return out

    def remove_if_last(self) -> bool:
        """The last bake out of the folder (no other live bake, checked under the ``bakes``
        lock) removes the shared folder: records, claims and presence files left (bake.json
        lists the frames; ``--resume`` reads it). True when removed."""
        with self.lock("bakes"):
            if self.live_owners():
                return False
            for sub in SUBDIRS:
                for path in (self.root / sub).glob("*"):
                    path.unlink(missing_ok=True)
                with contextlib.suppress(OSError):
                    (self.root / sub).rmdir()
            for path in self.root.glob("*"):  # locks of killed bakes, their .break files:
                if path.name != "bakes.lock" and path.is_file():  # no live bake holds any
                    path.unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            self.root.rmdir()
        return not self.root.exists()

    # ----------------------------------------------------------------------- the clock
    def server_now(self) -> float:
        """The storage's 'now' (s): the mtime of the shared folder, touched now (``utime``
        without times: the storage sets its own clock, on NFS the server's)."""
        try:
            os.utime(self.root)
        except FileNotFoundError:  # removed by the last bake out of the folder
            self.make_dirs()
            os.utime(self.root)
        return os.stat(self.root).st_mtime

    def is_stale(self, info: dict | None, now: float | None = None) -> bool:
        """Is a claim (``read_claim``'s dict) stale: dead owner on this host, or no heartbeat
        for ``self.timeout`` seconds by the storage's clock?"""
        if info is None:
            return True
        if info.get("host") == self.host and isinstance(info.get("pid"), int) \
                and info.get("pid") != os.getpid() and not pid_alive(info["pid"]):
            return True
        now = self.server_now() if now is None else now
        return now - info["mtime"] > self.timeout

    def owner_live(self, owner: str, now: float) -> bool:
        """Is bake process ``owner`` (``<host>-<pid>``) still at work (its presence file)?"""
        parsed = parse_owner(owner)
        if parsed is None:
            return False
        info = read_claim(self.root / "bakes" / f"{owner}.json")
        if info is None:
            return False
        return not self.is_stale({**info, "host": parsed[0], "pid": parsed[1]}, now)

    # ----------------------------------------------------------------------- claims
    def try_claim(self, path: Path) -> bool:
        """Take the claim file ``path`` (made now, or taken over when stale); False when a live
        process holds it."""
        token = secrets.token_hex(8)
        data = {"host": self.host, "pid": os.getpid(), "owner": self.owner, "token": token}
        if not _make_exclusive(path, data):
            info = read_claim(path)
            if info is not None and not self.is_stale(info):
                return False
            if not self._break(path, info, data):
                return False
        with self._guard:
            self.held[path] = token
        return True

    def _break(self, path: Path, seen: dict | None, data: dict) -> bool:
        breaker = path.with_name(path.name + ".break")
        if not _make_exclusive(breaker, {"owner": self.owner}):
            info = read_claim(breaker)
            if info is not None and self.is_stale({"mtime": info["mtime"]}):
                breaker.unlink(missing_ok=True)  # its breaker was killed while breaking
            return False
        try:
            now = read_claim(path)
            same = now is None or (seen is not None and now.get("token") == seen.get("token")
                                   and self.is_stale(now))
            if not same:
                return False
            path.unlink(missing_ok=True)
            return _make_exclusive(path, data)
        finally:
            breaker.unlink(missing_ok=True)

    def release(self, path: Path) -> None:
        """Give up the claim ``path`` (removed only while the token in it is still ours)."""
        with self._guard:
            token = self.held.pop(path, None)
        info = read_claim(path)
        if token is not None and info is not None and info.get("token") == token:
            path.unlink(missing_ok=True)

    @contextlib.contextmanager
    def lock(self, name: str):
        """Hold the lock ``<FARM_DIR>/<name>.lock`` (a claim, waited for) inside the block."""
        path = self.root / f"{name}.lock"
        while not self.try_claim(path):
            time.sleep(0.02)
        try:
            yield
        finally:
            self.release(path)

    def beat(self) -> None:
        """Touch every held claim and the presence file: we are alive."""
        with self._guard:
            paths = [self.presence, *self.held]
        for path in paths:
            with contextlib.suppress(OSError):
                os.utime(path)


class Heartbeat:
    """A daemon thread calling ``folder.beat()`` every ``interval`` seconds until stopped."""

    def __init__(self, folder: Folder, interval: float | None = None):
        self.folder = folder
        self.interval = interval if interval is not None else max(0.2, folder.timeout / 6)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="softshadow-heartbeat",
                                        daemon=True)

    def _run(self):
        while not self._stop.wait(self.interval):
            self.folder.beat()

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=5)
        return False
