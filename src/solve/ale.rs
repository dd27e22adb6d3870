//! Arbitrary Lagrangian–Eulerian fluid motion (`fluid_motion = ale`, [`crate::model`]
//! module doc): the fluid's normal force balance and its net's tangential balance,
//! solved together by Newton.
//!
//! A fluid control point (one of no solid element) has three unknowns and three
//! equations: the force along its limit normal n_i, and the two tangential
//! components of the force of a mesh-quality spring net,
//!
//! ```text
//! F_i = ( n_i · r_i,  σ T_iᵀ ∇_i Q ),   Q(X) = ½ Σ_e w_e |x_a − x_b|²,
//! ```
//!
//! r = ∇E + γ∇A_f − P∇V the physical force, one spring per edge e = (a, b) of the
//! control mesh with a fluid end, T_i an orthonormal basis of the plane normal to n_i,
//! σ a constant row scale (module doc below). The weight w_e = ½ (cot α_e + cot β_e)
//! comes from the angles opposite the edge on the input net (at least
//! `MIN_COTANGENT_WEIGHT`), over ℓ̄², ℓ̄ the input's mean edge length: Q is the
//! Dirichlet energy of the piecewise-linear map from the input net to the control
//! net, so its tangential balance asks the net to be a discrete harmonic, nearly
//! conformal, image of the input, which keeps the input's grading and shapes of
//! triangles up to a smooth change of scale. The springs have no rest length, so no
//! spring is ever compressed and Q is convex (H^Q = w_e I per spring): springs with a
//! rest length (Q = ½ Σ (ℓ/ℓ⁰ − 1)², the first version) lose their transverse
//! stiffness under compression, and a composite's fluid net next to a flattened
//! solid is compressed by up to 47 % (48-rim net, t̄ = 1e-2), where their Newton
//! iteration stalled.
//!
//! A solid control point keeps its three force equations F_i = r_i; the constraints
//! are A_f = A_f0 and V = V0. Q enters no energy: it only decides where the fluid's
//! control points sit on the surface, so the fluid's tangential force (a
//! discretization error) is not balanced and nothing is added to the physics. The
//! solution does not depend on the path that reached it (it is a root of one
//! system), a restart takes no step, and no stabilization is left in it. Unlike
//! radial motion there is no ray to cross: the net follows the solid's rim wherever
//! it moves. The scale identity 2γA_f = 3PV is not exact here (the scaling x → λx is
//! not in the normal directions).
//!
//! # Only with a solid
//!
//! Harmonic maps between genus-0 surfaces are conformal, and the sphere's conformal
//! maps are a six-parameter group: the rigid rotations, which μ below handles, and
//! three "boosts" that slide the net towards a point. Q cannot see the boosts (they
//! are broken only by the discretization), so on a pure fluid vesicle the root is
//! not isolated and different starts end at different energies. A solid's points,
//! whose equations are the physical ones, pin the boosts: the level-3 composite of
//! tests/ale.rs ends at the same Ē to 1.2e-11 from two starts. So `ale` requires a
//! solid
//! ([`crate::model::Vesicle`] refuses it for a pure fluid, whose unbiased
//! parametrization is `radial`).
//!
//! # Accuracy: first order
//!
//! The root is not a stationary point of the discrete energy on any set of nets: the
//! normal balance n_i · r_i = 0 leaves out the tangential force's work along the
//! net's own response to a normal motion. So the energy error is of the order of the
//! tangential force, not of its square. Measured on the composite Φ = 0.15,
//! t̄ = 1e-2, v̄ = 0.95 (the stable roll) on the level-3 icosphere and its two Loop
//! refinements (`vesicle solve --mesh meshes/icosphere-3.off --solid-fraction 0.15
//! --tbar 1e-2 --vbar 0.95 --fluid-motion ale -o a3.h5`, then `vesicle solve --init
//! a3.h5 --refine 1 --vbar 0.95 --fluid-motion ale -o a4.h5`, and the same from
//! a4.h5): Ē = 1.1140621, 1.1107999, 1.1090927, differences 3.3e-3 and 1.7e-3,
//! observed order 0.93. The stabilized solves of the same nets
//! (validation/CONVERGENCE.md) change by 2.5e-3 and 1.0e-4 (order 4.6). A variational
//! restriction (a stationary point of E on the nets the spring balance allows, with
//! the balance as a constraint) would restore the second order; it needs the second
//! derivatives of the limit normals and is not built.
//!
//! # Six rigid forces on the net
//!
//! E, A_f, V and Q are invariant under rigid motions, so the physical force has
//! zero net force and torque at every state, and at a root (solid forces zero,
//! fluid forces tangential) the fluid's unbalanced tangential force must have zero
//! net force and torque too: six conditions on where the fluid's points sit, which
//! the spring net alone knows nothing of. Without help the system has no root (a
//! first version stalled with the solid's residual at 1.6e-2 on the 24-rim net).
//! So the net's equation carries six unknown rigid forces, translations and
//! rotations about the origin with amplitudes μ,
//!
//! ```text
//! σ T_iᵀ (∇_i Q + μ_t + μ_r × x_i) = 0,
//! ```
//!
//! and six gauge rows fix the rigid position of each Newton step (δX orthogonal to
//! the rigid motions). μ belongs to the net's equation, not to the physics: at the
//! root every physical force equation holds exactly.
//!
//! # The Newton step
//!
//! The Jacobian is not symmetric (the net's rows are not the gradient of the energy),
//! so it is factored by a sparse LU ([`crate::numerics::general`]) on the full
//! vertex-block pattern of the Hessian. Its rows, for w any vertex coupled to i:
//!
//! ```text
//! solid i:  ∂r_i/∂x_w = K_iw
//! fluid i:  n_iᵀ K_iw + r_iᵀ ∂n_i/∂x_w,
//!           σ (T_iᵀ (H^Q_iw + δ_iw [μ_r]×) − (n_i · q_i) T_iᵀ ∂n_i/∂x_w),
//! ```
//!
//! q_i = ∇_i Q + μ_t + μ_r × x_i, K = ∇²L, H^Q = ∇²Q (constant, per spring),
//! ∂n_i/∂x_w of the limit normal n = (t₁ × t₂)/|t₁ × t₂| with
//! t₁ = Σ_k cos(2πk/m) x_k, t₂ = Σ_k sin(2πk/m) x_k over the one-ring (nonzero for
//! ring vertices only). T_i is rebuilt from n_i at every iterate: the residual's
//! zero set does not depend on the basis, and the basis' own derivative multiplies
//! T_iᵀq_i, which vanishes at the root, so convergence stays quadratic. The
//! constraints (A_f, V) and the gauge are bordered as in [`super::kkt`]: one
//! factorization, nine solves and an 8 × 8 Schur complement (multipliers δγ, δP,
//! δμ). σ = d̄/h̄_Q (mean |diagonal| of K over that of H^Q at the first iterate)
//! gives the two kinds of row one size for the pivoting.
//!
//! Globalization: backtracking from the full step (capped at `max_step` of R) on the
//! merit `ρ² + μ̃²`, ρ the relative physical residual (as the Newton solver measures
//! it, with the fluid's residual along the normals) and μ̃ the net's imbalance
//! `ℓ̄ max_i |T_iᵀ q_i|` (strain units). Converged when both are below the tolerance.
//! The start is a stabilized equilibrium: in the minimizing mode the stable one that
//! the stabilized levels and their physical escapes reach
//! ([`super::newton::NewtonSolver`]), so the iteration here only takes the net to its
//! balance and removes the penalty's bias. This is not yet enough on the round-rim
//! composite nets: there the stable roll's line search stalls at ρ ≈ 3e-3 with
//! Newton steps of 10-10⁴ R, i.e. a nearly singular Jacobian. Its cause is not found;
//! it is not a soft physical mode (the radial roll on the 24-rim net has no small
//! eigenvalue: its lowest λ̄ is 1.21, `vesicle stability`).
use super::kkt::KktSystem;
use super::newton::{Iteration, SolveError, Timings};
use crate::model::{limit_normals, State, Targets, Vesicle};
use crate::numerics::general::GeneralFactor;
use nalgebra::{Matrix3, Vector3};

