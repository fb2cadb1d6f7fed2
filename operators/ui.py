"""User interface: a "Soft Shadows" tab in the 3D viewport's sidebar (N panel), a panel in the
Render properties and one in a light's Object Data properties.

- The sidebar: primitives (a UIList of the scene's objects whose ``softshadow.kind`` is not
  NONE), the make-primitive operators, the active object's or light's settings, blend groups
  (a UIList of ``Scene.softshadow.groups``), geometry, model and the bake button.
- Render properties: the scene settings (model, samples, output folder, anti-aliasing, engine)
  and the bake button.

- Menus: Add (Shift+A) > Shadow Primitive (Sphere / Capsule / Triangle), and the Object menu's
  Soft Shadows submenu (converters, proxies, clear).

Drawing only reads properties: no export, no evaluation, no data changes in ``draw()``. The bake
button calls ``softshadow.bake`` (operators/bake/operator.py). Labels drawn here go through
``iface_`` (property names and tooltips are translated by Blender itself). The object's kind is
offered only among the kinds valid for its type (``kinds.kinds_for``); animatable settings show
keyframe decorators.
"""

import bpy
from bpy.app.translations import pgettext_iface as iface_

from . import compat, kinds
from .export import is_generated

CATEGORY = "Soft Shadows"
KIND_ICONS = kinds.ICONS  # kind -> icon of the primitives list (the table of kinds)
CONVERTERS = (
    ("softshadow.empties_to_spheres", "EMPTY_DATA"),
    ("softshadow.curves_to_segments", "CURVE_DATA"),
    ("softshadow.curves_to_triangles", "MESH_CONE"),
    ("softshadow.metaballs_to_primitives", "META_DATA"),
)


def is_listed_primitive(obj):
    """True for the objects the primitives list shows: kind != NONE, not generated."""
    return obj.softshadow.kind != "NONE" and not is_generated(obj)


def primitive_filter_flags(objects, flag, name_filter="", invert=False):
    """UIList filter flags: ``flag`` for each listed primitive whose name matches the search
    field ``name_filter`` (``fnmatch`` pattern, case-insensitive, ``*`` around it as Blender's
    own lists do; ``invert`` inverts the match), 0 for the others."""
    import fnmatch

    pattern = f"*{name_filter.lower()}*" if name_filter else ""

    def shown(o):
        if not is_listed_primitive(o):
            return False
        if not pattern:
            return True
        return fnmatch.fnmatchcase(o.name.lower(), pattern) != invert
    return [flag if shown(o) else 0 for o in objects]


# --------------------------------------------------------------------------- lists


class SOFTSHADOW_UL_primitives(bpy.types.UIList):
    """The scene's shadow primitives (objects whose primitive kind is not None)."""

    bl_idname = "SOFTSHADOW_UL_primitives"

    def draw_item(self, _context, layout, _data, item, _icon, _active_data, _active_prop,
                  _index=0, _flt_flag=0):
        ss = item.softshadow
        row = layout.row(align=True)
        row.prop(ss, "enabled", text="")
        row.label(text=item.name, icon=KIND_ICONS.get(ss.kind, "BLANK1"))
        if ss.group or ss.kind == "METABALL":
            row.label(text=ss.group or item.name, icon="MOD_SMOOTH")
        if ss.shadow_of is not None:
            row.label(text="", icon="GHOST_ENABLED")

    def filter_items(self, _context, data, propname):
        objects = getattr(data, propname)
        flags = primitive_filter_flags(objects, self.bitflag_filter_item, self.filter_name,
                                       self.use_filter_invert)
        return flags, []


class SOFTSHADOW_UL_groups(bpy.types.UIList):
    """Blend-group settings of the scene."""

    bl_idname = "SOFTSHADOW_UL_groups"

    def draw_item(self, _context, layout, _data, item, _icon, _active_data, _active_prop,
                  _index=0, _flt_flag=0):
        row = layout.row(align=True)
        row.prop(item, "name", text="", emboss=False, icon="MOD_SMOOTH")
        row.prop(item, "blend", text="")


