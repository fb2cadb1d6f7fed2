"""An Environment Texture's image as linear radiance pixels for the world's SH projection.

``image_radiance(image, where)`` gives (H, W, 3) float32 scene-linear RGB, rows as
``Image.pixels`` has them (row 0 the bottom: softshadow_addon/world_project.py's convention),
read with one ``foreach_get``, packed or from disk alike. What each kind of image gives:

- a float image (EXR, HDR, a float generated image): its float buffer as is (Blender keeps it
  scene linear);
- an 8-bit image: ``sRGB`` decoded with the sRGB curve; ``Non-Color`` and ``Linear Rec.709`` as
  is; any other colour space refused naming it;
- 1 or 2 channels (grey, grey + alpha): the grey in all three; alpha is always ignored.

Refused with ExportError naming the world, the node and the image: no image, an image of
source other than a file or generated (movie, sequence, UDIM tiles, viewer), and an image
without pixels (its file missing or unreadable, not packed).
"""

from __future__ import annotations

import numpy as np

from .checks import ExportError

#: sources whose one still image is read
SOURCES = ("FILE", "GENERATED")
#: 8-bit colour spaces: name -> decode (None: the values are linear already)
BYTE_SPACES = {
    "sRGB": "srgb",
    "Non-Color": None,
    "Linear Rec.709": None,
}


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def image_radiance(image, where: str) -> np.ndarray:
    """(H, W, 3) float32 linear radiance of ``image`` (module docstring); ``where`` starts every
    error ("World 'Sky': node 'HDRI' (ShaderNodeTexEnvironment)")."""
    if image is None:
        raise ExportError(f"{where} has no image; choose an image or remove the node")
    label = f"{where}: image '{image.name}'"
    if image.source not in SOURCES:
        raise ExportError(f"{label} is a {image.source.lower()} image; only a still image "
                          "(a file or a generated image) is read")
    width, height = (int(v) for v in image.size)
    count = len(image.pixels) if width * height else 0
    channels = int(image.channels)
    if width * height == 0 or count == 0 or count != width * height * channels:
        packed = image.packed_file is not None
        raise ExportError(f"{label} has no pixels ("
                          + ("its packed data cannot be read" if packed else
                             f"its file '{image.filepath}' is missing or unreadable; pack it "
                             "into the .blend or fix the path") + ")")
    flat = np.empty(count, dtype=np.float32)
    image.pixels.foreach_get(flat)
    pixels = flat.reshape(height, width, channels)
    rgb = pixels[..., :3] if channels >= 3 else np.repeat(pixels[..., :1], 3, axis=-1)
    if image.is_float:
        return np.ascontiguousarray(rgb)
    space = image.colorspace_settings.name
    if space not in BYTE_SPACES:
        raise ExportError(f"{label} is an 8-bit image in colour space '{space}'; read are "
                          f"{', '.join(BYTE_SPACES)} (or a float image)")
    return _srgb_to_linear(rgb) if BYTE_SPACES[space] == "srgb" else np.ascontiguousarray(rgb)
