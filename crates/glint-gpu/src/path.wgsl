// glint's path tracer on the GPU, with two drivers of the same per-bounce functions: the
// megakernel `main` (one compute invocation traces one sample of one pixel: camera ray,
// traversal, shading and next-event estimation in one loop) and, natively, the wavefront
// stages `wf_*` (one dispatch per stage over queues of live paths; see "One path, as
// stages" and the end of this file). It follows crates/glint-core/src/integrator/path.rs
// step by step: the same estimator (NEE + BSDF sampling, power-heuristic MIS, Russian
// roulette after 5 segments, max depth in segments), the same BSDFs, lights and sky
// formulas, and the same random numbers (the CPU's samplers, value for value; the images
// still differ in the last bits, f32 arithmetic being ordered differently).
//
// The host (src/flatten.rs) lays the scene out in the buffers below; the Rust structs there
// mirror these, field for field.

struct Params {
    dims: vec4<u32>,   // width, height, sample index of this pass, max depth
    seeds: vec4<u32>,  // seed low, seed high, light picks, unbounded objects
    opts: vec4<u32>,   // pixel filter (0 box, 1 centre only: spp 1 and box, 2 triangle, 3 a
                       // table in `data` at misc.w), sky kind, clamp on, top-level node count
    fopts: vec4<f32>,  // filter radius, clamp, ray epsilon, sky pick probability
    eye: vec4<f32>,
    forward: vec4<f32>,
    right: vec4<f32>,  // w: half width of the image plane at distance 1
    up: vec4<f32>,     // w: half height
    lens: vec4<f32>,   // aperture radius, focus distance
    sky_a: vec4<f32>,  // constant: the radiance; gradient and sun: horizon
    sky_b: vec4<f32>,  // gradient and sun: zenith
    sky_c: vec4<f32>,  // gradient and sun: ground
    misc: vec4<u32>,   // first unbounded object in `indices`; y: a deliberate bug (device.rs,
                       // mod bug), 0 none; z: the sampler (0 Sobol, 1 independent); w: the
                       // filter's table in `data` (opts.x 3)
    sun_d: vec4<f32>,  // sun sky: the sun's direction; w: 1 - cos of its angular radius
    sun_l: vec4<f32>,  // sun sky: the sun's radiance; w: the probability of sampling its cone
    mode: vec4<u32>,   // the integrator (0 path, 1 whitted, 2 normals, 3 depth); Whitted's
                       // samples per area light
    ambient: vec4<f32>, // Whitted's ambient light (Scene::ambient)
    adaptive: vec4<f32>, // adaptive sampling: noise threshold (0: off), min spp, spp
}

// A BVH node, glint-core's binned-SAH tree node for node (bvh.rs): an interior node (count
// 0) has its children at `a` and `a + 1`; a leaf holds `count` primitives from `a` (object
// ids through `indices` at the top level, triangles directly at the bottom level).
struct Node {
    lo: vec3<f32>,
    a: u32,
    hi: vec3<f32>,
    count: u32,
}

// One object: its shape in local space, with the transforms of its instance (identity for a
// plain object: multiplying by 1 and adding 0 is exact, so plain objects lose nothing).
struct Object {
    kind: u32,       // 0 sphere, 1 quad, 2 plane, 3 mesh
    material: u32,
    light: u32,      // NONE or the light it is the surface of
    flags: u32,      // 1: two-sided, 2: mesh with vertex normals, 4: mesh with uvs,
                     // 8: mesh with vertex colours, 16: mesh culling back faces
    root: u32,       // mesh: its BVH root node
    colors: u32,     // flag 8: the corners' colours in `data`, 9 floats per triangle
    extent: f32,     // as Shape::extent (ray offsets)
    first_tri: u32,  // flag 8: the mesh's first triangle in `tris` (its colours' origin)
    p0: vec4<f32>,   // sphere centre + radius; quad corner; plane point
    p1: vec4<f32>,   // quad u; plane normal
    p2: vec4<f32>,   // quad v
    w2l: array<vec4<f32>, 3>,  // rows of local_from_world (3x4)
    l2w: array<vec4<f32>, 3>,  // rows of world_from_local (3x4)
    nrm: array<vec4<f32>, 3>,  // rows of the normal matrix
}

// A triangle; with flag 4 of its object, the corners' uvs are in (v.w, n.w).
struct Tri {
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    n0: vec4<f32>,
    n1: vec4<f32>,
    n2: vec4<f32>,
}

struct Material {
    kind: u32,       // 0 black (emitter), 1 diffuse, 2 conductor (smooth), 3 dielectric (smooth),
                     // 4 rough conductor (GGX), 5 smooth plastic, 6 rough dielectric (GGX),
                     // 7 rough plastic (GGX coat; k.z its alpha, k.y the internal reflectance),
                     // 8 glTF metallic-roughness (bsdf/principled.rs)
    fresnel: u32,    // conductor: 0 reflectance 1 (mirror), 1 complex IOR
    checker: u32,    // diffuse, plastic: 1 when the albedo is a checker of a.xyz and eta.xyz, squares of k.x
    table: u32,      // rough plastic: the coat's 64-entry transmittance table in `data`
    a: vec4<f32>,    // albedo / tint; w: dielectric and plastic eta, rough conductor GGX alpha
                     // (rough dielectric: k.z is its GGX alpha)
                     // (plastic: k.y is the coat's internal diffuse Fresnel reflectance)
    eta: vec4<f32>,  // conductor eta
    k: vec4<f32>,    // conductor k
                     // (glTF metal-rough, kind 8: a.xyz base colour, a.w eta; k = metallic,
                     // perceptual roughness, transmission, normal-map scale)
    // Texture slots, NONE or a texture's descriptor in `data` (tex_eval): x the base colour
    // (diffuse albedo, plastic base, glTF base colour), y the roughness (conductor alpha,
    // glTF perceptual roughness), z glTF metallic; w a normal map's image.
    tex: vec4<u32>,
}

// A light, or the sky as one more pick. The picks are the lights with positive probability,
// in order, then the sky.
struct Light {
    kind: u32,       // 0 point, 1 spot, 2 directional, 3 sphere, 4 quad, 5 mesh, 6 sky
    ignore: u32,     // the object shadow rays skip, or NONE
    first: u32,      // mesh: first emitter triangle
    count: u32,      // mesh: emitter triangles
    g: vec4<f32>,    // pick probability, cumulative probability up to this pick, area, two-sided
    a: vec4<f32>,
    b: vec4<f32>,
    c: vec4<f32>,
    d: vec4<f32>,
    tex: vec4<u32>,  // textured mesh: its image in `data` (NONE untextured), its corner uvs there
}

// A triangle of an emitting mesh in world space; v0.w is the cumulative area fraction.
struct EmTri {
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
}

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> nodes: array<Node>;
@group(0) @binding(2) var<storage, read> indices: array<u32>;
@group(0) @binding(3) var<storage, read> objects: array<Object>;
@group(0) @binding(4) var<storage, read> tris: array<Tri>;
@group(0) @binding(5) var<storage, read> materials: array<Material>;
@group(0) @binding(6) var<storage, read> lights: array<Light>;
@group(0) @binding(7) var<storage, read> emtris: array<EmTri>;
@group(0) @binding(8) var<storage, read_write> accum: array<vec4<f32>>;
// Per pixel: the counts, the sums of the auxiliary images (FirstHit: the first
// non-specular surface's albedo and shading normal, the first hit's distance) over its
// finite samples, for denoisers, and adaptive sampling's state (kernel.rs,
// Kernel::accumulator; film.rs, PixelState).
struct PixelStats {
    rays: u32,
    non_finite: u32,
    depth: f32,
    samples: u32,      // samples taken (the dropped non-finite ones too)
    albedo: vec4<f32>, // w: the sum of the samples' luminance
    normal: vec4<f32>, // w: the sum of its squares
    converged: u32,    // 1: adaptive sampling stopped the pixel
    pad0: u32,
    pad1: u32,
    pad2: u32,
}
@group(0) @binding(9) var<storage, read_write> stats: array<PixelStats>;
// 32-bit words (floats as their bits) of what has no fixed size: the environment map and its
// sampling tables (a header at word 0, flatten.rs' ENV_HEADER), rough plastics' coat tables,
// image textures and their descriptors, meshes' vertex colours, textured emitters' uvs. One
// buffer for all of them keeps the kernel within 10 storage buffers.
@group(0) @binding(10) var<storage, read> data: array<u32>;

const NONE: u32 = 0xffffffffu;
const PI: f32 = 3.14159265358979323846;
const INV_PI: f32 = 0.31830988618379067154;
const COS_EPS: f32 = 1e-6;
const RR_DEPTH: u32 = 5u;
// The traversal stack: one pending sibling per level and the two children of the current
// node, so a tree of L levels needs L entries; the core's builder makes at most
// MAX_DEPTH + 1 = 65 levels (bvh.rs STACK, which a test checks this equals).
const STACK: u32 = 65u;
const MIN_POSITIVE: f32 = 1.17549435e-38;

fn inf() -> f32 {
    // From a variable, not a literal: an infinite constant expression is a shader-creation
    // error in WGSL, which the browser's compiler (Tint) enforces and naga does not.
    var bits = 0x7f800000u;
    return bitcast<f32>(bits);
}

fn is_finite_f(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

fn is_finite3(v: vec3<f32>) -> bool {
    return is_finite_f(v.x) && is_finite_f(v.y) && is_finite_f(v.z);
}

fn max3(v: vec3<f32>) -> f32 {
    return max(v.x, max(v.y, v.z));
}

fn df(i: u32) -> f32 {
    return bitcast<f32>(data[i]);
}

fn dv3(i: u32) -> vec3<f32> {
    return vec3<f32>(df(i), df(i + 1u), df(i + 2u));
}

// ---------------------------------------------------------------------------------------
// Random numbers: the CPU's samplers (crates/glint-core/src/sampling/sampler.rs, rng.rs),
// value for value: the padded Owen-scrambled Sobol sampler (P.misc.z 0) or the independent
// PCG32 one (1), seeded by (seed, pixel, sample index), one dimension per draw. Their 64-bit
// hashes run on (lo, hi) pairs of u32 (integer arithmetic is exact, so the values are the
// CPU's bit for bit).
// ---------------------------------------------------------------------------------------

fn mul32_wide(x: u32, y: u32) -> vec2<u32> {
    let x0 = x & 0xffffu;
    let x1 = x >> 16u;
    let y0 = y & 0xffffu;
    let y1 = y >> 16u;
    let p00 = x0 * y0;
    let p01 = x0 * y1;
    let p10 = x1 * y0;
    let p11 = x1 * y1;
    let mid = (p00 >> 16u) + (p01 & 0xffffu) + (p10 & 0xffffu);
    return vec2<u32>((p00 & 0xffffu) | (mid << 16u), p11 + (p01 >> 16u) + (p10 >> 16u) + (mid >> 16u));
}

// a * b mod 2^64.
fn mul64(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    let p = mul32_wide(a.x, b.x);
    return vec2<u32>(p.x, p.y + a.x * b.y + a.y * b.x);
}

fn add64(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    let lo = a.x + b.x;
    return vec2<u32>(lo, a.y + b.y + select(0u, 1u, lo < a.x));
}

// a >> k for 0 < k < 32.
fn shr64(a: vec2<u32>, k: u32) -> vec2<u32> {
    return vec2<u32>((a.x >> k) | (a.y << (32u - k)), a.y >> k);
}

// SplitMix64's finaliser (sampling/rng.rs, mix64).
fn mix64(z_in: vec2<u32>) -> vec2<u32> {
    var z = add64(z_in, vec2<u32>(0x7f4a7c15u, 0x9e3779b9u));
    z = mul64(z ^ shr64(z, 30u), vec2<u32>(0x1ce4e5b9u, 0xbf58476du));
    z = mul64(z ^ shr64(z, 27u), vec2<u32>(0x133111ebu, 0x94d049bbu));
    return z ^ shr64(z, 31u);
}

var<private> pixel_hash: vec2<u32>;
var<private> reversed_index: u32;
var<private> dimension: u32;
var<private> pcg_state: vec2<u32>;
var<private> pcg_inc: vec2<u32>;

// PCG32's step (Rng::next_u32): the state advances by the 64-bit LCG, the output is the
// xorshifted high bits rotated.
fn pcg_next() -> u32 {
    let old = pcg_state;
    pcg_state = add64(mul64(old, vec2<u32>(0x4c957f2du, 0x5851f42du)), pcg_inc);
    let xs = shr64(shr64(old, 18u) ^ old, 27u).x;
    let rot = old.y >> 27u;
    return (xs >> rot) | (xs << ((32u - rot) & 31u));
}

// PixelSampler::new(kind, seed, pixel, index).
fn sampler_start(pixel: u32, index: u32) {
    let seed = vec2<u32>(P.seeds.x, P.seeds.y);
    pixel_hash = mix64(seed ^ mix64(vec2<u32>(pixel, 0u) ^ vec2<u32>(0x4c957f2du, 0x5851f42du)));
    reversed_index = reverseBits(index);
    dimension = 0u;
    if P.misc.z == 1u {
        // Rng::new(pixel_hash, index).
        let m = mix64(vec2<u32>(index, 0u));
        pcg_inc = vec2<u32>((m.x << 1u) | 1u, (m.y << 1u) | (m.x >> 31u));
        pcg_state = vec2<u32>(0u);
        _ = pcg_next();
        pcg_state = add64(pcg_state, mix64(pixel_hash));
        _ = pcg_next();
    }
}

// The nested (Owen) scramble in bit-reversed order (sampler.rs, nested).
fn nested(x_in: u32, seed: u32) -> u32 {
    var x = x_in;
    x ^= x * 0x3d20adeau;
    x += seed;
    x *= (seed >> 16u) | 1u;
    x ^= x * 0x05526c56u;
    x ^= x * 0x53a22864u;
    return x;
}

// Sobol dimension 1 of the index, bit-reversed (sampler.rs, sobol_dim1_reversed).
fn sobol_dim1_reversed(index: u32) -> u32 {
    var x = index;
    x ^= (x >> 1u) & 0x55555555u;
    x ^= (x >> 2u) & 0x33333333u;
    x ^= (x >> 4u) & 0x0f0f0f0fu;
    x ^= (x >> 8u) & 0x00ff00ffu;
    x ^= x >> 16u;
    return x;
}

fn to_unit(x: u32) -> f32 {
    // 24 bits: every value is exact in f32 and below 1.
    return f32(x >> 8u) * (1.0 / 16777216.0);
}

// The next dimension's scrambled Sobol point (PixelSampler::next_sobol): the dimension's
// seeds from (pixel hash, dimension), the shuffled index, its two scrambled coordinates.
fn sobol_next() -> vec2<f32> {
    let d = dimension;
    dimension += 1u;
    let h1 = mix64(pixel_hash ^ mul64(vec2<u32>(d + 1u, 0u), vec2<u32>(0x7f4a7c15u, 0x9e3779b9u)));
    let h2 = mix64(h1 ^ vec2<u32>(0xd192ed03u, 0xd1b54a32u));
    let i = reverseBits(nested(reversed_index, h1.x));
    let x = reverseBits(nested(i, h1.y));
    let y = reverseBits(nested(sobol_dim1_reversed(i), h2.x));
    return vec2<f32>(to_unit(x), to_unit(y));
}

fn next_1d() -> f32 {
    if P.misc.z == 1u {
        return to_unit(pcg_next());
    }
    return sobol_next().x;
}

fn next_2d() -> vec2<f32> {
    if P.misc.z == 1u {
        let a = to_unit(pcg_next());
        let b = to_unit(pcg_next());
        return vec2<f32>(a, b);
    }
    return sobol_next();
}

// ---------------------------------------------------------------------------------------
// Warps and frames (crates/glint-core/src/sampling/warps.rs, math.rs)
// ---------------------------------------------------------------------------------------

fn concentric_disk(u: vec2<f32>) -> vec2<f32> {
    let a = 2.0 * u.x - 1.0;
    let b = 2.0 * u.y - 1.0;
    if a == 0.0 && b == 0.0 {
        return vec2<f32>(0.0, 0.0);
    }
    var r: f32;
    var phi: f32;
    if abs(a) > abs(b) {
        r = a;
        phi = 0.25 * PI * (b / a);
    } else {
        r = b;
        phi = 0.5 * PI - 0.25 * PI * (a / b);
    }
    return vec2<f32>(r * cos(phi), r * sin(phi));
}

fn cosine_hemisphere(u: vec2<f32>) -> vec3<f32> {
    let d = concentric_disk(u);
    return vec3<f32>(d.x, d.y, sqrt(max(1.0 - d.x * d.x - d.y * d.y, 0.0)));
}

fn sample_sphere(u: vec2<f32>) -> vec3<f32> {
    let z = 1.0 - 2.0 * u.x;
    let r = sqrt(max(1.0 - z * z, 0.0));
    let phi = 2.0 * PI * u.y;
    return vec3<f32>(r * cos(phi), r * sin(phi), z);
}

struct Basis {
    s: vec3<f32>,
    t: vec3<f32>,
    n: vec3<f32>,
}

fn basis(n: vec3<f32>) -> Basis {
    let sign = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let s = vec3<f32>(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let t = vec3<f32>(b, sign + n.y * n.y * a, -n.y);
    return Basis(s, t, n);
}

fn to_local(f: Basis, v: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(v, f.s), dot(v, f.t), dot(v, f.n));
}

fn to_world(f: Basis, v: vec3<f32>) -> vec3<f32> {
    return f.s * v.x + f.t * v.y + f.n * v.z;
}

fn sample_cone(axis: vec3<f32>, one_minus_cos_max: f32, u: vec2<f32>) -> vec3<f32> {
    let omc = u.x * one_minus_cos_max;
    let cos_t = 1.0 - omc;
    let sin_t = sqrt(max(omc * (2.0 - omc), 0.0));
    let phi = 2.0 * PI * u.y;
    let f = basis(axis);
    return normalize(f.s * (sin_t * cos(phi)) + f.t * (sin_t * sin(phi)) + axis * cos_t);
}

fn power_heuristic(a: f32, b: f32) -> f32 {
    if !is_finite_f(a) {
        return 1.0;
    }
    let a2 = a * a;
    let b2 = b * b;
    if a2 + b2 > 0.0 && is_finite_f(a2 + b2) {
        return a2 / (a2 + b2);
    }
    return select(0.0, 1.0, a > 0.0);
}

// ---------------------------------------------------------------------------------------
// Intersection (crates/glint-core/src/geometry/shape.rs; triangles: Moeller-Trumbore)
// ---------------------------------------------------------------------------------------

struct PrimHit {
    found: bool,
    t: f32,
    prim: u32,
    b1: f32,
    b2: f32,
}

fn no_hit() -> PrimHit {
    return PrimHit(false, 0.0, 0u, 0.0, 0.0);
}

fn xform_point(m: array<vec4<f32>, 3>, p: vec3<f32>) -> vec3<f32> {
    let q = vec4<f32>(p, 1.0);
    return vec3<f32>(dot(m[0], q), dot(m[1], q), dot(m[2], q));
}

fn xform_vector(m: array<vec4<f32>, 3>, v: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(m[0].xyz, v), dot(m[1].xyz, v), dot(m[2].xyz, v));
}

