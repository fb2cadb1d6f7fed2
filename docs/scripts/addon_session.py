"""Load this checkout's add-on into the bpy module for the scripts beside this file.

``load_addon(prefix)`` points Blender's user folders at a new temporary folder (before bpy is
imported, so nothing of the machine's own configuration is read or written), links the
checkout there as the package ``softshadow``, registers it and returns (the package, the
temporary folder). The scripts put their work files under that folder. ``build_sample(name)``
makes one of sample_blends' scenes in the current file (sample_blends/make_samples.py).
"""

from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
USER_FOLDERS = ("BLENDER_USER_CONFIG", "BLENDER_USER_SCRIPTS", "BLENDER_USER_EXTENSIONS")


def load_addon(prefix: str):
    """(softshadow package, registered; the temporary user folder, a Path)."""
    user = Path(tempfile.mkdtemp(prefix=prefix))
    for var in USER_FOLDERS:
        os.environ[var] = str(user / var)
    import bpy  # noqa: F401  (after the environment above)

    (user / "pkg").mkdir()
    (user / "pkg" / "softshadow").symlink_to(REPO, target_is_directory=True)
    sys.path.insert(0, str(user / "pkg"))
    import softshadow

    softshadow.register()
    return softshadow, user


def build_sample(name: str) -> None:
    """Build sample_blends' scene ``name`` in the current file (after ``load_addon``)."""
    spec = importlib.util.spec_from_file_location("make_samples",
                                                  REPO / "sample_blends" / "make_samples.py")
    samples = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(samples)
    samples.build(name)
