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
so that one reference serves every image size the tests bin it to. The spp are rendered as passes of
256 with seeds 1, 2, ... and averaged in f64. Written as PFM (raw little-endian f32, rows
bottom to top), which glint_io::image_out::read_image reads.

Also, with their meshes exported into --scratch (default /tmp/glint-mitsuba-refs):
`envmap-mesh` (scenes/envmap-mesh.toml written as Mitsuba XML from the TOML,
`load_envmap_mesh`; 160x120, its max_depth 8) and the glTF models `gltf-waterbottle`,
`gltf-boxtextured` (../shared's .gltf exported as PLY on gltf-stage.xml /
gltf-stage-box.xml, with the glTF metallic-roughness BSDF of tools/mitsuba_gltf.py, written
from the spec; 128x128, max_depth 6). The stored references were made by

    nice -n 19 /tmp/mi/bin/python tools/mitsuba_refs.py --spp 8192 --threads 2 --only NAME

for NAME = envmap-mesh (168 s), gltf-waterbottle (99 s), gltf-boxtextured (57 s).
`--smith correlated --out DIR` renders the glTF models with the height-correlated
masking-shadowing instead of the spec's separable one, into DIR (a diagnosis:
docs/validation.md).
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
    ("envmap-mesh", REPO / "scenes" / "envmap-mesh.toml"),
    ("gltf-waterbottle", SHARED / "gltf-WaterBottle/glTF/WaterBottle.gltf"),
    ("gltf-boxtextured", SHARED / "gltf-BoxTextured/glTF/BoxTextured.gltf"),
]
# The stage (camera, floor, sky, lamp) each glTF model is rendered on, beside the references.
GLTF_STAGES = {"gltf-waterbottle": "gltf-stage.xml", "gltf-boxtextured": "gltf-stage-box.xml"}
RES = 128
PASS_SPP = 256
# envmap-mesh.toml is 480x360: its reference is 160x120 (a third: the same pixel count as
# 128x128, nearly), glint renders it at that size or binned down from it.
ENVMAP_MESH_RES = (160, 120)


def load(path: Path):
    text = path.read_text()
    text = re.sub(r'<rfilter type="\w+"\s*/>', '<rfilter type="box"/>', text)
    # The scene's folder first: both scenes have a meshes/cbox_floor.obj, say.
    mi.file_resolver().prepend(str(path.parent))
    return mi.load_string(text, res=RES)


def load_gltf_model(gltf: Path, stage: str, scratch: Path, smith="separable"):
    """A glTF model on its stage (gltf-stage.xml, say): the model exported as PLY into `scratch`, with the
    glTF metallic-roughness BSDF of tools/mitsuba_gltf.py (from the spec)."""
    import mitsuba_gltf

    mitsuba_gltf.register()
    ply = scratch / (gltf.stem + ".ply")
    lo, hi, n = mitsuba_gltf.export_ply(gltf, ply)
    print(f"{gltf.name}: {n} triangles, bounds {lo} {hi}")
    stage = (OUT / stage).read_text()
    xml = stage.replace("</scene>", mitsuba_gltf.model_xml(gltf, ply, smith=smith) + "\n</scene>")
    (scratch / (gltf.stem + ".xml")).write_text(xml)
    return mi.load_string(xml, res=RES)


