"""glTF 2.0 models for the Mitsuba 3 references of tools/mitsuba_refs.py: the glTF
metallic-roughness BRDF as a Mitsuba Python BSDF (`gltf_mr`), and an exporter that writes a
.gltf's triangles (node transforms applied, normals and TEXCOORD_0 kept) as a binary PLY.

Both are written from the glTF 2.0 specification
(https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html), not from glint's Rust, so that
crates/glint-io/tests/peers_guard.rs checks glint's loader and BSDF against an independent
implementation:

* Appendix B: material = mix(dielectric_brdf, metal_brdf, metallic), with
  metal_brdf = conductor_fresnel(f0 = baseColor, specular_brdf(alpha)),
  dielectric_brdf = fresnel_mix(ior = 1.5, base = diffuse_brdf(baseColor),
  layer = specular_brdf(alpha)), alpha = roughness^2; Schlick's Fresnel at |V.H|
  (f0 = 0.04 for ior 1.5); specular_brdf = D * V, D the Trowbridge-Reitz/GGX distribution
  and V = G / (4 |N.L| |N.V|) with G the *separable* Smith masking-shadowing function
  (section B.3.2; `smith="correlated"` gives the height-correlated form, for diagnosis);
  diffuse_brdf = baseColor / pi.
* Section 3.9.2: baseColorTexture is sRGB-encoded; metallicRoughnessTexture is linear, G =
  roughness, B = metallic, each times its factor.
* Section 3.7 / 3.8: node matrix or TRS, parent times child; TEXCOORD_0 has (0, 0) at the
  image's top-left corner, which is Mitsuba's bitmap convention too (Mitsuba's PLY loader,
  unlike its OBJ loader, does not flip v), so uvs are written unchanged.

Sampling is a 50/50 mixture of the cosine hemisphere and GGX visible normals
(mi.MicrofacetDistribution); `eval`, `pdf` and `sample` agree, which is all the estimator needs.
"""

import base64
import json
import struct
from pathlib import Path

import drjit as dr
import mitsuba as mi
import numpy as np

# ---------------------------------------------------------------------------------------
# The BSDF


