//! High-accuracy axisymmetric equilibria of pure-fluid vesicles (zero spontaneous
//! curvature): the up-down symmetric prolate and oblate branches of the Helfrich
//! phase diagram (Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991)).
//!
//! # What is computed
//! For a closed genus-0 surface of revolution with area `A`, volume `V`, reduced
//! volume `v̄ = V / (4πR³/3)`, `R = sqrt(A/4π)`, and bending rigidity `B = 1`:
//!
//! ```text
//! E  = (B/2) ∮ (2H)² dA,     Ē = E / (8πB)            (sphere: Ē = 1)
//! F  = E + γ (A − A0) − P (V − V0),   ∇E + γ ∇A − P ∇V = 0 at equilibrium
//! γ̄  = γ R² / B,   P̄ = P R³ / B
//! ```
//!
//! Conventions: outward normal, `H = −1/R` on a sphere (docs/conventions.md); the energy
//! uses `(2H)²`, so the sign of `H` never enters. `P` is the inner minus the outer
//! pressure (`F` rewards volume when `P > 0`), so a sphere has `P = 2γ/R`.
//!
//! Two exact relations follow and are tested (tests/axisymmetric.rs):
//! - scale invariance: `E(sX) = E(X)` gives `0 = γ·2A − P·3V`, i.e. `2γ̄ = P̄ v̄`;
//! - sensitivity: at fixed `A`, `dE/dV = P`, and `dĒ/dv̄ = P·(4πR³/3)/(8πB) = P̄/6`.
//!
//! # Representation
//! The meridian is parametrised by its tangent angle `ψ(s)` against arclength `s`
//! (`r' = cos ψ`, `z' = sin ψ`), from the bottom pole (`ψ = 0`) to the equator
//! (`ψ = π/2`) — up-down symmetry lets us store half of it. With `ℓ` the
//! half-meridian length and `t = s/ℓ ∈ [0, 1]`,
//!
//! ```text
//! ψ(t) = (π/2) t + Σ_{k=1..M} a_k sin(kπt),     ρ(t) = ∫₀ᵗ cos ψ,   r = ℓ ρ
//! ```
//!
//! Every `ψ` of this form is regular at the pole (`ψ(0) = 0`, `r ~ s`) and meets its
//! mirror image smoothly at the equator (`ψ(1) = π/2`), so the closure `r = 0` at the
//! far pole holds by symmetry and needs no constraint. Why a sine series: on a smooth
//! (analytic) surface `ψ(s)` continues oddly through the pole and `ψ − π/2` oddly
//! through the equator, so `ψ − πt/2` is an analytic 2-periodic odd function and its
//! sine coefficients decay exponentially. The truncated problem is a Ritz method:
//! `Ē(M)` approaches the true minimum from above, with an error quadratic in the
//! (exponentially small) shape error.
//!
//! In these variables (principal curvatures `ψ_s = ψ_t/ℓ`, `sin ψ / r`)
//!
//! ```text
//! E = 2πB ∫₀¹ (ψ_t + sinψ/ρ)² ρ dt = 2πB I_E,   A = 4πℓ² ∫₀¹ ρ dt = 4πℓ² I_A,
//! V = 2πℓ³ ∫₀¹ ρ² sinψ dt = 2πℓ³ I_V,           v̄ = (3/2) I_V / I_A^{3/2},
//! ```
//!
//! so `E` and `v̄` do not depend on `ℓ`: fixing `A = 4π` (`R = 1`) fixes `ℓ = I_A^{-1/2}`
//! and the problem reduces to *minimise `Ē(a)` subject to `v̄(a) = v̄₀`* with one
//! multiplier `λ = dĒ/dv̄`. Comparing `∇Ē = λ∇v̄`, `∇v̄ = v̄ (∇V/V − (3/2)∇A/A)` with
//! `∇E + γ∇A − P∇V = 0` gives `P̄ = 6λ`, `γ̄ = 3λv̄`. [`AxisymmetricShape::full_kkt`]
//! recovers `(γ̄, P̄)` independently, by least squares on the unreduced gradients
//! with respect to `(a, ℓ)`, as a check of this bookkeeping.
//!
//! # Discretisation
//! Integrals use `N + 1 ≈ 4M` Chebyshev–Lobatto nodes on `t ∈ [0, 1]`: `ρ` at the nodes
//! comes from the spectral integration matrix (exact integral of the Chebyshev
//! interpolant of `cos ψ`) and every `∫₀¹` from Clenshaw–Curtis weights (its last row).
//! All integrands are analytic on `[0, 1]`, so both converge exponentially. The pole
//! node has `ρ = 0`; there the integrand `(ψ_t + sinψ/ρ)² ρ` is identically zero (its
//! limit, since `sinψ/ρ → ψ_t`), and `sinψ/ρ` elsewhere is a ratio of two quantities
//! both computed to full relative accuracy (nodes as `sin²`, integration weights as
//! `sin²(kjπ/2N)`), so the pole needs no further care.
//!
//! # Solver
//! Newton on the KKT system `∇Ē − λ∇v̄ = 0, v̄ = v̄₀`, with the exact gradient (reverse
//! mode by hand through the quadrature) and the Hessian by central differences of
//! that gradient. The Hessian only sets the convergence rate; the converged point
//! is where the exact gradient vanishes, so the answer is as accurate as the
//! gradient (round-off, ~1e-14). Backtracking keeps iterates valid (`r > 0` off the
//! pole). Branches are followed by natural-parameter continuation in `v̄` from a
//! one-mode near-spherical guess at `v̄ = 0.99` (`a_1 > 0`: pointed poles, prolate;
//! `a_1 < 0`: flattened poles, oblate), at a moderate resolution, then polished at
//! the requested one. Every solution is checked to be a simple surface on the
//! requested side (prolate: height > diameter; oblate: height < diameter; the
//! half-meridian stays strictly below the equatorial plane, so the halves do not
//! touch).
//!
//! # Independent checks offered
//! [`AxisymmetricShape::shape_equation_residual`] evaluates the pointwise
//! Ou-Yang–Helfrich shape equation `P = 2γM − 4BM(M² − K) − 2BΔ_s M` (`M = −H`, the
//! mean curvature that is positive on a sphere) with the computed multipliers: the
//! Ritz solution never sees this fourth-order equation, so its vanishing validates
//! the variational formulation, the energy and the multipliers at once.

use crate::numerics::roots::{illinois, Bracketed, Outcome};
use faer::linalg::solvers::Solve;
use faer::Mat;
use std::f64::consts::{FRAC_PI_2, PI};

/// Which up-down symmetric branch of the Seifert diagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Branch {
    /// Elongated along the axis (cigar, then dumbbell-like as `v̄` drops).
    Prolate,
    /// Flattened along the axis (lentil, then discocyte with dimpled poles).
    Oblate,
}

