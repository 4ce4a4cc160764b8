#!/usr/bin/env python3
"""glint quick start: build a scene in code, render it, cast rays, load a scene file.

    python python/examples/quickstart.py [OUT_DIR]
"""

import pathlib
import sys

import numpy as np

import glint

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)

# 1. A scene in code: a floor, three balls, an area light, a gradient sky.
scene = glint.Scene()
scene.add_plane((0, 0, 0), (0, 1, 0), glint.diffuse(0.7))
scene.add_sphere((-1.1, 1, 0), 1.0, glint.glass(1.5))
scene.add_sphere((1.1, 0.8, 0.4), 0.8, glint.mirror((0.9, 0.9, 0.8)))
scene.add_sphere((0.1, 0.35, 1.6), 0.35, glint.diffuse((0.8, 0.2, 0.1)))
scene.add_sphere_light((2, 5, 2), 0.8, 12.0)
scene.set_sky(horizon=(0.9, 0.9, 1.0), zenith=(0.3, 0.5, 0.9), ground=(0.1, 0.1, 0.1))
scene.set_camera(eye=(0, 2, 7), look_at=(0, 0.8, 0), fov=40, width=320, height=180)

image = glint.render(scene, spp=16, seed=1)  # (180, 320, 3) float32, linear RGB
print("rendered", image.shape, image.dtype, "mean", image.mean(axis=(0, 1)))
glint.write_png(out / "quickstart.png", image, tonemap="aces")
glint.write_exr(out / "quickstart.exr", image)

# 2. A triangle mesh from numpy arrays: a tetrahedron.
v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64) + (2.5, 0, -1)
f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
tet = scene.add_mesh(v, f, material=glint.diffuse((0.2, 0.7, 0.3)))

# 3. Vectorised ray casts: 100k random rays down onto the scene.
rng = np.random.default_rng(0)
origins = np.column_stack([rng.uniform(-3, 4, 100_000), np.full(100_000, 10.0), rng.uniform(-2, 2, 100_000)])
directions = np.tile([0.0, -1.0, 0.0], (100_000, 1))
hits = scene.intersect(origins, directions)
print(f"{hits.hit.mean():.1%} of the rays hit; objects hit:", np.unique(hits.instance_id).tolist())
print("tetrahedron triangles hit:", np.unique(hits.prim_id[hits.instance_id == tet]).tolist())
print("shadowed from the sun:", scene.occluded(hits.point[hits.hit] + 1e-3 * hits.normal[hits.hit],
                                               np.tile([0.3, 1.0, 0.2], (int(hits.hit.sum()), 1))).mean())

# 4. A glint scene file.
repo = pathlib.Path(__file__).resolve().parents[2]
showcase = glint.load(repo / "scenes" / "showcase.toml")
small = glint.render(showcase, spp=4, width=320)
st = showcase.render_settings
glint.write_png(out / "showcase.png", small, tonemap=st["tonemap"], exposure=st["exposure"])

# 5. Any format the command line reads, path-traced, with denoiser inputs.
cbox = glint.load(repo / "scenes" / "cbox-spheres.xml")
result = glint.render(cbox, integrator="path", spp=16, width=160, noise_threshold=0.05, aux=True)
glint.write_png(out / "cbox.png", result.image, tonemap="aces")
print(f"cbox: {result.stats['spp_mean']:.1f} spp mean, {result.stats['converged_pixels']} pixels converged")
print("wrote", out / "quickstart.png", out / "quickstart.exr", out / "showcase.png", out / "cbox.png")
