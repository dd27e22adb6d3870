//! Small problems with known answers that exercise the engine on its own.
//!
//! Tiny systems implement [`DenseSystem`] and run through [`Dense`] (LU for the
//! solves, the symmetric eigenvalues for the inertia: all of them are symmetric,
//! gradient-like systems, as the vesicle's KKT system is). The discretized Bratu
//! problem runs through the crate's sparse LDLᵀ ([`SymmetricFactor`]), so the
//! engine is also exercised with a sparse factorization and no dense Jacobian.
//!
//! | sample | G(u, λ) | known answer |
//! |---|---|---|
//! | [`Fold`] | u² + λ | fold at (0, 0); branch u = ±√(−λ) |
//! | [`LogFold`] | u³ − u + e^λ | fold at u = 1/√3, λ = ln(2/(3√3)) (a parameter p = e^λ continued in its logarithm) |
//! | [`Transcritical`] | λu − u² | branch point at (0, 0); branches u = 0 and u = λ |
//! | [`Pitchfork`] | ∇E, E = ½(a − p)² + ½b²(1 − a) + ¼b⁴, p = λ + βλ² | primary (p, 0); pitchfork at p = 1; secondary a = 2p − 1, b = ±√(2(p − 1)) |
//! | [`SplitPair`] | ((λ − μ₁)x − x r², (λ − μ₂)y − y r²), r² = x² + y² | an O(2) pitchfork at μ split into two: branch points at λ = μ₁, μ₂; branches x² = λ − μ₁ and y² = λ − μ₂ |
//! | [`Spurious`] | any [`DenseSystem`], whose `prepare` counts one extra negative eigenvalue for λ > λ_s | the system's own branch points only: its true spectrum is given by `stability` |
//! | [`Bratu`] | −u'' − λeᵘ on (0, 1), u(0) = u(1) = 0, central differences | fold at λ* = 8(x² − 1), x tanh x = 1, as h → 0 |
//!
//! The Bratu problem's exact solution is `u = −2 ln(cosh(θ(x − ½)/2) / cosh(θ/4))`
//! with `λ = θ² / (2 cosh²(θ/4))`; λ is largest where `(θ/4) tanh(θ/4) = 1`, which
//! gives [`bratu_fold`]. Central differences have an error expansion in even powers
//! of h, so Richardson extrapolation of two meshes' folds approaches λ* at O(h⁴).

use super::problem::Result;
use super::problem::{ContinuationProblem, InertiaInfo, Scaling, Spectrum};
use crate::numerics::linear::{FactorError, SymmetricFactor};
use nalgebra::{DMatrix, DMatrixViewMut};

/// A small system with a dense, symmetric Jacobian.
pub trait DenseSystem {
    fn dim(&self) -> usize;
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]);
    fn jacobian(&self, u: &[f64], lambda: f64) -> DMatrix<f64>;
    fn d_lambda(&self, u: &[f64], lambda: f64, out: &mut [f64]);
}

/// A [`DenseSystem`] as a [`ContinuationProblem`]: LU solves, eigenvalue inertia.
pub struct Dense<S> {
    pub system: S,
    jacobian: DMatrix<f64>,
    lu: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    /// Number of factorizations, for tests that count the work.
    pub factorizations: usize,
}

impl<S: DenseSystem> Dense<S> {
    pub fn new(system: S) -> Self {
        let n = system.dim();
        Dense {
            system,
            jacobian: DMatrix::zeros(n, n),
            lu: None,
            factorizations: 0,
        }
    }
}

impl<S: DenseSystem> ContinuationProblem for Dense<S> {
    fn dim(&self) -> usize {
        self.system.dim()
    }

    fn residual(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        self.system.residual(u, lambda, out);
        Ok(())
    }

    fn prepare(&mut self, u: &[f64], lambda: f64) -> Result<InertiaInfo> {
        self.factorizations += 1;
        self.jacobian = self.system.jacobian(u, lambda);
        let eigenvalues = self.jacobian.clone().symmetric_eigenvalues();
        let lu = self.jacobian.clone().lu();
        if let Some(index) = lu.u().diagonal().iter().position(|d| *d == 0.0) {
            self.lu = None;
            return Err(FactorError::ZeroPivot { index }.into());
        }
        self.lu = Some(lu);
        let n_neg = eigenvalues.iter().filter(|e| **e < 0.0).count();
        Ok(InertiaInfo {
            n_neg: Some(n_neg),
            det_sign: Some(if n_neg % 2 == 0 { 1 } else { -1 }),
            stability: None,
        })
    }

