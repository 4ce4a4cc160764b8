//! Tests of every BSDF through the dispatcher: reciprocity, energy (white furnace), chi-square
//! goodness of fit of sampling against the pdf, sample weights, delta lobes and NaN safety.

use super::plastic::{plastic_sampling_weight, plastic_spec_prob};
use super::*;
use crate::sampling::{sample_sphere, Rng};
use crate::testing::chi2_test;

// ---- Test material ------------------------------------------------------------------------

fn dir(theta: f32, phi: f32) -> Vec3 {
    Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
}

fn gold() -> ConductorFresnel {
    let (eta, k) = conductor_preset("gold").unwrap();
    ConductorFresnel::Complex { eta, k }
}

const ALPHAS: [f32; 4] = [0.0, 0.05, 0.3, 0.8];

/// Every variant with several parameter sets.
fn cases() -> Vec<(String, Bsdf)> {
    let mut v = vec![
        ("black".to_string(), Bsdf::Black),
        (
            "diffuse".into(),
            Bsdf::Diffuse {
                albedo: Vec3::new(0.8, 0.5, 0.2),
            },
        ),
    ];
    for alpha in ALPHAS {
        v.push((
            format!("conductor one a={alpha}"),
            Bsdf::Conductor {
                fresnel: ConductorFresnel::One,
                tint: Vec3::ONE,
                alpha,
            },
        ));
        v.push((
            format!("conductor gold a={alpha}"),
            Bsdf::Conductor {
                fresnel: gold(),
                tint: Vec3::new(1.0, 0.9, 0.8),
                alpha,
            },
        ));
        v.push((
            format!("conductor schlick a={alpha}"),
            Bsdf::Conductor {
                fresnel: ConductorFresnel::Schlick {
                    f0: Vec3::new(0.9, 0.6, 0.3),
                },
                tint: Vec3::ONE,
                alpha,
            },
        ));
        for eta in [1.5, 1.0 / 1.5] {
            v.push((
                format!("dielectric eta={eta} a={alpha}"),
                Bsdf::Dielectric {
                    eta,
                    tint: Vec3::ONE,
                    alpha,
                },
            ));
        }
        v.push((
            format!("plastic eta=1.5 a={alpha}"),
            Bsdf::Plastic {
                diffuse: Vec3::new(0.5, 0.3, 0.8),
                eta: 1.5,
                alpha,
            },
        ));
    }
    v.push((
        "dielectric tinted eta=1.33 a=0.3".into(),
        Bsdf::Dielectric {
            eta: 1.33,
            tint: Vec3::new(0.9, 0.7, 0.5),
            alpha: 0.3,
        },
    ));
    v.push((
        "plastic eta=1/1.5 a=0.3".into(),
        Bsdf::Plastic {
            diffuse: Vec3::new(0.5, 0.3, 0.8),
            eta: 1.0 / 1.5,
            alpha: 0.3,
        },
    ));
    let base_color = Vec3::new(0.9, 0.5, 0.3);
    for (name, metallic, alpha, transmission) in [
        ("metal", 1.0, 0.3, 0.0),
        ("dielectric", 0.0, 0.05, 0.0),
        ("dielectric", 0.0, 0.3, 0.0),
        ("dielectric", 0.0, 0.8, 0.0),
        ("glass", 0.0, 0.3, 1.0),
        ("mix", 0.3, 0.3, 0.5),
        ("smoothest", 0.5, 0.0, 0.5),
    ] {
        v.push((
            format!("principled {name} m={metallic} a={alpha} tr={transmission}"),
            Bsdf::Principled {
                base_color,
                metallic,
                alpha,
                transmission,
                eta: 1.5,
            },
        ));
    }
    v
}

/// Relative IOR on the side of `w` for BSDFs with true sides (n = 1 outside).
fn side_ior(b: &Bsdf, w: Vec3) -> f32 {
    match *b {
        Bsdf::Dielectric { eta, .. } | Bsdf::Principled { eta, .. } if w.z < 0.0 => eta,
        _ => 1.0,
    }
}

// ---- 1. Reciprocity -----------------------------------------------------------------------

