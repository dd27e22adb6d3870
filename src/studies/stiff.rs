//! Stiff and extreme cases of the Newton solver, their condition, and membrane
//! locking.
//!
//! # The cases
//! Very thin solids (t̄ = 1e-4, 1e-5: Y = β/(t̄R)² up to 1e10 B_f/R²), nearly
//! spherical vesicles (v̄ = 0.99, 0.999: little excess area, so the shape is nearly
//! rigid and the tension large), a stiff solid in bending (β = 50, the approach to a
//! rigid disc), a small and a large solid (Φ = 0.01, 0.3; Φ < 1/3 is the range of
//! the flat-cap start) and a deflated composite (v̄ = 0.6). Each is solved from its
//! flat-cap (or ellipsoid) start by one minimizing solve, exactly as `vesicle solve`
//! does, and reported as it ends: converged (residual, iterations, n_neg, energies,
//! condition estimate) or failed (the solver's typed reason). The deflated
//! composite is also reached by a sweep of warm-started minimizing solves from
//! v̄ = 0.95 in steps of 0.05 ([`deflation_sweep`]). The study passes when every
//! case either converges to a sound state ([`Measured::sound`]: finite numbers, the
//! residual below the tolerance, the solid's area within 1% of its reference — the
//! solid is nearly inextensible — or at the linear-elastic areal strain
//! 2γ(1 − ν)/Y to 15% for a soft or strongly tensed one, as in the composite study)
//! or fails with a typed reason: a failure is an honest outcome here, a NaN or a
//! silently wrong state is not.
//!
//! Φ = 0.01 on icosphere level 3 labels 5 solid faces (the five around the pole
//! vertex): no solid vertex away from the rim, nothing that can bend. That case runs
//! on level 4 (45 faces); the table gives every case's count.
//!
//! What the cases show (level 3, 1 thread; `vesicle validate --only stiff-cases`):
//! the default tolerance 1e-10 is out of reach for thin solids — from the flat cap
//! t̄ = 1e-4 stops at a relative residual of 4.5e-9 after 300 iterations (the
//! round-off floor below), t̄ = 1e-5 does not find the basin (residual 0.98); the
//! direct deflation to v̄ = 0.6 wanders (residual 0.6) and the sweep converges down
//! to v̄ = 0.65 and fails at 0.6 with an inertia-control failure; the other cases
//! converge to stable states with κ from 4e3 (v̄ = 0.999, where the large tension
//! stiffens the lowest mode) to 7e6 (Φ = 0.3). The sweep's v̄ = 0.65 state
//! (converged, n_neg = 0, solid area within 0.13%) has λ̄_max = 4e10, 4e4 times that
//! of every other t̄ = 1e-2 state: the fluid's control net has collapsed locally.
//! Along the sweep (v̄ = 0.95, 0.9, …, 0.65) λ̄_max = 1.07e6, 1.07e6, 5.7e6, 2.0e7,
//! 1.9e8, 3.9e9, 4.1e10 while the smallest control triangle (always a fluid one)
//! shrinks from 0.35 to 0.20, 0.091, 0.032, 0.016, 0.0098, 0.0042 of the mean
//! (measured with a throw-away probe over [`warm_sequence`]): λ_max per unit area
//! grows as the smallest element shrinks. κ = 1.2e10 exposes what the residual
//! (5.7e-12) does not; such a state converges, but its energy (Ē = 1.848) carries
//! the error of a distorted mesh and should not be trusted without a remeshed or
//! refined check. Each minimizing solve of the sweep re-anchors the fluid's
//! tangential stabilization at its start, so nothing holds the fluid net's quality
//! over many large steps.
//!
//! # Condition estimate
//! κ = λ_max/min|λ| of the constrained, mass-weighted physical Hessian, the operator
//! whose lowest eigenvalues decide stability ([`vesicle::stability::Stability::condition`],
//! where the choice against the LDLᵀ pivot ratio is argued): min|λ| from the
//! certified lowest eigenvalues, λ_max by Lanczos on the unshifted operator. It is a
//! property of the equilibrium and the mesh, independent of the solver's tangential
//! stabilization; κ ε_mach is the relative accuracy a Newton step can have. For a
//! composite λ_max is the solid's in-plane stretching and grows exactly as 1/t̄²
//! (λ̄_max = 1.07e6 ·(1e-2/t̄)² on level 3, 4.7e6 ·(1e-2/t̄)² on level 4), so κ
//! reaches 2e10 at t̄ = 1e-5 on level 3. Computed for every converged state, timed
//! apart from the solve.
//!
//! # The round-off floor of thin solids
//! The membrane stress is Y (g − G)/2 with g − G a difference of O(1) metrics: its
//! absolute round-off is ε_mach Y, while the stress itself stays of the order of the
//! bending forces. The relative residual therefore stagnates at a floor that grows
//! with Y: measured on the level-3 roll 1.3e-9 at t̄ = 3e-4 and 3.4e-8 at 3e-5. The
//! locking sequence is solved to [`LOCKING_TOLERANCE`] = 1e-6, above that floor
//! (energies converge quadratically in the residual). Computing the strain from the
//! displacement u = x − X, g − G = ∂X·∂u + ∂u·∂X + ∂u·∂u, would remove the
//! cancellation and lower the floor (not done: it changes the membrane density).
//!
//! # Membrane locking
//! Thin-shell elements can lock in membrane: at fixed mesh the discrete space of
//! displacements that keep the membrane strain zero (isometries) is poorer than the
//! continuum's, so as Y = β B_f/(t̄R)² grows the discrete solution is forced towards
//! the few discrete isometries and bending is over-penalized. A locking-free
//! discretization has, at fixed mesh, Ē tending to a t̄-independent limit and
//! E_strain → 0 as t̄ → 0 for a state that is nearly isometric in the continuum;
//! locking shows as Ē and E_strain growing as t̄ decreases, less so on a finer mesh.
//!
//! The test: the composite roll (Φ = 0.15, β = 1, v̄ = 0.95, the stable state the
//! minimizer reaches from the flat cap at t̄ = 1e-2 on levels 3 and 4,
//! [`super::convergence`]) followed down in t̄ by [`warm_sequence`]: each t̄ builds
//! a new vesicle (same mesh and solid domain, new Y) and solves from the previous
//! equilibrium. Both levels use the same protocol, so their Ē(t̄) compare (a direct
//! solve from the flat cap at t̄ = 1e-3 does not converge on level 4; on level 3 it
//! reaches another state, Ē ≈ 1.1664, above the followed roll's 1.1308). Level 3
//! goes down to 1e-5; level 4 to 1e-4 only ([`FINE_LOCKING_TBARS`]): its 3e-5 solve
//! took 375 iterations (280 s on 1 thread) and 1e-5 did not converge from there
//! (residual 0.99 after 300 iterations).
//!
//! Measured (reduced energies; level 3 | level 4):
//!
//! ```text
//! t̄      Ē                    E_strain              n_neg
//! 1e-2   1.111586 | 1.110218  4.45e-3 | 4.13e-3     0 | 0
//! 1e-3   1.130794 | 1.127316  4.80e-3 | 3.02e-3     0 | 0
//! 3e-4   1.143909 | 1.133847  5.97e-3 | 2.63e-3     0 | 0
//! 1e-4   1.160402 | 1.140041  1.07e-2 | 3.04e-3     0 | 0
//! 3e-5   1.206427 | 1.150814  2.96e-2 | 7.50e-3     0 | 0
//! 1e-5   1.294368 |    —      5.05e-2 |    —        0 |
//! ```
//!
//! Conclusion: level 3 locks. Below t̄ = 1e-3 its E_strain grows tenfold instead of
//! vanishing and Ē rises by 0.16 (14%) to t̄ = 1e-5, with the lowest eigenvalue
//! stiffening from λ̄ ≈ 5 to 56; the level 3 − level 4 gap in Ē grows from 1.4e-3
//! at t̄ = 1e-2 to 2.0e-2 at 1e-4 and 5.6e-2 at 3e-5 — a mesh error that grows as t̄
//! falls, the signature of locking. Level 4 locks later: its E_strain falls down to
//! t̄ = 3e-4 (as for a nearly isometric state) and turns up from 1e-4. Part of the
//! rise of Ē is physical (a stiffer solid cannot relieve bending by stretching, so
//! Ē(t̄) increases as Y grows), but that part saturates as E_strain → 0; the
//! growth of E_strain is not physical. Results at t̄ ≲ 1e-4 on level 3 (and
//! ≲ 3e-5 on level 4) are therefore locked and must not be read as physics; the
//! paper's thin solids (t̄ ≈ 1e-4) need level 4 at least (where the upturn of
//! E_strain at 1e-4 says locking begins) or a locking remedy.
//!
//! Reduced quadrature of all terms is no remedy here: with the degree-2 (3-point)
//! rule the level-3 sequence gives Ē = 1.1556 at t̄ = 1e-4 and 1.2847 at 1e-5
//! (against 1.1604 and 1.2944 with degree 6), and with the 1-point rule the
//! t̄ = 1e-2 solve ends on a saddle (n_neg = 2) and 1e-3 does not converge.
//!
//! # Remedy: reduced integration of the membrane term
//! `membrane_quadrature = reduced` (src/model/mod.rs) integrates the strain energy
//! alone with one point per element (composite at extraordinary elements), keeping
//! degree 6 for bending, area and volume: 3 membrane constraints per element against
//! ≈ 4.5 control-point degrees of freedom per element, where the 12-point rule
//! imposes 36. The flat-patch test (tests/membrane_quadrature.rs) finds no hourglass
//! mode: the in-plane membrane Hessian of the flat, stress-free level-3 solid has the
//! 3 rigid in-plane zero modes only, as with the full rule.
//!
//! Measured, the same sequence (level 3, reduced membrane; `LOCKING_RULE=reduced
//! RAYON_NUM_THREADS=1 cargo test --release --test membrane_quadrature
//! locking_sequence -- --ignored --nocapture`, 4 min), next to the full rule on levels 3
//! and 4 (table above):
//!
//! ```text
//! t̄      Ē: L3 reduced | L3 full | L4 full   E_strain: L3 reduced | L3 full   steps: red. | full  λ̄_min: red. | full
//! 1e-2   1.111243 | 1.111586 | 1.110218      4.45e-3 | 4.45e-3               123 | 366        3.5 | 3.9
//! 3e-3   1.119888 | 1.121367 |    —          3.48e-3 | 4.11e-3               350 |  24        3.6 | 4.8
//! 1e-3   1.124821 | 1.130794 | 1.127316      1.89e-3 | 4.80e-3                43 |  20        4.4 | 4.9
//! 3e-4   1.129896 | 1.143910 | 1.133847      3.28e-3 | 5.97e-3                47 |  33        4.6 | 4.8
//! 1e-4   1.141782 | 1.160410 | 1.140041      7.43e-3 | 1.07e-2               441 | 239        6.1 | 3.7
//! 3e-5   1.165855 | 1.206454 | 1.150814      1.34e-2 | 2.96e-2               490 | 432        7.9 | 22.5
//! 1e-5   1.203808 | 1.294396 |    —          2.20e-2 | 5.05e-2               548 | 464       27.5 | 55.9
//! ```
//! (level 3 both rules from the same command, `LOCKING_RULE=full` for the full one,
//! 5 min; its Ē agrees with the table above to 3e-5, the tolerance being 1e-6; all
//! converged with n_neg = 0; steps are Newton steps of each warm-started solve;
//! λ̄_min the lowest reduced eigenvalue. λ̄_max is that of the full rule within 4%
//! for t̄ ≤ 3e-3, but 7.1e6 against 1.07e6 at t̄ = 1e-2, not investigated.)
//!
//! Verdict: the remedy helps but does not remove locking. Down to t̄ = 1e-3 the
//! reduced level 3 behaves as unlocked, E_strain falling (4.45e-3 → 1.9e-3), and
//! down to 1e-4 Ē follows level 4, the level-3/level-4 gap being 2.5e-3 at 1e-3, 3.9e-3 at 3e-4
//! and 1.7e-3 at 1e-4 (against 3.5e-3, 1.0e-2 and 2.0e-2 with the full rule): reduced
//! level 3 at t̄ = 1e-4 is as close to level 4 as full level 3 is at 1e-2. Below
//! 1e-3 it locks too, later and less: E_strain grows again from its minimum 1.9e-3 at
//! 1e-3 to 2.2e-2 at 1e-5 (full rule: 4.8e-3 to 5.05e-2; 0.4–0.7 times the full
//! rule's at every t̄ ≤ 1e-3, but growing as fast), Ē rises by 0.079 from 1e-3 to
//! 1e-5 (full: 0.164) and the gap to level 4 at 3e-5 is 1.5e-2 (full: 5.6e-2). So E_strain does not
//! tend to 0 and Ē is not bounded as t̄ → 0 on a fixed mesh; presumably the one-point
//! rule still imposes more constraints than the space's isometries allow (and the
//! composite rule keeps 10 points at an element with one extraordinary corner) —
//! not measured. Thin solids at t̄ ≈ 1e-4
//! are usable on level 3 with the reduced membrane (error comparable to level 4 with
//! the full rule); t̄ ≲ 3e-5 still needs a finer mesh. The price is in iterations
//! at small t̄: 441–548 Newton steps per warm-started solve at t̄ ≤ 1e-4 against
//! 239–464 with the full rule (and 350 against 24 at 3e-3, though 123 against 366
//! from the flat cap at 1e-2); why was not investigated.