/// One equilibrium, in units `R = 1`, `B = 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisymmetricShape {
    pub branch: Branch,
    /// Reduced volume `v̄ = V / (4πR³/3)`.
    pub vbar: f64,
    /// `Ē = E / 8πB`.
    pub energy: f64,
    /// `γ̄ = γR²/B`.
    pub tension: f64,
    /// `P̄ = PR³/B` (inner minus outer pressure).
    pub pressure: f64,
    /// `(r, z)` samples of the full meridian, pole to pole, uniformly spaced in
    /// arclength ([`MERIDIAN_SAMPLES`] points), equator at `z = 0`, `R = 1`.
    pub meridian: Vec<[f64; 2]>,
    /// Number `M` of sine modes of `ψ`.
    pub resolution: usize,
    /// The sine coefficients `a_k`, `k = 1..=M`, of `ψ(t) − πt/2`.
    pub psi_modes: Vec<f64>,
    /// Length `ℓ` of the half meridian (pole to equator), `R = 1`.
    pub half_length: f64,
}

/// Why a branch point could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AxisymmetricError {
    #[error("reduced volume v̄ = {0} must lie in the open interval (0, 1)")]
    InvalidReducedVolume(f64),
    #[error(
        "resolution {0} is outside the supported {MIN_RESOLUTION}..={MAX_RESOLUTION} sine modes"
    )]
    InvalidResolution(usize),
    #[error(
        "{branch:?} branch at v̄ = {vbar}: Newton stalled at KKT residual {residual:.3e} \
         after {iterations} iterations"
    )]
    NoConvergence {
        branch: Branch,
        vbar: f64,
        iterations: usize,
        residual: f64,
    },
    #[error(
        "{branch:?} branch could not be followed past v̄ = {reached} towards {target}: {reason}"
    )]
    BranchLost {
        branch: Branch,
        reached: f64,
        target: f64,
        reason: String,
    },
    #[error("the prolate and oblate energies do not cross in v̄ ∈ [{lo}, {hi}]")]
    NoCrossing { lo: f64, hi: f64 },
}

pub const MIN_RESOLUTION: usize = 4;
pub const MAX_RESOLUTION: usize = 200;
/// Points of [`AxisymmetricShape::meridian`].
pub const MERIDIAN_SAMPLES: usize = 401;
/// Resolution of [`REFERENCE_TABLE`]; converged to ~1e-13 in `Ē` (see the tests).
pub const REFERENCE_RESOLUTION: usize = 64;

/// Committed reference values at [`REFERENCE_RESOLUTION`] sine modes:
/// `(v̄, [Ē, γ̄, P̄] prolate, [Ē, γ̄, P̄] oblate)`, converged to ~1e-14 in `Ē` (already
/// at 16 modes). Regenerate with
/// `cargo test --release --test axisymmetric reference_table -- --nocapture`.
///
/// | v̄ | Ē prolate | γ̄ prolate | P̄ prolate | Ē oblate | γ̄ oblate | P̄ oblate |
/// |---|---|---|---|---|---|---|
/// | 0.95 | 1.0955648795 | −5.3640000165 | −11.2926316137 | 1.1061146407 | −6.2373455024 | −13.1312536893 |
/// | 0.90 | 1.1896440328 | −5.1053676387 | −11.3452614194 | 1.2178602609 | −6.1480793146 | −13.6623984769 |
/// | 0.85 | 1.2856759621 | −5.0038849774 | −11.7738470057 | 1.3335426711 | −5.9881282660 | −14.0897135672 |
/// | 0.80 | 1.3874404324 | −5.1111634232 | −12.7779085580 | 1.4525386286 | −5.7848740173 | −14.4621850433 |
/// | 0.75 | 1.5018343940 | −5.6099415360 | −14.9598440960 | 1.5744801169 | −5.5495297505 | −14.7987460015 |
/// | 0.70 | 1.6432704253 | −6.7876961256 | −19.3934175018 | 1.6991110500 | −5.2880690783 | −15.1087687953 |
/// | 0.65 | 1.8279298731 | −8.0954395305 | −24.9090447092 | 1.8262334456 | −5.0041219512 | −15.3972983115 |
/// | 0.60 | 2.0602931867 | −9.3598017083 | −31.1993390276 | 1.9556802670 | −4.7000696329 | −15.6668987764 |
///
/// The energies cross at `v̄ = 0.6510764838` (`Ē = 1.8234714938`), see
/// [`prolate_oblate_crossing`]; Seifert, Berndl & Lipowsky (1991) quote 0.652.
#[rustfmt::skip]
pub const REFERENCE_TABLE: [(f64, [f64; 3], [f64; 3]); 8] = [
    (0.95, [1.0955648794555728, -5.364000016514163, -11.292631613714029], [1.1061146406760969, -6.237345502439448, -13.131253689346206]),
    (0.90, [1.189644032848878, -5.105367638722094, -11.345261419382432], [1.217860260883483, -6.148079314625522, -13.662398476945604]),
    (0.85, [1.2856759620828027, -5.00388497741191, -11.773847005675082], [1.333542671112498, -5.988128266040773, -14.08971356715476]),
    (0.80, [1.3874404324438285, -5.111163423213096, -12.777908558032738], [1.4525386285645903, -5.784874017328995, -14.462185043322489]),
    (0.75, [1.5018343940283707, -5.6099415359821565, -14.959844095952418], [1.5744801169373186, -5.5495297505440515, -14.798746001450803]),
    (0.70, [1.6432704253494963, -6.7876961256324275, -19.393417501806937], [1.6991110499676767, -5.288069078349774, -15.10876879528507]),
    (0.65, [1.8279298730902753, -8.095439530505702, -24.909044709248313], [1.826233445611385, -5.004121951236548, -15.397298311497071]),
    (0.60, [2.060293186705205, -9.359801708278361, -31.19933902759454], [1.9556802670486588, -4.7000696329290745, -15.66689877643025]),
];

/// Reduced volume at which branches start from the one-mode guess: close enough to
/// the sphere for the guess to lie in Newton's basin, far enough for the volume
/// constraint to be well conditioned (`∇v̄ → 0` at the sphere).
const START_VBAR: f64 = 0.99;
/// Resolution of the continuation path; the requested one only polishes.
const PATH_RESOLUTION: usize = 32;
/// Largest continuation step in `v̄`.
const MAX_STEP: f64 = 0.025;
/// Smallest continuation step before a branch is declared lost.
const MIN_STEP: f64 = 1e-5;
const MAX_NEWTON: usize = 40;
/// KKT residual (max norm) regarded as converged, and the level below which a
/// stalled line search is accepted as having hit round-off.
const NEWTON_TOL: f64 = 1e-13;
const ROUNDOFF_TOL: f64 = 1e-11;
/// Central-difference step for the Hessian: truncation ~h², round-off ~ε/h, both
/// ≲ 1e-10 relative, far below what Newton's convergence rate needs.
const HESSIAN_STEP: f64 = 1e-5;

