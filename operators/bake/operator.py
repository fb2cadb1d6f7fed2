"""``SOFTSHADOW_OT_bake`` (``softshadow.bake``): the bake from the UI, modal with a progress bar.

Invoked from a window it bakes in a child process (``child_bake.ChildBake``: a copy of the
file with its unsaved edits, baked in the background), one short ``tick`` per timer tick, so
the UI never waits and nothing in the user's scene changes during the bake; events other than
Esc pass through. Esc asks the child to stop (finished frames kept). In background mode or
from a script (``execute``) it bakes synchronously in this process, one progress line per step
on stdout. The output folder is ``Scene.softshadow.output_dir`` (default ``//softshadow/``).
When done, the last frame's composite and densities are loaded as images.

Missing libraries, missing linked data and failed (blocked Python) drivers
(``export.missing_inputs``) do not stop a bake from the UI: a WARNING report names them, the
bake goes on without them and bake.json lists them under ``dropped``.

From the UI the bake takes the scene's frame range (``Scene.softshadow.use_scene_frames``; off:
its Frame Start to Frame End) and the scene's own render samples (``use_scene_samples``; off:
Render Samples); ``ui_bake_options`` gives both. The button is greyed out, saying why, while
``export.bake_blockers`` finds no camera, no casting light or no primitive, and while a UI bake
runs (``child_bake.running``). The finish report names the output folder.
"""

from __future__ import annotations

from pathlib import Path

import bpy
from bpy.app.translations import pgettext_tip as tip_

from .. import compat, compositor_link, export
from .child_bake import ChildBake, load_results, running
from .modal import ChildJobModal
from .options import BakeInputError
from .pipeline import bake_scene


def scene_render_samples(scene) -> int:
    """The scene's own render samples for the bake's engine (Cycles or EEVEE)."""
    if scene.softshadow.engine == "EEVEE":
        return int(getattr(scene.eevee, compat.eevee_samples_attr()))
    return int(scene.cycles.samples)


def ui_bake_options(scene) -> dict:
    """The UI bake's ``frames`` and ``render_samples`` (keywords of ``bake_steps``)."""
    sc = scene.softshadow
    frames = ((scene.frame_start, scene.frame_end) if sc.use_scene_frames
              else (sc.frame_start, sc.frame_end))
    samples = scene_render_samples(scene) if sc.use_scene_samples else sc.render_samples
    return {"frames": frames, "render_samples": samples}


class SOFTSHADOW_OT_bake(ChildJobModal, bpy.types.Operator):
    """Bake primitive soft shadows: render passes, evaluate the shadow densities, composite"""

    bl_idname = "softshadow.bake"
    bl_label = "Bake Soft Shadows"
    bl_options = {"REGISTER"}

    job_name = "Soft Shadows"
    failed_message = "Soft Shadows bake failed"
    cancelled_message = "Soft Shadows bake cancelled; finished frames kept"
    starting_text = "baking"

    @classmethod
    def poll(cls, context):
        why = ("A Soft Shadows bake is running (Esc cancels it)" if running()
               else export.bake_blockers(context.scene))
        return True if why is None else compat.poll_refused(cls, tip_(why))

    def _out_dir(self, context):
        return bpy.path.abspath(context.scene.softshadow.output_dir or "//softshadow/")

    def _warn_missing(self, context) -> None:
        """A WARNING report naming what the bake goes on without (nothing when the file is
        whole)."""
        items = export.missing_inputs(context.scene)
        if items:
            self.report({"WARNING"}, f"Soft Shadows bake goes on without: "
                                     f"{export.missing_line(items)}")

    def execute(self, context):
        """Synchronous bake (background mode and scripts): one progress line per step."""
        try:
            self._warn_missing(context)
            manifest = bake_scene(context.scene, self._out_dir(context), allow_missing=True,
                                  progress=lambda f, t: print(f"softshadow: [{100 * f:3.0f}%] {t}",
                                                              flush=True))
        except BakeInputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        out_dir = Path(self._out_dir(context))
        load_results(manifest, out_dir, context.screen)
        self._link(context, out_dir, manifest)
        return {"FINISHED"}

    def _link(self, context, out_dir, manifest):
        """Link the bake in ``out_dir`` into the scene's compositor (Settings: Link
        Compositor)."""
        line = compositor_link.link_after_bake(context.scene, out_dir, manifest)
        if line is not None:
            self.report({"WARNING" if line.startswith("compositor not") else "INFO"}, line)

    def invoke(self, context, event):
        if bpy.app.background or context.window_manager is None or context.window is None:
            return self.execute(context)
        try:
            self._warn_missing(context)
            job = ChildBake(context.scene, self._out_dir(context), screen=context.screen,
                            **ui_bake_options(context.scene))
        except BakeInputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self.start_modal(context, job)

    def job_done(self, context):
        manifest = self._job.manifest
        self._link(context, self._job.out_dir, manifest)
        self.report({"INFO"}, tip_("Soft Shadows bake finished: {} frame(s) in {}").format(
            sum(e["status"] == "done" for e in manifest["frames"]), self._job.out_dir))
        return {"FINISHED"}


classes = (SOFTSHADOW_OT_bake,)