use super::{Section, StudyError};
use std::convert::Infallible;
use std::fmt::Write;
use std::time::Instant;
use vesicle::error::Result;
use vesicle::mesh::icosphere;
use vesicle::model::{MembraneQuadrature, Parameters, ReducedScalars, Vesicle};
use vesicle::model::{State, Targets};
use vesicle::solve::march::{self, march, Anchoring, Attempt, Control, Course, Policy};
use vesicle::solve::newton::{Equilibrium, Mode, NewtonSettings, NewtonSolver};
use vesicle::stability::{Condition, Stability};

/// The shape a case starts from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// The flat-cap composite of [`Vesicle::new`].
    FlatCap,
    /// A fluid ellipsoid of this aspect (> 1 prolate) on the icosphere.
    Ellipsoid(f64),
}

/// One case of the study.
#[derive(Clone, Debug)]
pub struct StiffCase {
    pub label: String,
    /// Icosphere level.
    pub level: u32,
    pub parameters: Parameters,
    pub start: Start,
    /// Target reduced volume.
    pub vbar: f64,
}

impl StiffCase {
    fn vesicle(&self) -> Result<Vesicle> {
        let sphere = icosphere(self.level)?;
        let shape = match self.start {
            Start::FlatCap => sphere,
            Start::Ellipsoid(aspect) => sphere.ellipsoid(aspect),
        };
        Ok(Vesicle::new(&shape, self.parameters)?)
    }
}