/// Chebyshev nodes for `M` modes: `cos ψ` and the energy integrand carry a few times
/// the bandwidth of `ψ`; `4M + 16` keeps the quadrature error below the truncation
/// error at every `M` (checked in the tests by varying it).
fn nodes_for(modes: usize) -> usize {
    4 * modes + 16
}

/// Nodes, weights, integration matrix and sine tables for `M` modes.
struct Discretization {
    modes: usize,
    /// `N`: nodes are `0..=N`.
    n: usize,
    /// `t_j = sin²(jπ/2N)`: `t_0 = 0` (pole), `t_N = 1` (equator).
    t: Vec<f64>,
    /// Clenshaw–Curtis weights on `[0, 1]`.
    w: Vec<f64>,
    /// `(N+1)²`, row-major: `(Q f)_j = ∫₀^{t_j} f` for the interpolant of `f`.
    q: Vec<f64>,
    /// `(N+1) × M`, row-major: `sin(kπt_j)` and `kπ cos(kπt_j)`.
    sin_tab: Vec<f64>,
    dsin_tab: Vec<f64>,
}

/// Nodal fields of one shape.
struct Fields {
    psi: Vec<f64>,
    psi_t: Vec<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    rho: Vec<f64>,
}

impl Fields {
    /// The curve stays off the axis except at the pole (`ρ > 0`, NaN-safe): otherwise
    /// the surface of revolution is not defined.
    fn is_valid(&self) -> bool {
        self.rho[1..].iter().all(|&r| r > 0.0) && self.psi.iter().all(|p| p.is_finite())
    }
}

/// `I_E, I_A, I_V` and their gradients with respect to the modes.
struct Evaluation {
    ie: f64,
    ia: f64,
    iv: f64,
    ge: Vec<f64>,
    ga: Vec<f64>,
    gv: Vec<f64>,
}