def load_envmap_mesh(toml_path: Path, scratch: Path):
    """scenes/envmap-mesh.toml as Mitsuba XML, written from the TOML (glint reads the TOML
    itself): the camera (vertical fov), the map (Mitsuba's envmap frame is glint's, so
    rotate_y is a rotation about +y, scale its scale), the floor plane as a 2e5-wide
    rectangle, each gem's mesh (its transform applied, flat facets) as a PLY; copper as a
    roughconductor with glint's own RGB eta and k of its "copper" preset
    (glint_core::bsdf::conductor_preset) and GGX alpha = glint's roughness, the plastic as
    roughplastic, GGX alpha = roughness, int_ior 1.5 against ext_ior 1 (glint's default ior
    is relative to vacuum)."""
    import tomllib

    doc = tomllib.loads(toml_path.read_text())
    cam, ren, sky = doc["camera"], doc["render"], doc["sky"]
    assert ren["width"] * ENVMAP_MESH_RES[1] == ren["height"] * ENVMAP_MESH_RES[0]
    mats = {
        "floor": '<bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.5"/></bsdf>',
        "copper": '<bsdf type="roughconductor"><string name="distribution" value="ggx"/>'
        '<float name="alpha" value="0.2"/><rgb name="eta" value="0.2004377, 0.9240334, 1.102212"/>'
        '<rgb name="k" value="3.9129485, 2.4528477, 2.142188"/></bsdf>',
        "plastic": '<bsdf type="roughplastic"><string name="distribution" value="ggx"/>'
        '<float name="alpha" value="0.1"/><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/>'
        '<rgb name="diffuse_reflectance" value="0.75, 0.1, 0.08"/></bsdf>',
        "white": '<bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.8, 0.78"/></bsdf>',
    }
    # The materials as the TOML has them, so that an edit of the scene shows here.
    m = doc["materials"]
    assert m["floor"] == {"type": "diffuse", "albedo": 0.5}
    assert m["copper"] == {"type": "conductor", "metal": "copper", "roughness": 0.2}
    assert m["plastic"] == {"type": "plastic", "albedo": [0.75, 0.1, 0.08], "roughness": 0.1}
    assert m["white"] == {"type": "diffuse", "albedo": [0.8, 0.8, 0.78]}
    assert sky["type"] == "envmap" and set(sky) == {"type", "file", "rotate_y", "scale"}
    w, h = ENVMAP_MESH_RES
    out = [
        '<scene version="3.0.0">',
        f'<integrator type="path"><integer name="max_depth" value="{ren["max_depth"]}"/></integrator>',
        '<sensor type="perspective">'
        f'<float name="fov" value="{cam["fov"]}"/><string name="fov_axis" value="y"/>'
        '<transform name="to_world"><lookat origin="{}" target="{}" up="0, 1, 0"/></transform>'.format(
            ", ".join(map(str, cam["eye"])), ", ".join(map(str, cam["look_at"]))
        )
        + f'<film type="hdrfilm"><integer name="width" value="{w}"/><integer name="height" value="{h}"/>'
        '<rfilter type="box"/></film></sensor>',
        f'<emitter type="envmap"><string name="filename" value="{toml_path.parent / sky["file"]}"/>'
        f'<float name="scale" value="{sky["scale"]}"/>'
        f'<transform name="to_world"><rotate y="1" angle="{sky["rotate_y"]}"/></transform></emitter>',
    ]
    gem = doc["meshes"]["gem"]
    pos = np.array(gem["positions"], dtype=np.float64)
    tri = np.array(gem["triangles"], dtype=np.int32)
    for i, s in enumerate(doc["shapes"]):
        if s["type"] == "plane":
            assert s["point"] == [0, 0, 0] and s["normal"] == [0, 1, 0]
            out.append(
                '<shape type="rectangle"><transform name="to_world"><scale value="100000"/>'
                f'<rotate x="1" angle="-90"/></transform>{mats[s["material"]]}</shape>'
            )
            continue
        assert s["type"] == "mesh" and s["mesh"] == "gem"
        t = s["transform"]
        assert set(t) == {"translate", "rotate"} and t["rotate"]["axis"] == [0, 1, 0]
        a = np.radians(t["rotate"]["angle"])
        rot = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        p = pos @ rot.T + np.array(t["translate"])
        ply = scratch / f"gem{i}.ply"
        write_ply(ply, p, tri)
        out.append(
            f'<shape type="ply"><string name="filename" value="{ply}"/>'
            f'<boolean name="face_normals" value="true"/>{mats[s["material"]]}</shape>'
        )
    out.append("</scene>")
    xml = "\n".join(out)
    (scratch / "envmap-mesh.xml").write_text(xml)
    return mi.load_string(xml)


def write_ply(path: Path, p, tri):
    head = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(p)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(tri)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    faces = np.zeros(len(tri), dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"] = 3
    faces["i"] = tri
    path.write_bytes(head.encode() + p.astype("<f4").tobytes() + faces.tobytes())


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
    ap.add_argument("--scratch", default="/tmp/glint-mitsuba-refs", help="for the exported meshes")
    ap.add_argument("--out", default=str(OUT), help="where the PFMs go (a scratch folder for diagnoses)")
    ap.add_argument(
        "--smith",
        default="separable",
        help="the glTF BSDF's masking-shadowing: separable (the spec's) or correlated (a diagnosis)",
    )
    args = ap.parse_args()
    out = Path(args.out)
    scratch = Path(args.scratch)
    scratch.mkdir(parents=True, exist_ok=True)
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(args.threads)
    OUT.mkdir(parents=True, exist_ok=True)
    for name, rel in SCENES:
        if args.only and name != args.only:
            continue
        if name == "envlit" and not (OUT / "envlit-sky.pfm").exists():
            envlit_sky(OUT / "envlit-sky.pfm")
        if name == "envmap-mesh":
            scene, res = load_envmap_mesh(rel, scratch), ENVMAP_MESH_RES
        elif name.startswith("gltf-"):
            scene, res = load_gltf_model(rel, GLTF_STAGES[name], scratch, args.smith), (RES, RES)
        else:
            scene, res = load(rel), (RES, RES)
        passes = max(1, args.spp // PASS_SPP)
        t = time.time()
        acc = None
        for p in range(passes):
            img = np.array(mi.render(scene, spp=PASS_SPP, seed=p + 1), dtype=np.float64)
            acc = img if acc is None else acc + img
        img = (acc / passes).astype(np.float32)
        assert img.shape == (res[1], res[0], 3), img.shape
        write_pfm(out / f"{name}.pfm", img)
        print(
            f"{name}: {res[0]}x{res[1]}, {passes * PASS_SPP} spp, {time.time() - t:.0f} s, "
            f"mean {img.reshape(-1, 3).mean(axis=0)}"
        )


if __name__ == "__main__":
    main()
