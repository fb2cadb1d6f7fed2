"""The in-Blender boot: run by a bpy venv's python as ``python -P boot.py REPO COMMAND ARGS``.

Loads the add-on from the checkout ``REPO`` as package ``softshadow`` (through a symlink in a
temporary folder), with Blender's user folders in that temporary folder too, registers it, then
hands ``COMMAND ARGS`` to ``softshadow.operators.cli.main`` and exits with its code.

Unlike the rest of ``launcher/``, this file imports bpy and the add-on: it is a program, never
imported by the launcher. ``-P`` keeps launcher/ off ``sys.path`` (its module names must not
shadow anything bpy imports). It ends with ``os._exit``: bpy's own teardown at exit can segfault
(4.2) or hang (4.5). Exit codes: cli.main's, 130 Ctrl-C, 1 for a traceback.
"""

import os
import shutil
import sys
import tempfile
import traceback

USER_FOLDERS = (("BLENDER_USER_CONFIG", "config"), ("BLENDER_USER_SCRIPTS", "scripts"),
                ("BLENDER_USER_EXTENSIONS", "extensions"), ("BLENDER_USER_DATAFILES", "datafiles"))


def run(repo: str, argv: list[str], tmp: str) -> int:
    """Register the checkout's add-on with user folders under ``tmp``; run the CLI on argv."""
    for var, sub in USER_FOLDERS:
        os.makedirs(os.path.join(tmp, sub))
        os.environ[var] = os.path.join(tmp, sub)
    pkg = os.path.join(tmp, "pkg")
    os.makedirs(pkg)
    os.symlink(repo, os.path.join(pkg, "softshadow"), target_is_directory=True)
    sys.path.insert(0, pkg)
    import bpy  # noqa: F401  (after the user folders above)
    import softshadow

    softshadow.register()
    from softshadow.operators import cli

    code = cli.main(argv)
    return 0 if code is None else int(code)


def main() -> None:
    repo, argv = sys.argv[1], sys.argv[2:]
    tmp = tempfile.mkdtemp(prefix="softshadow-run-")
    code = 1
    try:
        code = run(repo, argv, tmp)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except KeyboardInterrupt:
        code = 130
    except BaseException:
        traceback.print_exc()
        code = 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # skip bpy's teardown: it can segfault (4.2) or hang (4.5) at exit


if __name__ == "__main__":
    main()
