//! The JSON form of a traced pixel path (what `glint trace --pixel --json` prints and the web
//! page draws): one object per segment, with its hit, shadow rays and contributions. One
//! definition, so every front end speaks the same format.

use glam::Vec3;
use glint_core::integrator::Segment;
use glint_core::math::reflect;
use glint_core::ray::Ray;
use glint_core::scene::Scene;
use glint_core::shape::Sphere;
use serde_json::{json, Value};

/// A number as the shortest decimal that reads back as the same f32 ("0.1", not the
/// 0.10000000149011612 of its f64 widening; "2", not "2.0"); null when not finite (JSON
/// has no infinity or NaN).
pub fn num(x: f32) -> Value {
    // Rust's Display of an f32 is its shortest round-trip decimal; as an f64 that decimal
    // is what serde_json prints back.
    num_f64(format!("{x}").parse::<f64>().unwrap_or(f64::NAN))
}

/// [`num`] for an f64 (its shortest round-trip decimal; whole numbers without ".0").
pub fn num_f64(x: f64) -> Value {
    const EXACT: f64 = (1u64 << 53) as f64;
    if !x.is_finite() {
        Value::Null
    } else if x.fract() == 0.0 && x.abs() < EXACT && !(x == 0.0 && x.is_sign_negative()) {
        json!(x as i64)
    } else {
        json!(x)
    }
}

pub fn v3(v: Vec3) -> Value {
    json!([num(v.x), num(v.y), num(v.z)])
}

/// The worked example as data: everything [`Sphere::quadratic`] says about one ray and one
/// sphere, and the nearest hit with t >= 0 (`glint trace --origin --direction --sphere
/// --json` and the web page's explainer). `discriminant` is the textbook b^2 - 4ac of the
/// printed coefficients; `robust_discriminant` the form that decides the hit.
pub fn sphere_quadratic(origin: Vec3, direction: Vec3, center: Vec3, radius: f32) -> Value {
    let sphere = Sphere::new(center, radius);
    let ray = Ray::new(origin, direction);
    let q = sphere.quadratic(&ray);
    let hit = sphere.intersect(&ray, 0.0, f32::INFINITY);
    json!({
        "origin": v3(origin),
        "direction": v3(direction),
        "center": v3(center),
        "radius": num(radius),
        "a": num(q.a), "b": num(q.b), "c": num(q.c),
        "discriminant": num_f64(q.textbook_discriminant()),
        "robust_discriminant": num(q.discriminant),
        "hit": hit.is_some(),
        "roots": q.roots.map(|(t0, t1)| vec![num(t0), num(t1)]).unwrap_or_default(),
        "t": hit.map_or(Value::Null, |h| num(h.t)),
        "point": hit.map_or(Value::Null, |h| v3(h.point)),
        "normal": hit.map_or(Value::Null, |h| v3(h.normal)),
        "reflected": hit.map_or(Value::Null, |h| v3(reflect(direction, h.normal))),
    })
}

