"""The bake of a frame range: the step generator, its one driver, and the synchronous bake.

``bake_steps(...)`` is the bake as a generator of progress steps ``(fraction in [0, 1], text)``
that returns the bake.json dict; closing it cancels cleanly (scene restored, finished frames
listed in bake.json). ``drive(steps, ...)`` is the one thing that advances it: to the end
(``bake_scene``, scripts, the command line) or a few steps at a time (the modal operator's
timer), with a progress callback and a cancel check.
"""

from __future__ import annotations

import contextlib
import shutil
import time

from .. import export
from . import claims, records
from . import manifest as bake_json
from .frame import BakeJob, bake_frame, describe
from .options import BakeInputError, check_scene, resolve_options
from .passes import view_layer_of
from .state import scene_state
from .workdir import check_output_dir, remove_stale_work, work_root

STEPS_PER_FRAME = 4  # render, evaluate, composite, done
_STEP_INDEX = {"evaluate": 1, "composite": 2, "done": 3}  # bake_frame's steps after render


class BakeCancelled(Exception):
    """The bake was cancelled; finished frames are kept and listed in bake.json."""


class MissingInputError(BakeInputError):
    """Missing libraries, missing linked data or failed drivers (``export.missing_inputs``),
    named in the message; ``items`` holds them."""

    def __init__(self, items):
        super().__init__(export.missing_line(items) + "; add --allow-missing (allow_missing=True)"
                         " to bake without them")
        self.items = items


def check_missing(scene, allow_missing: bool) -> list[dict]:
    """The scene's missing inputs (``export.missing_inputs``); MissingInputError when there are
    any and ``allow_missing`` is false."""
    items = export.missing_inputs(scene)
    if items and not allow_missing:
        raise MissingInputError(items)
    return items


def _failed(frame: int, exc: BaseException) -> dict:
    return {"frame": frame, "status": "failed", "error": f"{type(exc).__name__}: {exc}"}


def bake_steps(scene, out_dir, *, engine=None, model=None, samples=None, resolution=None,
               frames=None, aa=None, resume=False, render_samples=None, force=False,
               allow_missing=False, normals=None, source=None, passes_only=None,
               point_lights=None, world=None):
    """The bake as a generator: yields (fraction in [0, 1], message) after each step and returns
    the bake.json dict. Closing it (``.close()``) cancels: state is restored, finished frames
    stay in bake.json. Arguments as in ``bake_scene``; the input is checked (BakeInputError)
    before the first yield, before anything is changed or written. ``source``: bake.json's
    ``source`` (the ``manifest.source_of`` dict; default the open file's), also what ``resume``
    compares."""
    check_scene(scene)
    dropped = check_missing(scene, allow_missing)
    options = resolve_options(scene, engine=engine, model=model, samples=samples,
                              resolution=resolution, frames=frames, aa=aa,
                              render_samples=render_samples, normals=normals,
                              passes_only=passes_only, point_lights=point_lights,
                              world=world)
    # bad primitive, light or world data: refuse before making or writing anything
    describe(scene, with_world=bool(options.get("world")))
    warnings = [line for obj in export.light_objects(scene, view_layer_of(scene))
                for line in export.light_warnings(obj)]
    out_dir = check_output_dir(out_dir)
    first, last = options["frames"]
    todo = list(range(first, last + 1))
    source = source or bake_json.source_of(scene)
    legacy = {}
    if resume:
        old = bake_json.read_manifest(out_dir)
        if not force:  # a folder belongs to one source: never mix another file's frames
            bake_json.check_source(old, source, out_dir)
        legacy = bake_json.kept_frames(old, options, out_dir)  # listed before records existed
    remove_stale_work(out_dir)
    yield 0.0, f"bake {len(todo)} frame(s) of '{scene.name}' with {options['engine']} into " \
               f"{out_dir}" + "".join(f"; warning: {line}" for line in warnings)
    folder = claims.Folder(out_dir)
    recs = records.Records(folder, out_dir, bake_json.settings_of(options))

    def write():
        with folder.lock(bake_json.MANIFEST_NAME):
            return bake_json.write_manifest(
                out_dir, bake_json.build_manifest(scene, options, recs.entries(), dropped,
                                                  warnings, source=source), tag=folder.owner)

    try:
        with claims.Heartbeat(folder), scene_state(scene):
            recs.join(resume)
            for frame, entry in legacy.items():
                if recs.read(frame) is None:
                    recs.write(entry, source)
            job = BakeJob(scene, options, out_dir, work_root(out_dir), view_layer_of(scene))
            yield from _frames(job, todo, folder, recs, resume, source, write)
            return write()
    finally:
        shutil.rmtree(work_root(out_dir), ignore_errors=True)
        with contextlib.suppress(OSError):  # a killed bake not yet reaped at the start is now
            remove_stale_work(out_dir)
        recs.leave()


