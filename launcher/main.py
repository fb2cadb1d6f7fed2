"""softshadow: the project's one command (Python 3 standard library only).

    ./softshadow setup [--force] [--only NAME ...]   make / check the virtual environments
    ./softshadow test [--blender X.Y] [--engine-only] [--no-engine] [--part-timeout S] [pytest args]
    ./softshadow build [--blender X.Y] [-o DIR]      dist/softshadow-<version>.zip, validated
    ./softshadow bake FILE.blend -o DIR [...]        batch bake (operators/cli.py parses the rest)
    ./softshadow export-scene FILE.blend -o scene.json [--frame F]
    ./softshadow check-manifest DIR [--frames A-B]   is a bake folder complete (docs/farm.md)
    ./softshadow compare ... | demo ...              also handed to operators/cli.py
    ./softshadow bench [...]                         python -m softshadow_addon bench
    ./softshadow lint [ruff args]                    ruff check
    ./softshadow flamenco                            build Flamenco for the farm tests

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
import sys

from . import REPO, LauncherError, children, exit_code
from .blender import CLI_COMMANDS, cmd_in_blender
from .build import cmd_build
from .flamenco import cmd_flamenco
from .testrun import cmd_test
from .venvs import cmd_setup, ensure, venv_dir, venv_python


def cmd_bench(args: list[str]) -> int:
    """``./softshadow bench ARGS``: ``python -m softshadow_addon bench ARGS`` in .venv."""
    ensure(["blender-5.0"])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    cmd = [str(venv_python("blender-5.0")), "-m", "softshadow_addon", "bench", *args]
    return exit_code(children.run(cmd, env=env))


def cmd_lint(args: list[str]) -> int:
    """``./softshadow lint [ruff args]``: ruff check (the whole repository without args)."""
    ensure(["blender-5.0"])
    ruff = venv_dir("blender-5.0") / "bin" / "ruff"
    if not args:  # the whole repository (pyproject.toml says what to skip)
        return exit_code(children.run([str(ruff), "check", str(REPO)], cwd=REPO))
    return exit_code(children.run([str(ruff), "check", *args]))  # paths from the caller's cwd


COMMANDS = {
    "setup": cmd_setup,
    "test": cmd_test,
    "build": cmd_build,
    "bench": cmd_bench,
    "lint": cmd_lint,
    "flamenco": cmd_flamenco,
}


#: The one line a Ctrl-C or SIGTERM prints (on stderr) when no child said it; exit code 130.
INTERRUPTED_LINE = "softshadow: interrupted"


def main(argv: list[str]) -> int:
    """Run one command line (without the program name); returns the exit code. SIGTERM is
    handled like Ctrl-C: a running child gets it (launcher/children.py), nothing more starts,
    one line says so, exit code 130."""
    signal.signal(signal.SIGTERM, signal.default_int_handler)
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
    except KeyboardInterrupt:
        print(INTERRUPTED_LINE, file=sys.stderr, flush=True)
        return 130


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
