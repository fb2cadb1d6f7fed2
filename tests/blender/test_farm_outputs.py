"""Several bake processes writing into one output folder at once (issue 14 item 1).

Real ``./softshadow bake`` processes of sample_blends/crowd.blend (48x36, 2 light samples,
1 render sample) on this test's Blender version:

- three at once over frames 1-2, 3-4 and 5-6 leave one bake.json listing all six done; a
  ``--resume`` run over 1-6 then skips every frame and rewrites no file (same inode and mtime);
  ``check-manifest`` then says complete (exit 0), and exit 1 naming a missing frame or a file
  cut short;
- three at once over overlapping ranges (1-4, 3-6, 2-5) render each frame exactly once and
  leave bake.json listing all six;
- a bake killed (SIGKILL) in the middle of frame 2 leaves the frame's claim behind; the next
  bake takes it over (the dead pid on this host) and finishes the range.

And, in this process, the claim rules themselves (``operators/bake/claims.py``): a claim of a
dead process on this host, or of another host without a heartbeat for the stale timeout, is
taken over; a live one is not; another host's work is swept only once its presence is stale.
"""

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import bpy
import pytest

REPO = Path(__file__).resolve().parents[2]
CROWD = REPO / "sample_blends" / "crowd.blend"
VERSION = "{}.{}".format(*bpy.app.version[:2])
RENDERED = re.compile(r"frame (\d+): render$", re.M)
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="POSIX signals and /proc (Linux)")


def _argv(out, frames, *extra):
    return [str(REPO / "softshadow"), "bake", str(CROWD), "-o", str(out), "--frames", frames,
            "--resolution", "48x36", "--samples", "2", "--render-samples", "1",
            "--blender", VERSION, *extra]


def _start(argv):
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"),
                            start_new_session=True)


def _run_all(argvs, timeout=900):
    """Start every command at once; [(exit code, stdout, stderr)], every process stopped."""
    procs = [_start(a) for a in argvs]
    try:
        outputs = [p.communicate(timeout=timeout) for p in procs]
        return [(p.returncode, *o) for p, o in zip(procs, outputs, strict=True)]
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def _done(out):
    manifest = json.loads((out / "bake.json").read_text())
    return sorted(e["frame"] for e in manifest["frames"] if e["status"] == "done")


def _stamps(out):
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.iterdir()
            if not p.name.startswith(".") and p.name != "bake.json"}


def test_three_concurrent_bakes_leave_one_bake_json_and_resume_rewrites_nothing(addon,
                                                                               tmp_path):
    out = tmp_path / "out"
    results = _run_all([_argv(out, r) for r in ("1-2", "3-4", "5-6")])
    for code, _, stderr in results:
        assert code == 0, stderr[-3000:]
    assert _done(out) == [1, 2, 3, 4, 5, 6]
    rendered = sorted(int(f) for _, stdout, _ in results for f in RENDERED.findall(stdout))
    assert rendered == [1, 2, 3, 4, 5, 6]
    assert not [p for p in os.listdir(out) if p.startswith(".softshadow-tmp")]
    before = _stamps(out)
    assert len(before) >= 6 * 5  # composite exr + png, position, combined, per-light files

    ((code, stdout, stderr),) = _run_all([_argv(out, "1-6", "--resume")])
    assert code == 0, stderr[-3000:]
    assert RENDERED.findall(stdout) == []
    assert len(re.findall(r"frame \d+: done before, skipped", stdout)) == 6
    assert _stamps(out) == before  # no output rewritten
    assert _done(out) == [1, 2, 3, 4, 5, 6]

    # check-manifest, the farm job's last task: complete; a frame missing; a file cut short
    cli = addon.operators.cli
    assert cli.main(["check-manifest", str(out)]) == 0
    summary = json.loads((out / "bake_summary.json").read_text())
    assert summary["complete"] and summary["done"] == [1, 2, 3, 4, 5, 6]
    assert cli.main(["check-manifest", str(out), "--frames", "1-3,5-7"]) == 1
    assert json.loads((out / "bake_summary.json").read_text())["missing"] == [7]
    png = out / "composite_0006.png"
    png.write_bytes(png.read_bytes()[:-20])
    assert cli.main(["check-manifest", str(out)]) == 1
    summary = json.loads((out / "bake_summary.json").read_text())
    assert summary["incomplete"] == {"6": ["composite_0006.png"]}
    assert cli.main(["check-manifest", str(tmp_path / "nothing")]) == 2