#[test]
fn reciprocity_all_variants() {
    let mut rng = Rng::new(11, 1);
    for (name, b) in cases() {
        let mut nonzero = 0;
        for i in 0..4000 {
            let wo = sample_sphere(rng.next_2d());
            // Half the pairs near the specular directions so that peaked lobes are exercised too.
            let wi = if i % 2 == 0 {
                sample_sphere(rng.next_2d())
            } else {
                match b.sample(wo, rng.next_f32(), rng.next_2d()) {
                    Some(s) if !s.delta => s.wi,
                    _ => sample_sphere(rng.next_2d()),
                }
            };
            if wo.z.abs() < 1e-2 || wi.z.abs() < 1e-2 {
                continue;
            }
            // f(wo, wi) n(wi)^2 == f(wi, wo) n(wo)^2 (plain reciprocity when both are on the same side).
            let a = b.eval(wo, wi) / wi.z.abs() * side_ior(&b, wi).powi(2);
            let c = b.eval(wi, wo) / wo.z.abs() * side_ior(&b, wo).powi(2);
            let scale = a.max(c).max_element();
            if scale > 1e-6 {
                nonzero += 1;
            }
            // Transmission near the critical angle is ill-conditioned in f32 (1 - F ~ sqrt(cos - cos_c) there, and
            // the half vector carries rounding): a looser relative and a small absolute tolerance.
            let (rel, abs) = if wo.z * wi.z < 0.0 { (1e-2, 1e-5) } else { (2e-3, 1e-7) };
            assert!(
                (a - c).abs().max_element() <= rel * scale + abs,
                "{name}: wo {wo} wi {wi}: {a} vs {c}"
            );
        }
        let expect_nonzero = b.has_non_delta();
        assert_eq!(nonzero > 500, expect_nonzero, "{name}: {nonzero} nonzero pairs");
    }
}

// ---- 2. Energy ----------------------------------------------------------------------------

/// Directional albedo ∫ f |cos| dwi from `n` samples, with transmitted energy counted (weights times eta'^2,
/// undoing the radiance scale). Returns (mean, standard error of the mean of the max channel).
fn albedo_of(b: &Bsdf, wo: Vec3, n: usize, seed: u64) -> (Vec3, f64) {
    let mut rng = Rng::new(seed, 7);
    let mut sum = glam::DVec3::ZERO;
    let mut sum2 = 0.0f64;
    for _ in 0..n {
        if let Some(s) = b.sample(wo, rng.next_f32(), rng.next_2d()) {
            let w = (s.weight * s.eta * s.eta).as_dvec3();
            sum += w;
            sum2 += w.max_element() * w.max_element();
        }
    }
    let m = sum / n as f64;
    let var = (sum2 / n as f64 - m.max_element().powi(2)).max(0.0);
    (m.as_vec3(), (var / n as f64).sqrt())
}

#[test]
fn energy_directional_albedo_at_most_one() {
    for (name, b) in cases() {
        for (k, theta) in [0.05f32, 0.5, 1.0, 1.3, 1.5, 2.0, 2.8].into_iter().enumerate() {
            let wo = dir(theta, 0.7);
            let (a, se) = albedo_of(&b, wo, 20_000, 100 + k as u64);
            assert!(a.is_finite());
            // The one exception: glTF's fresnel_mix (spec Appendix B, as the glTF Sample Viewer renders it) weights
            // the Lambertian base by 1 - F(V.H), which gains energy at grazing view (white base: 1.17 at 75
            // degrees, 1.42 at 86 degrees for alpha 0.05; see rough_furnace_loss_measured). glint follows the spec.
            let gltf_opaque =
                matches!(b, Bsdf::Principled { metallic, transmission, .. } if metallic < 1.0 && transmission < 1.0);
            let limit = if gltf_opaque && wo.z < 0.5 { 1.5 } else { 1.0 };
            assert!(
                a.max_element() as f64 <= limit + 4.0 * se + 2e-3,
                "{name} theta {theta}: albedo {a} (se {se})"
            );
        }
    }
}

#[test]
fn white_furnace_lossless_within_one_percent() {
    let mirror = |alpha| Bsdf::Conductor {
        fresnel: ConductorFresnel::One,
        tint: Vec3::ONE,
        alpha,
    };
    let glass = |eta, alpha| Bsdf::Dielectric {
        eta,
        tint: Vec3::ONE,
        alpha,
    };
    // (name, bsdf, largest theta_o tested). Smith microfacet lobes (single scattering) lose energy towards grazing,
    // so the rough ones are held to 1% only up to 57 degrees; see rough_furnace_loss_measured for the rest.
    let cases = [
        ("diffuse 1", Bsdf::Diffuse { albedo: Vec3::ONE }, 1.5),
        ("smooth mirror", mirror(0.0), 1.5),
        ("smooth glass 1.5", glass(1.5, 0.0), 1.5),
        ("smooth glass 1/1.5", glass(1.0 / 1.5, 0.0), 1.5),
        // Mitsuba's plastic is energy conserving up to its diffuse-Fresnel fits (diffuse = 1).
        (
            "smooth plastic white",
            Bsdf::Plastic {
                diffuse: Vec3::ONE,
                eta: 1.5,
                alpha: 0.0,
            },
            1.5,
        ),
        ("rough mirror a=0.05", mirror(0.05), 1.0),
        ("rough glass 1.5 a=0.05", glass(1.5, 0.05), 1.0),
        ("rough glass 1/1.5 a=0.05", glass(1.0 / 1.5, 0.05), 1.0),
    ];
    for (name, b, max_theta) in cases {
        for theta in [0.0f32, 0.5, 1.0, 1.2, 1.5] {
            if theta > max_theta {
                continue;
            }
            for wo in [dir(theta, 0.3), -dir(theta, 0.3)] {
                let (a, se) = albedo_of(&b, wo, 100_000, 5);
                let err = (a - Vec3::ONE).abs().max_element();
                assert!(err < 0.01, "{name} wo {wo}: albedo {a} (se {se})");
            }
        }
    }
}

