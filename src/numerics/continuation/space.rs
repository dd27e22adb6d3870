//! Points and directions `x = (u, λ)` of the extended space ℝⁿ⁺¹, with the scaled
//! inner product `⟨a, b⟩_W = Σᵢ wᵢ aᵢ bᵢ + w_λ a_λ b_λ` of [`super::Scaling`].
//! Plain Euclidean helpers on ℝⁿ (null vectors are eigenvectors of `G_u`, a
//! property of the matrix, so they are normalized without weights) sit here too.

use super::problem::Scaling;

/// A point or a direction in ℝⁿ⁺¹.
#[derive(Clone, Debug, PartialEq)]
pub struct Extended {
    pub u: Vec<f64>,
    pub lambda: f64,
}

impl Extended {
    pub fn zeros(n: usize) -> Self {
        Extended {
            u: vec![0.0; n],
            lambda: 0.0,
        }
    }

    /// `self += a · d`.
    pub fn add_scaled(&mut self, a: f64, d: &Extended) {
        axpy(a, &d.u, &mut self.u);
        self.lambda += a * d.lambda;
    }

    pub fn scale(&mut self, a: f64) {
        self.u.iter_mut().for_each(|x| *x *= a);
        self.lambda *= a;
    }

    pub fn is_finite(&self) -> bool {
        self.lambda.is_finite() && self.u.iter().all(|x| x.is_finite())
    }
}

impl Scaling {
    /// `⟨a, b⟩_W`.
    pub fn dot(&self, a: &Extended, b: &Extended) -> f64 {
        let du: f64 = self
            .u
            .iter()
            .zip(a.u.iter().zip(&b.u))
            .map(|(w, (x, y))| w * x * y)
            .sum();
        du + self.lambda * a.lambda * b.lambda
    }

    pub fn norm(&self, a: &Extended) -> f64 {
        self.dot(a, a).sqrt()
    }

    /// `‖a − b‖_W`.
    pub fn distance(&self, a: &Extended, b: &Extended) -> f64 {
        let du: f64 = self
            .u
            .iter()
            .zip(a.u.iter().zip(&b.u))
            .map(|(w, (x, y))| w * (x - y) * (x - y))
            .sum();
        (du + self.lambda * (a.lambda - b.lambda).powi(2)).sqrt()
    }

    /// Scales `a` to unit W-norm; returns the norm it had.
    pub fn normalize(&self, a: &mut Extended) -> f64 {
        let norm = self.norm(a);
        a.scale(1.0 / norm);
        norm
    }

    /// The row `(W_u t_u, w_λ t_λ)` of the linear form `x ↦ ⟨t, x⟩_W`.
    pub fn covector(&self, t: &Extended) -> Extended {
        Extended {
            u: self.u.iter().zip(&t.u).map(|(w, x)| w * x).collect(),
            lambda: self.lambda * t.lambda,
        }
    }

    /// The angle between two W-unit vectors.
    pub fn angle(&self, a: &Extended, b: &Extended) -> f64 {
        self.dot(a, b).clamp(-1.0, 1.0).acos()
    }
}

pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `y += a · x`.
pub fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    y.iter_mut().zip(x).for_each(|(y, x)| *y += a * x);
}

/// Scales `v` to unit Euclidean norm with its largest-magnitude entry positive, so
/// that a null vector (defined up to sign) is reproducible and "+φ" means something.
pub fn normalize_signed(v: &mut [f64]) {
    let n = norm(v);
    let largest = v
        .iter()
        .copied()
        .fold(0.0_f64, |m, x| if x.abs() > m.abs() { x } else { m });
    let s = if largest < 0.0 { -1.0 / n } else { 1.0 / n };
    v.iter_mut().for_each(|x| *x *= s);
}
