"""The commands that run inside Blender: ``bake``, ``export-scene``, ``compare``, ``demo``.

Each runs ``boot.py`` with the python of the chosen Blender version's venv (``--blender X.Y``
anywhere on the line, 5.0 by default); boot.py registers the add-on from the checkout and hands
the rest of the line to operators/cli.py, which parses it (one parser for ``./softshadow`` and
``blender -c softshadow``).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from . import REPO, LauncherError, exit_code
from .venvs import DEFAULT_BLENDER, blender_venv, ensure, venv_python

# Subcommands handed to operators/cli.py inside Blender.
CLI_COMMANDS = ("bake", "export-scene", "compare", "demo")
#: The program run inside the bpy venv.
BOOT = Path(__file__).resolve().with_name("boot.py")


def _take_blender_option(args: list[str]) -> tuple[str, list[str]]:
    """Remove ``--blender X.Y`` / ``--blender=X.Y`` from args (anywhere); default 5.0."""
    version, rest, i = DEFAULT_BLENDER, [], 0
    while i < len(args):
        arg = args[i]
        if arg == "--blender":
            if i + 1 >= len(args):
                raise LauncherError("--blender needs a version (4.2, 4.5 or 5.0)")
            version = args[i + 1]
            i += 2
            continue
        if arg.startswith("--blender="):
            version = arg.split("=", 1)[1]
        else:
            rest.append(arg)
        i += 1
    return version, rest


def cmd_in_blender(command: str, args: list[str]) -> int:
    """``./softshadow COMMAND [--blender X.Y] ARGS``: the child's exit code."""
    version, rest = _take_blender_option(args)
    venv = blender_venv(version)
    ensure([venv])
    cmd = [str(venv_python(venv)), "-P", str(BOOT), str(REPO), command, *rest]
    return exit_code(subprocess.run(cmd).returncode)
