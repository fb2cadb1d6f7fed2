"""The bake's output folder and its work folders.

A bake writes each frame into ``DIR/.softshadow-tmp-<host>-<pid>/<frame>/`` (``work_root``;
``claims.owner_name``: pids alone collide between machines sharing the folder) and renames the
files into ``DIR`` once the frame is complete; bake.json is written atomically through
``.softshadow-tmp-bake.json.<host>-<pid>`` (``softshadow_addon.atomic``). ``remove_stale_work``
removes both kinds of temporary left by a bake whose process is gone (killed): on this host when
its pid is gone, on another host when its presence file in ``DIR/.softshadow-farm/bakes`` is
stale (``claims``). Names with a pid alone (older versions) are judged as this host's.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import bpy

from ...softshadow_addon.atomic import TMP_PREFIX
from .. import files
from . import claims
from .options import BakeInputError

MANIFEST_NAME = "bake.json"
def check_output_dir(out_dir) -> Path:
    """The output folder as an absolute Path ('//' is relative to the .blend), made if missing;
    BakeInputError when it cannot be written (or has a '#', which File Output nodes read as a
    frame number)."""
    path = Path(bpy.path.abspath(str(out_dir))).resolve()
    if "#" in str(path):
        raise BakeInputError(f"output folder {path}: must not contain '#'")
    try:
        return files.check_output_dir(path, make=True)
    except files.OutputPathError as exc:
        raise BakeInputError(str(exc)) from None


def work_root(out_dir: Path) -> Path:
    """This process's work folder in ``out_dir`` (not made here)."""
    return out_dir / f"{TMP_PREFIX}{claims.owner_name()}"


#: kept for callers of the old name
_pid_alive = claims.pid_alive


def _gone(host: str | None, pid: int, out_dir: Path, now: list) -> bool:
    """Is the bake that owns a temporary named (host, pid) gone (or this process)?"""
    if host is None or host == claims.host_name():
        return pid == os.getpid() or not claims.pid_alive(pid)
    if host == "probe":  # the write probe's random name (files.PROBE_PREFIX), not a bake's
        return False
    if not now:
        now.append(claims.Folder(out_dir))
    folder = now[0]
    return not folder.owner_live(f"{host}-{pid}", folder.server_now())


def _owner_of(name: str) -> tuple[str | None, int] | None:
    """(host, or None for a pid-only name of older versions; pid) of a bake's temporary name
    (``.softshadow-tmp-<owner>``, ``.softshadow-tmp-<file>.json.<owner>``), or None."""
    if not name.startswith(TMP_PREFIX):
        return None
    rest = name[len(TMP_PREFIX):]
    if ".json." in rest:
        rest = rest.split(".json.", 1)[1]
    m = re.fullmatch(r"(?:(.+)-)?(\d+)", rest)
    return (m.group(1), int(m.group(2))) if m else None


def _candidates(out_dir: Path):
    """(entry, (host, pid)) of every bake temporary in DIR and its shared folders, and of
    every presence file ``bakes/<owner>.json``."""
    farm = out_dir / claims.FARM_DIR
    for folder in (out_dir, farm / "records", farm / "bakes"):
        try:
            entries = list(folder.iterdir())
        except OSError:
            continue
        for entry in entries:
            owner = _owner_of(entry.name)
            if owner is None and folder.name == "bakes" and entry.name.endswith(".json"):
                owner = claims.parse_owner(entry.name[:-len(".json")])
            if owner is not None:
                yield entry, owner


def remove_stale_work(out_dir: Path) -> list[str]:
    """Remove ``.softshadow-tmp-<owner>`` work folders (and ``.softshadow-tmp-bake.json.<owner>``
    files, records' temporaries, presence files) of bakes whose process is gone (killed) or of
    this process; returns their names. Work of another running bake, on any host, is left
    alone: another host's bake is gone only when its presence file is stale (``claims``)."""
    removed, now = [], []
    for entry, (host, pid) in list(_candidates(out_dir)):
        if entry.name == f"{claims.owner_name()}.json":
            continue  # our own presence: the pipeline removes it
        if not _gone(host, pid, out_dir, now):
            continue
        if entry.is_dir():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry.name)
    return removed
