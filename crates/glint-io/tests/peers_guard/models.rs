//! scenes/envmap-mesh.toml and ../shared's textured glTF models, against Mitsuba references
//! stored in this repository (tools/mitsuba_refs.py: the TOML written as Mitsuba XML, the
//! glTF model exported as PLY with the glTF metallic-roughness BRDF written from the spec as
//! a Mitsuba Python BSDF, tools/mitsuba_gltf.py), on the CPU and the GPU, with the statistic,
//! helpers and bounds of the parent module. Measured q and z, controls: docs/validation.md.

use super::*;

/// `tests/reference/mitsuba/<name>.pfm` (`w0` x `h0`) averaged over k x k bins to `w` x `h`
/// (a box filter makes the bin of a big image's pixels the pixel of the small one).
fn binned_reference(name: &str, (w0, h0): (u32, u32), (w, h): (u32, u32)) -> Vec<[f32; 3]> {
    let ref_path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/reference/mitsuba/{name}.pfm"));
    let (rw, rh, full) = read_image(&ref_path).unwrap_or_else(|e| panic!("{}: {e}", ref_path.display()));
    assert_eq!((rw, rh), (w0, h0), "{}", ref_path.display());
    let k = (w0 / w) as usize;
    assert!(
        w as usize * k == w0 as usize && h as usize * k == h0 as usize,
        "a size that divides the reference's"
    );
    let (w0, w) = (w0 as usize, w as usize);
    let mut reference = vec![[0.0f32; 3]; w * h as usize];
    for (i, p) in full.iter().enumerate() {
        let r = &mut reference[(i / w0 / k) * w + (i % w0) / k];
        for c in 0..3 {
            r[c] += p[c] / (k * k) as f32;
        }
    }
    reference
}

/// scenes/envmap-mesh.toml's reference size (a third of its 480x360).
const ENVMAP_MESH_REFERENCE: (u32, u32) = (160, 120);

/// scenes/envmap-mesh.toml, read by glint as it is (linear radiance: its tonemap is not
/// applied), at `size`, with its Mitsuba reference binned to it.
fn load_envmap_mesh(size: (u32, u32)) -> Peer {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/envmap-mesh.toml");
    let mut sf = glint_io::formats::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    assert_eq!(sf.render.trace.max_depth, 8, "the max_depth of the reference");
    sf.camera = sf.camera.with_size(size.0, size.1).unwrap();
    sf.scene.build_accel(Accel::Bvh);
    Peer {
        name: "envmap-mesh",
        sf,
        reference: binned_reference("envmap-mesh", ENVMAP_MESH_REFERENCE, size),
        q_max: ENVMAP_MESH_Q_MAX,
    }
}

/// envmap-mesh's bound on q. Its pixel noise is heavy-tailed (the rough copper reflects the
/// map's small, bright sun): 10 seeds at 160x120 and 32 spp gave q 0.87-1.18 (mean 1.02,
/// standard deviation 0.10, against 0.03 on the peers' scenes), so the guard's 1.3 would sit
/// only 1.2 of those above the largest; 1.5 is 0.32 above it and 4.7 standard deviations above
/// the mean. The controls are far beyond it (x 0.98: q 679-683; the sky found by BSDF
/// sampling without its MIS weight: q 9.0-10.0, z +41 on average).
const ENVMAP_MESH_Q_MAX: f64 = 1.5;

/// The size and spp of envmap-mesh's tests.
const ENVMAP_MESH_TEST: ((u32, u32), u32) = ((160, 120), 32);

/// The CPU path tracer on scenes/envmap-mesh.toml (gems in rough copper, red plastic and
/// diffuse under a map): passes; x 0.98 and swapped channels fail.
#[test]
fn the_envmap_mesh_scene_agrees_with_mitsuba() {
    let (size, spp) = ENVMAP_MESH_TEST;
    guard_peer(&load_envmap_mesh(size), spp);
}

/// The GPU on scenes/envmap-mesh.toml: passes; x 0.98 and the sky found by BSDF sampling
/// without its MIS weight fail.
#[test]
fn the_envmap_mesh_scene_on_the_gpu_agrees_with_mitsuba() {
    let (size, spp) = ENVMAP_MESH_TEST;
    gpu_guard_peer(&load_envmap_mesh(size), spp, true);
}

