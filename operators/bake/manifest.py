"""bake.json, the bake's manifest: its one reader, its writer, and what ``--resume`` keeps.

The file (``DIR/bake.json``, docs/bake.md) is ``{"format": MANIFEST_FORMAT, "version":
MANIFEST_VERSION, "blender", "blend_file", "scene", "source" (``source_of``: where the frames
come from), "settings" (the options without frames), "frame_range": [first, last], "frames":
[entry, ...] sorted by frame, "timings_s" (seconds, summed over done frames), "stats",
"dropped" (``export.missing_inputs``' items a bake with ``allow_missing`` went on without),
"warnings" (version 2: ``export.light_warnings``' lines)}``.
A frame entry has ``frame`` and ``status`` ('done' or 'failed' with ``error``); a done entry
names its files relative to DIR (``composite.exr`` / ``.png``, ``position``, ``combined``,
``normal`` when normals were used, per light ``shadow_density``, ``contribution``, ``strength``)
and has ``timings_s`` and ``stats``. Version 2 adds per light ``quantity`` (what the density is:
the model's ``Model.quantity``, e.g. 'irradiance fraction') and ``normals`` (were the receivers'
normals handed to the engine), the frame's ``normal`` file, and ``normals`` in ``settings``;
``light_density`` reads both versions (a version 1 file's densities are solid-angle fractions,
made without normals).

A bake folder belongs to one source: ``check_source`` refuses (``SourceMismatchError``) to
resume into a folder whose bake.json names another .blend, another scene, or the same .blend
changed since (size or modification time), unless forced.
"""

from __future__ import annotations

import datetime
import json
import os
from pathlib import Path

import bpy

from ...softshadow_addon.atomic import write_json_atomic
from .. import files
from .options import BakeInputError
from .records import frame_files
from .workdir import MANIFEST_NAME

MANIFEST_FORMAT = "softshadow-bake"
MANIFEST_VERSION = 2
#: the versions ``read_manifest`` accepts (1: before normals)
READABLE_VERSIONS = (1, 2)
#: what a version 1 bake.json's densities are (no ``quantity`` key then)
LEGACY_QUANTITY = "solid-angle fraction"


class SourceMismatchError(BakeInputError):
    """--resume into a folder baked from another source (file, scene or file version)."""


def source_of(scene) -> dict:
    """bake.json's ``source``: ``blend_path`` (absolute), ``size`` (bytes) and ``mtime_ns``
    (modification time, ns since the epoch) of the open .blend as it is on disk (all None for
    a file never saved), and ``scene`` (the scene's name)."""
    path = bpy.data.filepath
    try:
        st = os.stat(path) if path else None
    except OSError:  # saved once, gone since
        st = None
    return {"blend_path": str(Path(path).resolve()) if path else None,
            "size": st.st_size if st else None, "mtime_ns": st.st_mtime_ns if st else None,
            "scene": scene.name}


def _same_source(old, new: dict) -> bool:
    if isinstance(old, dict):
        return all(old.get(key) == new[key] for key in ("blend_path", "size", "mtime_ns",
                                                         "scene"))
    return False


def _legacy_source(manifest: dict) -> dict:
    """What a bake.json written before ``source`` existed says: the file's name and scene."""
    return {"blend_path": manifest.get("blend_file") or None, "size": None, "mtime_ns": None,
            "scene": manifest.get("scene")}


def _describe(source: dict) -> str:
    path = source.get("blend_path") or "an unsaved file"
    text = f"{path} (scene {source.get('scene')!r}"
    if source.get("mtime_ns") is not None:
        when = datetime.datetime.fromtimestamp(source["mtime_ns"] / 1e9, datetime.timezone.utc)
        text += f", {source.get('size')} bytes, modified {when:%Y-%m-%d %H:%M:%S.%f} UTC"
    return text + ")"


def check_source(manifest, source: dict, out_dir: Path) -> None:
    """SourceMismatchError, naming both, when ``manifest`` (or None) has done frames baked from
    another source than ``source`` (``source_of``); a bake.json without ``source`` is judged by
    its ``blend_file`` name and ``scene``."""
    if not done_entries(manifest):
        return
    old = manifest.get("source")
    if not isinstance(old, dict):
        old = _legacy_source(manifest)
        new = {**source, "size": None, "mtime_ns": None,
               "blend_path": Path(source["blend_path"]).name if source["blend_path"] else None}
        same = old == new
    else:
        same = _same_source(old, source)
    if not same:
        raise SourceMismatchError(
            f"--resume into {out_dir}: its frames were baked from {_describe(old)}, not from "
            f"{_describe(source)}; bake into another folder or without --resume, or add "
            "--force to keep its frames anyway")


