//! The JSON form of a traced pixel path (what `glint trace --pixel --json` prints and the web
//! page draws): one object per segment, with its hit, shadow rays and contributions. One
//! definition, so every front end speaks the same format.

use glam::Vec3;
use glint_core::integrator::Segment;
use glint_core::scene::Scene;
use serde_json::{json, Value};

pub fn v3(v: Vec3) -> Value {
    json!([v.x, v.y, v.z])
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
            "t": h.surface.t,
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
                "distance": if sh.distance.is_finite() { json!(sh.distance) } else { Value::Null },
                "cos_theta": sh.cos_theta,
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
        "fresnel": s.fresnel.map(|(f, tir)| json!({"reflectance": f, "total_internal_reflection": tir})),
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
        assert_eq!(v["hit"]["t"], 2.0);
        assert_eq!(v["hit"]["normal"], json!([-1.0, 0.0, 0.0]));
        assert_eq!(v["shadow_rays"][0]["light"], "bulb");
        assert_eq!(v["shadow_rays"][0]["blocked"], false);
    }
}
