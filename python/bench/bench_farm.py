#!/usr/bin/env python3
"""Benchmark (not a test): glint.farm's speed-up from 1 to 2 worker processes and its
overhead per tile against tile size.

    python python/bench/bench_farm.py [--scene scenes/envmap-mesh.toml] [--width 240] [--spp 32]

Local clusters are started once per worker count (their start-up is reported apart) and
reused for every run. For each run: the farm's wall time and whether the image equals
glint.render's bit for bit (the fastest of --repeat runs counts). The overhead per tile,
all of it, is (farm wall time x workers - glint.render of the whole image on one thread) /
tiles; the part outside glint.render is (farm wall time x workers - the time the workers
spent inside glint.render) / tiles: loading and packing the scene on the driver,
broadcasting it, scheduling, sending the tile back, saving it to the job directory,
assembling, and for two workers the idle tail. The rest is glint.render's own cost per
call (its thread pool, its progress thread). Every render uses one thread per worker. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import tempfile
import time

import numpy as np

import glint
from glint import farm

REPO = pathlib.Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default=str(REPO / "scenes" / "envmap-mesh.toml"))
    ap.add_argument("--width", type=int, default=240)
    ap.add_argument("--spp", type=int, default=32)
    ap.add_argument("--tiles", default="8,16,32,64,128")
    ap.add_argument("--repeat", type=int, default=2, help="runs per configuration; the fastest counts")
    args = ap.parse_args()
    from distributed import Client, LocalCluster

    s = dict(width=args.width, spp=args.spp, seed=1)
    scene = glint.load(args.scene)
    def timed(threads: int):
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            img = glint.render(scene, progress=False, threads=threads, **s)
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        return img, best

    ref1, single1 = timed(1)
    _, single2 = timed(2)
    h, w, _ = ref1.shape
    print(f"scene {os.path.basename(args.scene)}, {w}x{h}, spp {args.spp}, {os.cpu_count()} cores")
    print(f"glint.render: 1 thread {single1:.2f} s, 2 threads {single2:.2f} s\n")
    tmp = tempfile.mkdtemp()
    rows = []
    try:
        for n in (1, 2):
            t0 = time.perf_counter()
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, dashboard_address=None, silence_logs=40)
            client = Client(cluster)
            startup = time.perf_counter() - t0
            for tile in [int(t) for t in args.tiles.split(",")]:
                best = None
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    r = farm.render_job(args.scene, os.path.join(tmp, f"o{n}-{tile}.pfm"), client=client,
                                        tile=tile, progress=False, threads=1, **s)
                    wall = time.perf_counter() - t0
                    if best is None or wall < best[0]:
                        best = (wall, r)
                wall, r = best
                ntiles = len(farm.tiles(w, h, tile))
                busy = sum(x["seconds"] for x in r.workers.values())
                rows.append((n, tile, ntiles, wall, busy, startup, np.array_equal(r.image, ref1)))
            client.close()
            cluster.close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("| workers | tile | tiles | farm wall s | speed-up vs glint.render 1 thread | overhead ms/tile, all "
          "| of it outside glint.render | identical |")
    print("|---|---|---|---|---|---|---|---|")
    for n, tile, ntiles, wall, busy, startup, same in rows:
        total = (wall * n - single1) / ntiles * 1e3
        outside = (wall * n - busy) / ntiles * 1e3
        print(f"| {n} | {tile} | {ntiles} | {wall:.2f} | {single1 / wall:.2f} | {total:.1f} | {outside:.1f} | {same} |")
    starts = {n: st for n, _, _, _, _, st, _ in rows}
    print("\ncluster start-up (s):", ", ".join(f"{n} workers {st:.1f}" for n, st in starts.items()))


if __name__ == "__main__":
    main()