/// What is reported of an equilibrium (reduced units), and its checks.
#[derive(Clone, Debug)]
pub struct Measured {
    pub eq: Equilibrium,
    pub scalars: ReducedScalars,
    /// A_s/A_s0 − 1 (0 for a fluid).
    pub solid_area_error: f64,
    /// The solid's area is within the bound of the module doc.
    pub solid_area_ok: bool,
    /// The condition estimate, or why it failed.
    pub condition: std::result::Result<Condition, StudyError>,
    /// Wall time of the condition estimate.
    pub condition_s: f64,
    /// The relative residual the solve had to reach.
    pub tolerance: f64,
}

impl Measured {
    /// Measures `eq` of `vesicle` and estimates its condition.
    fn of(vesicle: &Vesicle, eq: Equilibrium, tolerance: f64) -> Self {
        let e = eq.energies;
        let solid_area_error = vesicle
            .solid
            .as_ref()
            .map_or(0.0, |s| e.solid_area / s.reference_area - 1.0);
        // A soft solid is squeezed measurably by a negative tension: it must then
        // match linear elasticity (isotropic areal strain 2γ(1 − ν)/Y).
        let elastic = if vesicle.solid.is_some() {
            2.0 * eq.state.tension * (1.0 - vesicle.parameters().poisson) / vesicle.young_modulus()
        } else {
            0.0
        };
        let solid_area_ok = solid_area_error.abs() <= 1e-2
            || (solid_area_error - elastic).abs() <= 0.15 * elastic.abs();
        let t = Instant::now();
        let condition = Stability::new(vesicle)
            .map_err(StudyError::from)
            .and_then(|mut s| Ok(s.condition(&eq.state)?));
        Measured {
            scalars: ReducedScalars::of(vesicle, &e, &eq.state),
            solid_area_error,
            solid_area_ok,
            condition,
            condition_s: t.elapsed().as_secs_f64(),
            tolerance,
            eq,
        }
    }