fn hit_sphere(c: vec3<f32>, r: f32, o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max: f32) -> PrimHit {
    // Haines et al. (Ray Tracing Gems ch. 7), as Sphere::quadratic.
    let m = o - c;
    let a = dot(d, d);
    let half_b = dot(d, m);
    let cc = dot(m, m) - r * r;
    let l = m - (half_b / a) * d;
    let quarter_disc = a * (r * r - dot(l, l));
    if !(quarter_disc >= 0.0 && a > 0.0) {
        return no_hit();
    }
    let sq = sqrt(quarter_disc);
    let q = -(half_b + select(-sq, sq, half_b >= 0.0));
    var t0 = 0.0;
    var t1 = 0.0;
    if q != 0.0 {
        let x = cc / q;
        let y = q / a;
        t0 = min(x, y);
        t1 = max(x, y);
    }
    if t0 >= t_min && t0 <= t_max {
        return PrimHit(true, t0, 0u, 0.0, 0.0);
    }
    if t1 >= t_min && t1 <= t_max {
        return PrimHit(true, t1, 0u, 0.0, 0.0);
    }
    return no_hit();
}

fn hit_quad(corner: vec3<f32>, u: vec3<f32>, v: vec3<f32>, o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max: f32) -> PrimHit {
    let nv = cross(u, v);
    let nn = dot(nv, nv);
    let n = nv / sqrt(nn);
    let w = nv / nn;
    let denom = dot(n, d);
    if denom == 0.0 {
        return no_hit();
    }
    let t = dot(n, corner - o) / denom;
    if !(t >= t_min && t <= t_max) {
        return no_hit();
    }
    let hp = o + t * d - corner;
    let alpha = dot(w, cross(hp, v));
    let beta = dot(w, cross(u, hp));
    if !(alpha >= 0.0 && alpha <= 1.0 && beta >= 0.0 && beta <= 1.0) {
        return no_hit();
    }
    return PrimHit(true, t, 0u, alpha, beta);
}

fn hit_plane(p: vec3<f32>, n: vec3<f32>, o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max: f32) -> PrimHit {
    let denom = dot(n, d);
    if denom == 0.0 {
        return no_hit();
    }
    let t = dot(n, p - o) / denom;
    if !(t >= t_min && t <= t_max) {
        return no_hit();
    }
    return PrimHit(true, t, 0u, 0.0, 0.0);
}

fn hit_triangle(i: u32, o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max: f32, cull: bool) -> PrimHit {
    let tri = tris[i];
    let e1 = tri.v1.xyz - tri.v0.xyz;
    let e2 = tri.v2.xyz - tri.v0.xyz;
    let p = cross(d, e2);
    let det = dot(e1, p);
    // det = -d . (e1 x e2): positive when the ray meets the front (counter-clockwise) face.
    // Culling meshes (glTF single-sided) let rays through the back, as intersect_tri4_sided.
    if det == 0.0 || (cull && det < 0.0) {
        return no_hit();
    }
    let inv = 1.0 / det;
    let s = o - tri.v0.xyz;
    let b1 = dot(s, p) * inv;
    if !(b1 >= 0.0 && b1 <= 1.0) {
        return no_hit();
    }
    let q = cross(s, e1);
    let b2 = dot(d, q) * inv;
    if !(b2 >= 0.0 && b1 + b2 <= 1.0) {
        return no_hit();
    }
    let t = dot(e2, q) * inv;
    if !(t >= t_min && t <= t_max) {
        return no_hit();
    }
    return PrimHit(true, t, i, b1, b2);
}

// Slab test: the entry distance, or infinity on a miss.
fn hit_box(lo: vec3<f32>, hi: vec3<f32>, o: vec3<f32>, inv_d: vec3<f32>, t_min: f32, t_max: f32) -> f32 {
    let a = (lo - o) * inv_d;
    let b = (hi - o) * inv_d;
    let t0 = max(max3(min(a, b)), t_min);
    let t1 = min(min(max(a.x, b.x), min(max(a.y, b.y), max(a.z, b.z))), t_max);
    // Padded by a few ulps: a flat box (a quad, a triangle in an axis plane) has t0 == t1.
    return select(inf(), t0, t0 <= t1 * 1.00000024 + 1e-30);
}

fn safe_inverse(d: vec3<f32>) -> vec3<f32> {
    // 1/0 is not defined in WGSL: a tiny component stands in for zero (the slab then spans
    // +-1e30, which no scene reaches).
    let tiny = vec3<f32>(1e-30);
    let s = select(-tiny, tiny, d >= vec3<f32>(0.0));
    let dd = select(d, s, abs(d) < tiny);
    return 1.0 / dd;
}

// The nearest triangle of a mesh's BVH (or any one, for shadow rays), in local space.
fn hit_mesh(root: u32, o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max_in: f32, any_hit: bool, cull: bool) -> PrimHit {
    var best = no_hit();
    var t_max = t_max_in;
    let inv_d = safe_inverse(d);
    var stack: array<u32, STACK>;
    var sp = 0u;
    if hit_box(nodes[root].lo, nodes[root].hi, o, inv_d, t_min, t_max) == inf() {
        return best;
    }
    stack[0] = root;
    sp = 1u;
    while sp > 0u {
        sp -= 1u;
        let n = nodes[stack[sp]];
        if n.count > 0u {
            for (var k = n.a; k < n.a + n.count; k++) {
                let h = hit_triangle(k, o, d, t_min, t_max, cull);
                if h.found {
                    best = h;
                    t_max = h.t;
                    if any_hit {
                        return best;
                    }
                }
            }
            continue;
        }
        let ta = hit_box(nodes[n.a].lo, nodes[n.a].hi, o, inv_d, t_min, t_max);
        let tb = hit_box(nodes[n.a + 1u].lo, nodes[n.a + 1u].hi, o, inv_d, t_min, t_max);
        // The nearer child on top of the stack, so that it is visited first.
        let near_first = ta <= tb;
        let far_t = select(ta, tb, near_first);
        let near_t = select(tb, ta, near_first);
        let far_i = select(n.a, n.a + 1u, near_first);
        let near_i = select(n.a + 1u, n.a, near_first);
        if far_t != inf() && sp < STACK {
            stack[sp] = far_i;
            sp += 1u;
        }
        if near_t != inf() && sp < STACK {
            stack[sp] = near_i;
            sp += 1u;
        }
    }
    return best;
}

fn hit_object(i: u32, o_w: vec3<f32>, d_w: vec3<f32>, t_min: f32, t_max: f32, any_hit: bool) -> PrimHit {
    let ob = objects[i];
    // Local ray: the direction is not renormalised, so t is the same in both spaces.
    let o = xform_point(ob.w2l, o_w);
    let d = xform_vector(ob.w2l, d_w);
    switch ob.kind {
        case 0u: {
            return hit_sphere(ob.p0.xyz, ob.p0.w, o, d, t_min, t_max);
        }
        case 1u: {
            return hit_quad(ob.p0.xyz, ob.p1.xyz, ob.p2.xyz, o, d, t_min, t_max);
        }
        case 2u: {
            return hit_plane(ob.p0.xyz, ob.p1.xyz, o, d, t_min, t_max);
        }
        default: {
            return hit_mesh(ob.root, o, d, t_min, t_max, any_hit, (ob.flags & 16u) != 0u);
        }
    }
}

struct SceneHit {
    found: bool,
    object: u32,
    h: PrimHit,
}

// Among hits at the same t the object with the higher id wins (as the CPU's tree does).
fn better(h: PrimHit, object: u32, best: SceneHit) -> bool {
    return !best.found || h.t < best.h.t || object > best.object;
}

// The closest hit (any_hit false) or any hit except on object `ignore` (shadow rays).
fn trace(o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max_in: f32, any_hit: bool, ignore: u32) -> SceneHit {
    var best = SceneHit(false, NONE, no_hit());
    var t_max = t_max_in;
    let first_unbounded = P.misc.x;
    for (var k = 0u; k < P.seeds.w; k++) {
        let i = indices[first_unbounded + k];
        if i == ignore {
            continue;
        }
        let h = hit_object(i, o, d, t_min, t_max, any_hit);
        if h.found && better(h, i, best) {
            best = SceneHit(true, i, h);
            t_max = h.t;
            if any_hit {
                return best;
            }
        }
    }
    if P.opts.w == 0u {
        return best;
    }
    let inv_d = safe_inverse(d);
    var stack: array<u32, STACK>;
    var sp = 0u;
    if hit_box(nodes[0].lo, nodes[0].hi, o, inv_d, t_min, t_max) == inf() {
        return best;
    }
    stack[0] = 0u;
    sp = 1u;
    while sp > 0u {
        sp -= 1u;
        let n = nodes[stack[sp]];
        if hit_box(n.lo, n.hi, o, inv_d, t_min, t_max) == inf() {
            continue;
        }
        if n.count > 0u {
            for (var k = n.a; k < n.a + n.count; k++) {
                let i = indices[k];
                if i == ignore {
                    continue;
                }
                let h = hit_object(i, o, d, t_min, t_max, any_hit);
                if h.found && better(h, i, best) {
                    best = SceneHit(true, i, h);
                    t_max = h.t;
                    if any_hit {
                        return best;
                    }
                }
            }
            continue;
        }
        let ta = hit_box(nodes[n.a].lo, nodes[n.a].hi, o, inv_d, t_min, t_max);
        let tb = hit_box(nodes[n.a + 1u].lo, nodes[n.a + 1u].hi, o, inv_d, t_min, t_max);
        let near_first = ta <= tb;
        let far_t = select(ta, tb, near_first);
        let near_t = select(tb, ta, near_first);
        let far_i = select(n.a, n.a + 1u, near_first);
        let near_i = select(n.a + 1u, n.a, near_first);
        if far_t != inf() && sp < STACK {
            stack[sp] = far_i;
            sp += 1u;
        }
        if near_t != inf() && sp < STACK {
            stack[sp] = near_i;
            sp += 1u;
        }
    }
    return best;
}

// ---------------------------------------------------------------------------------------
// The surface at a hit (world space)
// ---------------------------------------------------------------------------------------

struct Surface {
    point: vec3<f32>,
    shading_point: vec3<f32>,
    normal: vec3<f32>,
    shading_normal: vec3<f32>,
    // The shape's surface coordinates, as the CPU's shapes report them (textures read them).
    uv: vec2<f32>,
    // Meshes with uvs: the uv gradient (normal maps); zero elsewhere.
    dpdu: vec3<f32>,
    dpdv: vec3<f32>,
    // A mesh's interpolated vertex colour (SurfaceHit::color); white elsewhere.
    color: vec3<f32>,
}

