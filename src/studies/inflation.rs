//! Inflation of a composite vesicle through its stable states, the protocol of the
//! paper's Surface Evolver runs: at each reduced volume the energy is minimized from
//! the previous state, and every state is measured by [`vesicle::analysis`]. Two of the
//! paper's results are read off the sequence: the pattern sequence roll → edge-fold →
//! polygonal-fold → crumple → wrinkle → cap with Ē, E_bend, E_strain and ⟨|K|⟩R²
//! against v̄ (its Fig. 4B–C), and the far-from-threshold (FFT) law of the wrinkle
//! zone,
//!
//! ```text
//! L/W = 1 − (γ̃/γ̃_c)^{1/5},   γ̃ = γ/(YΦ) = t̄²γ̄/(βΦ),   γ̃_c = 0.4,
//! ```
//!
//! with W the solid's reference radius and L the radial length of its wrinkled annulus
//! (measured as in [`vesicle::analysis::deflection`]: the slope threshold there is fixed
//! by the definitions, not by this law).
//!
//! # Protocol
//!
//! 1. The flat cap on icosphere level [`START_LEVEL`] (642 control points) at
//!    v̄ = [`START_VBAR`], one minimizing solve (tolerance 1e-10). Thin solids do not
//!    converge from their own flat cap on finer nets (validation/THIN.md), so
//!    finer levels are reached by refinement: the vesicle and its equilibrium
//!    Loop-subdivided ([`Vesicle::refined`]), solved again on the finer net.
//! 2. Deflation on the final level to [`DEFLATED_VBAR`] by minimizing solves in steps
//!    of [`DEFLATION_STEP`] (discarded: they only lead to the start of the inflation).
//! 3. Inflation from there: minimizing solves, each started from the previous
//!    equilibrium with a fresh stabilization anchor (what `vesicle solve --vbar
//!    V1,V2,…` does), until γ̃ ≥ [`GAMMA_END`] or v̄ would pass
//!    [`vesicle::model::VBAR_MAX_SOLID`]. A minimizer keeps the local minimum it is in
//!    until that loses stability, then falls to another one: the states are the
//!    inflation branch with its hysteresis, as in the paper.
//!
//! # The step in v̄
//!
//! v̄ is a poor parameter above v̄*: γ̃ grows by decades within δv̄ ≈ 3e-2 at Φ = 0.15
//! and ≈ 1e-3 at Φ = 0.03, and the solid's stretch carries v̄ above 1 (measured on
//! level 4, Φ = 0.15, t̄ = 1e-3: γ̃ = 0.095 at v̄ = 1, 0.40 at v̄ = 1.016). So the
//! step is [`PATTERN_STEP`] while γ̄ < [`TENSION_FLOOR`] (rolls and folds, where the
//! shape and not the tension changes; within 2·[`PATTERN_STEP`] of v̄ = 1 it halves
//! the distance to 1, [`approach_step`]), and above it the step that raises log₁₀γ̃ by
//! [`LOG_GAMMA_STEP`] at the rate of the last two states ([`next_step`]), clamped to
//! [[`MIN_STEP`], [`PATTERN_STEP`]]. A failed solve halves the step and is retried
//! from the last state; the inflation stops, with its reason, below [`MIN_STEP`].
//!
//! Why not `vesicle trace`: its arclength weighs the multipliers linearly
//! (`ε(R²/B_f)²` on γ, module doc of [`vesicle::solve::trace`]), so a step has
//! a fixed size in γ̄. Measured (level 4, Φ = 0.15, t̄ = 1e-3, from the polygonal fold
//! at γ̄ = 206): 4.5 in γ̄ per step at ds_max = 1, where γ̃ = 0.4 needs γ̄ = 6e4; with
//! ds_max = 50 the corrector failed at every ds down to 1e-5 at γ̄ = 618 (v̄ =
//! 0.98938), where the minimizer passes from the polygonal fold to a crumpled state
//! between v̄ = 0.993 and 0.994: the fold branch ends there, subcritically.
//!
//! # Resolution
//!
//! Reported with each case: h/W, the mean control-edge length on the solid over its
//! radius (the resolution of L/W: a zone end cannot be placed better than an element),
//! and the number of rim control vertices n_rim; the wrinkle number the net can carry
//! is about n_rim/3 (the paper's mesh saturated at ⟨m⟩ ≈ 215√Φ with about 700√Φ rim
//! vertices, a ratio of 3.3).

use super::{create_parent, embed_figure, Section, StudyError};
use rayon::prelude::*;
use std::convert::Infallible;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use vesicle::analysis::{analyze, ShapeClass};
use vesicle::error::Result;
use vesicle::io::run_file::{RunHeader, RunMesh, RunWriter, StateRecord};
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, SurfaceSampler, Vesicle, VBAR_MAX_SOLID};
use vesicle::model::{ReducedScalars, State, Targets};
use vesicle::render::canvas::MarkerShape;
use vesicle::render::plot::{Figure, Scale, Series};
use vesicle::solve::march::{
    march, Anchoring, Attempt, Control, Course, End, Ended, MarchError, Policy, Reached, Steps,
    Taken,
};
use vesicle::solve::newton::{Equilibrium, NewtonSettings, NewtonSolver};

