"""Metrics, pictures and the report of a comparison with Cycles (numpy only; no bpy).

One module per job; the names below are this package's interface (``report.true_density``):

| module        | what it holds                                                          |
| ------------- | ---------------------------------------------------------------------- |
| ``metrics``   | true density from light passes, penumbra mask, density and image errors, |
|               | per light penumbra RMSE / bias and the reference's own noise            |
| ``png``       | an 8-bit RGB PNG writer and reader (zlib only)                         |
| ``font``      | the 5x7 bitmap font: text masks, drawing, wrapping                     |
| ``pictures``  | sRGB images, density greys, error heatmaps, labels, grids              |
| ``curves``    | contenders as curves over their sample counts, time to reach an error |
| ``plots``     | the accuracy-against-time plot (matplotlib, or a plain raster plot)    |
| ``writer``    | report.md (table, equal-error time ratios) and compare.json            |

The pictures are written by the PNG writer with the bitmap font for labels, so they work inside
Blender, which ships no matplotlib. Images have row 0 at the top; radiance is linear.
"""

from .curves import (
    IMAGE_TARGETS,
    curve_name,
    curves,
    eevee_label,
    time_lines,
    time_table,
    time_to_error,
    times_to_error,
)
from .font import draw_text, text_mask, wrap
from .metrics import (
    LIGHT_FLOOR,
    LUMA,
    PENUMBRA,
    density_metrics,
    image_rmse,
    light_metrics,
    light_noise,
    luminance,
    penumbra_mask,
    reference_noise,
    true_density,
)
from .pictures import HEAT_MAX, colour_bar, density_image, grid, heatmap, label, to_srgb8
from .plots import loggable, plot_accuracy_vs_time
from .png import read_png, write_png
from .writer import equal_error_ratios, markdown_table, ratio_table, write_json, write_report

__all__ = [
    "HEAT_MAX", "IMAGE_TARGETS", "LIGHT_FLOOR", "curve_name", "curves", "eevee_label", "time_lines",
    "time_table", "time_to_error", "times_to_error", "LUMA", "PENUMBRA", "colour_bar",
    "density_image",
    "density_metrics", "draw_text", "equal_error_ratios", "grid", "heatmap", "image_rmse",
    "label", "light_metrics", "light_noise", "loggable", "luminance", "markdown_table",
    "penumbra_mask", "plot_accuracy_vs_time",
    "ratio_table", "read_png", "reference_noise", "text_mask", "to_srgb8", "true_density", "wrap",
    "write_json", "write_png", "write_report",
]