/// One segment of a path recorded by [`glint_core::integrator::Recorder`].
pub fn segment(scene: &Scene, s: &Segment) -> Value {
    let hit = s.hit.map(|h| {
        let o = &scene.objects[h.object as usize];
        json!({
            "object": o.name,
            "object_id": h.object,
            "shape": o.shape.kind(),
            "material": scene.material_names[o.material as usize],
            "material_type": scene.materials[o.material as usize].kind(),
            "t": num(h.surface.t),
            "point": v3(h.surface.point),
            "normal": v3(h.surface.normal),
            "front_face": h.surface.normal.dot(s.ray.dir) < 0.0,
        })
    });
    let shadows: Vec<Value> = s
        .shadows
        .iter()
        .map(|sh| {
            json!({
                "light": scene.lights[sh.light as usize].name,
                "light_type": scene.lights[sh.light as usize].light.kind(),
                "origin": v3(sh.ray.origin),
                "direction": v3(sh.ray.dir),
                "distance": num(sh.distance),
                "cos_theta": num(sh.cos_theta),
                "blocked": sh.blocked_by.is_some(),
                "blocked_by": sh.blocked_by.map(|b| json!(scene.objects[b as usize].name)).unwrap_or(Value::Null),
                "contribution": v3(sh.contribution),
            })
        })
        .collect();
    json!({
        "kind": s.kind.name(),
        "depth": s.depth,
        "parent": s.parent,
        "origin": v3(s.ray.origin),
        "direction": v3(s.ray.dir),
        "weight": v3(s.weight),
        "hit": hit,
        "sky": s.sky.map(v3),
        "emitted": v3(s.emitted),
        "shadow_rays": shadows,
        "fresnel": s.fresnel.map(|(f, tir)| json!({"reflectance": num(f), "total_internal_reflection": tir})),
        "radiance": v3(s.radiance),
        "contribution": v3(s.radiance * s.weight),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_core::integrator::{radiance, Integrator, Recorder, TraceSettings};
    use glint_core::sampling::Rng;

    #[test]
    fn numbers_are_the_shortest_round_trip_decimals() {
        let text = |v: Value| v.to_string();
        assert_eq!(text(num(2.0)), "2");
        assert_eq!(text(num(0.1)), "0.1");
        assert_eq!(text(num(-124.00001)), "-124.00001");
        assert_eq!(text(num(2.0000002)), "2.0000002");
        assert_eq!(text(num(1e-7)), "1e-7");
        assert_eq!(text(num(3e38)), "3e+38");
        assert_eq!(text(num(-0.0)), "-0.0");
        assert_eq!(text(num(f32::NAN)), "null");
        assert_eq!(text(num(f32::INFINITY)), "null");
        assert_eq!(text(num_f64(-124.0)), "-124");
        assert_eq!(text(num_f64(0.1 + 0.2)), "0.30000000000000004");
        assert_eq!(text(v3(Vec3::new(0.5, -1.0, 0.1))), "[0.5,-1,0.1]");
        // Every one reads back as the same f32.
        let mut rng = glint_core::sampling::Rng::new(5, 5);
        for _ in 0..10_000 {
            let x = f32::from_bits(rng.next_u32());
            if x.is_finite() {
                let back: f64 = serde_json::from_str(&text(num(x))).unwrap();
                assert_eq!(back as f32, x, "{x}");
            }
        }
    }

    #[test]
    fn worked_example_json_has_the_textbook_discriminant() {
        let miss = sphere_quadratic(Vec3::ZERO, Vec3::new(1.0, 2.0, 0.0), Vec3::X * 3.0, 1.0);
        assert_eq!(
            miss.to_string(),
            r#"{"a":5,"b":-6,"c":8,"center":[3,0,0],"direction":[1,2,0],"discriminant":-124,"hit":false,"normal":null,"origin":[0,0,0],"point":null,"radius":1,"reflected":null,"robust_discriminant":-124.00001,"roots":[],"t":null}"#
        );
        let hit = sphere_quadratic(Vec3::ZERO, Vec3::X, Vec3::X * 3.0, 1.0);
        assert_eq!(
            hit.to_string(),
            r#"{"a":1,"b":-6,"c":8,"center":[3,0,0],"direction":[1,0,0],"discriminant":4,"hit":true,"normal":[-1,0,0],"origin":[0,0,0],"point":[2,0,0],"radius":1,"reflected":[-1,0,0],"robust_discriminant":4,"roots":[2,4],"t":2}"#
        );
    }

    #[test]
    fn worked_example_scene_path() {
        let sf = crate::scene_file::parse_scene(
            "[camera]\neye = [0, 0, 0]\nlook_at = [1, 0, 0]\n[materials.w]\ntype = \"diffuse\"\n\
             [[shapes]]\ntype = \"sphere\"\ncenter = [3, 0, 0]\nradius = 1\nmaterial = \"w\"\nname = \"ball\"\n\
             [[lights]]\ntype = \"point\"\nposition = [0, 5, 0]\nintensity = 10\nname = \"bulb\"\n",
            "w.toml",
        )
        .unwrap();
        let mut rec = Recorder::default();
        let ray = glint_core::ray::Ray::new(Vec3::ZERO, Vec3::X);
        radiance(
            Integrator::Whitted,
            &sf.scene,
            &ray,
            &TraceSettings::default(),
            &mut Rng::new(0, 0),
            &mut rec,
        );
        let v = segment(&sf.scene, &rec.segments[0]);
        assert_eq!(v["kind"], "primary");
        assert_eq!(v["hit"]["object"], "ball");
        assert_eq!(v["hit"]["t"].to_string(), "2");
        assert_eq!(v["hit"]["normal"], json!([-1, 0, 0]));
        assert_eq!(v["shadow_rays"][0]["light"], "bulb");
        assert_eq!(v["shadow_rays"][0]["blocked"], false);
    }
}
