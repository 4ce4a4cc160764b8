//! `glint trace`: the maths of one ray, in words a student can follow (or as JSON).
//!
//! Two modes: a single ray against a single sphere (`--origin --direction --sphere`), and one
//! pixel of a scene (`SCENE --pixel X,Y`) followed through every bounce and shadow ray.

use crate::render_cmd::{build_accel, load, SceneOverrides};
use crate::vec_arg::{num, parse_numbers, parse_pixel, parse_vec3, vec};
use clap::Args;
use glam::Vec3;
use glint_core::integrator::{Integrator, Segment};
use glint_core::math::reflect;
use glint_core::ray::Ray;
use glint_core::scene::Scene;
use glint_core::shape::{Sphere, SphereQuadratic};
use glint_io::trace_json::sphere_quadratic;
use serde_json::json;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(after_help = "Examples:\n  \
    glint trace --origin 0,0,0 --direction 1,0,0 --sphere 3,0,0,1\n  \
    glint trace --origin 0,0,0 --direction 1,2,0 --sphere 3,0,0,1 --json\n  \
    glint trace scenes/showcase.toml --pixel 400,300")]
pub struct TraceArgs {
    #[arg(help = crate::render_cmd::scene_help("the file whose pixel to follow (with --pixel)", "--pixel uses the showcase"))]
    pub scene: Option<PathBuf>,
    /// Pixel to follow, as X,Y (0,0 is the top-left corner).
    #[arg(long, value_parser = parse_pixel, conflicts_with_all = ["origin", "direction", "sphere"])]
    pub pixel: Option<(u32, u32)>,
    /// Ray origin O, as x,y,z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, requires_all = ["direction", "sphere"])]
    pub origin: Option<Vec3>,
    /// Ray direction D, as x,y,z (need not be unit length).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, requires_all = ["origin", "sphere"])]
    pub direction: Option<Vec3>,
    /// Sphere as cx,cy,cz,radius.
    #[arg(long, value_parser = parse_numbers::<4>, allow_hyphen_values = true, requires_all = ["origin", "direction"])]
    pub sphere: Option<[f32; 4]>,
    /// Print one JSON object instead of prose.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub overrides: SceneOverrides,
}

pub fn run(args: TraceArgs) -> Result<(), String> {
    if let (Some(o), Some(d), Some(s)) = (args.origin, args.direction, args.sphere) {
        if args.scene.is_some() {
            return Err("give either a scene with --pixel, or --origin/--direction/--sphere, not both".into());
        }
        return ray_sphere(o, d, s, args.json);
    }
    let Some((x, y)) = args.pixel else {
        return Err(
            "nothing to trace: give --pixel X,Y (with an optional scene file), or --origin, --direction and --sphere \
                    (try `glint trace --origin 0,0,0 --direction 1,0,0 --sphere 3,0,0,1`)"
                .into(),
        );
    };
    pixel(args.scene, &args.overrides, x, y, args.json)
}

/// The worked example: one ray, one sphere, every quantity of the quadratic.
fn ray_sphere(origin: Vec3, direction: Vec3, s: [f32; 4], json_out: bool) -> Result<(), String> {
    if direction == Vec3::ZERO {
        return Err("--direction must not be zero".into());
    }
    if s[3] <= 0.0 {
        return Err(format!("--sphere radius {} must be positive", num(s[3])));
    }
    let center = Vec3::new(s[0], s[1], s[2]);
    if json_out {
        println!("{}", sphere_quadratic(origin, direction, center, s[3]));
        return Ok(());
    }
    let sphere = Sphere::new(center, s[3]);
    let ray = Ray::new(origin, direction);
    let q = sphere.quadratic(&ray);
    let hit = sphere.intersect(&ray, 0.0, f32::INFINITY);
    let reflected = hit.map(|h| reflect(direction, h.normal));
    let m = origin - sphere.center;
    println!(
        "The ray     P(t) = O + tD  with  O = {}  and  D = {}",
        vec(origin),
        vec(direction)
    );
    println!(
        "The sphere  |P - C| = r    with  C = {}  and  r = {}",
        vec(sphere.center),
        num(sphere.radius)
    );
    println!();
    println!(
        "Substituting the ray into the sphere gives a quadratic in t:  a t^2 + b t + c = 0,  with m = O - C = {}",
        vec(m)
    );
    println!("  a = D.D           = {}", num(q.a));
    println!("  b = 2 D.m         = {}", num(q.b));
    println!("  c = m.m - r^2     = {}", num(q.c));
    println!("  discriminant b^2 - 4ac = {}", textbook_discriminant(&q));
    if let Some(note) = robust_note(&q) {
        println!("{note}");
    }
    println!();
    match q.roots {
        None => {
            println!("Verdict: the discriminant is negative, so the quadratic has no real roots:");
            println!("the ray misses the sphere.");
        }
        Some((t0, t1)) => {
            println!("Verdict: the discriminant is not negative, so the line meets the sphere.");
            println!(
                "  roots t = (-b -+ sqrt(discriminant)) / 2a:  t1 = {}  and  t2 = {}",
                num(t0),
                num(t1)
            );
            match hit {
                None => {
                    println!("Both roots are negative: the sphere is behind the ray's origin, so the ray misses it.")
                }
                Some(h) => {
                    if t0 < 0.0 {
                        println!("  t1 is negative (behind the origin: the origin is inside the sphere), so the hit is the far root.");
                    }
                    println!();
                    println!("Nearest hit:  t = {}  (the smallest root with t >= 0)", num(h.t));
                    println!("  hit point   P = O + tD          = {}", vec(h.point));
                    println!("  normal      N = (P - C) / r     = {}", vec(h.normal));
                    if let Some(r) = reflected {
                        println!("  reflected   R = D - 2(D.N)N     = {}", vec(r));
                    }
                }
            }
        }
    }
    Ok(())
}

