//! Composite vesicles by Newton alone: a solid cap (Φ, β, ν, several t̄) from its
//! flat-cap start to given reduced volumes, and the zero-pressure state v̄* of each t̄.
//!
//! How the states are reached (measured at level 3, Φ = 0.15, β = 1):
//! - v̄ = 0.95, near the flat cap's own v̄ ≈ 0.94: one minimizing solve from the flat
//!   cap ([`Mode::Minimize`] leaves the saddles it meets along negative curvature).
//! - Other v̄: a natural-parameter sweep from the v̄ = 0.95 state in steps of at most
//!   `SWEEP_STEP`, each solve warm-started at the previous equilibrium in the
//!   stationary mode, so the sweep follows the branch of the v̄ = 0.95 state (n_neg
//!   tells its stability) instead of wandering off to another minimum. The direct
//!   solve from the flat cap to v̄ = 0.85 at t̄ = 0.1 wanders for 600 iterations
//!   without converging (the minimizer descends through a landscape of folds the
//!   level-3 mesh barely resolves, with the inertia shift growing to 1e5 d̄); warm
//!   starts keep every solve within its quadratic basin.
//! - v̄*, where P̄ (and γ̄) change sign: the sweep goes up in v̄ from 0.95 until P̄
//!   changes sign, then the regula falsi (Illinois) on P̄(v̄) between the bracketing states
//!   (warm-started at the nearer one) until |P̄| < `PRESSURE_TOLERANCE` = 1e-2 (why not
//!   smaller: see the constant).
//!
//! Reported per state: Ē, E_bend, E_strain, γ̄, γ̃, P̄, the solid's area against its
//! reference (the solid is nearly inextensible for small t̄: must stay within 1%,
//! or, for a soft solid, match the linear-elastic areal strain 2γ(1−ν)/Y to 15%),
//! n_neg (the physical count of [`vesicle::stability`]: negative eigenvalues of the
//! constrained Hessian on normal fluid displacements), iterations and wall time.

use super::{Section, StudyError};
use std::convert::Infallible;
use std::fmt::Write;
use std::time::Instant;
use vesicle::error::Result;
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, Vesicle};
use vesicle::model::{State, Targets};
use vesicle::numerics::roots::{illinois, Bracketed, Outcome};
use vesicle::solve::march::{
    march, Anchoring, Attempt, Control, Course, End, Policy, Reached, Steps, Taken,
};
use vesicle::solve::newton::{Equilibrium, Mode, NewtonSettings, NewtonSolver};

/// Largest v̄ change of one warm-started solve of the sweep.
const SWEEP_STEP: f64 = 0.02;
/// |P̄| at which the zero-pressure search stops. Not smaller: at a fixed v̄ the
/// converged P̄ depends on the start at the 1e-3 level (measured at t̄ = 1e-2,
/// v̄ = 0.98264: +5e-5 warm-started from above, −1.3e-3 from below), because the
/// fluid's tangential mesh distribution, which the stabilization fixes only up to
/// its anchor, differs; below that the regula falsi chases noise.
const PRESSURE_TOLERANCE: f64 = 1e-2;
/// Reduced volumes the upward search for v̄* may visit.
const VBAR_STAR_MAX: f64 = 0.999;

/// The composite of the studies: a solid cap of Φ = 0.15 with β = 1, ν = 1/3, at
/// reduced thickness `tbar`.
pub(super) fn cap_parameters(tbar: f64) -> Parameters {
    Parameters {
        solid_fraction: Some(0.15),
        tbar,
        beta: 1.0,
        ..Parameters::default()
    }
}

/// One converged state of the study.
pub(super) struct Row {
    vbar: f64,
    pub(super) eq: Equilibrium,
    /// Of the solve alone (for a march: of all its solves).
    pub(super) wall_s: f64,
}

/// The solver of one vesicle and the states it has reached, for warm starts.
pub(super) struct Sweep<'a> {
    vesicle: &'a Vesicle,
    solver: NewtonSolver<'a>,
}

