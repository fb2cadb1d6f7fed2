"""Wall-clock seconds per stage of one ``evaluate`` call (``evaluate_detailed(profile=True)``).

The stages (``STAGES``, in the order the work happens for each light):

- ``prepare``: the points' checks (finite, within MAX_MAGNITUDE) and each light's receivers;
- ``tiling``: ordering the points into tiles and the tiles' bounding balls;
- ``cull_chunks``, ``cull_tiles``, ``cull_points``: the planner's three culling levels;
- ``umbra``: tiles, then 4 x 4 pixel sub-tiles, a model proves wholly in umbra (density 1
  without evaluating);
- ``model``: the models' own density calls;
- ``compose``: combining densities per point (compose.py) and gathering/scattering the chunks.

Seconds are wall time (time.perf_counter) and include whatever else the machine is doing; the
timer costs about a microsecond per stage entered, and nothing when profiling is off.
"""

from __future__ import annotations

import time
from contextlib import contextmanager, nullcontext

STAGES = ("prepare", "tiling", "cull_chunks", "cull_tiles", "umbra", "cull_points", "model",
          "compose")

_OFF = nullcontext()


class Stages:
    """Accumulates seconds per stage name; ``stages("model")`` is a context manager."""

    def __init__(self, enabled: bool):
        self.enabled = bool(enabled)
        self.seconds = dict.fromkeys(STAGES, 0.0)

    def __call__(self, name: str):
        return self._timed(name) if self.enabled else _OFF

    @contextmanager
    def _timed(self, name: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] += time.perf_counter() - start

    def report(self) -> dict:
        """{stage: seconds} (a plain, JSON-ready dict)."""
        return dict(self.seconds)
