"""The launcher behind ``./softshadow``: plain modules, Python 3 standard library only.

It runs before any virtual environment exists, so nothing here imports a third-party package
(tests/engine/test_layout.py checks it). It is a developer tool: the extension zip leaves it out
(``blender_manifest.toml``). One job per module, lower ones first:

============  ===================================================================================
module        job
============  ===================================================================================
system        Debian packages: apt-get installs, the libraries bpy links against (``ldd``), EGL
children      child processes: own group, signals forwarded, dead with the launcher, temp folders
venvs         the one table of virtual environments, Python 3.11, stamps, ``setup``
testrun       ``test``: one pytest run per environment, process groups, timeouts, the summary
build         ``build``: the extension zip, made and validated with Blender's extension CLI
blender       ``bake``, ``export-scene``, ``check-manifest``, ``compare``, ``demo``: ``boot.py``
              in a bpy venv
flamenco      ``flamenco``: Flamenco's Manager and Worker built from the vendored source, cached
boot          the program that runs *inside* a bpy venv (bpy and the add-on: not stdlib only)
main          the usage text, the command table, ``bench``, ``lint``, signals, exit codes
============  ===================================================================================

Exit codes: 0 done; 1 ``test`` found a failure or ran no test; 2 the user must fix something or
a step the launcher ran (pip, the extension build) failed: one line on stderr says what and how;
130 Ctrl-C or SIGTERM (forwarded to the running child, which is waited for; one line says so).
The commands run in a child (``bake`` ... ``demo``, ``bench``, ``lint``) pass on the child's
code (killed by signal N: 128 + N).
"""

from __future__ import annotations

from pathlib import Path

#: The repository root (the folder that holds ``./softshadow``).
REPO = Path(__file__).resolve().parent.parent


class LauncherError(Exception):
    """A problem the user must fix; the message says what and how (exit code 2)."""


def say(msg: str) -> None:
    """One progress line on stdout, prefixed ``softshadow:``."""
    print(f"softshadow: {msg}", flush=True)


def exit_code(returncode: int) -> int:
    """A child's return code as a shell exit status (killed by signal N -> 128 + N)."""
    return 128 - returncode if returncode < 0 else returncode
