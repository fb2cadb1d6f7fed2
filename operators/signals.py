"""Ctrl-C and SIGTERM held while Blender runs Python that it calls itself (render engines,
file load and save handlers, depsgraph handlers), then raised as KeyboardInterrupt in the
caller. No Blender state (standard library only).
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

#: the signals that stop a bake: Ctrl-C (the UI's Esc for its child bake) and a farm's SIGTERM
STOPPING = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def held_during_blender():
    """Hold Ctrl-C and SIGTERM while Blender renders (or changes frame, evaluates the depsgraph,
    opens or saves a file), then raise KeyboardInterrupt here.

    A KeyboardInterrupt raised inside a Python callback that Blender calls (a render engine's,
    the add-on's depsgraph handler) is printed by Blender as a traceback, and Blender goes on
    to the end anyway: the signal is lost. Noting it and raising it once Blender has returned
    gives the caller's one-line handling instead. (The UI bake's Esc test failed in 5 of 18
    runs while frame_set ran outside this, 0 of 10 inside; later a race of the test itself was
    found that can fail it too: that count mixes both. CI once caught Ctrl-C inside Cycles'
    ``version_update`` handler while the batch bake opened its .blend.) Outside the main
    thread (no signal handlers there), or where a handler was not set from Python (Blender's
    own, which could not be put back), it does nothing.
    """
    if (threading.current_thread() is not threading.main_thread()
            or any(signal.getsignal(sig) is None for sig in STOPPING)):
        yield
        return
    noted = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: noted.append(signum))
                for sig in STOPPING}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if noted:
        raise KeyboardInterrupt(signal.Signals(noted[0]).name)