/// Measured single-scattering energy (directional albedo, energy of transmission counted) of the rough lobes with
/// tint / base colour 1. Smith microfacets without multiple scattering lose energy, most at high roughness; these
/// are the measured values, pinned (±0.015) so that a change shows. Run with --nocapture to print the table.
/// Columns: theta_o = 0, 0.5, 1.0, 1.3, 1.5 rad.
///
/// alpha 0.05: mirror .998 .997 .993 .977 .888 | glass 1.5 .9997 .9995 .998 .990 .916 | glass 1/1.5 .998 .997 .992 .975 .880
///             plastic .957 .957 .957 .956 .895 | glTF dielectric .999 .999 1.017 1.173 1.417
/// alpha 0.3:  mirror .877 .867 .822 .807 .855 | glass 1.5 .989 .983 .952 .900 .838 | glass 1/1.5 .900 .875 .785 .746 .740
///             plastic .692 .689 .673 .650 .621 | glTF dielectric .996 .994 1.003 1.037 1.079
/// alpha 0.8:  mirror .427 .445 .501 .573 .658 | glass 1.5 .926 .899 .776 .625 .475 | glass 1/1.5 .534 .541 .520 .448 .435
///             plastic .400 .389 .342 .285 .231 | glTF dielectric .977 .978 .979 .981 .987
/// (All use the separable G1 G1: Mitsuba's for conductor and glass, the glTF spec's for its dielectric.)
///
/// Plastic's loss is Mitsuba's roughplastic model itself (its rough transmittance and internal reflectance tables
/// include the Smith masking losses, and its internal reflectance is Mitsuba's 64-point mean); the glTF dielectric's
/// gain at grazing is the spec's fresnel_mix. The glTF glass (transmission 1) equals the rough glass 1.5 column.
#[test]
fn rough_furnace_loss_measured() {
    let thetas = [0.0f32, 0.5, 1.0, 1.3, 1.5];
    #[rustfmt::skip]
    let pinned: [(f32, [[f32; 5]; 5]); 3] = [
        (0.05, [[0.9976, 0.9971, 0.9931, 0.9768, 0.8881], [0.9997, 0.9995, 0.9984, 0.9904, 0.9158],
                [0.9976, 0.9968, 0.9917, 0.9751, 0.8803], [0.9570, 0.9571, 0.9570, 0.9564, 0.8951],
                [0.9993, 0.9993, 1.0166, 1.1725, 1.4174]]),
        (0.3, [[0.8774, 0.8667, 0.8219, 0.8065, 0.8549], [0.9894, 0.9830, 0.9523, 0.8999, 0.8378],
               [0.8996, 0.8745, 0.7845, 0.7458, 0.7398], [0.6916, 0.6885, 0.6731, 0.6497, 0.6213],
               [0.9955, 0.9943, 1.0027, 1.0368, 1.0790]]),
        (0.8, [[0.4270, 0.4452, 0.5014, 0.5733, 0.6576], [0.9264, 0.8993, 0.7762, 0.6250, 0.4751],
               [0.5338, 0.5414, 0.5198, 0.4477, 0.4349], [0.4000, 0.3894, 0.3418, 0.2854, 0.2307],
               [0.9771, 0.9779, 0.9793, 0.9813, 0.9865]]),
    ];
    let mut report = String::new();
    for (alpha, expect) in pinned {
        let lobes = [
            (
                "mirror",
                Bsdf::Conductor {
                    fresnel: ConductorFresnel::One,
                    tint: Vec3::ONE,
                    alpha,
                },
            ),
            (
                "glass 1.5",
                Bsdf::Dielectric {
                    eta: 1.5,
                    tint: Vec3::ONE,
                    alpha,
                },
            ),
            (
                "glass 1/1.5",
                Bsdf::Dielectric {
                    eta: 1.0 / 1.5,
                    tint: Vec3::ONE,
                    alpha,
                },
            ),
            (
                "plastic white",
                Bsdf::Plastic {
                    diffuse: Vec3::ONE,
                    eta: 1.5,
                    alpha,
                },
            ),
            (
                "gltf dielectric white",
                Bsdf::Principled {
                    base_color: Vec3::ONE,
                    metallic: 0.0,
                    alpha,
                    transmission: 0.0,
                    eta: 1.5,
                },
            ),
        ];
        for ((name, b), expect) in lobes.into_iter().zip(expect) {
            report += &format!("alpha {alpha} {name:>22}:");
            for (k, theta) in thetas.into_iter().enumerate() {
                let (e, _) = albedo_of(&b, dir(theta, 0.0), 100_000, 40 + k as u64);
                report += &format!(" {:.4}", e.x);
                assert!(
                    (e.x - expect[k]).abs() < 0.015,
                    "alpha {alpha} {name} theta {theta}: {}",
                    e.x
                );
                if name != "gltf dielectric white" {
                    assert!(e.x < 1.003, "{name}: gains energy");
                }
            }
            report += "\n";
        }
        // glTF glass with white base is the plain rough dielectric.
        let gltf_glass = Bsdf::Principled {
            base_color: Vec3::ONE,
            metallic: 0.0,
            alpha,
            transmission: 1.0,
            eta: 1.5,
        };
        let (e, _) = albedo_of(&gltf_glass, dir(0.5, 0.0), 100_000, 41);
        assert!((e.x - expect[1][1]).abs() < 0.015, "gltf glass alpha {alpha}: {}", e.x);
    }
    println!("furnace (theta_o = {thetas:?} rad):\n{report}");
}