/// The net of the flat-cap start (protocol).
pub const START_LEVEL: u32 = 3;
/// The v̄ of the flat-cap solve (near the flat cap's own v̄ ≈ 0.94).
pub const START_VBAR: f64 = 0.95;
/// Where the inflation starts.
pub const DEFLATED_VBAR: f64 = 0.9;
/// Step of the deflation to [`DEFLATED_VBAR`].
pub const DEFLATION_STEP: f64 = 0.01;
/// Largest step in v̄ of the inflation.
pub const PATTERN_STEP: f64 = 0.0025;
/// Smallest step in v̄ before the inflation gives up.
pub const MIN_STEP: f64 = 1e-6;
/// The smallest step of [`approach_step`].
pub const APPROACH_MIN_STEP: f64 = 2e-5;
/// γ̄ above which the step follows log γ̃ (γ̃ ∝ γ̄ along one inflation). In bending
/// units, so that it lies below the steep rise at every Φ: at Φ = 0.03 the whole
/// inflated regime lies within 3e-3 of v̄ = 1, and a floor of γ̃ = 1e-4 (γ̄ = 3 there)
/// let one pattern step jump from γ̃ < 1e-4 to 0.074.
pub const TENSION_FLOOR: f64 = 1.0;
/// The rise of log₁₀ γ̃ per step above [`TENSION_FLOOR`].
pub const LOG_GAMMA_STEP: f64 = 0.1;
/// γ̃ at which the inflation ends (past the cap threshold 0.4).
pub const GAMMA_END: f64 = 0.6;
/// The FFT law's threshold γ̃_c.
pub const GAMMA_C: f64 = 0.4;
/// The γ̃ range over which the law is compared (the issue's and the paper's Fig. 5A).
pub const LAW_RANGE: (f64, f64) = (1e-3, GAMMA_C);
/// The γ̃ range over which it must hold: from the crumple → wrinkle threshold the
/// paper finds independent of t̄ and Φ (≈ 1e-2) to γ̃_c. Below it a solid as thick as
/// t̄ = 1e-3 is still folded, nearly isometric (the fold → crumple threshold scales as
/// t̄², and the paper's points below 1e-2 are of t̄ = 3.7e-4 and 1.2e-4), and the FFT
/// picture of a stretched sheet whose hoop compression is relaxed by wrinkles does not
/// apply to a fold.
pub const FFT_RANGE: (f64, f64) = (1e-2, GAMMA_C);
/// Halvings of a failing deflation step before the start is given up.
const MARCH_HALVINGS: i32 = 4;
/// Most inflation states of one case.
const MAX_STATES: usize = 150;

/// One inflation: a solid fraction and thickness (β = 1, ν = 1/3) on an icosphere level.
#[derive(Clone, Copy, Debug)]
pub struct InflationCase {
    pub phi: f64,
    pub tbar: f64,
    pub level: u32,
}

impl InflationCase {
    fn parameters(&self) -> Parameters {
        Parameters {
            solid_fraction: Some(self.phi),
            tbar: self.tbar,
            beta: 1.0,
            ..Parameters::default()
        }
    }
}

/// The Newton tolerance of a level and thickness: above the round-off floor of thin
/// solids (solve::newton::FLOOR_BAND), measured at 1.1e-10 on level 4 and about 1e-9
/// on level 5 at t̄ = 1e-3, growing about as 1/t̄² (1.9e-9 at t̄ = 3e-4, level 4).
pub fn tolerance_of(level: u32, tbar: f64) -> f64 {
    let base = match level {
        0..=3 => 1e-10,
        4 => 1e-9,
        _ => 1e-8,
    };
    base * (1e-3 / tbar).powi(2).max(1.0)
}

/// One state of the inflation, reduced (energies by 8πB_f).
#[derive(Clone, Debug, serde::Serialize)]
pub struct InflatedState {
    pub vbar: f64,
    /// γ̄ and γ̃.
    pub tension: f64,
    pub strain_tension: f64,
    pub energy: f64,
    pub bending: f64,
    pub strain: f64,
    /// ⟨|K|⟩R² over the solid.
    pub mean_abs_k: f64,
    pub class: ShapeClass,
    pub margin: f64,
    /// L/W, ⟨m⟩ and the crumple count of the analysis.
    pub wrinkle_length: f64,
    pub wrinkle_number: Option<f64>,
    pub crumples: usize,
    pub n_neg: usize,
    pub iterations: usize,
    pub wall_s: f64,
}

impl InflatedState {
    /// L/W of the FFT law at this state's γ̃ (0 above γ̃_c).
    pub fn law(&self) -> f64 {
        fft_wrinkle_length(self.strain_tension)
    }
}

/// L/W = 1 − (γ̃/γ̃_c)^{1/5}, 0 at and above γ̃_c (module doc).
pub fn fft_wrinkle_length(strain_tension: f64) -> f64 {
    if strain_tension <= 0.0 {
        return 1.0;
    }
    (1.0 - (strain_tension / GAMMA_C).powf(0.2)).max(0.0)
}

/// A case's inflation and what bounds its resolution.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Inflation {
    pub phi: f64,
    pub tbar: f64,
    pub level: u32,
    pub vertices: usize,
    /// h/W and n_rim (module doc).
    pub h_over_w: f64,
    pub rim_vertices: usize,
    pub states: Vec<InflatedState>,
    /// Why the inflation ended before [`GAMMA_END`], if it did.
    #[serde(serialize_with = "as_text")]
    pub stopped: Option<StudyError>,
    /// Wall time of the start (flat cap, refinements, deflation).
    pub start_s: f64,
    pub run_file: Option<PathBuf>,
}