impl Evaluation {
    fn energy(&self) -> f64 {
        self.ie / 4.0
    }
    fn vbar(&self) -> f64 {
        1.5 * self.iv / self.ia.powf(1.5)
    }
    fn grad_energy(&self) -> Vec<f64> {
        self.ge.iter().map(|g| g / 4.0).collect()
    }
    fn grad_vbar(&self) -> Vec<f64> {
        let v = self.vbar();
        self.gv
            .iter()
            .zip(&self.ga)
            .map(|(gv, ga)| v * (gv / self.iv - 1.5 * ga / self.ia))
            .collect()
    }
    /// `∇Ē − λ∇v̄` followed by `v̄ − v̄₀`.
    fn kkt_residual(&self, lambda: f64, vbar: f64) -> Vec<f64> {
        let mut r: Vec<f64> = self
            .grad_energy()
            .iter()
            .zip(self.grad_vbar())
            .map(|(ge, gv)| ge - lambda * gv)
            .collect();
        r.push(self.vbar() - vbar);
        r
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Discretization {
    fn new(modes: usize) -> Self {
        Self::with_nodes(modes, nodes_for(modes))
    }

    fn with_nodes(modes: usize, n: usize) -> Self {
        let np = n + 1;
        let nf = n as f64;
        // sin² forms avoid the cancellation of (1 − cos)/2 near the pole, where the
        // ratio sin ψ / ρ needs both factors to full relative accuracy.
        let t: Vec<f64> = (0..np)
            .map(|j| (j as f64 * PI / (2.0 * nf)).sin().powi(2))
            .collect();
        // Values → Chebyshev coefficients (x = 1 − 2t, x_j = cos(jπ/N)), with the
        // halved end terms of the discrete cosine transform.
        let half = |i: usize| if i == 0 || i == n { 0.5 } else { 1.0 };
        let coef =
            |k: usize, i: usize| 2.0 / nf * half(i) * half(k) * ((i * k) as f64 * PI / nf).cos();
        // Coefficients of an antiderivative in x: ∫T_0 = T_1, ∫T_1 = T_2/4,
        // ∫T_k = T_{k+1}/(2(k+1)) − T_{k−1}/(2(k−1)). Row m, column i: node value i.
        let mut anti = vec![0.0; (n + 2) * np];
        for k in 0..np {
            for i in 0..np {
                let c = coef(k, i);
                match k {
                    0 => anti[np + i] += c,
                    1 => anti[2 * np + i] += c / 4.0,
                    _ => {
                        anti[(k + 1) * np + i] += c / (2.0 * (k + 1) as f64);
                        anti[(k - 1) * np + i] -= c / (2.0 * (k - 1) as f64);
                    }
                }
            }
        }
        // ∫₀^{t_j} f dt = (G(1) − G(x_j))/2 = Σ_m b_m (1 − T_m(x_j))/2
        //              = Σ_m b_m sin²(mjπ/2N).
        let mut q = vec![0.0; np * np];
        for j in 1..np {
            let row = &mut q[j * np..(j + 1) * np];
            for m in 1..n + 2 {
                let e = ((m * j) as f64 * PI / (2.0 * nf)).sin().powi(2);
                if e != 0.0 {
                    for (qi, ai) in row.iter_mut().zip(&anti[m * np..(m + 1) * np]) {
                        *qi += e * ai;
                    }
                }
            }
        }
        let w = q[n * np..].to_vec();
        let mut sin_tab = vec![0.0; np * modes];
        let mut dsin_tab = vec![0.0; np * modes];
        for j in 0..np {
            for k in 0..modes {
                let kpi = (k + 1) as f64 * PI;
                sin_tab[j * modes + k] = (kpi * t[j]).sin();
                dsin_tab[j * modes + k] = kpi * (kpi * t[j]).cos();
            }
        }
        Discretization {
            modes,
            n,
            t,
            w,
            q,
            sin_tab,
            dsin_tab,
        }
    }

    fn np(&self) -> usize {
        self.n + 1
    }

    fn integrate_cumulative(&self, f: &[f64]) -> Vec<f64> {
        self.q.chunks(self.np()).map(|row| dot(row, f)).collect()
    }

    fn fields(&self, a: &[f64]) -> Fields {
        let m = self.modes;
        let (psi, psi_t): (Vec<f64>, Vec<f64>) = (0..self.np())
            .map(|j| {
                let s = &self.sin_tab[j * m..(j + 1) * m];
                let d = &self.dsin_tab[j * m..(j + 1) * m];
                (FRAC_PI_2 * self.t[j] + dot(s, a), FRAC_PI_2 + dot(d, a))
            })
            .unzip();
        let cos: Vec<f64> = psi.iter().map(|p| p.cos()).collect();
        let sin: Vec<f64> = psi.iter().map(|p| p.sin()).collect();
        let rho = self.integrate_cumulative(&cos);
        Fields {
            psi,
            psi_t,
            cos,
            sin,
            rho,
        }
    }

    /// Gradient with respect to the modes of a functional whose partial derivatives
    /// with respect to the nodal `ψ_t`, `sin ψ` and `ρ` are given (reverse mode through
    /// `ρ = Q cos ψ` and the sine tables).
    fn pullback(
        &self,
        f: &Fields,
        bar_psi_t: &[f64],
        bar_sin: &[f64],
        bar_rho: &[f64],
    ) -> Vec<f64> {
        let np = self.np();
        let m = self.modes;
        let mut bar_cos = vec![0.0; np];
        for (row, br) in self.q.chunks(np).zip(bar_rho) {
            if *br != 0.0 {
                for (bc, qji) in bar_cos.iter_mut().zip(row) {
                    *bc += br * qji;
                }
            }
        }
        let mut grad = vec![0.0; m];
        for j in 0..np {
            let bar_psi = -f.sin[j] * bar_cos[j] + f.cos[j] * bar_sin[j];
            let s = &self.sin_tab[j * m..(j + 1) * m];
            let d = &self.dsin_tab[j * m..(j + 1) * m];
            for k in 0..m {
                grad[k] += s[k] * bar_psi + d[k] * bar_psi_t[j];
            }
        }
        grad
    }

    /// The integrals and their gradients; `None` if the curve crosses the axis
    /// (`ρ ≤ 0` off the pole), where the surface of revolution is not defined.
    fn evaluate(&self, a: &[f64]) -> Option<Evaluation> {
        let f = self.fields(a);
        let np = self.np();
        if !f.is_valid() {
            return None;
        }
        let zeros = vec![0.0; np];
        let (mut ie, mut ia, mut iv) = (0.0, 0.0, 0.0);
        let mut e_psi_t = vec![0.0; np];
        let mut e_sin = vec![0.0; np];
        let mut e_rho = vec![0.0; np];
        let mut v_sin = vec![0.0; np];
        let mut v_rho = vec![0.0; np];
        // j = 0 (pole): ρ = 0 and the energy integrand vanishes identically.
        for j in 1..np {
            let (w, rho, s, pt) = (self.w[j], f.rho[j], f.sin[j], f.psi_t[j]);
            let k2 = s / rho;
            let m = pt + k2;
            ie += w * m * m * rho;
            e_psi_t[j] = 2.0 * w * m * rho;
            e_sin[j] = 2.0 * w * m;
            e_rho[j] = w * m * (pt - k2);
            ia += w * rho;
            iv += w * rho * rho * s;
            v_sin[j] = w * rho * rho;
            v_rho[j] = 2.0 * w * rho * s;
        }
        let ge = self.pullback(&f, &e_psi_t, &e_sin, &e_rho);
        let ga = self.pullback(&f, &zeros, &zeros, &self.w);
        let gv = self.pullback(&f, &zeros, &v_sin, &v_rho);
        Some(Evaluation {
            ie,
            ia,
            iv,
            ge,
            ga,
            gv,
        })
    }

    /// Hessian of `Ē − λv̄` by central differences of its exact gradient.
    fn lagrangian_hessian(&self, a: &[f64], lambda: f64) -> Option<Vec<f64>> {
        let m = self.modes;
        let grad = |x: &[f64]| -> Option<Vec<f64>> {
            let e = self.evaluate(x)?;
            Some(
                e.grad_energy()
                    .iter()
                    .zip(e.grad_vbar())
                    .map(|(g, n)| g - lambda * n)
                    .collect(),
            )
        };
        let mut h = vec![0.0; m * m];
        let mut x = a.to_vec();
        for k in 0..m {
            x[k] = a[k] + HESSIAN_STEP;
            let gp = grad(&x)?;
            x[k] = a[k] - HESSIAN_STEP;
            let gm = grad(&x)?;
            x[k] = a[k];
            for i in 0..m {
                h[i * m + k] = (gp[i] - gm[i]) / (2.0 * HESSIAN_STEP);
            }
        }
        for i in 0..m {
            for k in 0..i {
                let s = 0.5 * (h[i * m + k] + h[k * m + i]);
                h[i * m + k] = s;
                h[k * m + i] = s;
            }
        }
        Some(h)
    }

    /// Newton–KKT for `min Ē s.t. v̄ = target` from `(a, λ)`.
    fn newton(
        &self,
        branch: Branch,
        a0: &[f64],
        lambda0: f64,
        target: f64,
    ) -> Result<State, AxisymmetricError> {
        let m = self.modes;
        let mut a = a0.to_vec();
        let mut lambda = lambda0;
        let fail = |iterations, residual| AxisymmetricError::NoConvergence {
            branch,
            vbar: target,
            iterations,
            residual,
        };
        let mut ev = self.evaluate(&a).ok_or_else(|| fail(0, f64::INFINITY))?;
        let mut res = ev.kkt_residual(lambda, target);
        let mut norm = max_abs(&res);
        for it in 0..MAX_NEWTON {
            if norm <= NEWTON_TOL {
                return Ok(State {
                    a,
                    lambda,
                    vbar: target,
                    energy: ev.energy(),
                });
            }
            let h = self
                .lagrangian_hessian(&a, lambda)
                .ok_or_else(|| fail(it, norm))?;
            let nv = ev.grad_vbar();
            // Bordered (saddle-point) system [[H, −∇v̄], [∇v̄ᵀ, 0]] (δa, δλ) = −res.
            let kkt = Mat::from_fn(m + 1, m + 1, |i, j| match (i < m, j < m) {
                (true, true) => h[i * m + j],
                (true, false) => -nv[i],
                (false, true) => nv[j],
                (false, false) => 0.0,
            });
            let rhs = Mat::from_fn(m + 1, 1, |i, _| -res[i]);
            let step = kkt.full_piv_lu().solve(&rhs);
            let step: Vec<f64> = (0..=m).map(|i| step[(i, 0)]).collect();
            if step.iter().any(|s| !s.is_finite()) {
                return Err(fail(it, norm));
            }
            let mut alpha = 1.0;
            let mut accepted = None;
            while alpha >= 1.0 / 64.0 {
                let trial: Vec<f64> = a.iter().zip(&step).map(|(x, d)| x + alpha * d).collect();
                let trial_lambda = lambda + alpha * step[m];
                if let Some(e) = self.evaluate(&trial) {
                    let r = e.kkt_residual(trial_lambda, target);
                    let n = max_abs(&r);
                    if n < norm {
                        accepted = Some((trial, trial_lambda, e, r, n));
                        break;
                    }
                }
                alpha *= 0.5;
            }
            match accepted {
                Some((trial, trial_lambda, e, r, n)) => {
                    a = trial;
                    lambda = trial_lambda;
                    ev = e;
                    res = r;
                    norm = n;
                }
                // No decrease at round-off level: converged as far as arithmetic allows.
                None if norm <= ROUNDOFF_TOL => {
                    return Ok(State {
                        a,
                        lambda,
                        vbar: target,
                        energy: ev.energy(),
                    });
                }
                None => return Err(fail(it, norm)),
            }
        }
        if norm <= ROUNDOFF_TOL {
            Ok(State {
                a,
                lambda,
                vbar: target,
                energy: ev.energy(),
            })
        } else {
            Err(fail(MAX_NEWTON, norm))
        }
    }

    /// `ℓ`, `r_j`, `z_j` (equator at `z = 0`) at the nodes, `R = 1`.
    fn geometry(&self, a: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
        let f = self.fields(a);
        let ia = dot(&self.w, &f.rho);
        let ell = 1.0 / ia.sqrt();
        let zeta = self.integrate_cumulative(&f.sin);
        let z_eq = zeta[self.n];
        let r = f.rho.iter().map(|x| ell * x).collect();
        let z = zeta.iter().map(|x| ell * (x - z_eq)).collect();
        (ell, r, z)
    }

    /// Why `a` is not an acceptable member of `branch`, if it is not.
    fn branch_violation(&self, branch: Branch, a: &[f64]) -> Option<String> {
        let (_, r, z) = self.geometry(a);
        if let Some(j) = (0..self.n).find(|&j| z[j] >= 0.0) {
            return Some(format!(
                "the half meridian reaches the equatorial plane at t = {:.4} (the poles touch)",
                self.t[j]
            ));
        }
        let height = 2.0 * z.iter().fold(0.0f64, |m, x| m.max(-x));
        let diameter = 2.0 * r.iter().fold(0.0f64, |m, x| m.max(*x));
        match branch {
            Branch::Prolate if height <= diameter => Some(format!(
                "the shape is no longer prolate (height {height:.6} ≤ diameter {diameter:.6})"
            )),
            Branch::Oblate if height >= diameter => Some(format!(
                "the shape is no longer oblate (height {height:.6} ≥ diameter {diameter:.6})"
            )),
            _ => None,
        }
    }

    /// Barycentric Chebyshev interpolation of nodal values at `t` (stable and
    /// spectrally accurate on Chebyshev–Lobatto points).
    fn interpolate(&self, values: &[f64], t: f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for (j, (&tj, &vj)) in self.t.iter().zip(values).enumerate() {
            let d = t - tj;
            if d == 0.0 {
                return vj;
            }
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            let wj = if j == 0 || j == self.n {
                0.5 * sign
            } else {
                sign
            };
            num += wj / d * vj;
            den += wj / d;
        }
        num / den
    }

    /// The full meridian, pole to pole, uniformly in arclength.
    fn meridian(&self, a: &[f64], samples: usize) -> Vec<[f64; 2]> {
        let (_, r, z) = self.geometry(a);
        (0..samples)
            .map(|i| {
                // u ∈ [0, 2]: bottom half for u ≤ 1, mirrored top half beyond.
                let u = 2.0 * i as f64 / (samples - 1) as f64;
                let (t, flip) = if u <= 1.0 { (u, 1.0) } else { (2.0 - u, -1.0) };
                [self.interpolate(&r, t), flip * self.interpolate(&z, t)]
            })
            .collect()
    }

    /// Converts a converged state into the public result.
    fn shape(&self, branch: Branch, s: &State) -> AxisymmetricShape {
        let (ell, _, _) = self.geometry(&s.a);
        AxisymmetricShape {
            branch,
            vbar: s.vbar,
            energy: s.energy,
            tension: 3.0 * s.lambda * s.vbar,
            pressure: 6.0 * s.lambda,
            meridian: self.meridian(&s.a, MERIDIAN_SAMPLES),
            resolution: self.modes,
            psi_modes: s.a.clone(),
            half_length: ell,
        }
    }
}

/// A converged point of a branch (modes, multiplier `λ = dĒ/dv̄`).
#[derive(Clone, Debug)]
struct State {
    a: Vec<f64>,
    lambda: f64,
    vbar: f64,
    energy: f64,
}

impl State {
    fn from_shape(s: &AxisymmetricShape) -> State {
        State {
            a: s.psi_modes.clone(),
            lambda: s.pressure / 6.0,
            vbar: s.vbar,
            energy: s.energy,
        }
    }

    /// The same shape with `modes` sine modes (truncated or zero-padded).
    fn resampled(&self, modes: usize) -> State {
        let mut a = self.a.clone();
        a.resize(modes, 0.0);
        State { a, ..self.clone() }
    }
}

/// The one-mode guess `ψ = πt/2 + a_1 sin πt` at `v̄ = START_VBAR`, converged.
fn start(disc: &Discretization, branch: Branch) -> Result<State, AxisymmetricError> {
    let sign = match branch {
        Branch::Prolate => 1.0,
        Branch::Oblate => -1.0,
    };
    let vbar_of = |amp: f64| {
        let mut a = vec![0.0; disc.modes];
        a[0] = sign * amp;
        disc.evaluate(&a).map(|e| e.vbar())
    };
    // v̄ decreases monotonically with |a_1| near the sphere: bisect for START_VBAR.
    let (mut lo, mut hi) = (0.0, 0.5);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        match vbar_of(mid) {
            Some(v) if v > START_VBAR => lo = mid,
            _ => hi = mid,
        }
    }
    let mut a = vec![0.0; disc.modes];
    a[0] = sign * lo;
    let ev = disc.evaluate(&a).ok_or(AxisymmetricError::BranchLost {
        branch,
        reached: 1.0,
        target: START_VBAR,
        reason: "the one-mode initial guess is not a valid surface".into(),
    })?;
    // Least-squares multiplier for the guess: ∇Ē ≈ λ∇v̄.
    let (ge, gv) = (ev.grad_energy(), ev.grad_vbar());
    let lambda = dot(&ge, &gv) / dot(&gv, &gv);
    let s = disc.newton(branch, &a, lambda, START_VBAR)?;
    match disc.branch_violation(branch, &s.a) {
        None => Ok(s),
        Some(reason) => Err(AxisymmetricError::BranchLost {
            branch,
            reached: 1.0,
            target: START_VBAR,
            reason,
        }),
    }
}

/// Natural-parameter continuation from `from` to `target` (either direction), with
/// a secant predictor through `prev` when available and step halving on failure.
fn track(
    disc: &Discretization,
    branch: Branch,
    from: &State,
    prev: Option<&State>,
    target: f64,
) -> Result<(State, Option<State>), AxisymmetricError> {
    let mut cur = from.clone();
    let mut prev = prev.cloned();
    let mut h = MAX_STEP;
    while cur.vbar != target {
        let dir = (target - cur.vbar).signum();
        let next = if (target - cur.vbar).abs() <= h {
            target
        } else {
            cur.vbar + dir * h
        };
        let guess = match &prev {
            Some(p) if p.vbar != cur.vbar => {
                let f = (next - cur.vbar) / (cur.vbar - p.vbar);
                let a = cur
                    .a
                    .iter()
                    .zip(&p.a)
                    .map(|(c, q)| c + f * (c - q))
                    .collect();
                State {
                    a,
                    lambda: cur.lambda + f * (cur.lambda - p.lambda),
                    ..cur.clone()
                }
            }
            _ => cur.clone(),
        };
        let outcome = disc
            .newton(branch, &guess.a, guess.lambda, next)
            .map_err(|e| e.to_string())
            .and_then(|s| match disc.branch_violation(branch, &s.a) {
                None => Ok(s),
                Some(r) => Err(r),
            });
        match outcome {
            Ok(s) => {
                prev = Some(std::mem::replace(&mut cur, s));
                h = (1.5 * h).min(MAX_STEP);
            }
            Err(reason) => {
                h *= 0.5;
                if h < MIN_STEP {
                    return Err(AxisymmetricError::BranchLost {
                        branch,
                        reached: cur.vbar,
                        target,
                        reason,
                    });
                }
            }
        }
    }
    Ok((cur, prev))
}

fn check_inputs(vbars: &[f64], resolution: usize) -> Result<(), AxisymmetricError> {
    if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&resolution) {
        return Err(AxisymmetricError::InvalidResolution(resolution));
    }
    match vbars.iter().find(|v| !(**v > 0.0 && **v < 1.0)) {
        Some(&v) => Err(AxisymmetricError::InvalidReducedVolume(v)),
        None => Ok(()),
    }
}

