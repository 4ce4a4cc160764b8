"""Native calls release the GIL: Python threads run while glint works."""

import threading
import time

import numpy as np

import glint

from conftest import uv_sphere


def big_scene():
    s = glint.Scene()
    v, idx = uv_sphere(rings=128, segments=256)  # ~65k triangles
    s.add_mesh(v, idx)
    s.build_accel()
    return s


def random_rays(n, seed=0):
    rng = np.random.default_rng(seed)
    o = rng.normal(size=(n, 3)) * 3
    d = -o + rng.normal(size=(n, 3)) * 0.5
    return o.astype(np.float32), d.astype(np.float32)


def progress_during(call):
    """Runs call() in a thread; counts how often this thread wakes up meanwhile."""
    started = threading.Event()
    result = {}

    def work():
        started.set()
        t0 = time.perf_counter()
        call()
        result["seconds"] = time.perf_counter() - t0

    th = threading.Thread(target=work)
    th.start()
    started.wait()
    ticks = 0
    while th.is_alive():
        ticks += 1
        time.sleep(0.001)
    th.join()
    return ticks, result["seconds"]


def test_intersect_releases_the_gil():
    s = big_scene()
    n = 200_000
    o, d = random_rays(n)
    # Grow the batch until one call takes long enough to measure (>= 0.3 s).
    while True:
        t0 = time.perf_counter()
        s.intersect(o, d)
        if time.perf_counter() - t0 >= 0.3 or n >= 8_000_000:
            break
        n *= 4
        o, d = random_rays(n)
    ticks, seconds = progress_during(lambda: s.intersect(o, d))
    # With the GIL held for the whole call this thread could not wake up at all: a
    # couple of ticks at most. Released, it wakes every millisecond or so.
    assert ticks >= max(20, int(seconds * 1000 * 0.1)), (ticks, seconds)


def test_render_releases_the_gil():
    s = glint.Scene()
    s.add_sphere((0, 0, 0), 1.0)
    s.add_sphere_light((2, 3, 2), 0.5, 20)
    s.set_camera((0, 0, 4), (0, 0, 0), width=160, height=120)
    spp = 16
    while True:  # long enough to measure (>= 0.3 s)
        t0 = time.perf_counter()
        glint.render(s, spp=spp, progress=False)
        if time.perf_counter() - t0 >= 0.3 or spp >= 4096:
            break
        spp *= 4
    ticks, seconds = progress_during(lambda: glint.render(s, spp=spp, progress=False))
    assert ticks >= max(10, int(seconds * 1000 * 0.1)), (ticks, seconds)


def test_concurrent_queries_from_threads_agree():
    s = big_scene()
    o, d = random_rays(100_000, seed=3)
    ref = s.intersect(o, d)
    out = [None] * 4

    def work(i):
        out[i] = s.intersect(o, d)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for h in out:
        np.testing.assert_array_equal(h.t, ref.t)
        np.testing.assert_array_equal(h.prim_id, ref.prim_id)