    /// Every reported number is finite, the solid's area holds, and a condition
    /// estimate that succeeded is finite: otherwise the state is wrong, silently.
    pub fn sound(&self) -> bool {
        let numbers = [
            self.scalars.energy,
            self.scalars.bending,
            self.scalars.strain,
            self.scalars.tension,
            self.scalars.pressure,
            self.solid_area_error,
            self.eq.last.residual,
        ];
        numbers.iter().all(|x| x.is_finite())
            && self.eq.last.residual < self.tolerance
            && self.solid_area_ok
            && self.condition.as_ref().map_or(true, |c| {
                c.kappa.is_finite() && c.smallest.is_finite() && c.largest.is_finite()
            })
    }

    /// κ as a table cell.
    fn kappa_cell(&self) -> String {
        match &self.condition {
            Ok(c) => format!("{:.1e}", c.kappa),
            Err(why) => format!("failed: {why}"),
        }
    }

    /// λ̄_min and λ̄_max as a table cell.
    fn extremes_cell(&self) -> String {
        match &self.condition {
            Ok(c) => format!("{:.3} / {:.2e}", c.smallest, c.largest),
            Err(_) => String::new(),
        }
    }
}

/// How a case ended.
#[derive(Clone, Debug)]
pub struct CaseOutcome {
    /// Solid faces of the control mesh (0 for a fluid).
    pub solid_faces: usize,
    /// Y R²/B_f (0 for a fluid).
    pub young: f64,
    /// The measured equilibrium, or the solver's reason for failing.
    pub result: std::result::Result<Measured, StudyError>,
    /// Newton steps taken (also by a failed solve).
    pub iterations: usize,
    /// Of the solve alone.
    pub wall_s: f64,
}

