"""The Flamenco job type on a real farm (issue 14 items 2 and 3).

A Manager and Workers built from ../shared/vendor/flamenco (``launcher/flamenco.py``: cached
while the source is unchanged) run on 127.0.0.1: the Manager on a free port with its SQLite
database in a temporary folder and flamenco/softshadow_bake.js in the ``scripts/`` folder
beside its executable; each Worker in its own folder (its own ``$FLAMENCO_HOME``, so its own
credentials). The Manager's variable ``{softshadow}`` is a two-line wrapper running this
checkout's ``./softshadow`` with ``--blender`` of this test's Blender version.

- the job for sample_blends/crowd.blend (frames 1-6, chunks of two, 48x36) completes on two
  Workers; bake.json lists six done frames, every file complete, check-manifest's summary too;
- a Worker killed (its process group: the Worker, the launcher, the bake) in the middle of a
  chunk, after a frame of it finished: the Manager requeues its task (the test signs the dead
  Worker off with its own credentials, which is what the Manager's worker-timeout check does
  after ``worker_timeout``; that check first runs five minutes after the Manager starts, a
  constant of Flamenco's), the other Worker bakes it with --resume, and the job completes
  without a finished frame being rendered again (its files keep their inode and mtime);
- bad settings (chunk size 0, an empty frame range, no .blend) are refused at submission with
  Flamenco's own error (HTTP 400 naming the setting), and no job is made.

Skipped, saying why, only when Go or the Flamenco source is missing. Every process started is
stopped by its id (its process group) in a finally block.
"""

import base64
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import bpy
import pytest

REPO = Path(__file__).resolve().parents[2]
CROWD = REPO / "sample_blends" / "crowd.blend"
JOB_TYPE = REPO / "flamenco" / "softshadow_bake.js"
VERSION = "{}.{}".format(*bpy.app.version[:2])
TINY = "--resolution 48x36 --samples 2 --render-samples 1"
JOB_TIMEOUT_S = 900
#: the Workers of the first test (SOFTSHADOW_FARM_WORKERS=1 measures one, docs/farm.md)
WORKERS = int(os.environ.get("SOFTSHADOW_FARM_WORKERS", "2"))