/// At low roughness the rough lobes reproduce the smooth Fresnel: checks the Fresnel argument (wo.wm), tints and
/// the reflect/refract split of the microfacet lobes against the exact smooth values.
#[test]
fn rough_lobes_tend_to_smooth_fresnel() {
    let (eta, k) = conductor_preset("gold").unwrap();
    let tint = Vec3::new(1.0, 0.8, 0.6);
    let base = Vec3::new(0.9, 0.6, 0.3);
    for theta in [0.2f32, 0.6, 1.0] {
        let wo = dir(theta, 0.5);
        let gold = Bsdf::Conductor {
            fresnel: ConductorFresnel::Complex { eta, k },
            tint,
            alpha: 0.01,
        };
        let (a, _) = albedo_of(&gold, wo, 20_000, 9);
        let expect = fresnel_conductor(wo.z, eta, k) * tint;
        assert!((a - expect).abs().max_element() < 0.01, "gold {theta}: {a} vs {expect}");
        let metal = Bsdf::Principled {
            base_color: base,
            metallic: 1.0,
            alpha: 0.0001,
            transmission: 0.0,
            eta: 1.5,
        };
        let (a, _) = albedo_of(&metal, wo, 20_000, 9);
        let expect = fresnel_schlick(base, wo.z);
        assert!(
            (a - expect).abs().max_element() < 0.01,
            "gltf metal {theta}: {a} vs {expect}"
        );
        for (eta, wo) in [(1.5f32, wo), (1.5, -wo), (1.0 / 1.33, wo)] {
            let glass = Bsdf::Dielectric { eta, tint, alpha: 0.01 };
            let mut rng = Rng::new(10, 10);
            let (mut refl, n) = (Vec3::ZERO, 20_000);
            for _ in 0..n {
                if let Some(s) = glass.sample(wo, rng.next_f32(), rng.next_2d()) {
                    if s.wi.z * wo.z > 0.0 {
                        refl += s.weight;
                    }
                }
            }
            let r = refl / n as f32;
            let expect = tint * fresnel_dielectric(wo.z, eta).0;
            assert!(
                (r - expect).abs().max_element() < 0.01,
                "glass {eta} {wo}: R {r} vs {expect}"
            );
        }
    }
}

#[test]
fn smooth_dielectric_r_plus_t_is_one() {
    for eta in [1.5f32, 1.0 / 1.5, 2.4] {
        for theta in [0.0f32, 0.3, 0.7, 1.0, 1.4] {
            for wo in [dir(theta, 1.0), -dir(theta, 1.0)] {
                let b = Bsdf::Dielectric {
                    eta,
                    tint: Vec3::ONE,
                    alpha: 0.0,
                };
                let r = fresnel_dielectric(wo.z, eta).0;
                let mut rng = Rng::new(3, 3);
                let n = 20_000;
                let mut reflected = 0;
                for _ in 0..n {
                    let s = b.sample(wo, rng.next_f32(), rng.next_2d()).unwrap();
                    assert!(s.delta);
                    let energy = s.weight.x * s.eta * s.eta;
                    assert!((energy - 1.0).abs() < 1e-5, "{energy}");
                    if s.wi.z * wo.z > 0.0 {
                        reflected += 1;
                        assert!((s.pdf - r).abs() < 1e-6);
                        assert_eq!(s.eta, 1.0);
                    } else {
                        assert!((s.pdf - (1.0 - r)).abs() < 1e-6);
                        // Snell: n_o sin_o = n_i sin_i.
                        let sin_o = (1.0 - wo.z * wo.z).sqrt();
                        let sin_i = (1.0 - s.wi.z * s.wi.z).sqrt();
                        assert!((sin_o - s.eta * sin_i).abs() < 1e-4);
                    }
                }
                // The delta lobes are picked with the probabilities they report.
                let f = reflected as f32 / n as f32;
                let sigma = (r * (1.0 - r) / n as f32).sqrt();
                assert!((f - r).abs() <= 4.0 * sigma + 1e-6, "eta {eta} wo {wo}: {f} vs R {r}");
            }
        }
    }
}

