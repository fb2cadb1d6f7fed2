"""System libraries: what bpy links against and what EEVEE needs headless, and apt-get.

Linux only (elsewhere nothing is probed and nothing is missing). As root with apt-get, missing
Debian packages are installed; otherwise a warning names the ``apt-get install`` line to run.
"""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
from pathlib import Path

from . import say

# What EEVEE needs to render headless: (Debian package, how to tell it is there).
GL_PACKAGES = (
    ("libegl1", ("ldconfig", "libEGL.so.1")),
    ("libegl-mesa0", ("ldconfig", "libEGL_mesa.so.0")),
    ("libgl1-mesa-dri", ("glob", "/usr/lib/*/dri/*_dri.so")),
)

# Shared libraries the bpy wheels link against that a bare Debian/Ubuntu may lack: soname ->
# package (the wheels bring the rest in bpy/lib). Found with `ldd bpy/__init__.so` on 4.2.23,
# 4.5.15 and 5.0.1.
BPY_SYSTEM_LIBRARIES = {
    "libX11.so.6": "libx11-6",
    "libXext.so.6": "libxext6",
    "libXrender.so.1": "libxrender1",
    "libXxf86vm.so.1": "libxxf86vm1",
    "libXfixes.so.3": "libxfixes3",
    "libXi.so.6": "libxi6",
    "libxkbcommon.so.0": "libxkbcommon0",
    "libSM.so.6": "libsm6",
    "libICE.so.6": "libice6",
    "libxcb.so.1": "libxcb1",
    "libXau.so.6": "libxau6",
    "libXdmcp.so.6": "libxdmcp6",
    "libGL.so.1": "libgl1",
    "libGLX.so.0": "libglx0",
    "libGLdispatch.so.0": "libglvnd0",
    "libgomp.so.1": "libgomp1",
    "libz.so.1": "zlib1g",
    "libuuid.so.1": "libuuid1",
    "libbsd.so.0": "libbsd0",
    "libmd.so.0": "libmd0",
}


def apt_install(packages: list[str], why: str) -> bool:
    """apt-get install ``packages`` when running as root with apt-get; True if it worked."""
    if not (hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get")):
        return False
    say(f"{why} needs {' '.join(packages)}: installing with apt-get")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    if subprocess.run(["apt-get", "update"], env=env).returncode != 0:
        return False
    return subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", *packages],
                          env=env).returncode == 0


def missing_gl_packages() -> list[str]:
    """Debian packages EEVEE needs headless that this machine lacks ([] off Linux)."""
    if not sys.platform.startswith("linux"):
        return []
    try:
        cache = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    except OSError:
        cache = ""
    missing = []
    for package, (how, what) in GL_PACKAGES:
        found = (what in cache) if how == "ldconfig" else bool(glob.glob(what))
        if not found:
            missing.append(package)
    return missing


def missing_bpy_libraries(site_packages: Path) -> tuple[list[str], list[str]]:
    """(Debian packages, unknown sonames) that the bpy module in ``site_packages`` links
    against but this machine lacks."""
    if not sys.platform.startswith("linux") or not shutil.which("ldd"):
        return [], []
    modules = sorted(Path(site_packages).glob("bpy/__init__*.so"))
    if not modules:
        return [], []
    out = subprocess.run(["ldd", str(modules[0])], capture_output=True, text=True).stdout
    packages, unknown = [], []
    for line in out.splitlines():
        if "not found" in line:
            soname = line.split("=>", 1)[0].strip()
            package = BPY_SYSTEM_LIBRARIES.get(soname)
            (packages if package else unknown).append(package or soname)
    return sorted(set(packages)), sorted(set(unknown))


def ensure_system_libraries(bpy_sites) -> None:
    """Install what the bpy modules in ``bpy_sites`` (site-packages folders) link against and
    Mesa's EGL/DRI (EEVEE headless) when missing and root; else say what to install."""
    def missing():
        packages, unknown = set(missing_gl_packages()), set()
        for site in bpy_sites:
            more, odd = missing_bpy_libraries(site)
            packages.update(more)
            unknown.update(odd)
        return sorted(packages), sorted(unknown)

    packages, unknown = missing()
    if packages and apt_install(packages, "Blender (bpy) and EEVEE headless"):
        packages, unknown = missing()
    if packages:
        names = " ".join(packages)
        say(f"warning: missing system libraries for bpy / EEVEE headless: install them with "
            f"`sudo apt-get install {names}`; until then Blender tests or EEVEE renders fail")
    if unknown:
        say(f"warning: bpy links against libraries not found on this machine: "
            f"{', '.join(unknown)}")