/// The step below the tension floor: [`PATTERN_STEP`], and within it of v̄ = 1 half the
/// distance to 1 (down to [`APPROACH_MIN_STEP`]). Small solids have their whole
/// inflated regime just below and above 1: measured (level 4, Φ = 0.03, t̄ = 1e-3),
/// γ̃ went from −7.9e-5 at v̄ = 0.9975 to 0.074 at v̄ = 1 in one pattern step, and the
/// wrinkle regime between was never sampled.
pub fn approach_step(vbar: f64) -> f64 {
    if vbar < 1.0 {
        PATTERN_STEP.min((0.5 * (1.0 - vbar)).max(APPROACH_MIN_STEP))
    } else {
        APPROACH_MIN_STEP
    }
}

/// The step rule of the module doc, from the last two states (v̄, γ̄).
pub fn next_step(previous: Option<(f64, f64)>, last: (f64, f64)) -> f64 {
    let (v1, g1) = last;
    let Some((v0, g0)) = previous else {
        return approach_step(last.0);
    };
    if g1 < TENSION_FLOOR || g1 <= g0 || v1 <= v0 {
        return approach_step(v1);
    }
    // d ln γ/dv̄ at the last state from the secant of γ itself (not of ln γ, so that a
    // previous state of negative tension still counts; for a tension growing faster
    // than linearly this overestimates the rate, erring on the small step).
    let rate = (g1 - g0) / (v1 - v0) / g1;
    (LOG_GAMMA_STEP * std::f64::consts::LN_10 / rate).clamp(MIN_STEP, PATTERN_STEP)
}

/// The solver of one level and the vesicle it solves.
struct Level<'a> {
    vesicle: &'a Vesicle,
    solver: NewtonSolver<'a>,
}

impl<'a> Level<'a> {
    fn new(vesicle: &'a Vesicle, level: u32) -> Result<Self> {
        let settings = NewtonSettings {
            tolerance: tolerance_of(level, vesicle.parameters().tbar),
            ..NewtonSettings::default()
        };
        Ok(Level {
            vesicle,
            solver: NewtonSolver::new(vesicle, settings)?,
        })
    }
    /// A minimizing solve at `vbar` from `start` with a fresh anchor there.
    fn solve(&mut self, start: State, vbar: f64) -> std::result::Result<Equilibrium, StudyError> {
        let targets = Targets::at(self.vesicle, vbar);
        Ok(self.solver.solve(start, targets)?)
    }
    /// One step of a sweep from the previous state: the minimizing solve, and if that
    /// fails, a restart with the previous state's stabilization kept
    /// ([`NewtonSolver::restart`]). Measured: the level-3 composite Φ = 0.15,
    /// t̄ = 1e-3 deflated from v̄ = 0.95 to 0.94 by the minimizer alone did not
    /// converge in 300 iterations (relative residual 0.98); a fresh anchor at a thin
    /// solid's state starts with the fluid's tangential force unbalanced (module doc
    /// of the composite study, src/studies/composite.rs).
    fn policy() -> Policy {
        Policy {
            attempts: vec![
                Attempt::new(Anchoring::Fresh, None),
                Attempt::new(Anchoring::Kept, None),
            ],
            slow: None,
            last_resort: None,
        }
    }
    /// From `from` to `target` in steps of at most `max_step`, each halved on failure
    /// down to `max_step`/2^[`MARCH_HALVINGS`] (a failed step costs two solves' budgets),
    /// and doubled after a success up to `max_step`.
    fn march(
        &mut self,
        from: Equilibrium,
        from_vbar: f64,
        target: f64,
        max_step: f64,
    ) -> std::result::Result<Equilibrium, StudyError> {
        let min_step = max_step / 2f64.powi(MARCH_HALVINGS);
        let from = Reached {
            vbar: from_vbar,
            eq: from,
        };
        let steps = Steps::growing(End::At(target), max_step, min_step, 2.0);
        let marched = march(
            &mut self.solver,
            Course::Stepped { from, steps },
            &Self::policy(),
            |_| Ok::<_, Infallible>(Control::Continue),
        )
        .map_err(StudyError::from)?;
        Ok(marched
            .last
            .expect("a stepped march ends at an equilibrium")
            .eq)
    }
}

/// An optional failure as its text (for the serialized outcome).
fn as_text<S: serde::Serializer>(
    why: &Option<StudyError>,
    serializer: S,
) -> std::result::Result<S::Ok, S::Error> {
    match why {
        Some(why) => serializer.collect_str(why),
        None => serializer.serialize_none(),
    }
}

/// Mean control-edge length of the solid's reference over W, and the rim's control
/// vertices (those of both a solid and a fluid face).
fn resolution(vesicle: &Vesicle) -> (f64, usize) {
    let Some(solid) = vesicle.solid.as_ref() else {
        return (f64::NAN, 0);
    };
    let x = &solid.reference_points;
    let (mut sum, mut n) = (0.0, 0usize);
    let nv = vesicle.n_vertices();
    let (mut on_solid, mut on_fluid) = (vec![false; nv], vec![false; nv]);
    for (f, face) in vesicle.mesh.faces.iter().enumerate() {
        let is_solid = solid.is_solid[f];
        for k in 0..3 {
            let (a, b) = (face[k] as usize, face[(k + 1) % 3] as usize);
            if is_solid {
                sum += (x[a] - x[b]).norm();
                n += 1;
                on_solid[a] = true;
            } else {
                on_fluid[a] = true;
            }
        }
    }
    let w = (solid.reference_area / std::f64::consts::PI).sqrt();
    let rim = (0..nv).filter(|&i| on_solid[i] && on_fluid[i]).count();
    (sum / n.max(1) as f64 / w, rim)
}

