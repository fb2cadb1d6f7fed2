"""Ctrl-C held over a short block that must happen whole: a frame's files renamed into place
and listed in bake.json. SIGINT (Ctrl-C in a batch bake, the UI's Esc for its child bake) that
comes during the block is acted on as soon as it ends, so a finished frame is either listed
with all of its files or has none of them under a final name.
"""

from __future__ import annotations

import contextlib
import signal


@contextlib.contextmanager
def sigint_held():
    """Run the block with SIGINT held; a SIGINT that came is raised again after it (with the
    handler that was there before, e.g. KeyboardInterrupt). Where Python cannot set the handler
    (not the main thread, or a handler that Python did not install) the block runs as it is."""
    previous = signal.getsignal(signal.SIGINT)
    came = []
    try:
        if previous is None:
            raise ValueError("SIGINT's handler was not set from Python")
        signal.signal(signal.SIGINT, lambda signum, _frame: came.append(signum))
    except ValueError:  # not the main thread, or no handler to put back
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if came:
            signal.raise_signal(signal.SIGINT)


@contextlib.contextmanager
def sigint_noted():
    """For a whole batch bake: SIGINT raises KeyboardInterrupt as Python's own handler does, and
    is noted; yields ``came()``, True once one came. Given to the bake as its ``cancel``, it
    stops the bake at the next step even where the KeyboardInterrupt was raised inside a
    Python callback that Blender calls (the add-on's depsgraph handler, a render engine's) and
    Blender printed and dropped it. Only over Python's default handler: where SIGINT is
    ignored (a process started in the background) or another handler is set, nothing
    changes."""
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield lambda: False
        return
    came = []

    def note(signum, frame):
        came.append(signum)
        signal.default_int_handler(signum, frame)

    try:
        signal.signal(signal.SIGINT, note)
    except ValueError:      # not the main thread
        yield lambda: False
        return
    try:
        yield lambda: bool(came)
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
