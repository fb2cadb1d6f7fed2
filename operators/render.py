"""Render passes through compositor File Output nodes, and read and write single-layer EXRs.

Conventions:
- Images are numpy arrays (H, W, C) float32 with **row 0 at the bottom** (Blender's pixel order);
  C = 4 (RGBA) as read. Position passes are world coordinates; Depth is the distance from the
  camera plane along the view axis (world units; background: 1e10 in Cycles, ~clip_end in EEVEE).
- Nothing here changes the scene for longer than one call: every node added is removed, every
  node muted is unmuted, ``render.use_compositing`` is put back.

Why File Output nodes: in background mode the Render Result's pixels are empty, so every pass is
written by the compositor as a single-layer 32-bit EXR and loaded back with ``images.load``
(``is_data`` on, ``pixels.foreach_get``). Compositing with no unmuted Render Layers node does not
render the scene, which makes the compositor a fast image writer too.
"""

from __future__ import annotations

import os
import re
from contextlib import contextmanager
from pathlib import Path

import bpy
import numpy as np

from . import compat, files, signals

# (file name, File Output kind, Render Layers socket)
POSITION = ("position", "VECTOR", "Position")
DEPTH = ("depth", "FLOAT", "Depth")
IMAGE = ("image", "RGBA", "Image")
NORMAL = ("normal", "VECTOR", "Normal")
ALPHA = ("alpha", "FLOAT", "Alpha")


#: EXR compression of the files a bake or compare keeps (``render_passes``' ``kept``,
#: ``write_exrs``): lossless and the smallest (at 1920x1080 about a fifth of NONE's size)
KEPT_CODEC = "ZIP"
#: EXR compression of scratch files, read back once and deleted: none, since ZIP takes about
#: 2x the time to write a 32-bit pass and 3x to read it (docs/performance.md, "Scratch passes
#: uncompressed")
SCRATCH_CODEC = "NONE"


def light_pass(file_name: str, lightgroup: str):
    """The slot of a Cycles light group's pass ``Combined_<lightgroup>``."""
    return (file_name, "RGBA", f"Combined_{lightgroup}")