/// Writes inflation states to a run file as they finish.
struct Recorder {
    writer: RunWriter,
    sampler: SurfaceSampler,
}

impl Recorder {
    fn new(path: &Path, vesicle: &Vesicle, level: u32, start: &State) -> Result<Self> {
        let input = icosphere(START_LEVEL)?;
        let header = RunHeader::new(
            vesicle,
            format!("icosphere-{START_LEVEL}"),
            "flat-cap".into(),
            None,
            tolerance_of(level, vesicle.parameters().tbar),
            NewtonSettings::default().max_iterations,
        );
        let sampler = SurfaceSampler::new(vesicle)?;
        let mesh = RunMesh::new(&input, vesicle, &sampler);
        create_parent(path)?;
        Ok(Recorder {
            writer: RunWriter::create(path, &header, &mesh, start, true)?,
            sampler,
        })
    }
    fn record(&mut self, vesicle: &Vesicle, eq: &Equilibrium, vbar: f64) -> Result<()> {
        let record = StateRecord::new(vesicle, &self.sampler, eq, vbar)?;
        self.writer.append_state(&record)?;
        Ok(())
    }
}

/// The measured state of an equilibrium.
fn measured(vesicle: &Vesicle, eq: &Equilibrium, wall_s: f64) -> Result<InflatedState> {
    let a = analyze(vesicle, &eq.state.x)?;
    let s = ReducedScalars::of(vesicle, &eq.energies, &eq.state);
    Ok(InflatedState {
        vbar: s.vbar,
        tension: s.tension,
        strain_tension: s.strain_tension.unwrap_or(0.0),
        energy: s.energy,
        bending: s.bending,
        strain: s.strain,
        mean_abs_k: a.curvature.mean_abs_k,
        class: a.classification.class,
        margin: a.classification.margin,
        wrinkle_length: a.deflection.wrinkle_length,
        wrinkle_number: a.deflection.wrinkle_number,
        crumples: a.crumples.count,
        n_neg: eq.n_neg,
        iterations: eq.iterations(),
        wall_s,
    })
}

/// Runs the protocol of the module doc for `case`, writing every inflation state to
/// `run_file` if given (flushed as it finishes). A failed start is an error; a failed
/// inflation step ends the inflation with its reason in [`Inflation::stopped`].
pub fn inflate(case: InflationCase, run_file: Option<&Path>) -> Result<Inflation> {
    let t0 = Instant::now();
    let mut vesicle = Vesicle::new(&icosphere(START_LEVEL)?, case.parameters())?;
    let started = {
        let mut level = Level::new(&vesicle, START_LEVEL)?;
        let start = level.solver.start_at(&vesicle.mesh.vertices);
        level.solve(start, START_VBAR)
    };
    let mut started =
        started.map_err(|why| why.in_stage(format!("flat-cap start on level {START_LEVEL}")));
    for l in START_LEVEL + 1..=case.level {
        let (finer, start) = match &started {
            Ok(eq) => {
                let (finer, start) = vesicle.refined_with(&eq.state)?;
                (finer, Some(start))
            }
            Err(_) => (vesicle.refined()?, None),
        };
        vesicle = finer;
        if let Some(start) = start {
            started = Level::new(&vesicle, l)?
                .solve(start, START_VBAR)
                .map_err(|why| why.in_stage(format!("refined start on level {l}")));
        }
    }
    let mut level = Level::new(&vesicle, case.level.max(START_LEVEL))?;
    let started = started.and_then(|eq| {
        level
            .march(eq, START_VBAR, DEFLATED_VBAR, DEFLATION_STEP)
            .map_err(|why| why.in_stage(format!("deflation to v̄ = {DEFLATED_VBAR}")))
    });
    let (h_over_w, rim_vertices) = resolution(&vesicle);
    let mut outcome = Inflation {
        phi: case.phi,
        tbar: case.tbar,
        level: case.level,
        vertices: vesicle.n_vertices(),
        h_over_w,
        rim_vertices,
        states: Vec::new(),
        stopped: None,
        start_s: t0.elapsed().as_secs_f64(),
        run_file: None,
    };
    let eq = match started {
        Ok(eq) => eq,
        Err(why) => {
            log::warn!(
                "inflation Φ = {}, t̄ = {}: no start: {why}",
                case.phi,
                case.tbar
            );
            outcome.stopped = Some(why);
            return Ok(outcome);
        }
    };
    let mut recorder = run_file
        .map(|p| Recorder::new(p, &vesicle, case.level, &eq.state))
        .transpose()?;
    let mut states = vec![measured(&vesicle, &eq, 0.0)?];
    if let Some(r) = recorder.as_mut() {
        r.record(&vesicle, &eq, DEFLATED_VBAR)?;
    }
    // The step rule of the module doc from the last two states, at most twice the
    // last step (so that the step regrows gradually after a failure halved it); the
    // march stops short of VBAR_MAX_SOLID, at γ̃ ≥ GAMMA_END and at MAX_STATES.
    let reduced = vesicle.reduced;
    let point = |r: &Reached| {
        (
            reduced.volume(r.eq.energies.volume),
            reduced.tension(r.eq.state.tension),
        )
    };
    let steps = Steps {
        end: End::Within(VBAR_MAX_SOLID),
        first: PATTERN_STEP,
        min: MIN_STEP,
        rule: Box::new(|taken: &Taken| {
            next_step(taken.previous.map(point), point(taken.last)).min(2.0 * taken.step)
        }),
    };
    let from = Reached {
        vbar: DEFLATED_VBAR,
        eq,
    };
    let mut t = Instant::now();
    let marched = march(
        &mut level.solver,
        Course::Stepped { from, steps },
        &Level::policy(),
        |reached| {
            let state = measured(&vesicle, &reached.eq, t.elapsed().as_secs_f64())?;
            // Progress of a long study (one line per state).
            log::info!(
                "inflation Φ = {}, t̄ = {:e}: v̄ = {:.6}  γ̃ = {:.3e}  {}  L/W = {:.3}  ({} iterations, {:.1} s)",
                case.phi,
                case.tbar,
                state.vbar,
                state.strain_tension,
                state.class.name(),
                state.wrinkle_length,
                state.iterations,
                state.wall_s
            );
            let end = state.strain_tension >= GAMMA_END;
            states.push(state);
            if let Some(r) = recorder.as_mut() {
                r.record(&vesicle, &reached.eq, reached.vbar)?;
            }
            t = Instant::now();
            Ok(match end || states.len() >= MAX_STATES {
                true => Control::Stop,
                false => Control::Continue,
            })
        },
    );
    let mut stopped = match marched {
        Ok(m) if m.ended == Ended::Bound => Some(StudyError::VolumeBound(VBAR_MAX_SOLID)),
        Ok(_) => None,
        Err(MarchError::Step(failure)) => Some(StudyError::March(failure)),
        Err(MarchError::Observer(e)) => return Err(e),
    };
    if states.len() >= MAX_STATES {
        stopped = Some(StudyError::StateLimit(MAX_STATES));
    }
    if let Some(r) = recorder {
        r.writer.finish()?;
    }
    outcome.states = states;
    outcome.stopped = stopped;
    outcome.run_file = run_file.map(Path::to_path_buf);
    Ok(outcome)
}