# --------------------------------------------------------------------------- group operators


def used_groups(scene):
    """Names of the blend groups the scene's primitives use, sorted."""
    names = set()
    for o in scene.objects:
        if is_listed_primitive(o):
            if o.softshadow.kind == "METABALL":
                names.add(o.name)
            elif o.softshadow.group.strip():
                names.add(o.softshadow.group.strip())
    return sorted(names)


def sync_groups(scene):
    """Add a settings entry (blend 'sum') for every used group that has none. Returns the
    names added."""
    have = {g.name for g in scene.softshadow.groups}
    added = [n for n in used_groups(scene) if n not in have]
    for n in added:
        scene.softshadow.groups.add().name = n
    return added


class SOFTSHADOW_OT_groups_sync(bpy.types.Operator):
    """Add blend settings for every blend group that the primitives use"""

    bl_idname = "softshadow.groups_sync"
    bl_label = "Add Used Groups"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is not None:
            return True
        return compat.poll_refused(cls, iface_("Needs a scene"))

    def execute(self, context):
        added = sync_groups(context.scene)
        self.report({"INFO"}, f"Added {len(added)} group(s)" + (
            f": {', '.join(added)}" if added else ""))
        return {"FINISHED"}


class SOFTSHADOW_OT_group_remove(bpy.types.Operator):
    """Remove the active blend group's settings (its primitives then blend by 'sum')"""

    bl_idname = "softshadow.group_remove"
    bl_label = "Remove Group Settings"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        sc = context.scene.softshadow if context.scene else None
        if sc is not None and 0 <= sc.groups_index < len(sc.groups):
            return True
        return compat.poll_refused(cls, iface_("No blend group is active in the list"))

    def execute(self, context):
        sc = context.scene.softshadow
        sc.groups.remove(sc.groups_index)
        sc.groups_index = min(sc.groups_index, len(sc.groups) - 1)
        return {"FINISHED"}


# --------------------------------------------------------------------------- drawing


def draw_scene_settings(layout, scene):
    sc = scene.softshadow
    col = layout.column()
    col.use_property_split = True
    col.use_property_decorate = False
    col.prop(sc, "model")
    sub = col.column()
    sub.active = sc.model == "reference"
    sub.prop(sc, "samples")
    col.prop(sc, "combine")
    col.prop(sc, "engine")
    col.prop(sc, "use_scene_samples")
    sub = col.column()
    sub.active = not sc.use_scene_samples
    sub.prop(sc, "render_samples")
    col.prop(sc, "aa")
    col.prop(sc, "use_scene_frames")
    sub = col.column(align=True)
    sub.active = not sc.use_scene_frames
    sub.prop(sc, "frame_start")
    sub.prop(sc, "frame_end")
    col.prop(sc, "world_shadows")
    sub = col.column()
    sub.active = sc.world_shadows
    sub.prop(sc, "world_strength")
    col.prop(sc, "output_dir")
    col.prop(sc, "passes_only")
    col.prop(sc, "link_compositor")


def draw_actions(layout):
    row = layout.row(align=True)
    row.scale_y = 1.3
    row.operator("softshadow.bake", text=iface_("Bake Soft Shadows"), icon="RENDER_STILL")
    row = layout.row(align=True)
    row.operator("softshadow.link_compositor", icon="NODE_COMPOSITING")
    row.operator("softshadow.unlink_compositor", icon="X")


def draw_kind_choice(layout, obj):
    """The kinds valid for ``obj``'s type, as one row of buttons (only those are offered); a
    kind set otherwise (by a script) is named with a warning."""
    ss = obj.softshadow
    row = layout.row(align=True)
    for value in kinds.kinds_for(obj.type):
        row.prop_enum(ss, "kind", value)
    why = kinds.mismatch(ss.kind, obj.type)
    if why:
        layout.label(text=iface_("'{}' {}").format(obj.name, why), icon="ERROR")


