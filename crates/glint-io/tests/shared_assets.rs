//! Every asset under ../shared/scenes loads and renders to the image it rendered to when
//! its expectation was stored (tests/reference/assets/*.pfm): counts and bounds are checked,
//! and a small path-traced render is compared by an error metric, never by bytes.
//!
//! Metric (as the example-scene regression test): values mapped by v / (1 + v), RMSE below
//! 0.05 and every channel's mean within 3 %. Renders are deterministic for a seed, so with
//! unchanged code the error is 0; at these settings (48 pixels wide, 32 spp) another seed
//! gives RMSE 0.01-0.04, a lost light or a wrong material far more. To accept an intended
//! change: GLINT_BLESS=1 cargo test -p glint-io --test shared_assets, and look at the PNGs
//! written beside the references. Skips (with a message) when ../shared is absent.

use glint_core::render::{render, RenderSettings};
use glint_core::scene::Accel;
use glint_io::formats::load;
use glint_io::image_out::{read_image, write_image, ToneMap};
use std::path::{Path, PathBuf};

mod common;

fn shared() -> Option<PathBuf> {
    common::shared("scenes")
}

fn map(v: f32) -> f64 {
    let v = v.max(0.0) as f64;
    v / (1.0 + v)
}

/// (file under ../shared/scenes, reference name, objects at least, triangles, lights)
const ASSETS: [(&str, &str, usize, usize, usize); 15] = [
    ("stanford-bunny/bun_zipper.ply", "bunny", 1, 69_451, 1),
    ("stanford-bunny/bun_zipper_res4.ply", "bunny-res4", 1, 948, 1),
    (
        "cornell-box-mcguire-obj/CornellBox-Original.obj",
        "mcguire-obj",
        7,
        36,
        1,
    ),
    ("cornell-box-mitsuba3-measured/cbox.xml", "cbox-spectral", 8, 38, 1),
    ("cornell-box-mitsuba3-measured/cbox-rgb.xml", "cbox-rgb", 8, 38, 1),
    ("mitsuba3-cbox-spheres/cbox.xml", "cbox-spheres", 8, 12, 1),
    ("mitsuba3-cbox-spheres/simple.xml", "teapot-simple", 1, 2256, 2),
    ("pbrt-v4-cornell-box/scene-v4.pbrt", "pbrt-cornell", 8, 36, 1),
    ("pbrt-v4-veach-bidir/scene-v4.pbrt", "pbrt-veach-bidir", 14, 11_544, 2),
    ("gltf-Box/glTF/Box.gltf", "gltf-box", 1, 12, 1),
    ("gltf-Box/glTF-Binary/Box.glb", "gltf-box", 1, 12, 1),
    ("gltf-BoxTextured/glTF/BoxTextured.gltf", "gltf-box-textured", 1, 12, 1),
    (
        "gltf-DamagedHelmet/glTF-Binary/DamagedHelmet.glb",
        "gltf-helmet",
        1,
        15_452,
        1,
    ),
    (
        "gltf-WaterBottle/glTF/WaterBottle.gltf",
        "gltf-water-bottle",
        1,
        4_510,
        1,
    ),
    (
        "gltf-NormalTangentTest/glTF-Binary/NormalTangentTest.glb",
        "gltf-normal-tangent",
        1,
        7_774,
        1,
    ),
];

#[test]
fn every_shared_asset_loads_and_renders_as_expected() {
    let Some(root) = shared() else { return };
    let bless = std::env::var_os("GLINT_BLESS").is_some();
    let refs = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/assets");
    let mut failures = Vec::new();
    for (file, name, objects, triangles, lights) in ASSETS {
        let path = root.join(file);
        if !path.exists() {
            // Shared folders vary in layout; the asset list is checked by name below.
            failures.push(format!("{file}: not found"));
            continue;
        }
        let mut sf = load(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        let tris: usize = sf.scene.objects.iter().map(|o| o.shape.triangle_count()).sum();
        assert!(
            sf.scene.objects.len() >= objects,
            "{file}: {} objects",
            sf.scene.objects.len()
        );
        assert_eq!(tris, triangles, "{file}: triangles");
        let emitters = sf.scene.lights.len() + (!sf.scene.sky.is_black()) as usize;
        assert!(emitters >= lights, "{file}: {} lights and sky", emitters);
        let (lo, hi) = sf.scene.bounds().unwrap_or_else(|| panic!("{file}: no bounds"));
        assert!(
            (hi - lo).max_element() > 0.0 && (lo.is_finite() && hi.is_finite()),
            "{file}: bounds"
        );

        let w = 48u32;
        let h = ((w as f32 * sf.camera.height as f32 / sf.camera.width as f32).round() as u32).max(1);
        let camera = sf.camera.with_size(w, h).unwrap();
        sf.scene.build_accel(Accel::Bvh);
        let settings = RenderSettings {
            spp: 32,
            seed: 1,
            integrator: glint_core::integrator::Integrator::Path,
            trace: glint_core::integrator::TraceSettings {
                max_depth: sf.render.trace.max_depth.min(8),
                ..sf.render.trace
            },
            ..RenderSettings::default()
        };
        let (film, stats) = render(&sf.scene, &camera, &settings, &|_| {}).unwrap();
        assert_eq!(stats.non_finite_samples, 0, "{file}");
        let mean = film.mean();
        assert!(mean.max_element() > 1e-4, "{file}: the render is black ({mean})");
        let reference = refs.join(format!("{name}.pfm"));
        if bless {
            write_image(&reference, w, h, &film.pixels, ToneMap::Clamp, 0.0).unwrap();
            write_image(&reference.with_extension("png"), w, h, &film.pixels, ToneMap::Aces, 0.0).unwrap();
            continue;
        }
        let Ok((rw, rh, rp)) = read_image(&reference) else {
            failures.push(format!(
                "{file}: no reference {} (run with GLINT_BLESS=1)",
                reference.display()
            ));
            continue;
        };
        if (rw, rh) != (w, h) {
            failures.push(format!("{file}: reference is {rw}x{rh}, render {w}x{h}"));
            continue;
        }
        let n = (3 * film.pixels.len()) as f64;
        let mut se = 0.0;
        let (mut ma, mut mb) = ([0.0f64; 3], [0.0f64; 3]);
        for (a, b) in film.pixels.iter().zip(&rp) {
            for c in 0..3 {
                let (x, y) = (map(a[c]), map(b[c]));
                se += (x - y) * (x - y);
                ma[c] += x;
                mb[c] += y;
            }
        }
        let rmse = (se / n).sqrt();
        let worst_mean = (0..3)
            .map(|c| (ma[c] - mb[c]).abs() / mb[c].max(1e-6))
            .fold(0.0f64, f64::max);
        if rmse > 0.05 || worst_mean > 0.03 {
            failures.push(format!(
                "{file}: RMSE {rmse:.4} (tolerance 0.05), mean off by {:.1} % (3 %)",
                100.0 * worst_mean
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