/// The FFT comparison of one inflation: states with γ̃ in a range, the RMS and
/// largest |L/W − law|, and whether the RMS is within the resolution h/W.
#[derive(Clone, Copy, Debug)]
pub struct LawDeviation {
    pub states: usize,
    pub rms: f64,
    pub max: f64,
    pub passed: bool,
}

impl Inflation {
    /// The deviation over the states with γ̃ in `range`.
    pub fn law_deviation(&self, range: (f64, f64)) -> LawDeviation {
        let d: Vec<f64> = self
            .states
            .iter()
            .filter(|s| s.strain_tension >= range.0 && s.strain_tension <= range.1)
            .map(|s| s.wrinkle_length - s.law())
            .collect();
        let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt();
        let max = d.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        LawDeviation {
            states: d.len(),
            rms,
            max,
            passed: !d.is_empty() && rms <= self.h_over_w,
        }
    }

    /// The classes in order of inflation, each with the v̄ and γ̃ of its first and
    /// last state (runs of one class).
    pub fn sequence(&self) -> Vec<(ShapeClass, [&InflatedState; 2])> {
        let mut out: Vec<(ShapeClass, [&InflatedState; 2])> = Vec::new();
        for s in &self.states {
            match out.last_mut() {
                Some((c, ends)) if *c == s.class => ends[1] = s,
                _ => out.push((s.class, [s, s])),
            }
        }
        out
    }

    /// γ̃ of the first state with L/W below h/W after the last state above it: where
    /// the wrinkles vanish on this net (`None` if they never do).
    pub fn wrinkles_vanish_at(&self) -> Option<f64> {
        let last_wrinkled = self
            .states
            .iter()
            .rposition(|s| s.wrinkle_length >= self.h_over_w)?;
        self.states.get(last_wrinkled + 1).map(|s| s.strain_tension)
    }

    fn label(&self) -> String {
        format!(
            "Φ = {}, t̄ = {:e}, level {}",
            self.phi, self.tbar, self.level
        )
    }
}

fn states_table(md: &mut String, inf: &Inflation) {
    writeln!(
        md,
        "**{}** ({} control points; start {:.0} s; h/W = {:.3}, n_rim = {}{}).\n",
        inf.label(),
        inf.vertices,
        inf.start_s,
        inf.h_over_w,
        inf.rim_vertices,
        inf.run_file
            .as_ref()
            .map_or(String::new(), |p| format!("; states in {}", p.display()))
    )
    .ok();
    writeln!(md, "| v̄ | γ̄ | γ̃ | Ē | E_bend | E_strain | ⟨\\|K\\|⟩R² | class (margin) | L/W | law | ⟨m⟩ | crumples | n_neg | iterations | wall (s) |").ok();
    writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    .ok();
    for s in &inf.states {
        writeln!(
            md,
            "| {:.6} | {:.4e} | {:.3e} | {:.6} | {:.6} | {:.6} | {:.3} | {} ({:.2}) | {:.3} | {} | {} | {} | {} | {} | {:.1} |",
            s.vbar,
            s.tension,
            s.strain_tension,
            s.energy,
            s.bending,
            s.strain,
            s.mean_abs_k,
            s.class.name(),
            s.margin,
            s.wrinkle_length,
            if s.strain_tension > 0.0 { format!("{:.3}", s.law()) } else { "—".into() },
            s.wrinkle_number.map_or("—".into(), |m| format!("{m:.1}")),
            s.crumples,
            s.n_neg,
            s.iterations,
            s.wall_s
        )
        .ok();
    }
    if let Some(why) = &inf.stopped {
        writeln!(md, "\nThe inflation stopped early: {why}.").ok();
    }
    writeln!(md).ok();
}