/// Polishes a path state at the requested resolution and checks it.
fn polish(
    fine: &Discretization,
    branch: Branch,
    s: &State,
) -> Result<AxisymmetricShape, AxisymmetricError> {
    let guess = s.resampled(fine.modes);
    let t = fine.newton(branch, &guess.a, guess.lambda, s.vbar)?;
    if let Some(reason) = fine.branch_violation(branch, &t.a) {
        return Err(AxisymmetricError::BranchLost {
            branch,
            reached: s.vbar,
            target: s.vbar,
            reason,
        });
    }
    Ok(fine.shape(branch, &t))
}

/// The equilibrium of `branch` at reduced volume `vbar` with `resolution` sine modes
/// (16 give `Ē` to round-off, ~1e-14, for `0.6 ≤ v̄ < 1`; see the tests). It follows
/// the branch from near the sphere, so each call is a continuation run: use
/// [`branch()`] for many points.
pub fn solve(
    branch: Branch,
    vbar: f64,
    resolution: usize,
) -> Result<AxisymmetricShape, AxisymmetricError> {
    Ok(self::branch(branch, &[vbar], resolution)?.remove(0))
}

/// The equilibria of `branch` at every `vbars` (any order; returned in that order),
/// by one continuation run from `v̄ = 0.99` through the points in decreasing `v̄`.
/// Points above the start are reached by continuing back up from it.
pub fn branch(
    branch: Branch,
    vbars: &[f64],
    resolution: usize,
) -> Result<Vec<AxisymmetricShape>, AxisymmetricError> {
    check_inputs(vbars, resolution)?;
    let path = Discretization::new(resolution.min(PATH_RESOLUTION));
    let fine = Discretization::new(resolution);
    let first = start(&path, branch)?;
    let mut order: Vec<usize> = (0..vbars.len()).collect();
    order.sort_by(|&i, &j| vbars[j].total_cmp(&vbars[i]));
    let mut out: Vec<Option<AxisymmetricShape>> = vec![None; vbars.len()];
    let (mut cur, mut prev) = (first.clone(), None);
    for i in order {
        let v = vbars[i];
        let s = if v >= START_VBAR {
            track(&path, branch, &first, None, v)?.0
        } else {
            let (c, p) = track(&path, branch, &cur, prev.as_ref(), v)?;
            cur = c.clone();
            prev = p;
            c
        };
        out[i] = Some(polish(&fine, branch, &s)?);
    }
    Ok(out.into_iter().flatten().collect())
}

