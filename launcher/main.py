"""softshadow: the project's one command (Python 3 standard library only).

    ./softshadow setup [--force] [--only NAME ...]   make / check the virtual environments
    ./softshadow test [--blender X.Y] [--engine-only] [--no-engine] [--part-timeout S] [pytest args]
    ./softshadow build [--blender X.Y] [-o DIR]      dist/softshadow-<version>.zip, validated
    ./softshadow bake FILE.blend -o DIR [...]        batch bake (operators/cli.py parses the rest)
    ./softshadow export-scene FILE.blend -o scene.json [--frame F]
    ./softshadow compare ... | demo ...              also handed to operators/cli.py
    ./softshadow bench [...]                         python -m softshadow_addon bench
    ./softshadow lint [ruff args]                    ruff check

Virtual environments (all Python 3.11: the bpy wheels are cp311 only):

    .venv                 bpy 5.0.1,  numpy 1.26.4, requirements-dev.txt
    .venvs/blender-4.5    bpy 4.5.15, numpy 1.26.4, requirements-dev.txt
    .venvs/blender-4.2    bpy 4.2.23, numpy 1.26.4, requirements-dev.txt
    .venvs/numpy2         numpy 2.4.6, requirements-dev.txt (no bpy)

Each holds a stamp file (``.softshadow-stamp``) with a hash of what it was built from (its
pinned packages above and requirements-dev.txt). A matching stamp means nothing to do and no
network. A venv without a stamp whose installed versions already match is adopted (stamp
written, nothing installed). Otherwise the pinned set is pip-installed into it (the venv is
made first if missing). Setup is implied: every subcommand first makes sure the venvs it needs
are ready.

``--blender X.Y`` (4.2, 4.5 or 5.0) picks the Blender version; 5.0 (``.venv``) by default.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

from . import REPO, LauncherError, exit_code
from .blender import CLI_COMMANDS, cmd_in_blender
from .build import cmd_build
from .testrun import cmd_test
from .venvs import cmd_setup, ensure, venv_dir, venv_python


def cmd_bench(args: list[str]) -> int:
    """``./softshadow bench ARGS``: ``python -m softshadow_addon bench ARGS`` in .venv."""
    ensure(["blender-5.0"])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    cmd = [str(venv_python("blender-5.0")), "-m", "softshadow_addon", "bench", *args]
    return exit_code(subprocess.run(cmd, env=env).returncode)


def cmd_lint(args: list[str]) -> int:
    """``./softshadow lint [ruff args]``: ruff check (the whole repository without args)."""
    ensure(["blender-5.0"])
    ruff = venv_dir("blender-5.0") / "bin" / "ruff"
    if not args:  # the whole repository (pyproject.toml says what to skip)
        return subprocess.run([str(ruff), "check", str(REPO)], cwd=REPO).returncode
    return subprocess.run([str(ruff), "check", *args]).returncode  # paths from the caller's cwd


COMMANDS = {
    "setup": cmd_setup,
    "test": cmd_test,
    "build": cmd_build,
    "bench": cmd_bench,
    "lint": cmd_lint,
}


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the running child is stopped and nothing more starts."""


def _on_sigterm(signum, frame):
    raise Terminated()


def main(argv: list[str]) -> int:
    """Run one command line (without the program name); returns the exit code."""
    signal.signal(signal.SIGTERM, _on_sigterm)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(__doc__.strip())
        return 0 if argv else 2
    command, args = argv[0], argv[1:]
    try:
        if command in COMMANDS:
            return COMMANDS[command](args)
        if command in CLI_COMMANDS:
            return cmd_in_blender(command, args)
        raise LauncherError(f"unknown command {command!r}; one of "
                            f"{', '.join(list(COMMANDS) + list(CLI_COMMANDS))}")
    except LauncherError as exc:
        print(f"softshadow: error: {exc}", file=sys.stderr, flush=True)
        return 2
    except Terminated:
        return 143
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
