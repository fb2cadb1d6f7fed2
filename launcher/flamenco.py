"""Flamenco's Manager and Worker for the farm tests, built once from the vendored source.

``binaries()`` builds ``flamenco-manager`` and ``flamenco-worker`` with Go from the source in
``../shared/vendor/flamenco`` (``source_dir``) into a cache folder
``$SOFTSHADOW_FLAMENCO_CACHE`` (default ``~/.cache/softshadow/flamenco``) under a key hashed
from every source file and ``go version``: an unchanged source is never built again. A build
goes into a temporary folder renamed into place, so concurrent or killed builds never leave a
half-built pair under the key. ``./softshadow flamenco`` builds (or finds) them and prints
their paths. ``missing()`` says why the farm tests cannot run here (no Go, no source), or None.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from . import REPO, LauncherError, say

SOURCE_ENV = "SOFTSHADOW_FLAMENCO_SRC"
CACHE_ENV = "SOFTSHADOW_FLAMENCO_CACHE"
NAMES = ("flamenco-manager", "flamenco-worker")
VENDORED = Path("shared") / "vendor" / "flamenco"


def _main_checkout() -> Path:
    """The main checkout of this repository (a git worktree's ``.git`` file names it)."""
    git = REPO / ".git"
    if git.is_file():
        text = git.read_text(encoding="utf-8", errors="replace").strip()
        if text.startswith("gitdir:"):
            gitdir = Path(text.split(":", 1)[1].strip())
            if gitdir.parent.name == "worktrees":
                return gitdir.parent.parent.parent
    return REPO


def source_dir() -> Path | None:
    """The Flamenco source: ``$SOFTSHADOW_FLAMENCO_SRC``, else ``../shared/vendor/flamenco``
    beside this checkout (or beside its main checkout, for a git worktree); None if absent."""
    if os.environ.get(SOURCE_ENV):
        candidates = [Path(os.environ[SOURCE_ENV])]
    else:
        candidates = [REPO.parent / VENDORED, _main_checkout().parent / VENDORED]
    for path in candidates:
        if (path / "go.mod").is_file() and (path / "cmd").is_dir():
            return path.resolve()
    return None


def go_exe() -> str | None:
    """The ``go`` command (PATH, else /usr/local/go/bin/go), or None."""
    found = shutil.which("go")
    if found:
        return found
    fallback = Path("/usr/local/go/bin/go")
    return str(fallback) if fallback.is_file() else None


def missing() -> str | None:
    """Why Flamenco cannot be built here, or None."""
    if go_exe() is None:
        return "Go is not installed (no 'go' on PATH or in /usr/local/go/bin)"
    if source_dir() is None:
        return (f"no Flamenco source: set ${SOURCE_ENV} or put it in ../{VENDORED} beside "
                "the checkout")
    return None


def _key(src: Path, go: str) -> str:
    digest = hashlib.sha256()
    version = subprocess.run([go, "version"], capture_output=True, text=True, check=False)
    digest.update(version.stdout.encode())
    for path in sorted(p for p in src.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(src)).encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "softshadow" / "flamenco")


def binaries() -> tuple[Path, Path]:
    """(manager, worker) executables, built into the cache unless already in it;
    LauncherError when Go or the source is missing or the build fails."""
    why = missing()
    if why:
        raise LauncherError(why)
    src, go = source_dir(), go_exe()
    target = cache_dir() / _key(src, go)
    paths = tuple(target / name for name in NAMES)
    if all(p.is_file() for p in paths):
        return paths
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=target.parent))
    say(f"building Flamenco from {src} into {target} (minutes the first time)")
    try:
        env = dict(os.environ, GOFLAGS="-buildvcs=false")
        result = subprocess.run([go, "build", "-o", str(tmp) + os.sep,
                                 "./cmd/flamenco-manager", "./cmd/flamenco-worker"],
                                cwd=src, env=env, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise LauncherError(f"go build of Flamenco in {src} failed: "
                                f"{result.stderr.strip()[-2000:]}")
        try:
            tmp.rename(target)
        except OSError:  # another build got there first
            if not all(p.is_file() for p in paths):
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return paths


def cmd_flamenco(args: list[str]) -> int:
    """``./softshadow flamenco``: build (or find) the Manager and Worker; print their paths."""
    if args:
        raise LauncherError("flamenco takes no arguments")
    for path in binaries():
        print(path, flush=True)
    return 0
