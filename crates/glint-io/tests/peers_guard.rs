//! The Mitsuba guard: glint's path tracer renders the peers' three neutral scenes
//! (`../shared/peers/scenes/{cornell,seed-spheres,many-spheres}.json`) and a statistical test
//! compares each render with the stored Mitsuba 3 reference (`../shared/peers/refs/
//! <scene>_mitsuba_ref.exr`, `llvm_ad_rgb` at 8192 / 24064 / 12288 spp). It is the automatic
//! form of the one-off validation in `docs/validation.md`, so that a speed-up which biases the
//! image (loses energy, drops a weight, mixes up channels) fails `cargo test` and CI.
//!
//! # The renders
//!
//! Each scene is converted to Mitsuba XML exactly as `tools/peers/glint_adapter.py` does it
//! ([`scene_xml`] is a port of its `scene_to_xml`), read by glint's own Mitsuba loader
//! (`glint_io::mitsuba`, no warnings allowed) and rendered as `glint render --integrator path
//! --filter box` would: the scene's resolution and `max_depth`, glint's default Sobol
//! sampler, seed 1, [`SPP`] = 32 samples per pixel. Full resolution: the box filter would let
//! a 2x2-downsampled reference stand for a half-size render exactly, but many-spheres
//! (400x225) does not halve, and binning the difference image (below) gives the same
//! averaging anyway.
//!
//! # The statistic
//!
//! Let D = glint - reference, per pixel and channel. Under the hypothesis that glint is
//! unbiased, every pixel of D has expectation 0, pixels are independent (each pixel's
//! sampler is seeded by its own hash, in both renderers), and the variance of D is glint's
//! pixel variance plus the reference's (about 1/256 to 1/750 of it at these spp). The image
//! is cut into [`BLOCK`] x [`BLOCK`] = 8x8 blocks (edge blocks smaller). For each block b
//! and channel c:
//!
//! * m_bc = the mean of D over the block's n pixels;
//! * s2_bc = the sample variance of D over those pixels, divided by n: the squared standard
//!   error of m_bc. Because D has expectation 0 in every pixel, the image's edges do not
//!   inflate it; the reference's noise is in it. A tiny floor, (1e-4 x the block's reference
//!   mean)^2, keeps blocks that are exact in both images (pure sky) from dividing by zero;
//! * t_bc = m_bc / sqrt(s2_bc), roughly Student-t under the hypothesis.
//!
//! Two statistics, and a render passes only if both are in bounds:
//!
//! * **q**, the normalised block error: the mean of t_bc^2 over all blocks and channels.
//!   This is the 8x8-binned squared error against the reference divided by its expected
//!   noise level, block by block (a chi-square over 3 x blocks terms, divided by their
//!   count). Binning cuts the noise by 64 and keeps any bias, so a local error (a swapped
//!   channel on a coloured wall, a shadow that is too dark) shows even when the image mean
//!   is right. Pass: q <= [`Q_MAX`] = 1.3.
//! * **z**, per channel: the mean of D over the image divided by its standard error,
//!   sqrt(sum over blocks of n_b^2 s2_bc) / N (from the pixel spread, valid because pixels
//!   are independent). This is the most sensitive test of a global energy change.
//!   Pass: |z| <= [`Z_MAX`] = 4.5 in each channel.
//!
//! # The thresholds, from measured noise
//!
//! Measured with the ignored test [`calibrate`] (`GLINT_GUARD_SEEDS=10 GLINT_GUARD_SPP=32
//! cargo test -p glint-io --test peers_guard -- --ignored --nocapture calibrate`): correct
//! glint, seeds 1-10, 32 spp, each scene (30 renders):
//!
//! | scene | q: mean, sd, min-max | max abs z (3 channels x 10 seeds) | mean ratio glint / ref (R, G, B, seed mean) |
//! |---|---|---|---|
//! | cornell | 1.072, 0.027, 1.029-1.111 | 1.27 | 1.00014, 1.00012, 1.00008 |
//! | seed-spheres | 0.660, 0.032, 0.623-0.720 | 2.42 | 0.99997, 0.99998, 0.99997 |
//! | many-spheres | 0.821, 0.034, 0.758-0.865 | 1.95 | 1.00001, 1.00001, 1.00000 |
//!
//! * z: over all 90 values, mean +0.02 and standard deviation 0.88, largest 2.42: z is
//!   standard normal (slightly conservative), as it should be. |z| > 4.5 has probability
//!   7e-6 per channel for a correct glint, 6e-5 for the nine channels of a run.
//! * q: its level differs by scene (below 1 where the pixel noise is heavy-tailed: a t
//!   statistic with an outlier in the block is about +-1, whatever the outlier's size; a
//!   little above 1 on cornell), but it does not grow with spp: cornell at 128 spp gives
//!   1.037-1.117 (3 seeds), the same as at 32, so no bias is hiding in it. The bound 1.3 is
//!   7 standard deviations above cornell's mean and 0.19 above the largest q measured.
//! * The test is deterministic (seed 1): a correct change can only flip it if it changes the
//!   random numbers, and then the rates above apply.
//!
//! # Negative controls, executed on every run
//!
//! Every scene's test applies three perturbations to its correct render and asserts that
//! each fails; two more tests render with a missing MIS weight and assert that fails. The
//! values measured with [`calibrate`] (10 seeds, 32 spp; the seed-1 values are printed by
//! every run):
//!
//! | control | cornell q / min abs z | seed-spheres q / min abs z | many-spheres q / min abs z |
//! |---|---|---|---|
//! | image x 0.98 (2 % energy lost) | 7.5-8.9 / 49.8 | 14900 / 235 | 8529 / 182 |
//! | R and G swapped | 2994-3083 / 185 | 597027 / 130 | 178101 / 210 |
//! | R and B swapped | 8249-8368 / 129 | 4468360 / 226 | 1333803 / 621 |
//! | light sample without its MIS weight | 1.03-1.11 / 0.44 (passes) | **83-85 / 310** | 1066-1101 / 477 |
//! | BSDF sample without its MIS weight | **24.0-24.9 / 150** | 1.42-1.56 / 21.6 | 370-385 / 466 |
//!
//! ("min abs z" is the largest of the three channels' |z|, minimised over seeds.) Every
//! control fails by a wide margin, except one: on cornell, dropping the light sample's MIS
//! weight changes the image by +0.03 % (mean ratio 1.00048 against 1.00014 correct), because
//! the small lamp is almost never reached by BSDF sampling at a diffuse surface, so the
//! light sample's weight is almost exactly 1 there. It is not a bias any render at modest
//! spp can see, and the same bug on the two sky-lit scenes is 13-38 % bright.
//!
//! How the missing-MIS-weight renders are made: `glint_core::path::radiance` is
//! `radiance_mis::<{ mis_bug::NONE }>`, and the hidden `radiance_mis::<BUG>` with
//! `mis_bug::NO_LIGHT_SAMPLE_WEIGHT` (next-event estimation's sample counts with weight
//! one) or `mis_bug::NO_BSDF_SAMPLE_WEIGHT` (emission found by BSDF sampling counts with
//! weight one) is the same integrator with that one weight set to 1; `BUG` is a const generic, so
//! the real integrator pays nothing for it. `render()` cannot reach the bugged versions, so
//! [`render_mis`] repeats its sample loop; [`control_loop_renders_as_render_does`] checks
//! that with no bug it gives `render()`'s pixels exactly. The suite runs the two controls
//! that test each weight where it matters: cornell without the BSDF sample's weight (lamp
//! hits), seed-spheres without the light sample's weight (the sky).
//!
//! # Cost and skipping
//!
//! About 15 s on 2 cores in the dev profile (five 32-spp renders of 65k-98k pixels, one tiny
//! one). When `../shared/peers` is absent every test prints `skipping: ...` and passes; when it
//! is there, a missing scene or reference file is a failure.