/// Where the prolate and oblate energies cross.
#[derive(Clone, Debug, PartialEq)]
pub struct Crossing {
    pub vbar: f64,
    /// `Ē` of either branch there (they agree to the root tolerance).
    pub energy: f64,
    /// Number of energy-difference evaluations (two solves each) used.
    pub evaluations: usize,
}

/// The reduced volume in `(lo, hi)` where `Ē_prolate = Ē_oblate`. A bracketing
/// search ([`crate::numerics::roots::illinois`]: bisection's guarantee, superlinear
/// rate) on the energy difference; every evaluation is warm-started from the nearest converged
/// point of each branch. Stops when `|ΔĒ| ≤ 1e-14` (round-off of `Ē`) or the
/// bracket is below 1e-12.
pub fn prolate_oblate_crossing(
    lo: f64,
    hi: f64,
    resolution: usize,
) -> Result<Crossing, AxisymmetricError> {
    check_inputs(&[lo, hi], resolution)?;
    if lo >= hi {
        return Err(AxisymmetricError::NoCrossing { lo, hi });
    }
    let disc = Discretization::new(resolution);
    let branches = [Branch::Prolate, Branch::Oblate];
    // Converged points of each branch, endpoints first (index 0: lo, 1: hi).
    let mut known: Vec<Vec<State>> = Vec::new();
    for b in branches {
        known.push(
            branch(b, &[lo, hi], resolution)?
                .iter()
                .map(State::from_shape)
                .collect(),
        );
    }
    let ends = |k: usize, v: f64, known: &[Vec<State>]| CrossingPoint {
        vbar: v,
        difference: known[0][k].energy - known[1][k].energy,
        energy: known[0][k].energy,
    };
    let (a, b) = (ends(0, lo, &known), ends(1, hi, &known));
    if a.difference.signum() == b.difference.signum() {
        return Err(AxisymmetricError::NoCrossing { lo, hi });
    }
    // (v̄, Ē_prolate − Ē_oblate, Ē_prolate) at v̄, each branch warm-started from its
    // nearest converged point.
    let mut difference = |v: f64| -> Result<CrossingPoint, AxisymmetricError> {
        let mut e = [0.0; 2];
        for (i, b) in branches.into_iter().enumerate() {
            let nearest = known[i]
                .iter()
                .min_by(|x, y| (x.vbar - v).abs().total_cmp(&(y.vbar - v).abs()))
                .cloned()
                .ok_or(AxisymmetricError::NoCrossing { lo, hi })?;
            let (s, _) = track(&disc, b, &nearest, None, v)?;
            e[i] = s.energy;
            known[i].push(s);
        }
        Ok(CrossingPoint {
            vbar: v,
            difference: e[0] - e[1],
            energy: e[0],
        })
    };
    let lo_sign = a.difference.signum();
    let search = illinois(
        a,
        b,
        100,
        |v, _, _| difference(v),
        |c| c.difference.signum() == lo_sign,
        |lo, hi| {
            lo.difference.abs().min(hi.difference.abs()) <= 1e-14 || hi.vbar - lo.vbar <= 1e-12
        },
        |_, _| 0.0,
    );
    if let Outcome::Failed(e) = search.outcome {
        return Err(e);
    }
    let root = search.best();
    Ok(Crossing {
        vbar: root.vbar,
        energy: root.energy,
        evaluations: search.evaluations,
    })
}