impl CaseOutcome {
    /// Converged to a sound state, or failed with a reason (module doc).
    pub fn honest(&self) -> bool {
        match &self.result {
            Ok(m) => m.sound(),
            Err(reason) => !reason.to_string().is_empty(),
        }
    }
}

/// Y R²/B_f.
fn reduced_young(vesicle: &Vesicle) -> f64 {
    vesicle.young_modulus() * vesicle.reduced.radius.powi(2) / vesicle.reduced.bending_fluid
}

/// Newton steps of a residual history.
fn steps(history: &[vesicle::solve::newton::Iteration]) -> usize {
    history.iter().filter(|h| h.step_length > 0.0).count()
}

/// Solves one case from its start (one minimizing solve) and measures the
/// equilibrium it reaches, with its condition estimate.
pub fn run_case(case: &StiffCase) -> Result<CaseOutcome> {
    let vesicle = case.vesicle()?;
    let solid_faces = vesicle.solid.as_ref().map_or(0, |s| s.n_solid_elements());
    let young = reduced_young(&vesicle);
    let t = Instant::now();
    let mut solver = NewtonSolver::new(&vesicle, NewtonSettings::default())?;
    let start = solver.start_at(&vesicle.mesh.vertices);
    let solved = solver.solve(start, Targets::at(&vesicle, case.vbar));
    let wall_s = t.elapsed().as_secs_f64();
    let iterations = steps(solver.last_history());
    Ok(CaseOutcome {
        solid_faces,
        young,
        result: solved
            .map(|eq| Measured::of(&vesicle, eq, solver.settings.tolerance))
            .map_err(StudyError::from),
        iterations,
        wall_s,
    })
}

/// One solve of a warm-started sequence.
#[derive(Clone, Debug)]
pub struct SequenceStep {
    pub parameters: Parameters,
    pub vbar: f64,
    pub result: std::result::Result<Measured, StudyError>,
    pub iterations: usize,
    pub wall_s: f64,
}

/// Composites on `level` solved in turn for each (parameters, v̄) of `sequence`: the
/// first from the flat cap, each next one by a minimizing solve from the previous
/// equilibrium (its control points, γ and P) on a vesicle built with the new
/// parameters (same mesh and solid domain): a march of one target on each vesicle,
/// with a fresh anchor ([`march`]). Stops at the first failure.
///
/// Not [`NewtonSolver::restart`] (the kept anchor, [`Anchoring::Kept`]), which keeps
/// the previous final stabilization and solves in the stationary mode: from the roll
/// at t̄ = 1e-2 to 3e-3 (level 3) it failed after 189 iterations (line search,
/// relative residual 0.77), where the minimizing solve converges in 24.
pub fn warm_sequence(
    level: u32,
    sequence: &[(Parameters, f64)],
    tolerance: f64,
) -> Result<Vec<SequenceStep>> {
    let sphere = icosphere(level)?;
    let settings = NewtonSettings {
        tolerance,
        mode: Mode::Minimize,
        ..NewtonSettings::default()
    };
    let policy = Policy::single(Attempt::new(Anchoring::Fresh, None));
    let mut done = Vec::new();
    let mut previous: Option<State> = None;
    for &(parameters, vbar) in sequence {
        let vesicle = Vesicle::new(&sphere, parameters)?;
        let t = Instant::now();
        let mut solver = NewtonSolver::new(&vesicle, settings)?;
        let start = match previous.take() {
            None => solver.start_at(&vesicle.mesh.vertices),
            Some(state) => state,
        };
        let course = Course::Given {
            from: march::Start {
                state: start,
                anchor: None,
            },
            targets: vec![vbar],
        };
        let marched = march(&mut solver, course, &policy, |_| {
            Ok::<_, Infallible>(Control::Continue)
        });
        let wall_s = t.elapsed().as_secs_f64();
        let iterations = steps(solver.last_history());
        let solved = marched.map_err(StudyError::from).map(|m| {
            m.last
                .expect("a march of one target that succeeded reached it")
                .eq
        });
        previous = solved.as_ref().ok().map(|eq| eq.state.clone());
        let failed = solved.is_err();
        done.push(SequenceStep {
            parameters,
            vbar,
            result: solved.map(|eq| Measured::of(&vesicle, eq, tolerance)),
            iterations,
            wall_s,
        });
        if failed {
            break;
        }
    }
    Ok(done)
}

