"""softshadow engine: soft shadows by function evaluation, numpy only (never imports bpy).

Public API::

    scene = load_scene("scene.json")          # or parse_scene(dict); SceneError on bad input
    f = evaluate(scene, points)               # (L, N) float64 in [0, 1]; 0 = lit, 1 = umbra
    f = evaluate(scene, points, normals=n)    # with receiver normals: the irradiance fraction

See docs/architecture.md (modules), docs/scene_format.md (the scene file) and
docs/performance.md (planning and the benchmark). The models live in ``models`` and are
imported on first use.
"""

from .evaluate import DEFAULT_MODEL, Evaluation, evaluate, evaluate_detailed
from .scene import SceneError, load_scene, parse_scene, scene_to_dict
from .types import Group, Light, Primitive, Scene

__all__ = [
    "DEFAULT_MODEL",
    "Evaluation",
    "Group",
    "Light",
    "Primitive",
    "Scene",
    "SceneError",
    "evaluate",
    "evaluate_detailed",
    "load_scene",
    "parse_scene",
    "scene_to_dict",
]