impl<'a> Sweep<'a> {
    /// The default (minimizing) solver of `vesicle`.
    pub(super) fn new(vesicle: &'a Vesicle) -> Result<Self> {
        Ok(Sweep {
            vesicle,
            solver: NewtonSolver::new(vesicle, NewtonSettings::default())?,
        })
    }
    /// A solve from the flat cap (`None`) or warm-started at an equilibrium with its
    /// final stabilization restored ([`NewtonSolver::restart`]): a fresh anchor at a
    /// thin solid's state starts with the fluid's tangential force unbalanced (24% of
    /// the force scale at t̄ = 1e-3, v̄ = 0.95), and the first solves of a sweep from
    /// there failed even at steps of 8e-5 in v̄. The mode is set by the caller
    /// (minimizing from the flat cap, stationary along sweeps).
    pub(super) fn solve(
        &mut self,
        from: Option<&Equilibrium>,
        vbar: f64,
    ) -> std::result::Result<Row, StudyError> {
        let t = Instant::now();
        let targets = Targets::at(self.vesicle, vbar);
        let result = match from {
            Some(eq) => self.solver.restart(eq.state.clone(), &eq.anchor, targets),
            None => {
                let start = self.solver.start_at(&self.vesicle.mesh.vertices);
                self.solver.solve(start, targets)
            }
        };
        Ok(Row {
            vbar,
            eq: result?,
            wall_s: t.elapsed().as_secs_f64(),
        })
    }
    /// A solve from `start` (e.g. a coarser level's equilibrium, subdivided) with a
    /// fresh anchor at it.
    pub(super) fn solve_from(
        &mut self,
        start: State,
        vbar: f64,
    ) -> std::result::Result<Row, StudyError> {
        let t = Instant::now();
        let eq = self.solver.solve(start, Targets::at(self.vesicle, vbar))?;
        Ok(Row {
            vbar,
            eq,
            wall_s: t.elapsed().as_secs_f64(),
        })
    }
    /// From `from` towards `target` by warm-started stationary solves
    /// ([`vesicle::solve::march`]), with the step adapted to the work of the last
    /// solve (halved after a failure or a solve of more than `SLOW_SOLVE` iterations,
    /// which on these branches means it left the quadratic basin and may have jumped
    /// to another branch; grown by 1.5 after a fast one, up to [`SWEEP_STEP`]). Stops
    /// at `target` or at the first state for which `until` holds; returns that state
    /// and the one before it.
    ///
    /// The last resort, where the stationary restart fails even at the smallest step
    /// (below `MIN_STEP`; measured at level 3, Φ = 0.15: t̄ = 0.1 at v̄ = 0.915 and
    /// t̄ = 1e-3 at 0.938, likely a fold of the branch followed): a minimizing solve
    /// with a fresh anchor at the previous state, which goes on to the stable state as
    /// the inflation study does (a plain minimizing CLI sweep passes that range at
    /// t̄ = 0.1 in 37-47 iterations per state). Only there, so that every march that
    /// succeeded before follows the same states.
    fn march(
        &mut self,
        from: &Row,
        target: f64,
        until: impl Fn(&Reached) -> bool,
    ) -> std::result::Result<(Row, Row), StudyError> {
        const SLOW_SOLVE: usize = 60;
        const MIN_STEP: f64 = 1e-4;
        self.solver.settings.mode = Mode::Stationary;
        let t = Instant::now();
        let policy = Policy {
            attempts: vec![Attempt::new(Anchoring::Kept, None)],
            slow: Some(SLOW_SOLVE),
            last_resort: Some(Attempt::new(Anchoring::Fresh, Some(Mode::Minimize))),
        };
        // A step below MIN_STEP is the smallest (s/2 < MIN_STEP/2).
        let steps = Steps {
            end: End::At(target),
            first: SWEEP_STEP,
            min: 0.5 * MIN_STEP,
            rule: Box::new(|taken: &Taken| {
                if !taken.last_resort && taken.iterations < SLOW_SOLVE / 4 {
                    (1.5 * taken.step).min(SWEEP_STEP)
                } else {
                    taken.step
                }
            }),
        };
        let from = Reached {
            vbar: from.vbar,
            eq: from.eq.clone(),
        };
        let marched = march(
            &mut self.solver,
            Course::Stepped { from, steps },
            &policy,
            |reached| {
                Ok::<_, Infallible>(match until(reached) {
                    true => Control::Stop,
                    false => Control::Continue,
                })
            },
        )
        .map_err(StudyError::from)?;
        let row = |r: Reached, wall_s| Row {
            vbar: r.vbar,
            eq: r.eq,
            wall_s,
        };
        // A march that starts at its target has taken no step: the start is both.
        let last = marched
            .last
            .expect("a stepped march ends at an equilibrium");
        let previous = marched.previous.unwrap_or_else(|| last.clone());
        Ok((row(previous, 0.0), row(last, t.elapsed().as_secs_f64())))
    }
    fn pressure(&self, eq: &Equilibrium) -> f64 {
        self.vesicle.reduced.pressure(eq.state.pressure)
    }
    /// v̄* by the upward march and the root search of the module doc.
    fn zero_pressure(&mut self, from: &Row) -> std::result::Result<Row, StudyError> {
        const SOLVES: usize = 30;
        let t = Instant::now();
        let reduced = self.vesicle.reduced;
        let sign = self.pressure(&from.eq).signum();
        let (lo, hi) = self.march(from, VBAR_STAR_MAX, |r| {
            reduced.pressure(r.eq.state.pressure).signum() != sign
        })?;
        if self.pressure(&hi.eq).signum() == sign {
            return Err(StudyError::NoPressureRoot(VBAR_STAR_MAX));
        }
        // The Illinois variant of regula falsi (vesicle::numerics::roots): P̄(v̄) is
        // strongly convex here (−0.57 at v̄ = 0.98, +21 at 0.99 for t̄ = 1e-2: the
        // solid starts to stretch), so the plain method keeps one end and crawls
        // (measured: |P̄| still 2.5e-4 after 30 solves). Each solve is warm-started at
        // the nearer end of the bracket.
        let (p_lo, p_hi) = (self.pressure(&lo.eq), self.pressure(&hi.eq));
        let search = illinois(
            Bracket(lo, p_lo),
            Bracket(hi, p_hi),
            SOLVES,
            |v, lo, hi| {
                let nearer = if (v - lo.0.vbar).abs() < (hi.0.vbar - v).abs() {
                    lo
                } else {
                    hi
                };
                let row = self.solve(Some(&nearer.0.eq), v)?;
                let p = self.pressure(&row.eq);
                Ok::<_, StudyError>(Bracket(row, p))
            },
            |c| c.1.signum() == p_lo.signum(),
            |lo, hi| lo.1.abs().min(hi.1.abs()) < PRESSURE_TOLERANCE,
            |_, _| 0.0,
        );
        match search.outcome {
            Outcome::Converged => {
                let best = if search.lo.1.abs() <= search.hi.1.abs() {
                    search.lo
                } else {
                    search.hi
                };
                let mut row = best.0;
                row.wall_s = t.elapsed().as_secs_f64();
                Ok(row)
            }
            Outcome::Exhausted => Err(StudyError::PressureRootNotReached {
                tolerance: PRESSURE_TOLERANCE,
                solves: SOLVES,
            }),
            Outcome::Failed(why) => Err(why),
        }
    }
}