    fn solve(&mut self, rhs: &mut [f64], k: usize) -> Result<()> {
        let n = self.system.dim();
        let lu = self.lu.as_ref().expect("solve after a successful prepare");
        let mut b = DMatrixViewMut::from_slice(rhs, n, k);
        lu.solve_mut(&mut b);
        Ok(())
    }

    fn apply_jacobian(&mut self, v: &[f64], out: &mut [f64]) -> Result<()> {
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..v.len()).map(|j| self.jacobian[(i, j)] * v[j]).sum();
        }
        Ok(())
    }

    fn d_residual_d_parameter(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        self.system.d_lambda(u, lambda, out);
        Ok(())
    }
}

/// A [`Dense`] system whose factorization also counts a spurious negative
/// eigenvalue for λ > `spurious_at` (as the vesicle's stabilized K counts
/// reparametrization modes), and which supplies its true spectrum through
/// [`ContinuationProblem::stability`]: branch points must be found from that, and the
/// spurious change of the count must not be reported.
pub struct Spurious<S> {
    pub dense: Dense<S>,
    pub spurious_at: f64,
    /// Whether `stability` answers (false: the engine sees only the spurious count).
    pub own_stability: bool,
}

impl<S: DenseSystem> ContinuationProblem for Spurious<S> {
    fn dim(&self) -> usize {
        self.dense.dim()
    }
    fn residual(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        self.dense.residual(u, lambda, out)
    }
    fn prepare(&mut self, u: &[f64], lambda: f64) -> Result<InertiaInfo> {
        let mut inertia = self.dense.prepare(u, lambda)?;
        if lambda > self.spurious_at {
            inertia.n_neg = inertia.n_neg.map(|n| n + 1);
            inertia.det_sign = inertia.det_sign.map(|s| -s);
        }
        Ok(inertia)
    }
    fn solve(&mut self, rhs: &mut [f64], k: usize) -> Result<()> {
        self.dense.solve(rhs, k)
    }
    fn apply_jacobian(&mut self, v: &[f64], out: &mut [f64]) -> Result<()> {
        self.dense.apply_jacobian(v, out)
    }
    fn d_residual_d_parameter(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        self.dense.d_residual_d_parameter(u, lambda, out)
    }
    fn stability(&mut self, u: &[f64], lambda: f64, k: usize) -> Result<Option<Spectrum>> {
        if !self.own_stability {
            return Ok(None);
        }
        let eigen = self.dense.system.jacobian(u, lambda).symmetric_eigen();
        let mut order: Vec<usize> = (0..eigen.eigenvalues.len()).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
        order.truncate(k);
        Ok(Some(Spectrum {
            n_neg: eigen.eigenvalues.iter().filter(|e| **e < 0.0).count(),
            eigenvalues: order.iter().map(|&i| eigen.eigenvalues[i]).collect(),
            vectors: order
                .iter()
                .map(|&i| eigen.eigenvectors.column(i).iter().copied().collect())
                .collect(),
            residuals: vec![0.0; order.len()],
        }))
    }
}

/// `G = u² + λ`.
pub struct Fold;

impl DenseSystem for Fold {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = u[0] * u[0] + lambda;
    }
    fn jacobian(&self, u: &[f64], _: f64) -> DMatrix<f64> {
        DMatrix::from_element(1, 1, 2.0 * u[0])
    }
    fn d_lambda(&self, _: &[f64], _: f64, out: &mut [f64]) {
        out[0] = 1.0;
    }
}

/// `G = u³ − u + p` with `p = e^λ`: a parameter continued in its logarithm, entering
/// G nonlinearly (G_λ = p, not a constant). Folds where 3u² = 1: at
/// u = 1/√3, p = 2/(3√3) ([`LogFold::fold`]), joining the branch u > 1/√3 (stable,
/// G_u > 0) to the middle one (G_u < 0).
pub struct LogFold;

