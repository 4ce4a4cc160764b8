//! The physically based parts of the scene format: metals, plastics, glTF-style materials,
//! image textures, emitting shapes, spot lights, environment maps, lenses, samplers and
//! filters, mesh files. Files they name are written to a temporary folder first.

use glint_core::filter::Filter;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::sampler::SamplerKind;
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_core::Vec3;
use glint_io::image_out::{write_image, ToneMap};
use glint_io::scene_file::load_scene;
use std::path::Path;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// rg.png: a 2x1 texture, red then green.
fn write_rg_png(dir: &Path) {
    let rg = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    write_image(&dir.join("rg.png"), 2, 1, &rg, ToneMap::Clamp, 0.0).unwrap();
}

const CAMERA: &str = "[camera]\neye = [0, 1, 5]\nlook_at = [0, 0, 0]\naperture = 0.1\nfocus_distance = 4\n";

#[test]
fn physically_based_scene_loads_every_part() {
    let dir = tempfile::tempdir().unwrap();
    // A 2x1 texture (red, green) and a 4x2 environment map bright in one texel.
    write_rg_png(dir.path());
    let mut env = vec![[0.1f32; 3]; 8];
    env[1] = [50.0, 50.0, 50.0];
    write_image(&dir.path().join("sky.pfm"), 4, 2, &env, ToneMap::Clamp, 0.0).unwrap();
    write(
        dir.path(),
        "tri.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    );
    let src = format!(
        r#"{CAMERA}
[render]
integrator = "path"
sampler = "independent"
filter = "gaussian"
noise_threshold = 0.02
clamp = 50

[sky]
type = "envmap"
file = "sky.pfm"
scale = 2
rotate_y = 90

[materials.gold]
type = "conductor"
metal = "gold"
roughness = 0.2
[materials.copper]
type = "conductor"
eta = [0.2, 0.9, 1.1]
k = [3.9, 2.4, 2.2]
[materials.frosted]
type = "glass"
roughness = 0.3
[materials.clear]
type = "glass"
[materials.red_plastic]
type = "plastic"
albedo = [0.8, 0.1, 0.1]
roughness = 0.1
[materials.pbr]
type = "metal-rough"
base_color = "rg.png"
metallic = 0.5
roughness = 0.4
[materials.lamp]
type = "diffuse"
albedo = 0.5

[meshes.tri]
file = "tri.ply"

[[shapes]]
type = "mesh"
mesh = "tri"
material = "gold"

[[shapes]]
type = "quad"
corner = [0, 2, 0]
u = [1, 0, 0]
v = [0, 0, 1]
material = "lamp"
emission = [5, 5, 5]

[[shapes]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "pbr"
emission = [1, 2, 3]
emission_two_sided = true

[[lights]]
type = "spot"
position = [0, 5, 0]
look_at = [0, 0, 0]
intensity = [10, 10, 10]
cone_angle = 30
falloff_angle = 10
"#
    );
    let sf = load_scene(&write(dir.path(), "scene.toml", &src)).unwrap_or_else(|e| panic!("{e}"));
    let r = &sf.render;
    assert_eq!(r.integrator, glint_core::integrator::Integrator::Path);
    assert_eq!(r.sampler, SamplerKind::Independent);
    assert!(matches!(r.filter, Filter::Gaussian { .. }));
    assert_eq!((r.noise_threshold, r.clamp), (Some(0.02), Some(50.0)));
    assert_eq!((sf.camera.aperture_radius, sf.camera.focus_distance), (0.1, 4.0));

    let m = |name: &str| sf.scene.materials[sf.scene.material_id(name).unwrap() as usize].clone();
    let (gold_eta, _) = glint_core::bsdf::conductor_preset("gold").unwrap();
    assert!(
        matches!(m("gold"), Material::Conductor { eta, roughness: Texture::Constant(r), .. } if eta == gold_eta && r.x == 0.2)
    );
    assert!(matches!(m("copper"), Material::Conductor { k, .. } if k == Vec3::new(3.9, 2.4, 2.2)));
    assert!(matches!(m("frosted"), Material::RoughGlass { roughness, .. } if roughness == 0.3));
    assert!(matches!(m("clear"), Material::Glass { .. }));
    assert!(matches!(m("red_plastic"), Material::Plastic { roughness, .. } if roughness == 0.1));
    let Material::MetalRough { base_color, .. } = m("pbr") else {
        panic!()
    };
    // The texture is sRGB-decoded and v = 0 is the bottom row (one row: both rows).
    assert!((base_color.eval(glam::Vec2::new(0.25, 0.5)) - Vec3::X).length() < 1e-3);
    assert!((base_color.eval(glam::Vec2::new(0.75, 0.5)) - Vec3::Y).length() < 1e-3);

    assert_eq!(sf.scene.objects[0].shape.triangle_count(), 1);
    // Two emitting shapes (a quad light and a sphere light) and the spot.
    let kinds: Vec<&str> = sf.scene.lights.iter().map(|l| l.light.kind()).collect();
    assert_eq!(kinds, ["quad", "sphere", "spot"]);
    assert_eq!(sf.scene.objects[1].light, Some(0));
    let Light::Spot {
        cos_falloff_start,
        cos_cutoff,
        ..
    } = sf.scene.lights[2].light
    else {
        panic!()
    };
    assert!((cos_cutoff - 30f32.to_radians().cos()).abs() < 1e-6);
    assert!((cos_falloff_start - 20f32.to_radians().cos()).abs() < 1e-6);

    let Sky::Map(env) = &sf.scene.sky else {
        panic!("{:?}", sf.scene.sky)
    };
    // Scaled by 2; the brightest direction is turned 90 degrees about +Y.
    let (c, r0) = (1u32, 0u32);
    let local = env.map.texel_direction(c, r0);
    let world = env.world_from_map() * local;
    assert!(
        sf.scene.sky.radiance(world).x > 50.0,
        "{}",
        sf.scene.sky.radiance(world)
    );
    assert!((world - glam::Mat3::from_rotation_y(std::f32::consts::FRAC_PI_2) * local).length() < 1e-5);
}

#[test]
fn mistakes_in_physically_based_parts_are_reported_where_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let err = |body: &str| {
        let p = write(dir.path(), "bad.toml", &format!("{CAMERA}{body}"));
        load_scene(&p).err().unwrap_or_else(|| panic!("should fail:\n{body}"))
    };
    let e = err("[materials.m]\ntype = \"conductor\"\nmetal = \"gld\"\n");
    assert_eq!((e.line, e.field.as_str()), (8, "materials.m.metal"));
    assert!(e.message.contains("did you mean `gold`?"), "{}", e.message);

    let e = err("[materials.m]\ntype = \"diffuse\"\nalbedo = \"missing.png\"\n");
    assert_eq!((e.line, e.column), (8, 10));
    assert!(e.message.contains("missing.png"), "{}", e.message);

    let e = err("[sky]\ntype = \"envmap\"\nfile = \"nowhere.hdr\"\n");
    assert_eq!(e.field, "sky.file");
    assert!(e.message.contains("nowhere.hdr"), "{}", e.message);

    let e = err("[materials.m]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nmaterial = \"m\"\nemission = [1, 1, 1]\n");
    assert_eq!(e.field, "shapes[0].emission");
    assert!(e.message.contains("cannot emit"), "{}", e.message);

    let e = err("[render]\nsampler = \"halton\"\n");
    assert!(e.message.contains("\"sobol\""), "{}", e.message);
    let e = err("[camera2]\n");
    assert!(e.message.contains("camera2"));
    let e = err("[materials.m]\ntype = \"glass\"\nroughness = 2\n");
    assert_eq!(e.field, "materials.m.roughness");
}

#[test]
fn an_image_named_twice_is_decoded_once() {
    let dir = tempfile::tempdir().unwrap();
    write_rg_png(dir.path());
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let src = format!(
        "{CAMERA}\n[materials.a]\ntype = \"diffuse\"\nalbedo = \"rg.png\"\n\
         [materials.b]\ntype = \"diffuse\"\nalbedo = \"sub/../rg.png\"\n"
    );
    let sf = load_scene(&write(dir.path(), "s.toml", &src)).unwrap();
    let image = |name: &str| match &sf.scene.materials[sf.scene.material_id(name).unwrap() as usize] {
        Material::Diffuse {
            albedo: Texture::Image { image, .. },
        } => image.clone(),
        other => panic!("{other:?}"),
    };
    assert!(std::sync::Arc::ptr_eq(&image("a"), &image("b")));
}
