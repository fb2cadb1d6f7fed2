"""What a comparison can be asked for: defaults, their checks, and :class:`CompareError`.

Names follow the bake's: ``samples`` are the light samples of the engine's reference model,
``render_samples`` the samples of the bake's own (shadowless) Cycles render; ``spp`` are the
samples per pixel of the Cycles contenders, ``reference_spp`` those of the ground truth (two
halves), ``aa`` the bake's k x k sub-pixel factors.
"""

from __future__ import annotations

from ...softshadow_addon.models import MODELS

DEFAULT_SPP = (1, 4, 16, 64, 256)
DEFAULT_MODELS = ("paper", "exact_tangent", "smooth", "physical", "reference")
DEFAULT_AA = (1, 2)
DEFAULT_REFERENCE_SPP = 1024
#: the sweep of the bake's own (shadowless) Cycles render samples: each (model, aa) is a curve
DEFAULT_RENDER_SAMPLES = (1, 4, 16, 64)


def sample_counts(render_samples) -> tuple[int, ...]:
    """``render_samples`` (one int or a sequence of them) as a tuple of ints."""
    if isinstance(render_samples, (int, float, str)):
        return (int(render_samples),)
    return tuple(int(v) for v in render_samples)


class CompareError(ValueError):
    """Bad input for a comparison; the message names the file, object or option."""


def check_options(spp, models, reference_spp, aa, render_samples, repeat=1) -> None:
    """Raise CompareError naming the command-line option of the first bad value."""
    for name, values, low in (("--spp", spp, 1), ("--aa", aa, 1)):
        bad = [v for v in values if int(v) < low]
        if bad:
            raise CompareError(f"{name}: values must be at least {low}, got {bad}")
    if int(reference_spp) < 2:
        raise CompareError(f"--reference-spp must be at least 2, got {reference_spp}")
    if int(repeat) < 1:
        raise CompareError(f"--repeat must be at least 1, got {repeat}")
    counts = sample_counts(render_samples)
    if not counts or min(counts) < 1:
        raise CompareError(f"--render-samples: values must be at least 1, got "
                           f"{list(counts)}")
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise CompareError(f"--models: unknown model(s) {unknown}; known: {sorted(MODELS)}")