impl LogFold {
    /// λ = ln p of the fold.
    pub fn fold() -> f64 {
        (2.0 / (3.0 * 3f64.sqrt())).ln()
    }
}

impl DenseSystem for LogFold {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = u[0].powi(3) - u[0] + lambda.exp();
    }
    fn jacobian(&self, u: &[f64], _: f64) -> DMatrix<f64> {
        DMatrix::from_element(1, 1, 3.0 * u[0] * u[0] - 1.0)
    }
    fn d_lambda(&self, _: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = lambda.exp();
    }
}

/// `G = λu − u²`.
pub struct Transcritical;

impl DenseSystem for Transcritical {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = lambda * u[0] - u[0] * u[0];
    }
    fn jacobian(&self, u: &[f64], lambda: f64) -> DMatrix<f64> {
        DMatrix::from_element(1, 1, lambda - 2.0 * u[0])
    }
    fn d_lambda(&self, u: &[f64], _: f64, out: &mut [f64]) {
        out[0] = u[0];
    }
}

/// The gradient of `E(a, b) = ½(a − p)² + ½b²(1 − a) + ¼b⁴` with `p = λ + bend·λ²`
/// (table above, where bend = 0); `bend > 0` curves the branches in λ.
pub struct Pitchfork {
    pub bend: f64,
}

impl Pitchfork {
    /// p(λ), the primary branch's a.
    pub fn p(&self, lambda: f64) -> f64 {
        lambda + self.bend * lambda * lambda
    }

    /// The primary branch `(a, b) = (p(λ), 0)`.
    pub fn primary(&self, lambda: f64) -> [f64; 2] {
        [self.p(lambda), 0.0]
    }

    /// The secondary branch `(a, b) = (2p − 1, √(2(p − 1)))` for p ≥ 1, b ≥ 0.
    pub fn secondary(&self, lambda: f64) -> [f64; 2] {
        let p = self.p(lambda);
        [2.0 * p - 1.0, (2.0 * (p - 1.0)).sqrt()]
    }

    /// The branch point, where p(λ) = 1.
    pub fn branch_point(&self) -> f64 {
        if self.bend == 0.0 {
            1.0
        } else {
            ((1.0 + 4.0 * self.bend).sqrt() - 1.0) / (2.0 * self.bend)
        }
    }
}

impl DenseSystem for Pitchfork {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        let (a, b) = (u[0], u[1]);
        out[0] = a - self.p(lambda) - 0.5 * b * b;
        out[1] = b * (1.0 - a) + b * b * b;
    }
    fn jacobian(&self, u: &[f64], _: f64) -> DMatrix<f64> {
        let (a, b) = (u[0], u[1]);
        DMatrix::from_row_slice(2, 2, &[1.0, -b, -b, 1.0 - a + 3.0 * b * b])
    }
    fn d_lambda(&self, _: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = -(1.0 + 2.0 * self.bend * lambda);
        out[1] = 0.0;
    }
}

/// Two pitchforks from u = 0 at λ = μ₁ (along x) and λ = μ₂ (along y): an O(2)
/// pitchfork whose double zero eigenvalue is split, as a mesh splits the vesicle's.
pub struct SplitPair {
    pub mu: [f64; 2],
}

impl DenseSystem for SplitPair {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        let r2 = u[0] * u[0] + u[1] * u[1];
        for i in 0..2 {
            out[i] = (lambda - self.mu[i]) * u[i] - u[i] * r2;
        }
    }
    fn jacobian(&self, u: &[f64], lambda: f64) -> DMatrix<f64> {
        let (x, y) = (u[0], u[1]);
        let r2 = x * x + y * y;
        DMatrix::from_row_slice(
            2,
            2,
            &[
                lambda - self.mu[0] - r2 - 2.0 * x * x,
                -2.0 * x * y,
                -2.0 * x * y,
                lambda - self.mu[1] - r2 - 2.0 * y * y,
            ],
        )
    }
    fn d_lambda(&self, u: &[f64], _: f64, out: &mut [f64]) {
        out.copy_from_slice(u);
    }
}

