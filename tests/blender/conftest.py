"""Blender test harness: real bpy, isolated user folders, the add-on loaded from this checkout.

Run with a bpy virtual environment, e.g. ``.venvs/blender-4.2/bin/python -m pytest tests/blender``
(``./softshadow test`` does this for each supported version).

Fixtures:
- ``addon``: the add-on package (imported as ``softshadow`` from a symlink to the repo root) and
  registered once per session; ``addon.operators.<module>`` gives each module.
- ``scene``: a fresh empty file (``read_homefile(use_empty=True)``) with a camera-less scene;
  returns ``bpy.context.scene``.
- ``tmp_path`` as usual for outputs.

The process ends with ``os._exit`` once pytest is done (reports and --junitxml written): once a
PointerProperty with a ``poll`` callback has been registered, the bpy module's own teardown at
interpreter exit segfaults on 4.2.23 even after unregistering (exit code 139 for a passing
run), and hangs for good on 4.5.15 while it is still registered; 5.0.1 exits normally. Child
processes that import bpy should end with ``os._exit`` too.
"""

import importlib.util
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
_USER = Path(tempfile.mkdtemp(prefix="softshadow-test-user-"))
for var, sub in (("BLENDER_USER_CONFIG", "config"), ("BLENDER_USER_SCRIPTS", "scripts"),
                 ("BLENDER_USER_EXTENSIONS", "extensions"),
                 ("BLENDER_USER_DATAFILES", "datafiles")):
    (_USER / sub).mkdir(parents=True, exist_ok=True)
    os.environ[var] = str(_USER / sub)

import bpy  # noqa: E402  (must come after the environment above)

_LINKS = _USER / "pkg"
_LINKS.mkdir(exist_ok=True)
if not (_LINKS / "softshadow").exists():
    (_LINKS / "softshadow").symlink_to(REPO, target_is_directory=True)
sys.path.insert(0, str(_LINKS))

BLENDER_VERSION = bpy.app.version[:2]


@pytest.fixture(scope="session")
def addon():
    import softshadow

    softshadow.register()
    yield softshadow
    softshadow.unregister()


@pytest.fixture
def happened(request, record_testsuite_property):
    """happened(text): what this case did, kept in the --junitxml output as the test suite's
    property ``happened <node id>`` (per-test properties are not written in xunit2), for
    docs/reliability.md (tests/reliability_table.py)."""
    def record(text):
        record_testsuite_property(f"happened {request.node.nodeid}", text)
    return record


@pytest.fixture
def bake(addon):
    """The bake package (operators.bake) of the registered add-on."""
    return addon.operators.bake


@pytest.fixture
def child_bake(addon):
    """The UI bake's child-process module (operators.bake.child_bake)."""
    return addon.operators.bake.child_bake


@pytest.fixture
def without_matplotlib(monkeypatch):
    """matplotlib not importable in this test (Blender does not ship it): the plots' raster
    fallback is drawn."""
    import builtins

    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.startswith("matplotlib"):
            raise ImportError("No module named 'matplotlib'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_matplotlib)


@pytest.fixture
def swallowed_ctrl_c():
    """A function that sends this process a real SIGINT and swallows its KeyboardInterrupt, as
    Blender does with one raised in Python that it calls itself (printed, then dropped). For
    the test, SIGINT has Python's own handler, as at a terminal (a suite started in the
    background inherits it ignored); the handler before is put back after."""
    import signal

    def send():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):       # Python acts on the signal at one of these
                pass
        except KeyboardInterrupt:
            pass

    outer = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield send
    finally:
        signal.signal(signal.SIGINT, outer)


@pytest.fixture
def scene(addon):
    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy.context.scene


def pytest_sessionfinish(session, exitstatus):
    session.config._softshadow_exitstatus = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """Leave without bpy's teardown (see the module docstring), removing the user folders."""
    status = getattr(config, "_softshadow_exitstatus", None)
    if status is None:  # pytest stopped before the session ran: let it exit normally
        return
    shutil.rmtree(_USER, ignore_errors=True)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


@pytest.fixture(scope="module")
def make_samples():
    """The sample generator (sample_blends/make_samples.py) imported as a module."""
    path = REPO / "sample_blends" / "make_samples.py"
    spec = importlib.util.spec_from_file_location("make_samples", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
