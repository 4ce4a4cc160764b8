"""glint.farm: tiles rendered on Dask workers assemble into exactly glint.render's image,
through a local cluster, a real multi-process cluster (a scheduler and two workers started
as separate processes), a worker killed by SIGKILL mid-render and a driver killed and
started again. Every wait is bounded."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

import pathlib

import numpy as np
import pytest

import glint

distributed = pytest.importorskip(
    "distributed", reason="glint.farm runs on Dask distributed: pip install distributed (python/test.sh does)"
)
from glint import farm  # noqa: E402

# 480x360 in the file; 48 wide keeps its aspect ratio: 48x36.
SETTINGS = dict(width=48, spp=4, seed=3)
# Heavier, for the tests that stop something mid-job: many tiles of a few tens of ms each.
SLOW = dict(width=64, spp=192, seed=5)
SLOW_TILE = 8
TIMEOUT = 120
REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    """scenes/envmap-mesh.toml and the files it references (a PLY mesh, a PFM environment
    map) in a directory of their own, as on a machine that only has the scene."""
    d = tmp_path_factory.mktemp("scene")
    shutil.copy(REPO / "scenes" / "envmap-mesh.toml", d / "envmap-mesh.toml")
    shutil.copytree(REPO / "scenes" / "assets", d / "assets")
    return d / "envmap-mesh.toml"


def reference(scene_file, **settings):
    return glint.render(glint.load(scene_file), progress=False, **settings)


def test_tiles_of_glint_render_assemble_into_the_whole_image(scene_file):
    scene = glint.load(scene_file)
    for settings in (SETTINGS, dict(SETTINGS, spp=64, noise_threshold=0.05, min_spp=8)):
        whole = glint.render(scene, progress=False, **settings)
        assert whole.shape == (36, 48, 3)
        assembled = np.full_like(whole, np.nan)
        for (x0, y0, x1, y1) in farm.tiles(48, 36, 20):
            t = glint.render(scene, progress=False, window=(x0, y0, x1, y1), **settings)
            assert t.shape == (y1 - y0, x1 - x0, 3)
            assembled[y0:y1, x0:x1] = t
        assert np.array_equal(assembled, whole), "float for float"
    with pytest.raises(ValueError, match="inside the 48x36 image"):
        glint.render(scene, progress=False, window=(40, 0, 49, 5), **SETTINGS)
    with pytest.raises(ValueError, match="non-empty"):
        glint.render(scene, progress=False, window=(5, 5, 5, 9), **SETTINGS)


def test_tiles_cover_the_image_once():
    ts = farm.tiles(130, 70, 64)
    assert ts[0] == (0, 0, 64, 64) and ts[-1] == (128, 64, 130, 70) and len(ts) == 6
    cover = np.zeros((70, 130), dtype=int)
    for x0, y0, x1, y1 in ts:
        cover[y0:y1, x0:x1] += 1
    assert (cover == 1).all()


def test_the_pack_is_deterministic_and_holds_the_referenced_files(scene_file, tmp_path):
    a, ha, rel = farm.pack_scene(scene_file)
    b, hb, _ = farm.pack_scene(scene_file)
    assert (a, ha, rel) == (b, hb, "envmap-mesh.toml")
    os.environ["GLINT_FARM_CACHE"] = str(tmp_path / "cache")
    try:
        root = farm._unpack(a, ha)
    finally:
        del os.environ["GLINT_FARM_CACHE"]
    assert sorted(os.listdir(os.path.join(root, "assets"))) == sorted(os.listdir(scene_file.parent / "assets"))
    unpacked = glint.render(glint.load(os.path.join(root, rel)), progress=False, **SETTINGS)
    assert np.array_equal(unpacked, reference(scene_file, **SETTINGS))


def test_time_limit_is_refused(scene_file):
    with pytest.raises(ValueError, match="time_limit"):
        farm.render(scene_file, time_limit=1.0, workers=1)


@pytest.mark.timeout(TIMEOUT)
def test_cli_with_two_local_workers_equals_glint_render(scene_file, tmp_path):
    out = tmp_path / "out.pfm"
    cmd = [sys.executable, "-m", "glint.farm", "render", str(scene_file), "-o", str(out), "--workers", "2",
           "--tile", "16", "--width", "48", "--spp", "4", "--seed", "3"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)
    assert p.returncode == 0, p.stderr
    assert "9 tiles rendered, 0 resumed" in p.stderr
    assert np.array_equal(glint.read_image(out), reference(scene_file, **SETTINGS)), "bit for bit"
    assert not (tmp_path / "out.pfm.farm").exists(), "the job directory goes once the image is written"


class Cluster:
    """`dask scheduler` and `dask worker` processes, as an operator starts them."""

    def __init__(self, tmp, n):
        self.tmp = tmp
        self.file = tmp / "scheduler.json"
        self.procs = []
        self.workers = []
        self.procs.append(self._start(["scheduler", "--scheduler-file", str(self.file), "--port", "0",
                                       "--no-dashboard"], {}))
        deadline = time.monotonic() + 60
        while not self.file.exists():
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        time.sleep(0.2)
        self.address = json.loads(self.file.read_text())["address"]
        for i in range(n):
            env = {"GLINT_FARM_CACHE": str(tmp / f"cache-w{i}")}
            w = self._start(["worker", "--scheduler-file", str(self.file), "--nthreads", "1", "--no-nanny",
                             "--name", f"w{i}", "--no-dashboard"], env)
            self.workers.append(w)
            self.procs.append(w)
        with distributed.Client(self.address, timeout=60) as c:
            c.wait_for_workers(n, timeout=60)

    def _start(self, args, env):
        return subprocess.Popen([sys.executable, "-m", "dask"] + args, env=dict(os.environ, **env),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=self.tmp)

    def close(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("cluster"), 2)
    yield c
    c.close()


@pytest.mark.timeout(TIMEOUT)
def test_a_scheduler_and_two_worker_processes_give_the_same_image(scene_file, cluster, tmp_path):
    result = farm.render_job(scene_file, tmp_path / "out.exr", address=cluster.address, tile=8, progress=False,
                             **SETTINGS)
    assert np.array_equal(result.image, reference(scene_file, **SETTINGS)), "bit for bit"
    assert np.array_equal(glint.read_image(tmp_path / "out.exr"), result.image)
    assert result.rendered == 30 and result.resumed == 0
    assert set(result.workers) <= {"w0", "w1"} and sum(w["tiles"] for w in result.workers.values()) == 30
    for name, w in result.workers.items():
        assert w["loads"] == 1, f"{name} loaded the scene once for all its {w['tiles']} tiles"
        cache = cluster.tmp / f"cache-{name}"
        assert len([d for d in os.listdir(cache) if not d.startswith(".")]) == 1, "one unpacked scene"


@pytest.mark.timeout(TIMEOUT)
def test_a_tile_that_fails_everywhere_stops_the_render_naming_it(scene_file, cluster):
    with pytest.raises(farm.FarmError, match=r"tile \d+ \(x .*worker w[01]: .*unknown integrator 'nope'"):
        farm.render(scene_file, address=cluster.address, tile=16, retries=1, progress=False,
                    integrator="nope", **SETTINGS)


def wait_for_tiles(job_dir, n, done):
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline and not done():
        if job_dir.exists() and len(list(job_dir.glob("tile-*.npy"))) >= n:
            return
        time.sleep(0.01)
    raise AssertionError(f"fewer than {n} tiles arrived before the job ended")


@pytest.mark.timeout(TIMEOUT)
def test_a_worker_killed_mid_render_loses_only_its_tiles(scene_file, tmp_path):
    c = Cluster(tmp_path, 2)
    try:
        out = tmp_path / "out.exr"
        box = {}

        def run():
            try:
                box["result"] = farm.render_job(scene_file, out, address=c.address, tile=SLOW_TILE,
                                                progress=False, **SLOW)
            except BaseException as e:  # reported below
                box["error"] = e

        t = threading.Thread(target=run)
        t.start()
        wait_for_tiles(tmp_path / "out.exr.farm", 4, lambda: not t.is_alive())
        victim = c.workers[1]
        running = t.is_alive()
        os.kill(victim.pid, signal.SIGKILL)
        assert running, "the worker was killed mid-render"
        t.join(TIMEOUT)
        assert not t.is_alive(), "the render did not finish"
        assert "error" not in box, box.get("error")
        assert victim.wait(10) == -signal.SIGKILL
        result = box["result"]
        assert np.array_equal(result.image, reference(scene_file, **SLOW)), "bit for bit"
        assert result.workers["w0"]["tiles"] > 0
    finally:
        c.close()


@pytest.mark.timeout(TIMEOUT)
def test_a_driver_killed_and_started_again_renders_only_the_missing_tiles(scene_file, cluster, tmp_path):
    out = tmp_path / "out.pfm"
    job = tmp_path / "out.pfm.farm"
    cmd = [sys.executable, "-m", "glint.farm", "render", str(scene_file), "-o", str(out), "--address",
           cluster.address, "--tile", str(SLOW_TILE)] + [a for k, v in SLOW.items() for a in (f"--{k}", str(v))]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for_tiles(job, 4, lambda: first.poll() is not None)
        first.send_signal(signal.SIGKILL)
        first.wait(10)
    finally:
        if first.poll() is None:
            first.kill()
    kept = len(list(job.glob("tile-*.npy")))
    total = len(farm.tiles(64, 48, SLOW_TILE))
    assert 4 <= kept < total, "stopped mid-job"
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)
    assert second.returncode == 0, second.stderr
    m = re.search(r"(\d+) tiles rendered, (\d+) resumed", second.stderr)
    assert m, second.stderr
    assert (int(m.group(1)), int(m.group(2))) == (total - kept, kept), "no finished tile rendered twice"
    assert np.array_equal(glint.read_image(out), reference(scene_file, **SLOW)), "bit for bit"