/// The composite roll (Φ = 0.15, β = 1, v̄ = 0.95, quadrature of the given degree,
/// membrane term on the main or the reduced rule) at each t̄ of `tbars` by
/// [`warm_sequence`] (module doc).
pub fn membrane_locking(
    level: u32,
    quadrature_degree: u32,
    membrane_quadrature: MembraneQuadrature,
    tbars: &[f64],
) -> Result<Vec<SequenceStep>> {
    let sequence: Vec<(Parameters, f64)> = tbars
        .iter()
        .map(|&tbar| {
            let parameters = Parameters {
                quadrature_degree,
                membrane_quadrature,
                ..composite(tbar, 1.0)
            };
            (parameters, 0.95)
        })
        .collect();
    warm_sequence(level, &sequence, LOCKING_TOLERANCE)
}

/// The reduced volumes of the deflation sweep, from the flat cap's neighbourhood.
pub const DEFLATION_VBARS: [f64; 8] = [0.95, 0.9, 0.85, 0.8, 0.75, 0.7, 0.65, 0.6];

/// The deflated composite (Φ = 0.15, β = 1, t̄ = 1e-2) down to the last v̄ of
/// [`DEFLATION_VBARS`] by a [`warm_sequence`] (the direct solve from the flat cap
/// does not converge), as case outcomes: the last converged state and, if the sweep
/// stopped early, its failure (iterations and wall time of the sweep up to each).
pub fn deflation_sweep(level: u32) -> Result<Vec<(f64, CaseOutcome)>> {
    let sequence: Vec<(Parameters, f64)> = DEFLATION_VBARS
        .iter()
        .map(|&v| (composite(1e-2, 1.0), v))
        .collect();
    let done = warm_sequence(level, &sequence, NewtonSettings::default().tolerance)?;
    let vesicle = Vesicle::new(&icosphere(level)?, composite(1e-2, 1.0))?;
    let outcome = |upto: usize| {
        let step = &done[upto];
        CaseOutcome {
            solid_faces: vesicle.solid.as_ref().map_or(0, |s| s.n_solid_elements()),
            young: reduced_young(&vesicle),
            result: step.result.clone(),
            iterations: done[..=upto].iter().map(|s| s.iterations).sum(),
            wall_s: done[..=upto].iter().map(|s| s.wall_s).sum(),
        }
    };
    let mut outcomes = Vec::new();
    if let Some(k) = done.iter().rposition(|s| s.result.is_ok()) {
        outcomes.push((done[k].vbar, outcome(k)));
    }
    if let Some(failed) = done.last().filter(|s| s.result.is_err()) {
        outcomes.push((failed.vbar, outcome(done.len() - 1)));
    }
    Ok(outcomes)
}

/// Relative residual of the locking sequence's solves: above the round-off floor
/// of thin solids (module doc), which the default 1e-10 is not below t̄ = 1e-3.
pub const LOCKING_TOLERANCE: f64 = 1e-6;

fn composite(tbar: f64, beta: f64) -> Parameters {
    Parameters {
        solid_fraction: Some(0.15),
        tbar,
        beta,
        ..Parameters::default()
    }
}

/// The position of the Φ = 0.01 case in [`cases`].
const SMALL_SOLID: usize = 3;

/// The cases of the study on `level` (Φ = 0.01 on `level + 1`, module doc).
pub fn cases(level: u32) -> Vec<StiffCase> {
    let flat = |label: &str, level: u32, parameters: Parameters, vbar: f64| StiffCase {
        label: label.into(),
        level,
        parameters,
        start: Start::FlatCap,
        vbar,
    };
    let fluid = |label: &str, aspect: f64, vbar: f64| StiffCase {
        label: label.into(),
        level,
        parameters: Parameters::default(),
        start: Start::Ellipsoid(aspect),
        vbar,
    };
    let with_phi = |phi: f64| Parameters {
        solid_fraction: Some(phi),
        ..composite(1e-2, 1.0)
    };
    vec![
        flat("t̄ = 1e-4", level, composite(1e-4, 1.0), 0.95),
        flat("t̄ = 1e-5", level, composite(1e-5, 1.0), 0.95),
        flat("β = 50", level, composite(1e-2, 50.0), 0.95),
        flat("Φ = 0.01", level + 1, with_phi(0.01), 0.95),
        flat("Φ = 0.3", level, with_phi(0.3), 0.95),
        flat("deflated, v̄ = 0.6", level, composite(1e-2, 1.0), 0.6),
        flat("v̄ = 0.99", level, composite(1e-2, 1.0), 0.99),
        flat("v̄ = 0.999", level, composite(1e-2, 1.0), 0.999),
        fluid("fluid prolate, v̄ = 0.99", 1.1, 0.99),
        fluid("fluid prolate, v̄ = 0.999", 1.03, 0.999),
    ]
}