def _frames(job, todo, folder, recs, resume, source, write):
    """Generator: bake every frame of ``todo`` not done (``resume``: by any bake, files
    complete; else by a bake of this set), one claimed frame at a time; frames claimed by
    another live bake are left for last and waited for (taken over when their claim goes
    stale). Yields the progress steps; writes each frame's record and bake.json."""
    total = len(todo) * STEPS_PER_FRAME
    pending, waiting = list(todo), None

    def done(frame):
        return recs.done_in_set(frame) or (resume and recs.done_complete(frame))

    while pending:
        for frame in list(pending):
            base = todo.index(frame) * STEPS_PER_FRAME
            claim = recs.claim_path(frame)
            if not done(frame) and not folder.try_claim(claim):
                continue  # another live bake renders it now
            pending.remove(frame)
            try:
                if done(frame):
                    who = "before" if resume and recs.done_complete(frame) else \
                        "by another bake"
                    yield (base + STEPS_PER_FRAME) / total, f"frame {frame}: done {who}, skipped"
                    continue
                yield base / total, f"frame {frame}: render"

                def tick(step, base=base, frame=frame):
                    return (base + _STEP_INDEX[step]) / total, f"frame {frame}: {step}"

                committed = []

                def commit(entry, committed=committed):  # the files are in place
                    committed.append(entry)
                    recs.write(entry, source)
                    write()

                try:
                    yield from bake_frame(job, frame, tick, commit)
                except BaseException as exc:
                    # a failure, not a cancel (GeneratorExit, Ctrl-C), of a frame not yet listed
                    if isinstance(exc, Exception) and not committed:
                        with contextlib.suppress(OSError):
                            recs.write(_failed(frame, exc), source)
                    try:  # keep the finished frames listed; never mask the error itself
                        write()
                    except OSError:
                        pass
                    raise
            finally:
                folder.release(claim)
            break  # look again from the first pending frame
        else:
            if pending and waiting != pending[0]:
                waiting = pending[0]
                yield (todo.index(waiting) * STEPS_PER_FRAME) / total, \
                    f"frame {waiting}: waiting for another bake"
            time.sleep(claims.POLL_S)


def drive(steps, *, progress=None, cancel=None, count=None):
    """Advance the step generator ``steps`` (from ``bake_steps``) by up to ``count`` steps
    (None: to the end). ``cancel()`` is asked before each step: True closes the generator and
    raises BakeCancelled. ``progress(fraction, text)`` is called after each step, and with
    (1.0, "bake finished") at the end. Returns the bake.json dict once the bake is done, None
    while steps remain. Errors of the bake propagate (the generator is then finished)."""
    taken = 0
    while count is None or taken < count:
        if cancel is not None and cancel():
            steps.close()
            raise BakeCancelled("cancelled; finished frames are listed in bake.json")
        try:
            fraction, text = next(steps)
        except StopIteration as stop:
            if progress is not None:
                progress(1.0, "bake finished")
            return stop.value
        taken += 1
        if progress is not None:
            progress(fraction, text)
    return None