class GltfMetalRough(mi.BSDF):
    """glTF 2.0 metallic-roughness (Appendix B). Parameters: `base_color` and
    `metallic_roughness` (textures or colours), `metallic_factor`, `roughness_factor`
    (floats, default 1), `smith` ("separable", the spec's; or "correlated"),
    `swap_mr` (read metallic from G and roughness from B: a deliberately wrong decode for a
    negative control)."""

    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        self.base_color = props.get("base_color", mi.Color3f(1.0))
        self.mr = props.get("metallic_roughness", mi.Color3f(1.0))
        self.metallic_factor = props.get("metallic_factor", 1.0)
        self.roughness_factor = props.get("roughness_factor", 1.0)
        self.correlated = props.get("smith", "separable") == "correlated"
        if props.get("smith", "separable") not in ("separable", "correlated"):
            raise ValueError("smith must be separable or correlated")
        self.swap_mr = props.get("swap_mr", False)
        flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
        self.m_components = [flags]
        self.m_flags = flags

    def _tex(self, t, si, active):
        if isinstance(t, mi.Texture):
            return t.eval(si, active)
        return mi.Color3f(t)

    def _params(self, si, active):
        c = self._tex(self.base_color, si, active)
        mr = self._tex(self.mr, si, active)
        rough_ch, metal_ch = (mr.z, mr.y) if self.swap_mr else (mr.y, mr.z)
        roughness = dr.clip(rough_ch * self.roughness_factor, 0.0, 1.0)
        metallic = dr.clip(metal_ch * self.metallic_factor, 0.0, 1.0)
        # alpha = roughness^2; a floor of 1e-3 only keeps D finite at roughness 0.
        alpha = dr.maximum(roughness * roughness, 1e-3)
        return c, metallic, alpha

    def _f(self, c, metallic, alpha, wi, wo):
        """The spec's BRDF value f (without the cosine), wi = V, wo = L, local frame."""
        n_v = mi.Frame3f.cos_theta(wi)
        n_l = mi.Frame3f.cos_theta(wo)
        h = dr.normalize(wi + wo)
        n_h = mi.Frame3f.cos_theta(h)
        a2 = alpha * alpha
        # D: Trowbridge-Reitz / GGX, chi+(N.H).
        den = n_h * n_h * (a2 - 1.0) + 1.0
        d = dr.select(n_h > 0, a2 / (dr.pi * den * den), 0.0)
        # V = G / (4 |N.L| |N.V|).
        sl = dr.sqrt(a2 + (1.0 - a2) * n_l * n_l)
        sv = dr.sqrt(a2 + (1.0 - a2) * n_v * n_v)
        if self.correlated:
            vis = 0.5 / (n_l * sv + n_v * sl)
        else:
            vis = 1.0 / ((dr.abs(n_l) + sl) * (dr.abs(n_v) + sv))
        chi = (dr.dot(h, wo) > 0) & (dr.dot(h, wi) > 0)
        spec = dr.select(chi, d * vis, 0.0)
        v_h = dr.abs(dr.dot(wi, h))
        w5 = dr.power(1.0 - v_h, 5.0)
        f_dielectric_fresnel = 0.04 + (1.0 - 0.04) * w5  # fresnel_mix, ior 1.5
        dielectric = (1.0 - f_dielectric_fresnel) * c * dr.inv_pi + f_dielectric_fresnel * spec
        metal = (c + (1.0 - c) * w5) * spec  # conductor_fresnel, f0 = baseColor
        return dr.lerp(dielectric, metal, metallic)

    def _pdf(self, alpha, wi, wo):
        h = dr.normalize(wi + wo)
        distr = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
        pdf_spec = distr.pdf(wi, h) / (4.0 * dr.abs(dr.dot(wo, h)))
        pdf_spec = dr.select(dr.dot(wo, h) > 0, pdf_spec, 0.0)
        return 0.5 * pdf_spec + 0.5 * mi.warp.square_to_cosine_hemisphere_pdf(wo)

    def _valid(self, si, wo, active):
        return active & (mi.Frame3f.cos_theta(si.wi) > 0) & (mi.Frame3f.cos_theta(wo) > 0)

    def eval(self, ctx, si, wo, active=True):
        active = self._valid(si, wo, active)
        c, metallic, alpha = self._params(si, active)
        f = self._f(c, metallic, alpha, si.wi, wo) * mi.Frame3f.cos_theta(wo)
        return dr.select(active, f, 0.0)

    def pdf(self, ctx, si, wo, active=True):
        active = self._valid(si, wo, active)
        _, _, alpha = self._params(si, active)
        return dr.select(active, self._pdf(alpha, si.wi, wo), 0.0)

    def eval_pdf(self, ctx, si, wo, active=True):
        active = self._valid(si, wo, active)
        c, metallic, alpha = self._params(si, active)
        f = self._f(c, metallic, alpha, si.wi, wo) * mi.Frame3f.cos_theta(wo)
        return dr.select(active, f, 0.0), dr.select(active, self._pdf(alpha, si.wi, wo), 0.0)

    def sample(self, ctx, si, sample1, sample2, active=True):
        active &= mi.Frame3f.cos_theta(si.wi) > 0
        c, metallic, alpha = self._params(si, active)
        distr = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
        m, _ = distr.sample(si.wi, sample2)
        wo_spec = mi.reflect(si.wi, m)
        wo_diff = mi.warp.square_to_cosine_hemisphere(sample2)
        spec = sample1 < 0.5
        wo = dr.select(spec, wo_spec, wo_diff)
        bs = dr.zeros(mi.BSDFSample3f)
        bs.wo = wo
        bs.pdf = self._pdf(alpha, si.wi, wo)
        bs.eta = 1.0
        bs.sampled_type = dr.select(
            spec, mi.UInt32(+mi.BSDFFlags.GlossyReflection), mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
        )
        bs.sampled_component = mi.UInt32(0)
        ok = active & (mi.Frame3f.cos_theta(wo) > 0) & (bs.pdf > 0)
        value = self._f(c, metallic, alpha, si.wi, wo) * mi.Frame3f.cos_theta(wo) / bs.pdf
        return bs, dr.select(ok, value, 0.0)

    def traverse(self, callback):
        pass

    def to_string(self):
        return "GltfMetalRough[]"


def register():
    mi.register_bsdf("gltf_mr", lambda props: GltfMetalRough(props))


# ---------------------------------------------------------------------------------------
# The geometry

_COMPONENTS = {5120: "b", 5121: "B", 5122: "h", 5123: "H", 5125: "I", 5126: "f"}
_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def _buffers(doc, folder: Path):
    out = []
    for b in doc["buffers"]:
        uri = b["uri"]
        if uri.startswith("data:"):
            out.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            out.append((folder / uri).read_bytes())
    return out


def _accessor(doc, bufs, i):
    a = doc["accessors"][i]
    bv = doc["bufferViews"][a["bufferView"]]
    fmt = _COMPONENTS[a["componentType"]]
    k = _SIZES[a["type"]]
    item = struct.calcsize(fmt)
    stride = bv.get("byteStride", item * k)
    start = bv.get("byteOffset", 0) + a.get("byteOffset", 0)
    raw = bufs[bv["buffer"]]
    dt = np.dtype("<" + fmt)
    rows = [np.frombuffer(raw, dt, k, start + r * stride) for r in range(a["count"])]
    return np.array(rows).reshape(a["count"], k)


def _local(node):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
    t = np.array(node.get("translation", [0, 0, 0]), dtype=np.float64)
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    s = np.array(node.get("scale", [1, 1, 1]), dtype=np.float64)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s[None, :]
    m[:3, 3] = t
    return m


