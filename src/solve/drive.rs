//! Driving a solve to constraint targets far from the start.
//!
//! A change of A_f0 or V0 of more than a few percent moves the whole shape; Newton
//! with the energy merit ([`super::newton`]) usually gets there, but every step is
//! then capped by `max_step` and the tangential anchor of the first level is far
//! from the answer. [`NewtonSolver::solve_to`] therefore splits the change into
//! `m = ⌈max(|ΔA_f|/A_f, |ΔV|/V) / max_relative_change⌉` equal steps of the targets
//! (a natural-parameter homotopy): steps 1..m−1 are one anchored solve each at the
//! first θ and the loose `tolerance` of [`Ramp`] (each re-anchors the stabilization
//! at its own start, a proximal step that lets the fluid's mesh follow the shape),
//! then the full solve of [`NewtonSolver::solve`] at the final targets. The history
//! holds every iteration of every step. A step that fails ends the ramp early (the
//! final solve then starts from the last converged step); only the final solve's
//! failure is an error.

use super::newton::{Equilibrium, Failure, Iteration, NewtonSolver, Timings};
use crate::model::{State, Targets};
use std::time::Instant;

/// The homotopy on the constraint targets.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Ramp {
    /// Largest relative change of A_f0 or V0 per step.
    pub max_relative_change: f64,
    /// Relative residual of the intermediate solves.
    pub tolerance: f64,
}

impl Default for Ramp {
    fn default() -> Self {
        Ramp {
            max_relative_change: 0.02,
            tolerance: 1e-6,
        }
    }
}

impl NewtonSolver<'_> {
    /// Equilibrium at `targets` from `start` through the ramp of the module doc.
    pub fn solve_to(
        &mut self,
        start: State,
        targets: Targets,
        ramp: Ramp,
    ) -> Result<Equilibrium, Failure> {
        let t_total = Instant::now();
        let e = self.vesicle.energies(&start.x);
        let from = Targets {
            fluid_area: e.fluid_area,
            volume: e.volume,
        };
        let change = ((targets.fluid_area - from.fluid_area) / from.fluid_area)
            .abs()
            .max(((targets.volume - from.volume) / from.volume).abs());
        let steps = (change / ramp.max_relative_change).ceil().max(1.0) as usize;
        let mut history: Vec<Iteration> = Vec::new();
        let mut timings = Timings::default();
        let mut state = start;
        let tight = self.settings.tolerance;
        for k in 1..steps {
            let s = k as f64 / steps as f64;
            let step = Targets {
                fluid_area: from.fluid_area + s * (targets.fluid_area - from.fluid_area),
                volume: from.volume + s * (targets.volume - from.volume),
            };
            self.settings.tolerance = ramp.tolerance.max(tight);
            let theta = self.settings.tangential_stiffness;
            let mode = self.settings.mode;
            let result = self.anchored(
                state.clone(),
                step,
                theta,
                mode,
                None,
                &mut history,
                &mut timings,
            );
            self.settings.tolerance = tight;
            match result {
                Ok(eq) => state = eq.state,
                // An intermediate state is only a stepping stone: when one does not
                // converge (typically a saddle left along negative curvature, whose
                // descent is longer than one anchored solve), the ramp is abandoned
                // and the final solve starts from the last converged step.
                Err(_) => break,
            }
        }
        let result = self
            .levels(state, targets, None, &mut history, &mut timings)
            .map(|mut eq| {
                eq.ramp_steps = steps - 1;
                eq
            });
        timings.total_s = t_total.elapsed().as_secs_f64();
        self.finish(result, history, timings, "final solve of the ramp")
    }
}
