#!/usr/bin/env python3
"""Side-by-side PNGs for docs/denoise.md: for each scene, a 128 x 128 crop at full resolution
of the 4 and 16 spp renders as rendered and denoised, the 1024 spp render and the Mitsuba
reference, in one row (sRGB, clamped, as the peers' previews).

    PEERS/.venv/bin/python tools/peers/denoise_pictures.py PEERS OUTDIR SCENE...

Needs the peers' venv (numpy, Pillow, its imgio.py). Writes OUTDIR/denoise-SCENE.png.
"""
import os
import sys

import numpy as np
from PIL import Image

# Where each crop is taken (x0, y0), chosen to show an edge, a shadow and a flat wall.
CROPS = {"cornell": (64, 96), "seed-spheres": (128, 96), "many-spheres": (136, 64)}
SIZE = 128
GAP = 4


def panels(peers, out, scene):
    sys.path.insert(0, peers)
    import imgio

    names = ["%s_4.noisy" % scene, "%s_4" % scene, "%s_16.noisy" % scene, "%s_16" % scene, "%s_1024" % scene]
    paths = [os.path.join(out, n + ".exr") for n in names]
    paths.append(os.path.join(peers, "refs", "%s_mitsuba_ref.exr" % scene))
    x0, y0 = CROPS.get(scene, (0, 0))
    tiles = []
    for p in paths:
        img = imgio.read_image(p)[y0:y0 + SIZE, x0:x0 + SIZE]
        tiles.append((imgio.linear_to_srgb(img) * 255.0 + 0.5).astype(np.uint8))
    row = np.full((SIZE, len(tiles) * (SIZE + GAP) - GAP, 3), 255, np.uint8)
    for i, t in enumerate(tiles):
        row[:t.shape[0], i * (SIZE + GAP):i * (SIZE + GAP) + t.shape[1]] = t
    return row


def main():
    peers, out, scenes = sys.argv[1], sys.argv[2], sys.argv[3:]
    for s in scenes:
        path = os.path.join(out, "denoise-%s.png" % s)
        Image.fromarray(panels(peers, out, s)).save(path, optimize=True)
        print("wrote", path)


if __name__ == "__main__":
    main()
