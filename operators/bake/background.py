"""Work the UI bake does off the main thread, polled in short steps: the engine's evaluation.

``in_background(fn, step)`` is a generator: it runs ``fn()`` (pure numpy: the engine, never
bpy) in a daemon thread and yields ``step`` each time the thread has not finished within
``POLL_S`` seconds, so that a modal operator's timer ticks stay short and Esc is read between
them. It returns ``fn()``'s result or raises its exception. Closing it (a cancelled bake) stops
waiting at once; the thread finishes its evaluation unobserved and its result is dropped.
"""

from __future__ import annotations

import threading

POLL_S = 0.02  # seconds one step waits for the thread before handing control back


def in_background(fn, step, poll_s: float = POLL_S):
    """Generator: ``fn()`` in a thread, ``step`` yielded while it runs; returns its result."""
    box: dict = {}

    def work():
        try:
            box["result"] = fn()
        except BaseException as exc:  # handed to the main thread
            box["error"] = exc

    thread = threading.Thread(target=work, name="softshadow-evaluate", daemon=True)
    thread.start()
    while True:
        thread.join(poll_s)
        if not thread.is_alive():
            break
        yield step
    if "error" in box:
        raise box["error"]
    return box["result"]