def export_ply(gltf: Path, out: Path):
    """Every triangle primitive of the default scene's nodes, world-space positions and
    normals (inverse transpose) and TEXCOORD_0, as one binary little-endian PLY."""
    doc = json.loads(gltf.read_text())
    bufs = _buffers(doc, gltf.parent)
    pos, nrm, uv, tri = [], [], [], []
    scene = doc["scenes"][doc.get("scene", 0)]

    def walk(ni, parent):
        node = doc["nodes"][ni]
        world = parent @ _local(node)
        if "mesh" in node:
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                assert prim.get("mode", 4) == 4, "triangles only"
                at = prim["attributes"]
                p = _accessor(doc, bufs, at["POSITION"]).astype(np.float64)
                n = _accessor(doc, bufs, at["NORMAL"]).astype(np.float64)
                t = _accessor(doc, bufs, at["TEXCOORD_0"]).astype(np.float64)
                idx = _accessor(doc, bufs, prim["indices"]).reshape(-1, 3).astype(np.int64)
                p = p @ world[:3, :3].T + world[:3, 3]
                n = n @ np.linalg.inv(world[:3, :3])
                n /= np.linalg.norm(n, axis=1, keepdims=True)
                if np.linalg.det(world[:3, :3]) < 0:
                    idx = idx[:, ::-1]
                base = sum(len(q) for q in pos)
                pos.append(p)
                nrm.append(n)
                uv.append(t)
                tri.append(idx + base)
        for c in node.get("children", []):
            walk(c, world)

    for ni in scene["nodes"]:
        walk(ni, np.eye(4))
    p, n, t, f = (np.concatenate(a) for a in (pos, nrm, uv, tri))
    head = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(p)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        "property float u\nproperty float v\n"
        f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    verts = np.concatenate([p, n, t], axis=1).astype("<f4")
    faces = np.zeros(len(f), dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"] = 3
    faces["i"] = f
    out.write_bytes(head.encode() + verts.tobytes() + faces.tobytes())
    return p.min(axis=0), p.max(axis=0), len(f)


# ---------------------------------------------------------------------------------------
# The model as Mitsuba XML

_WRAP = {10497: "repeat", 33071: "clamp", 33648: "mirror"}
_FILTER = {9728: "nearest", 9729: "bilinear"}


def _bitmap(doc, folder: Path, tex_info, name: str, raw: bool) -> str:
    tex = doc["textures"][tex_info["index"]]
    assert tex_info.get("texCoord", 0) == 0, "TEXCOORD_0 only"
    sampler = doc.get("samplers", [{}])[tex["sampler"]] if "sampler" in tex else {}
    ws, wt = sampler.get("wrapS", 10497), sampler.get("wrapT", 10497)
    assert ws == wt, "Mitsuba's bitmap has one wrap mode for both axes"
    filt = _FILTER[sampler.get("magFilter", 9729)]
    uri = doc["images"][tex["source"]]["uri"]
    return (
        f'<texture type="bitmap" name="{name}"><string name="filename" value="{folder / uri}"/>'
        f'<string name="filter_type" value="{filt}"/><string name="wrap_mode" value="{_WRAP[ws]}"/>'
        f'<boolean name="raw" value="{"true" if raw else "false"}"/></texture>'
    )


def model_xml(gltf: Path, ply: Path, smith="separable", swap_mr=False, srgb=True) -> str:
    """The model's shape: `ply` (written by export_ply) with its one material as `gltf_mr`.
    Its normal, occlusion and emissive textures are left out (the test's glint side drops
    them too, see peers_guard.rs); `srgb=False` reads the base colour as linear (a negative
    control)."""
    doc = json.loads(gltf.read_text())
    (mat,) = doc["materials"]
    pbr = mat.get("pbrMetallicRoughness", {})
    r, g, b, _ = pbr.get("baseColorFactor", [1, 1, 1, 1])
    parts = []
    if "baseColorTexture" in pbr:
        assert (r, g, b) == (1, 1, 1), "a factor times a texture: not written"
        parts.append(_bitmap(doc, gltf.parent, pbr["baseColorTexture"], "base_color", raw=not srgb))
    else:
        parts.append(f'<rgb name="base_color" value="{r}, {g}, {b}"/>')
    if "metallicRoughnessTexture" in pbr:
        parts.append(_bitmap(doc, gltf.parent, pbr["metallicRoughnessTexture"], "metallic_roughness", raw=True))
    parts.append(f'<float name="metallic_factor" value="{pbr.get("metallicFactor", 1.0)}"/>')
    parts.append(f'<float name="roughness_factor" value="{pbr.get("roughnessFactor", 1.0)}"/>')
    parts.append(f'<string name="smith" value="{smith}"/>')
    parts.append(f'<boolean name="swap_mr" value="{"true" if swap_mr else "false"}"/>')
    return (
        f'<shape type="ply"><string name="filename" value="{ply}"/>'
        f'<bsdf type="gltf_mr">{"".join(parts)}</bsdf></shape>'
    )
