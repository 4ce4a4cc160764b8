//! Small vector helpers on top of glam's `Vec3` (f32, `Copy`).

use glam::Vec3;

/// Largest absolute coordinate: the scale that floating-point error of a point grows with.
#[inline]
pub fn max_abs(v: Vec3) -> f32 {
    v.abs().max_element()
}

/// Mirror reflection of direction `d` about normal `n` (unit): R = D - 2(D.N)N.
#[inline]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

/// An orthonormal basis (t, b) completing unit `n`, without branches on the hot path
/// (Duff et al. 2017, "Building an orthonormal basis, revisited").
#[inline]
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Relative luminance of linear sRGB (Rec. 709 weights, as Mitsuba's `luminance()`): the
/// one brightness of a colour the renderer uses (light power, environment-map sampling,
/// adaptive sampling).
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Snell's law: the refracted direction of unit `d` through a surface with unit normal `n`
/// facing against `d` (n.d < 0), with `eta` = n_transmitted / n_incident and `cos_t` the
/// transmitted cosine (from [`crate::bsdf::fresnel::fresnel_dielectric_outside`]).
#[inline]
pub fn refract(d: Vec3, n: Vec3, eta: f32, cos_t: f32) -> Vec3 {
    let cos_i = -d.dot(n);
    (d / eta + n * (cos_i / eta - cos_t)).normalize()
}

/// True when every component is finite.
#[inline]
pub fn is_finite(v: Vec3) -> bool {
    v.is_finite()
}

/// sin(x) and cos(x) for |x| <= pi/4 by their Taylor polynomials (through x^9 and x^8),
/// within 3e-8 of the true values there: a few multiplies and adds, inlined, where libm's
/// `sinf`/`cosf` are calls with a range reduction that the concentric disc map never needs
/// (and whose last bit differs between C libraries: these are the same IEEE operations on
/// every target, wasm32 included).
#[inline(always)]
pub fn sin_cos_quarter_pi(x: f32) -> (f32, f32) {
    debug_assert!(x.abs() <= std::f32::consts::FRAC_PI_4 * 1.0001, "{x}");
    let x2 = x * x;
    // Horner, highest degree first; coefficients are 1/n! with alternating signs.
    let s = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0))));
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect_worked_example() {
        // D=(1,0,0) hits a sphere with N=(-1,0,0): R = D - 2(D.N)N = (-1,0,0).
        let r = reflect(Vec3::X, -Vec3::X);
        assert_eq!(r, -Vec3::X);
        // 45 degrees onto a floor.
        let r = reflect(Vec3::new(1.0, -1.0, 0.0), Vec3::Y);
        assert_eq!(r, Vec3::new(1.0, 1.0, 0.0));
    }

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            -Vec3::Z,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
            Vec3::new(0.0, 0.0, -0.999_999).normalize(),
        ] {
            let (t, b) = orthonormal_basis(n);
            assert!((t.length() - 1.0).abs() < 1e-5);
            assert!((b.length() - 1.0).abs() < 1e-5);
            assert!(t.dot(b).abs() < 1e-5 && t.dot(n).abs() < 1e-5 && b.dot(n).abs() < 1e-5);
        }
    }

    #[test]
    fn max_abs_picks_largest_magnitude() {
        assert_eq!(max_abs(Vec3::new(1.0, -7.0, 3.0)), 7.0);
    }
    #[test]
    fn sin_cos_quarter_pi_matches_f64() {
        let q = std::f64::consts::FRAC_PI_4;
        let mut worst = 0.0f64;
        for i in -20_000..=20_000 {
            let x = (i as f64 / 20_000.0 * q) as f32;
            let (s, c) = sin_cos_quarter_pi(x);
            worst = worst.max((s as f64 - (x as f64).sin()).abs());
            worst = worst.max((c as f64 - (x as f64).cos()).abs());
            assert!(s * s + c * c <= 1.0 + 3.0 * f32::EPSILON, "{x}");
        }
        assert!(worst < 1.5e-7, "worst error {worst}");
        assert_eq!(sin_cos_quarter_pi(0.0), (0.0, 1.0));
        let (s, c) = sin_cos_quarter_pi(std::f32::consts::FRAC_PI_4);
        assert!((s - c).abs() < 2.0 * f32::EPSILON, "{s} {c}");
    }
}