def bake_scene(scene, out_dir, *, engine=None, model=None, samples=None, resolution=None,
               frames=None, aa=None, progress=None, resume=False, render_samples=None,
               cancel=None, force=False, allow_missing=False, normals=None,
               source=None, passes_only=None, point_lights=None, world=None) -> dict:
    """Bake soft shadows of ``scene`` into the folder ``out_dir``; returns the bake.json dict.

    - ``engine``: 'CYCLES' or 'EEVEE' (default ``scene.softshadow.engine``);
    - ``model``: an engine model name (default ``scene.softshadow.model``);
    - ``samples``: the engine's light samples (sampling models), default scene.softshadow.samples;
    - ``resolution``: (width, height) in pixels (default: the scene's, after its percentage);
    - ``frames``: (first, last), inclusive (default: the current frame only);
    - ``aa``: k for k x k sub-pixel evaluation, 1..MAX_AA (default ``scene.softshadow.aa``);
    - ``progress``: called as ``progress(fraction, text)``, fraction in [0, 1], per step;
    - ``resume``: keep frames an earlier bake.json in ``out_dir`` lists as done (same settings,
      files present) and bake only the others; a folder baked from another source (another
      .blend, scene, or the .blend changed since) is refused (SourceMismatchError);
    - ``force``: with ``resume``, keep the done frames even when the source differs;
    - ``allow_missing``: bake without missing libraries, missing linked data and failed
      (blocked Python) drivers, listing them in bake.json's ``dropped``; without it they are
      refused (MissingInputError, naming each);
    - ``render_samples``: render samples (default ``scene.softshadow.render_samples``);
    - ``cancel``: called before each step; True cancels (raises BakeCancelled);
    - ``normals``: render the Normal pass and hand the receivers' normals to the engine (its
      densities are then irradiance fractions); default: when the model takes normals
      (``Model.takes_normals``); False: solid-angle fractions, no Normal pass. It is one of
      bake.json's ``settings``: ``--resume`` keeps only frames baked the same way;
    - ``source``: bake.json's ``source`` (``manifest.source_of``'s dict), default the open
      file's: the UI bake's child process bakes a copy and names the user's file here.
    - ``passes_only``: a data-pass bake (Cycles): only Position, Depth (and Normal) rendered,
      one sample, no lighting; the densities written, no composite, no contributions (the
      linked compositor takes them from the user's render: docs/compositor.md); default
      ``scene.softshadow.passes_only``.
    - ``point_lights``: the shadowless render takes each soft-shadowed point, spot and sun light
      as a point (radius 0, sun angle 0; area lights unchanged): the bake knows their shadows
      analytically, so the render need not sample their extent, and their light is free of
      light-sampling noise at any sample count. Exact for Lambertian receivers wholly above the
      light's horizon (the unoccluded irradiance of a sphere equals a point's of the same power
      at its centre); glossy highlights change shape (docs/accuracy.md).
    - ``world``: the world pass (bake/world_pass.py, docs/world.md "Blender: the bake"): the
      world's occlusion by the primitives as one more density, taken out of the world's light
      in the composite; default ``scene.softshadow.world_shadows`` (off).

    Raises BakeInputError (nothing changed, nothing written) for bad input, BakeCancelled when
    cancelled (``cancel`` or Ctrl-C); any other error in a frame marks it failed in bake.json
    (finished frames kept) and propagates. Scene settings are restored in every case.
    """
    steps = bake_steps(scene, out_dir, engine=engine, model=model, samples=samples,
                       resolution=resolution, frames=frames, aa=aa, resume=resume,
                       render_samples=render_samples, force=force,
                       allow_missing=allow_missing, normals=normals, source=source,
                       passes_only=passes_only, point_lights=point_lights, world=world)
    try:
        return drive(steps, progress=progress, cancel=cancel)
    except KeyboardInterrupt:  # Ctrl-C in a batch bake: state restored, finished frames kept
        raise BakeCancelled("interrupted; finished frames are listed in bake.json") from None
    finally:  # restore the scene now, not when the generator is collected (progress raised)
        steps.close()
