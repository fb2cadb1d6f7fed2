"""The one table of primitive kinds, and every vocabulary derived from it (no bpy).

A *kind* (``Object.softshadow.kind``) says what shadow primitive an object stands for. Its
``value`` is what a .blend stores: never change one (files saved with it must load). Each kind
names the Blender object types it applies to, the scene-format primitive types it exports as
(the engine's ``"sphere"``, ``"segment"``, ``"triangle"``), its label, tooltip and icon.

Derived here and used elsewhere: :data:`ENUM_ITEMS` (the property's items, properties.py),
:data:`OBJECT_TYPES` (what a conversion applies to, primitives.py), :data:`ICONS` (the
primitives list, ui.py). :data:`ADDABLE` is the Add Shadow Primitive operator's own choice,
each naming the kind the new object gets. :func:`entry_balls` reads the points and radii of a
scene-format primitive entry, whatever its type (export.py, generated.py).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Kind:
    """One primitive kind: ``value`` as stored, what it applies to and what it exports as."""

    value: str
    label: str
    description: str
    icon: str
    object_types: tuple[str, ...] = ()   # Blender object types (obj.type)
    entry_types: tuple[str, ...] = ()    # scene-format primitive types it exports as


NONE = "NONE"

KINDS = (
    Kind(NONE, "None", "Not a shadow primitive", "BLANK1"),
    Kind("SPHERE", "Sphere", "An empty of display type Sphere: centre and radius "
         "(display size x largest world scale)", "MESH_UVSPHERE", ("EMPTY",), ("sphere",)),
    Kind("SEGMENTS", "Segments", "A curve: one capsule (cone-sphere) between each pair of "
         "consecutive points; radius = point radius x bevel depth x largest world scale",
         "MESH_CAPSULE", ("CURVE",), ("segment",)),
    Kind("TRIANGLES", "Triangles", "A curve of three-point splines, or a mesh's faces "
         "(triangulated): rounded triangles", "MESH_CONE", ("CURVE", "MESH"), ("triangle",)),
    Kind("METABALL", "Metaball", "A metaball's elements: BALL to sphere, CAPSULE to segment, "
         "blended in one group named after the object", "META_BALL", ("META",),
         ("sphere", "segment")),
)

BY_VALUE = {k.value: k for k in KINDS}
PRIMITIVE_KINDS = tuple(k.value for k in KINDS if k.value != NONE)

#: (value, label, description) for ``EnumProperty(items=...)``, in table order.
ENUM_ITEMS = tuple((k.value, k.label, k.description) for k in KINDS)
#: kind -> the Blender object types it applies to (primitive kinds only).
OBJECT_TYPES = {k.value: k.object_types for k in KINDS if k.value != NONE}
#: kind -> the icon of the primitives list.
ICONS = {k.value: k.icon for k in KINDS}
#: kind -> its label, for messages ("Segments").
LABELS = {k.value: k.label for k in KINDS}

#: Blender object types an artist can meet, for the sidebar and the guard-rail tests (the 8
#: of the 4 x 8 = 32 type/object pairs; any other type offers only None too).
OBJECT_TYPE_NAMES = {"EMPTY": "empty", "MESH": "mesh", "CURVE": "curve", "META": "metaball",
                     "LIGHT": "light", "CAMERA": "camera", "ARMATURE": "armature",
                     "FONT": "text"}


def kinds_for(object_type: str) -> tuple[str, ...]:
    """The kinds an object of Blender type ``object_type`` may have, NONE first (table order)."""
    return tuple(k.value for k in KINDS if k.value == NONE or object_type in k.object_types)


def mismatch(kind: str, object_type: str) -> str | None:
    """Why ``kind`` cannot apply to an object of type ``object_type`` (a phrase to follow the
    object's name), or None when it can."""
    if kind not in BY_VALUE:
        return f"has the unknown primitive kind {kind!r}"
    if kind == NONE or object_type in BY_VALUE[kind].object_types:
        return None
    need = " or ".join(_a(OBJECT_TYPE_NAMES.get(t, t.lower())) for t in BY_VALUE[kind].object_types)
    have = _a(OBJECT_TYPE_NAMES.get(object_type, object_type.lower()))
    return (f"primitive kind {BY_VALUE[kind].label} needs {need}, and this is {have}; "
            f"choose one of {', '.join(LABELS[k] for k in kinds_for(object_type))}")


def _a(word: str) -> str:
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


@dataclass(frozen=True)
class Addable:
    """A choice of Add Shadow Primitive: ``value`` of the operator's enum, the ``kind`` the new
    object gets."""

    value: str
    label: str
    description: str
    kind: str


ADDABLE = (
    Addable("SPHERE", "Sphere", "An empty of display type Sphere", "SPHERE"),
    Addable("SEGMENT", "Capsule", "A two-point poly curve with a bevel: one segment", "SEGMENTS"),
    Addable("TRIANGLE", "Triangle", "A three-point cyclic poly curve with a bevel: one rounded "
            "triangle", "TRIANGLES"),
)
ADD_ITEMS = tuple((a.value, a.label, a.description) for a in ADDABLE)
ADD_KIND = {a.value: a.kind for a in ADDABLE}

# Scene-format primitive type -> its (point, radius) pairs: a sphere has one, a segment two, a
# triangle three. Points are world positions (3 numbers), radii world units.
_BALLS = {
    "sphere": lambda e: [(e["center"], e["radius"])],
    "segment": lambda e: [(e["p"], e["radius_p"]), (e["q"], e["radius_q"])],
    "triangle": lambda e: list(zip(e["vertices"], e["radii"], strict=True)),
}


def entry_balls(entry: dict) -> list:
    """The (point, radius) pairs of a scene-format primitive entry, in its own order."""
    return _BALLS[entry["type"]](entry)
