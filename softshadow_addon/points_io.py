"""The engine CLI's files: point files read in chunks, output rows written in place, path checks.

- :func:`open_points`: a checked ``.npy`` file of (N, 3) positions (``np.load(mmap_mode="r")``
  reads only the header) as a :class:`PointsFile` read a chunk at a time, so memory follows the
  chunk, not the file. An ``.npz`` archive, a FIFO or a device is refused with one line naming
  the file.
- :func:`open_normals`: the receivers' normals (``--normals``), a ``.npy`` file checked like the
  points and of exactly the points' shape, read with the same chunk ranges.
- :class:`RowsFile`: an ``.npy`` temporary of float32 (L, N) beside the target, its full size
  reserved before any computing (a full disk fails at once), filled column range by column
  range (a seek and a write per row), then flushed, fsynced and renamed over the target
  (``atomic.temporary_path`` names it; it is removed on every error path).
- :func:`check_outputs`: every output path is judged before computing: only regular files are
  written (never a device, a FIFO or a folder), never over an input (the same file through any
  path or link), never twice.

Errors are :class:`scene.SceneError` (``path: message``, one line), as everywhere in the CLI.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import numpy as np

from .atomic import temporary_path
from .scene import SceneError, check_regular_file

NPZ_MAGIC = b"PK\x03\x04"  # an .npz file is a zip archive
POINTS_CHUNK = 1 << 20  # points per chunk of the CLI's evaluate: ~100 MB of temporaries
# posix_fallocate errors meaning "this file system cannot reserve" (writes still report a full disk)
_CANNOT_RESERVE = (errno.EINVAL, errno.EOPNOTSUPP, getattr(errno, "ENOTSUP", errno.EOPNOTSUPP))


class PointsFile:
    """The (N, 3) positions of a checked ``.npy`` file, read ``read(a, b)`` rows at a time.

    The file is opened with ``np.load(mmap_mode="r")`` (only its header is read); a chunk of a
    C-ordered array is read with one positioned read into a fresh array, so no page of the file
    stays mapped and memory follows the chunk. A Fortran-ordered array is sliced from the map."""

    def __init__(self, path: str, array: np.ndarray):
        self.path = path
        self.array = array  # the memory map, (..., 3)
        self.dtype = array.dtype
        self.n = int(np.prod(array.shape[:-1], dtype=np.int64))

    def __len__(self) -> int:
        return self.n

    def read(self, start: int, stop: int) -> np.ndarray:
        """Rows ``start .. stop`` as an (stop - start, 3) array of the file's dtype."""
        count = max(stop - start, 0)
        if count == 0:
            return np.zeros((0, 3), dtype=self.dtype)
        if self.array.flags.c_contiguous:
            offset = self.array.offset + start * 3 * self.dtype.itemsize
            try:
                with open(self.path, "rb") as fh:
                    fh.seek(offset)
                    rows = np.fromfile(fh, dtype=self.dtype, count=3 * count)
            except OSError as exc:  # removed or unreadable since it was opened
                raise SceneError(self.path, f"cannot read: {exc.strerror or exc}") from None
            if rows.size != 3 * count:
                raise SceneError(self.path, "cannot read a .npy array: the file is shorter "
                                            "than its header says")
            return rows.reshape(count, 3)
        return np.array(self.array.reshape(-1, 3)[start:stop])