/// L/W against γ̃ for every inflation, with the law.
fn law_figure(inflations: &[Inflation]) -> Figure {
    let mut figure = Figure::new(900, 650)
        .title("wrinkle zone L/W against the strain-reduced tension")
        .x_label("γ̃ = γ/(YΦ)")
        .y_label("L/W")
        .x_scale(Scale::Log10)
        .x_range(1e-4, 1.0)
        .y_range(0.0, 1.0);
    let markers = [
        MarkerShape::Circle,
        MarkerShape::Square,
        MarkerShape::Triangle,
        MarkerShape::Diamond,
    ];
    for (inf, marker) in inflations.iter().zip(markers.iter().cycle()) {
        let points: Vec<(f64, f64)> = inf
            .states
            .iter()
            .filter(|s| s.strain_tension > 1e-4)
            .map(|s| (s.strain_tension, s.wrinkle_length))
            .collect();
        if !points.is_empty() {
            figure = figure.series(
                Series::curve(&inf.label(), &points)
                    .markers(*marker)
                    .without_line(),
            );
        }
    }
    let law: Vec<(f64, f64)> = (0..=80)
        .map(|k| 1e-4 * 10f64.powf(4.0 * k as f64 / 80.0))
        .map(|g| (g, fft_wrinkle_length(g)))
        .collect();
    figure.series(Series::curve("FFT law 1 − (γ̃/0.4)^(1/5)", &law))
}

/// A quantity of a state, by name in a figure.
type Quantity = fn(&InflatedState) -> f64;

/// Ē, E_bend, E_strain (log scale) or ⟨|K|⟩R² against v̄ along one inflation.
fn pattern_figure(inf: &Inflation, curvature: bool) -> Figure {
    let title = format!("inflation, {}", inf.label());
    let mut figure = Figure::new(900, 650).title(&title).x_label("v̄");
    let pick: &[(&str, Quantity)] = if curvature {
        &[("⟨|K|⟩R²", |s| s.mean_abs_k)]
    } else {
        &[
            ("Ē", |s| s.energy),
            ("E_bend/8πB_f", |s| s.bending),
            ("E_strain/8πB_f", |s| s.strain),
        ]
    };
    figure = if curvature {
        figure.y_label("⟨|K|⟩R² over the solid")
    } else {
        figure.y_label("energy / 8πB_f").y_scale(Scale::Log10)
    };
    for (name, f) in pick {
        let points: Vec<(f64, f64)> = inf
            .states
            .iter()
            .map(|s| (s.vbar, f(s)))
            .filter(|p| p.1 > 0.0)
            .collect();
        figure = figure.series(Series::curve(name, &points).markers(MarkerShape::Circle));
    }
    figure
}

/// The γ̃ window in which the wrinkle number is averaged: inside the wrinkle regime of
/// the paper (crumples give way near 1e-2, caps near 0.4), where the law's zone is at
/// least L/W = 0.13.
pub const WRINKLE_WINDOW: (f64, f64) = (2e-2, 0.2);

impl Inflation {
    /// The median ⟨m⟩ over the states in [`WRINKLE_WINDOW`] that have one, and their
    /// count.
    pub fn median_wrinkle_number(&self) -> (Option<f64>, usize) {
        let mut m: Vec<f64> = self
            .states
            .iter()
            .filter(|s| {
                s.strain_tension >= WRINKLE_WINDOW.0 && s.strain_tension <= WRINKLE_WINDOW.1
            })
            .filter_map(|s| s.wrinkle_number)
            .collect();
        m.sort_by(f64::total_cmp);
        let n = m.len();
        let median = match n {
            0 => None,
            _ if n % 2 == 1 => Some(m[n / 2]),
            _ => Some(0.5 * (m[n / 2 - 1] + m[n / 2])),
        };
        (median, n)
    }

    /// The most wrinkles the net carries at the rim, n_rim/3.3 (module doc).
    pub fn resolution_limit(&self) -> f64 {
        self.rim_vertices as f64 / 3.3
    }
}