/// b^2 - 4ac from the printed coefficients, in double precision (so a = 5, b = -6, c = 8
/// give -124, not the -124.00001 of single precision).
fn textbook_discriminant(q: &SphereQuadratic) -> String {
    let d = q.textbook_discriminant();
    if d == 0.0 {
        "0".to_string()
    } else {
        format!("{d}")
    }
}

/// Where the robust discriminant that decides the hit rounds to another number than the
/// textbook's, a line that says so (and which one decides).
fn robust_note(q: &SphereQuadratic) -> Option<String> {
    (f64::from(q.discriminant) != q.textbook_discriminant()).then(|| {
        format!(
            "  (note: the verdict and the roots use its robust form 4a(r^2 - |l|^2), l = m - (D.m / a) D,\n   \
             which avoids cancellation for small or distant spheres; in single precision it is {})",
            num(q.discriminant)
        )
    })
}

/// One pixel of a scene, bounce by bounce.
fn pixel(
    scene_path: Option<PathBuf>,
    overrides: &SceneOverrides,
    x: u32,
    y: u32,
    json_out: bool,
) -> Result<(), String> {
    let mut sf = load(scene_path.as_deref())?;
    overrides.apply(&mut sf)?;
    build_accel(&mut sf, overrides.accel);
    let (w, h) = (sf.camera.width, sf.camera.height);
    if x >= w || y >= h {
        return Err(format!(
            "pixel {x},{y} is outside the {w}x{h} image (columns 0..{}, rows 0..{})",
            w - 1,
            h - 1
        ));
    }
    let (colour, rec) = glint_core::render::trace_pixel(&sf.scene, &sf.camera, &sf.render, x, y);
    if json_out {
        let out = json!({
            "pixel": [x, y],
            "integrator": sf.render.integrator.name(),
            "color": glint_io::trace_json::v3(colour),
            "rays": rec.rays,
            "segments": rec.segments.iter().map(|s| glint_io::trace_json::segment(&sf.scene, s)).collect::<Vec<_>>(),
        });
        println!("{out}");
        return Ok(());
    }
    println!(
        "Pixel ({x}, {y}) of a {w}x{h} image, {} integrator; following the ray through the pixel centre.",
        sf.render.integrator.name()
    );
    for (i, s) in rec.segments.iter().enumerate() {
        print_segment(&sf.scene, i, s, sf.render.integrator);
    }
    println!();
    println!(
        "Pixel colour (linear RGB) = {}   ({} rays traced)",
        vec(colour),
        rec.rays
    );
    if sf.render.spp > 1 {
        println!(
            "(The rendered pixel averages {} jittered samples, so it can differ slightly from this centre ray.)",
            sf.render.spp
        );
    }
    Ok(())
}

fn object_desc(scene: &Scene, id: u32) -> String {
    let o = &scene.objects[id as usize];
    let m = &scene.materials[o.material as usize];
    format!(
        "'{}' ({}, material '{}': {})",
        o.name,
        o.shape.kind(),
        scene.material_names[o.material as usize],
        m.kind()
    )
}

fn print_segment(scene: &Scene, index: usize, s: &Segment, integrator: Integrator) {
    let pad = "  ".repeat(s.depth as usize - 1);
    println!();
    let from = match s.parent {
        None => "from the eye".to_string(),
        Some(p) => format!("spawned by segment {p}"),
    };
    println!(
        "{pad}[{index}] {} ray, depth {}, {from}: origin {}, direction {}; its light reaches the pixel times {}",
        s.kind.name(),
        s.depth,
        vec(s.ray.origin),
        vec(s.ray.dir),
        vec(s.weight)
    );
    match (&s.hit, s.sky) {
        (Some(hit), _) => {
            let facing = if hit.surface.normal.dot(s.ray.dir) < 0.0 {
                "front"
            } else {
                "back"
            };
            println!(
                "{pad}    hits {} at t = {}, point {}, normal {} ({facing} face)",
                object_desc(scene, hit.object),
                num(hit.surface.t),
                vec(hit.surface.point),
                vec(hit.surface.normal)
            );
        }
        (None, Some(sky)) => println!("{pad}    misses everything and sees the sky: radiance {}", vec(sky)),
        (None, None) => {}
    }
    if s.emitted != Vec3::ZERO {
        println!("{pad}    the surface emits {}", vec(s.emitted));
    }
    for sh in &s.shadows {
        let light = &scene.lights[sh.light as usize];
        let verdict = match sh.blocked_by {
            Some(b) => format!("blocked by {}: adds nothing", object_desc(scene, b)),
            None => format!(
                "reaches the light: adds {} ({})",
                vec(sh.contribution),
                if integrator == Integrator::Path {
                    "BSDF x incident radiance x cos / light pdf, MIS-weighted"
                } else {
                    "albedo/pi x incident x cos"
                }
            ),
        };
        println!(
            "{pad}    shadow ray to light '{}' ({}): direction {}, distance {}, cos(theta) = {}; {verdict}",
            light.name,
            light.light.kind(),
            vec(sh.ray.dir),
            num(sh.distance),
            num(sh.cos_theta)
        );
    }
    if let Some((f, tir)) = s.fresnel {
        if tir {
            println!("{pad}    glass: total internal reflection (Fresnel reflectance 1), no refracted ray");
        } else {
            println!(
                "{pad}    glass: Fresnel reflectance {} reflects, {} refracts",
                num(f),
                num(1.0 - f)
            );
        }
    }
    println!(
        "{pad}    radiance along this ray {}; contributes {} to the pixel",
        vec(s.radiance),
        vec(s.radiance * s.weight)
    );
}
