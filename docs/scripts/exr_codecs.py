"""Write and read a bake's EXR outputs with each OpenEXR codec (docs/performance.md, "Scratch
passes uncompressed").

Run with a bpy environment from the repository root, on a bake's output folder:
    ./softshadow bake sample_blends/spheres.blend -o /tmp/bk1080 --render-samples 1 \
        --resolution 1920x1080
    .venv/bin/python docs/scripts/exr_codecs.py /tmp/bk1080 [--rounds 2]

Loads every ``*.exr`` of the folder, then per round and codec writes them all in one compositor
run (``render.write_exrs``, its File Output node set to that codec) into a temporary folder and
reads them back (``render.read_exr``): prints the seconds of each, the files' size, and checks
that every file reads back bit for bit.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from addon_session import load_addon  # the folder of this script

CODECS = ("ZIP", "ZIPS", "PIZ", "RLE", "NONE")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    _pkg, user = load_addon("softshadow-exr-codecs-")
    import bpy
    from softshadow.operators import compat, render

    scene = bpy.context.scene
    arrays = {p.stem: render.read_exr(p) for p in sorted(Path(args.folder).glob("*.exr"))}
    print(f"{len(arrays)} files: " + ", ".join(f"{k} {v.shape[1]}x{v.shape[0]}"
                                              for k, v in arrays.items()))
    plain = compat.set_image_format
    for _round in range(args.rounds):
        for codec in CODECS:
            def with_codec(fmt, file_format, depth, mode, _codec=None, codec=codec):
                plain(fmt, file_format, depth, mode, codec)
            compat.set_image_format = with_codec
            try:
                out = Path(tempfile.mkdtemp(dir=user))
                t0 = time.perf_counter()
                written = render.write_exrs(scene, out, arrays)
                t_write = time.perf_counter() - t0
                t0 = time.perf_counter()
                back = {k: render.read_exr(p) for k, p in written.items()}
                t_read = time.perf_counter() - t0
            finally:
                compat.set_image_format = plain
            same = all(np.array_equal(back[k], arrays[k]) for k in arrays)
            mib = sum(os.path.getsize(p) for p in written.values()) / 2 ** 20
            print(f"{codec:5s} write {t_write:.3f} s  read {t_read:.3f} s  {mib:.1f} MiB  "
                  f"{'bit for bit' if same else 'DIFFERENT'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
