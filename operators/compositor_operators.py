"""The Link Compositor and Unlink Compositor operators (a bake folder into the scene's own
compositor, and back; the work is ``compositor_link``'s).

``link_folder(scene, directory)`` and ``unlink_scene(scene)`` are the plain functions behind
them (scripts, tests, the UI bake call them): the folder is ``scene.softshadow.output_dir``
when ``directory`` is empty ('//' is the .blend's folder).
"""

from __future__ import annotations

from pathlib import Path

import bpy
from bpy.props import StringProperty

from . import compat, compositor_link
from .bake import read_manifest


def bake_folder(scene, directory: str = "") -> Path:
    """The bake folder to link: ``directory``, else the scene's output folder, made absolute."""
    return Path(bpy.path.abspath(directory or scene.softshadow.output_dir))


def link_folder(scene, directory: str = "") -> dict:
    """Link the bake in ``directory`` (default: the scene's output folder) into ``scene``'s
    compositor; returns the link's record. ``compositor_link.LinkError`` when it cannot."""
    folder = bake_folder(scene, directory)
    return compositor_link.link(scene, folder, read_manifest(folder))


def unlink_scene(scene) -> bool:
    """Unlink ``scene``'s compositor (``compositor_link.unlink``); False when not linked."""
    return compositor_link.unlink(scene)


class SOFTSHADOW_OT_link_compositor(bpy.types.Operator):
    """Put the baked soft shadows into the scene's compositor, for F12 and Render Animation"""

    bl_idname = "softshadow.link_compositor"
    bl_label = "Link Compositor"
    bl_options = {"REGISTER", "UNDO"}

    directory: StringProperty(name="Bake Folder", subtype="DIR_PATH", default="",
                              options=compat.blend_relative_path_options(),
                              description="The bake's output folder (empty: the scene's Output "
                                          "Folder)")

    @classmethod
    def poll(cls, context):
        if context.scene is None:
            return compat.poll_refused(cls, "No scene")
        return True

    def execute(self, context):
        try:
            record = link_folder(context.scene, self.directory)
        except compositor_link.LinkError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Compositor linked to {record['directory']} "
                              f"({record['engine'].title()})")
        return {"FINISHED"}


class SOFTSHADOW_OT_unlink_compositor(bpy.types.Operator):
    """Take the baked soft shadows out of the scene's compositor and restore it as it was"""

    bl_idname = "softshadow.unlink_compositor"
    bl_label = "Unlink Compositor"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is None or not compositor_link.is_linked(context.scene):
            return compat.poll_refused(cls, "The compositor is not linked to a bake")
        return True

    def execute(self, context):
        unlink_scene(context.scene)
        self.report({"INFO"}, "Compositor unlinked and restored")
        return {"FINISHED"}


classes = (SOFTSHADOW_OT_link_compositor, SOFTSHADOW_OT_unlink_compositor)