/// λ* of the continuous Bratu problem on (0, 1): `8(x² − 1)` with `x tanh x = 1`
/// (module doc), x by Newton's method to round-off.
pub fn bratu_fold() -> f64 {
    let mut x: f64 = 1.2;
    for _ in 0..50 {
        let f = x * x.tanh() - 1.0;
        let df = x.tanh() + x / x.cosh().powi(2);
        let dx = f / df;
        x -= dx;
        if dx.abs() < 1e-16 {
            break;
        }
    }
    8.0 * (x * x - 1.0)
}

/// `−u'' = λeᵘ` on N interior points of (0, 1), `h = 1/(N + 1)`, written as
/// `G_i = 2uᵢ − uᵢ₋₁ − uᵢ₊₁ − h²λe^{uᵢ}` (h² times the difference equation, so
/// that the Euclidean residual is O(1)-scaled). The Jacobian is tridiagonal and
/// symmetric, factored by sparse LDLᵀ; its inertia is the factor's.
pub struct Bratu {
    n: usize,
    h2: f64,
    factor: SymmetricFactor,
    /// Upper-triangle values (column j: (j − 1, j), then (j, j)).
    values: Vec<f64>,
    diagonal: Vec<f64>,
}

impl Bratu {
    pub fn new(n: usize) -> Result<Self> {
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::with_capacity(2 * n);
        for j in 0..n {
            if j > 0 {
                row_idx.push(j - 1);
            }
            row_idx.push(j);
            col_ptr.push(row_idx.len());
        }
        let factor = SymmetricFactor::with_pattern(n, col_ptr, row_idx)?;
        let h = 1.0 / (n + 1) as f64;
        Ok(Bratu {
            n,
            h2: h * h,
            factor,
            values: vec![0.0; 2 * n - 1],
            diagonal: vec![0.0; n],
        })
    }

    pub fn spacing(&self) -> f64 {
        self.h2.sqrt()
    }
}

impl ContinuationProblem for Bratu {
    fn dim(&self) -> usize {
        self.n
    }

    fn residual(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        for i in 0..self.n {
            let left = if i > 0 { u[i - 1] } else { 0.0 };
            let right = if i + 1 < self.n { u[i + 1] } else { 0.0 };
            out[i] = 2.0 * u[i] - left - right - self.h2 * lambda * u[i].exp();
        }
        Ok(())
    }

    fn prepare(&mut self, u: &[f64], lambda: f64) -> Result<InertiaInfo> {
        for (j, (d, x)) in self.diagonal.iter_mut().zip(u).enumerate() {
            *d = 2.0 - self.h2 * lambda * x.exp();
            // Column j > 0 holds (j − 1, j) at 2j − 1 and (j, j) at 2j; column 0 only (0, 0).
            if j > 0 {
                self.values[2 * j - 1] = -1.0;
            }
            self.values[2 * j] = *d;
        }
        let inertia = self.factor.factor(&self.values)?;
        Ok(InertiaInfo {
            n_neg: Some(inertia.negative),
            det_sign: Some(if inertia.negative % 2 == 0 { 1 } else { -1 }),
            stability: None,
        })
    }

    fn solve(&mut self, rhs: &mut [f64], k: usize) -> Result<()> {
        self.factor.solve_in_place(rhs, k);
        Ok(())
    }

    fn apply_jacobian(&mut self, v: &[f64], out: &mut [f64]) -> Result<()> {
        for i in 0..self.n {
            let left = if i > 0 { v[i - 1] } else { 0.0 };
            let right = if i + 1 < self.n { v[i + 1] } else { 0.0 };
            out[i] = self.diagonal[i] * v[i] - left - right;
        }
        Ok(())
    }

    fn d_residual_d_parameter(&mut self, u: &[f64], _: f64, out: &mut [f64]) -> Result<()> {
        for (o, x) in out.iter_mut().zip(u) {
            *o = -self.h2 * x.exp();
        }
        Ok(())
    }

    /// `‖u‖²_W = h Σ uᵢ²`, the L² norm of the grid function.
    fn scaling(&self) -> Scaling {
        Scaling {
            u: vec![self.h2.sqrt(); self.n],
            lambda: 1.0,
        }
    }
}