use glint_core::integrator::NoObserver;
use glint_core::path::{mis_bug, FirstHit, LightTable};
use glint_core::render::{render, RenderSettings};
use glint_core::sampler::{PixelSampler, SamplerKind};
use glint_core::scene::Accel;
use glint_io::image_out::read_image;
use glint_io::mitsuba::parse_mitsuba;
use glint_io::scene_file::SceneFile;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Samples per pixel of glint's renders, per scene (full resolution, seed 1).
const SPP: [(&str, u32); 3] = [("cornell", 32), ("seed-spheres", 32), ("many-spheres", 32)];
/// Side of the square blocks the difference image is binned into.
const BLOCK: usize = 8;
/// A render passes if the normalised block error `q` is at most this...
const Q_MAX: f64 = 1.3;
/// ...and every channel's mean difference is within this many standard errors.
const Z_MAX: f64 = 4.5;

mod common;

/// ../shared/peers: the Mitsuba guard's scenes and references.
fn peers() -> Option<PathBuf> {
    common::shared("peers")
}

/// A file under ../shared/peers, which is there: missing means a broken checkout, a failure.
fn required(peers: &Path, rel: &str) -> PathBuf {
    let p = peers.join(rel);
    assert!(
        p.is_file(),
        "{} is missing (../shared/peers is here, so it should be)",
        p.display()
    );
    p
}

// ---------------------------------------------------------------------------------------
// The neutral scene (peers-scene/1, ../shared/peers/scenes/SCHEMA.md) as Mitsuba 3 XML: a
// port of scene_to_xml() in tools/peers/glint_adapter.py, which mirrors the harness's own
// Mitsuba adapter, so glint reads the scene description Mitsuba rendered.

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn v3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3, "{v}");
    [f(&a[0]), f(&a[1]), f(&a[2])]
}

fn list(v: [f64; 3]) -> String {
    format!("{}, {}, {}", v[0], v[1], v[2])
}

fn rgb(name: &str, v: [f64; 3]) -> String {
    format!("<rgb name=\"{name}\" value=\"{}\"/>", list(v))
}

fn point(name: &str, v: [f64; 3]) -> String {
    format!("<point name=\"{name}\" x=\"{}\" y=\"{}\" z=\"{}\"/>", v[0], v[1], v[2])
}

fn matrix(rows: &[[f64; 4]]) -> String {
    let vals: Vec<String> = rows.iter().flatten().map(|x| x.to_string()).collect();
    format!(
        "<transform name=\"to_world\"><matrix value=\"{}\"/></transform>",
        vals.join(" ")
    )
}

fn bsdf_xml(mat: &Value) -> String {
    let t = mat["type"].as_str().unwrap_or("");
    let ones = Value::from(vec![1.0, 1.0, 1.0]);
    let zeros = Value::from(vec![0.0, 0.0, 0.0]);
    let inner = match t {
        "dielectric" => {
            let ext = mat.get("ext_ior").map_or(1.0, f);
            return format!(
                "<bsdf type=\"dielectric\"><float name=\"int_ior\" value=\"{}\"/>\
                 <float name=\"ext_ior\" value=\"{ext}\"/></bsdf>",
                f(&mat["ior"])
            );
        }
        "diffuse" => format!(
            "<bsdf type=\"diffuse\">{}</bsdf>",
            rgb("reflectance", v3(&mat["albedo"]))
        ),
        "emitter" => format!(
            "<bsdf type=\"diffuse\">{}</bsdf>",
            rgb("reflectance", v3(mat.get("albedo").unwrap_or(&zeros)))
        ),
        "mirror" => format!(
            "<bsdf type=\"conductor\"><string name=\"material\" value=\"none\"/>{}</bsdf>",
            rgb("specular_reflectance", v3(mat.get("reflectance").unwrap_or(&ones)))
        ),
        "rough_conductor" => {
            assert_eq!(mat.get("distribution").and_then(Value::as_str).unwrap_or("ggx"), "ggx");
            format!(
                "<bsdf type=\"roughconductor\"><string name=\"material\" value=\"none\"/>\
                 <string name=\"distribution\" value=\"ggx\"/><float name=\"alpha\" value=\"{}\"/>{}</bsdf>",
                f(&mat["alpha"]),
                rgb("specular_reflectance", v3(&mat["reflectance"]))
            )
        }
        other => panic!("unsupported material type {other:?}"),
    };
    format!("<bsdf type=\"twosided\">{inner}</bsdf>")
}

