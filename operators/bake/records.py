"""Per-frame records of an output folder, the bake set a process joins, and bake.json rebuilt.

Every finished (or failed) frame gets one small JSON record,
``DIR/.softshadow-farm/records/frame_<F>.json``, written atomically (a temporary named for its
owner ``<host>-<pid>``, then ``os.replace``) by the one process holding the frame's claim
(``claims/frame_<F>.claim``, see ``claims``). A record is ``{"format": RECORD_FORMAT,
"version": RECORD_VERSION, "set", "owner", "settings" (bake.json's), "source"
(``manifest.source_of``), "entry" (the frame's bake.json entry)}``. bake.json is rebuilt from
all records made with the same settings, under the folder's ``bake.json`` lock, after every
frame: whatever order processes finish in, the last rebuild lists every finished frame.

**Bake set.** The processes baking into a folder at the same time form one set (an id in
their presence files ``bakes/<owner>.json``). A bake that finds another live bake there joins its
set; one that finds none starts a new set, and without ``--resume`` it first removes the
records of earlier sets, so that bake.json lists only its own frames (as a single bake always
did). A bake without ``--resume`` renders every frame of its range except those another
process of its set has finished; with ``--resume`` it also skips every frame whose record is
done with the same settings and whose files pass ``files.check_complete``.

The last bake out of the folder removes the shared files (``claims.Folder.remove_if_last``);
``--resume`` then rebuilds records from bake.json (the pipeline). No bpy here.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from pathlib import Path

from ...softshadow_addon.atomic import TMP_PREFIX, write_json_atomic
from .. import files
from .claims import Folder

RECORD_FORMAT = "softshadow-frame"
RECORD_VERSION = 1


def record_name(frame: int) -> str:
    return f"frame_{int(frame)}.json"


def frame_files(entry: dict):
    """The files a done frame entry names (relative to DIR), those --resume checks (a
    data-pass frame has no composite)."""
    if "composite" in entry:
        yield entry["composite"]["exr"]
        yield entry["composite"]["png"]
    yield entry["position"]
    if "normal" in entry:
        yield entry["normal"]
    for light in entry["lights"].values():
        yield light["shadow_density"]
    world = entry.get("world") or {}  # the world pass (bake/world_pass.py); skipped: no file
    if "shadow_density" in world:
        yield world["shadow_density"]


def files_complete(out_dir: Path, entry: dict) -> bool:
    """Do all of a done entry's files exist and pass ``files.check_complete``?"""
    try:
        return all(files.is_complete(out_dir / p) for p in frame_files(entry))
    except (KeyError, TypeError, ValueError, AttributeError):  # damaged entry
        return False


class Records:
    """The records of one output folder, seen by one bake process with ``settings``."""

    def __init__(self, folder: Folder, out_dir: Path, settings: dict):
        self.folder = folder
        self.out_dir = Path(out_dir)
        self.settings = settings
        self.dir = folder.root / "records"
        self.set_id = None
        self._cache: dict[str, tuple[tuple, dict | None]] = {}

    # --------------------------------------------------------------------- the set
    def join(self, resume: bool) -> str:
        """Join the set of a live bake in the folder, or start one (removing the records of
        earlier sets unless ``resume``); writes our presence file. Returns the set id."""
        with self.folder.lock("bakes"):
            self.folder.make_dirs()
            live = [info["set"] for info in self.folder.live_owners().values()
                    if isinstance(info.get("set"), str)]
            if live:
                self.set_id = live[0]
            else:
                self.set_id = secrets.token_hex(8)
                if not resume:
                    for path in self.dir.glob("frame_*.json"):
                        path.unlink(missing_ok=True)
            self.folder.make_dirs()
            write_json_atomic(self.folder.presence, {"set": self.set_id,
                                                     "owner": self.folder.owner},
                              tag=self.folder.owner)
        return self.set_id

    def leave(self) -> None:
        """Remove our presence file (the bake is over); the last bake out removes the shared
        folder (``claims.Folder.remove_if_last``)."""
        with contextlib.suppress(OSError):
            self.folder.presence.unlink()
        with contextlib.suppress(OSError):
            self.folder.remove_if_last()

    # --------------------------------------------------------------------- records
    def claim_path(self, frame: int) -> Path:
        """The claim file of ``frame`` (``claims.Folder.try_claim``)."""
        return self.folder.root / "claims" / f"frame_{int(frame)}.claim"

    def write(self, entry: dict, source: dict) -> None:
        """Write the record of ``entry`` (a bake.json frame entry) atomically."""
        self.dir.mkdir(parents=True, exist_ok=True)
        write_json_atomic(self.dir / record_name(entry["frame"]),
                          {"format": RECORD_FORMAT, "version": RECORD_VERSION,
                           "set": self.set_id, "owner": self.folder.owner,
                           "settings": self.settings, "source": source, "entry": entry},
                          tag=self.folder.owner)

    def read(self, frame: int) -> dict | None:
        """The record of ``frame`` (None when missing or not a record)."""
        return self._read(self.dir / record_name(frame))

    def _read(self, path: Path) -> dict | None:
        try:
            st = os.stat(path)
        except OSError:
            return None
        key = (st.st_mtime_ns, st.st_size, st.st_ino)
        cached = self._cache.get(path.name)
        if cached is not None and cached[0] == key:
            return cached[1]
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            data = None
        if not (isinstance(data, dict) and data.get("format") == RECORD_FORMAT
                and isinstance(data.get("entry"), dict)):
            data = None
        self._cache[path.name] = (key, data)
        return data

    def all(self) -> list[dict]:
        """Every readable record in the folder."""
        out = []
        for path in self.dir.glob("frame_*.json"):
            record = self._read(path)
            if record is not None:
                out.append(record)
        return out

    def entries(self) -> list[dict]:
        """The frame entries of every record made with our settings (bake.json's frames)."""
        return [r["entry"] for r in self.all() if r.get("settings") == self.settings]

    def _done(self, record) -> bool:
        return (record is not None and record.get("settings") == self.settings
                and record["entry"].get("status") == "done")

    def done_in_set(self, frame: int) -> bool:
        """Has a bake of our set finished ``frame`` (with our settings)?"""
        record = self.read(frame)
        return self._done(record) and record.get("set") == self.set_id

    def done_complete(self, frame: int) -> bool:
        """Is ``frame`` done with our settings, its files complete (what --resume trusts)?"""
        record = self.read(frame)
        return self._done(record) and files_complete(self.out_dir, record["entry"])

    def kept(self) -> dict:
        """{frame: entry} of every done record with our settings and complete files."""
        return {int(r["entry"]["frame"]): r["entry"] for r in self.all()
                if self._done(r) and files_complete(self.out_dir, r["entry"])}


def stale_temporaries(records_dir: Path) -> list[Path]:
    """Temporaries of record writes in ``records_dir`` (``.softshadow-tmp-<name>.<owner>``)."""
    try:
        return [p for p in records_dir.iterdir() if p.name.startswith(TMP_PREFIX)]
    except OSError:
        return []
