#!/usr/bin/env python3
"""Benchmark (not a test): glint's Scene.intersect against embreex on the same mesh and rays.

    python python/bench/bench_intersect.py [--rays 1000000] [--repeat 3] [--mesh PATH.ply|sphere]

The mesh is the Stanford bunny from ../shared/scenes/stanford-bunny beside the repository (or --mesh PATH, a
PLY file) when present, else a UV sphere of about 100k triangles. Rays start on a sphere
around the mesh and aim at random points of its bounding box (most hit, some miss).
Prints a markdown table: build time, rays/s, and agreement with embreex (same hit/miss,
t within 1e-4 relative, same triangle). glint uses every core (set RAYON_NUM_THREADS=1
for one thread); embreex's `run` loops over the rays on the calling thread (one core).
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time

import numpy as np

import glint


def uv_sphere(rings: int = 160, segments: int = 320):
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    v = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1).reshape(-1, 3)
    r = np.arange(rings)[:, None]
    s = np.arange(segments)[None, :]
    a = r * segments + s
    b = r * segments + (s + 1) % segments
    c = (r + 1) * segments + s
    d = (r + 1) * segments + (s + 1) % segments
    upper = np.stack([a, b, c], axis=-1)[1:].reshape(-1, 3)
    lower = np.stack([b, d, c], axis=-1)[:-1].reshape(-1, 3)
    return v, np.concatenate([upper, lower]).astype(np.int64), f"UV sphere ({rings}x{segments})"


def read_ply(path: str):
    """A tiny PLY reader: ascii or binary_little_endian, vertex x y z (+ anything), faces as lists."""
    with open(path, "rb") as f:
        header = []
        while True:
            line = f.readline().decode("ascii", "replace").strip()
            header.append(line)
            if line == "end_header":
                break
        body = f.read()
    fmt = next(h.split()[1] for h in header if h.startswith("format"))
    elements, cur = [], None
    for h in header:
        w = h.split()
        if w and w[0] == "element":
            cur = [w[1], int(w[2]), []]
            elements.append(cur)
        elif w and w[0] == "property" and cur is not None:
            cur[2].append(w[1:])
    types = {"float": "f4", "float32": "f4", "double": "f8", "float64": "f8", "uchar": "u1", "uint8": "u1",
             "char": "i1", "int8": "i1", "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
             "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4"}
    verts = faces = None
    if fmt == "ascii":
        lines = body.decode("ascii").split("\n")
        pos = 0
        for name, count, props in elements:
            rows = lines[pos:pos + count]
            pos += count
            if name == "vertex":
                verts = np.array([[float(x) for x in r.split()[:3]] for r in rows])
            elif name == "face":
                faces = np.array([[int(x) for x in r.split()[1:4]] for r in rows if r.split()[0] == "3"])
        return verts, faces
    if fmt != "binary_little_endian":
        raise ValueError(f"unsupported PLY format {fmt}")
    off = 0
    for name, count, props in elements:
        if props and props[0][0] == "list":
            ct, it = "<" + types[props[0][1]], "<" + types[props[0][2]]
            # Assume triangles (the common case): count, then three indices, per face.
            dt = np.dtype([("n", ct), ("i", it, 3)] + [(f"p{k}", "<" + types[p[0]]) for k, p in enumerate(props[1:])])
            arr = np.frombuffer(body, dtype=dt, count=count, offset=off)
            off += arr.nbytes
            if name == "face":
                if not (arr["n"] == 3).all():
                    raise ValueError("only triangle faces are supported")
                faces = arr["i"].astype(np.int64)
        else:
            dt = np.dtype([(p[1], "<" + types[p[0]]) for p in props])
            arr = np.frombuffer(body, dtype=dt, count=count, offset=off)
            off += arr.nbytes
            if name == "vertex":
                verts = np.stack([arr["x"], arr["y"], arr["z"]], axis=-1).astype(np.float64)
    return verts, faces


def find_mesh(arg: str | None):
    if arg == "sphere":
        return uv_sphere()
    shared = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared")
    pattern = os.path.join(shared, "scenes", "stanford-bunny", "**", "*.ply")
    candidates = [arg] if arg else sorted(glob.glob(pattern, recursive=True))
    for path in candidates:
        if path and os.path.exists(path):
            v, f = read_ply(path)
            return v, f, os.path.basename(path)
    return uv_sphere()


def make_rays(vertices: np.ndarray, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    lo, hi = vertices.min(0), vertices.max(0)
    center, radius = (lo + hi) / 2, np.linalg.norm(hi - lo)
    u = rng.normal(size=(n, 3))
    origins = center + radius * u / np.linalg.norm(u, axis=1, keepdims=True)
    targets = rng.uniform(lo, hi, size=(n, 3))
    return origins.astype(np.float32), (targets - origins).astype(np.float32)


def best_of(repeat: int, fn):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rays", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--mesh", default=None, help="a PLY file, or 'sphere' for the UV sphere (default: the bunny if present, else the sphere)")
    args = ap.parse_args()

    vertices, faces, mesh_name = find_mesh(args.mesh)
    origins, directions = make_rays(vertices, args.rays)
    threads = os.environ.get("RAYON_NUM_THREADS") or str(os.cpu_count())
    print(f"mesh: {mesh_name}, {len(vertices)} vertices, {len(faces)} triangles; {args.rays} rays; "
          f"best of {args.repeat}; glint threads: {threads}", file=sys.stderr)

    scene = glint.Scene()
    t0 = time.perf_counter()
    scene.add_mesh(vertices, faces)
    scene.build_accel()
    glint_build = time.perf_counter() - t0
    glint_time, hits = best_of(args.repeat, lambda: scene.intersect(origins, directions))
    glint_occ, _ = best_of(args.repeat, lambda: scene.occluded(origins, directions))

    rows = [("glint intersect", glint_build, glint_time), ("glint occluded", None, glint_occ)]
    agreement = None
    try:
        from embreex import rtcore_scene as rtcs
        from embreex.mesh_construction import TriangleMesh
    except ImportError as e:
        print(f"embreex is not installed ({e}); `pip install embreex` to compare", file=sys.stderr)
    else:
        t0 = time.perf_counter()
        escene = rtcs.EmbreeScene()
        TriangleMesh(escene, vertices.astype(np.float32)[faces])
        # Embree builds lazily, on the first query: include a 1-ray query in the build time.
        escene.run(origins[:1], directions[:1])
        embree_build = time.perf_counter() - t0
        embree_time, res = best_of(args.repeat, lambda: escene.run(origins, directions, output=1))
        embree_occ, _ = best_of(args.repeat, lambda: escene.run(origins, directions, query="OCCLUDED"))
        rows += [("embreex intersect", embree_build, embree_time), ("embreex occluded", None, embree_occ)]
        e_hit = res["geomID"] >= 0
        g_hit = hits.instance_id >= 0
        both = e_hit & g_hit
        rel = np.abs(hits.t[both] - res["tfar"][both]) / np.maximum(np.abs(res["tfar"][both]), 1e-30)
        agreement = {
            "same hit/miss": float(np.mean(e_hit == g_hit)),
            "t within 1e-4 rel. (both hit)": float(np.mean(rel <= 1e-4)) if both.any() else float("nan"),
            "same triangle (both hit)": float(np.mean(hits.prim_id[both] == res["primID"][both])) if both.any() else float("nan"),
            "hit fraction (glint / embreex)": f"{g_hit.mean():.4f} / {e_hit.mean():.4f}",
        }

    print(f"\n{mesh_name}: {len(faces)} triangles, {args.rays} rays, glint threads {threads}\n")
    print("| engine / query | build (s) | trace (s) | Mrays/s |")
    print("| --- | ---: | ---: | ---: |")
    for name, build, trace in rows:
        b = f"{build:.3f}" if build is not None else ""
        print(f"| {name} | {b} | {trace:.3f} | {args.rays / trace / 1e6:.2f} |")
    if agreement is not None:
        print(f"\nthroughput ratio glint / embreex: intersect {rows[2][2] / rows[0][2]:.2f}x, "
              f"occluded {rows[3][2] / rows[1][2]:.2f}x\n")
        print("| agreement with embreex | value |")
        print("| --- | ---: |")
        for k, v in agreement.items():
            print(f"| {k} | {v if isinstance(v, str) else f'{v:.6f}'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