fn scene_xml(sc: &Value, base: &Path) -> String {
    let cam = &sc["camera"];
    let mut out = String::new();
    let w = &mut out;
    writeln!(
        w,
        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<scene version=\"3.0.0\">"
    )
    .unwrap();
    let max_depth = sc["integrator"]["max_depth"].as_u64().expect("max_depth");
    writeln!(
        w,
        "<integrator type=\"path\"><integer name=\"max_depth\" value=\"{max_depth}\"/></integrator>"
    )
    .unwrap();
    writeln!(
        w,
        "<sensor type=\"perspective\"><float name=\"fov\" value=\"{}\"/><string name=\"fov_axis\" value=\"y\"/>\
         <transform name=\"to_world\"><lookat origin=\"{}\" target=\"{}\" up=\"{}\"/></transform>\
         <film type=\"hdrfilm\"><integer name=\"width\" value=\"{}\"/><integer name=\"height\" value=\"{}\"/>\
         <rfilter type=\"box\"/></film>\
         <sampler type=\"independent\"><integer name=\"sample_count\" value=\"16\"/></sampler></sensor>",
        f(&cam["vfov_deg"]),
        list(v3(&cam["eye"])),
        list(v3(&cam["look_at"])),
        list(v3(&cam["up"])),
        cam["width"].as_u64().expect("width"),
        cam["height"].as_u64().expect("height"),
    )
    .unwrap();
    for s in sc["shapes"].as_array().expect("shapes") {
        let mat = &sc["materials"][s["material"].as_str().expect("material")];
        shape_xml(w, s, base);
        w.push_str(&bsdf_xml(mat));
        if mat["type"] == "emitter" {
            write!(
                w,
                "<emitter type=\"area\">{}</emitter>",
                rgb("radiance", v3(&mat["radiance"]))
            )
            .unwrap();
        }
        writeln!(w, "</shape>").unwrap();
    }
    for l in sc["lights"].as_array().expect("lights") {
        match l["type"].as_str().unwrap_or("") {
            "point" => writeln!(
                w,
                "<emitter type=\"point\">{}{}</emitter>",
                point("position", v3(&l["position"])),
                rgb("intensity", v3(&l["intensity"]))
            )
            .unwrap(),
            "environment" => writeln!(
                w,
                "<emitter type=\"constant\">{}</emitter>",
                rgb("radiance", v3(&l["radiance"]))
            )
            .unwrap(),
            "area" => {} // attached to its shape above
            other => panic!("unsupported light type {other:?}"),
        }
    }
    out.push_str("</scene>\n");
    out
}

/// The opening `<shape>` of peers shape `s` with its geometry (the caller adds the BSDF,
/// the emitter and `</shape>`); mesh paths are relative to `base`.
fn shape_xml(w: &mut String, s: &Value, base: &Path) {
    match s["type"].as_str().unwrap_or("") {
        "sphere" => write!(
            w,
            "<shape type=\"sphere\">{}<float name=\"radius\" value=\"{}\"/>",
            point("center", v3(&s["center"])),
            f(&s["radius"])
        )
        .unwrap(),
        "quad" => {
            let (c, u, v) = (v3(&s["corner"]), v3(&s["edge_u"]), v3(&s["edge_v"]));
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let mut m = [[0.0, 0.0, 0.0, 1.0]; 4];
            for k in 0..3 {
                m[k] = [u[k] / 2.0, v[k] / 2.0, n[k] / len, c[k] + 0.5 * (u[k] + v[k])];
            }
            write!(w, "<shape type=\"rectangle\">{}", matrix(&m)).unwrap();
        }
        "mesh" => {
            let path = base.join(s["path"].as_str().expect("path"));
            assert_eq!(
                path.extension().and_then(|e| e.to_str()),
                Some("ply"),
                "{}",
                path.display()
            );
            let rows: Vec<[f64; 4]> = s["to_world"]
                .as_array()
                .expect("to_world")
                .iter()
                .map(|r| {
                    let r = r.as_array().expect("row");
                    [f(&r[0]), f(&r[1]), f(&r[2]), f(&r[3])]
                })
                .collect();
            let flat = s.get("shading").and_then(Value::as_str).unwrap_or("flat") == "flat";
            write!(
                w,
                "<shape type=\"ply\"><string name=\"filename\" value=\"{}\"/>\
                 <boolean name=\"face_normals\" value=\"{flat}\"/>{}",
                path.display(),
                matrix(&rows)
            )
            .unwrap();
        }
        other => panic!("unsupported shape type {other:?}"),
    }
}

/// A peers scene, loaded by glint's Mitsuba loader, and its Mitsuba reference image.
struct Peer {
    name: &'static str,
    sf: SceneFile,
    reference: Vec<[f32; 3]>,
    /// The bound on q for this scene: [`Q_MAX`], but for a heavy-tailed scene's own
    /// (measured) one, see [`XML_SCENES`].
    q_max: f64,
}

