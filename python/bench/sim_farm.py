#!/usr/bin/env python3
"""Simulation (not a test): a large farm's makespan with and without speculative re-runs
of the slowest tiles, and the central scheduler's load.

    python python/bench/sim_farm.py [--nodes 1000] [--tiles 20000] [--mean 10] [--slow 0.02]

Tiles take lognormal times (mean --mean seconds, sigma 0.5); a fraction --slow of the
nodes is 5x slower (stragglers: thermal throttling, a noisy neighbour). Tiles go to the
first free node in order. With speculation, a node that finds the queue empty starts a
copy of the running tile expected to finish last (at most one copy per tile); the first
copy to finish wins, which determinism makes safe: both copies give the same bits.
Prints makespans and the scheduler's task rate against Dask's documented ~1 ms per task.
"""

from __future__ import annotations

import argparse
import heapq

import numpy as np


def simulate(nodes: int, tiles: int, mean: float, slow: float, speculate: bool, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    sigma = 0.5
    work = rng.lognormal(np.log(mean) - sigma**2 / 2, sigma, tiles)
    speed = np.where(rng.random(nodes) < slow, 5.0, 1.0)
    free = [(0.0, n) for n in range(nodes)]
    heapq.heapify(free)
    end = np.zeros(tiles)
    running: list = []  # (-expected end, tile)
    copied = set()
    for t in range(tiles):
        now, n = heapq.heappop(free)
        end[t] = now + work[t] * speed[n]
        heapq.heappush(free, (end[t], n))
        heapq.heappush(running, (-end[t], t))
    if speculate:
        while free:
            now, n = heapq.heappop(free)
            while running and (-running[0][0] <= now or running[0][1] in copied):
                heapq.heappop(running)
            if not running:
                break
            _, t = heapq.heappop(running)
            copied.add(t)
            copy_end = now + work[t] * speed[n]
            if copy_end < end[t]:
                end[t] = copy_end
    return float(end.max())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nodes", type=int, default=1000)
    ap.add_argument("--tiles", type=int, default=20000)
    ap.add_argument("--mean", type=float, default=10.0)
    ap.add_argument("--slow", type=float, default=0.02)
    a = ap.parse_args()
    ideal = a.tiles * a.mean / a.nodes
    plain = simulate(a.nodes, a.tiles, a.mean, a.slow, False)
    spec = simulate(a.nodes, a.tiles, a.mean, a.slow, True)
    print(f"{a.nodes} nodes, {a.tiles} tiles of {a.mean:g} s mean, {a.slow:.0%} of the nodes 5x slower")
    print(f"perfect balance {ideal:.0f} s; first-free-node {plain:.0f} s; with speculative copies {spec:.0f} s")
    rate = a.nodes / a.mean
    print(f"scheduler: {rate:.0f} tasks/s, {rate * 1e-3:.0%} of one core at ~1 ms per task")


if __name__ == "__main__":
    main()
