//! Colours the way Mitsuba 3's `scalar_rgb` variant reads them: `<spectrum>` lists of
//! `wavelength:value` pairs are integrated against the CIE 1931 colour matching functions (and,
//! for reflectances, the D65 illuminant) and turned into linear sRGB, exactly as Mitsuba's
//! `spectrum_list_to_srgb` does; plus Mitsuba's tables of named indices of refraction and of
//! conductor presets.

use glam::Vec3;

/// What a colour is for: Mitsuba converts spectra of reflectances (and other unitless
/// quantities) with the D65 illuminant and clamps them to [0, 1], and spectra of emitters
/// without D65, only clamping negative values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ColorUse {
    Reflectance,
    Emission,
    /// Indices of refraction (conductor eta and k): neither D65 nor an upper bound.
    Unbounded,
}

/// Mitsuba's `MI_CIE_MIN` and `MI_CIE_MAX`, in nanometres.
pub(super) const CIE_MIN: f64 = 360.0;
pub(super) const CIE_MAX: f64 = 830.0;
/// Mitsuba's `MI_CIE_Y_NORMALIZATION`: 1 / (the integral of its y-bar), so that a constant
/// spectrum 1 has Y = 1.
const CIE_Y_NORMALIZATION: f64 = 0.009_367_658_735_689_113;