/// A state of the root search on P̄(v̄) with its P̄.
struct Bracket(Row, f64);

impl Bracketed for Bracket {
    fn abscissa(&self) -> f64 {
        self.0.vbar
    }
    fn value(&self) -> f64 {
        self.1
    }
}

/// The composite table: t̄ × v̄ at one mesh level, plus v̄* per t̄.
pub fn composite_states(level: u32, tbars: &[f64], vbars: &[f64]) -> Result<Section> {
    let t0 = Instant::now();
    let mut md = String::new();
    writeln!(md, "| t̄ | v̄ | Ē | E_bend | E_strain | γ̄ | γ̃ | P̄ | A_s/A_s0 − 1 | 2γ(1−ν)/Y | n_neg | iterations | wall (s) |").ok();
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|").ok();
    let mut passed = true;
    let sphere = icosphere(level)?;
    for &tbar in tbars {
        let parameters = cap_parameters(tbar);
        let vesicle = Vesicle::new(&sphere, parameters)?;
        let solid_reference = vesicle.solid.as_ref().map_or(1.0, |s| s.reference_area);
        let mut sweep = Sweep::new(&vesicle)?;
        let mut line = |label: String, result: std::result::Result<Row, StudyError>| match result {
            Ok(row) => {
                let r = vesicle.reduced;
                let e = &row.eq.energies;
                let gamma = r.tension(row.eq.state.tension);
                let area_error = e.solid_area / solid_reference - 1.0;
                // A soft solid (t̄ = 0.1: Y = 100 B_f/R²) is squeezed measurably by
                // the negative tension; it must then match linear elasticity (the
                // isotropic areal strain 2γ(1 − ν)/Y) instead of the 1% bound.
                let elastic = 2.0 * row.eq.state.tension * (1.0 - parameters.poisson)
                    / vesicle.young_modulus();
                if area_error.abs() > 1e-2 && (area_error - elastic).abs() > 0.15 * elastic.abs() {
                    passed = false;
                }
                writeln!(
                    md,
                    "| {tbar:.0e} | {label} | {:.6} | {:.6} | {:.3e} | {gamma:.4} | {:.3e} | {:.4} | {area_error:+.1e} | {elastic:+.1e} | {} | {} | {:.1} |",
                    r.energy(e.bending + e.strain),
                    r.energy(e.bending),
                    r.energy(e.strain),
                    parameters.strain_tension(gamma).unwrap_or(f64::NAN),
                    r.pressure(row.eq.state.pressure),
                    row.eq.n_neg,
                    row.eq.iterations(),
                    row.wall_s
                )
                .ok();
                Some(row)
            }
            Err(why) => {
                passed = false;
                writeln!(
                    md,
                    "| {tbar:.0e} | {label} | failed: {why} | | | | | | | | | | |"
                )
                .ok();
                None
            }
        };
        let Some(anchor) = line("0.95".into(), sweep.solve(None, 0.95)) else {
            continue;
        };
        for &vbar in vbars.iter().filter(|&&v| v != 0.95) {
            line(
                format!("{vbar}"),
                sweep.march(&anchor, vbar, |_| false).map(|(_, row)| row),
            );
        }
        let star = sweep.zero_pressure(&anchor);
        let label = star
            .as_ref()
            .map_or("v̄*".to_string(), |row| format!("v̄* = {:.5}", row.vbar));
        line(label, star);
    }
    Ok(Section {
        name: "composite-states",
        passed,
        markdown: md,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
