"""The bench's two sphere target lines and the all-culled frame for one engine checkout, with
the stage breakdown: ``python docs/scripts/sphere_stages.py ROOT`` (run from outside any
checkout, e.g. ``cd /tmp``). The same measurement as ``bench --only targets``' first lines
(``bench._profiled``: best of 3 profiled runs, ratio to one numpy pass in the same process),
without the rest of the targets, so that each commit of a series can be timed in a minute.
"""

import sys

sys.path.insert(0, sys.argv[1] if len(sys.argv) > 1 else ".")

from softshadow_addon.bench import (  # noqa: E402
    _profiled,
    _stage_line,
    culled_scene,
    floor_points,
    numpy_pass,
    parse_scene,
    visible_scene,
)

pts = floor_points()
unit = numpy_pass(pts)
base = parse_scene(visible_scene("sphere", 100))
for model in ("physical", "paper"):
    res, (wall, cpu) = _profiled(3, base, pts, model)
    print(f"{model}: {wall:.3f} s wall, {cpu:.3f} s cpu = {wall / unit:.1f} passes (cpu "
          f"{cpu / unit:.1f}); one pass {unit * 1e3:.1f} ms; evaluations "
          f"{res.stats['evaluations']:,}")
    print(_stage_line(res, unit))
res, (wall, cpu) = _profiled(3, parse_scene(culled_scene()), pts, "physical")
print(f"1000 culled: {wall / unit:.1f} passes")