/// ⟨m⟩ against t̄ at one Φ: the table, the exponent of m ∝ t̄^(−p) between successive
/// thicknesses, and the figure of ⟨m⟩/√Φ against 1/t̄ with the resolution limit.
fn wrinkle_number_markdown(md: &mut String, series: &[&Inflation], figures: &Path) -> Result<()> {
    writeln!(md, "### Wrinkle number against thickness\n").ok();
    writeln!(md, "The median ⟨m⟩ (dominant angular mode, averaged over the wrinkle zone within [0.5W, W]) over the states with {} ≤ γ̃ ≤ {}; p = −Δlog⟨m⟩/Δlog t̄ from the previous row (the paper: p = 1/2 below the mesh limit); the net's limit n_rim/3.3 (module doc).\n", WRINKLE_WINDOW.0, WRINKLE_WINDOW.1).ok();
    writeln!(
        md,
        "| case | 1/t̄ | states | median ⟨m⟩ | ⟨m⟩/√Φ | p | limit n_rim/3.3 |"
    )
    .ok();
    writeln!(md, "|---|---|---|---|---|---|---|").ok();
    let mut previous: Option<(f64, f64)> = None;
    let mut points = Vec::new();
    for inf in series {
        let (m, n) = inf.median_wrinkle_number();
        let p = match (previous, m) {
            (Some((t0, m0)), Some(m)) => format!("{:.2}", -(m / m0).ln() / (inf.tbar / t0).ln()),
            _ => "—".into(),
        };
        if let Some(m) = m {
            previous = Some((inf.tbar, m));
            points.push((1.0 / inf.tbar, m / inf.phi.sqrt()));
        }
        writeln!(
            md,
            "| {} | {:.0} | {n} | {} | {} | {p} | {:.0} |",
            inf.label(),
            1.0 / inf.tbar,
            m.map_or("—".into(), |m| format!("{m:.1}")),
            m.map_or("—".into(), |m| format!("{:.1}", m / inf.phi.sqrt())),
            inf.resolution_limit()
        )
        .ok();
    }
    writeln!(md).ok();
    let Some(first) = series.first() else {
        return Ok(());
    };
    let mut figure = Figure::new(900, 650)
        .title(&format!(
            "wrinkle number against thickness, Φ = {}, level {}",
            first.phi, first.level
        ))
        .x_label("1/t̄")
        .y_label("⟨m⟩/√Φ")
        .x_scale(Scale::Log10)
        .y_scale(Scale::Log10);
    if !points.is_empty() {
        figure = figure.series(
            Series::curve("measured (median over the wrinkle window)", &points)
                .markers(MarkerShape::Circle),
        );
        // t̄^(−1/2) through the thickest measured point.
        let (x0, y0) = points[0];
        let line: Vec<(f64, f64)> = series
            .iter()
            .map(|i| (1.0 / i.tbar, y0 * (x0 * i.tbar).powf(-0.5)))
            .collect();
        figure = figure.series(Series::curve("∝ t̄^(−1/2)", &line));
        let limit = first.resolution_limit() / first.phi.sqrt();
        let xs = [1.0 / series[0].tbar, 1.0 / series[series.len() - 1].tbar];
        figure = figure.series(Series::curve(
            "net limit n_rim/(3.3√Φ)",
            &[(xs[0], limit), (xs[1], limit)],
        ));
    }
    let name = format!("wrinkle-number-{}-level{}.png", first.phi, first.level);
    embed_figure(
        md,
        &figure,
        &figures.join(name),
        "wrinkle number against 1/t̄",
    )
}

