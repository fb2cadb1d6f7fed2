"""Compare the bake with Cycles' own soft shadows: ground truth, contenders, errors, time.

``compare_scene(blend, out_dir, ...)`` opens a .blend (without running its scripts; it is never
saved) and measures, at one frame and resolution:

1. **Ground truth** (``truth.py``): Cycles renders the primitives' generated geometry with real
   soft shadows at the reference sample count, as two halves with different seeds, on a scene
   arranged by ``scene.py`` (true sphere lights, direct light only, a 1-pixel box filter, one
   light group per soft-shadowed light). Its own noise is printed and stored.
2. **Cycles contenders** at each ``spp`` (other seeds), and
3. **bake contenders** for each model and ``aa``, swept over the bake's render samples (each
   setting a curve; ``contenders.py``): seconds, shadow-density and final-image errors against
   the truth; per curve the time to reach an image error (``report.times_to_error``).
4. Outputs in DIR (``pipeline.py``, ``pictures.py``): ``compare.json``, ``side_by_side.png``,
   ``heatmaps/<row>.png``, ``accuracy_vs_time.png``, ``report.md``.

| module          | what it holds                                                           |
| --------------- | ----------------------------------------------------------------------- |
| ``options``     | defaults, option checks, :class:`CompareError`                          |
| ``exact``       | exact Cycles geometry of the primitives (points, curves, tangent solids)|
| ``coverage``    | the truth's geometric bias: Cycles' coverage against the exact hulls    |
| ``scene``       | the scene arranged for the renders; one Cycles render read as arrays    |
| ``truth``       | the ground truth per light, its receiver mask and noise                 |
| ``contenders``  | Cycles and bake contenders (frozen objects) and their rows              |
| ``eevee``       | EEVEE's own soft shadows per TAA count (``--eevee``), CPU-emulated rows |
| ``world``       | the World row: the world-only Cycles truth, the world at the receivers   |
| ``pictures``    | side_by_side.png and the heatmaps                                       |
| ``pipeline``    | :func:`compare_scene`: everything above in order, compare.json          |
| ``commands``    | the ``compare`` and ``demo`` commands (``CLI_COMMANDS``)                |

Settings carry the bake's names: ``samples`` (light samples of the reference model) and
``render_samples`` (samples of the bake's own Cycles render).
"""

from . import coverage, exact, world
from .commands import CLI_COMMANDS, DEMO, DEMO_SAMPLE, cli_commands
from .contenders import (
    CONTENDER_SEED,
    BakeContender,
    Bench,
    CyclesContender,
    bake_contenders,
    cycles_contenders,
    measured_row,
)
from .options import (
    DEFAULT_AA,
    DEFAULT_MODELS,
    DEFAULT_REFERENCE_SPP,
    DEFAULT_RENDER_SAMPLES,
    DEFAULT_SPP,
    CompareError,
    check_options,
)
from .pictures import write_pictures
from .pipeline import compare_scene
from .scene import (
    CASTER_INDEX,
    Frame,
    Setup,
    blender_output_hidden,
    dilate,
    prepare_scene,
    render_frame,
    set_shadows,
)
from .truth import REFERENCE_SEEDS, Truth, ground_truth

__all__ = [
    "CASTER_INDEX", "CLI_COMMANDS", "CONTENDER_SEED", "DEFAULT_AA", "DEFAULT_MODELS",
    "DEFAULT_REFERENCE_SPP", "DEFAULT_RENDER_SAMPLES", "DEFAULT_SPP", "DEMO", "DEMO_SAMPLE",
    "REFERENCE_SEEDS", "BakeContender", "Bench", "CompareError", "CyclesContender", "Frame",
    "Setup", "Truth", "bake_contenders", "blender_output_hidden", "check_options",
    "cli_commands", "compare_scene", "coverage", "world", "cycles_contenders", "dilate", "exact",
    "ground_truth",
    "measured_row", "prepare_scene", "render_frame", "set_shadows", "write_pictures",
]