// ---- 3 & 4. pdf integral and chi-square ---------------------------------------------------

const COS_BINS: usize = 20;
const PHI_BINS: usize = 40;
const CHI2_SAMPLES: usize = 1_000_000;

/// ∫∫ f over the (cos θ, φ) rectangle, adaptive 3x3 Gauss-Legendre cubature.
fn cubature(f: &dyn Fn(f64, f64) -> f64, c0: f64, c1: f64, p0: f64, p1: f64, tol: f64, depth: u32) -> f64 {
    let gl3 = |c0: f64, c1: f64, p0: f64, p1: f64| {
        let x = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
        let w = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
        let mut s = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                let c = 0.5 * (c0 + c1) + 0.5 * (c1 - c0) * x[i];
                let p = 0.5 * (p0 + p1) + 0.5 * (p1 - p0) * x[j];
                s += w[i] * w[j] * f(c, p);
            }
        }
        s * 0.25 * (c1 - c0) * (p1 - p0)
    };
    let (cm, pm) = (0.5 * (c0 + c1), 0.5 * (p0 + p1));
    let whole = gl3(c0, c1, p0, p1);
    let parts = [(c0, cm, p0, pm), (cm, c1, p0, pm), (c0, cm, pm, p1), (cm, c1, pm, p1)];
    let split: f64 = parts.iter().map(|&(a, b, c, d)| gl3(a, b, c, d)).sum();
    if (whole - split).abs() <= tol || depth == 0 {
        return split;
    }
    parts
        .iter()
        .map(|&(a, b, c, d)| cubature(f, a, b, c, d, tol * 0.5, depth - 1))
        .sum()
}

fn sphere_dir(cos: f64, phi: f64) -> Vec3 {
    let s = (1.0 - cos * cos).max(0.0).sqrt();
    Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, cos as f32)
}

/// Probability mass of pdf() in each (cos θ, φ) bin.
fn integrate_pdf_bins(b: &Bsdf, wo: Vec3) -> Vec<f64> {
    let f = |c: f64, p: f64| b.pdf(wo, sphere_dir(c, p)) as f64;
    let mut out = vec![0.0; COS_BINS * PHI_BINS];
    let dc = 2.0 / COS_BINS as f64;
    let dp = 2.0 * std::f64::consts::PI / PHI_BINS as f64;
    for i in 0..COS_BINS {
        for j in 0..PHI_BINS {
            let (c0, p0) = (-1.0 + i as f64 * dc, j as f64 * dp);
            // Start from a 4x4 split so narrow lobes are not missed, then refine adaptively.
            let mut s = 0.0;
            for a in 0..4 {
                for k in 0..4 {
                    let (ca, pa) = (c0 + a as f64 * dc / 4.0, p0 + k as f64 * dp / 4.0);
                    s += cubature(&f, ca, ca + dc / 4.0, pa, pa + dp / 4.0, 1e-8, 7);
                }
            }
            out[i * PHI_BINS + j] = s;
        }
    }
    out
}

struct Histogram {
    counts: Vec<f64>,
    /// Valid non-delta samples / all samples.
    non_delta: f64,
    delta: f64,
}

fn histogram(b: &Bsdf, wo: Vec3, seed: u64) -> Histogram {
    let mut rng = Rng::new(seed, 99);
    let mut counts = vec![0.0; COS_BINS * PHI_BINS];
    let (mut nd, mut d) = (0usize, 0usize);
    for _ in 0..CHI2_SAMPLES {
        let Some(s) = b.sample(wo, rng.next_f32(), rng.next_2d()) else {
            continue;
        };
        if s.delta {
            d += 1;
            continue;
        }
        nd += 1;
        let c = ((s.wi.z as f64 + 1.0) * 0.5 * COS_BINS as f64) as usize;
        let mut phi = (s.wi.y as f64).atan2(s.wi.x as f64);
        if phi < 0.0 {
            phi += 2.0 * std::f64::consts::PI;
        }
        let p = (phi / (2.0 * std::f64::consts::PI) * PHI_BINS as f64) as usize;
        counts[c.min(COS_BINS - 1) * PHI_BINS + p.min(PHI_BINS - 1)] += 1.0;
    }
    Histogram {
        counts,
        non_delta: nd as f64 / CHI2_SAMPLES as f64,
        delta: d as f64 / CHI2_SAMPLES as f64,
    }
}