/// A point of the crossing search: Ē_prolate − Ē_oblate at v̄.
#[derive(Clone, Copy, Debug)]
struct CrossingPoint {
    vbar: f64,
    difference: f64,
    energy: f64,
}

impl Bracketed for CrossingPoint {
    fn abscissa(&self) -> f64 {
        self.vbar
    }
    fn value(&self) -> f64 {
        self.difference
    }
}

/// Multipliers recovered from the unreduced stationarity condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullKkt {
    /// `γ̄` and `P̄` minimising `|∇E + γ∇A − P∇V|` over the modes and `ℓ`.
    pub tension: f64,
    pub pressure: f64,
    /// `|∇E + γ∇A − P∇V| / |∇E|` at those multipliers (zero at an equilibrium).
    pub relative_residual: f64,
}

impl AxisymmetricShape {
    /// `(γ̄, P̄)` by least squares on `∇E + γ∇A − P∇V = 0` with respect to the modes
    /// *and* `ℓ` (`E = 2πI_E`, `A = 4πℓ²I_A`, `V = 2πℓ³I_V`, `R = 1`), without the
    /// reduction to `v̄` used by the solver: an independent check of `P̄ = 6λ`,
    /// `γ̄ = 3λv̄`. The `ℓ` row alone is the scale identity `2γA = 3PV`.
    pub fn full_kkt(&self) -> Option<FullKkt> {
        let disc = Discretization::new(self.resolution);
        let ev = disc.evaluate(&self.psi_modes)?;
        let ell = 1.0 / ev.ia.sqrt();
        let g_e: Vec<f64> = ev.ge.iter().map(|g| 2.0 * PI * g).chain([0.0]).collect();
        let g_a: Vec<f64> = ev
            .ga
            .iter()
            .map(|g| 4.0 * PI * ell * ell * g)
            .chain([8.0 * PI * ell * ev.ia])
            .collect();
        let minus_g_v: Vec<f64> = ev
            .gv
            .iter()
            .map(|g| -2.0 * PI * ell.powi(3) * g)
            .chain([-6.0 * PI * ell * ell * ev.iv])
            .collect();
        // Two-column least squares by modified Gram–Schmidt with one
        // re-orthogonalisation (the columns are nearly parallel close to the sphere).
        let norm = |v: &[f64]| dot(v, v).sqrt();
        let r11 = norm(&g_a);
        let q1: Vec<f64> = g_a.iter().map(|x| x / r11).collect();
        let mut v = minus_g_v.clone();
        let mut r12 = 0.0;
        for _ in 0..2 {
            let c = dot(&q1, &v);
            r12 += c;
            v.iter_mut().zip(&q1).for_each(|(x, q)| *x -= c * q);
        }
        let r22 = norm(&v);
        let q2: Vec<f64> = v.iter().map(|x| x / r22).collect();
        let b: Vec<f64> = g_e.iter().map(|x| -x).collect();
        let (c1, c2) = (dot(&q1, &b), dot(&q2, &b));
        let pressure = c2 / r22;
        let tension = (c1 - r12 * pressure) / r11;
        let residual: Vec<f64> = (0..b.len())
            .map(|i| b[i] - tension * g_a[i] - pressure * minus_g_v[i])
            .collect();
        Some(FullKkt {
            tension,
            pressure,
            relative_residual: norm(&residual) / norm(&g_e),
        })
    }

    /// Largest pointwise residual of the Ou-Yang–Helfrich shape equation
    /// `P − 2γM + 4BM(M² − K) + 2BΔ_s M = 0` over the nodes with `t ≥ 0.02` (close
    /// to the pole the evaluation below divides 0 by 0), relative to the largest
    /// of its four terms. `M = (κ₁ + κ₂)/2 > 0` on a sphere, `K = κ₁κ₂`, with
    /// `κ₁ = ψ_s`, `κ₂ = sin ψ / r`, and `Δ_s M = M'' + (cos ψ / r) M'` (`' = d/ds`).
    pub fn shape_equation_residual(&self) -> Option<f64> {
        let disc = Discretization::new(self.resolution);
        let f = disc.fields(&self.psi_modes);
        if !f.is_valid() {
            return None;
        }
        let ell = self.half_length;
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for j in (0..disc.np()).filter(|&j| disc.t[j] >= 0.02) {
            let (mut psi_tt, mut psi_ttt) = (0.0, 0.0);
            for (k, ak) in self.psi_modes.iter().enumerate() {
                let kpi = (k + 1) as f64 * PI;
                psi_tt -= ak * kpi * kpi * (kpi * disc.t[j]).sin();
                psi_ttt -= ak * kpi.powi(3) * (kpi * disc.t[j]).cos();
            }
            let (c, s, r) = (f.cos[j], f.sin[j], ell * f.rho[j]);
            let k1 = f.psi_t[j] / ell;
            let d1 = psi_tt / (ell * ell);
            let dd1 = psi_ttt / ell.powi(3);
            let k2 = s / r;
            // κ₂' and κ₂'' from r' = cos ψ, (cos ψ)' = −κ₁ sin ψ, (sin ψ)' = κ₁ cos ψ.
            let d2 = c * (k1 - k2) / r;
            let dd2 = -s * k1 * (k1 - k2) / r + c * (d1 - d2) / r - c * c * (k1 - k2) / (r * r);
            let m = 0.5 * (k1 + k2);
            let dm = 0.5 * (d1 + d2);
            let lap = 0.5 * (dd1 + dd2) + c * dm / r;
            let terms = [
                self.pressure,
                -2.0 * self.tension * m,
                4.0 * m * (m * m - k1 * k2),
                2.0 * lap,
            ];
            worst = worst.max(terms.iter().sum::<f64>().abs());
            scale = terms.iter().fold(scale, |a, t| a.max(t.abs()));
        }
        Some(worst / scale)
    }
}

