"""``SOFTSHADOW_OT_compare`` (``softshadow.compare``): compare from the UI, modal, with progress
in the status bar and Esc to cancel (issue 12 item 6).

The comparison runs in a child Blender process, as the UI bake does (``bake.child_bake``: the
same copy of the file with its unsaved edits, the same ``bake.child.Child`` started, polled and
stopped without waiting): the child runs the command line's ``compare COPY -o DIR ...`` on the
copy, so the user's scene never changes and the UI stays responsive. ``ChildCompare`` is the
step generator (``tick()`` once per timer tick: ``copy``, ``start``, ``run``, ``load``; the
progress (fraction in [0, 1], text) from the child's ``softshadow:`` lines, counted against the
lines a comparison of these options prints); ``cancel()`` (Esc) stops the child and the ticks
then raise CompareCancelled; ``close()`` kills it. Everything the child writes lies in one
temporary folder (the copy, compare.json, the pictures) that is removed at the end, cancelled
or failed included.

What a finished comparison leaves, and only that:

- images in ``bpy.data.images`` named ``IMAGE_PREFIX + caption`` (``"Soft Shadows Compare:
  side by side"``, ``... accuracy vs time``, ``... error <setting>`` per row), packed into the
  file (their files are gone); a second run replaces them (same names, the users of the old
  image remapped to the new one) and removes those the new run has not made;
- the summary: compare.json's settings and its table (formatted cells, ``SUMMARY_COLUMNS``) as
  JSON in ``WindowManager.softshadow_compare`` (not saved with the file), which the Compare
  panel draws (``ui.compare_summary`` reads it).

Options (the operator's properties): the resolution as a percentage of the scene's, the ground
truth's samples, the engine models, the Cycles contenders' samples, the bake's render samples
and EEVEE's TAA samples (none by default: EEVEE on the CPU is slow). The defaults finish in
about a minute on a laptop (a 25 % frame, 64-sample truth, ``physical``, Cycles at 4 and 16).
Invoked from a window (the Compare button) it shows them in a dialog first; its OK runs
``execute``, which starts the modal comparison (``INVOKE_DEFAULT`` with ``ask_options`` off).
Background mode and scripts run the same child and wait for it (``execute``).
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..softshadow_addon.models import MODELS
from . import compat, export, render
from .bake.child_bake import CANCELLED, ChildBake, ChildBakeError, running
from .bake.modal import ChildJobModal
from .bake.options import BakeInputError
from .bake.pipeline import BakeCancelled

IMAGE_PREFIX = "Soft Shadows Compare: "
WORK_PREFIX = "softshadow-compare-"
#: the summary's columns: (compare.json row key, heading, format)
SUMMARY_COLUMNS = (("method", "Method", "{}"), ("setting", "Setting", "{}"),
                   ("seconds", "Seconds", "{:.2f}"), ("shadow_rmse", "Shadow RMSE", "{:.4f}"),
                   ("penumbra_rmse", "Penumbra RMSE", "{:.4f}"),
                   ("image_rmse", "Image RMSE", "{:.4f}"))
MIN_SIDE_PX = 8


class CompareCancelled(BakeCancelled):
    """The comparison was cancelled (Esc); nothing of it is left."""


def parse_counts(text: str, name: str) -> tuple[int, ...]:
    """``"4, 16"`` -> (4, 16); BakeInputError naming the option ``name`` for anything else."""
    try:
        values = tuple(int(v) for v in str(text).replace(";", ",").split(",") if v.strip())
    except ValueError:
        raise BakeInputError(f"Compare: {name}: expected whole numbers separated by commas, "
                             f"got {text!r}") from None
    if any(v < 1 for v in values):
        raise BakeInputError(f"Compare: {name}: numbers must be at least 1, got {text!r}")
    return values


def compare_resolution(scene, percent: int) -> tuple[int, int]:
    """The comparison's (W, H): ``percent`` of the scene's render size, at least MIN_SIDE_PX."""
    w, h = render.effective_resolution(scene)
    return (max(MIN_SIDE_PX, w * int(percent) // 100), max(MIN_SIDE_PX, h * int(percent) // 100))


def expected_lines(spp, models, aa, eevee) -> int:
    """How many ``softshadow:`` lines ``compare_scene`` prints for these options (the
    progress's denominator): the header, the truth geometry, four reference renders, the
    noise, one per contender, EEVEE's warm-up, the plot and the pictures."""
    return 9 + len(spp) + len(models) * len(aa) + (len(eevee) + 1 if eevee else 0)


class ChildCompare(ChildBake):
    """One comparison in a child process: the UI bake's copy, start and stop, with the
    ``compare`` command and its own run and load steps (see the module docstring)."""

    def __init__(self, scene, *, resolution, reference_spp, models, spp, render_samples,
                 eevee=(), aa=(1,), screen=None, env=None):
        if scene.camera is None:
            raise BakeInputError(f"Compare: scene {scene.name!r} has no camera")
        self.root = Path(tempfile.mkdtemp(prefix=WORK_PREFIX))
        super().__init__(scene, self.root, frames=(scene.frame_current,) * 2,
                         render_samples=render_samples, screen=screen, env=env)
        self.result_dir = self.root / "result"
        self.args = ["compare", str(self.copy), f"--output={self.result_dir}",
                     f"--scene={scene.name}", f"--resolution={resolution[0]}x{resolution[1]}",
                     f"--reference-spp={reference_spp}", f"--spp={_csv(spp)}",
                     f"--models={','.join(models)}", f"--aa={_csv(aa)}",
                     f"--render-samples={render_samples}", f"--eevee={_csv(eevee) or 'none'}"]
        self.lines = expected_lines(spp, models, aa, eevee)
        self.result: dict | None = None

    def _run(self):
        code = self.child.poll()
        if code is None:
            lines = list(self.child.lines)  # one C-level copy: its reader thread appends
            mine = [line for line in lines if line.startswith("softshadow: ")]
            text = mine[-1][len("softshadow: "):] if mine else "starting Blender"
            return min(len(mine) / self.lines, 0.99), text[:80]
        self.phase = "load"
        if code == 0 and (self.result_dir / "compare.json").is_file():
            self.result = json.loads((self.result_dir / "compare.json").read_text())
            return 1.0, "loading the pictures"
        self.phase = "done"
        self.close()
        if code == CANCELLED or self.cancelled:
            raise CompareCancelled("Compare cancelled")
        line = self.child.error_line() if code else "the comparison wrote no compare.json"
        raise ChildBakeError(line.replace(str(self.copy), self.user_file))

    def _load(self):
        self.phase = "done"
        try:
            load_images(self.result, self.result_dir)
            store_summary(self.result)
        finally:
            self.close()
        return None

    _PHASES = {**ChildBake._PHASES, "run": _run, "load": _load}

    def close(self) -> None:
        super().close()
        shutil.rmtree(self.root, ignore_errors=True)


def _csv(values) -> str:
    return ",".join(str(int(v)) for v in values)


# ------------------------------------------------------------------------------ results


def result_images(result: dict) -> dict[str, str]:
    """{image name: file relative to the result folder}: the side-by-side sheet, the plot and
    one error map per row."""
    captions = {"side by side": "side_by_side.png", "accuracy vs time": "accuracy_vs_time.png"}
    for row in result.get("rows", []):
        if row.get("heatmap"):
            captions[f"error {row['method']} {row['setting']}"] = row["heatmap"]
    return {IMAGE_PREFIX + caption: rel for caption, rel in captions.items()}


def load_images(result: dict, folder: Path) -> list:
    """Load the comparison's pictures as packed images named by ``result_images``, replacing
    the images of an earlier run (their users remapped) and removing the earlier run's others.
    Returns the images."""
    wanted = result_images(result)
    made = []
    for name, rel in wanted.items():
        path = folder / rel
        if not path.is_file():
            continue
        img = bpy.data.images.load(str(path), check_existing=False)
        img.pack()
        old = bpy.data.images.get(name)
        if old is not None:
            old.user_remap(img)
            bpy.data.images.remove(old)
        img.name = name
        img.filepath = ""  # its file is removed with the temporary folder: packed data only
        made.append(img)
    for img in [i for i in bpy.data.images
                if i.name.startswith(IMAGE_PREFIX) and i.name not in wanted]:
        bpy.data.images.remove(img)
    return made


def store_summary(result: dict) -> dict:
    """Keep the run's settings and its table, formatted (SUMMARY_COLUMNS), for the Compare
    panel (``ui.compare_summary`` reads it). Returns what it keeps."""
    keep = {k: result.get(k) for k in ("scene", "resolution", "reference_spp", "blender")}
    keep["heading"] = [h for _k, h, _f in SUMMARY_COLUMNS]
    keep["rows"] = [[("-" if row.get(k) is None else f.format(row[k]))
                     for k, _h, f in SUMMARY_COLUMNS] for row in result.get("rows", [])]
    bpy.context.window_manager.softshadow_compare = json.dumps(keep)
    return keep


# ------------------------------------------------------------------------------ operator


class SOFTSHADOW_OT_compare(ChildJobModal, bpy.types.Operator):
    """Compare the bake with Cycles' own soft shadows on this scene: errors, pictures, time"""

    bl_idname = "softshadow.compare"
    bl_label = "Compare with Cycles"
    bl_options = {"REGISTER"}

    resolution_percent: IntProperty(
        name="Resolution %", default=25, min=1, max=100, subtype="PERCENTAGE",
        description="Size of the comparison's frame, as a percentage of the scene's")
    reference_spp: IntProperty(
        name="Reference Samples", default=64, min=2, soft_max=4096,
        description="Cycles samples of the ground truth (two halves)")
    models: EnumProperty(
        name="Models", items=[(m, m.replace("_", " ").title(), f"Bake with the {m} model")
               for m in sorted(MODELS)],
        options={"ENUM_FLAG"}, default={"physical"}, description="Engine models to bake")
    cycles_spp: StringProperty(
        name="Cycles Samples", default="4,16",
        description="Sample counts of the Cycles contenders, separated by commas")
    render_samples: IntProperty(
        name="Render Samples", default=16, min=1, soft_max=1024,
        description="Samples of the bake's own shadowless Cycles render")
    eevee_taa: StringProperty(
        name="EEVEE Samples", default="",
        description="EEVEE's own soft shadows at these TAA samples, separated by commas "
                    "(empty: none; slow where EEVEE runs on the CPU)")

    ask_options: BoolProperty(
        name="Ask for Options", default=True, options={"HIDDEN", "SKIP_SAVE"},
        description="Invoked from a window: show the options first, then compare")

    job_name = "Soft Shadows compare"
    failed_message = "Compare failed"
    cancelled_message = "Compare cancelled"
    starting_text = "comparing"
    tick_seconds = 0.1
    redraw = True  # the Compare panel shows the progress

    @classmethod
    def poll(cls, context):
        why = ("A Soft Shadows bake or comparison is running (Esc cancels it)" if running()
               else export.bake_blockers(context.scene))
        return True if why is None else compat.poll_refused(cls, why)

    def make_job(self, context) -> ChildCompare:
        """The step generator for this operator's options on the context's scene."""
        models = sorted(self.models)
        if not models:
            raise BakeInputError("Compare: choose at least one model")
        return ChildCompare(
            context.scene, resolution=compare_resolution(context.scene, self.resolution_percent),
            reference_spp=self.reference_spp, models=models,
            spp=parse_counts(self.cycles_spp, "Cycles Samples") or (4,),
            render_samples=self.render_samples,
            eevee=parse_counts(self.eevee_taa, "EEVEE Samples"), screen=context.screen)

    def _in_window(self, context) -> bool:
        return not bpy.app.background and context.window_manager is not None \
            and context.window is not None

    def options(self) -> dict:
        """The operator's options as keywords of ``bpy.ops.softshadow.compare``."""
        return {name: (set(getattr(self, name)) if name == "models" else getattr(self, name))
                for name in ("resolution_percent", "reference_spp", "models", "cycles_spp",
                             "render_samples", "eevee_taa")}

    def execute(self, context):
        """Background mode and scripts: the same child, ticked here until it ends. In a window
        (the options dialog's OK), the modal comparison starts with these options instead."""
        import time

        if self.ask_options and self._in_window(context):
            bpy.ops.softshadow.compare("INVOKE_DEFAULT", ask_options=False, **self.options())
            return {"FINISHED"}
        try:
            job = self.make_job(context)
            while (step := job.tick()) is not None:
                print(f"softshadow: [{100 * step[0]:3.0f}%] compare: {step[1]}", flush=True)
                time.sleep(0.1)
        except BakeCancelled:
            self.report({"WARNING"}, "Compare cancelled")
            return {"CANCELLED"}
        except (BakeInputError, ChildBakeError) as exc:
            self.report({"ERROR"}, f"Compare failed: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, finish_line())
        return {"FINISHED"}

    def invoke(self, context, event):
        if not self._in_window(context):
            return self.execute(context)
        if self.ask_options:  # the dialog's OK calls execute, which starts the modal run
            return context.window_manager.invoke_props_dialog(self)
        try:
            job = self.make_job(context)
        except BakeInputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self.start_modal(context, job)

    def job_done(self, context):
        self.report({"INFO"}, finish_line())
        return {"FINISHED"}


def finish_line() -> str:
    text = bpy.context.window_manager.softshadow_compare
    rows = len(json.loads(text)["rows"]) if text else 0
    return (f"Soft Shadows compare finished: {rows} row(s); images '{IMAGE_PREFIX}...' and the "
            "table in the Compare panel")


def register():
    bpy.types.WindowManager.softshadow_compare = StringProperty(
        name="Last Comparison", default="", options={"SKIP_SAVE"},
        description="The last Compare's settings and rows (JSON), shown in the Compare panel")


def unregister():
    del bpy.types.WindowManager.softshadow_compare


classes = (SOFTSHADOW_OT_compare,)
