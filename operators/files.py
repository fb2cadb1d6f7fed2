"""Files of the output folder: is the folder usable, is an image file complete (no bpy here).

**Output folder and file checks.** ``check_output_dir(path, make=...)`` proves a folder can be
written by writing for real (a temporary file or folder, removed at once: permission bits say
nothing for root or on read-only mounts) and returns its absolute path; ``check_output_file``
does the same for a file's folder. Both raise ``OutputPathError`` (a ValueError) whose message
names the folder or file and why (``output folder DIR: cannot be written (...)``); callers turn
it into their own error type. Atomic writes are ``softshadow_addon.atomic``'s (one owner for the
engine and the extension).

**File completeness.** Why: on a full disk Blender's image writers (File Output nodes) print an
error and carry on, leaving a truncated file with no Python exception; and bpy 5.0 crashes
(segfault) loading a truncated multi-chunk EXR. So files are checked here, without bpy, before
they are read back or renamed into their final names.

``check_complete(path)`` returns None for a complete file and raises ``IncompleteFile`` (an
OSError) naming the file and what is missing otherwise. What is checked:

- OpenEXR (magic 76 2f 31 01), single-part scan-line files (what Blender writes for
  single-layer EXRs): the header parses; every offset of the chunk table points inside the
  file; every chunk's declared size ends inside the file. Tiled, deep and multi-part files
  only get the header check.
- PNG: the signature, then every chunk's length and CRC, ending with IEND.
- A ``.exr`` / ``.png`` name without its format's signature is incomplete; any other file
  must not be empty.
"""

from __future__ import annotations

import mmap
import os
import struct
import tempfile
import zlib
from pathlib import Path

from ..softshadow_addon.atomic import TMP_PREFIX

EXR_MAGIC = b"\x76\x2f\x31\x01"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# OpenEXR compression code -> scan lines per chunk (OpenEXR file layout documentation).
EXR_LINES_PER_CHUNK = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256}
EXR_TILED, EXR_LONG_NAMES, EXR_DEEP, EXR_MULTIPART = 0x200, 0x400, 0x800, 0x1000
PROBE_PREFIX = f"{TMP_PREFIX}probe-"  # the write probe's temporary name (removed at once)


# ------------------------------------------------------------------------ output folder

class OutputPathError(ValueError):
    """An output folder or file that cannot be used; the message names it and why."""


def _probe(folder: Path, *, as_folder: bool = False) -> None:
    """Write a temporary file (or make a folder) in ``folder`` and remove it; OSError if not."""
    if as_folder:
        os.rmdir(tempfile.mkdtemp(prefix=PROBE_PREFIX, dir=folder))
        return
    fd, probe = tempfile.mkstemp(prefix=PROBE_PREFIX, dir=folder)
    os.close(fd)
    os.remove(probe)


def check_output_dir(path, *, make: bool = False) -> Path:
    """The absolute path of an output folder that can be written; OutputPathError otherwise.

    ``make=True`` (the bake): the folder and its parents are made now, then written to; any
    failure reads ``output folder DIR: cannot be written (reason)``. ``make=False`` (the command
    line, before a .blend is opened): nothing is left behind; a folder that does not exist yet
    must be makeable in its nearest existing parent (``... cannot be made in PARENT: reason``;
    ``... is a file``; ``... cannot be made: PARENT is a file``).
    """
    path = Path(path).expanduser().absolute()
    if make:
        try:
            path.mkdir(parents=True, exist_ok=True)
            _probe(path)
        except OSError as exc:
            raise OutputPathError(f"output folder {path}: cannot be written "
                                  f"({exc.strerror or exc})") from None
        return path
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"output folder {path}: is a file")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise OutputPathError(f"output folder {path}: cannot be made: {existing} is a file")
    try:
        _probe(existing, as_folder=existing != path)
    except OSError as exc:
        verb = "cannot be written" if existing == path else f"cannot be made in {existing}"
        raise OutputPathError(f"output folder {path}: {verb}: {exc.strerror or exc}") from None
    return path


def check_output_file(path) -> Path:
    """A file path whose folder exists (or can be made) and can be written; OutputPathError
    (``output file FILE: ...``) otherwise. Nothing is made."""
    path = Path(path).expanduser().absolute()
    if path.is_dir():
        raise OutputPathError(f"output file {path}: is a folder")
    if path.exists() and not path.is_file():  # a device or a pipe: never rename over it
        raise OutputPathError(f"output file {path}: is not a regular file")
    try:
        check_output_dir(path.parent)
    except OutputPathError as exc:
        raise OutputPathError(f"output file {path}: {exc}") from None
    return path