/// Samples per half meridian of [`EqualAreaMap`]: the trapezoidal integrals of
/// `r(t)` and of the cap area then err by about (1/K)² ≈ 2.5e-11.
const MAP_SAMPLES: usize = 200_000;

/// The equal-area map of the unit sphere onto an axisymmetric shape (its axis z,
/// `R = 1`), for nets fitted to the shape: a direction at polar angle θ and azimuth
/// φ goes to the point of the shape at azimuth φ whose cap from the lower pole has
/// the fraction (1 + cos θ)/2 of the area, as the direction's cap has on the sphere.
/// A net of the sphere whose elements have nearly equal areas keeps them nearly
/// equal on the shape, wherever the shape narrows or stretches.
pub struct EqualAreaMap {
    /// (r, z, cap area fraction) of the lower half meridian at t = k/K, k = 0..=K.
    samples: Vec<[f64; 3]>,
}

impl AxisymmetricShape {
    /// The equal-area map onto this shape ([`EqualAreaMap`]).
    pub fn equal_area_map(&self) -> EqualAreaMap {
        let psi = |t: f64| -> f64 {
            FRAC_PI_2 * t
                + self
                    .psi_modes
                    .iter()
                    .enumerate()
                    .map(|(k, a)| a * ((k + 1) as f64 * PI * t).sin())
                    .sum::<f64>()
        };
        let l = self.half_length;
        let h = 1.0 / MAP_SAMPLES as f64;
        // r and z from the lower pole (z to be shifted so that the equator is at 0),
        // and the cap area 2πℓ ∫ r dt, by the trapezoidal rule.
        let mut samples = Vec::with_capacity(MAP_SAMPLES + 1);
        let (mut r, mut z, mut area) = (0.0, 0.0, 0.0);
        let mut last = psi(0.0);
        samples.push([0.0, 0.0, 0.0]);
        for k in 1..=MAP_SAMPLES {
            let p = psi(k as f64 * h);
            let r_next = r + 0.5 * h * l * (last.cos() + p.cos());
            z += 0.5 * h * l * (last.sin() + p.sin());
            area += 0.5 * h * 2.0 * PI * l * (r + r_next);
            r = r_next;
            last = p;
            samples.push([r, z, area]);
        }
        // Both halves: the fraction of the whole area, the equator at z = 0.
        let (z_equator, total) = (z, 2.0 * area);
        for s in &mut samples {
            s[1] -= z_equator;
            s[2] /= total;
        }
        EqualAreaMap { samples }
    }
}

impl EqualAreaMap {
    /// The point of the shape that the direction `d` (any length but zero) maps to.
    pub fn point(&self, d: &nalgebra::Vector3<f64>) -> nalgebra::Vector3<f64> {
        let u = d.normalize();
        let fraction = 0.5 * (1.0 + u.z);
        // The upper half is the mirror image of the lower one.
        let (lower, sign) = if fraction <= 0.5 {
            (fraction, 1.0)
        } else {
            (1.0 - fraction, -1.0)
        };
        let k = self
            .samples
            .partition_point(|s| s[2] < lower)
            .clamp(1, self.samples.len() - 1);
        let (a, b) = (self.samples[k - 1], self.samples[k]);
        let w = if b[2] > a[2] {
            (lower - a[2]) / (b[2] - a[2])
        } else {
            0.0
        };
        let r = a[0] + w * (b[0] - a[0]);
        let z = a[1] + w * (b[1] - a[1]);
        let rho = u.x.hypot(u.y);
        let (c, s) = if rho > 0.0 {
            (u.x / rho, u.y / rho)
        } else {
            (1.0, 0.0)
        };
        nalgebra::Vector3::new(r * c, r * s, sign * z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integration_matrix_and_weights_are_spectral() {
        let d = Discretization::new(12);
        // f = e^t cos 3t, F = ∫₀ᵗ f = [e^t (cos 3t + 3 sin 3t) − 1] / 10.
        let f: Vec<f64> = d.t.iter().map(|t| t.exp() * (3.0 * t).cos()).collect();
        let exact = |t: f64| (t.exp() * ((3.0 * t).cos() + 3.0 * (3.0 * t).sin()) - 1.0) / 10.0;
        let got = d.integrate_cumulative(&f);
        for (t, g) in d.t.iter().zip(&got) {
            assert!(
                (g - exact(*t)).abs() < 1e-15,
                "t = {t}: {g} vs {}",
                exact(*t)
            );
        }
        assert!((d.w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert_eq!(d.t[0], 0.0);
        assert_eq!(d.t[d.n], 1.0);
    }

    #[test]
    fn sphere_has_unit_energy_and_volume() {
        let d = Discretization::new(8);
        let e = d.evaluate(&[0.0; 8]).unwrap();
        assert!((e.energy() - 1.0).abs() < 1e-14, "{}", e.energy());
        assert!((e.vbar() - 1.0).abs() < 1e-14, "{}", e.vbar());
        // The sphere maximises v̄: its gradient vanishes.
        assert!(max_abs(&e.grad_vbar()) < 1e-14);
    }

    #[test]
    fn gradients_match_finite_differences() {
        let d = Discretization::new(6);
        let a = [0.21, -0.05, 0.03, 0.01, -0.004, 0.002];
        let e = d.evaluate(&a).unwrap();
        let h = 1e-6;
        for k in 0..a.len() {
            let (mut ap, mut am) = (a, a);
            ap[k] += h;
            am[k] -= h;
            let (p, m) = (d.evaluate(&ap).unwrap(), d.evaluate(&am).unwrap());
            for (name, exact, fd) in [
                ("I_E", e.ge[k], (p.ie - m.ie) / (2.0 * h)),
                ("I_A", e.ga[k], (p.ia - m.ia) / (2.0 * h)),
                ("I_V", e.gv[k], (p.iv - m.iv) / (2.0 * h)),
            ] {
                assert!(
                    (exact - fd).abs() < 1e-8 * (1.0 + exact.abs()),
                    "d{name}/da_{}: {exact} vs {fd}",
                    k + 1
                );
            }
        }
    }

    /// Quadrature error is negligible at the default node count: doubling the nodes
    /// at fixed modes changes Ē by round-off only.
    #[test]
    fn quadrature_is_converged_at_default_nodes() {
        for branch in [Branch::Prolate, Branch::Oblate] {
            let energies: Vec<f64> = [nodes_for(16), 2 * nodes_for(16)]
                .into_iter()
                .map(|n| {
                    let d = Discretization::with_nodes(16, n);
                    let s = start(&d, branch).unwrap();
                    track(&d, branch, &s, None, 0.6).unwrap().0.energy
                })
                .collect();
            assert!(
                (energies[0] - energies[1]).abs() < 1e-13,
                "{branch:?}: {energies:?}"
            );
        }
    }
}