/// CIE 1931 2-degree x-bar, y-bar, z-bar and the D65 illuminant (normalised so that its Y is 1,
/// as Mitsuba's `cie_d65` returns it), every 5 nm from 360 to 830 nm (the same 5 nm table,
/// linearly interpolated, that Mitsuba 3 uses).
const CIE_5NM: [[f64; 4]; 95] = [
    [1.299000e-04, 3.917000e-06, 6.061000e-04, 4.711063e-01],
    [2.321000e-04, 6.965000e-06, 1.086000e-03, 4.986362e-01],
    [4.149000e-04, 1.239000e-05, 1.946000e-03, 5.261663e-01],
    [7.416000e-04, 2.202000e-05, 3.486000e-03, 5.154912e-01],
    [1.368000e-03, 3.900000e-05, 6.450001e-03, 5.048162e-01],
    [2.236000e-03, 6.400000e-05, 1.054999e-02, 5.284158e-01],
    [4.243000e-03, 1.200000e-04, 2.005001e-02, 5.520164e-01],
    [7.650000e-03, 2.170000e-04, 3.621000e-02, 6.939726e-01],
    [1.431000e-02, 3.960000e-04, 6.785001e-02, 8.359299e-01],
    [2.319000e-02, 6.400000e-04, 1.102000e-01, 8.800270e-01],
    [4.351000e-02, 1.210000e-03, 2.074000e-01, 9.241251e-01],
    [7.763000e-02, 2.180000e-03, 3.713000e-01, 9.339526e-01],
    [1.343800e-01, 4.000000e-03, 6.456000e-01, 9.437802e-01],
    [2.147700e-01, 7.300000e-03, 1.039050e+00, 9.096904e-01],
    [2.839000e-01, 1.160000e-02, 1.385600e+00, 8.756016e-01],
    [3.285000e-01, 1.684000e-02, 1.622960e+00, 9.674353e-01],
    [3.482800e-01, 2.300000e-02, 1.747060e+00, 1.059270e+00],
    [3.480600e-01, 2.980000e-02, 1.782600e+00, 1.120595e+00],
    [3.362000e-01, 3.800000e-02, 1.772110e+00, 1.181930e+00],
    [3.187000e-01, 4.800000e-02, 1.744100e+00, 1.185991e+00],
    [2.908000e-01, 6.000000e-02, 1.669200e+00, 1.190051e+00],
    [2.511000e-01, 7.390000e-02, 1.528100e+00, 1.175142e+00],
    [1.953600e-01, 9.098000e-02, 1.287640e+00, 1.160242e+00],
    [1.421000e-01, 1.126000e-01, 1.041900e+00, 1.165606e+00],
    [9.564000e-02, 1.390200e-01, 8.129501e-01, 1.170970e+00],
    [5.795001e-02, 1.693000e-01, 6.162000e-01, 1.135050e+00],
    [3.201000e-02, 2.080200e-01, 4.651800e-01, 1.099130e+00],
    [1.470000e-02, 2.586000e-01, 3.533000e-01, 1.101867e+00],
    [4.900000e-03, 3.230000e-01, 2.720000e-01, 1.104615e+00],
    [2.400000e-03, 4.073000e-01, 2.123000e-01, 1.096776e+00],
    [9.300000e-03, 5.030000e-01, 1.582000e-01, 1.088938e+00],
    [2.910000e-02, 6.082000e-01, 1.117000e-01, 1.073725e+00],
    [6.327000e-02, 7.100000e-01, 7.824999e-02, 1.058512e+00],
    [1.096000e-01, 7.932000e-01, 5.725001e-02, 1.073149e+00],
    [1.655000e-01, 8.620000e-01, 4.216000e-02, 1.087796e+00],
    [2.257499e-01, 9.148501e-01, 2.984000e-02, 1.071210e+00],
    [2.904000e-01, 9.540000e-01, 2.030000e-02, 1.054623e+00],
    [3.597000e-01, 9.803000e-01, 1.340000e-02, 1.052805e+00],
    [4.334499e-01, 9.949501e-01, 8.749999e-03, 1.050997e+00],
    [5.120501e-01, 1.000000e+00, 5.749999e-03, 1.030562e+00],
    [5.945000e-01, 9.950000e-01, 3.900000e-03, 1.010127e+00],
    [6.784000e-01, 9.786000e-01, 2.749999e-03, 9.916127e-01],
    [7.621000e-01, 9.520000e-01, 2.100000e-03, 9.730981e-01],
    [8.425000e-01, 9.154000e-01, 1.800000e-03, 9.703394e-01],
    [9.163000e-01, 8.700000e-01, 1.650001e-03, 9.675808e-01],
    [9.786000e-01, 8.163000e-01, 1.400000e-03, 9.317092e-01],
    [1.026300e+00, 7.570000e-01, 1.100000e-03, 8.958375e-01],
    [1.056700e+00, 6.949000e-01, 1.000000e-03, 9.025074e-01],
    [1.062200e+00, 6.310000e-01, 8.000000e-04, 9.091773e-01],
    [1.045600e+00, 5.668000e-01, 6.000000e-04, 9.071206e-01],
    [1.002600e+00, 5.030000e-01, 3.400000e-04, 9.050650e-01],
    [9.384000e-01, 4.412000e-01, 2.400000e-04, 8.954668e-01],
    [8.544499e-01, 3.810000e-01, 1.900000e-04, 8.858685e-01],
    [7.514000e-01, 3.210000e-01, 1.000000e-04, 8.635942e-01],
    [6.424000e-01, 2.650000e-01, 4.999999e-05, 8.413209e-01],
    [5.419000e-01, 2.170000e-01, 3.000000e-05, 8.433947e-01],
    [4.479000e-01, 1.750000e-01, 2.000000e-05, 8.454686e-01],
    [3.608000e-01, 1.382000e-01, 1.000000e-05, 8.269206e-01],
    [2.835000e-01, 1.070000e-01, 0.000000e+00, 8.083726e-01],
    [2.187000e-01, 8.160000e-02, 0.000000e+00, 8.093211e-01],
    [1.649000e-01, 6.100000e-02, 0.000000e+00, 8.102696e-01],
    [1.212000e-01, 4.458000e-02, 0.000000e+00, 8.206901e-01],
    [8.740000e-02, 3.200000e-02, 0.000000e+00, 8.311106e-01],
    [6.360000e-02, 2.320000e-02, 0.000000e+00, 8.109403e-01],
    [4.677000e-02, 1.700000e-02, 0.000000e+00, 7.907702e-01],
    [3.290000e-02, 1.192000e-02, 0.000000e+00, 7.475215e-01],
    [2.270000e-02, 8.210000e-03, 0.000000e+00, 7.042739e-01],
    [1.584000e-02, 5.723000e-03, 0.000000e+00, 7.138085e-01],
    [1.135916e-02, 4.102000e-03, 0.000000e+00, 7.233431e-01],
    [8.110916e-03, 2.929000e-03, 0.000000e+00, 7.371808e-01],
    [5.790346e-03, 2.091000e-03, 0.000000e+00, 7.510196e-01],
    [4.109457e-03, 1.484000e-03, 0.000000e+00, 6.866493e-01],
    [2.899327e-03, 1.047000e-03, 0.000000e+00, 6.222789e-01],
    [2.049190e-03, 7.400000e-04, 0.000000e+00, 6.641062e-01],
    [1.439971e-03, 5.200000e-04, 0.000000e+00, 7.059336e-01],
    [9.999493e-04, 3.611000e-04, 0.000000e+00, 7.322039e-01],
    [6.900786e-04, 2.492000e-04, 0.000000e+00, 7.584743e-01],
    [4.760213e-04, 1.719000e-04, 0.000000e+00, 7.004203e-01],
    [3.323011e-04, 1.200000e-04, 0.000000e+00, 6.423673e-01],
    [2.348261e-04, 8.480000e-05, 0.000000e+00, 5.556246e-01],
    [1.661505e-04, 6.000000e-05, 0.000000e+00, 4.688829e-01],
    [1.174130e-04, 4.240000e-05, 0.000000e+00, 5.718513e-01],
    [8.307527e-05, 3.000000e-05, 0.000000e+00, 6.748196e-01],
    [5.870652e-05, 2.120000e-05, 0.000000e+00, 6.575333e-01],
    [4.150994e-05, 1.499000e-05, 0.000000e+00, 6.402470e-01],
    [2.935326e-05, 1.060000e-05, 0.000000e+00, 6.448997e-01],
    [2.067383e-05, 7.465700e-06, 0.000000e+00, 6.495523e-01],
    [1.455977e-05, 5.257800e-06, 0.000000e+00, 6.250456e-01],
    [1.025398e-05, 3.702900e-06, 0.000000e+00, 6.005399e-01],
    [7.221456e-06, 2.607800e-06, 0.000000e+00, 5.626955e-01],
    [5.085868e-06, 1.836600e-06, 0.000000e+00, 5.248521e-01],
    [3.581652e-06, 1.293400e-06, 0.000000e+00, 5.525376e-01],
    [2.522525e-06, 9.109300e-07, 0.000000e+00, 5.802233e-01],
    [1.776509e-06, 6.415300e-07, 0.000000e+00, 5.947276e-01],
    [1.251141e-06, 4.518100e-07, 0.000000e+00, 6.092331e-01],
];

