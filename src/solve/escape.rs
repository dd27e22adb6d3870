//! Leaving a saddle: the two escapes of the minimizing Newton solve (steps 3 and 4
//! of [`super::newton`]).
//!
//! - *On the stabilized Hessian* (step 3, `max_escapes`, off by default): at a
//!   converged saddle the direction of most negative curvature of the stabilized K
//!   on the constraint manifold is estimated by inverse iteration with K + δM (δ
//!   from inertia control, so the iterates converge to the lowest mode of the pencil
//!   (K, M)), each iterate projected on C v = 0 by the KKT solve with zero
//!   constraint residual. It sees only what the stabilized count sees, and the
//!   descent that follows keeps the anchor of the start, which resists a large
//!   change of shape; step 4 replaces it by default. It stays because it is not
//!   superseded everywhere: from the flat cap at t̄ = 0.1 (level 3) it ends with all
//!   stabilization levels converged, while after step 4's escape the θ = 1e-4 level
//!   fails and the state of the larger θ is returned (validation/NEWTON.md).
//! - *Physical* (step 4, `max_physical_escapes`): after the stabilization levels
//!   converge, the physical count n_neg of [`crate::stability`] decides. If it is
//!   positive, the lowest min(n_neg, 2) eigenpairs (normal displacement on fluid
//!   vertices, full on solid ones, M-orthonormal; the curvature of the Lagrangian
//!   along u is uᵀ∇²L u = λ) are the descent directions — both members of an O(2)
//!   pair, whose combinations descend equally to second order; the better of the
//!   two is taken, so the mesh's own splitting picks the orientation. From the new
//!   point all levels run again with a fresh anchor (the penalty then does not
//!   resist the descent). A new equilibrium whose E is not below the saddle's, a
//!   line search without descent, or a failed solve ends the escapes
//!   (`escape_failure`), and the saddle is returned as the equilibrium it is.
//!
//! Both use one line search ([`NewtonSolver::descend`]): ±εd for each direction d,
//! the largest control-point displacement starting at `escape_length` R and halving
//! (ten times), each trial put back on A_f = A_f0, V = V0 by Gauss–Newton; the first
//! length at which some trial lowers the Lagrangian by a tenth of its model ½ε²dᵀKd
//! is taken, with the trial of lowest Lagrangian.

use super::newton::{Equilibrium, Iteration, NewtonSolver, SolveError, Timings};
use super::stabilization::Stabilization;
use crate::model::{State, Targets};
use crate::numerics::random::SplitMix;
use nalgebra::Vector3;
use std::time::Instant;

/// A direction of negative curvature at a converged state.
pub(super) struct Descent {
    /// Displacement per control point.
    pub direction: Vec<Vector3<f64>>,
    /// dᵀ K d < 0, the second-order change of the Lagrangian along d (K the Hessian
    /// the direction was found on).
    pub curvature: f64,
}