/// The t̄ sequence of the locking study on the study's level.
pub const LOCKING_TBARS: [f64; 7] = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5];
/// On the next finer level, down to 1e-4 only (module doc: the steps below cost
/// minutes and the last one does not converge).
pub const FINE_LOCKING_TBARS: [f64; 5] = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4];

/// A failure's reason for a table cell (no `|`, which would break the row).
fn cell(reason: &str) -> String {
    reason.replace('|', "/")
}

/// One row of the cases table.
fn case_row(md: &mut String, label: &str, level: u32, vbar: f64, outcome: &CaseOutcome) {
    let young = if outcome.solid_faces > 0 {
        format!("{:.1e}", outcome.young)
    } else {
        "—".into()
    };
    let head = format!(
        "| {label} | {level} | {} | {young} | {vbar} |",
        outcome.solid_faces
    );
    match &outcome.result {
        Ok(m) => {
            writeln!(
                md,
                "{head} converged{}{} | {} | {:.1e} | {} | {:.6} | {:.2e} | {:.4} | {:.4} | {:+.1e} | {} | {} | {:.1} | {:.1} |",
                m.eq.smaller_theta_failure
                    .as_ref()
                    .map_or("", |_| " (at a larger θ)"),
                if m.sound() { "" } else { " — CHECK FAILED" },
                outcome.iterations,
                m.eq.last.residual,
                m.eq.n_neg,
                m.scalars.energy,
                m.scalars.strain / m.scalars.energy,
                m.scalars.tension,
                m.scalars.pressure,
                m.solid_area_error,
                m.kappa_cell(),
                m.extremes_cell(),
                outcome.wall_s,
                m.condition_s
            )
            .ok();
        }
        Err(why) => {
            writeln!(
                md,
                "{head} failed: {} | {} | | | | | | | | | | {:.1} | |",
                cell(&why.to_string()),
                outcome.iterations,
                outcome.wall_s
            )
            .ok();
        }
    }
}