/// The spring net Q of the module doc.
#[derive(Clone, Debug)]
pub struct SpringNet {
    /// (i, j, w_ij/ℓ̄²) of every edge with a fluid end.
    springs: Vec<(usize, usize, f64)>,
    /// ℓ̄, the mean edge length of the input net: the unit of the imbalance.
    spacing: f64,
    /// Fluid vertices (those whose tangential balance is an equation).
    fluid: Vec<bool>,
}

/// The smallest cotangent weight kept (module doc): an input edge whose opposite
/// angles sum to more than π (a net that is not Delaunay there) would otherwise
/// pull its ends apart and make Q indefinite.
const MIN_COTANGENT_WEIGHT: f64 = 0.05;

impl SpringNet {
    /// The springs of the vesicle's control mesh with a fluid end, weighted by the
    /// cotangents of the input net.
    pub fn new(vesicle: &Vesicle) -> Self {
        let fluid = vesicle.fluid_vertices();
        let x0 = &vesicle.mesh.vertices;
        let mut cotangents = std::collections::HashMap::<(u32, u32), f64>::new();
        for f in &vesicle.mesh.faces {
            for k in 0..3 {
                let (o, a, b) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
                let u = x0[a as usize] - x0[o as usize];
                let v = x0[b as usize] - x0[o as usize];
                *cotangents.entry((a.min(b), a.max(b))).or_default() +=
                    0.5 * u.dot(&v) / u.cross(&v).norm();
            }
        }
        let edges: Vec<(usize, usize)> = vesicle
            .mesh
            .topology()
            .edges()
            .into_iter()
            .map(|(a, b)| (a as usize, b as usize))
            .filter(|&(a, b)| fluid[a] || fluid[b])
            .collect();
        let spacing = if edges.is_empty() {
            1.0
        } else {
            edges
                .iter()
                .map(|&(a, b)| (x0[a] - x0[b]).norm())
                .sum::<f64>()
                / edges.len() as f64
        };
        let springs = edges
            .into_iter()
            .map(|(a, b)| {
                let key = ((a.min(b)) as u32, (a.max(b)) as u32);
                let w = cotangents.get(&key).copied().unwrap_or(0.0);
                (a, b, w.max(MIN_COTANGENT_WEIGHT) / (spacing * spacing))
            })
            .collect();
        SpringNet {
            springs,
            spacing,
            fluid,
        }
    }

