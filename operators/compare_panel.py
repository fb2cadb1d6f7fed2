"""The sidebar's Compare panel (Soft Shadows tab): the Compare button (``softshadow.compare``,
``compare_operator.py``), the last comparison's summary table and the images it loaded.

Drawing only reads: the table is ``compare_summary()`` of the window manager's
``softshadow_compare`` (what ``compare_operator.store_summary`` kept), the images are those named
``compare_operator.IMAGE_PREFIX ...`` in ``bpy.data.images``.
"""

import json

import bpy
from bpy.app.translations import pgettext_iface as iface_

from .compare_operator import IMAGE_PREFIX
from .ui import _SidebarChild


def compare_summary(window_manager=None) -> dict | None:
    """The last comparison's summary: {"scene", "resolution", "reference_spp", "blender",
    "heading": [column names], "rows": [[cell text, ...], ...]}, or None before the first."""
    wm = window_manager or bpy.context.window_manager
    text = getattr(wm, "softshadow_compare", "")
    return json.loads(text) if text else None


def compare_images() -> list:
    """The images the last comparison loaded, by name."""
    return sorted((i for i in bpy.data.images if i.name.startswith(IMAGE_PREFIX)),
                  key=lambda i: i.name)


class SOFTSHADOW_PT_view3d_compare(_SidebarChild, bpy.types.Panel):
    """Compare the bake with Cycles on this scene; the last comparison's table"""

    bl_label = "Compare"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.operator("softshadow.compare", icon="IMAGE_REFERENCE")
        data = compare_summary(context.window_manager)
        if data is None:
            layout.label(text=iface_("No comparison yet"))
            return
        w, h = data.get("resolution") or (0, 0)
        layout.label(text=f"{data.get('scene')}: {w}x{h} px, truth "
                          f"{data.get('reference_spp')} spp")
        grid = layout.grid_flow(row_major=True, columns=len(data["heading"]), even_columns=False,
                                align=True)
        for cell in data["heading"]:
            grid.label(text=iface_(cell))
        for row in data["rows"]:
            for cell in row:
                grid.label(text=cell)
        col = layout.column(align=True)
        for img in compare_images():
            col.label(text=img.name[len(IMAGE_PREFIX):], icon="IMAGE_DATA")


classes = (SOFTSHADOW_PT_view3d_compare,)
