//! Leaving a saddle: the escape of the minimizing Newton solve (step 3 of
//! [`super::newton`]).
//!
//! After the stabilization levels converge, the physical count n_neg of
//! [`crate::stability`] decides. If it is positive, the lowest min(n_neg, 2)
//! eigenpairs (normal displacement on fluid vertices, full on solid ones,
//! M-orthonormal; the curvature of the Lagrangian along u is uᵀ∇²L u = λ) are the
//! descent directions — both members of an O(2) pair, whose combinations descend
//! equally to second order; the better of the two is taken, so the mesh's own
//! splitting picks the orientation. From the new point all levels run again with a
//! fresh anchor (the penalty then does not resist the descent). A new equilibrium
//! whose E is not below the saddle's, a line search without descent, or a failed
//! solve ends the escapes (`escape_failure`), and the saddle is returned as the
//! equilibrium it is.
//!
//! The line search ([`NewtonSolver::descend`]): ±εd for each direction d, the
//! largest control-point displacement starting at `escape_length` R and halving
//! (ten times), each trial put back on A_f = A_f0, V = V0 by Gauss–Newton; the first
//! length at which some trial lowers the Lagrangian by a tenth of its model ½ε²dᵀKd
//! is taken, with the trial of lowest Lagrangian. (An escape along the stabilized
//! Hessian's negative curvature inside each level, found by inverse iteration, was
//! removed: it sees the fluid's tangential near-zero modes as well, and the descent
//! that followed kept the start's anchor, which resists a large change of shape.)

use super::newton::{Equilibrium, Iteration, NewtonSolver, SolveError, Timings};
use super::stabilization::Stabilization;
use crate::model::{State, Targets};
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
    /// equilibrium, or why there is none below `eq`.
    pub(super) fn physical_escape(
        &mut self,
        eq: &Equilibrium,
        targets: &Targets,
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
        let after = self.anchored_levels(next, *targets, None, history, timings)?;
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

    /// The line search of the escape (module doc): the new state and its largest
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