def test_overlapping_concurrent_ranges_render_each_frame_once(tmp_path):
    out = tmp_path / "out"
    results = _run_all([_argv(out, r) for r in ("1-4", "3-6", "2-5")])
    for code, _, stderr in results:
        assert code == 0, stderr[-3000:]
    rendered = sorted(int(f) for _, stdout, _ in results for f in RENDERED.findall(stdout))
    assert rendered == [1, 2, 3, 4, 5, 6]  # no frame twice
    assert _done(out) == [1, 2, 3, 4, 5, 6]


def test_a_killed_bakes_claim_is_taken_over(tmp_path):
    out = tmp_path / "out"
    proc = _start(_argv(out, "1-3"))
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if "frame 2: evaluate" in line:
                break
        else:
            raise AssertionError("".join(lines[-20:]))
        os.killpg(proc.pid, signal.SIGKILL)  # the launcher and its bpy child, mid frame 2
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    time.sleep(0.5)
    claims = out / ".softshadow-farm" / "claims"
    assert (claims / "frame_2.claim").exists()  # left behind by the dead bake
    assert _done(out) == [1]
    ((code, stdout, stderr),) = _run_all([_argv(out, "1-3", "--resume")])
    assert code == 0, stderr[-3000:]
    assert sorted(int(f) for f in RENDERED.findall(stdout)) == [2, 3]
    assert _done(out) == [1, 2, 3]
    assert not (claims / "frame_2.claim").exists()


# ------------------------------------------------------------------- the claim rules, here

@pytest.fixture
def claims_mod(addon):
    from softshadow.operators.bake import claims
    return claims


def _fake_claim(path, host, pid, age_s=0.0):
    path.write_text(json.dumps({"host": host, "pid": pid, "token": "t"}))
    if age_s:
        t = time.time() - age_s
        os.utime(path, (t, t))


def test_claims_of_dead_or_silent_owners_are_taken_over_live_ones_are_not(claims_mod,
                                                                         tmp_path,
                                                                         monkeypatch):
    monkeypatch.setenv(claims_mod.STALE_ENV, "30")
    folder = claims_mod.Folder(tmp_path)
    here = claims_mod.host_name()
    dead = subprocess.Popen(["true"])
    dead.wait()
    live = subprocess.Popen(["sleep", "60"])
    try:
        cases = [  # (owner host, pid, age s, taken over?)
            (here, dead.pid, 0, True),             # killed on this host
            (here, live.pid, 0, False),            # running here
            ("other-host", live.pid, 0, False),    # another machine, heartbeat fresh
            ("other-host", dead.pid, 10, False),   # another machine: its pids mean nothing here
            ("other-host", 12345, 120, True),      # another machine, silent for 120 s > 30 s
        ]
        for i, (host, pid, age, taken) in enumerate(cases):
            path = folder.root / "claims" / f"frame_{i}.claim"
            _fake_claim(path, host, pid, age)
            assert folder.try_claim(path) is taken, (host, pid, age)
            if taken:
                assert json.loads(path.read_text())["owner"] == folder.owner
                folder.release(path)
                assert not path.exists()
        path = folder.root / "claims" / "frame_9.claim"
        assert folder.try_claim(path)
        other = claims_mod.Folder(tmp_path)
        other.owner, other.host = "other-host-1", "other-host"
        assert not other.try_claim(path)  # ours, fresh: another host waits
    finally:
        live.kill()
        live.wait()


def test_stale_work_of_another_host_is_swept_only_when_its_presence_is_stale(addon, tmp_path,
                                                                           monkeypatch):
    from softshadow.operators.bake import claims, workdir

    monkeypatch.setenv(claims.STALE_ENV, "30")
    claims.Folder(tmp_path)
    bakes = tmp_path / claims.FARM_DIR / "bakes"
    for owner, age in (("nodeA-77", 0), ("nodeB-77", 120)):
        (tmp_path / f".softshadow-tmp-{owner}").mkdir()
        _fake_claim(bakes / f"{owner}.json", owner.split("-")[0], 77, age)
    removed = workdir.remove_stale_work(tmp_path)
    assert ".softshadow-tmp-nodeB-77" in removed and "nodeB-77.json" in removed
    assert (tmp_path / ".softshadow-tmp-nodeA-77").is_dir()  # alive elsewhere: kept
    assert (bakes / "nodeA-77.json").exists()