def read_manifest(out_dir) -> dict | None:
    """DIR/bake.json as a dict, or None when missing, unreadable, not a bake's manifest or of a
    version this reader does not know (READABLE_VERSIONS)."""
    try:
        with open(Path(out_dir) / MANIFEST_NAME, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
        return None
    version = data.get("version", 1)
    return data if not isinstance(version, bool) and version in READABLE_VERSIONS else None


def light_density(light: dict) -> tuple[str, bool]:
    """(quantity, normals) of a frame entry's light: what its density is and whether normals
    were used; a version 1 entry (no such keys) gives (LEGACY_QUANTITY, False)."""
    quantity = light.get("quantity", LEGACY_QUANTITY)
    return (quantity if isinstance(quantity, str) else LEGACY_QUANTITY,
            light.get("normals") is True)


def done_entries(manifest) -> list[dict]:
    """The frame entries of a manifest (or None) whose status is 'done'; damaged ones skipped."""
    frames = manifest.get("frames") if isinstance(manifest, dict) else None
    return [e for e in (frames if isinstance(frames, list) else [])
            if isinstance(e, dict) and e.get("status") == "done"]


def settings_of(options: dict) -> dict:
    """bake.json's ``settings``: the options without the frame range."""
    return {k: v for k, v in options.items() if k != "frames"}


def kept_frames(manifest, options: dict, out_dir: Path) -> dict:
    """{frame: entry} of a manifest's frames that are done, made with the same settings, and
    whose files all exist and are complete (``files.is_complete``): what --resume keeps."""
    if not manifest or manifest.get("settings", {}) != settings_of(options):
        return {}
    out = {}
    for entry in done_entries(manifest):
        try:
            if all(files.is_complete(out_dir / p) for p in frame_files(entry)):
                out[int(entry["frame"])] = entry
        except (KeyError, TypeError, ValueError, AttributeError):  # damaged: baked again
            continue
    return out


def _totals(frames) -> tuple[dict, dict]:
    timings = {"render": 0.0, "bake": 0.0, "composite": 0.0}
    stats = {"pixels": 0, "evaluations": 0, "primitives": 0, "lights": 0, "skipped": []}
    for entry in frames:
        if entry.get("status") != "done":
            continue
        for k in timings:
            timings[k] += entry["timings_s"][k]
        s = entry["stats"]
        stats["pixels"] += s["pixels"]
        stats["evaluations"] += s["evaluations"]
        stats["primitives"] = max(stats["primitives"], s["primitives"])
        stats["lights"] = max(stats["lights"], s["lights"])
        stats["skipped"].extend({"frame": entry["frame"], **sk} for sk in s["skipped"])
    return {k: round(v, 4) for k, v in timings.items()}, stats


def build_manifest(scene, options: dict, frames, dropped=(), warnings=(), source=None) -> dict:
    """The bake.json dict for ``frames`` (entries in any order); ``dropped``: the missing
    inputs (``export.missing_inputs``) the bake went on without; ``warnings``: lines naming
    what a light does in the render that the engine does not model
    (``export.light_warnings``); ``source``: the ``source_of`` dict of the file the frames
    come from (default: the open file; the UI bake's child names the user's file, not its
    copy)."""
    frames = sorted(frames, key=lambda e: e["frame"])
    timings, stats = _totals(frames)
    source = source_of(scene) if source is None else source
    return {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "blender": bpy.app.version_string,
        "blend_file": bpy.path.basename(source["blend_path"] or ""),
        "scene": scene.name,
        "source": source,
        "settings": settings_of(options),
        "frame_range": options["frames"],
        "frames": frames,
        "timings_s": timings,
        "stats": stats,
        "dropped": list(dropped),
        "warnings": list(warnings),
    }


def write_manifest(out_dir: Path, manifest: dict, tag=None) -> dict:
    """Write ``manifest`` as DIR/bake.json atomically (no NaN or inf; the temporary named by
    ``tag``, the writer's ``<host>-<pid>``); returns it."""
    write_json_atomic(out_dir / MANIFEST_NAME, manifest, tag=tag)
    return manifest
