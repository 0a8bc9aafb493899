//! Real roots of univariate polynomials (coefficients in ascending order: `c[0] + c[1] x + …`).
//!
//! Roots come from the eigenvalues of the companion matrix (nalgebra's real Schur form), are kept
//! when their imaginary part is small, then polished by Newton on the polynomial itself.

use nalgebra::DMatrix;

/// Leading coefficients smaller than this, relative to the largest, are treated as zero.
const LEADING_TRIM: f64 = 1e-12;
/// Imaginary parts below this, relative to `1 + |re|`, count as real (before polishing).
const IMAG_TOL: f64 = 1e-6;
const NEWTON_STEPS: usize = 4;

/// Evaluates the polynomial and its derivative at `x` (Horner).
#[inline]
pub fn eval_with_derivative(c: &[f64], x: f64) -> (f64, f64) {
    let mut p = 0.0;
    let mut dp = 0.0;
    for &ck in c.iter().rev() {
        dp = dp * x + p;
        p = p * x + ck;
    }
    (p, dp)
}

/// Evaluates the polynomial at `x`.
#[inline]
pub fn eval(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |p, &ck| p * x + ck)
}

/// Product of two polynomials.
pub fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// Sum of two polynomials.
pub fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len().max(b.len())];
    for (k, &x) in a.iter().enumerate() {
        out[k] += x;
    }
    for (k, &x) in b.iter().enumerate() {
        out[k] += x;
    }
    out
}

/// All real roots, ascending, each polished by Newton. Tiny leading coefficients are trimmed;
/// the zero polynomial and constants have no roots.
pub fn real_roots(c: &[f64]) -> Vec<f64> {
    let cmax = c.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if !(cmax > 0.0) || !cmax.is_finite() {
        return Vec::new();
    }
    let mut deg = c.len() - 1;
    while deg > 0 && c[deg].abs() <= LEADING_TRIM * cmax {
        deg -= 1;
    }
    let c = &c[..=deg];
    let mut roots = match deg {
        0 => Vec::new(),
        1 => vec![-c[0] / c[1]],
        2 => quadratic_roots(c[2], c[1], c[0]),
        _ => {
            let mut comp = DMatrix::<f64>::zeros(deg, deg);
            for k in 1..deg {
                comp[(k, k - 1)] = 1.0;
            }
            for k in 0..deg {
                comp[(k, deg - 1)] = -c[k] / c[deg];
            }
            comp.complex_eigenvalues()
                .iter()
                .filter(|z| z.im.abs() <= IMAG_TOL * (1.0 + z.re.abs()))
                .map(|z| z.re)
                .collect()
        }
    };
    for r in roots.iter_mut() {
        for _ in 0..NEWTON_STEPS {
            let (p, dp) = eval_with_derivative(c, *r);
            if dp == 0.0 || !p.is_finite() {
                break;
            }
            let step = p / dp;
            if !step.is_finite() {
                break;
            }
            *r -= step;
        }
    }
    roots.retain(|r| r.is_finite());
    roots.sort_by(f64::total_cmp);
    roots
}

/// Real roots of `a x² + b x + c` (numerically stable form); a double root is returned once.
pub fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    if a == 0.0 {
        return if b != 0.0 { vec![-c / b] } else { Vec::new() };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return Vec::new();
    }
    if disc == 0.0 {
        return vec![-b / (2.0 * a)];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let mut r = vec![q / a];
    if q != 0.0 {
        r.push(c / q);
    } else {
        r.push(0.0);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_product_of_linear_factors() {
        let want = [-3.0, -0.5, 0.25, 2.0, 7.0];
        let mut p = vec![1.0];
        for r in want {
            p = mul(&p, &[-r, 1.0]);
        }
        // times an irreducible quadratic: two complex roots that must be dropped
        p = mul(&p, &[1.0, 0.0, 1.0]);
        let got = real_roots(&p);
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-10, "{g} vs {w}");
        }
    }

    #[test]
    fn quadratic_stable_for_tiny_root() {
        let r = quadratic_roots(1.0, -1e8, 1.0);
        assert!(r.iter().any(|x| (x - 1e-8).abs() < 1e-20));
    }

    #[test]
    fn trims_leading_zero() {
        let r = real_roots(&[-2.0, 1.0, 1e-20]);
        assert_eq!(r.len(), 1);
        assert!((r[0] - 2.0).abs() < 1e-12);
    }
}