    /// Q(X).
    pub fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        self.springs
            .iter()
            .map(|&(a, b, w)| 0.5 * w * (x[a] - x[b]).norm_squared())
            .sum()
    }

    /// ∇Q at X.
    pub fn gradient(&self, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let mut g = vec![Vector3::zeros(); x.len()];
        for &(a, b, w) in &self.springs {
            let f = w * (x[a] - x[b]);
            g[a] += f;
            g[b] -= f;
        }
        g
    }

    /// ∂²Q_e/∂x_a² of spring `s`, w_e I (the (b, b) block is the same, the (a, b)
    /// one its negative); Q is quadratic, so it does not depend on X.
    pub fn block(&self, s: usize) -> Matrix3<f64> {
        self.springs[s].2 * Matrix3::identity()
    }

    /// The net's imbalance at X: `h̄ max_i |P_i ∇_i Q|` over the fluid vertices.
    pub fn imbalance(&self, x: &[Vector3<f64>], normals: &[Vector3<f64>], mu: &[f64; 6]) -> f64 {
        let mut g = self.gradient(x);
        for (gv, p) in g.iter_mut().zip(x) {
            *gv += rigid_field(mu, p).0;
        }
        (0..x.len())
            .filter(|&v| self.fluid[v])
            .map(|v| (g[v] - normals[v] * normals[v].dot(&g[v])).norm())
            .fold(0.0, f64::max)
            * self.spacing
    }
}

