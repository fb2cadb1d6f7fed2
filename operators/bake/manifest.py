"""bake.json, the bake's manifest: its one reader, its writer, and what ``--resume`` keeps.

The file (``DIR/bake.json``, docs/bake.md) is ``{"format": MANIFEST_FORMAT, "version":
MANIFEST_VERSION, "blender", "blend_file", "scene", "settings" (the options without frames),
"frame_range": [first, last], "frames": [entry, ...] sorted by frame, "timings_s" (seconds,
summed over done frames), "stats"}``. A frame entry has ``frame`` and ``status`` ('done' or
'failed' with ``error``); a done entry names its files relative to DIR (``composite.exr`` /
``.png``, ``position``, ``combined``, per light ``shadow_density``, ``contribution``,
``strength``) and has ``timings_s`` and ``stats``.
"""

from __future__ import annotations

import json
from pathlib import Path

import bpy

from ...softshadow_addon.atomic import write_json_atomic
from .. import files
from .workdir import MANIFEST_NAME

MANIFEST_FORMAT = "softshadow-bake"
MANIFEST_VERSION = 1


def read_manifest(out_dir) -> dict | None:
    """DIR/bake.json as a dict, or None when missing, unreadable or not a bake's manifest."""
    try:
        with open(Path(out_dir) / MANIFEST_NAME, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("format") == MANIFEST_FORMAT else None


def done_entries(manifest) -> list[dict]:
    """The frame entries of a manifest (or None) whose status is 'done'; damaged ones skipped."""
    frames = manifest.get("frames") if isinstance(manifest, dict) else None
    return [e for e in (frames if isinstance(frames, list) else [])
            if isinstance(e, dict) and e.get("status") == "done"]


def _frame_files(entry: dict):
    yield entry["composite"]["exr"]
    yield entry["composite"]["png"]
    yield entry["position"]
    for light in entry["lights"].values():
        yield light["shadow_density"]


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
            if all(files.is_complete(out_dir / p) for p in _frame_files(entry)):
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


def build_manifest(scene, options: dict, frames) -> dict:
    """The bake.json dict for ``frames`` (entries in any order)."""
    frames = sorted(frames, key=lambda e: e["frame"])
    timings, stats = _totals(frames)
    return {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "blender": bpy.app.version_string,
        "blend_file": bpy.path.basename(bpy.data.filepath),
        "scene": scene.name,
        "settings": settings_of(options),
        "frame_range": options["frames"],
        "frames": frames,
        "timings_s": timings,
        "stats": stats,
    }


def write_manifest(out_dir: Path, manifest: dict) -> dict:
    """Write ``manifest`` as DIR/bake.json atomically (no NaN or inf); returns it."""
    write_json_atomic(out_dir / MANIFEST_NAME, manifest)
    return manifest
