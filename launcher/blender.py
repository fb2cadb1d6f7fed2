"""The commands that run inside Blender: ``bake``, ``export-scene``, ``compare``, ``demo``.

Each runs ``boot.py`` with the python of the chosen Blender version's venv (``--blender X.Y``
anywhere on the line, 5.0 by default); boot.py registers the add-on from the checkout and hands
the rest of the line to operators/cli.py, which parses it (one parser for ``./softshadow`` and
``blender -c softshadow``).

The child runs through :func:`launcher.children.run`: its own process group, SIGINT and SIGTERM
forwarded (held, blocked, until boot.py has its handlers), dead with the launcher (SIGKILL
included), and a temporary folder
``softshadow-run-PID-*`` (Blender's user folders, the add-on's link) that the launcher removes
whatever happens to the child, named to boot.py by ``$SOFTSHADOW_RUN_DIR``. A child that stops
on a forwarded signal exits 130 having said so in one line; the launcher adds nothing then.
"""

from __future__ import annotations

import os
from pathlib import Path

from . import REPO, LauncherError, children, exit_code
from .venvs import DEFAULT_BLENDER, blender_venv, ensure, venv_python

# Subcommands handed to operators/cli.py inside Blender.
CLI_COMMANDS = ("bake", "export-scene", "check-manifest", "compare", "demo")
#: The program run inside the bpy venv.
BOOT = Path(__file__).resolve().with_name("boot.py")
#: The environment variable naming boot.py's temporary folder (the launcher's to remove).
RUN_DIR_ENV = "SOFTSHADOW_RUN_DIR"
#: The exit code of a child that stopped on Ctrl-C or SIGTERM and said so itself.
INTERRUPTED = 130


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
    with children.temp_folder("run") as tmp:
        env = dict(os.environ, **{RUN_DIR_ENV: tmp})
        try:
            return exit_code(children.run(cmd, env=env, watch_pipe=True, hold_signals=True))
        except children.Interrupted as exc:
            if exc.returncode == INTERRUPTED:  # the child stopped and said so
                return INTERRUPTED
            raise  # main says it in one line