/// [`xml_gpu_guard`] for a loaded scene of any size.
fn gpu_guard_peer(peer: &Peer, spp: u32, bug: bool) {
    let Some(img) = render_gpu(peer, spp, 1, 0) else {
        return;
    };
    let (w, h) = (peer.sf.camera.width as usize, peer.sf.camera.height as usize);
    let name = peer.name;
    let v = compare(w, h, &img, &peer.reference).with_q_max(peer.q_max);
    assert!(v.passes(), "{name}: the GPU disagrees with the Mitsuba reference: {v}");
    let dark = compare(w, h, &scaled(&img, 0.98), &peer.reference).with_q_max(peer.q_max);
    eprintln!("{name}: the GPU image x 0.98: {dark}");
    assert!(!dark.passes(), "{name}: the GPU image x 0.98 passes the guard: {dark}");
    if bug {
        let bad = render_gpu(peer, spp, 1, glint_gpu::bug::NO_BSDF_SAMPLE_WEIGHT).expect("an adapter");
        let v = compare(w, h, &bad, &peer.reference).with_q_max(peer.q_max);
        assert!(
            !v.passes(),
            "{name}: the GPU without the BSDF sample's MIS weight passes: {v}"
        );
    }
}

/// A glTF model of ../shared on a stage (`tests/reference/mitsuba/gltf-stage.xml`: camera,
/// floor, constant sky, rectangle lamp), against the reference `name`.
struct GltfModel {
    name: &'static str,
    /// Under ../shared/scenes.
    file: &'static str,
    /// Under tests/reference/mitsuba.
    stage: &'static str,
    /// The base colour texture's image, beside `file` (for the wrong-decode control).
    base_color_image: &'static str,
    size: u32,
    spp: u32,
}

/// The models guarded. WaterBottle: one material with a base colour texture (sRGB) and a
/// packed occlusion-roughness-metallic texture (linear, G roughness, B metallic: metal cap
/// and label, dielectric plastic), 4510 triangles. BoxTextured: a base colour texture
/// (with an explicit sampler: linear, repeat) on a fully rough dielectric (metallic 0,
/// roughness 1), under a node with a matrix.
const GLTF_MODELS: [GltfModel; 2] = [
    GltfModel {
        name: "gltf-waterbottle",
        file: "gltf-WaterBottle/glTF/WaterBottle.gltf",
        stage: "gltf-stage.xml",
        base_color_image: "WaterBottle_baseColor.png",
        size: 128,
        spp: 32,
    },
    GltfModel {
        name: "gltf-boxtextured",
        file: "gltf-BoxTextured/glTF/BoxTextured.gltf",
        stage: "gltf-stage-box.xml",
        base_color_image: "CesiumLogoFlat.png",
        size: 128,
        spp: 32,
    },
];

/// A deliberate error in how glint's side reads the model (a negative control).
#[derive(Clone, Copy, PartialEq, Debug)]
enum GltfControl {
    None,
    /// Metallic read from G and roughness from B.
    SwapMetallicRoughness,
    /// The base colour texture read as linear (its sRGB decoding skipped).
    BaseColorAsLinear,
}