/// (name, bsdf, wo) triples of the chi-square tests; the Bonferroni correction divides by their number.
fn chi2_cases() -> Vec<(String, Bsdf, Vec3)> {
    let mut v = Vec::new();
    // Directions where neither the reflected nor the refracted lobe sits on a pole of the (cos θ, φ) grid.
    let w_a = dir(0.9, 0.4);
    let w_b = dir(1.35, 2.0);
    for (name, b) in cases() {
        // The conductor's Fresnel and tints scale the weight but not the distribution of directions:
        // one conductor per roughness is enough here.
        let same_distribution = matches!(b, Bsdf::Conductor { fresnel, .. } if fresnel != ConductorFresnel::One);
        if !b.has_non_delta() || same_distribution {
            continue;
        }
        v.push((name.clone(), b, w_a));
        let two_sided_or_glass = matches!(b, Bsdf::Dielectric { .. } | Bsdf::Principled { .. });
        if two_sided_or_glass {
            v.push((format!("{name} from below"), b, -w_a));
        } else {
            v.push((format!("{name} grazing"), b, w_b));
        }
    }
    v
}

fn run_chi2(filter: fn(&Bsdf) -> bool) {
    let all = chi2_cases();
    let significance = 0.01 / all.len() as f64;
    let mut ran = 0;
    for (k, (name, b, wo)) in all.iter().enumerate() {
        if !filter(b) {
            continue;
        }
        ran += 1;
        let mass = integrate_pdf_bins(b, *wo);
        let hist = histogram(b, *wo, 1000 + k as u64);
        let total: f64 = mass.iter().sum();
        // 3. The pdf integrates to the probability that sample() returns a valid non-delta sample.
        let sigma = (hist.non_delta * (1.0 - hist.non_delta) / CHI2_SAMPLES as f64).sqrt();
        assert!(
            (total - hist.non_delta).abs() < 5.0 * sigma + 2e-3,
            "{name}: ∫pdf = {total}, non-delta sample fraction {} (delta {})",
            hist.non_delta,
            hist.delta
        );
        let expected: Vec<f64> = mass.iter().map(|m| m * CHI2_SAMPLES as f64).collect();
        match chi2_test(&hist.counts, &expected) {
            Ok((p, dof)) => {
                println!("chi2 {name} wo {wo}: p = {p:.4} (dof {dof}), ∫pdf = {total:.5}");
                assert!(
                    p > significance,
                    "{name} wo {wo}: chi-square p = {p} < {significance} (dof {dof})"
                );
            }
            Err(e) => panic!("{name} wo {wo}: {e}"),
        }
    }
    assert!(ran > 0);
}

#[test]
fn chi2_diffuse_and_conductor() {
    run_chi2(|b| matches!(b, Bsdf::Diffuse { .. } | Bsdf::Conductor { .. }));
}

#[test]
fn chi2_dielectric() {
    run_chi2(|b| matches!(b, Bsdf::Dielectric { .. }));
}

#[test]
fn chi2_plastic() {
    run_chi2(|b| matches!(b, Bsdf::Plastic { .. }));
}

#[test]
fn chi2_principled() {
    run_chi2(|b| matches!(b, Bsdf::Principled { .. }));
}

#[test]
fn pdf_integrates_to_one_where_sampling_never_fails() {
    // Exact targets (not estimated from sample()): Lambert 1; smooth plastic 1 - P(specular).
    let wo = dir(0.9, 0.4);
    let total = |b: &Bsdf| integrate_pdf_bins(b, wo).iter().sum::<f64>();
    let d = total(&Bsdf::Diffuse {
        albedo: Vec3::splat(0.5),
    });
    assert!((d - 1.0).abs() < 1e-4, "{d}");
    let diffuse = Vec3::new(0.5, 0.3, 0.8);
    let p = Bsdf::Plastic {
        diffuse,
        eta: 1.5,
        alpha: 0.0,
    };
    let fi = fresnel_dielectric(wo.z, 1.5).0;
    let p_spec = plastic_spec_prob(fi, plastic_sampling_weight(diffuse));
    let t = total(&p);
    assert!((t - (1.0 - p_spec as f64)).abs() < 1e-4, "{t} vs {}", 1.0 - p_spec);
}

// ---- 5. sample() consistent with eval() / pdf() -------------------------------------------