def open_points(path) -> PointsFile:
    """The positions of a ``.npy`` file (float or integer dtype, shape (N, 3) or (..., 3)).

    Raises SceneError naming the file: not a regular file, an ``.npz`` archive, not ``.npy``,
    a truncated file, or not an (N, 3)/(..., 3) real array."""
    name = str(path)
    check_regular_file(name)
    try:
        with open(name, "rb") as fh:
            head = fh.read(len(NPZ_MAGIC))
        if head.startswith(NPZ_MAGIC):
            raise SceneError(name, "is an .npz archive; give one .npy array of (N, 3) "
                                   "positions (numpy.save)")
        arr = np.load(name, mmap_mode="r", allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        if isinstance(exc, SceneError):
            raise
        raise SceneError(name, f"cannot read a .npy array: {exc}") from None
    if not isinstance(arr, np.ndarray):
        raise SceneError(name, "cannot read a .npy array: not an .npy file")
    if arr.ndim < 2 or arr.shape[-1] != 3 or not (np.issubdtype(arr.dtype, np.floating)
                                                  or np.issubdtype(arr.dtype, np.integer)):
        raise SceneError(name, f"must hold an (N, 3) float array, got {arr.dtype} {arr.shape}")
    return PointsFile(name, arr)


def open_normals(path, points: PointsFile) -> PointsFile:
    """The receivers' normals of a ``.npy`` file (``--normals``): checked as ``open_points``
    does, and of exactly the shape of ``points``' array (the same rows, the same layout of
    pixels). Raises SceneError naming the file otherwise."""
    normals = open_points(path)
    if normals.array.shape != points.array.shape:
        raise SceneError(str(path), f"must hold one normal per point, the points' shape "
                                    f"{tuple(points.array.shape)}, got "
                                    f"{tuple(normals.array.shape)}")
    return normals


def chunk_ranges(n: int, size: int = POINTS_CHUNK):
    """(start, stop) ranges of at most ``size`` covering range(n); one (0, 0) range when n = 0."""
    size = max(int(size), 1)
    return [(a, min(a + size, n)) for a in range(0, n, size)] or [(0, 0)]


# ------------------------------------------------------------------------------ output checks

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
          (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str:
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def _identity(path) -> tuple | None:
    """(device, inode) of the file ``path`` names (links followed); None if there is none."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino


def check_output(path, inputs=()) -> Path:
    """Judge the output file ``path`` before anything is computed: it is a regular file or does
    not exist yet, its folder exists and can be written, and it is none of ``inputs``.

    Raises SceneError ``path: cannot write: reason``."""
    name = str(path)
    try:
        st = os.stat(name)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise SceneError(name, f"cannot write: {exc.strerror or exc}") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise SceneError(name, f"cannot write: is {_kind(st.st_mode)}; only regular files "
                               "are written")
    ident = _identity(name)
    for other in inputs:
        if ident is not None and ident == _identity(other):
            raise SceneError(name, f"cannot write: is the same file as {other}")
    folder = Path(os.path.abspath(name)).parent
    if not folder.is_dir():
        raise SceneError(name, f"cannot write: no folder {folder}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise SceneError(name, f"cannot write: folder {folder} is not writable")
    return Path(name)


def check_outputs(outputs, inputs) -> None:
    """``check_output`` for each output path (None: not asked for), in order, against the
    inputs and the outputs before it (two outputs may not be one file)."""
    seen = list(inputs)
    for path in outputs:
        if path is None:
            continue
        check_output(path, seen)
        if os.path.abspath(path) in [os.path.abspath(p) for p in seen[len(inputs):]]:
            raise SceneError(str(path), "cannot write: given for two outputs")
        seen.append(path)


# ------------------------------------------------------------------------------- the rows file

def _reserve(fd: int, size: int) -> None:
    """Allocate ``size`` bytes of the file now, so a full disk fails here, before computing."""
    if not hasattr(os, "posix_fallocate"):  # macOS, Windows: the writes report a full disk
        return
    try:
        os.posix_fallocate(fd, 0, size)
    except OSError as exc:
        if exc.errno not in _CANNOT_RESERVE:
            raise  # ENOSPC, EDQUOT, EFBIG: the SceneError "cannot write" of the caller


class RowsFile:
    """A float32 (rows, n) ``.npy`` file written column range by column range, atomically.

    ``with RowsFile(path, rows, n) as out: out.write(a, block)`` (``block`` (rows, b - a)),
    then ``out.commit()`` renames the temporary over ``path``; leaving the block without
    ``commit`` (an error) removes the temporary. The header is the one ``numpy.save`` writes.
    """

    DTYPE = np.dtype("<f4")

    def __init__(self, path, rows: int, n: int):
        self.path = Path(path)
        self.rows, self.n = int(rows), int(n)
        self.tmp = temporary_path(self.path)
        self._fh = None
        self._offset = 0

    def __enter__(self) -> RowsFile:
        fh = open(self.tmp, "wb")  # permissions from the umask, as atomic.write_atomic
        self._fh = fh
        try:
            header = {"descr": np.lib.format.dtype_to_descr(self.DTYPE),
                      "fortran_order": False, "shape": (self.rows, self.n)}
            np.lib.format.write_array_header_1_0(fh, header)
            fh.flush()
            self._offset = fh.tell()
            _reserve(fh.fileno(), self._offset + self.rows * self.n * self.DTYPE.itemsize)
        except BaseException:
            self._discard()
            raise
        return self

    def write(self, start: int, block: np.ndarray) -> None:
        """Columns ``start .. start + block.shape[1]`` of every row (float32, little-endian)."""
        block = np.ascontiguousarray(block, dtype=self.DTYPE)
        item = self.DTYPE.itemsize
        for row in range(self.rows):
            self._fh.seek(self._offset + (row * self.n + start) * item)
            self._fh.write(block[row].tobytes())

    def flush(self) -> None:
        """Everything written so far to disk (fsync), before the rename."""
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def commit(self) -> Path:
        """fsync, close and rename the temporary over the target."""
        self.flush()
        self._fh.close()
        self._fh = None
        os.replace(self.tmp, self.path)
        return self.path

    def _discard(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        self.tmp.unlink(missing_ok=True)

    def __exit__(self, *exc) -> None:
        if self._fh is not None:  # not committed
            self._discard()
