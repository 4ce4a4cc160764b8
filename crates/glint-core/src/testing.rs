//! Statistics shared by the crate's tests: the chi-square distribution's p-value and
//! Pearson's goodness-of-fit test with Mitsuba's pooling of sparse cells.

pub(crate) fn ln_gamma(x: f64) -> f64 {
    // Lanczos (g = 7, n = 9).
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma Q(a, x) = Γ(a, x) / Γ(a): series for x < a + 1, continued fraction otherwise.
pub(crate) fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut sum) = (a, 1.0 / a);
        let mut del = sum;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - gln).exp()
    } else {
        // Modified Lentz.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}

/// p-value of a chi-square statistic with `dof` degrees of freedom.
pub(crate) fn chi2_p_value(chi2: f64, dof: f64) -> f64 {
    gamma_q(0.5 * dof, 0.5 * chi2)
}

/// Pearson's statistic: the sum over cells of (observed - expected)^2 / expected, no cell
/// pooled (for cells that all expect many samples).
pub(crate) fn pearson(observed: impl IntoIterator<Item = f64>, expected: impl IntoIterator<Item = f64>) -> f64 {
    observed.into_iter().zip(expected).map(|(o, e)| term(o, e)).sum()
}

#[inline]
fn term(o: f64, e: f64) -> f64 {
    (o - e) * (o - e) / e
}

/// Pearson chi-square of observed vs expected counts, cells with expected < 5 pooled (as Mitsuba's chi2).
/// Returns (p-value, dof) or an error string.
pub(crate) fn chi2_test(observed: &[f64], expected: &[f64]) -> Result<(f64, usize), String> {
    let mut idx: Vec<usize> = (0..observed.len()).collect();
    idx.sort_by(|&a, &b| expected[a].partial_cmp(&expected[b]).unwrap());
    let (mut pool_o, mut pool_e, mut chi2, mut cells) = (0.0, 0.0, 0.0, 0usize);
    for &i in &idx {
        let (o, e) = (observed[i], expected[i]);
        if e <= 0.0 && o > 0.0 {
            return Err(format!("{o} samples in a cell with expected count 0 (cell {i})"));
        }
        if e < 5.0 {
            pool_o += o;
            pool_e += e;
            if pool_e >= 5.0 {
                chi2 += term(pool_o, pool_e);
                cells += 1;
                pool_o = 0.0;
                pool_e = 0.0;
            }
        } else {
            chi2 += term(o, e);
            cells += 1;
        }
    }
    if pool_e > 0.0 {
        // Fold the remainder into the statistic as one more cell.
        chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e.max(1.0);
        cells += 1;
    }
    if cells < 2 {
        return Err("too few cells".into());
    }
    Ok((chi2_p_value(chi2, (cells - 1) as f64), cells - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_p_value_known_values() {
        // Q(1, x) = exp(-x).
        for x in [0.1, 1.0, 5.0, 20.0] {
            assert!((gamma_q(1.0, x) - (-x).exp()).abs() < 1e-12);
        }
        // Upper 5% / 1% points of the chi-square distribution (tables).
        for (x, dof, p) in [
            (3.841_459, 1.0, 0.05),
            (18.307_038, 10.0, 0.05),
            (124.342_113, 100.0, 0.05),
            (6.634_897, 1.0, 0.01),
            (37.566_235, 20.0, 0.01),
            (9.341_818, 10.0, 0.5),
        ] {
            let got = chi2_p_value(x, dof);
            assert!((got - p).abs() < 1e-6, "chi2 {x} dof {dof}: {got} != {p}");
        }
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
    }
}