#[test]
fn sample_weight_is_eval_over_pdf() {
    let mut rng = Rng::new(21, 5);
    for (name, b) in cases() {
        let mut checked = 0;
        for _ in 0..3000 {
            let wo = sample_sphere(rng.next_2d());
            let Some(s) = b.sample(wo, rng.next_f32(), rng.next_2d()) else {
                continue;
            };
            assert!((s.wi.length() - 1.0).abs() < 1e-4, "{name}: |wi| = {}", s.wi.length());
            if s.delta {
                // Delta lobes are invisible to eval / pdf.
                if b.is_delta() {
                    assert_eq!(b.eval(wo, s.wi), Vec3::ZERO, "{name}");
                    assert_eq!(b.pdf(wo, s.wi), 0.0, "{name}");
                }
                continue;
            }
            let (f, pdf) = b.eval_pdf(wo, s.wi);
            assert!(pdf > 0.0, "{name}: sampled wi {} has pdf 0 (wo {wo})", s.wi);
            assert!(((s.pdf - pdf) / pdf).abs() < 2e-3, "{name}: pdf {} vs {pdf}", s.pdf);
            let w = f / pdf;
            let scale = w.max_element().max(1e-4);
            assert!(
                (s.weight - w).abs().max_element() < 2e-3 * scale,
                "{name}: weight {} vs eval/pdf {w} (wo {wo}, wi {})",
                s.weight,
                s.wi
            );
            // eta: 1 for reflection, eta' for transmission.
            if s.wi.z * wo.z > 0.0 {
                assert_eq!(s.eta, 1.0);
            } else {
                assert!((s.eta - side_ior(&b, s.wi) / side_ior(&b, wo)).abs() < 1e-5, "{name}");
            }
            checked += 1;
        }
        assert_eq!(checked > 100, b.has_non_delta(), "{name}: {checked} non-delta samples");
    }
}

#[test]
fn delta_only_bsdfs_have_zero_eval_and_pdf() {
    let mut rng = Rng::new(8, 8);
    for (name, b) in cases() {
        if !b.is_delta() {
            continue;
        }
        assert!(!b.has_non_delta());
        for _ in 0..1000 {
            let wo = sample_sphere(rng.next_2d());
            let wi = sample_sphere(rng.next_2d());
            assert_eq!(b.eval(wo, wi), Vec3::ZERO, "{name}");
            assert_eq!(b.pdf(wo, wi), 0.0, "{name}");
            if let Some(s) = b.sample(wo, rng.next_f32(), rng.next_2d()) {
                assert!(s.delta, "{name}");
                assert_eq!(b.eval(wo, s.wi), Vec3::ZERO);
            }
        }
    }
    assert!(Bsdf::Conductor {
        fresnel: ConductorFresnel::One,
        tint: Vec3::ONE,
        alpha: 0.0
    }
    .is_delta());
    assert!(!Bsdf::Plastic {
        diffuse: Vec3::ONE,
        eta: 1.5,
        alpha: 0.0
    }
    .is_delta());
    assert!(Bsdf::Plastic {
        diffuse: Vec3::ONE,
        eta: 1.5,
        alpha: 0.0
    }
    .has_non_delta());
    assert!(!Bsdf::Black.has_non_delta() && !Bsdf::Black.is_delta());
    assert!(Bsdf::Black.sample(Vec3::Z, 0.5, [0.5, 0.5]).is_none());
}

#[test]
fn never_nan_even_at_grazing_and_poles() {
    let special = [
        Vec3::Z,
        -Vec3::Z,
        Vec3::X,
        -Vec3::Y,
        Vec3::new(1.0, 0.0, 1e-8).normalize(),
        Vec3::new(0.0, 1.0, -1e-7).normalize(),
        dir(std::f32::consts::FRAC_PI_2 - 1e-4, 0.3),
        dir(std::f32::consts::FRAC_PI_2 + 1e-4, 0.3),
    ];
    let mut rng = Rng::new(4, 4);
    for (name, b) in cases() {
        for &wo in &special {
            for &wi in special.iter().chain([sample_sphere(rng.next_2d())].iter()) {
                let (f, p) = b.eval_pdf(wo, wi);
                assert!(f.is_finite() && p.is_finite() && p >= 0.0, "{name} {wo} {wi}");
            }
            for _ in 0..200 {
                let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                for u in [u, [0.0, 0.0, 0.0], [0.999_999_9, 0.999_999_9, 0.999_999_9]] {
                    if let Some(s) = b.sample(wo, u[0], [u[1], u[2]]) {
                        assert!(s.weight.is_finite() && s.wi.is_finite() && s.pdf > 0.0, "{name}");
                        assert!(s.weight.min_element() >= 0.0, "{name}");
                    }
                }
            }
        }
    }
}