/// The Newton system of `ale` on one mesh: the Jacobian's full block pattern, its
/// LU analysis and the springs.
pub struct AleSystem {
    springs: SpringNet,
    fluid: Vec<bool>,
    /// The vertices coupled to each vertex (itself included), ascending: the block
    /// rows of its block column.
    coupled: Vec<Vec<u32>>,
    /// Per vertex, its springs: (other end, spring index).
    spring_ends: Vec<Vec<(usize, usize)>>,
    col_ptr: Vec<usize>,
    factor: GeneralFactor,
    values: Vec<f64>,
    /// σ of the module doc, fixed at the first iterate of a solve.
    sigma: Option<f64>,
    /// μ of the module doc at the last iterate of the last solve.
    rigid_forces: [f64; 6],
}

/// The six rigid motions at `x`: translations along x, y, z and rotations about
/// those axes through the origin (interleaved), so that a rotation's field at a
/// vertex depends on that vertex alone.
fn rigid_modes(x: &[Vector3<f64>]) -> Vec<Vec<Vector3<f64>>> {
    let mut modes = Vec::with_capacity(6);
    for k in 0..3 {
        let mut e = Vector3::zeros();
        e[k] = 1.0;
        modes.push(vec![e; x.len()]);
        modes.push(x.iter().map(|p| e.cross(p)).collect());
    }
    modes
}

/// Σ_k μ_k g_k at vertex position `p` ([`rigid_modes`]) and the angular velocity
/// ω = Σ μ_rot,k e_k of its rotations (its derivative in `p` is `[ω]×`).
fn rigid_field(mu: &[f64; 6], p: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let translation = Vector3::new(mu[0], mu[2], mu[4]);
    let omega = Vector3::new(mu[1], mu[3], mu[5]);
    (translation + omega.cross(p), omega)
}

/// What [`AleSystem::fill`] returns beside the Jacobian: F, ∂F/∂γ, ∂F/∂P, and per
/// vertex the scaled tangent basis σT of a fluid vertex's net rows.
pub type Filled = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<Option<[Vector3<f64>; 2]>>);

/// An orthonormal basis of the plane normal to `n`.
fn tangent_basis(n: &Vector3<f64>) -> [Vector3<f64>; 2] {
    let a = n.iamin();
    let mut axis = Vector3::zeros();
    axis[a] = 1.0;
    let t1 = n.cross(&axis).normalize();
    [t1, n.cross(&t1)]
}

impl AleSystem {
    pub fn new(vesicle: &Vesicle) -> Result<Self, SolveError> {
        let pattern = vesicle.assembler.pattern();
        let nv = vesicle.n_vertices();
        let mut coupled: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for j in 0..nv {
            for &i in pattern.block_rows(j) {
                coupled[j].push(i);
                if i as usize != j {
                    coupled[i as usize].push(j as u32);
                }
            }
        }
        for c in &mut coupled {
            c.sort_unstable();
            c.dedup();
        }
        let mut col_ptr = Vec::with_capacity(3 * nv + 1);
        let mut row_idx = Vec::new();
        for rows in &coupled {
            for _ in 0..3 {
                col_ptr.push(row_idx.len());
                for &v in rows {
                    row_idx.extend((0..3).map(|r| 3 * v as usize + r));
                }
            }
        }
        col_ptr.push(row_idx.len());
        let nnz = row_idx.len();
        let factor =
            GeneralFactor::new(3 * nv, col_ptr.clone(), row_idx).map_err(|e| SolveError::Ale {
                iteration: 0,
                reason: e.to_string(),
            })?;
        let springs = SpringNet::new(vesicle);
        let mut spring_ends = vec![Vec::new(); nv];
        for (s, &(a, b, _)) in springs.springs.iter().enumerate() {
            spring_ends[a].push((b, s));
            spring_ends[b].push((a, s));
        }
        Ok(AleSystem {
            springs,
            fluid: vesicle.fluid_vertices(),
            coupled,
            spring_ends,
            col_ptr,
            factor,
            values: vec![0.0; nnz],
            sigma: None,
            rigid_forces: [0.0; 6],
        })
    }