fn cie_at(w: f64) -> [f64; 4] {
    let x = ((w - CIE_MIN) / 5.0).clamp(0.0, (CIE_5NM.len() - 1) as f64);
    let i = (x.floor() as usize).min(CIE_5NM.len() - 2);
    let t = x - i as f64;
    let (a, b) = (CIE_5NM[i], CIE_5NM[i + 1]);
    [0, 1, 2, 3].map(|k| a[k] + (b[k] - a[k]) * t)
}

/// CIE XYZ to linear sRGB (Mitsuba's `xyz_to_srgb`).
pub(super) fn xyz_to_srgb(x: f64, y: f64, z: f64) -> [f64; 3] {
    [
        3.240479 * x - 1.537150 * y - 0.498535 * z,
        -0.969256 * x + 1.875991 * y + 0.041556 * z,
        0.055648 * x - 0.204043 * y + 1.057311 * z,
    ]
}

/// Linear sRGB of a piecewise-linear spectrum given by `(wavelength, value)` pairs sorted by
/// wavelength (at least two): Mitsuba's `spectrum_list_to_srgb` (1000 steps over 360..830 nm,
/// zero outside the listed range), with the bounds and D65 weighting that `use_` implies.
/// Returns the colour and whether it was clamped (out of gamut).
pub(super) fn spectrum_to_rgb(pairs: &[(f64, f64)], use_: ColorUse) -> (Vec3, bool) {
    let d65 = use_ == ColorUse::Reflectance;
    let (Some(first), Some(last)) = (pairs.first(), pairs.last()) else {
        return (Vec3::ZERO, false);
    };
    let mut xyz = [0.0f64; 3];
    const STEPS: usize = 1000;
    let mut index = 0usize;
    for i in 0..STEPS {
        let w = CIE_MIN + (i as f64 / (STEPS - 1) as f64) * (CIE_MAX - CIE_MIN);
        if w < first.0 || w > last.0 {
            continue;
        }
        // The interval [index, index + 1] that holds w (w only grows).
        while index + 2 < pairs.len() && pairs[index + 1].0 <= w {
            index += 1;
        }
        let v = if pairs.len() == 1 {
            first.1
        } else {
            let ((w0, v0), (w1, v1)) = (pairs[index], pairs[index + 1]);
            if w1 > w0 {
                v0 + (v1 - v0) * (w - w0) / (w1 - w0)
            } else {
                v0
            }
        };
        let c = cie_at(w);
        let weight = v * if d65 { c[3] } else { 1.0 };
        for k in 0..3 {
            xyz[k] += c[k] * weight;
        }
    }
    let scale = (CIE_MAX - CIE_MIN) / STEPS as f64 * CIE_Y_NORMALIZATION;
    let rgb = xyz_to_srgb(xyz[0] * scale, xyz[1] * scale, xyz[2] * scale);
    let upper = if use_ == ColorUse::Reflectance {
        1.0
    } else {
        f64::INFINITY
    };
    let clamped = rgb.map(|c| if c.is_finite() { c.clamp(0.0, upper) } else { 0.0 });
    let changed = clamped.iter().zip(rgb.iter()).any(|(a, b)| a != b);
    let out = Vec3::new(clamped[0] as f32, clamped[1] as f32, clamped[2] as f32);
    (out, changed)
}

