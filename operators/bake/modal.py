"""The modal half of an operator whose work runs in a child process (the UI bake, Compare).

``ChildJobModal`` is mixed into a ``bpy.types.Operator``: ``start_modal`` adds a timer that
ticks ``self._job`` (a ``child_bake.ChildBake``-like step generator: ``tick()`` gives
(fraction in [0, 1], text) per step and None at the end; ``cancel()``; ``close()``), with the
progress in the window manager's bar and the status bar, and Esc cancelling. The operator
names its messages (``job_name``, ``cancelled_message``) and says what happens at the end
(``job_done``).
"""

from __future__ import annotations

from .child_bake import ChildBakeError
from .options import BakeInputError
from .pipeline import BakeCancelled


class ChildJobModal:
    """Mixin: the timer, Esc, progress and error reports of a child job (module docstring)."""

    _timer = None
    _job = None
    #: the status bar's name of the job ("Soft Shadows: 40% ..."), and of its failure reports
    job_name = "Soft Shadows"
    failed_message = "Soft Shadows failed"
    cancelled_message = "Soft Shadows cancelled"
    starting_text = "starting"
    #: seconds between ticks; redraw every area per step (panels showing the job's results)
    tick_seconds = 0.05
    redraw = False

    def start_modal(self, context, job) -> set:
        """Run ``job`` modally in the context's window; returns {'RUNNING_MODAL'}."""
        self._job = job
        wm = context.window_manager
        self._timer = wm.event_timer_add(self.tick_seconds, window=context.window)
        wm.progress_begin(0.0, 1.0)
        wm.modal_handler_add(self)
        context.workspace.status_text_set(f"{self.job_name}: {self.starting_text} (Esc cancels)")
        return {"RUNNING_MODAL"}

    def _finish(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        context.workspace.status_text_set(None)

    def cancel(self, context):
        """Blender ends the modal operator (a file loaded, the window closed): stop at once."""
        if self._job is not None:
            self._job.close()
        self._finish(context)

    def job_done(self, context) -> set:
        """Called once the job has ended well (the timer is gone); returns the operator's
        result."""
        return {"FINISHED"}

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS" and not self._job.cancelled:
            self._job.cancel()
            context.workspace.status_text_set(f"{self.job_name}: cancelling")
            return {"RUNNING_MODAL"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}  # the user's scene is not the one the child works on
        try:
            step = self._job.tick()
        except BakeCancelled:
            self._finish(context)
            self.report({"WARNING"}, self.cancelled_message)
            return {"CANCELLED"}
        except (BakeInputError, ChildBakeError) as exc:  # the child's own one line
            self._finish(context)
            self.report({"ERROR"}, f"{self.failed_message}: {exc}")
            return {"CANCELLED"}
        except Exception as exc:  # this side failed (a folder, a file): never leave a child
            self._job.close()
            self._finish(context)
            self.report({"ERROR"}, f"{self.failed_message}: {type(exc).__name__}: {exc}")
            return {"CANCELLED"}
        if step is not None:
            fraction, text = step
            context.window_manager.progress_update(fraction)
            context.workspace.status_text_set(
                f"{self.job_name}: {100 * fraction:.0f}% {text} "
                + ("(cancelling)" if self._job.cancelled else "(Esc cancels)"))
            if self.redraw:
                for area in context.screen.areas:
                    area.tag_redraw()
            return {"RUNNING_MODAL"}
        self._finish(context)
        return self.job_done(context)