impl NewtonSolver<'_> {
    /// One escape from the converged `eq` along its physical unstable modes (module
    /// doc) and the solve from there: `None` when `eq` is stable, else the new
    /// equilibrium, or why there is none below `eq`. With `polished` false (an
    /// `ale` solve not yet polished, [`super::ale`]) the solve after the escape is
    /// the stabilized levels alone.
    pub(super) fn physical_escape(
        &mut self,
        eq: &Equilibrium,
        targets: &Targets,
        polished: bool,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Option<Equilibrium>, SolveError> {
        let n_neg = self
            .stability
            .count_negative(&eq.state)
            .map_err(SolveError::Stability)?;
        if n_neg == 0 {
            return Ok(None);
        }
        let t = Instant::now();
        let spectrum = self
            .stability
            .lowest(&eq.state, n_neg.min(2), None)
            .map_err(SolveError::Stability)?;
        timings.solve_s += t.elapsed().as_secs_f64();
        let unit = self.stability.unit();
        let descents: Vec<Descent> = spectrum
            .eigenvalues
            .iter()
            .zip(spectrum.vectors)
            .filter(|(l, _)| **l < 0.0)
            .map(|(l, direction)| Descent {
                direction,
                curvature: l * unit,
            })
            .collect();
        // The physical Lagrangian: no stabilization (θ = 0).
        let physical = self.kkt.stabilization(&eq.state.x, 0.0, 1.0);
        let (next, length) = self
            .descend(&eq.state, targets, &physical, &descents, timings)
            .ok_or(SolveError::NoDescent { n_neg })?;
        history.push(Iteration {
            step_length: length,
            reduced_negative: n_neg,
            hessian_negative: 0,
            shift: 0.0,
            escape: true,
            ..eq.last
        });
        let after = if polished {
            self.restricted_levels(next, *targets, None, history, timings)?
        } else {
            self.anchored_levels(next, *targets, None, history, timings)?
        };
        let reduced = self.vesicle.reduced;
        let energy = |e: &Equilibrium| reduced.energy(e.energies.bending + e.energies.strain);
        if energy(&after) >= energy(eq) {
            return Err(SolveError::NoLowerEquilibrium {
                before: energy(eq),
                after: energy(&after),
            });
        }
        Ok(Some(after))
    }

    /// The direction of most negative curvature of the loaded, stabilized K on the
    /// constraint manifold (module doc, step 3); `None` when its Rayleigh quotient is
    /// not negative.
    pub(super) fn stabilized_descent(
        &mut self,
        stab: &Stabilization,
        timings: &mut Timings,
    ) -> Option<Descent> {
        let f = self.correct_inertia(stab, 0.0, timings).ok()?;
        let t = Instant::now();
        let n = 3 * self.vesicle.n_vertices();
        let mut rng = SplitMix(0x005e_ede5_ca9e);
        let mut v: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let mut column = vec![0.0; n + 2];
        for _ in 0..12 {
            // (K + δM) w = M v on C w = 0: the KKT solve with zero constraint rows.
            for (k, (out, vk)) in column[..n].iter_mut().zip(&v).enumerate() {
                *out = stab.mass[k / 3] * vk;
            }
            column[n] = 0.0;
            column[n + 1] = 0.0;
            self.kkt.solve(&f, &mut column, 1).ok()?;
            v.copy_from_slice(&column[..n]);
            let norm = v
                .iter()
                .enumerate()
                .map(|(k, a)| stab.mass[k / 3] * a * a)
                .sum::<f64>()
                .sqrt();
            v.iter_mut().for_each(|a| *a /= norm);
        }
        let mut kv = vec![0.0; n];
        self.kkt.hessian_product(&v, &mut kv);
        let curvature: f64 = v.iter().zip(&kv).map(|(a, b)| a * b).sum();
        timings.solve_s += t.elapsed().as_secs_f64();
        (curvature < 0.0).then(|| Descent {
            direction: v.chunks(3).map(Vector3::from_column_slice).collect(),
            curvature,
        })
    }

    /// The line search of both escapes (module doc): the new state and its largest
    /// displacement over R, `None` when no trial lowers the Lagrangian (with the
    /// state's multipliers and the stabilization `stab`).
    pub(super) fn descend(
        &mut self,
        state: &State,
        targets: &Targets,
        stab: &Stabilization,
        descents: &[Descent],
        timings: &mut Timings,
    ) -> Option<(State, f64)> {
        let radius = self.vesicle.reduced.radius;
        let (_, m0) = self.kkt.evaluate(state, targets, stab, None, timings)?;
        let phi0 = m0.lagrangian(targets, state.tension, state.pressure, 0.0);
        let largest: Vec<f64> = descents
            .iter()
            .map(|d| d.direction.iter().map(|u| u.norm()).fold(0.0, f64::max))
            .collect();
        let goal = (1e-2 * self.settings.tolerance).max(1e-14);
        let mut displacement = self.settings.escape_length * radius;
        for _ in 0..10 {
            let mut best: Option<(f64, State)> = None;
            for (d, &largest) in descents.iter().zip(&largest) {
                let length = displacement / largest;
                let wanted = phi0 + 0.05 * length * length * d.curvature;
                for sign in [1.0, -1.0] {
                    let mut x: Vec<Vector3<f64>> = state
                        .x
                        .iter()
                        .zip(&d.direction)
                        .map(|(p, u)| p + sign * length * u)
                        .collect();
                    let t = Instant::now();
                    let restored = self.kkt.restore_constraints(&mut x, targets, goal);
                    timings.assembly_s += t.elapsed().as_secs_f64();
                    if !restored {
                        continue;
                    }
                    let trial = State { x, ..state.clone() };
                    let Some((_, m)) = self.kkt.evaluate(&trial, targets, stab, None, timings)
                    else {
                        continue;
                    };
                    let phi = m.lagrangian(targets, state.tension, state.pressure, 0.0);
                    if phi < wanted && best.as_ref().is_none_or(|(b, _)| phi < *b) {
                        best = Some((phi, trial));
                    }
                }
            }
            if let Some((_, trial)) = best {
                return Some((trial, displacement / radius));
            }
            displacement *= 0.5;
        }
        None
    }
}