def draw_object_settings(layout, obj):
    ss = obj.softshadow
    draw_kind_choice(layout, obj)
    col = layout.column()
    col.use_property_split = True
    col.use_property_decorate = True  # keyframe decorators on the animatable settings
    if ss.kind == "NONE":
        return
    col.prop(ss, "enabled")
    col.prop(ss, "radius_scale")
    col.prop(ss, "falloff_scale")
    if obj.type == "MESH" and ss.kind == "TRIANGLES":
        col.prop(ss, "mesh_radius")
    if ss.kind == "METABALL":
        col.label(text=iface_("Blend Group: {}").format(obj.name), icon="MOD_SMOOTH")
    else:
        col.prop(ss, "group")
    col.prop(ss, "shadow_of")
    col.prop(ss, "show_in_bake")


def draw_light_settings(layout, light):
    ls = light.softshadow
    col = layout.column()
    col.use_property_split = True
    col.use_property_decorate = True
    col.prop(ls, "enabled")
    sub = col.column()
    sub.active = ls.enabled
    sub.prop(ls, "strength")


class SOFTSHADOW_PT_view3d(bpy.types.Panel):
    """Soft Shadows in the 3D viewport's sidebar"""

    bl_idname = "SOFTSHADOW_PT_view3d"
    bl_label = "Soft Shadows"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = CATEGORY

    def draw(self, context):
        layout = self.layout
        scene = context.scene
        layout.label(text=iface_("Primitives"))
        layout.template_list("SOFTSHADOW_UL_primitives", "", scene, "objects",
                             scene.softshadow, "primitives_index", rows=4)
        col = layout.column(align=True)
        for idname, icon in CONVERTERS:
            col.operator(idname, icon=icon)
        row = layout.row(align=True)
        row.operator_menu_enum("softshadow.add_primitive", "kind", text=iface_("Add"),
                               icon="ADD")
        row.operator("softshadow.make_proxies", text=iface_("Proxies"), icon="GHOST_ENABLED")
        row.operator("softshadow.remove_proxies", text="", icon="GHOST_DISABLED")
        row.operator("softshadow.clear", text=iface_("Clear"), icon="X")
        draw_actions(layout)


