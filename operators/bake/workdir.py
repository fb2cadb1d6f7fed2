"""The bake's output folder and its work folders.

A bake writes each frame into ``DIR/.softshadow-tmp-<pid>/<frame>/`` (``work_root``) and renames
the files into ``DIR`` once the frame is complete; bake.json is written atomically through
``.softshadow-tmp-bake.json.<pid>`` (``softshadow_addon.atomic``). ``remove_stale_work`` removes
both kinds of temporary left by a bake whose process is gone (killed).
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import bpy

from ...softshadow_addon.atomic import TMP_PREFIX
from .. import files
from .options import BakeInputError

MANIFEST_NAME = "bake.json"
#: a work folder ``<TMP_PREFIX><pid>`` or bake.json's temporary ``<TMP_PREFIX>bake.json.<pid>``
_STALE = re.compile(re.escape(TMP_PREFIX) + r"(?:" + re.escape(MANIFEST_NAME) + r"\.)?(\d+)")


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
    return out_dir / f"{TMP_PREFIX}{os.getpid()}"


def _pid_alive(pid: int) -> bool:
    """Is process ``pid`` still running? A zombie (killed, not yet reaped by its new parent:
    seconds, on some systems) has stopped writing for good and counts as gone."""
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


def remove_stale_work(out_dir: Path) -> list[str]:
    """Remove ``.softshadow-tmp-<pid>`` work folders (and ``.softshadow-tmp-bake.json.<pid>``
    files) of bakes whose process is gone (killed) or of this process; returns their names.
    Work of another running bake is left alone."""
    removed = []
    for entry in out_dir.iterdir():
        m = _STALE.fullmatch(entry.name)
        if m and (int(m.group(1)) == os.getpid() or not _pid_alive(int(m.group(1)))):
            if entry.is_dir():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)
            removed.append(entry.name)
    return removed