    /// J v for the Jacobian of the last [`Self::fill`] (a check of it).
    pub fn jacobian_times(&self, v: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; v.len()];
        let rows = self.factor_rows();
        for (col, vc) in v.iter().enumerate() {
            for p in self.col_ptr[col]..self.col_ptr[col + 1] {
                out[rows[p]] += self.values[p] * vc;
            }
        }
        out
    }

    fn factor_rows(&self) -> Vec<usize> {
        let mut rows = Vec::with_capacity(self.values.len());
        for w in 0..self.coupled.len() {
            for _ in 0..3 {
                for &v in &self.coupled[w] {
                    rows.extend((0..3).map(|r| 3 * v as usize + r));
                }
            }
        }
        rows
    }

    /// The μ that balance the net best at `x` (least squares of its tangential
    /// equations; exact at a solution): the start of a solve, so that a converged
    /// state restarts with no step.
    pub fn least_squares_rigid_forces(&self, vesicle: &Vesicle, x: &[Vector3<f64>]) -> [f64; 6] {
        let normals = limit_normals(vesicle, x);
        let q = self.springs.gradient(x);
        let mut a = nalgebra::Matrix6::<f64>::zeros();
        let mut b = nalgebra::Vector6::<f64>::zeros();
        for v in (0..x.len()).filter(|&v| self.fluid[v]) {
            let p = Matrix3::identity() - normals[v] * normals[v].transpose();
            // G μ = μ_t + μ_r × x in the interleaved order of `rigid_field`.
            let mut g = nalgebra::Matrix3x6::<f64>::zeros();
            let rot = -x[v].cross_matrix();
            for k in 0..3 {
                g[(k, 2 * k)] = 1.0;
                for r in 0..3 {
                    g[(r, 2 * k + 1)] = rot[(r, k)];
                }
            }
            a += g.transpose() * p * g;
            b -= g.transpose() * p * q[v];
        }
        a.lu()
            .solve(&b)
            .map_or([0.0; 6], |m| std::array::from_fn(|k| m[k]))
    }

    /// μ (module doc) at the last iterate of the last [`Self::solve`]: the rigid
    /// forces on the net that balance it together with the springs.
    pub fn rigid_forces(&self) -> [f64; 6] {
        self.rigid_forces
    }

    pub fn springs(&self) -> &SpringNet {
        &self.springs
    }

    /// The residual record of a state assembled in `kkt` (module doc): ρ with the
    /// fluid's force along its normals, and μ.
    fn measure(
        &self,
        vesicle: &Vesicle,
        kkt: &mut KktSystem<'_>,
        state: &State,
        targets: &Targets,
        mu: &[f64; 6],
    ) -> (Iteration, f64) {
        let stab = kkt.along_normals(&state.x);
        let (mut record, _) = kkt.load(state, targets, &stab);
        let normals = limit_normals(vesicle, &state.x);
        let imbalance = self.springs.imbalance(&state.x, &normals, mu);
        record.residual = record.residual.max(imbalance);
        (record, imbalance)
    }

    /// ∂n_i/∂x_u for the ring vertices u of i (module doc), with |t₁ × t₂|.
    fn normal_derivatives(
        vesicle: &Vesicle,
        x: &[Vector3<f64>],
        i: usize,
    ) -> Vec<(usize, Matrix3<f64>)> {
        let ring = vesicle.mesh.topology().one_ring(i as u32);
        let m = ring.len() as f64;
        let (mut t1, mut t2) = (Vector3::zeros(), Vector3::zeros());
        let weights: Vec<(f64, f64)> = (0..ring.len())
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / m;
                (a.cos(), a.sin())
            })
            .collect();
        for (&u, &(c, s)) in ring.iter().zip(&weights) {
            t1 += c * x[u as usize];
            t2 += s * x[u as usize];
        }
        let cross = t1.cross(&t2);
        let len = cross.norm();
        let n = cross / len;
        let project = (Matrix3::identity() - n * n.transpose()) / len;
        let (m1, m2) = (t1.cross_matrix(), t2.cross_matrix());
        ring.iter()
            .zip(&weights)
            .map(|(&u, &(c, s))| (u as usize, project * (s * m1 - c * m2)))
            .collect()
    }

    /// Fills the Jacobian at the state assembled in `kkt` and returns the residual
    /// F and the multiplier columns (∂F/∂γ, ∂F/∂P), each of length 3n.
    pub fn fill(
        &mut self,
        vesicle: &Vesicle,
        kkt: &KktSystem<'_>,
        state: &State,
        mu: &[f64; 6],
    ) -> Filled {
        let x = &state.x;
        let nv = x.len();
        let pattern = vesicle.assembler.pattern();
        let hessian = kkt.assembled_hessian();
        let k_entry = |v: usize, w: usize, r: usize, c: usize| -> f64 {
            if v < w || (v == w && r <= c) {
                let k = pattern.block_index(v as u32, w as u32);
                hessian[pattern.position(k, w as u32, r, c)]
            } else {
                let k = pattern.block_index(w as u32, v as u32);
                hessian[pattern.position(k, v as u32, c, r)]
            }
        };
        let force = kkt.physical_force(state);
        let (ga, gv) = kkt.constraint_gradients();
        let normals = limit_normals(vesicle, x);
        let q = self.springs.gradient(x);
        // σ: the mesh rows scaled to the size of the physical ones.
        let mean_k = (0..nv)
            .map(|v| (0..3).map(|c| k_entry(v, v, c, c).abs()).sum::<f64>())
            .sum::<f64>()
            / (3 * nv) as f64;
        let mut diag_q = vec![Matrix3::zeros(); nv];
        for (s, &(a, b, _)) in self.springs.springs.iter().enumerate() {
            let k = self.springs.block(s);
            diag_q[a] += k;
            diag_q[b] += k;
        }
        let fluid_count = self.fluid.iter().filter(|f| **f).count().max(1);
        let mean_q = (0..nv)
            .filter(|&v| self.fluid[v])
            .map(|v| diag_q[v].trace().abs() / 3.0)
            .sum::<f64>()
            / fluid_count as f64;
        let sigma = *self
            .sigma
            .get_or_insert(if mean_q > 0.0 { mean_k / mean_q } else { 1.0 });
        let mut f = vec![0.0; 3 * nv];
        let mut bg = vec![0.0; 3 * nv];
        let mut bp = vec![0.0; 3 * nv];
        // Rows of each vertex: R_i (3 × 3) applied to K's block rows, plus the
        // extra terms of fluid rows.
        let mut row_maps = vec![Matrix3::identity(); nv];
        let mut mesh_rows = vec![None; nv];
        let mut extra: Vec<Vec<(usize, Matrix3<f64>)>> = vec![Vec::new(); nv];
        for i in 0..nv {
            let gai = Vector3::new(ga[3 * i], ga[3 * i + 1], ga[3 * i + 2]);
            let gvi = Vector3::new(gv[3 * i], gv[3 * i + 1], gv[3 * i + 2]);
            if self.fluid[i] {
                let n = normals[i];
                let t = tangent_basis(&n);
                mesh_rows[i] = Some([sigma * t[0], sigma * t[1]]);
                f[3 * i] = n.dot(&force[i]);
                let (field, omega) = rigid_field(mu, &x[i]);
                let qi = q[i] + field;
                f[3 * i + 1] = sigma * t[0].dot(&qi);
                f[3 * i + 2] = sigma * t[1].dot(&qi);
                bg[3 * i] = n.dot(&gai);
                bp[3 * i] = -n.dot(&gvi);
                row_maps[i] = Matrix3::from_rows(&[
                    n.transpose(),
                    Vector3::zeros().transpose(),
                    Vector3::zeros().transpose(),
                ]);
                let qn = n.dot(&qi);
                let mut terms: Vec<(usize, Matrix3<f64>)> = Vec::new();
                for (u, dn) in Self::normal_derivatives(vesicle, x, i) {
                    let physical = force[i].transpose() * dn;
                    let mesh0 = -qn * sigma * (t[0].transpose() * dn);
                    let mesh1 = -qn * sigma * (t[1].transpose() * dn);
                    terms.push((u, Matrix3::from_rows(&[physical, mesh0, mesh1])));
                }
                // H^Q rows: the spring blocks.
                let tt = Matrix3::from_rows(&[
                    Vector3::zeros().transpose(),
                    sigma * t[0].transpose(),
                    sigma * t[1].transpose(),
                ]);
                terms.push((i, tt * (diag_q[i] + omega.cross_matrix())));
                for &(other, s) in &self.spring_ends[i] {
                    terms.push((other, -(tt * self.springs.block(s))));
                }
                extra[i] = terms;
            } else {
                for c in 0..3 {
                    f[3 * i + c] = force[i][c];
                    bg[3 * i + c] = gai[c];
                    bp[3 * i + c] = -gvi[c];
                }
            }
        }
        // Column by column: block (v, w) of J = R_v K_vw + extras of row v at w.
        for w in 0..nv {
            for (slot, &v) in self.coupled[w].iter().enumerate() {
                let v = v as usize;
                let mut kb = Matrix3::zeros();
                for r in 0..3 {
                    for c in 0..3 {
                        kb[(r, c)] = k_entry(v, w, r, c);
                    }
                }
                let mut block = row_maps[v] * kb;
                for (u, m) in &extra[v] {
                    if *u == w {
                        block += m;
                    }
                }
                for c in 0..3 {
                    let start = self.col_ptr[3 * w + c] + 3 * slot;
                    for r in 0..3 {
                        self.values[start + r] = block[(r, c)];
                    }
                }
            }
        }
        (f, bg, bp, mesh_rows)
    }

    /// Newton on the system of the module doc from `start` (assembled or not),
    /// appending one record per iterate to `history`; the converged state with its
    /// last record.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        vesicle: &Vesicle,
        kkt: &mut KktSystem<'_>,
        start: State,
        targets: &Targets,
        tolerance: f64,
        max_iterations: usize,
        max_step: f64,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<(State, Iteration), SolveError> {
        let radius = vesicle.reduced.radius;
        self.sigma = None;
        let mut state = start;
        if !kkt.assemble(&state, timings) {
            return Err(SolveError::DegenerateStart);
        }
        let mut mu = self.least_squares_rigid_forces(vesicle, &state.x);
        let (mut record, mut imbalance) = self.measure(vesicle, kkt, &state, targets, &mu);
        for iteration in 0..=max_iterations {
            if !record.residual.is_finite() {
                return Err(SolveError::Degenerate {
                    iteration,
                    residual: record.residual,
                });
            }
            self.rigid_forces = mu;
            if record.residual < tolerance {
                history.push(record);
                return Ok((state, record));
            }
            if iteration == max_iterations {
                break;
            }
            let (f, bg, bp, mesh_rows) = self.fill(vesicle, kkt, &state, &mu);
            let t = std::time::Instant::now();
            self.factor
                .factor(&self.values)
                .map_err(|e| SolveError::Ale {
                    iteration,
                    reason: e.to_string(),
                })?;
            timings.factorization_s += t.elapsed().as_secs_f64();
            timings.factorizations += 1;
            let n = f.len();
            let nv = n / 3;
            // The border (module doc): the constraints and the six rigid motions, which
            // the system is invariant under; their multipliers vanish at a solution.
            let modes = rigid_modes(&state.x);
            let mut columns: Vec<Vec<f64>> = vec![bg, bp];
            // The rigid forces act on the net's rows only.
            for m in &modes {
                columns.push(
                    (0..nv)
                        .flat_map(|v| match &mesh_rows[v] {
                            Some(t) => [0.0, t[0].dot(&m[v]), t[1].dot(&m[v])],
                            None => [0.0; 3],
                        })
                        .collect(),
                );
            }
            let gauge: Vec<Vec<f64>> = modes
                .iter()
                .map(|m| m.iter().flat_map(|p| [p.x, p.y, p.z]).collect())
                .collect();
            let mut rhs = Vec::with_capacity(n * (1 + columns.len()));
            rhs.extend(f.iter().map(|v| -v));
            for c in &columns {
                rhs.extend_from_slice(c);
            }
            let t = std::time::Instant::now();
            self.factor.solve_in_place(&mut rhs, 1 + columns.len());
            timings.solve_s += t.elapsed().as_secs_f64();
            let (ga, gv) = kkt.constraint_gradients();
            let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
            let e = kkt.energies();
            let mut rows: Vec<&[f64]> = vec![ga, gv];
            rows.extend(gauge.iter().map(|c| c.as_slice()));
            let m = columns.len();
            let y = &rhs[..n];
            let z = |j: usize| &rhs[n * (1 + j)..n * (2 + j)];
            let schur = nalgebra::DMatrix::from_fn(m, m, |i, j| dot(rows[i], z(j)));
            let mut b = nalgebra::DVector::from_fn(m, |i, _| dot(rows[i], y));
            b[0] += e.fluid_area - targets.fluid_area;
            b[1] += e.volume - targets.volume;
            let dl = schur
                .lu()
                .solve(&b)
                .ok_or(SolveError::SingularConstraints { iteration })?;
            let dx: Vec<f64> = (0..n)
                .map(|k| y[k] - (0..m).map(|j| z(j)[k] * dl[j]).sum::<f64>())
                .collect();
            let longest = (0..n / 3)
                .map(|v| (dx[3 * v].powi(2) + dx[3 * v + 1].powi(2) + dx[3 * v + 2].powi(2)).sqrt())
                .fold(0.0, f64::max);
            let mut alpha = if longest > max_step * radius {
                max_step * radius / longest
            } else {
                1.0
            };
            let merit = record.residual.powi(2) + imbalance.powi(2);
            let mut accepted = None;
            for _ in 0..30 {
                let trial = State {
                    x: state
                        .x
                        .iter()
                        .enumerate()
                        .map(|(v, p)| {
                            p + alpha * Vector3::new(dx[3 * v], dx[3 * v + 1], dx[3 * v + 2])
                        })
                        .collect(),
                    tension: state.tension + alpha * dl[0],
                    pressure: state.pressure + alpha * dl[1],
                };
                if kkt.assemble(&trial, timings) {
                    let mu_trial: [f64; 6] = std::array::from_fn(|k| mu[k] + alpha * dl[2 + k]);
                    let (r, m) = self.measure(vesicle, kkt, &trial, targets, &mu_trial);
                    if r.residual.is_finite() && r.residual.powi(2) + m.powi(2) < merit {
                        accepted = Some((trial, r, m));
                        break;
                    }
                }
                alpha *= 0.5;
            }
            let Some((trial, r, m)) = accepted else {
                return Err(SolveError::LineSearch {
                    iteration,
                    residual: record.residual,
                });
            };
            history.push(Iteration {
                step_length: alpha,
                ..record
            });
            for (k, muk) in mu.iter_mut().enumerate() {
                *muk += alpha * dl[2 + k];
            }
            state = trial;
            record = r;
            imbalance = m;
        }
        Err(SolveError::MaxIterations {
            iterations: max_iterations,
            residual: record.residual,
            tolerance,
        })
    }
}