# ----------------------------------------------------------------------- file completeness

class IncompleteFile(OSError):
    """A file that is truncated or damaged; the message names it and what is wrong."""


def _fail(path, what):
    return IncompleteFile(f"{path}: incomplete or damaged file ({what}; disk full?)")


def _exr_header(data: bytes, path) -> tuple[dict, int]:
    """The attributes {name: (type, raw value)} of a single-part header and the offset after it."""
    attrs, pos = {}, 8
    while True:
        end = data.find(b"\0", pos)
        if end < 0:
            raise _fail(path, "EXR header cut short")
        if end == pos:                      # an empty name ends the header
            return attrs, pos + 1
        name = data[pos:end].decode("latin-1")
        type_end = data.find(b"\0", end + 1)
        if type_end < 0 or type_end + 5 > len(data):
            raise _fail(path, f"EXR attribute '{name}' cut short")
        kind = data[end + 1:type_end].decode("latin-1")
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        start = type_end + 5
        if size < 0 or start + size > len(data):
            raise _fail(path, f"EXR attribute '{name}' cut short")
        attrs[name] = (kind, data[start:start + size])
        pos = start + size


def _check_exr(data: bytes, path) -> None:
    if len(data) < 8:
        raise _fail(path, "EXR header cut short")
    (flags,) = struct.unpack_from("<i", data, 4)
    attrs, table = _exr_header(data, path)
    if flags & (EXR_TILED | EXR_DEEP | EXR_MULTIPART):
        return                              # only the header is checked for these layouts
    if "chunkCount" in attrs:
        (count,) = struct.unpack("<i", attrs["chunkCount"][1][:4])
    else:
        try:
            xmin, ymin, xmax, ymax = struct.unpack("<4i", attrs["dataWindow"][1][:16])
            lines = EXR_LINES_PER_CHUNK[attrs["compression"][1][0]]
        except (KeyError, IndexError, struct.error):
            return                          # an unknown layout: only the header is checked
        count = -(-(ymax - ymin + 1) // lines)
    if count < 0 or table + 8 * count > len(data):
        raise _fail(path, "EXR chunk table cut short")
    offsets = struct.unpack_from(f"<{count}Q", data, table)
    first = table + 8 * count
    for i, offset in enumerate(offsets):
        if offset < first or offset + 8 > len(data):
            raise _fail(path, f"EXR chunk {i} of {count} missing")
        (size,) = struct.unpack_from("<i", data, offset + 4)
        if size < 0 or offset + 8 + size > len(data):
            raise _fail(path, f"EXR chunk {i} of {count} cut short")


def _check_png(data: bytes, path) -> None:
    pos = len(PNG_MAGIC)
    while True:
        if pos + 8 > len(data):
            raise _fail(path, "PNG ends before its IEND chunk")
        length, kind = struct.unpack_from(">I4s", data, pos)
        end = pos + 8 + length + 4
        if end > len(data):
            raise _fail(path, f"PNG chunk {kind!r} cut short")
        (crc,) = struct.unpack_from(">I", data, end - 4)
        if zlib.crc32(data[pos + 4:end - 4]) != crc:
            raise _fail(path, f"PNG chunk {kind!r} has a wrong CRC")
        if kind == b"IEND":
            return
        pos = end


def check_complete(path) -> None:
    """Raise IncompleteFile unless ``path`` is a complete EXR / PNG (or a non-empty other file).
    An unreadable or missing file raises the OSError of reading it. The file is memory-mapped:
    an EXR's pixel data is not read (only its header, chunk table and chunk headers)."""
    with open(path, "rb") as fh:
        if os.fstat(fh.fileno()).st_size == 0:
            data = b""
        else:
            with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
                return _check_data(data, path)
    return _check_data(data, path)


def is_complete(path) -> bool:
    """True when ``path`` is a regular file that passes check_complete."""
    try:
        check_complete(path)
    except OSError:
        return False
    return Path(path).is_file()


def _check_data(data, path) -> None:
    if data[:4] == EXR_MAGIC:
        _check_exr(data, path)
    elif data[:8] == PNG_MAGIC:
        _check_png(data, path)
    elif Path(path).suffix.lower() in (".exr", ".png"):
        raise _fail(path, f"not a {Path(path).suffix.lower()[1:].upper()} file")
    elif not data:
        raise _fail(path, "empty")