/// The inflation study of `vesicle validate` (module doc): one inflation per solid
/// fraction of `phis` at `tbar` on icosphere `level`, and one per thickness of
/// `thickness_series` at the largest Φ (the wrinkle number against t̄); run files to
/// `runs`, figures to `figures`; the pattern sequence is shown for the largest Φ.
pub fn inflation_study(
    phis: &[f64],
    tbar: f64,
    thickness_series: &[f64],
    level: u32,
    runs: &Path,
    figures: &Path,
) -> Result<Section> {
    let t0 = Instant::now();
    let biggest = phis.iter().copied().fold(0.0, f64::max);
    let mut cases: Vec<InflationCase> = phis
        .iter()
        .map(|&phi| InflationCase { phi, tbar, level })
        .collect();
    cases.extend(
        thickness_series
            .iter()
            .filter(|&&t| t != tbar)
            .map(|&t| InflationCase {
                phi: biggest,
                tbar: t,
                level,
            }),
    );
    let all: Vec<Inflation> = cases
        .par_iter()
        .map(|c| {
            let path = runs.join(format!(
                "inflation-{}-{:e}-level{}.h5",
                c.phi, c.tbar, c.level
            ));
            inflate(*c, Some(&path))
        })
        .collect::<Result<_>>()?;
    let (inflations, thinner): (Vec<Inflation>, Vec<Inflation>) =
        all.into_iter().partition(|i| i.tbar == tbar);
    let mut md = String::new();
    writeln!(md, "Run on {} thread(s), the cases side by side. Every state is a minimizing solve warm-started at the previous one; the class, L/W and ⟨m⟩ are those of `vesicle analyze` (uncalibrated classifier: module doc of vesicle::analysis::classify). The law column is 1 − (γ̃/0.4)^{{1/5}}.\n", rayon::current_num_threads()).ok();
    writeln!(md, "### The far-from-threshold wrinkle law\n").ok();
    writeln!(md, "| case | states, 1e-3 ≤ γ̃ ≤ 0.4 | RMS(L/W − law) | states, 1e-2 ≤ γ̃ ≤ 0.4 | RMS(L/W − law) | max \\|L/W − law\\| | tolerance h/W | L/W < h/W from γ̃ | law: from γ̃ | passed |").ok();
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|").ok();
    let mut passed = true;
    for inf in &inflations {
        let wide = inf.law_deviation(LAW_RANGE);
        let d = inf.law_deviation(FFT_RANGE);
        let complete = inf.stopped.is_none();
        passed &= d.passed && complete;
        writeln!(
            md,
            "| {} | {} | {:.3} | {} | {:.3} | {:.3} | {:.3} | {} | {:.3} | {} |",
            inf.label(),
            wide.states,
            wide.rms,
            d.states,
            d.rms,
            d.max,
            inf.h_over_w,
            inf.wrinkles_vanish_at()
                .map_or("never".into(), |g| format!("{g:.3}")),
            GAMMA_C * (1.0 - inf.h_over_w).powi(5),
            if d.passed && complete { "yes" } else { "no" }
        )
        .ok();
    }
    writeln!(md).ok();
    embed_figure(
        &mut md,
        &law_figure(&inflations),
        &figures.join("wrinkle-law.png"),
        "L/W against γ̃ with the FFT law",
    )?;
    writeln!(md, "### The pattern sequence\n").ok();
    writeln!(md, "| case | class | from v̄ (γ̃) | to v̄ (γ̃) | states |").ok();
    writeln!(md, "|---|---|---|---|---|").ok();
    for inf in &inflations {
        for (class, [a, b]) in inf.sequence() {
            let n = inf
                .states
                .iter()
                .filter(|s| s.vbar >= a.vbar && s.vbar <= b.vbar)
                .count();
            writeln!(
                md,
                "| {} | {} | {:.5} ({:.2e}) | {:.5} ({:.2e}) | {n} |",
                inf.label(),
                class.name(),
                a.vbar,
                a.strain_tension,
                b.vbar,
                b.strain_tension
            )
            .ok();
        }
    }
    writeln!(md).ok();
    if let Some(big) = inflations.iter().max_by(|a, b| a.phi.total_cmp(&b.phi)) {
        let tag = format!("{}-{:e}-level{}", big.phi, big.tbar, big.level);
        embed_figure(
            &mut md,
            &pattern_figure(big, false),
            &figures.join(format!("pattern-energy-{tag}.png")),
            "energies along the inflation",
        )?;
        embed_figure(
            &mut md,
            &pattern_figure(big, true),
            &figures.join(format!("pattern-curvature-{tag}.png")),
            "mean |K| along the inflation",
        )?;
    }
    let mut series: Vec<&Inflation> = inflations
        .iter()
        .filter(|i| i.phi == biggest)
        .chain(thinner.iter())
        .collect();
    series.sort_by(|a, b| b.tbar.total_cmp(&a.tbar));
    wrinkle_number_markdown(&mut md, &series, figures)?;
    writeln!(md, "### Every state\n").ok();
    for inf in inflations.iter().chain(thinner.iter()) {
        states_table(&mut md, inf);
    }
    writeln!(md, "Verdict: every inflation must reach γ̃ ≥ {GAMMA_END} without a failed step, and the RMS deviation of L/W from the law over 1e-2 ≤ γ̃ ≤ 0.4 (FFT_RANGE: the wrinkle regime) must be within the net's resolution h/W. **{}**.", if passed { "passed" } else { "failed" }).ok();
    Ok(Section {
        name: "inflation",
        passed,
        markdown: md,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_law_is_one_at_zero_tension_and_vanishes_at_the_threshold() {
        assert_eq!(fft_wrinkle_length(0.0), 1.0);
        assert!((fft_wrinkle_length(GAMMA_C)).abs() < 1e-15);
        assert_eq!(fft_wrinkle_length(1.0), 0.0);
        // 1 − (0.1)^{1/5} at γ̃ = 0.04.
        assert!((fft_wrinkle_length(0.04) - (1.0 - 0.1f64.powf(0.2))).abs() < 1e-15);
    }

    #[test]
    fn the_step_raises_log_tension_by_the_set_amount_within_its_bounds() {
        // No history, or below the floor: the pattern step, halving the distance to
        // v̄ = 1 near it.
        assert_eq!(next_step(None, (0.95, 100.0)), PATTERN_STEP);
        assert_eq!(next_step(Some((0.95, -3.0)), (0.951, 0.5)), PATTERN_STEP);
        assert!((next_step(Some((0.997, -3.0)), (0.998, -2.0)) - 1e-3).abs() < 1e-15);
        assert_eq!(
            next_step(Some((0.99998, -3.0)), (0.99999, 0.5)),
            APPROACH_MIN_STEP
        );
        assert_eq!(
            next_step(Some((1.0, -3.0)), (1.001, 0.5)),
            APPROACH_MIN_STEP
        );
        // γ̄ from 100 to 1000 over 1e-3: d ln γ/dv̄ = 900, so a rise of ln 10/10 takes
        // 2.558e-4.
        let s = next_step(Some((0.99, 100.0)), (0.991, 1000.0));
        assert!(
            (s - std::f64::consts::LN_10 / 10.0 / 900.0).abs() < 1e-15,
            "{s}"
        );
        // From a negative tension the rate still counts.
        let s = next_step(Some((0.99, -10.0)), (0.991, 10.0));
        assert!(
            (s - std::f64::consts::LN_10 / 10.0 / 2000.0).abs() < 1e-15,
            "{s}"
        );
        // Steep: clamped below; falling tension: the pattern step.
        assert_eq!(next_step(Some((1.0, 10.0)), (1.0 + 1e-9, 1e4)), MIN_STEP);
        assert_eq!(next_step(Some((0.98, 100.0)), (0.981, 50.0)), PATTERN_STEP);
    }
}