/// The model as glint's glTF loader reads it, placed on the stage, with the test's
/// overrides, which the Mitsuba side has too (tools/mitsuba_gltf.py, `model_xml`): no
/// normal map (glint builds its tangent frame from dP/du, Mitsuba's PLY has no tangents:
/// not the same frame), no emission (WaterBottle's emissive label: dropped on both sides);
/// the occlusion texture glint ignores anyway (a path tracer finds occlusion itself), and
/// so does the reference. `None`, the skip recorded, without ../shared.
fn load_gltf_model(m: &GltfModel, control: GltfControl) -> Option<Peer> {
    let gltf = common::shared_scene(m.file)?;
    let stage = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference/mitsuba")
        .join(m.stage);
    let mut sf = glint_io::formats::load(&stage).unwrap_or_else(|e| panic!("{e}"));
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    assert_eq!(sf.render.trace.max_depth, 6);
    sf.camera = sf.camera.with_size(m.size, m.size).unwrap();
    let model = glint_io::formats::load(&gltf).unwrap_or_else(|e| panic!("{e}"));
    assert!(model.warnings.is_empty(), "{}: {:?}", m.file, model.warnings);
    let linear = (control == GltfControl::BaseColorAsLinear).then(|| {
        let png = gltf.with_file_name(m.base_color_image);
        std::sync::Arc::new(
            glint_io::image_in::load_texture(&png, false, glint_core::image_texture::Wrap::Repeat).unwrap(),
        )
    });
    let mut added = 0;
    for o in &model.scene.objects {
        let mut mat = model.scene.materials[o.material as usize].clone();
        let glint_core::material::Material::MetalRough {
            base_color,
            metallic,
            roughness,
            normal_map,
            ..
        } = &mut mat
        else {
            panic!("{}: {:?} is not a metal-rough material", m.file, mat)
        };
        *normal_map = None;
        if control == GltfControl::SwapMetallicRoughness {
            std::mem::swap(metallic, roughness);
        }
        if let (Some(img), glint_core::texture::Texture::Image { image, .. }) = (&linear, base_color) {
            *image = img.clone();
        }
        let id = sf.scene.add_material(format!("{} {}", m.name, o.name), mat);
        let oid = sf.scene.add_object(&o.name, o.shape.clone(), id);
        sf.scene.objects[oid as usize].two_sided = o.two_sided;
        added += 1;
    }
    assert!(added > 0, "{}: no objects", m.file);
    sf.scene.build_accel(Accel::Bvh);
    Some(Peer {
        name: m.name,
        sf,
        reference: binned_reference(m.name, (XML_REFERENCE_SIZE, XML_REFERENCE_SIZE), (m.size, m.size)),
        q_max: Q_MAX,
    })
}

/// The CPU on the glTF models: passes; x 0.98, swapped channels, the metallic and roughness
/// channels swapped and the base colour read as linear fail.
#[test]
fn the_textured_gltf_models_agree_with_mitsuba() {
    for m in &GLTF_MODELS {
        let Some(peer) = load_gltf_model(m, GltfControl::None) else {
            return;
        };
        guard_peer(&peer, m.spp);
        for control in [GltfControl::SwapMetallicRoughness, GltfControl::BaseColorAsLinear] {
            let bad = load_gltf_model(m, control).unwrap();
            let n = m.size as usize;
            let v = compare(n, n, &render_glint(&bad, m.spp, 1), &bad.reference);
            eprintln!("{}: negative control {control:?}: {v}", m.name);
            assert!(!v.passes(), "{}: negative control {control:?} passes: {v}", m.name);
        }
    }
}

/// The GPU on a glTF model: passes; x 0.98 and the metallic/roughness swap fail.
fn gltf_gpu_guard(m: &GltfModel) {
    let Some(peer) = load_gltf_model(m, GltfControl::None) else {
        return;
    };
    gpu_guard_peer(&peer, m.spp, false);
    let bad = load_gltf_model(m, GltfControl::SwapMetallicRoughness).unwrap();
    let Some(img) = render_gpu(&bad, m.spp, 1, 0) else {
        return;
    };
    let n = m.size as usize;
    let v = compare(n, n, &img, &bad.reference);
    assert!(
        !v.passes(),
        "{}: the GPU with metallic and roughness swapped passes: {v}",
        m.name
    );
}

/// The GPU on WaterBottle (metallic-roughness textures; mostly metal).
#[test]
fn the_textured_gltf_water_bottle_on_the_gpu_agrees_with_mitsuba() {
    gltf_gpu_guard(&GLTF_MODELS[0]);
}

/// The GPU on BoxTextured (a fully rough glTF dielectric): the kernel's glTF dielectric
/// layer with the spec's separable masking-shadowing, as the CPU's (with the
/// height-correlated G it used before it was 0.5 % too bright here and failed; see
/// docs/validation.md).
#[test]
fn the_textured_gltf_box_on_the_gpu_agrees_with_mitsuba() {
    gltf_gpu_guard(&GLTF_MODELS[1]);
}

