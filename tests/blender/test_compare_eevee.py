"""Issue 12 item 4 on real bpy: EEVEE's own soft shadows as a compare contender. A tiny
comparison (48x36, an 8-spp truth) with ``eevee=(1, 2)`` gives one measured EEVEE row per TAA
count, marked with its device (CPU-emulated where EEVEE renders through Mesa), in compare.json,
report.md, the side-by-side sheet, a heatmap each and the plot; the engine is back to Cycles
for the contenders after it. Without ``eevee`` there is no EEVEE row (the default)."""

import importlib.util
import json
from pathlib import Path

import bpy
import pytest
from softshadow.operators import report

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)


@pytest.fixture
def compare(addon):
    return addon.operators.compare


def test_eevee_rows_are_measured_and_marked_with_their_device(compare, scene, tmp_path,
                                                              happened):
    from softshadow.operators.compare import eevee

    sb.one_light_scene(48, 36)
    blend = tmp_path / "one.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    out = tmp_path / "cmp"
    lines = []
    compare.compare_scene(blend, out, spp=(2,), models=("physical",), reference_spp=8,
                          aa=(1,), render_samples=1, eevee=(1, 2), log=lines.append)
    saved = json.loads((out / "compare.json").read_text())
    rows = {r["setting"]: r for r in saved["rows"]}
    device = eevee.eevee_device()
    mark = f" ({device})" if device == eevee.CPU_EMULATED else ""
    assert list(rows) == ["spp=2", f"taa=1{mark}", f"taa=2{mark}", "physical aa=1"]
    for taa in (1, 2):
        r = rows[f"taa={taa}{mark}"]
        assert r["method"] == "eevee" and r["taa"] == taa and r["device"] == device
        assert r["engine"].startswith("BLENDER_EEVEE")
        assert r["seconds"] > 0.0 and r["shader_warmup_seconds"] > 0.0
        assert 0.0 <= r["shadow_rmse"] <= r["max_error"] <= 1.0
        assert r["pixels"] == saved["receiver_pixels"] and r["penumbra_pixels"] > 0
        assert r["shadow_rmse"] > 0.0  # EEVEE's penumbrae differ from Cycles': measured
        assert report.read_png(out / r["heatmap"]).shape[1] >= 48
    assert any(ln.startswith("eevee: shader compilation") for ln in lines)
    text = (out / "report.md").read_text()
    assert f"| eevee | taa=2{mark} |" in text
    if device == eevee.CPU_EMULATED:
        assert "CPU-emulated" in text
    # the sheet grows by the two EEVEE tiles (truth, Cycles, 2 EEVEE, the bake: 5 tiles)
    assert report.read_png(out / "side_by_side.png").shape[1] >= 4 * 48
    assert rows["physical aa=1"]["shadow_rmse"] < 0.2  # the bake after EEVEE: Cycles again
    happened(f"48x36, TAA 1 and 2 ({device}): penumbra RMSE "
             f"{rows[f'taa=1{mark}']['penumbra_rmse']:.3f}, "
             f"{rows[f'taa=2{mark}']['penumbra_rmse']:.3f}")


def test_eevee_is_off_by_default_and_bad_counts_are_refused(compare):
    from softshadow.operators.compare import eevee

    assert eevee.DEFAULT_EEVEE == ()
    with pytest.raises(compare.CompareError, match="--eevee"):
        eevee.check_taa((16, 0))
    assert eevee.check_taa(("16", 64)) == (16, 64)
    assert report.eevee_label([{"device": "CPU-emulated"}]) == \
        "EEVEE (TAA, CPU-emulated)"
