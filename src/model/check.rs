//! Derivative checks of the assembled energies against central finite differences.
//!
//! For every term F_t of a [`Vesicle`] and random directions d (entries uniform in
//! [−1, 1], scaled by the vesicle radius R), with step h = 1e-5:
//! - gradient: `∇F_t·d` against the Richardson extrapolation of central differences
//!   at steps h and h/2 (error O(h⁴));
//! - Hessian: `∇²F_t d` against `(∇F_t(x + hd) − ∇F_t(x − hd)) / 2h`, compared as
//!   vectors in the Euclidean norm.
//!
//! Central differences have truncation error O(h²) ≈ 1e-10 relative here (O(h⁴)
//! after extrapolation) and round-off ≈ ε/h ≈ 1e-11, so exact derivatives give
//! errors near 1e-9 and a wrong term shows up many orders above. The gradient error is
//! |∇F·d − fd| / (‖∇F‖‖d‖ + h‖∇²F d‖‖d‖); the Hessian error is
//! ‖∇²F d − fd‖ / max(‖∇²F d‖, ‖fd‖) with a floor of 1e-8 of the term's scale.

use super::Vesicle;
use crate::assembly::HessianPattern;
use crate::energy::Order;
use crate::numerics::random::SplitMix;
use nalgebra::Vector3;

/// Worst relative errors of one term.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TermCheck {
    pub name: &'static str,
    pub gradient_rel_error: f64,
    pub hessian_rel_error: f64,
}

/// Worst relative errors over all terms and directions.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DerivativeCheck {
    pub gradient_rel_error: f64,
    pub hessian_rel_error: f64,
    pub per_term: Vec<TermCheck>,
}

/// `y = H d` for a symmetric matrix stored as its upper triangle in `pattern`.
pub fn symmetric_upper_matvec(pattern: &HessianPattern, values: &[f64], d: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
    for j in 0..pattern.n_dofs() {
        for p in cp[j]..cp[j + 1] {
            let i = ri[p];
            y[i] += values[p] * d[j];
            if i != j {
                y[j] += values[p] * d[i];
            }
        }
    }
}

/// Compares every term's gradient and Hessian with central differences along
/// `n_directions` random directions (see the module doc).
pub fn check_derivatives(
    vesicle: &Vesicle,
    x: &[Vector3<f64>],
    n_directions: usize,
    seed: u64,
) -> DerivativeCheck {
    let nt = vesicle.terms.len();
    let n = 3 * x.len();
    let h = 1e-5;
    let scale = vesicle.reduced.radius;
    let pattern = vesicle.assembler.pattern();
    let mut ws = vesicle.workspace();
    // Each term's own Hessian (coefficient vector e_t).
    let mut hessians = Vec::with_capacity(nt);
    let mut values = vec![0.0; nt];
    let mut gradients = Vec::with_capacity(nt);
    for t in 0..nt {
        let mut c = vec![0.0; nt];
        c[t] = 1.0;
        vesicle.assemble(x, &c, Order::Hessian, &mut ws);
        hessians.push(ws.hessian.clone());
        if t == 0 {
            values.copy_from_slice(&ws.values);
            gradients = ws.gradients.clone();
        }
    }
    let zeros = vec![0.0; nt];
    let mut rng = SplitMix(seed);
    let mut worst = vec![(0.0f64, 0.0f64); nt];
    let mut hd = vec![0.0; n];
    for _ in 0..n_directions {
        let d: Vec<f64> = (0..n).map(|_| scale * rng.next()).collect();
        let shifted = |s: f64| -> Vec<Vector3<f64>> {
            x.iter()
                .enumerate()
                .map(|(i, p)| p + s * Vector3::new(d[3 * i], d[3 * i + 1], d[3 * i + 2]))
                .collect()
        };
        vesicle.assemble(&shifted(h), &zeros, Order::Gradient, &mut ws);
        let (fp, gp) = (ws.values.clone(), ws.gradients.clone());
        // Values at ±h/2 for a Richardson-extrapolated first derivative (O(h⁴)), so
        // that a term whose gradient vanishes at x (the strain energy at its reference)
        // is still checked far below its truncation error.
        vesicle.assemble(&shifted(0.5 * h), &zeros, Order::Value, &mut ws);
        let fp2 = ws.values.clone();
        vesicle.assemble(&shifted(-0.5 * h), &zeros, Order::Value, &mut ws);
        let fm2 = ws.values.clone();
        vesicle.assemble(&shifted(-h), &zeros, Order::Gradient, &mut ws);
        let (fm, gm) = (&ws.values, &ws.gradients);
        let d_norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        for t in 0..nt {
            symmetric_upper_matvec(pattern, &hessians[t], &d, &mut hd);
            let hd_norm = hd.iter().map(|v| v * v).sum::<f64>().sqrt();
            let g = &gradients[t];
            let g_norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
            let analytic: f64 = g.iter().zip(&d).map(|(a, b)| a * b).sum();
            let fd = (4.0 * (fp2[t] - fm2[t]) / h - (fp[t] - fm[t]) / (2.0 * h)) / 3.0;
            // Relative to the natural scale ‖∇F‖‖d‖ of a directional derivative (a random
            // d is nearly orthogonal to ∇F in 3n dimensions, so |∇F·d| alone would
            // measure round-off), or, where ∇F vanishes (strain at its reference), to
            // the gradient's change h‖Hd‖ over the step.
            let scale_g = g_norm * d_norm + h * hd_norm * d_norm;
            worst[t].0 = worst[t]
                .0
                .max((analytic - fd).abs() / scale_g.max(f64::MIN_POSITIVE));

            let mut diff2 = 0.0;
            let mut fd2 = 0.0;
            for k in 0..n {
                let fdk = (gp[t][k] - gm[t][k]) / (2.0 * h);
                diff2 += (hd[k] - fdk).powi(2);
                fd2 += fdk * fdk;
            }
            let floor = 1e-8 * (hd_norm + g_norm / scale);
            let e = diff2.sqrt() / hd_norm.max(fd2.sqrt()).max(floor).max(f64::MIN_POSITIVE);
            worst[t].1 = worst[t].1.max(e);
        }
    }
    let names = vesicle.term_names();
    let per_term: Vec<TermCheck> = (0..nt)
        .map(|t| TermCheck {
            name: names[t],
            gradient_rel_error: worst[t].0,
            hessian_rel_error: worst[t].1,
        })
        .collect();
    DerivativeCheck {
        gradient_rel_error: per_term
            .iter()
            .map(|c| c.gradient_rel_error)
            .fold(0.0, f64::max),
        hessian_rel_error: per_term
            .iter()
            .map(|c| c.hessian_rel_error)
            .fold(0.0, f64::max),
        per_term,
    }
}