#[test]
fn two_sided_lobes_mirror_and_reflect_only() {
    let wo = dir(0.6, 0.2);
    let wi = dir(0.9, 2.5);
    for (name, b) in cases() {
        if matches!(
            b,
            Bsdf::Dielectric { .. }
                | Bsdf::Principled {
                    transmission: 0.01..,
                    ..
                }
        ) {
            continue;
        }
        let up = b.eval(wo, wi);
        let down = b.eval(mirror_z(wo), mirror_z(wi));
        assert!(
            (up - down).abs().max_element() <= 1e-6 * up.max_element().max(1.0),
            "{name}"
        );
        assert_eq!(b.eval(wo, mirror_z(wi)), Vec3::ZERO, "{name}: transmits");
        assert_eq!(b.pdf(wo, mirror_z(wi)), 0.0, "{name}");
    }
}

// ---- 6. Worked values ---------------------------------------------------------------------

#[test]
fn frame_is_orthonormal_and_round_trips() {
    let mut rng = Rng::new(2, 2);
    for i in 0..1000 {
        let n = if i < 4 {
            [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::new(0.0, 1e-7, -1.0).normalize()][i]
        } else {
            sample_sphere(rng.next_2d())
        };
        let f = Frame::from_normal(n);
        assert!((f.s.length() - 1.0).abs() < 1e-5 && (f.t.length() - 1.0).abs() < 1e-5);
        assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5 && f.t.dot(n).abs() < 1e-5);
        assert!((f.s.cross(f.t) - n).length() < 1e-4, "right-handed");
        let v = sample_sphere(rng.next_2d());
        assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
        assert!((f.to_local(n) - Vec3::Z).length() < 1e-5);
    }
}

#[test]
fn albedo_estimates() {
    assert_eq!(
        Bsdf::Diffuse {
            albedo: Vec3::splat(0.3)
        }
        .albedo(),
        Vec3::splat(0.3)
    );
    assert_eq!(Bsdf::Black.albedo(), Vec3::ZERO);
    let c = Bsdf::Conductor {
        fresnel: ConductorFresnel::One,
        tint: Vec3::splat(0.5),
        alpha: 0.2,
    };
    assert_eq!(c.albedo(), Vec3::splat(0.5));
}

/// The glTF metallic-roughness BRDF's values against the glTF 2.0 spec's formulas (Appendix
/// B), written out here in f64: material = mix(dielectric, metal, metallic), both layers'
/// specular_brdf = D * V with the separable Smith G (B.3.2), Schlick's Fresnel at V.H.
/// (The dielectric layer once used the height-correlated G: 0.5 % too bright at roughness 1,
/// found by the Mitsuba validation, crates/glint-io/tests/peers_guard.rs.)
#[test]
fn principled_matches_the_gltf_spec_formulas() {
    let base = [0.8f64, 0.4, 0.1];
    for (metallic, alpha) in [(0.0f32, 1.0f32), (0.0, 0.3), (1.0, 0.6), (0.4, 0.5)] {
        let b = Bsdf::Principled {
            base_color: Vec3::new(base[0] as f32, base[1] as f32, base[2] as f32),
            metallic,
            alpha,
            transmission: 0.0,
            eta: 1.5,
        };
        for (to, po, ti, pi) in [
            (0.3f32, 0.0f32, 0.9f32, 2.5f32),
            (1.2, 0.4, 0.5, 3.0),
            (0.7, 1.0, 1.3, 1.5),
        ] {
            let (wo, wi) = (dir(to, po), dir(ti, pi));
            let got = b.eval(wo, wi);
            let (v, l) = (wo.as_dvec3(), wi.as_dvec3());
            let h = (v + l).normalize();
            let (a2, nv, nl, nh, vh) = ((alpha as f64).powi(2), v.z, l.z, h.z, v.dot(h));
            let d = a2 / (std::f64::consts::PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
            let g1 = |n: f64| 2.0 * n / (n + (a2 + (1.0 - a2) * n * n).sqrt());
            let spec = d * g1(nv) * g1(nl) / (4.0 * nv * nl);
            let w5 = (1.0 - vh).powi(5);
            let fd = 0.04 + 0.96 * w5;
            for c in 0..3 {
                let dielectric = (1.0 - fd) * base[c] / std::f64::consts::PI + fd * spec;
                let metal = (base[c] + (1.0 - base[c]) * w5) * spec;
                let m = metallic as f64;
                let expect = ((1.0 - m) * dielectric + m * metal) * nl;
                assert!(
                    (got[c] as f64 - expect).abs() <= 1e-4 * expect.abs() + 1e-6,
                    "metallic {metallic} alpha {alpha} wo {wo} wi {wi} channel {c}: {} vs the spec's {expect}",
                    got[c]
                );
            }
        }
    }
}
