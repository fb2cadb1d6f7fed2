"""Atomic file writes, the one owner of that rule for the engine and the extension.

A file is written to a temporary beside its target (``.softshadow-tmp-<name>.<pid>``), flushed
to disk, then renamed over the target: a full disk, an error or a killed process never leaves a
half-written file under the final name, and this process removes its temporary on every error
path it sees. The permissions are those ``open`` gives under the umask (not mkstemp's 0600).
"""

import json
import os
from pathlib import Path

TMP_PREFIX = ".softshadow-tmp-"


def temporary_path(path, tag=None) -> Path:
    """Where ``write_atomic`` puts the temporary for ``path`` (same folder, named by ``tag``,
    default this process's id; shared folders pass ``<host>-<pid>``: pids collide between
    machines)."""
    path = Path(path)
    return path.with_name(f"{TMP_PREFIX}{path.name}.{os.getpid() if tag is None else tag}")


def write_atomic(path, write, tag=None) -> Path:
    """Call ``write(binary file)`` on a temporary beside ``path``, then rename it to ``path``."""
    path = Path(path)
    tmp = temporary_path(path, tag)
    try:
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path, text: str, tag=None) -> Path:
    """``text`` as UTF-8 at ``path``, atomically."""
    data = text.encode("utf-8")
    return write_atomic(path, lambda fh: fh.write(data), tag)


def write_json_atomic(path, data, *, indent: int = 2, default=None, tag=None) -> Path:
    """``data`` as JSON (no NaN or inf: ValueError) with a final newline, atomically."""
    text = json.dumps(data, indent=indent, allow_nan=False, default=default) + "\n"
    return write_text_atomic(path, text, tag)