fn load(peers: &Path, name: &'static str) -> Peer {
    let json_path = required(peers, &format!("scenes/{name}.json"));
    let ref_path = required(peers, &format!("refs/{name}_mitsuba_ref.exr"));
    let text = std::fs::read_to_string(&json_path).unwrap();
    let sc: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(sc["format"], "peers-scene/1", "{}", json_path.display());
    let base = json_path.parent().unwrap();
    let xml = scene_xml(&sc, base);
    let mut sf = parse_mitsuba(&xml, &format!("{name}.xml"), base).unwrap_or_else(|e| panic!("{name}: {e:?}"));
    assert!(sf.warnings.is_empty(), "{name}: loader warnings {:?}", sf.warnings);
    sf.scene.build_accel(Accel::Bvh);
    let (w, h, reference) = read_image(&ref_path).unwrap();
    assert_eq!(
        (w, h),
        (sf.camera.width, sf.camera.height),
        "{name}: reference size against the scene's"
    );
    assert_eq!(
        sf.render.trace.max_depth as u64,
        sc["integrator"]["max_depth"].as_u64().unwrap()
    );
    Peer {
        name,
        sf,
        reference,
        q_max: Q_MAX,
    }
}

fn settings(peer: &Peer, spp: u32, seed: u64) -> RenderSettings {
    RenderSettings {
        spp,
        seed,
        threads: 0,
        integrator: glint_core::integrator::Integrator::Path,
        trace: peer.sf.render.trace,
        sampler: SamplerKind::Sobol,
        filter: glint_core::filter::Filter::Box { radius: 0.5 },
        ..RenderSettings::default()
    }
}

/// glint's render with `render()`, as `glint render --integrator path --filter box` does it.
fn render_glint(peer: &Peer, spp: u32, seed: u64) -> Vec<[f32; 3]> {
    let s = settings(peer, spp, seed);
    let (film, stats) = render(&peer.sf.scene, &peer.sf.camera, &s, &|_| {}).unwrap();
    assert_eq!(stats.non_finite_samples, 0, "{}", peer.name);
    film.pixels
}

/// The same render as [`render_glint`], sample for sample (same sampler seeding, box filter
/// offsets, order of summation), but through `path::radiance_mis::<NEE_MIS>`: with `false`
/// the light samples lose their MIS weight. `render()` has no way to call the biased version,
/// and should have none.
fn render_mis<const BUG: u8>(peer: &Peer, spp: u32, seed: u64) -> Vec<[f32; 3]> {
    let s = settings(peer, spp, seed);
    let (scene, camera) = (&peer.sf.scene, &peer.sf.camera);
    let lights = LightTable::new(scene);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut pixels = vec![[0.0f32; 3]; w * h];
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let rows_per = h.div_ceil(threads);
    std::thread::scope(|scope| {
        for (chunk_i, chunk) in pixels.chunks_mut(rows_per * w).enumerate() {
            let (lights, s) = (&lights, &s);
            scope.spawn(move || {
                for (i, px) in chunk.iter_mut().enumerate() {
                    let p = chunk_i * rows_per * w + i;
                    let (x, y) = ((p % w) as f32, (p / w) as f32);
                    let mut sum = [0.0f64; 3];
                    let mut weight = 0.0f64;
                    for index in 0..spp {
                        let mut sampler = PixelSampler::new(s.sampler, s.seed, p as u64, index);
                        let u_film = sampler.next_2d();
                        let u_lens = sampler.next_2d();
                        let off = |u: f32| ((2.0 * u - 1.0) * 0.5f32).clamp(-0.5, 0.5);
                        let ray = camera.ray_lens(x + 0.5 + off(u_film[0]), y + 0.5 + off(u_film[1]), u_lens);
                        let mut first = FirstHit::default();
                        let l = glint_core::path::radiance_mis::<_, _, BUG>(
                            scene,
                            lights,
                            &ray,
                            &s.trace,
                            &mut sampler,
                            &mut NoObserver::default(),
                            &mut first,
                        );
                        if l.is_finite() && first.normal.is_finite() && first.depth.is_finite() {
                            for c in 0..3 {
                                sum[c] += l[c] as f64;
                            }
                            weight += 1.0;
                        }
                    }
                    if weight > 0.0 {
                        *px = sum.map(|c| (c / weight) as f32);
                    }
                }
            });
        }
    });
    pixels
}

// ---------------------------------------------------------------------------------------
// The statistic.

/// How a render compares with the reference.
#[derive(Clone, Copy, Debug)]
struct Verdict {
    /// Normalised block error: the mean over blocks and channels of t^2, t = (block mean of
    /// glint - reference) / (its standard error from the block's pixel spread).
    q: f64,
    /// Per channel: mean of glint - reference over the image, in standard errors.
    z: [f64; 3],
    /// Per channel: mean of glint / mean of the reference.
    ratio: [f64; 3],
    /// The bound on q ([`Q_MAX`] unless [`Verdict::with_q_max`] says otherwise).
    q_max: f64,
}

impl Verdict {
    fn passes(&self) -> bool {
        self.q <= self.q_max && self.z.iter().all(|z| z.abs() <= Z_MAX)
    }

    fn with_q_max(self, q_max: f64) -> Verdict {
        Verdict { q_max, ..self }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "q {:.3} (max {}), z {:+.2} {:+.2} {:+.2} (max {Z_MAX}), mean ratio {:.5} {:.5} {:.5}",
            self.q, self.q_max, self.z[0], self.z[1], self.z[2], self.ratio[0], self.ratio[1], self.ratio[2]
        )
    }
}

