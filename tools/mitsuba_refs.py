#!/usr/bin/env python3
"""Renders the Mitsuba 3 references of ../shared's Mitsuba XML Cornell boxes and of the
repository's environment-lit scene (crates/glint-io/tests/reference/mitsuba/envlit.xml, with
its map envlit-sky.pfm, which `envlit_sky` below made) that
crates/glint-io/tests/peers_guard.rs compares glint's CPU and GPU renders with
(crates/glint-io/tests/reference/mitsuba/*.pfm; see docs/validation.md and docs/gpu.md).

    python3 -m venv /tmp/mi && /tmp/mi/bin/pip install mitsuba==3.9.1 numpy
    nice -n 19 /tmp/mi/bin/python tools/mitsuba_refs.py [--spp 4096] [--threads 1]

Each scene at 128x128 (its `res` parameter; the scenes' own 256x256 binned 2x2 has the
same expectation with the box filter), its own max_depth (6), Mitsuba's `llvm_ad_rgb`
variant, the box pixel filter: `cbox-rgb.xml` has one already, `mitsuba3-cbox-spheres/
cbox.xml`'s tent filter is replaced by a box in the text read (as docs/validation.md did),
because glint's GPU path tracer has only the box filter. The spp are rendered as passes of
256 with seeds 1, 2, ... and averaged in f64. Written as PFM (raw little-endian f32, rows
bottom to top), which glint_io::image_out::read_image reads.
"""

import argparse
import os
import re
import time
from pathlib import Path

os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")

import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402
import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared" / "scenes"
OUT = REPO / "crates" / "glint-io" / "tests" / "reference" / "mitsuba"

# (reference name, scene file)
SCENES = [
    ("cbox-rgb", SHARED / "cornell-box-mitsuba3-measured/cbox-rgb.xml"),
    ("cbox-spheres", SHARED / "mitsuba3-cbox-spheres/cbox.xml"),
    ("envlit", OUT / "envlit.xml"),
]
RES = 128
PASS_SPP = 256


def load(path: Path):
    text = path.read_text()
    text = re.sub(r'<rfilter type="\w+"\s*/>', '<rfilter type="box"/>', text)
    # The scene's folder first: both scenes have a meshes/cbox_floor.obj, say.
    mi.file_resolver().prepend(str(path.parent))
    return mi.load_string(text, res=RES)


def envlit_sky(path: Path):
    """envlit.xml's environment map, 64x32 in Mitsuba's envmap layout (row 0 the zenith,
    u = phi / 2 pi, v = theta / pi, +y up): a blue sky gradient over a brown ground and a
    soft sun (a Gaussian lobe in the cosine to (0.5, 0.7, 0.5), peak 6, warm)."""
    w, h = 64, 32
    th = ((np.arange(h) + 0.5) / h * np.pi)[:, None] * np.ones((1, w))
    ph = ((np.arange(w) + 0.5) / w * 2 * np.pi)[None, :] * np.ones((h, 1))
    d = np.stack([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)], -1)
    up = d[..., 1:2]
    sky = np.where(up > 0, np.array([0.35, 0.55, 0.9]) * (0.6 + 0.4 * up), np.array([0.25, 0.22, 0.2]) * (1 + 0.5 * up))
    sun = np.array([0.5, 0.7, 0.5]) / np.linalg.norm([0.5, 0.7, 0.5])
    lobe = 6.0 * np.exp(((d * sun).sum(-1) - 1) / 0.02)[..., None] * np.array([1.0, 0.85, 0.6])
    write_pfm(path, (sky + lobe).astype(np.float32))


def write_pfm(path: Path, img):
    h, w, _ = img.shape
    data = np.ascontiguousarray(img[::-1], dtype="<f4").tobytes()
    path.write_bytes(f"PF\n{w} {h}\n-1.0\n".encode() + data)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--spp", type=int, default=4096)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--only", help="one reference name")
    args = ap.parse_args()
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(args.threads)
    OUT.mkdir(parents=True, exist_ok=True)
    for name, rel in SCENES:
        if args.only and name != args.only:
            continue
        if name == "envlit" and not (OUT / "envlit-sky.pfm").exists():
            envlit_sky(OUT / "envlit-sky.pfm")
        scene = load(rel)
        passes = max(1, args.spp // PASS_SPP)
        t = time.time()
        acc = None
        for p in range(passes):
            img = np.array(mi.render(scene, spp=PASS_SPP, seed=p + 1), dtype=np.float64)
            acc = img if acc is None else acc + img
        img = (acc / passes).astype(np.float32)
        assert img.shape == (RES, RES, 3), img.shape
        write_pfm(OUT / f"{name}.pfm", img)
        print(
            f"{name}: {RES}x{RES}, {passes * PASS_SPP} spp, {time.time() - t:.0f} s, "
            f"mean {img.reshape(-1, 3).mean(axis=0)}"
        )


if __name__ == "__main__":
    main()
