"""``./softshadow build``: dist/softshadow-<version>.zip, made and validated with the extension
CLI (``blender_ext.py``) that ships in a bpy wheel, tags checked against that version's list.

The source folder is validated first, then the zip is built under a temporary name, validated,
and only then renamed to ``softshadow-<version>.zip`` (the version from blender_manifest.toml).
What goes into the zip is the manifest's ``[build] paths_exclude_pattern``.
"""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path

from . import REPO, LauncherError, say
from .venvs import DEFAULT_BLENDER, blender_venv, ensure, run_checked, site_packages, venv_python


def manifest_version() -> str:
    """The top-level ``version`` of blender_manifest.toml (read without tomllib: any Python 3)."""
    text = (REPO / "blender_manifest.toml").read_text()
    m = re.search(r'^version\s*=\s*"([^"]+)"', text, re.M)
    if not m:
        raise LauncherError("blender_manifest.toml: no top-level `version = \"...\"`")
    return m.group(1)


def extension_cli(venv: str) -> tuple[Path, Path]:
    """(blender_ext.py, tags.py) from the bpy wheel in ``venv``."""
    site = site_packages(venv)
    found = sorted(site.glob("bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise LauncherError(f"no extension CLI (bpy/*/scripts/addons_core/bl_pkg/cli/"
                            f"blender_ext.py) under {site}")
    cli = found[-1]
    scripts = cli.parents[3]
    tags = scripts / "modules" / "_bpy_internal" / "extensions" / "tags.py"
    if not tags.is_file():
        raise LauncherError(f"no tags list at {tags}")
    return cli, tags


def build_zip(version: str, out_dir: Path) -> Path:
    """Validate the source, build the zip, validate the zip. Returns the zip's path."""
    venv = blender_venv(version)
    ensure([venv])
    python = str(venv_python(venv))
    cli, tags = extension_cli(venv)
    valid_tags = f"--valid-tags={tags}"
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"softshadow-{manifest_version()}.zip"
    partial = out_dir / f".{target.name}.{os.getpid()}.zip"
    run_checked([python, str(cli), "validate", valid_tags, str(REPO)],
                "validating the extension source")
    try:
        run_checked([python, str(cli), "build", "--source-dir", str(REPO),
                     "--output-filepath", str(partial), valid_tags], "building the extension")
        run_checked([python, str(cli), "validate", valid_tags, str(partial)],
                    "validating the built zip")
        os.replace(partial, target)
    finally:
        if partial.exists():
            partial.unlink()
    return target


def cmd_build(args: list[str]) -> int:
    """``./softshadow build [--blender X.Y] [-o DIR]``."""
    parser = argparse.ArgumentParser(prog="softshadow build", allow_abbrev=False,
                                     description="Build and validate dist/softshadow-<v>.zip.")
    parser.add_argument("--blender", default=DEFAULT_BLENDER, metavar="X.Y",
                        help="whose extension CLI builds it (default %(default)s)")
    parser.add_argument("-o", "--output-dir", default=str(REPO / "dist"), metavar="DIR")
    opts = parser.parse_args(args)
    target = build_zip(opts.blender, Path(opts.output_dir).resolve())
    say(f"built and validated {target}")
    return 0