/// A constant spectrum `v`: grey for reflectances (Mitsuba keeps it uniform), but for emitters
/// Mitsuba's `scalar_rgb` integrates it like a list over the whole visible range, which is
/// not quite white.
pub(super) fn uniform_to_rgb(v: f64, use_: ColorUse) -> Vec3 {
    match use_ {
        ColorUse::Emission => spectrum_to_rgb(&[(CIE_MIN, v), (CIE_MAX, v)], use_).0,
        _ => Vec3::splat(v as f32),
    }
}

/// Mitsuba's table of named indices of refraction (`int_ior="bk7"`).
pub(super) const IOR_TABLE: [(&str, f32); 23] = [
    ("vacuum", 1.0),
    ("helium", 1.000036),
    ("hydrogen", 1.000132),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

pub(super) fn named_ior(name: &str) -> Option<f32> {
    let lower = name.trim().to_ascii_lowercase();
    IOR_TABLE.iter().find(|(n, _)| *n == lower).map(|&(_, v)| v)
}

/// Complex indices of refraction (eta, k) of Mitsuba's conductor `material` presets. The
/// metals glint's core knows ([`glint_core::bsdf::CONDUCTOR_PRESETS`]: Au, Ag, Cu, Al and their
/// long names) come from [`glint_core::bsdf::conductor_preset`], matched as spelled there (Mitsuba's
/// names are case-sensitive element symbols; the core's long names are accepted as a glint
/// extension). The core's RGB values differ from what Mitsuba 3's `scalar_rgb` variant prints by
/// less than 0.1%.
pub(super) fn conductor_preset(name: &str) -> Option<(Vec3, Vec3)> {
    if glint_core::bsdf::CONDUCTOR_PRESETS.contains(&name) {
        return glint_core::bsdf::conductor_preset(name);
    }
    LOCAL_CONDUCTORS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|&(_, eta, k)| (Vec3::from_array(eta), Vec3::from_array(k)))
}

/// Mitsuba presets the core's table lacks, kept here so that scenes naming them still load:
/// (name, eta, k) as Mitsuba 3's `scalar_rgb` variant turns its spectral data into RGB.
const LOCAL_CONDUCTORS: [(&str, [f32; 3], [f32; 3]); 1] =
    [("Cr", [4.36967, 2.91651, 1.6549], [5.20655, 4.23131, 3.7547])];

/// The conductor presets glint knows, for messages (Mitsuba's spellings; see [`conductor_preset`]).
pub(super) const CONDUCTOR_NAMES: [&str; 6] = ["none", "Au", "Ag", "Cu", "Al", "Cr"];