fn compare(w: usize, h: usize, glint: &[[f32; 3]], reference: &[[f32; 3]]) -> Verdict {
    assert_eq!(glint.len(), w * h);
    assert_eq!(reference.len(), w * h);
    let mut q_sum = 0.0;
    let mut q_terms = 0usize;
    let mut mean_d = [0.0f64; 3];
    let mut var_mean = [0.0f64; 3];
    let mut sum_g = [0.0f64; 3];
    let mut sum_r = [0.0f64; 3];
    let n_total = (w * h) as f64;
    for by in (0..h).step_by(BLOCK) {
        for bx in (0..w).step_by(BLOCK) {
            let (y1, x1) = ((by + BLOCK).min(h), (bx + BLOCK).min(w));
            let n = ((y1 - by) * (x1 - bx)) as f64;
            for c in 0..3 {
                let (mut s, mut s2, mut sr) = (0.0f64, 0.0f64, 0.0f64);
                for y in by..y1 {
                    for x in bx..x1 {
                        let (g, r) = (glint[y * w + x][c] as f64, reference[y * w + x][c] as f64);
                        let d = g - r;
                        s += d;
                        s2 += d * d;
                        sr += r;
                        sum_g[c] += g;
                        sum_r[c] += r;
                    }
                }
                mean_d[c] += s / n_total;
                if n < 2.0 {
                    continue;
                }
                let m = s / n;
                // Sample variance of the pixel differences, and the block mean's.
                let var_px = ((s2 - s * m) / (n - 1.0)).max(0.0);
                var_mean[c] += n * var_px / (n_total * n_total);
                // The floor stands for float rounding: a block whose pixels are exact in both
                // images (all sky) has no spread and must not divide by zero.
                let rm = sr / n;
                let var_block = var_px / n + (1e-4 * rm).powi(2) + 1e-20;
                q_sum += m * m / var_block;
                q_terms += 1;
            }
        }
    }
    Verdict {
        q: q_sum / q_terms.max(1) as f64,
        z: [0, 1, 2].map(|c| mean_d[c] / var_mean[c].sqrt().max(1e-30)),
        ratio: [0, 1, 2].map(|c| sum_g[c] / sum_r[c]),
        q_max: Q_MAX,
    }
}

fn scaled(img: &[[f32; 3]], k: f32) -> Vec<[f32; 3]> {
    img.iter().map(|p| p.map(|c| c * k)).collect()
}

fn swapped(img: &[[f32; 3]], a: usize, b: usize) -> Vec<[f32; 3]> {
    img.iter()
        .map(|p| {
            let mut q = *p;
            q.swap(a, b);
            q
        })
        .collect()
}

fn spp_of(name: &str) -> u32 {
    SPP.iter().find(|(n, _)| *n == name).map(|(_, s)| *s).unwrap()
}

/// The correct render passes; the same render with 2 % less energy, or with R and G or R and
/// B swapped, fails.
fn guard(name: &'static str) {
    let Some(peers) = peers() else { return };
    guard_peer(&load(&peers, name), spp_of(name));
}