/// A scene, its spp and its negative-control scenes, by label.
type CalibrationRun = (Peer, u32, Vec<(&'static str, Peer)>);

/// Calibration of the envmap-mesh and glTF tests (not part of the suite): seeds 1..=N
/// (GLINT_GUARD_SEEDS, default 10), the CPU, and the GPU too with GLINT_GUARD_GPU=1;
/// GLINT_GUARD_ONLY=name runs one scene, GLINT_GUARD_SPP overrides the spp; GLINT_GUARD_DUMP=dir writes seed 1's image and the
/// reference there as PNGs (`<name>-glint.png`, `<name>-mitsuba.png`, clamped sRGB), to look at.
///     cargo test -p glint-io --test peers_guard -- --ignored --nocapture calibrate_models
#[test]
#[ignore]
fn calibrate_models() {
    let var = |name: &str| std::env::var(name).ok().and_then(|s| s.parse::<u64>().ok());
    let seeds = var("GLINT_GUARD_SEEDS").unwrap_or(10);
    let on_gpu = var("GLINT_GUARD_GPU") == Some(1);
    let only = std::env::var("GLINT_GUARD_ONLY").ok();
    // (the scene, its spp, its negative-control scenes by label)
    let mut runs: Vec<CalibrationRun> = Vec::new();
    if only.as_deref().is_none_or(|o| o == "envmap-mesh") {
        let (size, spp) = ENVMAP_MESH_TEST;
        runs.push((load_envmap_mesh(size), spp, Vec::new()));
    }
    for m in GLTF_MODELS
        .iter()
        .filter(|m| only.as_deref().is_none_or(|o| o == m.name))
    {
        let Some(peer) = load_gltf_model(m, GltfControl::None) else {
            continue;
        };
        let controls = vec![
            (
                "swap-mr",
                load_gltf_model(m, GltfControl::SwapMetallicRoughness).unwrap(),
            ),
            (
                "srgb-as-linear",
                load_gltf_model(m, GltfControl::BaseColorAsLinear).unwrap(),
            ),
        ];
        runs.push((peer, m.spp, controls));
    }
    let spp_env = var("GLINT_GUARD_SPP").map(|s| s as u32);
    for (peer, spp, controls) in &runs {
        let spp = &spp_env.unwrap_or(*spp);
        let (w, h) = (peer.sf.camera.width as usize, peer.sf.camera.height as usize);
        let name = peer.name;
        let v = |img: &[[f32; 3]]| compare(w, h, img, &peer.reference).with_q_max(peer.q_max);
        for seed in 1..=seeds {
            let img = render_glint(peer, *spp, seed);
            println!("CAL {name} {w}x{h} {spp} cpu seed {seed}: {}", v(&img));
            if let (1, Some(dir)) = (seed, std::env::var_os("GLINT_GUARD_DUMP")) {
                let dir = PathBuf::from(dir);
                let (w, h) = (w as u32, h as u32);
                let png = |label: &str, px: &[[f32; 3]]| {
                    let path = dir.join(format!("{name}-{label}.png"));
                    glint_io::image_out::write_image(&path, w, h, px, Default::default(), 0.0).unwrap();
                };
                png("glint", &img);
                png("mitsuba", &peer.reference);
            }
            println!(
                "CAL {name} {w}x{h} {spp} cpu seed {seed} x0.98: {}",
                v(&scaled(&img, 0.98))
            );
            let bad = render_mis::<{ mis_bug::NO_BSDF_SAMPLE_WEIGHT }>(peer, *spp, seed);
            println!("CAL {name} {w}x{h} {spp} cpu seed {seed} no-bsdf-w: {}", v(&bad));
            for (label, c) in controls {
                println!(
                    "CAL {name} {w}x{h} {spp} cpu seed {seed} {label}: {}",
                    v(&render_glint(c, *spp, seed))
                );
            }
            if on_gpu {
                if let Some(img) = render_gpu(peer, *spp, seed, 0) {
                    println!("CAL {name} {w}x{h} {spp} gpu seed {seed}: {}", v(&img));
                }
            }
        }
    }
}
