"""The UI bake as a child process, as a render manager runs one: the user's scene never changes.

``ChildBake(scene, out_dir, frames=..., render_samples=...)`` checks the output folder (``//`` is
relative to the user's file) and returns at once; ``tick()`` then does one short step per call
(the modal operator calls it once per timer tick) and returns the progress (fraction in [0, 1],
text), or None once the bake is done (``manifest``: bake.json, its images loaded). The steps:

1. ``copy``: the current file with its unsaved edits saved as a copy (``wm.save_as_mainfile(
   copy=True)``, relative paths remapped, uncompressed) into the output folder's own work
   folder ``DIR/.softshadow-ui-<pid>/`` (the user's file name, or ``untitled.blend``);
2. ``start``: a background bake of that copy (``child.Child``: ``bake COPY --output=DIR
   --scene= --frames=A-B --render-samples= --engine= --model= --aa= --samples= --allow-missing
   --source=JSON``); ``--source`` makes bake.json name the user's file
   (``manifest.source_of``), not the copy, so that ``--resume`` from that file keeps the frames;
3. ``run``: the child's last progress line, read by its reader thread (a tick only polls);
4. ``load``: bake.json read, the last done frame's composite and densities loaded as images
   (``load_results``), the work folder removed.

``cancel()`` (Esc) asks the child to stop (SIGINT, then terminate and kill: ``child.Child.poll``)
and returns at once; the ticks go on until it is gone, then raise BakeCancelled (its finished
frames are kept in DIR and bake.json). A child that fails (exit 1 or 2, or dies) raises
ChildBakeError with its one error line (the copy's path replaced by the user's file). ``close()``
kills the child and removes the work folder (the operator gone: a file loaded, Blender closing).
One UI bake runs at a time (``running()``: the bake button is greyed out meanwhile);
``close_all()`` closes them (the add-on unregistered).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
from pathlib import Path

import bpy

from . import child
from .manifest import read_manifest, source_of
from .options import BakeInputError
from .pipeline import BakeCancelled
from .workdir import check_output_dir

WORK_PREFIX = ".softshadow-ui-"
_WORK = re.compile(re.escape(WORK_PREFIX) + r"(\d+)")
CANCELLED = 130  # cli.py's exit code of an interrupted bake


_RUNNING: set = set()  # the ChildBake jobs between their first tick and their end


def running() -> bool:
    """Is a UI bake of this Blender running (ticked, not yet ended)?"""
    return bool(_RUNNING)


def close_all() -> None:
    """Close every running UI bake (its child killed, its work folder removed)."""
    for job in list(_RUNNING):
        job.close()


class ChildBakeError(Exception):
    """The UI bake's child process failed; the message is its one line (cli.py's ``error:``)."""


def _gone(pid: int) -> bool:
    """Has process ``pid`` ended? (POSIX only; elsewhere: never said, nothing is swept.)"""
    if os.name != "posix":  # os.kill(pid, 0) sends CTRL_C_EVENT on Windows
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:  # someone else's
        return False
    return False


def sweep_ui_work(out_dir: Path) -> None:
    """Remove the ``.softshadow-ui-<pid>`` folders of UI bakes whose Blender is gone."""
    for entry in out_dir.iterdir():
        m = _WORK.fullmatch(entry.name)
        if m and entry.is_dir() and _gone(int(m.group(1))):
            shutil.rmtree(entry, ignore_errors=True)


def load_results(manifest: dict, out_dir: Path, screen=None) -> None:
    """Load the last done frame's composite and densities as images; show the composite (a
    data-pass bake has none: its first density) in an Image Editor of ``screen`` when it has
    one."""
    done = [e for e in manifest["frames"] if e["status"] == "done"]
    if not done:
        return
    entry = done[-1]
    composite = None
    if "composite" in entry:
        composite = bpy.data.images.load(str(out_dir / entry["composite"]["exr"]),
                                         check_existing=True)
        composite.reload()
    for light in entry["lights"].values():
        img = bpy.data.images.load(str(out_dir / light["shadow_density"]), check_existing=True)
        img.colorspace_settings.is_data = True
        img.reload()
        composite = composite or img
    for area in (screen.areas if screen else ()):
        if area.type == "IMAGE_EDITOR":
            area.spaces.active.image = composite
            break


class ChildBake:
    """One UI bake in a child process (see the module docstring)."""

    def __init__(self, scene, out_dir, *, frames, render_samples, screen=None, env=None):
        sc = scene.softshadow
        self.out_dir = check_output_dir(out_dir)
        self.source = source_of(scene)
        self.user_file = self.source["blend_path"] or "the unsaved file"
        self.work = self.out_dir / f"{WORK_PREFIX}{os.getpid()}"
        self.copy = self.work / (Path(bpy.data.filepath).name or "untitled.blend")
        first, last = frames
        self.args = ["bake", str(self.copy), f"--output={self.out_dir}",  # '=': a value never
                     f"--scene={scene.name}", f"--frames={first}-{last}",  # reads as an option
                     f"--render-samples={render_samples}", f"--engine={sc.engine.lower()}",
                     f"--model={sc.model}", f"--aa={sc.aa}", f"--samples={sc.samples}",
                     "--allow-missing", f"--source={json.dumps(self.source)}"]
        self.screen, self.env = screen, env
        self.child: child.Child | None = None
        self.manifest: dict | None = None
        self.phase = "copy"
        self.cancelled = False

    # ------------------------------------------------------------------------------ steps

    def tick(self):
        """One short step: (fraction, text) while the bake runs, None once done."""
        if self.cancelled and self.child is None and self.phase != "done":
            self.close()
            raise BakeCancelled("cancelled before the bake started")
        _RUNNING.add(self)
        try:
            step = self._PHASES[self.phase](self)
        except BaseException:
            _RUNNING.discard(self)
            raise
        if step is None:
            _RUNNING.discard(self)
        return step

    def _save_copy(self):
        sweep_ui_work(self.out_dir)
        self.work.mkdir(exist_ok=True)
        try:
            bpy.ops.wm.save_as_mainfile(filepath=str(self.copy), copy=True, compress=False,
                                        check_existing=False)  # uncompressed: 2x faster
        except RuntimeError as exc:
            self.close()
            raise BakeInputError(f"{self.copy}: the copy of the file to bake cannot be "
                                 f"saved: {' '.join(str(exc).split())}") from None
        self.phase = "start"
        return 0.0, f"saved a copy to bake in {self.work}"

    def _start(self):
        try:
            self.child = child.Child(child.command(self.args), env=self.env)
        except OSError as exc:
            self.close()
            raise ChildBakeError(f"the bake process cannot be started: {exc}") from None
        self.phase = "run"
        return 0.0, "bake process started"

    def _run(self):
        code = self.child.poll()
        if code is None:
            return self.child.progress
        self.phase = "load"
        if code == 0:
            self.manifest = read_manifest(self.out_dir)
            if self.manifest is not None:
                return 1.0, "loading the results"
        shutil.rmtree(self.work, ignore_errors=True)
        self.phase = "done"
        if code == CANCELLED or (self.cancelled and code != 0):
            raise BakeCancelled("cancelled; finished frames are listed in bake.json")
        line = self.child.error_line() if code else f"{self.out_dir}: no bake.json written"
        raise ChildBakeError(line.replace(str(self.copy), self.user_file))

    def _load(self):
        self.phase = "done"
        shutil.rmtree(self.work, ignore_errors=True)
        load_results(self.manifest, self.out_dir, self.screen)
        return None

    def _done(self):
        return None

    _PHASES = {"copy": _save_copy, "start": _start, "run": _run, "load": _load, "done": _done}

    # ------------------------------------------------------------------------ stop, close

    def cancel(self) -> None:
        """Ask the bake to stop (Esc); returns at once. The next ticks raise BakeCancelled once
        the child is gone."""
        self.cancelled = True
        if self.child is not None:
            self.child.stop()

    def close(self) -> None:
        """Kill the child if it still runs and remove the work folder (idempotent)."""
        _RUNNING.discard(self)
        if self.child is not None and self.child.returncode is None:
            self.child.kill()
        with contextlib.suppress(OSError):
            shutil.rmtree(self.work, ignore_errors=True)