sys.path.insert(0, str(REPO))
from launcher import LauncherError, flamenco  # noqa: E402  (standard library only)

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="process groups and /proc (Linux)")


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _stop(proc, grace=10.0):
    """Stop a process started in its own session, by its id: SIGTERM to its group, then
    SIGKILL."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=grace)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


class Farm:
    """A Manager on 127.0.0.1 and its Workers, all in ``root``."""

    def __init__(self, root: Path, manager_exe: Path, worker_exe: Path):
        self.root, self.worker_exe = root, worker_exe
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.procs = []          # every process started, for the finally
        self.workers = {}        # name -> (Popen, folder)
        mdir = root / "manager"
        (mdir / "scripts").mkdir(parents=True)
        exe = mdir / "flamenco-manager"  # scripts/ is looked for beside the executable
        try:
            os.link(manager_exe, exe)
        except OSError:
            shutil.copy2(manager_exe, exe)
        shutil.copy(JOB_TYPE, mdir / "scripts" / JOB_TYPE.name)
        wrapper = root / "softshadow-wrapper"
        wrapper.write_text(f'#!/bin/sh\nexec {REPO / "softshadow"} "$@" --blender {VERSION}\n')
        wrapper.chmod(0o755)
        (mdir / "flamenco-manager.yaml").write_text(json.dumps({
            "_meta": {"version": 3}, "manager_name": "softshadow-test",
            "database": "flamenco-manager.sqlite", "listen": f"127.0.0.1:{self.port}",
            "autodiscoverable": False, "local_manager_storage_path": "./storage",
            "shared_storage_path": str(root / "shared"), "shaman": {"enabled": False},
            "task_timeout": "10m0s", "worker_timeout": "1m0s", "blocklist_threshold": 3,
            "task_fail_after_softfail_count": 1,
            "variables": {"softshadow": {"values": [{"platform": "all",
                                                     "value": str(wrapper)}]}}}))
        self.manager_argv, self.manager_dir = [str(exe)], mdir

    def start(self):
        self.manager = self._start(self.manager_argv, self.manager_dir)
        self._wait(lambda: self.api("GET", "/api/v3/version")[0] == 200, 60, "the Manager")

    def _start(self, argv, cwd, env=None):
        log = open(cwd / "log.txt", "w")  # noqa: SIM115  (closed with the process)
        proc = subprocess.Popen(argv, cwd=cwd, stdout=log, stderr=subprocess.STDOUT,
                                env=env, start_new_session=True)
        log.close()
        self.procs.append(proc)
        return proc

    def _wait(self, ready, seconds, what):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                if ready():
                    return
            except (OSError, ValueError):
                pass
            time.sleep(0.5)
        raise AssertionError(f"{what} not ready after {seconds} s")

    def api(self, method, path, body=None, auth=None):
        """(HTTP status, decoded JSON or text) of one REST call."""
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method)
        req.add_header("Content-Type", "application/json")
        if auth:
            req.add_header("Authorization",
                           "Basic " + base64.b64encode(f"{auth[0]}:{auth[1]}".encode()).decode())
        try:
            with urllib.request.urlopen(req, timeout=30) as resp:
                status, text = resp.status, resp.read().decode()
        except urllib.error.HTTPError as exc:
            status, text = exc.code, exc.read().decode()
        try:
            return status, json.loads(text) if text else None
        except ValueError:
            return status, text

    def start_worker(self, name):
        folder = self.root / name
        folder.mkdir()
        (folder / "flamenco-worker.yaml").write_text(json.dumps({
            "manager_url": self.url + "/", "worker_name": name,
            "task_types": ["blender", "misc"]}))
        env = dict(os.environ, FLAMENCO_HOME=str(folder), PYTHONUNBUFFERED="1")
        proc = self._start([str(self.worker_exe)], folder, env)
        self.workers[name] = (proc, folder)
        return proc

    def wait_awake(self, names):
        def ready():
            status, body = self.api("GET", "/api/v3/worker-mgt/workers")
            awake = {w["name"] for w in body["workers"] if w["status"] == "awake"}
            return status == 200 and set(names) <= awake
        self._wait(ready, 120, f"Workers {names}")

    def credentials(self, name):
        text = (self.workers[name][1] / "flamenco-worker-credentials.yaml").read_text()
        fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
        return fields["worker_id"].strip(), fields["worker_secret"].strip()

    def submit(self, name, initial_status=None, **settings):
        body = {"name": name, "type": "softshadow-bake", "priority": 50,
                "submitter_platform": "linux", "settings": settings}
        if initial_status:
            body["initial_status"] = initial_status
        return self.api("POST", "/api/v3/jobs", body)

    def wait_job(self, job_id, seconds=JOB_TIMEOUT_S):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            status, job = self.api("GET", f"/api/v3/jobs/{job_id}")
            assert status == 200, job
            if job["status"] in ("completed", "failed", "canceled"):
                return job["status"]
            time.sleep(1.0)
        raise AssertionError(f"job {job_id} still {job['status']} after {seconds} s:\n"
                             + self.logs())

    def tasks(self, job_id):
        return self.api("GET", f"/api/v3/jobs/{job_id}/tasks")[1]["tasks"]

    def logs(self):
        text = []
        for path in sorted(self.root.glob("*/log.txt")):
            text.append(f"--- {path.parent.name}\n" + path.read_text()[-3000:])
        for path in sorted(self.root.glob("manager/storage/**/*.txt")):
            text.append(f"--- {path.name}\n" + path.read_text()[-3000:])
        return "\n".join(text)

    def close(self):
        for proc in reversed(self.procs):
            _stop(proc)


@pytest.fixture(scope="module")
def farm_exes():
    why = flamenco.missing()
    if why:
        pytest.skip(f"Flamenco farm tests need Go and the Flamenco source: {why}")
    try:
        return flamenco.binaries()
    except LauncherError as exc:
        pytest.fail(str(exc))


@pytest.fixture(scope="module")
def farm(farm_exes, tmp_path_factory):
    root = tmp_path_factory.mktemp("farm")
    farm = None
    try:
        farm = Farm(root, *farm_exes)
        farm.start()
        yield farm
    finally:
        if farm is not None:
            farm.close()


def _settings(out, **more):
    return {"blendfile": str(CROWD), "output": str(out), "frames": "1-6", "chunk_size": 2,
            "extra_args": TINY, **more}


def _check_folder(out, frames=range(1, 7)):
    from softshadow.operators import bake, files
    from softshadow.operators.bake import records

    manifest = bake.read_manifest(out)
    done = {e["frame"]: e for e in manifest["frames"] if e["status"] == "done"}
    assert sorted(done) == list(frames)
    for entry in done.values():
        for name in records.frame_files(entry):
            files.check_complete(out / name)
    summary = json.loads((out / "bake_summary.json").read_text())
    assert summary["complete"] and summary["done"] == list(frames)


def test_bad_settings_are_refused_at_submission(farm, tmp_path):
    before = farm.api("GET", "/api/v3/jobs")[1]
    cases = [  # (settings changed, the setting the error names)
        ({"chunk_size": 0}, "chunk_size"),
        ({"frames": ""}, "frames"),
        ({"frames": "6-1"}, "frames"),
        ({"blendfile": ""}, "blendfile"),
        ({"blendfile": str(tmp_path / "notes.txt")}, "blendfile"),
        ({"model": "nonsense"}, "model"),
    ]
    for change, key in cases:
        status, body = farm.submit("bad", **_settings(tmp_path / "out", **change))
        assert status == 400, (change, body)
        assert f'softshadow-bake: setting "{key}"' in body["message"], body
    assert farm.api("GET", "/api/v3/jobs")[1] == before  # no job was made


def _commands(farm, job_id):
    out = {}
    for task in farm.tasks(job_id):
        full = farm.api("GET", f"/api/v3/tasks/{task['id']}")[1]
        out[task["name"]] = [c["parameters"]["args"] for c in full["commands"]]
    return out


def test_the_compiled_tasks_run_the_bake_and_the_check(farm, tmp_path):
    """What each task runs (paused jobs: compiled, never run). Resume off: the first chunk
    bakes without --resume (the folder afresh), the others with it (they wait for the first)."""
    out = tmp_path / "out"
    tiny = TINY.split()
    for resume in (True, False):
        status, job = farm.submit("paused", initial_status="paused",
                                  **_settings(out, frames="1-4, 7", chunk_size=3,
                                              resume=resume, model="physical", aa=2))
        assert status == 200, job
        commands = _commands(farm, job["id"])
        assert list(commands) == ["bake-1-3", "bake-4,7", "check-manifest"]
        bake = ["bake", str(CROWD), "-o", str(out)]
        flags = ["--model", "physical", "--aa", "2", *tiny]
        again = ["--resume"]
        first = again if resume else []
        assert commands["bake-1-3"] == [bake + ["--frames=1-3", *first, *flags]]
        assert commands["bake-4,7"] == [bake + ["--frames=4", *again, *flags],
                                           bake + ["--frames=7", *again, *flags]]
        assert commands["check-manifest"] == [["check-manifest", str(out),
                                                  "--frames=1-4,7"]]
        assert farm.api("DELETE", f"/api/v3/jobs/{job['id']}")[0] == 204


def test_the_job_completes_on_two_workers(addon, farm, tmp_path):
    out = tmp_path / "out"
    t0 = time.monotonic()
    status, job = farm.submit("crowd", **_settings(out))
    assert status == 200, job
    names = [f"worker{i}" for i in range(1, WORKERS + 1)]
    for name in names:
        farm.start_worker(name)
    assert farm.wait_job(job["id"]) == "completed", farm.logs()
    wall = time.monotonic() - t0
    print(f"\nfarm job: {WORKERS} worker(s), crowd.blend 1-6 in chunks of 2 at 48x36: "
          f"{wall:.1f} s from submission to completed")
    tasks = farm.tasks(job["id"])
    assert [t["name"] for t in tasks] == ["bake-1,2", "bake-3,4", "bake-5,6", "check-manifest"]
    assert all(t["status"] == "completed" for t in tasks)
    if WORKERS > 1:  # both Workers baked
        assert len({t["worker"]["name"] for t in tasks[:3]}) == 2, tasks
    _check_folder(out)


def _ancestors(pid):
    chain = []
    while pid > 1:
        chain.append(pid)
        try:
            pid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            break
    return chain


def test_a_worker_killed_mid_chunk_is_requeued_and_no_frame_is_baked_twice(addon, farm,
                                                                          tmp_path):
    for name in ("worker1", "worker2"):
        if name not in farm.workers:
            farm.start_worker(name)
    farm.wait_awake(["worker1", "worker2"])
    out = tmp_path / "out"
    status, job = farm.submit("crowd-kill", **_settings(out))
    assert status == 200, job
    claims_dir, records_dir = out / ".softshadow-farm" / "claims", out / ".softshadow-farm" / \
        "records"

    def victim():
        """(worker name, frame) of a Worker mid-chunk: rendering the second frame of its
        chunk, the first one finished."""
        for frame in (2, 4, 6):
            claim = claims_dir / f"frame_{frame}.claim"
            if (records_dir / f"frame_{frame - 1}.json").exists() and claim.exists():
                try:
                    pid = json.loads(claim.read_text())["pid"]
                except (OSError, ValueError, KeyError):
                    continue
                chain = _ancestors(pid)
                for name, (proc, _) in farm.workers.items():
                    if proc.pid in chain:
                        return name, frame
        return None

    deadline, found = time.monotonic() + JOB_TIMEOUT_S, None
    while found is None and time.monotonic() < deadline:
        found = victim()
        time.sleep(0.1)
    assert found, "no Worker was seen in the middle of a chunk:\n" + farm.logs()
    name, frame = found
    from softshadow.operators.bake import records

    # the frames finished so far (while the victim runs, nobody removes the records)
    finished = [p.name for p in records_dir.glob("frame_*.json")]
    files_before = {}
    for record in finished:
        entry = json.loads((records_dir / record).read_text())["entry"]
        for file in records.frame_files(entry):
            st = (out / file).stat()
            files_before[file] = (st.st_ino, st.st_mtime_ns)
    assert f"frame_{frame - 1}.json" in finished
    proc, _ = farm.workers[name]
    os.killpg(proc.pid, signal.SIGKILL)  # the Worker and the bake it runs
    proc.wait()
    # what the Manager does once worker_timeout has passed: requeue the dead Worker's task
    status, body = farm.api("POST", "/api/v3/worker/sign-off", auth=farm.credentials(name))
    assert status == 204, body

    assert farm.wait_job(job["id"]) == "completed", farm.logs()
    _check_folder(out)
    for file, stamp in files_before.items():  # a finished frame was never baked again
        st = (out / file).stat()
        assert (st.st_ino, st.st_mtime_ns) == stamp, file
    tasks = {t["name"]: t for t in farm.tasks(job["id"])}
    chunk = f"bake-{frame - 1},{frame}"
    assert tasks[chunk]["status"] == "completed"
    assert tasks[chunk]["worker"]["name"] != name  # the other Worker took it over