def effective_resolution(scene) -> tuple[int, int]:
    """The size in pixels (width, height) that ``scene`` renders at: its resolution after its
    percentage, rounded down as Blender does (may be 0 for a tiny percentage)."""
    r = scene.render
    return (r.resolution_x * r.resolution_percentage // 100,
            r.resolution_y * r.resolution_percentage // 100)


def add_light_groups(view_layer, lights, prefix: str) -> list[str]:
    """Put each light object of ``lights`` alone in a Cycles light group ``<prefix><i>`` of
    ``view_layer`` (made when missing); returns the group names in order (their passes:
    ``light_pass``). The caller restores ``obj.lightgroup`` and removes the groups."""
    names = []
    for i, obj in enumerate(lights):
        name = f"{prefix}{i}"
        if view_layer.lightgroups.get(name) is None:
            view_layer.lightgroups.add(name=name)
        obj.lightgroup = name
        names.append(name)
    return names


def read_exr(path) -> np.ndarray:
    """Pixels of an image file as (H, W, 4) float32, row 0 at the bottom, no colour transform.

    The image datablock is removed again. Raises OSError naming the file when it has no pixels.
    """
    path = str(path)
    files.check_complete(path)  # bpy 5.0 crashes loading a truncated EXR (full disk)
    image = bpy.data.images.load(path, check_existing=False)
    try:
        image.colorspace_settings.is_data = True
        w, h = image.size
        if w == 0 or h == 0:
            raise OSError(f"{path}: no pixels could be read")
        buf = np.empty(w * h * image.channels, dtype=np.float32)
        image.pixels.foreach_get(buf)
        arr = buf.reshape(h, w, image.channels)
    finally:
        bpy.data.images.remove(image)
    if arr.shape[2] < 4:  # grey or RGB files: pad to RGBA
        pad = np.ones((h, w, 4), dtype=np.float32)
        pad[..., : arr.shape[2]] = arr
        if arr.shape[2] == 1:
            pad[..., 1:3] = arr
        arr = pad
    return arr


def written_file(directory, name: str, ext: str = "exr") -> Path:
    """The file a File Output slot ``name`` wrote in ``directory`` (``name.ext`` or
    ``name####.ext``); raises FileNotFoundError naming the slot and folder."""
    pattern = re.compile(re.escape(name) + r"\d*\." + re.escape(ext) + "$")
    found = sorted(p for p in Path(directory).iterdir() if pattern.fullmatch(p.name))
    if not found:
        raise FileNotFoundError(f"render pass '{name}' was not written to {directory}")
    return found[-1]


@contextmanager
def isolated_compositor(scene):
    """The scene's compositor tree with every existing node muted, for the duration.

    Yields the tree. At exit: the nodes added inside are removed, mute flags restored, a tree
    made for the purpose taken away again, ``render.use_compositing`` (on inside) and
    ``render.use_sequencer`` (off inside) put back. The user's nodes
    and links are never removed.
    """
    snap = compat.compositor_snapshot(scene)
    had_tree = snap.get("had_tree", True) and not (
        compat.VERSION >= (5, 0) and snap["group"] is None)
    use_compositing = scene.render.use_compositing
    use_sequencer = scene.render.use_sequencer
    tree = compat.compositor_tree(scene)
    original = {n.name for n in tree.nodes} if had_tree else set()
    mutes = {n.name: n.mute for n in tree.nodes if n.name in original}
    made_defaults = [n.name for n in tree.nodes if n.name not in original]
    for node in tree.nodes:  # the user's nodes and Blender's defaults of a new tree
        if node.bl_idname not in ("NodeFrame", "NodeReroute"):
            node.mute = True
    scene.render.use_compositing = True
    scene.render.use_sequencer = False  # with strips, render() would show the sequencer
    try:
        yield tree
    finally:
        for node in list(tree.nodes):
            if node.name not in original and node.name not in made_defaults:
                tree.nodes.remove(node)
        for name, mute in mutes.items():
            node = tree.nodes.get(name)
            if node is not None:
                node.mute = mute
        scene.render.use_compositing = use_compositing
        scene.render.use_sequencer = use_sequencer
        compat.compositor_restore(scene, snap, made_nodes=made_defaults)


def run_compositor(scene, view_layer=None) -> None:
    """Render (or, with no unmuted Render Layers node, only composite) the current frame."""
    kwargs = {"write_still": False, "scene": scene.name}
    if view_layer is not None:
        kwargs["layer"] = view_layer.name
    with signals.held_during_blender():
        result = bpy.ops.render.render(**kwargs)
    if "CANCELLED" in result:
        raise RuntimeError(f"Scene '{scene.name}': render was cancelled by Blender")


def render_passes(scene, directory, slots, *, view_layer=None, kept=()) -> dict[str, Path]:
    """Render the current frame and write each pass in ``slots`` as a single-layer 32-bit EXR.

    ``slots``: (file name, kind, Render Layers socket) triples (see POSITION, DEPTH, IMAGE,
    ``light_pass``); the passes must already be enabled on the view layer (``enable_passes``).
    ``kept``: the file names that the caller keeps as outputs, written with KEPT_CODEC; the
    others are scratch files (read back and deleted), written with SCRATCH_CODEC.
    ``directory`` should be empty (files are found by name). Returns {file name: path}.
    """
    view_layer = view_layer or scene.view_layers[0]
    directory = str(directory)
    os.makedirs(directory, exist_ok=True)
    # a new Render Layers node has Blender call the engine's Python (its passes): a Ctrl-C
    # raised there was dropped and the node came without them ('pass not available')
    with signals.held_during_blender(), isolated_compositor(scene) as tree:
        rl = tree.nodes.new("CompositorNodeRLayers")
        rl.scene = scene
        rl.layer = view_layer.name
        inputs = {}
        for codec, group in ((KEPT_CODEC, [s for s in slots if s[0] in kept]),
                             (SCRATCH_CODEC, [s for s in slots if s[0] not in kept])):
            if group:  # one File Output node per codec (a node has one format)
                inputs.update(compat.new_file_output(tree, directory,
                                                     [(n, k) for n, k, _ in group],
                                                     exr_codec=codec)[1])
        for name, _kind, socket in slots:
            out = rl.outputs.get(socket)
            if out is None:
                raise RuntimeError(f"View layer '{view_layer.name}': render pass '{socket}' is "
                                   "not available (is it enabled for this engine?)")
            tree.links.new(out, inputs[name])
        run_compositor(scene, view_layer)
    return {name: written_file(directory, name) for name, _k, _s in slots}


def enable_passes(view_layer, *, position=False, depth=False, normal=False) -> None:
    """Switch on the Position, Depth and/or Normal pass of ``view_layer`` (never switches any
    off)."""
    if position:
        view_layer.use_pass_position = True
    if depth:
        view_layer.use_pass_z = True
    if normal:
        view_layer.use_pass_normal = True


#: a Normal pass pixel shorter than this is no normal (background holds 0; an edge pixel whose
#: samples point every way averages to about 0)
MIN_NORMAL_LENGTH = 1e-3


def world_normals(normal_pass: np.ndarray, space: str, camera_obj, mask=None) -> np.ndarray:
    """Unit world-space normals (H, W, 3) float64 of the side the camera sees, from a Normal
    pass ((H, W, >=3)) in ``space`` ('WORLD' or 'CAMERA', ``compat.normal_pass_space``).

    Each normal is divided by its length (EEVEE's are 0.9996 long, Cycles' edge pixels are means).
    Zero where ``mask`` (when given) is False, where the pass is not finite, and where it is
    shorter than MIN_NORMAL_LENGTH: the engine reads a zero normal as "none" (solid angle)."""
    n = np.asarray(normal_pass, dtype=np.float64)[..., :3]
    if space == "CAMERA":
        n = n @ np.array(camera_obj.matrix_world, dtype=np.float64)[:3, :3].T
    elif space != "WORLD":
        raise ValueError(f"normal pass space must be 'WORLD' or 'CAMERA', got {space!r}")
    with np.errstate(invalid="ignore", over="ignore"):
        # the squares summed in np.sum's order, without its (H, W, 3) temporaries: 2.4x faster
        # at 1920x1080, bit for bit the same
        length = n[..., 0] * n[..., 0]
        length += n[..., 1] * n[..., 1]
        length += n[..., 2] * n[..., 2]
        np.sqrt(length, out=length)
        ok = np.isfinite(length) & (length >= MIN_NORMAL_LENGTH)
        if mask is not None:
            ok &= np.asarray(mask, dtype=bool)
        out = n / np.where(ok, length, 1.0)[..., None]
        out[~ok] = 0.0          # masked out, too short, or not finite
    return out


def image_from_array(name: str, arr: np.ndarray):
    """A float, non-colour image datablock holding ``arr`` ((H, W), (H, W, 3) or (H, W, 4),
    row 0 at the bottom). Grey arrays go to R, G and B with alpha 1. The caller removes it."""
    arr = np.asarray(arr, dtype=np.float32)
    h, w = arr.shape[:2]
    rgba = np.ones((h, w, 4), dtype=np.float32)
    if arr.ndim == 2:
        rgba[..., 0] = rgba[..., 1] = rgba[..., 2] = arr
    else:
        rgba[..., : min(arr.shape[2], 4)] = arr[..., :4]
    image = bpy.data.images.new(name, w, h, alpha=True, float_buffer=True)
    image.colorspace_settings.is_data = True
    image.pixels.foreach_set(rgba.ravel())
    image.update()
    return image


@contextmanager
def temporary_images(arrays: dict):
    """Image datablocks for {name: array} (see ``image_from_array``), removed at exit."""
    images = {}
    try:
        for name, arr in arrays.items():
            images[name] = image_from_array(f".softshadow_{name}", arr)
        yield images
    finally:
        for image in images.values():
            bpy.data.images.remove(image)


@contextmanager
def loaded_images(paths: dict, *, data: bool):
    """Image datablocks loaded from {name: path} (``data``: non-colour), removed at exit."""
    images = {}
    try:
        for name, path in paths.items():
            image = bpy.data.images.load(str(path), check_existing=False)
            image.colorspace_settings.is_data = data
            images[name] = image
        yield images
    finally:
        for image in images.values():
            bpy.data.images.remove(image)


def write_exrs(scene, directory, arrays: dict, *, png=()) -> dict[str, Path]:
    """Write each {file name: array} as a single-layer 32-bit RGBA EXR in ``directory`` through
    the compositor (no render), in one compositor run. ``png``: names of ``arrays`` also written
    as 8-bit RGBA PNGs through the scene's view transform, into ``directory/png`` (their paths
    under ``"<name>.png"``). Returns {file name: path}."""
    directory = str(directory)
    os.makedirs(directory, exist_ok=True)
    png = [n for n in arrays if n in set(png)]
    with temporary_images(arrays) as images, isolated_compositor(scene) as tree:
        _node, inputs = compat.new_file_output(tree, directory, [(n, "RGBA") for n in arrays],
                                               exr_codec=KEPT_CODEC)
        png_inputs = (compat.new_file_output(tree, directory + "/png", [(n, "RGBA") for n in png],
                                             file_format="PNG", color_depth="8")[1]
                      if png else {})
        for name, image in images.items():
            img_node = tree.nodes.new("CompositorNodeImage")
            img_node.image = image
            tree.links.new(img_node.outputs["Image"], inputs[name])
            if name in png_inputs:
                tree.links.new(img_node.outputs["Image"], png_inputs[name])
        run_compositor(scene)
    out = {name: written_file(directory, name) for name in arrays}
    out.update((f"{name}.png", written_file(directory + "/png", name, "png")) for name in png)
    return out


def camera_frame(scene, camera_obj):
    """(xmin, xmax, ymin, ymax, z) of the camera's view frame in camera space (z < 0 for a
    perspective camera at the frame's distance), with the scene's aspect and shift."""
    corners = [tuple(v) for v in camera_obj.data.view_frame(scene=scene)]
    xs = [c[0] for c in corners]
    ys = [c[1] for c in corners]
    return min(xs), max(xs), min(ys), max(ys), corners[0][2]


def positions_from_depth(scene, camera_obj, depth: np.ndarray, offset_px=(0.0, 0.0)):
    """World positions (H, W, 3) float64 rebuilt from a planar Depth pass (H, W) and the camera.

    Pixel (row r from the bottom, column c) is taken at ((c + 0.5 + dx) / W, (r + 0.5 + dy) / H)
    of the view frame, (dx, dy) = ``offset_px`` (see ``sample_offset``). Background pixels get
    meaningless positions: mask them with ``foreground_mask``.
    """
    depth = np.asarray(depth, dtype=np.float64)
    h, w = depth.shape
    dx, dy = offset_px
    xmin, xmax, ymin, ymax, z = camera_frame(scene, camera_obj)
    u = (np.arange(w) + 0.5 + dx) / w
    v = (np.arange(h) + 0.5 + dy) / h
    x = xmin + u[None, :] * (xmax - xmin)
    y = ymin + v[:, None] * (ymax - ymin)
    x, y = np.broadcast_to(x, (h, w)), np.broadcast_to(y, (h, w))
    if camera_obj.data.type == "ORTHO":
        local = np.stack([x, y, -depth], axis=-1)
    else:
        scale = depth / -z
        local = np.stack([x * scale, y * scale, z * scale], axis=-1)
    m = np.array(camera_obj.matrix_world, dtype=np.float64)
    return local @ m[:3, :3].T + m[:3, 3]


def sample_offset(scene, camera_obj, positions: np.ndarray, mask: np.ndarray):
    """Where in their pixels a render's data passes were sampled, (dx, dy) in pixels from the
    pixel centre (+x right, +y up): the median over ``mask`` of the Position pass projected back
    onto the view frame. Cycles gives (0, 0); EEVEE gives the jitter of its TAA sample (0 with
    one sample). Robust to EEVEE's float16 positions (the median of many pixels)."""
    if not mask.any():
        return 0.0, 0.0
    h, w = mask.shape
    inv = np.linalg.inv(np.array(camera_obj.matrix_world, dtype=np.float64))
    local = np.asarray(positions, dtype=np.float64)[mask] @ inv[:3, :3].T + inv[:3, 3]
    xmin, xmax, ymin, ymax, z = camera_frame(scene, camera_obj)
    if camera_obj.data.type == "ORTHO":
        fx, fy = local[:, 0], local[:, 1]
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            s = z / local[:, 2]
        fx, fy = local[:, 0] * s, local[:, 1] * s
    rows, cols = np.nonzero(mask)
    du = (fx - xmin) / (xmax - xmin) * w - (cols + 0.5)
    dv = (fy - ymin) / (ymax - ymin) * h - (rows + 0.5)
    ok = np.isfinite(du) & np.isfinite(dv)
    if not ok.any():
        return 0.0, 0.0
    return float(np.median(du[ok])), float(np.median(dv[ok]))


def foreground_mask(depth: np.ndarray, camera_obj, positions=None) -> np.ndarray:
    """True where a pixel shows geometry: finite Depth in (0, clip_end) and, when given, finite
    positions. Background (Cycles Depth 1e10, EEVEE ~clip_end) and NaN/inf are False."""
    depth = np.asarray(depth, dtype=np.float64)
    clip_end = float(camera_obj.data.clip_end)
    with np.errstate(invalid="ignore"):
        mask = np.isfinite(depth) & (depth > 0.0) & (depth < clip_end * (1.0 - 1e-4))
    if positions is not None:
        mask &= np.all(np.isfinite(positions), axis=-1)
    return mask


def box_filter(arr: np.ndarray, k: int) -> np.ndarray:
    """Average k x k blocks of an (H*k, W*k, ...) array into (H, W, ...)."""
    if k == 1:
        return arr
    # the sum of k x k strided views: numpy's mean over two non-adjacent axes of the reshaped
    # array is several times slower (0.23 s a bake at 640 x 480 x 4 and k = 4)
    out = np.array(arr[0::k, 0::k], dtype=np.result_type(arr.dtype, np.float64))
    for i in range(k):
        for j in range(k):
            if i or j:
                out += arr[i::k, j::k]
    out /= k * k
    return out