class _SidebarChild:
    """What the sidebar's sub-panels share: the Soft Shadows tab, under its main panel."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = CATEGORY
    bl_parent_id = "SOFTSHADOW_PT_view3d"


class SOFTSHADOW_PT_view3d_active(_SidebarChild, bpy.types.Panel):
    """The active object's primitive settings, or the active light's"""

    bl_label = "Active Object"

    @classmethod
    def poll(cls, context):
        return context.active_object is not None

    def draw(self, context):
        obj = context.active_object
        self.layout.label(text=obj.name, icon="OBJECT_DATA")
        if obj.type == "LIGHT":
            draw_light_settings(self.layout, obj.data)
        else:
            draw_object_settings(self.layout, obj)


class SOFTSHADOW_PT_view3d_groups(_SidebarChild, bpy.types.Panel):
    """Blend-group settings (how each group's densities combine)"""

    bl_label = "Blend Groups"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        sc = context.scene.softshadow
        row = self.layout.row()
        row.template_list("SOFTSHADOW_UL_groups", "", sc, "groups", sc, "groups_index", rows=3)
        col = row.column(align=True)
        col.operator("softshadow.groups_sync", text="", icon="ADD")
        col.operator("softshadow.group_remove", text="", icon="REMOVE")


class SOFTSHADOW_PT_view3d_geometry(_SidebarChild, bpy.types.Panel):
    """Generated geometry for Cycles comparison renders"""

    bl_label = "Geometry"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.prop(context.scene.softshadow, "auto_geometry")
        row = layout.row(align=True)
        row.operator("softshadow.generate_geometry", icon="MESH_DATA")
        row.operator("softshadow.remove_geometry", icon="TRASH")


class SOFTSHADOW_PT_view3d_settings(_SidebarChild, bpy.types.Panel):
    """Model, samples, engine and output of the bake"""

    bl_label = "Settings"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_scene_settings(self.layout, context.scene)


class SOFTSHADOW_PT_render(bpy.types.Panel):
    """Soft Shadows in the Render properties"""

    bl_idname = "SOFTSHADOW_PT_render"
    bl_label = "Soft Shadows"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"

    def draw(self, context):
        draw_scene_settings(self.layout, context.scene)
        draw_actions(self.layout)


class SOFTSHADOW_PT_light(bpy.types.Panel):
    """Soft Shadows in a light's Object Data properties"""

    bl_idname = "SOFTSHADOW_PT_light"
    bl_label = "Soft Shadows"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return context.light is not None

    def draw(self, context):
        draw_light_settings(self.layout, context.light)


# --------------------------------------------------------------------------- menus


class SOFTSHADOW_MT_add(bpy.types.Menu):
    """Add a shadow primitive at the 3D cursor"""

    bl_idname = "SOFTSHADOW_MT_add"
    bl_label = "Shadow Primitive"

    def draw(self, _context):
        for addable, icon in zip(kinds.ADDABLE, ("MESH_UVSPHERE", "MESH_CAPSULE", "MESH_CONE"),
                                 strict=True):
            self.layout.operator("softshadow.add_primitive", text=iface_(addable.label),
                                 icon=icon).kind = addable.value


class SOFTSHADOW_MT_object(bpy.types.Menu):
    """Soft Shadows operators on the selected objects"""

    bl_idname = "SOFTSHADOW_MT_object"
    bl_label = "Soft Shadows"

    def draw(self, _context):
        layout = self.layout
        for idname, icon in CONVERTERS:
            layout.operator(idname, icon=icon)
        layout.separator()
        layout.operator("softshadow.make_proxies", icon="GHOST_ENABLED")
        layout.operator("softshadow.remove_proxies", icon="GHOST_DISABLED")
        layout.operator("softshadow.clear", icon="X")


def draw_add_menu(self, _context):
    """Appended to Add (Shift+A): the Shadow Primitive submenu."""
    self.layout.menu(SOFTSHADOW_MT_add.bl_idname, icon="MESH_UVSPHERE")


def draw_object_menu(self, _context):
    """Appended to the Object menu: the Soft Shadows submenu."""
    self.layout.menu(SOFTSHADOW_MT_object.bl_idname, icon="LIGHT_SUN")


#: (menu type name, draw function appended to it): Add (Shift+A), the Object menu and the
#: object right-click menu
MENU_ENTRIES = (("VIEW3D_MT_add", draw_add_menu), ("VIEW3D_MT_object", draw_object_menu),
                ("VIEW3D_MT_object_context_menu", draw_object_menu))


classes = (
    SOFTSHADOW_MT_add,
    SOFTSHADOW_MT_object,
    SOFTSHADOW_UL_primitives,
    SOFTSHADOW_UL_groups,
    SOFTSHADOW_OT_groups_sync,
    SOFTSHADOW_OT_group_remove,
    SOFTSHADOW_PT_view3d,
    SOFTSHADOW_PT_view3d_active,
    SOFTSHADOW_PT_view3d_groups,
    SOFTSHADOW_PT_view3d_geometry,
    SOFTSHADOW_PT_view3d_settings,
    SOFTSHADOW_PT_render,
    SOFTSHADOW_PT_light,
)


def register():
    for menu, draw in MENU_ENTRIES:
        getattr(bpy.types, menu).append(draw)


def unregister():
    for menu, draw in MENU_ENTRIES:
        getattr(bpy.types, menu).remove(draw)