/// [`guard`] of a loaded scene at `spp`.
fn guard_peer(peer: &Peer, spp: u32) {
    let name = peer.name;
    let (w, h) = (peer.sf.camera.width as usize, peer.sf.camera.height as usize);
    let t = std::time::Instant::now();
    let img = render_glint(peer, spp, 1);
    let secs = t.elapsed().as_secs_f64();
    let v = compare(w, h, &img, &peer.reference).with_q_max(peer.q_max);
    eprintln!("{name}: glint {w}x{h} at {spp} spp ({secs:.1} s): {v}");
    let mut failures = Vec::new();
    if !v.passes() {
        failures.push(format!("{name}: glint disagrees with the Mitsuba reference: {v}"));
    }
    for (label, bad) in [
        ("x 0.98", scaled(&img, 0.98)),
        ("R<->G", swapped(&img, 0, 1)),
        ("R<->B", swapped(&img, 0, 2)),
    ] {
        let vb = compare(w, h, &bad, &peer.reference).with_q_max(peer.q_max);
        eprintln!("{name}: negative control {label}: {vb}");
        if vb.passes() {
            failures.push(format!("{name}: negative control {label} passes the guard: {vb}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn cornell_agrees_with_mitsuba() {
    guard("cornell");
}

#[test]
fn seed_spheres_agrees_with_mitsuba() {
    guard("seed-spheres");
}

#[test]
fn many_spheres_agrees_with_mitsuba() {
    guard("many-spheres");
}

/// The guard for the GPU path tracer (glint-gpu, docs/gpu.md): the same scene, settings,
/// statistic and thresholds (its sampler is the CPU's own, value for value, but its f32
/// arithmetic differs in the last bits, so its image is another sample of the same estimate;
/// the statistic estimates the noise from the difference image). Skipped,
/// saying so, where wgpu finds no adapter (lavapipe, `mesa-vulkan-drivers`, is one).
fn gpu_guard(name: &'static str) {
    let Some(peers) = peers() else { return };
    let peer = load(&peers, name);
    let Some(film) = render_gpu(&peer, spp_of(name), 1, 0) else {
        return;
    };
    let (w, h) = (peer.sf.camera.width as usize, peer.sf.camera.height as usize);
    let v = compare(w, h, &film, &peer.reference);
    assert!(v.passes(), "{name}: the GPU disagrees with the Mitsuba reference: {v}");
    let dark = compare(w, h, &scaled(&film, 0.98), &peer.reference);
    assert!(!dark.passes(), "{name}: the GPU image x 0.98 passes the guard: {dark}");
}

/// The GPU's render of `peer` with [`settings`], as `glint render --device gpu` makes it
/// (`glint_gpu::render_checked`: the refusals, then the process's shared device), or with
/// `bug` (a `glint_gpu::bug`, not 0) the same render with that deliberate bug. `None`, the
/// skip recorded, where wgpu finds no adapter. Prints the statistic against the reference.
fn render_gpu(peer: &Peer, spp: u32, seed: u64, bug: u32) -> Option<Vec<[f32; 3]>> {
    let name = peer.name;
    let (scene, camera) = (&peer.sf.scene, &peer.sf.camera);
    let s = settings(peer, spp, seed);
    let t = std::time::Instant::now();
    let rendered = if bug == 0 {
        glint_gpu::render_checked(scene, camera, &s, &|_| {}).map(|(film, stats, _)| (film, stats))
    } else {
        glint_gpu::shared().and_then(|gpu| gpu.render_with_bug(scene, camera, &s, &|_| {}, bug))
    };
    let (film, stats) = match rendered {
        Ok(r) => r,
        Err(glint_gpu::GpuError::NoAdapter(e)) => {
            common::skip(&format!("{}: {e}", glint_gpu::NO_ADAPTER_HINT));
            return None;
        }
        Err(e) => panic!("{name} on the GPU: {e}"),
    };
    assert_eq!(stats.non_finite_samples, 0, "{name}");
    let (w, h) = (camera.width as usize, camera.height as usize);
    let adapter = glint_gpu::shared().map_or_else(|_| "?".to_string(), |g| g.adapter().name.clone());
    eprintln!(
        "{name}: GPU ({adapter}{}) {w}x{h} at {spp} spp, seed {seed} ({:.1} s): {}",
        if bug == 0 {
            String::new()
        } else {
            format!(", bug {bug}")
        },
        t.elapsed().as_secs_f64(),
        compare(w, h, &film.pixels, &peer.reference).with_q_max(peer.q_max)
    );
    Some(film.pixels)
}

#[test]
fn cornell_on_the_gpu_agrees_with_mitsuba() {
    gpu_guard("cornell");
}

/// Ignored to keep the suite short on lavapipe (22 s on a quiet 2-core machine, more under
/// load: run it with `--ignored`; it passed: q 0.675, z -0.11 +0.47 +0.44, mean ratio 1.0000):
/// seed-spheres uses only what the kernel implements (glass, mirrors, a point light, a
/// constant environment), so it is the next scene to guard by default once a real GPU runs CI.
#[test]
#[ignore]
fn seed_spheres_on_the_gpu_agrees_with_mitsuba() {
    gpu_guard("seed-spheres");
}

// ---------------------------------------------------------------------------------------
// ../shared's Mitsuba XML Cornell boxes, against Mitsuba references stored in this
// repository.

/// ../shared's two Mitsuba 3 XML Cornell boxes, read by glint's Mitsuba loader and compared
/// with `tests/reference/mitsuba/<name>.pfm`: 128x128 renders by Mitsuba 3.9.1
/// (`llvm_ad_rgb`, 8192 spp, the scene's max_depth 6, a box filter: `tools/mitsuba_refs.py`
/// says how), whose noise adds 0.4 % or less to the difference's variance (the statistic
/// includes it). glint renders at `size` square (the reference binned to it: with a box
/// filter, a 2x2 bin of pixels is the pixel of the half-size image), `spp`, Sobol, seed 1,
/// box filter, and passes with q <= `q_max`, |z| <= [`Z_MAX`].
///
/// Measured (`calibrate_xml`, seeds 1-10, the CPU; the GPU's q and z equal the CPU's to
/// 0.001 and 0.01 for seeds 1-3, correct and with the bug, on lavapipe: docs/gpu.md):
///
/// | scene | size, spp | q: range (mean) | max abs z | x 0.98: q; the smallest over seeds of the largest abs z | no BSDF-sample MIS weight: q; smallest z |
/// |---|---|---|---|---|---|
/// | cbox-rgb | 128, 32 | 0.940-1.197 (1.06) | 2.29 | 6.70-7.41; 17.8 | 22.3-23.2; +58 |
/// | cbox-spheres | 64, 128 | 0.987-1.994 (1.53) | 2.25 | 2.33-3.95; 7.0 | 95.7-102.6; +59 |
/// | envlit | 128, 32 | 0.621-0.828 (0.74) | 1.88 | 8643-8678; 49.9 | 450-480; +194 |
///
/// * cbox-rgb, the measured Cornell box (RGB variant: Cornell's coordinates in mm, blocks
///   with per-face normals, the lamp in a coplanar opening), is like the peers' cornell:
///   the guard's own bounds (q 1.3 is 0.10 above the largest q measured).
/// * cbox-spheres (a mirror and a glass sphere) is heavy-tailed: light that the glass
///   sphere focuses from the lamp onto the walls is found only by BSDF sampling, rarely and
///   with a large weight, so an 8x8 block's own pixel spread underestimates the spread of
///   its mean, and q grows above 1 without any bias. At 128x128 and 32 spp q was 3.9-8.8
///   over the ten seeds (|z| up to 3.5); at 64x64 and 128 spp (the same samples, 4x per
///   block) 1.0-2.0, so it runs there with q <= 2.5 (0.5 above the largest measured, 3 of
///   its standard deviations, 0.32, above the mean). There q does not catch the image x 0.98
///   (2.3-4.0), but z does (7.0 or more in some channel for every seed), and q catches a
///   missing MIS weight 40-fold.
/// * envlit, the repository's environment-lit scene (`tests/reference/mitsuba/envlit.xml`: a
///   64x32 sky with a soft sun, importance-sampled, over a diffuse, a rough conductor and a
///   plastic sphere; no ../shared needed, so it never skips), has the guard's own bounds.
///   Its q sits below 1: with a smooth sky the Sobol samples' errors are smaller than the
///   spread of an 8x8 block's pixels says (stratification), which only makes q stricter
///   about a bias; the image x 0.98 gives q above 8000, a missing MIS weight (the sky found
///   by BSDF sampling counted with weight 1, 18-24 % too bright) above 450.
const XML_SCENES: [XmlScene; 3] = [
    XmlScene {
        name: "cbox-rgb",
        file: "cornell-box-mitsuba3-measured/cbox-rgb.xml",
        in_repo: false,
        size: 128,
        spp: 32,
        q_max: Q_MAX,
    },
    XmlScene {
        name: "cbox-spheres",
        file: "mitsuba3-cbox-spheres/cbox.xml",
        in_repo: false,
        size: 64,
        spp: 128,
        q_max: 2.5,
    },
    XmlScene {
        name: "envlit",
        file: "tests/reference/mitsuba/envlit.xml",
        in_repo: true,
        size: 128,
        spp: 32,
        q_max: Q_MAX,
    },
];

/// One of [`XML_SCENES`]: its reference name, its file (under ../shared/scenes, or under
/// this crate when `in_repo`), the size and spp glint renders it at and its bound on q.
struct XmlScene {
    name: &'static str,
    file: &'static str,
    in_repo: bool,
    size: u32,
    spp: u32,
    q_max: f64,
}

/// The side of the stored references.
const XML_REFERENCE_SIZE: u32 = 128;

/// One of [`XML_SCENES`] at its size, with its stored reference binned to it; `None`, the
/// skip recorded, without ../shared.
fn load_xml(x: &XmlScene) -> Option<Peer> {
    let path = if x.in_repo {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(x.file)
    } else {
        common::shared_scene(x.file)?
    };
    let mut sf = glint_io::formats::load(&path).unwrap_or_else(|e| panic!("{}: {e}", x.file));
    sf.camera = sf.camera.with_size(x.size, x.size).unwrap();
    sf.scene.build_accel(Accel::Bvh);
    assert_eq!(
        sf.render.trace.max_depth, 6,
        "{}: the max_depth of the reference",
        x.file
    );
    let ref_path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/reference/mitsuba/{}.pfm", x.name));
    let (w, h, full) = read_image(&ref_path).unwrap_or_else(|e| panic!("{}: {e}", ref_path.display()));
    let n0 = XML_REFERENCE_SIZE as usize;
    assert_eq!((w as usize, h as usize), (n0, n0), "{}", ref_path.display());
    let (n, k) = (x.size as usize, n0 / x.size as usize);
    assert_eq!(n * k, n0, "a size that divides the reference's");
    let mut reference = vec![[0.0f32; 3]; n * n];
    for (i, p) in full.iter().enumerate() {
        let r = &mut reference[(i / n0 / k) * n + (i % n0) / k];
        for c in 0..3 {
            r[c] += p[c] / (k * k) as f32;
        }
    }
    Some(Peer {
        name: x.name,
        sf,
        reference,
        q_max: x.q_max,
    })
}

/// The CPU path tracer on the XML Cornell boxes: passes; x 0.98 and swapped channels fail.
#[test]
fn the_shared_xml_cornell_boxes_agree_with_mitsuba() {
    for x in XML_SCENES.iter().filter(|x| !x.in_repo) {
        let Some(peer) = load_xml(x) else { return };
        guard_peer(&peer, x.spp);
    }
}

/// The CPU path tracer on the environment-lit scene: passes; x 0.98 and swapped channels fail.
#[test]
fn the_environment_lit_scene_agrees_with_mitsuba() {
    let peer = load_xml(&XML_SCENES[2]).expect("a scene of the repository");
    guard_peer(&peer, XML_SCENES[2].spp);
}

/// The GPU path tracer (`--device gpu`) on one XML Cornell box: passes; the image x 0.98
/// fails, and so does the render with `glint_gpu::bug::NO_BSDF_SAMPLE_WEIGHT` when `bug`
/// (lamp hits found by BSDF sampling with weight 1: 35-50 % too bright).
fn xml_gpu_guard(x: &XmlScene, bug: bool) {
    let Some(peer) = load_xml(x) else { return };
    let Some(img) = render_gpu(&peer, x.spp, 1, 0) else {
        return;
    };
    let n = x.size as usize;
    let v = compare(n, n, &img, &peer.reference).with_q_max(x.q_max);
    assert!(
        v.passes(),
        "{}: the GPU disagrees with the Mitsuba reference: {v}",
        x.name
    );
    let dark = compare(n, n, &scaled(&img, 0.98), &peer.reference).with_q_max(x.q_max);
    eprintln!("{}: the GPU image x 0.98: {dark}", x.name);
    assert!(
        !dark.passes(),
        "{}: the GPU image x 0.98 passes the guard: {dark}",
        x.name
    );
    if bug {
        let bad = render_gpu(&peer, x.spp, 1, glint_gpu::bug::NO_BSDF_SAMPLE_WEIGHT).expect("an adapter");
        let v = compare(n, n, &bad, &peer.reference).with_q_max(x.q_max);
        assert!(
            !v.passes(),
            "{}: the GPU without the BSDF sample's MIS weight passes: {v}",
            x.name
        );
    }
}

#[test]
fn cbox_rgb_on_the_gpu_agrees_with_mitsuba() {
    xml_gpu_guard(&XML_SCENES[0], true);
}

#[test]
fn cbox_spheres_on_the_gpu_agrees_with_mitsuba() {
    xml_gpu_guard(&XML_SCENES[1], false);
}

/// The environment map's importance sampling and MIS on the GPU, against Mitsuba.
#[test]
fn the_environment_lit_scene_on_the_gpu_agrees_with_mitsuba() {
    xml_gpu_guard(&XML_SCENES[2], true);
}

/// Calibration of the XML Cornell boxes' tests (not part of the suite): seeds 1..=N
/// (GLINT_GUARD_SEEDS, default 10) on the CPU, and on the GPU too with GLINT_GUARD_GPU=1,
/// with the negative controls; GLINT_GUARD_SIZE and GLINT_GUARD_SPP override each scene's,
/// GLINT_GUARD_ONLY=name runs one scene.
///     cargo test -p glint-io --test peers_guard -- --ignored --nocapture calibrate_xml
#[test]
#[ignore]
fn calibrate_xml() {
    let var = |name: &str| std::env::var(name).ok().and_then(|s| s.parse::<u64>().ok());
    let seeds = var("GLINT_GUARD_SEEDS").unwrap_or(10);
    let on_gpu = var("GLINT_GUARD_GPU") == Some(1);
    let only = std::env::var("GLINT_GUARD_ONLY").ok();
    for x in XML_SCENES
        .iter()
        .filter(|x| only.as_deref().is_none_or(|o| o == x.name))
    {
        let x = XmlScene {
            size: var("GLINT_GUARD_SIZE").map_or(x.size, |v| v as u32),
            spp: var("GLINT_GUARD_SPP").map_or(x.spp, |v| v as u32),
            ..*x
        };
        let Some(peer) = load_xml(&x) else { return };
        let (n, name, spp) = (x.size as usize, x.name, x.spp);
        let v = |img: &[[f32; 3]]| compare(n, n, img, &peer.reference).with_q_max(x.q_max);
        for seed in 1..=seeds {
            let img = render_glint(&peer, spp, seed);
            println!("CAL {name} {n} {spp} cpu seed {seed}: {}", v(&img));
            println!("CAL {name} {n} {spp} cpu seed {seed} x0.98: {}", v(&scaled(&img, 0.98)));
            let bad = render_mis::<{ mis_bug::NO_BSDF_SAMPLE_WEIGHT }>(&peer, spp, seed);
            println!("CAL {name} {n} {spp} cpu seed {seed} no-bsdf-w: {}", v(&bad));
            if !on_gpu {
                continue;
            }
            if let Some(img) = render_gpu(&peer, spp, seed, 0) {
                println!("CAL {name} {n} {spp} gpu seed {seed}: {}", v(&img));
                let bad = render_gpu(&peer, spp, seed, glint_gpu::bug::NO_BSDF_SAMPLE_WEIGHT).unwrap();
                println!("CAL {name} {n} {spp} gpu seed {seed} no-bsdf-w: {}", v(&bad));
            }
        }
    }
}

/// Renders `name` with `BUG` and asserts that the guard rejects it.
fn missing_weight_fails<const BUG: u8>(name: &'static str, label: &str) {
    let Some(peers) = peers() else { return };
    let peer = load(&peers, name);
    let (w, h) = (peer.sf.camera.width as usize, peer.sf.camera.height as usize);
    let bad = render_mis::<BUG>(&peer, spp_of(name), 1);
    let v = compare(w, h, &bad, &peer.reference);
    eprintln!("{name}: negative control {label}: {v}");
    assert!(!v.passes(), "{name}: a render {label} passes the guard: {v}");
}

/// Lamp hits found by BSDF sampling counted with weight 1: cornell is far too bright.
#[test]
fn missing_bsdf_sample_mis_weight_fails() {
    missing_weight_fails::<{ mis_bug::NO_BSDF_SAMPLE_WEIGHT }>("cornell", "without the BSDF sample's MIS weight");
}

/// Light samples (here of the sky) counted with weight 1: seed-spheres is too bright.
#[test]
fn missing_light_sample_mis_weight_fails() {
    missing_weight_fails::<{ mis_bug::NO_LIGHT_SAMPLE_WEIGHT }>(
        "seed-spheres",
        "without the light sample's MIS weight",
    );
}

/// The control's render loop is `render()`'s: with the weight in, the same pixels.
#[test]
fn control_loop_renders_as_render_does() {
    let Some(peers) = peers() else { return };
    let mut peer = load(&peers, "cornell");
    peer.sf.camera = peer.sf.camera.with_size(32, 32).unwrap();
    let a = render_glint(&peer, 4, 3);
    let b = render_mis::<{ mis_bug::NONE }>(&peer, 4, 3);
    assert_eq!(a, b);
}

/// Calibration (not part of the suite): renders every scene with seeds 1..=N (N from
/// GLINT_GUARD_SEEDS, default 8) at GLINT_GUARD_SPP (default: the suite's) and prints the
/// statistic for the correct renders and the negative controls.
///     cargo test --release -p glint-io --test peers_guard -- --ignored --nocapture calibrate
#[test]
#[ignore]
fn calibrate() {
    let Some(peers) = peers() else { return };
    let seeds: u64 = std::env::var("GLINT_GUARD_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(8);
    let spp_env: Option<u32> = std::env::var("GLINT_GUARD_SPP").ok().and_then(|s| s.parse().ok());
    let only = std::env::var("GLINT_GUARD_SCENES").ok();
    for (name, spp) in SPP {
        if only.as_deref().is_some_and(|o| !o.split(',').any(|x| x == name)) {
            continue;
        }
        let spp = spp_env.unwrap_or(spp);
        let peer = load(&peers, name);
        let (w, h) = (peer.sf.camera.width as usize, peer.sf.camera.height as usize);
        for seed in 1..=seeds {
            let t = std::time::Instant::now();
            let img = render_glint(&peer, spp, seed);
            let secs = t.elapsed().as_secs_f64();
            println!(
                "CAL {name} spp {spp} seed {seed} ok ({secs:.1} s): {}",
                compare(w, h, &img, &peer.reference)
            );
            for (label, bad) in [
                ("x0.98", scaled(&img, 0.98)),
                ("RG", swapped(&img, 0, 1)),
                ("RB", swapped(&img, 0, 2)),
            ] {
                println!(
                    "CAL {name} spp {spp} seed {seed} {label}: {}",
                    compare(w, h, &bad, &peer.reference)
                );
            }
            let bad = render_mis::<{ mis_bug::NO_LIGHT_SAMPLE_WEIGHT }>(&peer, spp, seed);
            println!(
                "CAL {name} spp {spp} seed {seed} no-nee-w: {}",
                compare(w, h, &bad, &peer.reference)
            );
            let bad = render_mis::<{ mis_bug::NO_BSDF_SAMPLE_WEIGHT }>(&peer, spp, seed);
            println!(
                "CAL {name} spp {spp} seed {seed} no-bsdf-w: {}",
                compare(w, h, &bad, &peer.reference)
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// scenes/envmap-mesh.toml and ../shared's textured glTF models: in peers_guard/models.rs.
#[path = "peers_guard/models.rs"]
mod models;