fn plain_surface(q: vec3<f32>, n: vec3<f32>, uv: vec2<f32>) -> Surface {
    return Surface(q, q, n, n, uv, vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn local_surface(ob: Object, o: vec3<f32>, d: vec3<f32>, h: PrimHit) -> Surface {
    switch ob.kind {
        case 0u: {
            let p = o + h.t * d;
            let dir = p - ob.p0.xyz;
            let len = length(dir);
            let n = select(vec3<f32>(0.0, 1.0, 0.0), dir / len, len > 0.0);
            // Re-projected onto the sphere, as Sphere::surface_at.
            let q = ob.p0.xyz + n * ob.p0.w;
            let phi = atan2(n.z, n.x) + PI;
            let theta = acos(clamp(n.y, -1.0, 1.0));
            var s = plain_surface(q, n, vec2<f32>(phi, theta) * ob.p0.w);
            // The uv gradient of Sphere::surface_at (zero at the poles).
            let sin_theta = sqrt(n.x * n.x + n.z * n.z);
            if sin_theta > 0.0 {
                s.dpdu = vec3<f32>(-n.z, 0.0, n.x);
                s.dpdv = vec3<f32>(n.y * n.x / sin_theta, -sin_theta, n.y * n.z / sin_theta);
            }
            return s;
        }
        case 1u: {
            let q = ob.p0.xyz + h.b1 * ob.p1.xyz + h.b2 * ob.p2.xyz;
            let n = normalize(cross(ob.p1.xyz, ob.p2.xyz));
            let lu = length(ob.p1.xyz);
            let lv = length(ob.p2.xyz);
            var s = plain_surface(q, n, vec2<f32>(h.b1 * lu, h.b2 * lv));
            s.dpdu = ob.p1.xyz / lu;
            s.dpdv = ob.p2.xyz / lv;
            return s;
        }
        case 2u: {
            let n = ob.p1.xyz;
            let rel = o + h.t * d - ob.p0.xyz;
            let f = basis(n);
            let uv = vec2<f32>(dot(rel, f.s), dot(rel, f.t));
            let q = ob.p0.xyz + uv.x * f.s + uv.y * f.t;
            var s = plain_surface(q, n, uv);
            s.dpdu = f.s;
            s.dpdv = f.t;
            return s;
        }
        default: {
            return triangle_surface(ob, h);
        }
    }
}

fn triangle_surface(ob: Object, h: PrimHit) -> Surface {
    let tri = tris[h.prim];
    let b0 = 1.0 - h.b1 - h.b2;
    let v0 = tri.v0.xyz;
    let v1 = tri.v1.xyz;
    let v2 = tri.v2.xyz;
    let point = b0 * v0 + h.b1 * v1 + h.b2 * v2;
    let normal = normalize(cross(v1 - v0, v2 - v0));
    var uv = vec2<f32>(h.b1, h.b2);
    var dpdu = vec3<f32>(0.0);
    var dpdv = vec3<f32>(0.0);
    if (ob.flags & 4u) != 0u {
        let ta = vec2<f32>(tri.v0.w, tri.n0.w);
        let tb = vec2<f32>(tri.v1.w, tri.n1.w);
        let tc = vec2<f32>(tri.v2.w, tri.n2.w);
        uv = b0 * ta + h.b1 * tb + h.b2 * tc;
        // TriangleData::surface: solve [e1 e2] = [dpdu dpdv] [duv1 duv2].
        let e1 = v1 - v0;
        let e2 = v2 - v0;
        let d1 = tb - ta;
        let d2 = tc - ta;
        let det = d1.x * d2.y - d1.y * d2.x;
        if abs(det) > 1e-20 && is_finite_f(det) {
            dpdu = (e1 * d2.y - e2 * d1.y) / det;
            dpdv = (e2 * d1.x - e1 * d2.x) / det;
        }
    }
    var color = vec3<f32>(1.0);
    if (ob.flags & 8u) != 0u {
        let c = ob.colors + 9u * (h.prim - ob.first_tri);
        color = b0 * dv3(c) + h.b1 * dv3(c + 3u) + h.b2 * dv3(c + 6u);
    }
    if (ob.flags & 2u) == 0u {
        return Surface(point, point, normal, normal, uv, dpdu, dpdv, color);
    }
    let n = b0 * tri.n0.xyz + h.b1 * tri.n1.xyz + h.b2 * tri.n2.xyz;
    // Hanika's lift of the shading point onto the vertices' tangent planes, as Mesh::surface.
    let lifted = point + b0 * lift(point, v0, tri.n0.xyz, normal) + h.b1 * lift(point, v1, tri.n1.xyz, normal)
        + h.b2 * lift(point, v2, tri.n2.xyz, normal);
    let sp = select(point, lifted, is_finite3(lifted));
    let nl = length(n);
    let ns = select(normal, n / nl, nl > 0.0 && is_finite3(n / nl));
    return Surface(point, sp, normal, ns, uv, dpdu, dpdv, color);
}

fn lift(point: vec3<f32>, v: vec3<f32>, vn_in: vec3<f32>, normal: vec3<f32>) -> vec3<f32> {
    let l = length(vn_in);
    let vn = select(normal, vn_in / l, l > 0.0);
    return -min(dot(point - v, vn), 0.0) * vn;
}

fn surface(object: u32, o_w: vec3<f32>, d_w: vec3<f32>, h: PrimHit) -> Surface {
    let ob = objects[object];
    let o = xform_point(ob.w2l, o_w);
    let d = xform_vector(ob.w2l, d_w);
    let s = local_surface(ob, o, d, h);
    let n = normalize(xform_vector(ob.nrm, s.normal));
    let ns = normalize(xform_vector(ob.nrm, s.shading_normal));
    return Surface(
        xform_point(ob.l2w, s.point),
        xform_point(ob.l2w, s.shading_point),
        n,
        ns,
        s.uv,
        xform_vector(ob.l2w, s.dpdu),
        xform_vector(ob.l2w, s.dpdv),
        s.color,
    );
}

// The material at a surface point, as Material::bsdf: a checker albedo looked up
// (Texture::Checker), the texture slots looked up, the vertex colour applied.
fn material_at(index: u32, uv: vec2<f32>, color: vec3<f32>) -> Material {
    var m = materials[index];
    if m.checker == 1u {
        let i = i32(floor(uv.x / m.k.x)) + i32(floor(uv.y / m.k.x));
        let c = select(m.eta.xyz, m.a.xyz, (i & 1) == 0);
        m.a = vec4<f32>(clamp(c, vec3<f32>(0.0), vec3<f32>(1.0)), m.a.w);
    }
    if m.tex.x != NONE {
        m.a = vec4<f32>(tex_eval(m.tex.x, uv), m.a.w);
    }
    if m.kind == 1u || m.kind == 8u {
        // Diffuse albedo and glTF base colour: times the vertex colour, then clamped.
        m.a = vec4<f32>(clamp(m.a.xyz * color, vec3<f32>(0.0), vec3<f32>(1.0)), m.a.w);
    } else if m.kind == 5u || m.kind == 7u {
        m.a = vec4<f32>(clamp(m.a.xyz, vec3<f32>(0.0), vec3<f32>(1.0)), m.a.w);
    }
    if m.kind == 2u || m.kind == 4u {
        if m.tex.y != NONE {
            // A textured conductor roughness: the lobe is a delta where alpha is below
            // SMOOTH_ALPHA, GGX elsewhere (bsdf/conductor.rs decides per point too).
            let alpha = max(tex_eval(m.tex.y, uv).x, 0.0);
            m.a.w = alpha;
            m.kind = select(4u, 2u, alpha < 1e-4);
        }
    } else if m.kind == 8u {
        if m.tex.y != NONE {
            m.k.y = tex_eval(m.tex.y, uv).x;
        }
        if m.tex.z != NONE {
            m.k.x = tex_eval(m.tex.z, uv).x;
        }
        // Perceptual roughness to GGX alpha, metallic clamped (Material::bsdf).
        let r = clamp(m.k.y, 0.0, 1.0);
        m.k.y = r * r;
        m.k.x = clamp(m.k.x, 0.0, 1.0);
    }
    return m;
}

// ---------------------------------------------------------------------------------------
// Textures (crates/glint-core/src/texture.rs, image_texture.rs), read from `data`
// ---------------------------------------------------------------------------------------

// Wrap::index: 0 repeat, 1 clamp, 2 mirror.
fn wrap_index(i: i32, n: i32, mode: u32) -> i32 {
    if mode == 1u {
        return clamp(i, 0, n - 1);
    }
    if mode == 2u {
        let m = ((i % (2 * n)) + 2 * n) % (2 * n);
        return select(m, 2 * n - 1 - m, m >= n);
    }
    return ((i % n) + n) % n;
}

// An image at data[img]: width, height, wrap along u, wrap along v, layout (flatten.rs,
// Data::image), then its texels, row 0 the top of the image. Layout 1 (palettised): 4 x 256
// palette words (channel c's at 256 c), then one word per texel holding channel c's index
// in byte c; layout 0: RGBA floats, 4 words a texel. Both give the CPU's texel bit for bit.
fn image_texel(img: u32, x: i32, y: i32) -> vec4<f32> {
    let w = i32(data[img]);
    let h = i32(data[img + 1u]);
    let c = wrap_index(x, w, data[img + 2u]);
    let r = wrap_index(y, h, data[img + 3u]);
    let t = u32(r * w + c);
    if data[img + 4u] == 1u {
        let p = img + 5u;
        var q = data[p + 1024u + t];
        if P.misc.y == 5u {
            // bug::PALETTE: the indices' bytes read in reverse order.
            q = (q >> 24u) | ((q >> 8u) & 0xff00u) | ((q << 8u) & 0xff0000u) | (q << 24u);
        }
        return vec4<f32>(
            df(p + (q & 255u)),
            df(p + 256u + ((q >> 8u) & 255u)),
            df(p + 512u + ((q >> 16u) & 255u)),
            df(p + 768u + (q >> 24u)),
        );
    }
    let o = img + 5u + 4u * t;
    return vec4<f32>(df(o), df(o + 1u), df(o + 2u), df(o + 3u));
}

// ImageTexture::eval: bilinear, texel (c, r)'s centre at uv ((c + 0.5) / w, 1 - (r + 0.5) / h).
// In f32 (the CPU's f64 keeps sub-texel positions at huge tiling coordinates; for uvs within
// a few tiles f32 is within 1e-4 texel of it).
fn image_eval(img: u32, uv_in: vec2<f32>) -> vec4<f32> {
    var uv = select(vec2<f32>(0.0), uv_in, vec2<bool>(is_finite_f(uv_in.x), is_finite_f(uv_in.y)));
    if P.misc.y == 3u {
        uv.y = 1.0 - uv.y;
    }
    let x = uv.x * f32(data[img]) - 0.5;
    let y = (1.0 - uv.y) * f32(data[img + 1u]) - 0.5;
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    let xi = i32(clamp(x0, -1e9, 1e9));
    let yi = i32(clamp(y0, -1e9, 1e9));
    let top = image_texel(img, xi, yi) * (1.0 - fx) + image_texel(img, xi + 1, yi) * fx;
    let bottom = image_texel(img, xi, yi + 1) * (1.0 - fx) + image_texel(img, xi + 1, yi + 1) * fx;
    return top * (1.0 - fy) + bottom * fy;
}

// Texture::eval for a descriptor at data[t]: kind 0 an image (its offset, the channel or 4
// for RGB, the factor), kind 1 a checker (a, b, scale).
fn tex_eval(t: u32, uv: vec2<f32>) -> vec3<f32> {
    if data[t] == 1u {
        let scale = df(t + 7u);
        let i = i32(floor(uv.x / scale)) + i32(floor(uv.y / scale));
        return select(dv3(t + 4u), dv3(t + 1u), (i & 1) == 0);
    }
    let v = image_eval(data[t + 1u], uv);
    let ch = data[t + 2u];
    let f = dv3(t + 3u);
    if ch < 4u {
        return f * v[ch];
    }
    return f * v.xyz;
}

// NormalMap::perturb: the map's vector in the frame (T, B, N) of the uv gradient; n itself
// where there is no usable frame.
fn normal_mapped(m: Material, uv: vec2<f32>, n: vec3<f32>, dpdu: vec3<f32>, dpdv: vec3<f32>) -> vec3<f32> {
    let tv = dpdu - n * dot(n, dpdu);
    let tl = length(tv);
    if !(tl > 0.0 && is_finite_f(tl)) {
        return n;
    }
    let t = tv / tl;
    var b = cross(n, t);
    if dot(b, dpdv) < 0.0 {
        b = -b;
    }
    let c = image_eval(m.tex.w, uv).xyz * 2.0 - vec3<f32>(1.0);
    let scale = m.k.w;
    let v = t * (c.x * scale) + b * (c.y * scale) + n * c.z;
    let vl = length(v);
    if !(vl > 0.0 && is_finite_f(vl)) || !is_finite3(v / vl) {
        return n;
    }
    return v / vl;
}

// ---------------------------------------------------------------------------------------
// Sky (crates/glint-core/src/sky.rs): 0 constant, 1 gradient, 2 gradient with a sun disc
// ---------------------------------------------------------------------------------------

fn in_sun(d: vec3<f32>) -> bool {
    return 1.0 - dot(d, P.sun_d.xyz) <= P.sun_d.w;
}

fn sky_radiance(d_in: vec3<f32>) -> vec3<f32> {
    if P.opts.y == 0u {
        return P.sky_a.xyz;
    }
    if P.opts.y == 3u {
        // Sky::radiance: the map's eval of (map_from_world * dir).normalize_or_zero().
        let v = env_rotate(ENV_MAP_FROM_WORLD, d_in);
        let l = length(v);
        return env_eval(select(vec3<f32>(0.0), v / l, l > 0.0 && is_finite_f(l)));
    }
    let d = normalize(d_in);
    if P.opts.y == 2u && in_sun(d) {
        return P.sun_l.xyz;
    }
    if d.y >= 0.0 {
        return mix(P.sky_a.xyz, P.sky_b.xyz, sqrt(d.y));
    }
    return P.sky_c.xyz;
}

// Sky::pdf: uniform over the sphere (zero for a black sky, whose pick probability P.fopts.w
// is zero too); with a sun, a mixture of its cone (probability P.sun_l.w) and the sphere.
fn sky_pdf(d: vec3<f32>) -> f32 {
    if P.opts.y == 3u {
        return env_pdf(env_rotate(ENV_MAP_FROM_WORLD, d));
    }
    if P.opts.y == 2u {
        let p = P.sun_l.w;
        let cone = select(0.0, p / (2.0 * PI * P.sun_d.w), in_sun(d));
        return cone + (1.0 - p) / (4.0 * PI);
    }
    return select(0.0, 1.0 / (4.0 * PI), P.fopts.w > 0.0);
}

// Sky::sample's direction: u.x picks the sun's cone or the sphere and is reused inside.
fn sky_sample(u: vec2<f32>) -> vec3<f32> {
    if P.opts.y == 2u {
        let p = P.sun_l.w;
        if u.x < p {
            return sample_cone(P.sun_d.xyz, P.sun_d.w, vec2<f32>(min(u.x / p, 1.0), u.y));
        }
        return sample_sphere(vec2<f32>(min((u.x - p) / (1.0 - p), 1.0), u.y));
    }
    return sample_sphere(u);
}


// ---------------------------------------------------------------------------------------
// Environment map (crates/glint-core/src/envmap.rs, sky kind 3): Mitsuba's equirectangular
// convention, bilinear, sampled by the core's own tables (its Distribution2D's cdfs rounded
// to f32, its per-cell solid-angle densities), read from `data`.
// ---------------------------------------------------------------------------------------

// Words of the header at data[0] (flatten.rs, flatten_envmap).
const ENV_W: u32 = 0u;
const ENV_H: u32 = 1u;
const ENV_SCALE: u32 = 2u;
const ENV_BLACK: u32 = 3u;
const ENV_TEXELS: u32 = 4u;
const ENV_MARGINAL: u32 = 5u;
const ENV_CONDITIONAL: u32 = 6u;
const ENV_CELL_PDF: u32 = 7u;
const ENV_ROW_COS: u32 = 8u;
const ENV_MAP_FROM_WORLD: u32 = 9u;
const ENV_WORLD_FROM_MAP: u32 = 18u;

fn env_rotate(rows: u32, v: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(dv3(rows), v), dot(dv3(rows + 3u), v), dot(dv3(rows + 6u), v));
}

// EnvMap::direction_to_uv: u in (-0.5, 0.5], v in [0, 1].
fn env_uv(d: vec3<f32>) -> vec2<f32> {
    let u = atan2(d.x, -d.z) * (0.5 * INV_PI);
    let theta = atan2(sqrt(d.x * d.x + d.z * d.z), d.y);
    return vec2<f32>(u, theta * INV_PI);
}

// EnvMap::shifted_u: Mitsuba's half-texel shift, wrapped into [0, 1).
fn env_shifted_u(u: f32, w: u32) -> f32 {
    var x = u - 0.5 / f32(w);
    x -= floor(x);
    return select(x, 0.0, x >= 1.0);
}

fn env_texel(r: u32, c: u32) -> vec3<f32> {
    return dv3(data[ENV_TEXELS] + 3u * (r * data[ENV_W] + c));
}

// EnvMap::eval (the map's frame).
fn env_eval(d: vec3<f32>) -> vec3<f32> {
    if !is_finite3(d) {
        return vec3<f32>(0.0);
    }
    let w = data[ENV_W];
    let h = data[ENV_H];
    let uv = env_uv(d);
    let x = env_shifted_u(uv.x, w) * f32(w);
    let y = clamp(uv.y, 0.0, 1.0) * f32(h - 1u);
    let px = min(u32(x), w - 1u);
    let py = min(u32(y), h - 2u);
    let fx = x - f32(px);
    let fy = y - f32(py);
    let px1 = (px + 1u) % w;
    let top = env_texel(py, px) * (1.0 - fx) + env_texel(py, px1) * fx;
    let bottom = env_texel(py + 1u, px) * (1.0 - fx) + env_texel(py + 1u, px1) * fx;
    return (top * (1.0 - fy) + bottom * fy) * df(ENV_SCALE);
}

// EnvMap::pdf (the map's frame): the density of the cell holding d.
fn env_pdf(d: vec3<f32>) -> f32 {
    if data[ENV_BLACK] != 0u || !is_finite3(d) {
        return 0.0;
    }
    let w = data[ENV_W];
    let cells_v = data[ENV_H] - 1u;
    let uv = env_uv(d);
    let cx = min(u32(env_shifted_u(uv.x, w) * f32(w)), w - 1u);
    let cy = min(u32(clamp(uv.y, 0.0, 1.0) * f32(cells_v)), cells_v - 1u);
    return df(data[ENV_CELL_PDF] + cy * w + cx);
}

struct Bin {
    i: u32,
    t: f32,
}

// Distribution1D::sample_continuous over the n + 1 cdf entries at data[off]: the bin (the
// last entry <= u, never a zero-width bin) and the position t in [0, 1] within it.
fn sample_cdf(off: u32, n: u32, u: f32) -> Bin {
    var lo = 0u;
    var hi = n + 1u;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if df(off + mid) <= u {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    let i = min(max(lo, 1u) - 1u, n - 1u);
    let c0 = df(off + i);
    let width = df(off + i + 1u) - c0;
    let t = select(0.0, clamp((u - c0) / width, 0.0, 1.0), width > 0.0);
    return Bin(i, t);
}

struct EnvDraw {
    dir: vec3<f32>,
    radiance: vec3<f32>,
    pdf: f32,
}

// EnvMap::sample, turned into the world (Sky::sample): the row from u.y, the column from
// u.x; cos(theta) and phi uniform within the cell; the cell's density.
fn env_sample(u: vec2<f32>) -> EnvDraw {
    let w = data[ENV_W];
    let cells_v = data[ENV_H] - 1u;
    let row = sample_cdf(data[ENV_MARGINAL], cells_v, u.y);
    let col = sample_cdf(data[ENV_CONDITIONAL] + row.i * (w + 1u), w, u.x);
    let c0 = df(data[ENV_ROW_COS] + row.i);
    let c1 = df(data[ENV_ROW_COS] + row.i + 1u);
    let cos_t = c0 + row.t * (c1 - c0);
    let sin_t = sqrt(max((1.0 - cos_t) * (1.0 + cos_t), 0.0));
    let x = (f32(col.i) + col.t) / f32(w);
    let phi = 2.0 * PI * (x + 0.5 / f32(w));
    let d = vec3<f32>(sin(phi) * sin_t, cos_t, -cos(phi) * sin_t);
    var pdf = df(data[ENV_CELL_PDF] + row.i * w + col.i);
    if data[ENV_BLACK] != 0u {
        pdf = 0.0;
    }
    if P.misc.y == 1u {
        pdf *= 1.3;
    }
    return EnvDraw(env_rotate(ENV_WORLD_FROM_MAP, d), env_eval(d), pdf);
}

// ---------------------------------------------------------------------------------------
// BSDFs (crates/glint-core/src/bsdf): local frame, +Z the shading normal
// ---------------------------------------------------------------------------------------

struct BsdfSample {
    ok: bool,
    wi: vec3<f32>,
    weight: vec3<f32>,
    pdf: f32,
    delta: bool,
    eta: f32,
}

fn no_sample() -> BsdfSample {
    return BsdfSample(false, vec3<f32>(0.0), vec3<f32>(0.0), 0.0, false, 1.0);
}

fn fresnel_dielectric(cos_in: f32, eta_in: f32) -> f32 {
    var cos_i = cos_in;
    var eta = eta_in;
    if cos_i < 0.0 {
        cos_i = -cos_i;
        eta = 1.0 / eta;
    }
    cos_i = clamp(cos_i, 0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = sqrt(1.0 - sin2_t);
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return 0.5 * (r_parl * r_parl + r_perp * r_perp);
}

fn c_mul(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

fn c_div(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let d = dot(b, b);
    return vec2<f32>(a.x * b.x + a.y * b.y, a.y * b.x - a.x * b.y) / d;
}

fn c_sqrt(z: vec2<f32>) -> vec2<f32> {
    let r = length(z);
    let re = sqrt(max(0.5 * (r + z.x), 0.0));
    let im = sqrt(max(0.5 * (r - z.x), 0.0));
    return vec2<f32>(re, select(im, -im, z.y < 0.0));
}

// Fresnel reflectance of a conductor of complex IOR eta + i k (fresnel.rs, fr_complex, in f32).
fn fr_complex(cos_in: f32, eta: f32, k: f32) -> f32 {
    let c = clamp(cos_in, 0.0, 1.0);
    let e = vec2<f32>(eta, k);
    if dot(e, e) == 0.0 {
        return 1.0;
    }
    let sin2_t = c_div(vec2<f32>(1.0 - c * c, 0.0), c_mul(e, e));
    let cos_t = c_sqrt(vec2<f32>(1.0, 0.0) - sin2_t);
    let ec = e * c;
    let r_parl = c_div(ec - cos_t, ec + cos_t);
    let ect = c_mul(e, cos_t);
    let ci = vec2<f32>(c, 0.0);
    let r_perp = c_div(ci - ect, ci + ect);
    let r = 0.5 * (dot(r_parl, r_parl) + dot(r_perp, r_perp));
    return select(1.0, clamp(r, 0.0, 1.0), is_finite_f(r));
}

fn conductor_fresnel(m: Material, cos_i: f32) -> vec3<f32> {
    if m.fresnel == 0u {
        return vec3<f32>(1.0);
    }
    return vec3<f32>(fr_complex(cos_i, m.eta.x, m.k.x), fr_complex(cos_i, m.eta.y, m.k.y), fr_complex(cos_i, m.eta.z, m.k.z));
}

// Bsdf::albedo: the colour at normal incidence, for the auxiliary albedo image.
fn bsdf_albedo(m: Material) -> vec3<f32> {
    switch m.kind {
        case 0u: {
            return vec3<f32>(0.0);
        }
        case 2u, 4u: {
            return conductor_fresnel(m, 1.0) * m.a.xyz;
        }
        default: {
            return m.a.xyz;
        }
    }
}

fn is_delta(m: Material) -> bool {
    return m.kind == 2u || m.kind == 3u;
}

fn transmits(m: Material) -> bool {
    return m.kind == 3u || m.kind == 6u || (m.kind == 8u && m.k.z > 0.0);
}

// (f |cos_i|, pdf); zero for the delta lobes. Only the diffuse lobe is not delta here.
struct EvalPdf {
    f: vec3<f32>,
    pdf: f32,
}

fn bsdf_eval(m: Material, wo_in: vec3<f32>, wi_in: vec3<f32>) -> EvalPdf {
    if m.kind == 6u {
        // True sides: no mirroring into the upper hemisphere.
        return rough_dielectric_eval(m, wo_in, wi_in);
    }
    if m.kind == 8u {
        // Mirrors its opaque lobes itself; the transmission lobe uses the true sides.
        return principled_eval(m, wo_in, wi_in);
    }
    if m.kind != 1u && m.kind != 4u && m.kind != 5u && m.kind != 7u {
        return EvalPdf(vec3<f32>(0.0), 0.0);
    }
    // Two-sided: mirrored into the upper hemisphere when wo is below.
    var wo = wo_in;
    var wi = wi_in;
    if wo.z < 0.0 {
        wo.z = -wo.z;
        wi.z = -wi.z;
    }
    if wo.z <= COS_EPS || wi.z <= COS_EPS {
        return EvalPdf(vec3<f32>(0.0), 0.0);
    }
    if m.kind == 4u {
        return rough_conductor_eval(m, wo, wi);
    }
    if m.kind == 5u {
        return plastic_eval(m, wo, wi);
    }
    if m.kind == 7u {
        return rough_plastic_eval(m, wo, wi);
    }
    return EvalPdf(m.a.xyz * (wi.z * INV_PI), wi.z * INV_PI);
}

// ---------------------------------------------------------------------------------------
// GGX (bsdf/microfacet.rs): visible-normal sampling (Heitz 2018), separable masking
// ---------------------------------------------------------------------------------------

fn ggx_d(alpha: f32, wm: vec3<f32>) -> f32 {
    if wm.z <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let t = wm.x * wm.x + wm.y * wm.y + a2 * wm.z * wm.z;
    if t <= 0.0 {
        return 0.0;
    }
    return a2 / (PI * t * t);
}

fn ggx_g1(alpha: f32, w: vec3<f32>) -> f32 {
    let z2 = w.z * w.z;
    let s2 = w.x * w.x + w.y * w.y;
    if z2 <= 0.0 {
        return 0.0;
    }
    let a = alpha * alpha * s2 / z2;
    if !is_finite_f(a) {
        return 0.0;
    }
    return 1.0 / (1.0 + a / (2.0 * (1.0 + sqrt(1.0 + a))));
}

fn ggx_pdf_visible(alpha: f32, w_in: vec3<f32>, wm: vec3<f32>) -> f32 {
    let w = select(w_in, -w_in, w_in.z < 0.0);
    if w.z <= 0.0 {
        return 0.0;
    }
    let c = dot(w, wm);
    if c <= 0.0 {
        return 0.0;
    }
    let p = ggx_g1(alpha, w) * c * ggx_d(alpha, wm) / w.z;
    return select(0.0, p, is_finite_f(p));
}

fn normalize_or_z(v: vec3<f32>) -> vec3<f32> {
    let l = length(v);
    if l > 0.0 && is_finite_f(l) {
        return v / l;
    }
    return vec3<f32>(0.0, 0.0, 1.0);
}

fn ggx_sample_visible(alpha: f32, w_in: vec3<f32>, u: vec2<f32>) -> vec3<f32> {
    let w = select(w_in, -w_in, w_in.z < 0.0);
    let wh = normalize_or_z(vec3<f32>(alpha * w.x, alpha * w.y, w.z));
    let phi = 2.0 * PI * u.x;
    let z = (1.0 - u.y) * (1.0 + wh.z) - wh.z;
    let sin_t = sqrt(clamp(1.0 - z * z, 0.0, 1.0));
    let h = vec3<f32>(sin_t * cos(phi), sin_t * sin(phi), z) + wh;
    return normalize_or_z(vec3<f32>(alpha * h.x, alpha * h.y, max(h.z, 1e-7)));
}

fn rough_conductor_eval(m: Material, wo: vec3<f32>, wi: vec3<f32>) -> EvalPdf {
    let alpha = max(m.a.w, 1e-4);
    let h = wo + wi;
    if all(h == vec3<f32>(0.0)) {
        return EvalPdf(vec3<f32>(0.0), 0.0);
    }
    let wm = normalize(h);
    let c = dot(wo, wm);
    let f = conductor_fresnel(m, c) * m.a.xyz * (ggx_d(alpha, wm) * ggx_g1(alpha, wo) * ggx_g1(alpha, wi) / (4.0 * wo.z));
    let pdf = ggx_pdf_visible(alpha, wo, wm) / (4.0 * c);
    return EvalPdf(select(vec3<f32>(0.0), f, is_finite3(f)), select(0.0, max(pdf, 0.0), is_finite_f(pdf)));
}

// Refraction of w about the microfacet normal m (bsdf/mod.rs, refract): (direction, eta
// used); a zero vector on total internal reflection.
fn refract_m(w: vec3<f32>, m_in: vec3<f32>, eta_in: f32) -> vec4<f32> {
    var cos_i = dot(w, m_in);
    var eta = eta_in;
    var n = m_in;
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
        n = -m_in;
    }
    let sin2_t = max(1.0 - cos_i * cos_i, 0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return vec4<f32>(0.0);
    }
    let cos_t = sqrt(max(1.0 - sin2_t, 0.0));
    let d = -w;
    let ci = -dot(d, n);
    return vec4<f32>(normalize(d / eta + n * (ci / eta - cos_t)), eta);
}

// The rough dielectric (bsdf/dielectric.rs: Walter et al. 2007, pbrt-v4's generalized half
// vector), tint applied: (f |cos_i|, pdf).
fn rough_dielectric_eval(m: Material, wo: vec3<f32>, wi: vec3<f32>) -> EvalPdf {
    let zero = EvalPdf(vec3<f32>(0.0), 0.0);
    let alpha = max(m.k.z, 1e-4);
    let eta = m.a.w;
    let co = wo.z;
    let ci = wi.z;
    if abs(co) < COS_EPS || abs(ci) < COS_EPS {
        return zero;
    }
    let refl = co * ci > 0.0;
    var etap = 1.0;
    if !refl {
        etap = select(1.0 / eta, eta, co > 0.0);
    }
    let h = wi * etap + wo;
    if dot(h, h) == 0.0 {
        return zero;
    }
    var wm = normalize(h);
    if wm.z < 0.0 {
        wm = -wm;
    }
    let dwi = dot(wm, wi);
    let dwo = dot(wm, wo);
    if dwi * ci <= 0.0 || dwo * co <= 0.0 {
        return zero;
    }
    let r = fresnel_dielectric(dwo, eta);
    let g = ggx_g1(alpha, wo) * ggx_g1(alpha, wi);
    var f = 0.0;
    var pdf = 0.0;
    if refl {
        f = ggx_d(alpha, wm) * g * r / (4.0 * abs(co));
        pdf = ggx_pdf_visible(alpha, wo, wm) / (4.0 * abs(dwo)) * r;
    } else {
        let denom = (dwi + dwo / etap) * (dwi + dwo / etap);
        if denom <= 0.0 {
            return zero;
        }
        f = ggx_d(alpha, wm) * (1.0 - r) * g * abs(dwi * dwo) / (denom * abs(co)) / (etap * etap);
        pdf = ggx_pdf_visible(alpha, wo, wm) * abs(dwi) / denom * (1.0 - r);
    }
    let fv = m.a.xyz * f;
    return EvalPdf(select(vec3<f32>(0.0), fv, is_finite3(fv)), select(0.0, max(pdf, 0.0), is_finite_f(pdf)));
}

fn rough_dielectric_sample(m: Material, wo: vec3<f32>, u1: f32, u2: vec2<f32>) -> BsdfSample {
    if abs(wo.z) < COS_EPS {
        return no_sample();
    }
    let alpha = max(m.k.z, 1e-4);
    let eta = m.a.w;
    let wm = ggx_sample_visible(alpha, wo, u2);
    let dwo = dot(wo, wm);
    let r = fresnel_dielectric(dwo, eta);
    let pvis = ggx_pdf_visible(alpha, wo, wm);
    let g1o = ggx_g1(alpha, wo);
    if u1 < r {
        let wi = 2.0 * dot(wo, wm) * wm - wo;
        if wi.z * wo.z <= 0.0 || abs(wi.z) < COS_EPS {
            return no_sample();
        }
        let pdf = pvis / (4.0 * abs(dwo)) * r;
        return BsdfSample(true, wi, m.a.xyz * (ggx_g1(alpha, wi) * g1o / g1o), pdf, false, 1.0);
    }
    let t = refract_m(wo, wm, eta);
    if t.w == 0.0 || t.z * wo.z >= 0.0 || abs(t.z) < COS_EPS {
        return no_sample();
    }
    let wi = t.xyz;
    let etap = t.w;
    let dwi = dot(wi, wm);
    let denom = (dwi + dwo / etap) * (dwi + dwo / etap);
    let pdf = pvis * abs(dwi) / denom * (1.0 - r);
    let w = ggx_g1(alpha, wo) * ggx_g1(alpha, wi) / g1o / (etap * etap);
    return BsdfSample(true, wi, m.a.xyz * w, pdf, false, etap);
}

// Smooth plastic (bsdf/plastic.rs): a diffuse base under a smooth dielectric coat; the
// specular lobe is picked with the CPU's probability (Fresnel against the base's albedo).
fn plastic_spec_prob(m: Material, fi: f32) -> f32 {
    let sw = 1.0 / ((m.a.x + m.a.y + m.a.z) / 3.0 + 1.0);
    let ps = fi * sw;
    let pd = (1.0 - fi) * (1.0 - sw);
    return select(0.0, ps / (ps + pd), ps + pd > 0.0);
}

fn plastic_eval(m: Material, wo: vec3<f32>, wi: vec3<f32>) -> EvalPdf {
    let eta = m.a.w;
    let fi = fresnel_dielectric(wo.z, eta);
    let fo = fresnel_dielectric(wi.z, eta);
    let f = m.a.xyz / (1.0 - m.k.y) * (wi.z * INV_PI / (eta * eta) * (1.0 - fi) * (1.0 - fo));
    let pdf = (1.0 - plastic_spec_prob(m, fi)) * wi.z * INV_PI;
    return EvalPdf(select(vec3<f32>(0.0), f, is_finite3(f)), select(0.0, max(pdf, 0.0), is_finite_f(pdf)));
}

fn plastic_sample(m: Material, wo: vec3<f32>, u1: f32, u2: vec2<f32>) -> BsdfSample {
    let fi = fresnel_dielectric(wo.z, m.a.w);
    let p_spec = plastic_spec_prob(m, fi);
    if u1 < p_spec {
        return BsdfSample(true, vec3<f32>(-wo.x, -wo.y, wo.z), vec3<f32>(fi / p_spec), p_spec, true, 1.0);
    }
    let wi = cosine_hemisphere(u2);
    if wi.z <= COS_EPS {
        return no_sample();
    }
    let e = plastic_eval(m, wo, wi);
    if e.pdf <= 0.0 {
        return no_sample();
    }
    return BsdfSample(true, wi, e.f / e.pdf, e.pdf, false, 1.0);
}

// Rough plastic (bsdf/plastic.rs, Mitsuba's roughplastic): a diffuse base under a GGX coat,
// with the core's own precomputed coat table (rough_plastic_table: transmittance against
// cos theta, 64 entries in `data` at m.table; internal reflectance in m.k.y).
fn plastic_transmittance(m: Material, c: f32) -> f32 {
    let x = clamp(c, 0.0, 1.0) * 63.0;
    let i = min(u32(x), 62u);
    let w = x - f32(i);
    if P.misc.y == 2u {
        return 1.0;
    }
    return df(m.table + i) * (1.0 - w) + df(m.table + i + 1u) * w;
}

// Mitsuba's smith_g1 with its orientation test (plastic.rs, g1_oriented).
fn g1_oriented(alpha: f32, v: vec3<f32>, wm: vec3<f32>) -> f32 {
    return select(ggx_g1(alpha, v), 0.0, dot(v, wm) * v.z <= 0.0);
}

fn rough_plastic_eval(m: Material, wo: vec3<f32>, wi: vec3<f32>) -> EvalPdf {
    let zero = EvalPdf(vec3<f32>(0.0), 0.0);
    if wo.z <= COS_EPS || wi.z <= COS_EPS {
        return zero;
    }
    let alpha = max(m.k.z, 1e-4);
    let eta = m.a.w;
    let t_i = plastic_transmittance(m, wo.z);
    let t_o = plastic_transmittance(m, wi.z);
    let p_spec = plastic_spec_prob(m, 1.0 - t_i);
    let hv = wo + wi;
    let hl = length(hv);
    if !(hl > 0.0 && is_finite_f(hl)) {
        return zero;
    }
    let h = hv / hl;
    let d = ggx_d(alpha, h);
    let fr = fresnel_dielectric(dot(wo, h), eta);
    let g1o = g1_oriented(alpha, wo, h);
    let spec = fr * d * g1o * g1_oriented(alpha, wi, h) / (4.0 * wo.z);
    let diff = m.a.xyz / (1.0 - m.k.y) * (INV_PI * (1.0 / (eta * eta)) * wi.z * t_i * t_o);
    let pdf = p_spec * d * g1o / (4.0 * wo.z) + (1.0 - p_spec) * wi.z * INV_PI;
    let f = diff + vec3<f32>(spec);
    return EvalPdf(select(vec3<f32>(0.0), f, is_finite3(f)), select(0.0, max(pdf, 0.0), is_finite_f(pdf)));
}

fn rough_plastic_sample(m: Material, wo: vec3<f32>, u1: f32, u2: vec2<f32>) -> BsdfSample {
    if wo.z <= COS_EPS {
        return no_sample();
    }
    let t_i = plastic_transmittance(m, wo.z);
    var wi = vec3<f32>(0.0);
    if u1 < plastic_spec_prob(m, 1.0 - t_i) {
        let wm = ggx_sample_visible(max(m.k.z, 1e-4), wo, u2);
        wi = 2.0 * dot(wo, wm) * wm - wo;
    } else {
        wi = cosine_hemisphere(u2);
    }
    let e = rough_plastic_eval(m, wo, wi);
    if e.pdf <= 0.0 {
        return no_sample();
    }
    return BsdfSample(true, wi, e.f / e.pdf, e.pdf, false, 1.0);
}

// glTF metallic-roughness (bsdf/principled.rs): a mixture of the GGX metal (Schlick, f0 the
// base colour), the glTF dielectric (Schlick-weighted GGX specular over Lambert) and the
// rough dielectric (transmission tinted by the base colour), weighted by metallic and
// transmission. m.k.y holds the GGX alpha once material_at has looked it up.
fn principled_weights(m: Material) -> vec3<f32> {
    let mt = clamp(m.k.x, 0.0, 1.0);
    let tr = clamp(m.k.z, 0.0, 1.0);
    return vec3<f32>(mt, (1.0 - mt) * (1.0 - tr), (1.0 - mt) * tr);
}

fn schlick1(f0: f32, c: f32) -> f32 {
    let x = 1.0 - clamp(c, 0.0, 1.0);
    let x2 = x * x;
    return f0 + (1.0 - f0) * (x2 * x2 * x);
}

fn gltf_spec_prob(base: vec3<f32>, f0: f32, wo: vec3<f32>) -> f32 {
    let fs = schlick1(f0, wo.z);
    let d = (1.0 - fs) * max((base.x + base.y + base.z) / 3.0, 0.0);
    return clamp(fs / max(fs + d, 1e-6), 0.1, 0.9);
}

fn principled_eval(m: Material, wo: vec3<f32>, wi: vec3<f32>) -> EvalPdf {
    let w = principled_weights(m);
    let alpha = max(m.k.y, 1e-3);
    let base = m.a.xyz;
    let eta = m.a.w;
    var f = vec3<f32>(0.0);
    var pdf = 0.0;
    var o = wo;
    var i = wi;
    if wo.z < 0.0 {
        o.z = -o.z;
        i.z = -i.z;
    }
    let opaque_ok = o.z > COS_EPS && i.z > COS_EPS;
    let hv = o + i;
    let hl = length(hv);
    if opaque_ok && hl > 0.0 && is_finite_f(hl) {
        let h = hv / hl;
        let c = dot(o, h);
        if w.x > 0.0 {
            // conductor_eval_pdf with ConductorFresnel::Schlick { f0: base }.
            let x = 1.0 - clamp(c, 0.0, 1.0);
            let x5 = x * x * x * x * x;
            let fr = base + (vec3<f32>(1.0) - base) * x5;
            let fm = fr * (ggx_d(alpha, h) * ggx_g1(alpha, o) * ggx_g1(alpha, i) / (4.0 * o.z));
            let pm = ggx_pdf_visible(alpha, o, h) / (4.0 * c);
            f += fm * w.x;
            pdf += pm * w.x;
        }
        if w.y > 0.0 {
            let f0 = ((eta - 1.0) / (eta + 1.0)) * ((eta - 1.0) / (eta + 1.0));
            let fr = schlick1(f0, c);
            let spec = fr * ggx_d(alpha, h) * (ggx_g1(alpha, o) * ggx_g1(alpha, i)) / (4.0 * o.z);
            let diff = base * ((1.0 - fr) * i.z * INV_PI);
            let p_spec = gltf_spec_prob(base, f0, o);
            let pd = p_spec * ggx_pdf_visible(alpha, o, h) / (4.0 * c) + (1.0 - p_spec) * i.z * INV_PI;
            f += (diff + vec3<f32>(spec)) * w.y;
            pdf += pd * w.y;
        }
    }
    if w.z > 0.0 {
        var d = m;
        d.a = vec4<f32>(1.0, 1.0, 1.0, eta);
        d.k.z = alpha;
        let t = rough_dielectric_eval(d, wo, wi);
        let tint = select(vec3<f32>(1.0), base, wo.z * wi.z < 0.0);
        f += tint * (t.f * w.z);
        pdf += t.pdf * w.z;
    }
    return EvalPdf(select(vec3<f32>(0.0), f, is_finite3(f)), select(0.0, max(pdf, 0.0), is_finite_f(pdf)));
}

fn principled_sample(m: Material, wo: vec3<f32>, u1: f32, u2: vec2<f32>) -> BsdfSample {
    let w = principled_weights(m);
    let alpha = max(m.k.y, 1e-3);
    let base = m.a.xyz;
    let eta = m.a.w;
    let flip = wo.z < 0.0;
    var up = wo;
    if flip {
        up.z = -up.z;
    }
    if up.z <= COS_EPS {
        return no_sample();
    }
    let one_minus_eps = 1.0 - 1.1920929e-7;
    var wi = vec3<f32>(0.0);
    var reflect_upper = false;
    if u1 < w.x {
        reflect_upper = true;
    } else if u1 < w.x + w.y {
        let u = min((u1 - w.x) / w.y, one_minus_eps);
        let f0 = ((eta - 1.0) / (eta + 1.0)) * ((eta - 1.0) / (eta + 1.0));
        if u < gltf_spec_prob(base, f0, up) {
            reflect_upper = true;
        } else {
            wi = cosine_hemisphere(u2);
            if flip {
                wi.z = -wi.z;
            }
        }
    } else {
        if w.z <= 0.0 {
            return no_sample();
        }
        let u = clamp((u1 - w.x - w.y) / w.z, 0.0, one_minus_eps);
        var d = m;
        d.a = vec4<f32>(1.0, 1.0, 1.0, eta);
        d.k.z = alpha;
        let t = rough_dielectric_sample(d, wo, u, u2);
        if !t.ok {
            return no_sample();
        }
        wi = t.wi;
    }
    if reflect_upper {
        let wm = ggx_sample_visible(alpha, up, u2);
        wi = 2.0 * dot(up, wm) * wm - up;
        if wi.z <= COS_EPS {
            return no_sample();
        }
        if flip {
            wi.z = -wi.z;
        }
    }
    let e = principled_eval(m, wo, wi);
    if e.pdf <= 0.0 {
        return no_sample();
    }
    let transmitted = wo.z * wi.z < 0.0;
    var etap = 1.0;
    if transmitted {
        etap = select(1.0 / eta, eta, wo.z > 0.0);
    }
    return BsdfSample(true, wi, e.f / e.pdf, e.pdf, false, etap);
}

fn rough_conductor_sample(m: Material, wo: vec3<f32>, u: vec2<f32>) -> BsdfSample {
    let alpha = max(m.a.w, 1e-4);
    let wm = ggx_sample_visible(alpha, wo, u);
    let wi = 2.0 * dot(wo, wm) * wm - wo;
    if wi.z <= COS_EPS {
        return no_sample();
    }
    let c = dot(wo, wm);
    let pdf = ggx_pdf_visible(alpha, wo, wm) / (4.0 * c);
    // f cos / pdf = F G1(wi) (the visible-normal density cancels D and G1(wo)).
    let weight = conductor_fresnel(m, c) * m.a.xyz * ggx_g1(alpha, wi);
    return BsdfSample(true, wi, weight, pdf, false, 1.0);
}

fn refract_dir(w: vec3<f32>, eta_in: f32) -> vec4<f32> {
    // (direction, eta used); w = 0 vector on total internal reflection.
    var cos_i = w.z;
    var eta = eta_in;
    var n = vec3<f32>(0.0, 0.0, 1.0);
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
        n = -n;
    }
    let sin2_i = max(1.0 - cos_i * cos_i, 0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return vec4<f32>(0.0);
    }
    let cos_t = sqrt(max(1.0 - sin2_t, 0.0));
    let d = -w;
    let ci = -dot(d, n);
    return vec4<f32>(normalize(d / eta + n * (ci / eta - cos_t)), eta);
}

fn bsdf_sample(m: Material, wo: vec3<f32>, u1: f32, u2: vec2<f32>) -> BsdfSample {
    if m.kind == 3u {
        return dielectric_sample(m, wo, u1);
    }
    if m.kind == 6u {
        return rough_dielectric_sample(m, wo, u1, u2);
    }
    if m.kind == 8u {
        return principled_sample(m, wo, u1, u2);
    }
    let flip = wo.z < 0.0;
    var up = wo;
    if flip {
        up.z = -up.z;
    }
    if up.z <= COS_EPS {
        return no_sample();
    }
    var s = no_sample();
    if m.kind == 1u {
        let wi = cosine_hemisphere(u2);
        if wi.z <= COS_EPS {
            return no_sample();
        }
        s = BsdfSample(true, wi, m.a.xyz, wi.z * INV_PI, false, 1.0);
    } else if m.kind == 2u {
        s = BsdfSample(true, vec3<f32>(-up.x, -up.y, up.z), conductor_fresnel(m, up.z) * m.a.xyz, 1.0, true, 1.0);
    } else if m.kind == 4u {
        s = rough_conductor_sample(m, up, u2);
        if !s.ok {
            return s;
        }
    } else if m.kind == 5u {
        s = plastic_sample(m, up, u1, u2);
        if !s.ok {
            return s;
        }
    } else if m.kind == 7u {
        s = rough_plastic_sample(m, up, u1, u2);
        if !s.ok {
            return s;
        }
    } else {
        return no_sample();
    }
    if flip {
        s.wi.z = -s.wi.z;
    }
    return s;
}

fn dielectric_sample(m: Material, wo: vec3<f32>, u1: f32) -> BsdfSample {
    if abs(wo.z) < COS_EPS {
        return no_sample();
    }
    let eta = m.a.w;
    let r = fresnel_dielectric(wo.z, eta);
    if u1 < r {
        return BsdfSample(true, vec3<f32>(-wo.x, -wo.y, wo.z), m.a.xyz, r, true, 1.0);
    }
    let t = refract_dir(wo, eta);
    if t.w == 0.0 || t.z * wo.z >= 0.0 {
        return no_sample();
    }
    let etap = t.w;
    return BsdfSample(true, t.xyz, m.a.xyz / (etap * etap), 1.0 - r, true, etap);
}

// ---------------------------------------------------------------------------------------
// Lights (crates/glint-core/src/light)
// ---------------------------------------------------------------------------------------

struct LightDraw {
    ok: bool,
    wi: vec3<f32>,
    distance: f32,
    incident: vec3<f32>,
    pdf: f32,
    pmf: f32,
    ignore: u32,
}

fn no_draw() -> LightDraw {
    return LightDraw(false, vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0, 0.0, NONE);
}

fn spot_falloff(c: f32, start: f32, cutoff: f32) -> f32 {
    if c >= start {
        return 1.0;
    }
    if c <= cutoff || start <= cutoff {
        return 0.0;
    }
    let t = (c - cutoff) / (start - cutoff);
    return t * t * (3.0 - 2.0 * t);
}

fn sample_light(li: u32, p: vec3<f32>, u: vec2<f32>) -> LightDraw {
    let l = lights[li];
    var dr = no_draw();
    dr.pmf = l.g.x;
    dr.ignore = l.ignore;
    switch l.kind {
        case 0u, 1u: {
            let to = l.a.xyz - p;
            let d2 = dot(to, to);
            if !(d2 > 0.0) {
                return no_draw();
            }
            let dist = sqrt(d2);
            dr.wi = to / dist;
            dr.distance = dist;
            var f = 1.0;
            if l.kind == 1u {
                f = spot_falloff(dot(l.c.xyz, -dr.wi), l.d.x, l.d.y);
                if f <= 0.0 {
                    return no_draw();
                }
            }
            dr.incident = l.b.xyz * (f / d2);
            dr.pdf = inf();
        }
        case 2u: {
            dr.wi = -l.a.xyz;
            dr.distance = inf();
            dr.incident = l.b.xyz;
            dr.pdf = inf();
        }
        case 3u: {
            return sample_sphere_light(l, dr, p, u);
        }
        case 4u: {
            return sample_quad_light(l, dr, p, u);
        }
        case 5u: {
            return sample_mesh_light(l, dr, p, u);
        }
        default: {
            var wi = vec3<f32>(0.0);
            var le = vec3<f32>(0.0);
            var pdf = 0.0;
            if P.opts.y == 3u {
                // The sampled cell's density and the map's value at the sampled direction,
                // as EnvMap::sample returns them.
                let e = env_sample(u);
                wi = e.dir;
                le = e.radiance;
                pdf = e.pdf;
            } else {
                wi = sky_sample(u);
                pdf = sky_pdf(wi);
                le = sky_radiance(wi);
            }
            if !(pdf > 0.0) {
                return no_draw();
            }
            dr.wi = wi;
            dr.distance = inf();
            dr.incident = le / pdf;
            dr.pdf = pdf;
        }
    }
    dr.ok = true;
    return dr;
}

fn sample_sphere_light(l: Light, dr_in: LightDraw, p: vec3<f32>, u: vec2<f32>) -> LightDraw {
    var dr = dr_in;
    let c = l.a.xyz;
    let r = l.a.w;
    let to_c = c - p;
    let dc2 = dot(to_c, to_c);
    let r2 = r * r;
    if dc2 <= r2 {
        return no_draw();
    }
    let axis = to_c / sqrt(dc2);
    let sin2_max = r2 / dc2;
    let cos_max = sqrt(max(1.0 - sin2_max, 0.0));
    let omc = sin2_max / (1.0 + cos_max);
    let wi = sample_cone(axis, omc, u);
    let pdf = 1.0 / (2.0 * PI * omc);
    let h = hit_sphere(c, r, p, wi, 0.0, inf());
    dr.wi = wi;
    dr.distance = select(sqrt(dc2 - r2), h.t, h.found);
    dr.incident = l.b.xyz / pdf;
    dr.pdf = pdf;
    dr.ok = true;
    return dr;
}

fn sample_quad_light(l: Light, dr_in: LightDraw, p: vec3<f32>, u: vec2<f32>) -> LightDraw {
    var dr = dr_in;
    let q = l.a.xyz + u.x * l.b.xyz + u.y * l.c.xyz;
    let to = q - p;
    let d2 = dot(to, to);
    if !(d2 > 0.0) {
        return no_draw();
    }
    let dist = sqrt(d2);
    let wi = to / dist;
    let nv = cross(l.b.xyz, l.c.xyz);
    let area = length(nv);
    let cos_light = -dot(nv / area, wi);
    if cos_light <= 0.0 {
        return no_draw();
    }
    dr.wi = wi;
    dr.distance = dist;
    dr.incident = l.d.xyz * (area * cos_light / d2);
    dr.pdf = d2 / (area * cos_light);
    dr.ok = true;
    return dr;
}

fn sample_mesh_light(l: Light, dr_in: LightDraw, p: vec3<f32>, u: vec2<f32>) -> LightDraw {
    var dr = dr_in;
    // The first triangle whose cumulative area passes u.x (MeshEmitter::sample_point).
    var lo = 0u;
    var hi = l.count;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if emtris[l.first + mid].v0.w <= u.x {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    let i = min(lo, l.count - 1u);
    let prev = select(0.0, emtris[l.first + i - 1u].v0.w, i > 0u);
    let t = emtris[l.first + i];
    let w = t.v0.w - prev;
    let u0 = select(0.5, clamp((u.x - prev) / w, 0.0, 1.0), w > 0.0);
    let s = sqrt(u0);
    let b1 = 1.0 - s;
    let b2 = u.y * s;
    let q = t.v0.xyz * (1.0 - b1 - b2) + t.v1.xyz * b1 + t.v2.xyz * b2;
    var le = l.b.xyz;
    if l.tex.x != NONE {
        let c = l.tex.y + 6u * i;
        let uv = vec2<f32>(df(c), df(c + 1u)) * (1.0 - b1 - b2) + vec2<f32>(df(c + 2u), df(c + 3u)) * b1
            + vec2<f32>(df(c + 4u), df(c + 5u)) * b2;
        le = emitter_radiance_at(l, uv);
    }
    let nv = cross(t.v1.xyz - t.v0.xyz, t.v2.xyz - t.v0.xyz);
    let nl = length(nv);
    let n = select(vec3<f32>(0.0), nv / nl, nl > 0.0);
    let to = q - p;
    let d2 = dot(to, to);
    if !(d2 > 0.0) {
        return no_draw();
    }
    let dist = sqrt(d2);
    let wi = to / dist;
    let two_sided = l.g.w > 0.0;
    let cos_light = abs(dot(n, wi));
    if (!two_sided && dot(n, -wi) <= 0.0) || cos_light <= 0.0 {
        return no_draw();
    }
    let pdf = d2 / (l.g.z * cos_light);
    if !is_finite_f(pdf) {
        return no_draw();
    }
    dr.wi = wi;
    dr.distance = dist;
    dr.incident = le / pdf;
    dr.pdf = pdf;
    dr.ok = true;
    return dr;
}

// MeshEmitter::radiance_at: the radiance times the image at uv, never negative.
fn emitter_radiance_at(l: Light, uv: vec2<f32>) -> vec3<f32> {
    return max(l.b.xyz * image_eval(l.tex.x, uv).xyz, vec3<f32>(0.0));
}

// Light::pdf: the solid-angle density of sampling, from p, the point q (normal n) on light li.
fn light_pdf(li: u32, p: vec3<f32>, q: vec3<f32>, n: vec3<f32>) -> f32 {
    let l = lights[li];
    let dv = q - p;
    let d2 = dot(dv, dv);
    if !(d2 > 0.0) {
        return 0.0;
    }
    let wi = dv / sqrt(d2);
    switch l.kind {
        case 3u: {
            let dc = l.a.xyz - p;
            let dc2 = dot(dc, dc);
            let r2 = l.a.w * l.a.w;
            if dc2 <= r2 {
                return 0.0;
            }
            let sin2_max = r2 / dc2;
            let omc = sin2_max / (1.0 + sqrt(max(1.0 - sin2_max, 0.0)));
            return 1.0 / (2.0 * PI * omc);
        }
        case 4u: {
            let nv = cross(l.b.xyz, l.c.xyz);
            let area = length(nv);
            if dot(nv, wi) >= 0.0 {
                return 0.0;
            }
            return area_pdf(d2, area, abs(dot(n, wi)));
        }
        case 5u: {
            if l.g.w == 0.0 && dot(n, wi) >= 0.0 {
                return 0.0;
            }
            return area_pdf(d2, l.g.z, abs(dot(n, wi)));
        }
        default: {
            return 0.0;
        }
    }
}

fn area_pdf(d2: f32, area: f32, c: f32) -> f32 {
    return select(0.0, d2 / (area * c), c > 0.0 && area > 0.0);
}

// Light::emitted: what the light's surface sends from normal n towards w.
fn light_emitted(li: u32, n: vec3<f32>, w: vec3<f32>, uv: vec2<f32>) -> vec3<f32> {
    let l = lights[li];
    switch l.kind {
        case 3u: {
            return select(vec3<f32>(0.0), l.b.xyz, dot(n, w) > 0.0);
        }
        case 4u: {
            return select(vec3<f32>(0.0), l.d.xyz, dot(cross(l.b.xyz, l.c.xyz), w) > 0.0);
        }
        case 5u: {
            var le = l.b.xyz;
            if l.tex.x != NONE {
                le = emitter_radiance_at(l, uv);
            }
            return select(vec3<f32>(0.0), le, l.g.w > 0.0 || dot(n, w) > 0.0);
        }
        default: {
            return vec3<f32>(0.0);
        }
    }
}

fn pick_light(u: f32) -> u32 {
    let n = P.seeds.z;
    for (var i = 0u; i < n; i++) {
        if u < lights[i].g.y {
            return i;
        }
    }
    return select(NONE, n - 1u, n > 0u);
}

// ---------------------------------------------------------------------------------------
// The path tracer (integrator/path.rs)
// ---------------------------------------------------------------------------------------

fn offset_origin(p: vec3<f32>, n: vec3<f32>, eps: f32, extent: f32) -> vec3<f32> {
    let scale = max3(abs(p)) + extent;
    return p + n * (eps * scale);
}

struct Vertex {
    point: vec3<f32>,
    shading_point: vec3<f32>,
    raw: vec3<f32>,
    ng: vec3<f32>,
    extent: f32,
    frame: Basis,
    wo: vec3<f32>,
}

fn origin_towards(v: Vertex, w: vec3<f32>) -> vec3<f32> {
    let eps = P.fopts.z;
    if eps == 0.0 {
        return v.raw;
    }
    if dot(w, v.ng) >= 0.0 {
        return offset_origin(v.shading_point, v.ng, eps, v.extent);
    }
    return offset_origin(v.point, -v.ng, eps, v.extent);
}

fn consistent(v: Vertex, w_world: vec3<f32>, w_local: vec3<f32>) -> bool {
    return (dot(w_world, v.ng) > 0.0) == (w_local.z > 0.0);
}

fn secondary_t_min() -> f32 {
    return select(MIN_POSITIVE, 0.0, P.fopts.z == 0.0);
}

// ---------------------------------------------------------------------------------------
// One path, as stages (shared by both drivers)
// ---------------------------------------------------------------------------------------
//
// The per-bounce body of the path tracer is four functions over a `Path` (everything a path
// carries from one bounce to the next): `path_start` (the camera ray: generate), `extend` (the
// closest hit), `shade` (emission with MIS, next-event estimation up to its shadow ray, BSDF
// sampling, Russian roulette) and `connect` (the shadow ray's test and the light's
// contribution), then `path_finish` (clamp and accumulate). The megakernel (`main`) calls them
// in a loop in one invocation; the wavefront stages (`wf_*`, at the end) call the same
// functions, one stage per dispatch, with the Path kept in a storage buffer between them. So
// the two are one path tracer with two drivers: the same random numbers drawn in the same
// order and the same arithmetic, hence the same image bit for bit (tests/gpu/wavefront.rs).
//
// Everything that crosses from one stage to the next is stored whole (never a product that
// the next stage adds to something): a compiler that fuses a multiply and an add into an fma
// inside one function does so in both drivers alike, but could not across a buffer.

struct Path {
    o: vec3<f32>,
    depth: u32,        // segments so far + 1 (1: the camera ray)
    d: vec3<f32>,
    prev_ok: u32,      // 1: the previous vertex's BSDF density is in prev_pdf (not camera, not delta)
    beta: vec3<f32>,   // throughput
    prev_pdf: f32,
    l: vec3<f32>,      // radiance so far
    eta_scale: f32,
    prev_p: vec3<f32>, // the previous vertex (for the lights' density in MIS)
    rays: u32,         // rays traced by this path (the stats)
    pixel: u32,
    dimension: u32,    // the sampler's next dimension (the wavefront resumes it)
    pcg: vec2<u32>,    // the independent sampler's state (idem)
    alive: u32,        // 0 once the path has ended (its radiance is final after its connect)
    weight: f32,       // the camera sample's filter weight (1 but for Mitchell's lobes)
    aux_pending: u32,  // 1 until the first non-specular surface (path.rs, AuxGuide)
    aux_depth: f32,    // the auxiliary images (FirstHit): the first hit's distance,
    aux_albedo: vec3<f32>, // the first non-specular surface's albedo x throughput,
    pad1: u32,
    aux_normal: vec3<f32>, // and its shading normal
    sampled: u32,      // 0: the pixel had converged (adaptive sampling): no sample to add
}

// A shadow ray of next-event estimation, and what it adds if unblocked: beta * f.
struct Shadow {
    o: vec3<f32>,
    t_max: f32,
    d: vec3<f32>,
    ignore: u32,
    beta: vec3<f32>,   // the path's throughput at the vertex
    pending: u32,      // 1: a shadow ray to trace
    f: vec3<f32>,      // bsdf x incident radiance x MIS weight / pick probability
    pad: u32,
}

fn no_shadow() -> Shadow {
    return Shadow(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), NONE, vec3<f32>(0.0), 0u, vec3<f32>(0.0), 0u);
}

// The sampler's private state is all (pixel, sample index, dimension, PCG state): a stage
// of the wavefront resumes it from the Path and saves it back.
fn sampler_resume(p: Path) {
    sampler_start(p.pixel, P.dims.z);
    dimension = p.dimension;
    pcg_state = p.pcg;
}

fn sampler_save(p: ptr<function, Path>) {
    (*p).dimension = dimension;
    (*p).pcg = pcg_state;
}

// Next-event estimation at vertex v, up to its shadow ray (path.rs, sample_direct): the
// light pick and the light sample draw their numbers here; `connect` traces the ray.
fn next_event(m: Material, v: Vertex, beta: vec3<f32>) -> Shadow {
    var s = no_shadow();
    let u_pick = next_1d();
    let u_light = next_2d();
    let li = pick_light(u_pick);
    if li == NONE {
        return s;
    }
    let d = sample_light(li, v.shading_point, u_light);
    if !d.ok {
        return s;
    }
    let wi_local = to_local(v.frame, d.wi);
    let e = bsdf_eval(m, v.wo, wi_local);
    if all(e.f == vec3<f32>(0.0)) || !consistent(v, d.wi, wi_local) || !is_finite3(d.incident) {
        return s;
    }
    let origin = origin_towards(v, d.wi);
    var dir = d.wi;
    var t_max = d.distance;
    if is_finite_f(d.distance) {
        // From the offset origin to the sampled point itself (path.rs, shadow_ray).
        let to = v.shading_point + d.wi * d.distance - origin;
        let len = length(to);
        t_max = select(len, len * (1.0 - 1e-4), d.ignore == NONE);
        if len > 0.0 {
            dir = normalize(to / len);
        } else {
            t_max = 0.0;
        }
    }
    var w = 1.0;
    if is_finite_f(d.pdf) {
        w = power_heuristic(d.pmf * d.pdf, e.pdf);
    }
    s.o = origin;
    s.d = dir;
    s.t_max = t_max;
    s.ignore = d.ignore;
    s.beta = beta;
    s.f = e.f * d.incident * (w / d.pmf);
    s.pending = 1u;
    return s;
}

// The pixel filter, by importance sampling (glint-core filter.rs, FilterSampler::sample):
// the offset from the pixel centre (xy) and the sample's weight (z) for the uniform `u`.
fn filter_sample(u: vec2<f32>) -> vec3<f32> {
    let r = P.fopts.x;
    switch P.opts.x {
        case 1u: {
            return vec3<f32>(0.0, 0.0, 1.0);
        }
        case 2u: {
            // The exact inverse of the tent's CDF, per axis.
            let lo = sqrt(2.0 * u) - 1.0;
            let hi = 1.0 - sqrt(max(2.0 - 2.0 * u, vec2<f32>(0.0)));
            let t = select(hi, lo, u < vec2<f32>(0.5));
            return vec3<f32>(clamp(t * r, vec2<f32>(-r), vec2<f32>(r)), 1.0);
        }
        case 3u: {
            let x = filter_axis(u.x);
            let y = filter_axis(u.y);
            return vec3<f32>(x.x, y.x, x.y * y.y * bitcast<f32>(data[P.misc.w + 2u]));
        }
        default: {
            return vec3<f32>(clamp((2.0 * u - 1.0) * r, vec2<f32>(-r), vec2<f32>(r)), 1.0);
        }
    }
}

// One axis of a tabulated filter (glint-core AxisTable::sample, step for step): the offset,
// and the filter's sign there. The table at P.misc.w in `data`: cells, sign segments, weight,
// radius; the segments' first CDF fractions and their signs; the cells + 1 offsets.
fn filter_axis(u: f32) -> vec2<f32> {
    let base = P.misc.w;
    let cells = data[base];
    let segments = data[base + 1u];
    let radius = bitcast<f32>(data[base + 3u]);
    let v = 2.0 * u - 1.0;
    let p = min(abs(v), 1.0);
    let x = p * f32(cells);
    let i = min(u32(x), cells - 1u);
    let f = x - f32(i);
    let offsets = base + 4u + 2u * segments;
    let a = bitcast<f32>(data[offsets + i]);
    let b = bitcast<f32>(data[offsets + i + 1u]);
    let t = clamp(a + (b - a) * f, 0.0, radius);
    var sign = 1.0;
    for (var j = 0u; j < segments; j++) {
        if p >= bitcast<f32>(data[base + 4u + j]) {
            sign = bitcast<f32>(data[base + 4u + segments + j]);
        }
    }
    return vec2<f32>(select(t, -t, v < 0.0), sign);
}

// Generate: sample `index` (P.dims.z) of `pixel`: the sampler, the film and lens draws, the
// camera ray.
fn path_start(pixel: u32) -> Path {
    sampler_start(pixel, P.dims.z);
    let x = pixel % P.dims.x;
    let y = pixel / P.dims.x;
    let u_film = next_2d();
    let u_lens = next_2d();
    let film = filter_sample(u_film);
    let off = film.xy;
    let ray = camera_ray(f32(x) + 0.5 + off.x, f32(y) + 0.5 + off.y, u_lens);
    var p: Path;
    p.o = ray[0];
    p.d = normalize(ray[1]);
    p.depth = 1u;
    p.prev_ok = 0u;
    p.beta = vec3<f32>(1.0);
    p.prev_pdf = 0.0;
    p.l = vec3<f32>(0.0);
    p.eta_scale = 1.0;
    p.prev_p = vec3<f32>(0.0);
    p.rays = 0u;
    p.pixel = pixel;
    p.alive = 1u;
    p.weight = film.z;
    p.aux_pending = 1u;
    p.aux_depth = 0.0;
    p.aux_albedo = vec3<f32>(0.0);
    p.aux_normal = vec3<f32>(0.0);
    p.pad1 = 0u;
    p.sampled = select(1u, 0u, stats[pixel].converged != 0u);
    sampler_save(&p);
    return p;
}

// Extend: the path's next segment, to its closest hit.
fn extend(p: ptr<function, Path>) -> SceneHit {
    (*p).rays += 1u;
    let t_min = select(secondary_t_min(), 0.0, (*p).depth == 1u);
    return trace((*p).o, (*p).d, t_min, inf(), false, NONE);
}

// Shade the hit of the path's segment (or the sky it escaped to): adds the emission found
// (MIS-weighted against the previous vertex's BSDF sample), returns the vertex's shadow ray
// (pending 0: none), and either continues the path (its next ray, throughput, MIS state,
// roulette) or ends it (alive 0).
fn shade(p: ptr<function, Path>, hit: SceneHit) -> Shadow {
    var sh = no_shadow();
    let o = (*p).o;
    let d = (*p).d;
    let depth = (*p).depth;
    let prev_ok = (*p).prev_ok != 0u;
    let prev_pdf = (*p).prev_pdf;
    var beta = (*p).beta;
    var l = (*p).l;
    (*p).alive = 0u;
    if !hit.found {
        if (*p).aux_pending != 0u && depth > 1u {
            // The sky behind a mirror or glass counts as white (AuxGuide::miss).
            (*p).aux_albedo = clamp(beta, vec3<f32>(0.0), vec3<f32>(1.0));
        }
        let le = sky_radiance(d);
        var w = 1.0;
        // bug::NO_BSDF_SAMPLE_WEIGHT (a negative control): weight 1, as for lamps below.
        if prev_ok && P.fopts.w > 0.0 && P.misc.y != 4u {
            w = power_heuristic(prev_pdf, P.fopts.w * sky_pdf(d));
        }
        (*p).l = l + beta * le * w;
        return sh;
    }
    let ob = objects[hit.object];
    let s = surface(hit.object, o, d, hit.h);
    let wo_world = -d;
    let m = material_at(ob.material, s.uv, s.color);
    if depth == 1u {
        // Kept if the path ends before a non-specular surface (AuxGuide::hit).
        (*p).aux_normal = s.shading_normal;
        (*p).aux_depth = hit.h.t;
    }
    if ob.light != NONE {
        let le = light_emitted(ob.light, s.normal, wo_world, s.uv);
        if any(le != vec3<f32>(0.0)) {
            var w = 1.0;
            // bug::NO_BSDF_SAMPLE_WEIGHT (a negative control): weight 1.
            if prev_ok && P.misc.y != 4u {
                w = power_heuristic(prev_pdf, lights[ob.light].g.x * light_pdf(ob.light, (*p).prev_p, s.point, s.normal));
            }
            l += beta * le * w;
            (*p).l = l;
        }
    }
    if depth >= P.dims.w {
        return sh;
    }
    let front = dot(s.normal, wo_world) > 0.0;
    let black = m.kind == 0u || (!front && (ob.flags & 1u) == 0u && !transmits(m));
    if (*p).aux_pending != 0u && (black || !is_delta(m)) {
        // AuxGuide::surface: a black surface (the back of a one-sided one) is not a delta.
        let albedo = select(bsdf_albedo(m), vec3<f32>(0.0), black);
        (*p).aux_albedo = clamp(beta * albedo, vec3<f32>(0.0), vec3<f32>(1.0));
        (*p).aux_normal = s.shading_normal;
        (*p).aux_pending = 0u;
    }
    if black {
        return sh;
    }
    var ns = select(s.shading_normal, -s.shading_normal, dot(s.shading_normal, s.normal) < 0.0);
    if m.tex.w != NONE {
        // Material::shading_normal: a mapped normal within 1e-3 of the true surface's
        // plane (or below it) is ignored.
        let mapped = normal_mapped(m, s.uv, ns, s.dpdu, s.dpdv);
        ns = select(ns, mapped, dot(mapped, s.normal) > 1e-3);
    }
    let frame = basis(ns);
    let v = Vertex(s.point, s.shading_point, o + hit.h.t * d, s.normal, ob.extent, frame, to_local(frame, wo_world));
    if !is_delta(m) {
        sh = next_event(m, v, beta);
    }
    // Continue the path by sampling the BSDF.
    let u1 = next_1d();
    let u2 = next_2d();
    let bs = bsdf_sample(m, v.wo, u1, u2);
    if !bs.ok || !(bs.pdf > 0.0) || !is_finite3(bs.weight) {
        return sh;
    }
    let wi = to_world(frame, bs.wi);
    if !consistent(v, wi, bs.wi) {
        return sh;
    }
    let transmitted = (bs.wi.z > 0.0) != (v.wo.z > 0.0);
    beta *= bs.weight;
    var eta_scale = (*p).eta_scale;
    if transmitted {
        eta_scale *= bs.eta * bs.eta;
    }
    if all(beta == vec3<f32>(0.0)) {
        return sh;
    }
    if depth >= RR_DEPTH {
        let q = min(max3(beta) * eta_scale, 0.95);
        if next_1d() >= q || q != q {
            return sh;
        }
        beta /= q;
    }
    (*p).beta = beta;
    (*p).eta_scale = eta_scale;
    (*p).prev_ok = select(1u, 0u, bs.delta);
    (*p).prev_p = s.point;
    (*p).prev_pdf = bs.pdf;
    (*p).o = origin_towards(v, wi);
    (*p).d = wi;
    (*p).depth = depth + 1u;
    (*p).alive = 1u;
    return sh;
}

// Connect: trace the shadow ray; unblocked, the light's contribution joins the radiance.
fn connect(p: ptr<function, Path>, s: Shadow) {
    (*p).rays += 1u;
    let blocked = trace(s.o, s.d, secondary_t_min(), s.t_max, true, s.ignore).found;
    if !blocked {
        (*p).l = (*p).l + s.beta * s.f;
    }
}

// Accumulate: the sample's radiance (clamped if asked) into its pixel, and the stats; with
// adaptive sampling, the pixel's noise test at the end of each of the CPU's rounds.
fn path_finish(p: Path) {
    if p.sampled == 0u {
        return;
    }
    var c = p.l;
    if P.opts.z != 0u && max3(c) > P.fopts.y {
        c = c * (P.fopts.y / max3(c));
    }
    var st = stats[p.pixel];
    st.rays += p.rays;
    st.samples += 1u;
    if is_finite3(c) && is_finite3(p.aux_normal) && is_finite_f(p.aux_depth) {
        accum[p.pixel] += vec4<f32>(c * p.weight, p.weight);
        let lum = dot(c, vec3<f32>(0.2126, 0.7152, 0.0722));
        st.albedo += vec4<f32>(p.aux_albedo, lum);
        st.normal += vec4<f32>(p.aux_normal, lum * lum);
        st.depth += p.aux_depth;
    } else {
        st.non_finite += 1u;
    }
    if P.adaptive.x > 0.0 && round_ends(st.samples) && f32(st.samples) >= max(P.adaptive.y, 2.0)
        && relative_error(st) < P.adaptive.x {
        st.converged = 1u;
    }
    stats[p.pixel] = st;
}

// Whether a pixel with n samples has just ended one of the CPU's rounds (render.rs,
// round_end: 1, 2, 4, 8, 16, 32, 48, ... and spp), where adaptive sampling tests it.
fn round_ends(n: u32) -> bool {
    if f32(n) >= P.adaptive.z {
        return true;
    }
    if n < 16u {
        return (n & (n - 1u)) == 0u;
    }
    return n % 16u == 0u;
}

// PixelState::relative_error with the floor 1e-3: the standard error of the mean luminance
// over its magnitude.
fn relative_error(st: PixelStats) -> f32 {
    let n = f32(st.samples);
    let mean = st.albedo.w / n;
    let v = max((st.normal.w - st.albedo.w * mean) / (n - 1.0), 0.0);
    return sqrt(v / n) / max(abs(mean), 1e-3);
}

fn camera_ray(x: f32, y: f32, u_lens: vec2<f32>) -> array<vec3<f32>, 2> {
    let w = f32(P.dims.x);
    let h = f32(P.dims.y);
    let sx = (2.0 * x / w - 1.0) * P.right.w;
    let sy = (1.0 - 2.0 * y / h) * P.up.w;
    let dir = normalize(P.forward.xyz + sx * P.right.xyz + sy * P.up.xyz);
    if P.lens.x == 0.0 {
        return array<vec3<f32>, 2>(P.eye.xyz, dir);
    }
    // Thin lens: every lens ray aims at where the pinhole ray meets the plane of focus.
    let t = P.lens.y / dot(dir, P.forward.xyz);
    let focus = P.eye.xyz + dir * t;
    let l = concentric_disk(u_lens);
    let origin = P.eye.xyz + P.lens.x * (l.x * P.right.xyz + l.y * P.up.xyz);
    return array<vec3<f32>, 2>(origin, normalize(focus - origin));
}

// The megakernel: one invocation follows sample P.dims.z of one pixel through every bounce.
@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= P.dims.x || id.y >= P.dims.y || stats[id.y * P.dims.x + id.x].converged != 0u {
        return;
    }
    var p = path_start(id.y * P.dims.x + id.x);
    loop {
        let hit = extend(&p);
        let s = shade(&p, hit);
        if s.pending != 0u {
            connect(&p, s);
        }
        if p.alive == 0u {
            break;
        }
    }
    path_finish(p);
}

// ---------------------------------------------------------------------------------------
// The other integrators (integrator/whitted.rs, integrator/debug.rs), megakernel only
// ---------------------------------------------------------------------------------------

// Branches whose weight falls below this are not traced (whitted.rs' MIN_WEIGHT).
const MIN_WEIGHT: f32 = 1e-4;
// Pending rays of one Whitted tree: each glass surface on the way down leaves at most one
// (its refraction) while its reflection is followed, so max_depth entries suffice (the host
// refuses deeper trees: kernel.rs, WHITTED_MAX_DEPTH).
const WHITTED_STACK: u32 = 32u;

// A ray of the tree: where it starts, its direction, its depth in segments, and how much of
// its radiance reaches the pixel (the CPU's `weight`).
struct WRay {
    o: vec3<f32>,
    depth: u32,
    d: vec3<f32>,
    w: vec3<f32>,
}

// SmoothMaterial: what the classic tracer makes of a material (Material::smooth).
struct Smooth {
    kind: u32,       // 0 emissive, 1 diffuse, 2 mirror, 3 glass
    c: vec3<f32>,    // radiance, albedo or tint
    ior: f32,
}

fn smooth_material(index: u32, uv: vec2<f32>, color: vec3<f32>) -> Smooth {
    let m = materials[index];
    // The base colour as Texture::eval gives it (no clamp): the constant, the checker or
    // the image in slot x.
    var base = m.a.xyz;
    if m.checker == 1u {
        let i = i32(floor(uv.x / m.k.x)) + i32(floor(uv.y / m.k.x));
        base = select(m.eta.xyz, m.a.xyz, (i & 1) == 0);
    }
    if m.tex.x != NONE {
        base = tex_eval(m.tex.x, uv);
    }
    switch m.kind {
        case 0u: {
            return Smooth(0u, m.a.xyz, 0.0);
        }
        case 1u: {
            return Smooth(1u, base * color, 0.0);
        }
        case 2u, 4u: {
            if m.fresnel == 0u {
                return Smooth(2u, m.a.xyz, 0.0);
            }
            // A metal as a mirror tinted by its normal-incidence reflectance.
            let e = m.eta.xyz;
            let k = m.k.xyz;
            let r0 = ((e - 1.0) * (e - 1.0) + k * k) / ((e + 1.0) * (e + 1.0) + k * k);
            return Smooth(2u, m.a.xyz * r0, 0.0);
        }
        case 3u, 6u: {
            return Smooth(3u, m.a.xyz, m.a.w);
        }
        case 5u, 7u: {
            return Smooth(1u, base, 0.0);
        }
        default: {
            // glTF metal-rough by its dominant lobe.
            let b = base * color;
            if m.k.z > 0.5 {
                return Smooth(3u, b, m.a.w);
            }
            var metallic = m.k.x;
            if m.tex.z != NONE {
                metallic = tex_eval(m.tex.z, uv).x;
            }
            return Smooth(select(1u, 2u, metallic > 0.5), b, 0.0);
        }
    }
}

// Where a ray leaving towards `side` starts (spawn_origin: the re-projected point pushed off
// along `side`; without the cure, the raw hit point).
fn whitted_origin(raw: vec3<f32>, shading_point: vec3<f32>, side: vec3<f32>, extent: f32) -> vec3<f32> {
    let eps = P.fopts.z;
    if eps == 0.0 {
        return raw;
    }
    return offset_origin(shading_point, side, eps, extent);
}

fn reflect_about(d: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    return d - 2.0 * dot(d, n) * n;
}

// Mirror reflection about the shading normal, or about the geometric one when that would
// leave through the surface.
fn reflect_above(dir: vec3<f32>, ns: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let r = reflect_about(dir, ns);
    if dot(r, n) > 0.0 {
        return r;
    }
    return reflect_about(dir, n);
}

// fresnel_dielectric_outside: the reflectance and the refracted cosine (0 on total
// internal reflection).
fn fresnel_outside(cos_in: f32, eta: f32) -> vec2<f32> {
    let cos_i = clamp(cos_in, 0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return vec2<f32>(1.0, 0.0);
    }
    let cos_t = sqrt(1.0 - sin2_t);
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return vec2<f32>(0.5 * (r_parl * r_parl + r_perp * r_perp), cos_t);
}

fn refract_about(d: vec3<f32>, n: vec3<f32>, eta: f32, cos_t: f32) -> vec3<f32> {
    let cos_i = -dot(d, n);
    return normalize(d / eta + n * (cos_i / eta - cos_t));
}

// Refraction about the shading normal, or the geometric one when that would not enter.
fn refract_below(dir: vec3<f32>, ns: vec3<f32>, n: vec3<f32>, eta: f32, cos_t: f32) -> vec3<f32> {
    let t = refract_about(dir, ns, eta, cos_t);
    if dot(t, n) < 0.0 {
        return t;
    }
    return refract_about(dir, n, eta, fresnel_outside(-dot(dir, n), eta).y);
}

// The classic recursive ray tracer (Whitted 1980; integrator/whitted.rs) and the debug views
// (integrator/debug.rs: the shading normal at the first hit as a colour, (n + 1) / 2, or the
// distance to it; black on a miss). The CPU recurses; here Whitted's tree is walked depth
// first with a stack of pending rays, the reflection before the refraction, so that the
// random numbers (area lights' samples) are drawn in the CPU's order; the radiance is the sum
// over the tree's rays of weight x what each finds. At a diffuse point (Tracer::diffuse)
// shadow rays go to every light in the scene's order (the sky, last in `lights`, is seen by
// misses only), light_samples of them to each area light, each drawing its numbers as
// direct_light does; plus albedo x the ambient term. Every ray, tree or shadow, goes through
// the one `trace` call below: each call site of it is a whole traversal inlined by the
// shader compiler, and lavapipe's compile time grows with them.
fn whitted(p: ptr<function, Path>) {
    var stack: array<WRay, WHITTED_STACK>;
    stack[0] = WRay((*p).o, 1u, (*p).d, vec3<f32>(1.0));
    var sp = 1u;
    var l = vec3<f32>(0.0);
    // The diffuse point whose shadow rays are being traced: its light and sample, where the
    // rays start, its shading normal, and weight x albedo / pi.
    var direct = false;
    var li = 0u;
    var k = 0u;
    var origin = vec3<f32>(0.0);
    var ns_d = vec3<f32>(0.0);
    var shade = vec3<f32>(0.0);
    let lights_n = arrayLength(&lights) - 1u;
    loop {
        var o = vec3<f32>(0.0);
        var d = vec3<f32>(0.0);
        var t_min = secondary_t_min();
        var t_max = inf();
        var ignore = NONE;
        var add = vec3<f32>(0.0);
        var r = WRay(vec3<f32>(0.0), 0u, vec3<f32>(0.0), vec3<f32>(0.0));
        if direct {
            // The next shadow ray of the diffuse point, or none left.
            var ready = false;
            while li < lights_n && !ready {
                let kind = lights[li].kind;
                let area = kind == 3u || kind == 4u || kind == 5u;
                let samples = select(1u, max(P.mode.y, 1u), area);
                if k >= samples {
                    li += 1u;
                    k = 0u;
                    continue;
                }
                k += 1u;
                let dr = sample_light(li, origin, next_2d());
                if !dr.ok {
                    continue;
                }
                let cos_theta = dot(dr.wi, ns_d);
                if cos_theta <= 0.0 {
                    continue;
                }
                o = origin;
                d = dr.wi;
                t_max = select(dr.distance, dr.distance * (1.0 - 1e-4), dr.ignore == NONE && area);
                ignore = dr.ignore;
                add = shade * dr.incident * (cos_theta / f32(samples));
                ready = true;
            }
            if !ready {
                direct = false;
                continue;
            }
        } else {
            if sp == 0u {
                break;
            }
            sp -= 1u;
            r = stack[sp];
            o = r.o;
            d = r.d;
            if r.depth == 1u {
                t_min = 0.0;
            }
        }
        (*p).rays += 1u;
        let hit = trace(o, d, t_min, t_max, direct, ignore);
        if direct {
            if !hit.found {
                l += add;
            }
            continue;
        }
        if P.mode.x != 1u {
            // A debug view: the first hit only.
            if hit.found && P.mode.x == 2u {
                l = (surface(hit.object, o, d, hit.h).shading_normal + vec3<f32>(1.0)) * 0.5;
            } else if hit.found {
                l = vec3<f32>(hit.h.t * length(d));
            }
            break;
        }
        if !hit.found {
            l += r.w * sky_radiance(d);
            continue;
        }
        let ob = objects[hit.object];
        let s = surface(hit.object, o, d, hit.h);
        let dir = normalize(d);
        let front = dot(s.normal, dir) < 0.0;
        let n = select(-s.normal, s.normal, front);
        let sm = smooth_material(ob.material, s.uv, s.color);
        // Material::shading_normal, on the side the ray arrived from.
        var ns = select(s.shading_normal, -s.shading_normal, dot(s.shading_normal, n) < 0.0);
        if materials[ob.material].tex.w != NONE {
            let mapped = normal_mapped(material_at(ob.material, s.uv, s.color), s.uv, ns, s.dpdu, s.dpdv);
            ns = select(ns, mapped, dot(mapped, n) > 1e-3);
        }
        // A lamp whose surface also reflects shows its light on top of its material.
        if sm.kind != 0u && ob.light != NONE {
            l += r.w * light_emitted(ob.light, s.normal, -dir, s.uv);
        }
        if !front && (ob.flags & 1u) == 0u && sm.kind != 3u {
            continue;
        }
        let raw = o + hit.h.t * d;
        let out_side = whitted_origin(raw, s.shading_point, n, ob.extent);
        switch sm.kind {
            case 0u: {
                if front {
                    l += r.w * sm.c;
                }
            }
            case 1u: {
                l += r.w * sm.c * P.ambient.xyz;
                direct = true;
                li = 0u;
                k = 0u;
                origin = out_side;
                ns_d = ns;
                shade = r.w * sm.c * INV_PI;
            }
            case 2u: {
                let w = r.w * sm.c;
                if r.depth < P.dims.w && max3(w) > MIN_WEIGHT && sp < WHITTED_STACK {
                    stack[sp] = WRay(out_side, r.depth + 1u, reflect_above(dir, ns, n), w);
                    sp += 1u;
                }
            }
            default: {
                if r.depth < P.dims.w {
                    let eta = select(1.0 / sm.ior, sm.ior, front);
                    let fr = fresnel_outside(-dot(dir, ns), eta);
                    let f = fr.x;
                    // Pushed first, so traced after the reflection's whole subtree.
                    let wt = r.w * sm.c * (1.0 - f);
                    if f < 1.0 && max3(wt) > MIN_WEIGHT && sp < WHITTED_STACK {
                        let o_in = whitted_origin(raw, s.shading_point, -n, ob.extent);
                        stack[sp] = WRay(o_in, r.depth + 1u, refract_below(dir, ns, n, eta, fr.y), wt);
                        sp += 1u;
                    }
                    let wr = r.w * sm.c * f;
                    if max3(wr) > MIN_WEIGHT && sp < WHITTED_STACK {
                        stack[sp] = WRay(out_side, r.depth + 1u, reflect_above(dir, ns, n), wr);
                        sp += 1u;
                    }
                }
            }
        }
    }
    (*p).l = l;
}

// The other integrators (Whitted's, the debug views): the same camera sample as `main`'s,
// another estimate of its radiance. An entry point of its own, so that the path tracer's
// pipeline carries none of their code (nor their stack), and theirs is compiled only when a
// scene asks for them (kernel.rs, Kernel::entry_point).
@compute @workgroup_size(8, 8, 1)
fn classic(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= P.dims.x || id.y >= P.dims.y || stats[id.y * P.dims.x + id.x].converged != 0u {
        return;
    }
    var p = path_start(id.y * P.dims.x + id.x);
    whitted(&p);
    path_finish(p);
}

// The sampler's values, for the test that they are the CPU's: pixel id.x's sample P.dims.z,
// its first P.dims.w 2D draws, into accum[pixel * P.dims.w + k].xy.
@compute @workgroup_size(64, 1, 1)
fn sampler_values(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= P.dims.x {
        return;
    }
    sampler_start(id.x, P.dims.z);
    for (var k = 0u; k < P.dims.w; k++) {
        accum[id.x * P.dims.w + k] = vec4<f32>(next_2d(), 0.0, 0.0);
    }
}

// ---------------------------------------------------------------------------------------
// The wavefront driver (native only: device.rs, `wavefront`; docs/gpu.md)
// ---------------------------------------------------------------------------------------
//
// The same path tracer as `main`, one stage per dispatch over a wave of W.count paths
// (pixels W.first .. W.first + W.count, path i is pixel W.first + i, one sample each):
//   wf_generate (every path)  ->  per bounce: wf_rays_args, wf_extend, wf_shade,
//   wf_shadow_args, wf_connect  ->  wf_accumulate (every path).
// Extend and shade run over the ray queue of live paths, connect over the shadow queue;
// the queues are index lists filled with atomic counters, and the two one-invocation
// `_args` kernels turn a counter into the next dispatch's `dispatch_workgroups_indirect`
// arguments, so no count comes back to the host per bounce. Every stage writes only its own
// path's slots (and accumulate its own pixel): the image does not depend on queue order.
//
// Group 1 is the wavefront's own state and group 2 the indirect arguments (a buffer cannot be
// bound as storage in the dispatch that reads it as indirect arguments). `main` uses neither,
// so the megakernel's pipeline, natively and in the browser (auto layout), binds group 0 alone.

struct Wave {
    first: u32,     // the wave's first pixel
    count: u32,     // paths in this wave
    capacity: u32,  // the queues' length (the largest wave)
    pad: u32,
}

// counts[0], counts[1]: the two ray queues (current and next, swapped each bounce);
// counts[2]: the shadow queue; counts[3]: which ray queue is current (0 or 1).
// Queue q's items are items[q * capacity ..].
struct Queues {
    counts: array<atomic<u32>, 4>,
    items: array<u32>,
}

// A hit as it is stored between extend and shade (no bools in storage).
struct HitRec {
    found: u32,
    object: u32,
    t: f32,
    prim: u32,
    b1: f32,
    b2: f32,
    pad0: u32,
    pad1: u32,
}

@group(1) @binding(0) var<uniform> W: Wave;
@group(1) @binding(1) var<storage, read_write> wf_paths: array<Path>;
@group(1) @binding(2) var<storage, read_write> wf_hits: array<HitRec>;
@group(1) @binding(3) var<storage, read_write> wf_shadows: array<Shadow>;
@group(1) @binding(4) var<storage, read_write> wf_queues: Queues;
@group(2) @binding(0) var<storage, read_write> wf_args: array<u32>;

const WF_GROUP: u32 = 64u;

fn wf_groups(n: u32) -> u32 {
    return (n + WF_GROUP - 1u) / WF_GROUP;
}

@compute @workgroup_size(64, 1, 1)
fn wf_generate(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x == 0u {
        atomicStore(&wf_queues.counts[0], W.count);
        atomicStore(&wf_queues.counts[1], 0u);
        atomicStore(&wf_queues.counts[2], 0u);
        atomicStore(&wf_queues.counts[3], 0u);
    }
    if id.x >= W.count {
        return;
    }
    wf_paths[id.x] = path_start(W.first + id.x);
    // Every path starts alive, in order: no atomics needed for the first queue.
    wf_queues.items[id.x] = id.x;
}

// Before extend: the current ray queue's dispatch; the shadow queue emptied for shade.
@compute @workgroup_size(1, 1, 1)
fn wf_rays_args() {
    let q = atomicLoad(&wf_queues.counts[3]);
    wf_args[0] = wf_groups(atomicLoad(&wf_queues.counts[q]));
    wf_args[1] = 1u;
    wf_args[2] = 1u;
    atomicStore(&wf_queues.counts[2], 0u);
}

// After shade: the shadow queue's dispatch; the queue shade filled becomes the current one,
// and the one it consumed is emptied for the next shade.
@compute @workgroup_size(1, 1, 1)
fn wf_shadow_args() {
    wf_args[3] = wf_groups(atomicLoad(&wf_queues.counts[2]));
    wf_args[4] = 1u;
    wf_args[5] = 1u;
    let q = atomicLoad(&wf_queues.counts[3]);
    atomicStore(&wf_queues.counts[q], 0u);
    atomicStore(&wf_queues.counts[3], 1u - q);
}

@compute @workgroup_size(64, 1, 1)
fn wf_extend(@builtin(global_invocation_id) id: vec3<u32>) {
    let q = atomicLoad(&wf_queues.counts[3]);
    if id.x >= atomicLoad(&wf_queues.counts[q]) {
        return;
    }
    let i = wf_queues.items[q * W.capacity + id.x];
    var p = wf_paths[i];
    let h = extend(&p);
    wf_paths[i].rays = p.rays;
    wf_hits[i] = HitRec(select(0u, 1u, h.found), h.object, h.h.t, h.h.prim, h.h.b1, h.h.b2, 0u, 0u);
}

// The paths this workgroup pushes to the next ray queue [0] and the shadow queue [1], and
// where its runs start in them: one global atomic per workgroup and queue instead of one per
// path (on a GPU, a million atomics on one counter per bounce would serialise).
var<workgroup> wg_pushed: array<atomic<u32>, 2>;
var<workgroup> wg_base: array<u32, 2>;

@compute @workgroup_size(64, 1, 1)
fn wf_shade(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let q = atomicLoad(&wf_queues.counts[3]);
    var i = 0u;
    var ray_slot = NONE;
    var shadow_slot = NONE;
    // No early return: the barriers below must be reached by the whole workgroup.
    if id.x < atomicLoad(&wf_queues.counts[q]) {
        i = wf_queues.items[q * W.capacity + id.x];
        var p = wf_paths[i];
        let r = wf_hits[i];
        let hit = SceneHit(r.found != 0u, r.object, PrimHit(r.found != 0u, r.t, r.prim, r.b1, r.b2));
        sampler_resume(p);
        let s = shade(&p, hit);
        sampler_save(&p);
        wf_paths[i] = p;
        if s.pending != 0u {
            wf_shadows[i] = s;
            shadow_slot = atomicAdd(&wg_pushed[1], 1u);
        }
        if p.alive != 0u {
            ray_slot = atomicAdd(&wg_pushed[0], 1u);
        }
    }
    workgroupBarrier();
    if li == 0u {
        wg_base[0] = atomicAdd(&wf_queues.counts[1u - q], atomicLoad(&wg_pushed[0]));
        wg_base[1] = atomicAdd(&wf_queues.counts[2], atomicLoad(&wg_pushed[1]));
    }
    workgroupBarrier();
    if ray_slot != NONE {
        wf_queues.items[(1u - q) * W.capacity + wg_base[0] + ray_slot] = i;
    }
    if shadow_slot != NONE {
        wf_queues.items[2u * W.capacity + wg_base[1] + shadow_slot] = i;
    }
}

@compute @workgroup_size(64, 1, 1)
fn wf_connect(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= atomicLoad(&wf_queues.counts[2]) {
        return;
    }
    let i = wf_queues.items[2u * W.capacity + id.x];
    var p = wf_paths[i];
    connect(&p, wf_shadows[i]);
    wf_paths[i].rays = p.rays;
    wf_paths[i].l = p.l;
}

@compute @workgroup_size(64, 1, 1)
fn wf_accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= W.count {
        return;
    }
    path_finish(wf_paths[id.x]);
}