/// The stiff cases on `level` and the locking sequence on `level` and `level + 1`.
pub fn stiff_cases(level: u32) -> Result<Section> {
    let t0 = Instant::now();
    let mut md = String::new();
    let mut passed = true;
    writeln!(md, "| case | level | solid faces | Y R²/B_f | v̄ | outcome | iterations | relative residual | n_neg | Ē | E_strain/E | γ̄ | P̄ | A_s/A_s0 − 1 | κ | λ̄ of min \\|λ\\| / λ̄_max | solve (s) | κ (s) |").ok();
    writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    .ok();
    for case in cases(level) {
        let outcome = run_case(&case)?;
        passed &= outcome.honest();
        case_row(&mut md, &case.label, case.level, case.vbar, &outcome);
    }
    for (vbar, outcome) in deflation_sweep(level)? {
        passed &= outcome.honest();
        let label = format!(
            "deflated, by a sweep from v̄ = {} in steps of 0.05",
            DEFLATION_VBARS[0]
        );
        case_row(&mut md, &label, level, vbar, &outcome);
    }
    let small_solid = Vesicle::new(&icosphere(level)?, cases(level)[SMALL_SOLID].parameters)
        .map(|v| {
            v.solid
                .as_ref()
                .map_or(0, |s| s.n_solid_elements())
                .to_string()
        })
        .unwrap_or_else(|e| format!("none ({e})"));
    writeln!(
        md,
        "\nΦ = 0.01 on level {level} would have {small_solid} solid faces, hence level {}.",
        level + 1
    )
    .ok();
    let sequences: [(u32, MembraneQuadrature, &[f64]); 3] = [
        (level, MembraneQuadrature::Full, &LOCKING_TBARS),
        (level, MembraneQuadrature::Reduced, &LOCKING_TBARS),
        (level + 1, MembraneQuadrature::Full, &FINE_LOCKING_TBARS),
    ];
    for (l, rule, tbars) in sequences {
        let steps = membrane_locking(l, Parameters::default().quadrature_degree, rule, tbars)?;
        writeln!(
            md,
            "\n**Membrane locking, level {l}, membrane quadrature {rule}** (Φ = 0.15, β = 1, v̄ = 0.95, relative residual below {LOCKING_TOLERANCE:.0e}; t̄ = {:.0e} from the flat cap, each next t̄ solved from the previous state)\n",
            tbars[0]
        )
        .ok();
        writeln!(md, "| t̄ | Y R²/B_f | outcome | iterations | Ē | E_bend | E_strain | E_strain/E | n_neg | κ | λ̄ of min \\|λ\\| / λ̄_max | solve (s) | κ (s) |").ok();
        writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|").ok();
        for s in &steps {
            let young = 1.0 / s.parameters.tbar.powi(2);
            match &s.result {
                Ok(m) => {
                    passed &= m.sound();
                    writeln!(
                        md,
                        "| {:.0e} | {young:.0e} | converged{} | {} | {:.6} | {:.6} | {:.3e} | {:.2e} | {} | {} | {} | {:.1} | {:.1} |",
                        s.parameters.tbar,
                        if m.sound() { "" } else { " — CHECK FAILED" },
                        s.iterations,
                        m.scalars.energy,
                        m.scalars.bending,
                        m.scalars.strain,
                        m.scalars.strain / m.scalars.energy,
                        m.eq.n_neg,
                        m.kappa_cell(),
                        m.extremes_cell(),
                        s.wall_s,
                        m.condition_s
                    )
                    .ok();
                }
                Err(why) => {
                    writeln!(
                        md,
                        "| {:.0e} | {young:.0e} | failed: {} | {} | | | | | | | | {:.1} | |",
                        s.parameters.tbar,
                        cell(&why.to_string()),
                        s.iterations,
                        s.wall_s
                    )
                    .ok();
                }
            }
        }
        let converged: Vec<(f64, &Measured)> = steps
            .iter()
            .filter_map(|s| s.result.as_ref().ok().map(|m| (s.parameters.tbar, m)))
            .collect();
        if let (Some(first), Some(last)) = (converged.first(), converged.last()) {
            writeln!(
                md,
                "\nFrom t̄ = {:.0e} to {:.0e}: Ē {:+.3e} (relative {:+.2e}), E_strain/E from {:.2e} to {:.2e}.",
                first.0,
                last.0,
                last.1.scalars.energy - first.1.scalars.energy,
                last.1.scalars.energy / first.1.scalars.energy - 1.0,
                first.1.scalars.strain / first.1.scalars.energy,
                last.1.scalars.strain / last.1.scalars.energy
            )
            .ok();
        }
    }
    Ok(Section {
        name: "stiff-cases",
        passed,
        markdown: md,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stiff_case_converges_soundly_with_a_condition_estimate() {
        let case = StiffCase {
            label: "level-2 composite".into(),
            level: 2,
            parameters: Parameters {
                solid_fraction: Some(0.15),
                tbar: 1e-2,
                ..Parameters::default()
            },
            start: Start::FlatCap,
            vbar: 0.95,
        };
        let outcome = run_case(&case).unwrap();
        let m = outcome
            .result
            .as_ref()
            .expect("the level-2 composite converges");
        assert!(outcome.honest() && m.sound(), "{outcome:?}");
        assert!(outcome.solid_faces > 0 && outcome.iterations > 0);
        assert!((outcome.young - 1e4).abs() < 1e-6 * 1e4, "Y R²/B_f = β/t̄²");
        assert!(m.eq.last.residual < 1e-10);
        assert!(
            m.scalars.energy.is_finite() && m.scalars.energy > 1.0,
            "Ē = {}",
            m.scalars.energy
        );
        let k = m.condition.as_ref().expect("a condition estimate");
        assert!(k.kappa.is_finite() && k.kappa > 1.0, "{k:?}");
        assert!(k.largest > 1e3 * k.smallest.abs(), "{k:?}");
    }

    /// The locking sequence of this study on level 3, reduced membrane by
    /// default (4 minutes on one thread): prints Ē, E_strain and iterations per t̄.
    #[test]
    #[ignore]
    fn locking_sequence() {
        // LOCKING_RULE=full gives the reference sequence with the same printout.
        let level: u32 = std::env::var("LOCKING_LEVEL").map_or(3, |s| s.parse().unwrap());
        let rule: MembraneQuadrature = std::env::var("LOCKING_RULE")
            .map_or(MembraneQuadrature::Reduced, |s| s.parse().unwrap());
        let steps = membrane_locking(
            level,
            Parameters::default().quadrature_degree,
            rule,
            &LOCKING_TBARS,
        )
        .unwrap();
        println!("level {level}, membrane quadrature {rule}, tolerance {LOCKING_TOLERANCE:e}");
        println!("tbar  E  E_bend  E_strain  n_neg  iterations  lambda_min/lambda_max  solve_s");
        for s in &steps {
            match &s.result {
                Ok(m) => println!(
                    "{:.0e} {:.6} {:.6} {:.3e} {} {} {:?} {:.1}",
                    s.parameters.tbar,
                    m.scalars.energy,
                    m.scalars.bending,
                    m.scalars.strain,
                    m.eq.n_neg,
                    s.iterations,
                    m.condition.as_ref().map(|c| (c.smallest, c.largest)),
                    s.wall_s
                ),
                Err(why) => println!(
                    "{:.0e} failed after {}: {why}",
                    s.parameters.tbar, s.iterations
                ),
            }
        }
        assert!(steps.iter().all(|s| s.result.is_ok()));
    }
}
