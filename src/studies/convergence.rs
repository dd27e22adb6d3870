//! Error against run time: Ē, γ̄ and P̄ of two equilibria on icosphere levels
//! (default 3..=5) against the converged value, with the observed order of
//! convergence and the wall time of each solve.
//!
//! The cases:
//! - a pure-fluid prolate at v̄ = 0.8, solved as [`super::fluid_branches`] solves
//!   it (from the aspect-1.5 ellipsoid, stationary mode). It has an independent
//!   reference, the axisymmetric solution of [`vesicle::validation::axisymmetric`]
//!   (48 sine modes, converged to ~1e-14), against which the error is exact;
//! - a composite (Φ = 0.15, t̄ = 1e-2, β = 1, ν = 1/3) at v̄ = 0.95. The coarsest
//!   level is solved as [`super::composite_states`] solves it (from the flat cap,
//!   minimizing: the minimizer converges first to the axisymmetric saddle, n_neg = 2,
//!   and escapes it to the stable, roll-like quasi-prolate, [`vesicle::solve::newton`]
//!   step 4); every finer level is its coarser neighbour refined
//!   ([`Vesicle::refined`]) and solved from the coarser equilibrium, subdivided. So
//!   the solid's rim and reference are those labelled on the coarsest level at every
//!   level: the levels discretize one continuous problem, and the differences are
//!   discretization error alone (with each level's own flat cap, the rim moves with
//!   the level, and level 5 stayed on the saddle: see below). Every level must end
//!   with n_neg = 0 and the same shape class ([`vesicle::analysis::analyze`]); a level
//!   that lands elsewhere is reported as it is and fails the study. No axisymmetric
//!   reference exists.
//!
//! The fluid's levels are solved independently from the same kind of start, so a
//! level's wall time is the whole cost of its accuracy; the composite's is the sum
//! over the levels up to it (its start is the coarser solution). The time is of the
//! solves alone (not of building the Loop tables and the solver), on the threads of
//! the rayon pool.
//!
//! The converged value q∞ is the Richardson extrapolation of the three finest levels
//! ([`richardson`]): icosphere levels halve the mesh size h, so with q_L = q∞ + C hᴾ
//! the successive differences d₁ = q_{L−1} − q_{L−2}, d₂ = q_L − q_{L−1} give the
//! observed order p = log₂(d₁/d₂) and q∞ = q_L + d₂/(2ᵖ − 1). It is only defined when
//! the differences shrink with one sign (monotone convergence); otherwise the cells
//! say so.
//!
//! Tolerances, from the first run (levels 3-5, one thread, `RAYON_NUM_THREADS=1
//! vesicle validate --suite full --only convergence`): the fluid's level-5 Ē was
//! 7.2e-6 from the reference (bound 1e-4: the level-3 error is 1.5e-5, so the bound
//! catches a broken discretization, not the last digits), its observed order 1.55
//! (bound 1.5, the order the brief asked for; γ̄ and P̄ showed 4.0 and 3.9). Against
//! the reference the fluid errors decrease only with order 0.3-0.4 from level 4 to 5:
//! the levels converge (self-consistently) to values 6e-6 (Ē) and 2e-5 (γ̄, P̄) off
//! the reference. That floor is the fluid's tangential stabilization, measured in
//! validation/AXISYMMETRIC_CHECK.md (`python3 validation/axisymmetric_check.py` and
//! the `vesicle solve` runs listed there): an independent shape-equation solution
//! agrees with the reference to 1e-13; the quadrature degree moves Ē by < 1e-6 and
//! moving the valence-5 vertices off the axis does not remove the floor; but on one
//! level the returned state depends on the start and on its anchors by more than the
//! floor (level 4: +9.1e-6 as solved, +1.9e-6 after re-anchoring 29 times, +1.4e-6
//! from a relaxed level 3 subdivided), and the scale identity 2γ̄ = P̄v̄, exact at a
//! discrete equilibrium, is off by 1e-6 to 3e-5. The fluid's errors and orders are
//! therefore upper bounds of the discretization error; the table prints the scale
//! identity per level as the bias indicator. The composite, each level from its
//! own flat cap, failed: levels 3 and 4 escaped the saddle to the stable roll
//! (Ē = 1.111586, 1.110218), but at level 5 the minimizer stayed on the axisymmetric
//! saddle (n_neg = 2, no escape, class "cap", Ē = 1.120617, 344 iterations, 1717 s),
//! so there was no monotone triple; hence the refinement.

use super::composite::{cap_parameters, Sweep};
use super::{embed_figure, fluid_state, Section, StudyError};
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;
use vesicle::error::Result;
use vesicle::mesh::icosphere;
use vesicle::model::{ReducedScalars, State, Vesicle};
use vesicle::render::canvas::MarkerShape;
use vesicle::render::plot::{Figure, Scale, Series};
use vesicle::solve::newton::Equilibrium;
use vesicle::validation::axisymmetric::{self, Branch};

/// Reduced volume of the fluid prolate.
const PROLATE_VBAR: f64 = 0.8;
/// Height over diameter of the prolate's ellipsoidal start (as in fluid_branches).
const PROLATE_ASPECT: f64 = 1.5;
/// Reduced volume and thickness of the composite.
const COMPOSITE_VBAR: f64 = 0.95;
const COMPOSITE_TBAR: f64 = 1e-2;
/// Largest |relative error| of the fluid's finest-level Ē against the reference.
const ENERGY_TOLERANCE: f64 = 1e-4;
/// Smallest observed order of Ē.
const MIN_ORDER: f64 = 1.5;
/// Sine modes of the axisymmetric reference.
const REFERENCE_MODES: usize = 48;

/// Names of the measured quantities, in the order of [`Measured::values`].
const QUANTITIES: [&str; 3] = ["Ē", "γ̄", "P̄"];
/// The same for the plot, whose font has no macron.
const PLOT_QUANTITIES: [&str; 3] = ["E", "tension", "pressure"];

/// Observed order and converged value of three consecutive levels (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extrapolation {
    pub order: f64,
    pub limit: f64,
}

/// Richardson extrapolation of `q` on three consecutive levels, coarse to fine, the
/// mesh size halving from each to the next; `None` unless the differences have one
/// sign and shrink (else there is no asymptotic order to extrapolate with).
pub fn richardson(q: [f64; 3]) -> Option<Extrapolation> {
    let (d1, d2) = (q[1] - q[0], q[2] - q[1]);
    let ratio = d1 / d2;
    // NaN and ±∞ (d₂ = 0) fail this test too.
    if !(ratio > 1.0 && ratio.is_finite()) {
        return None;
    }
    let order = ratio.log2();
    Some(Extrapolation {
        order,
        limit: q[2] + d2 / (ratio - 1.0),
    })
}

/// One solved level.
struct Measured {
    level: u32,
    vertices: usize,
    /// Ē (bending + strain over 8πB_f), γ̄, P̄.
    values: [f64; 3],
    n_neg: usize,
    physical_escapes: usize,
    /// The solid's shape class, "—" for a fluid.
    class: String,
    iterations: usize,
    wall_s: f64,
}

/// A level and what became of it.
struct Level {
    level: u32,
    vertices: usize,
    outcome: std::result::Result<Measured, StudyError>,
    wall_s: f64,
}

/// One case: its levels, its reference (if any) and its extrapolation.
struct Case {
    name: &'static str,
    /// For the plot's legend.
    short: &'static str,
    levels: Vec<Level>,
    reference: Option<[f64; 3]>,
}

fn measured(vesicle: &Vesicle, level: u32, eq: &Equilibrium, wall_s: f64) -> Measured {
    let scalars = ReducedScalars::of(vesicle, &eq.energies, &eq.state);
    let class = if vesicle.solid.is_some() {
        vesicle::analysis::analyze(vesicle, &eq.state.x).map_or_else(
            |e| format!("analysis failed: {e}"),
            |a| a.classification.class.name().to_string(),
        )
    } else {
        "—".to_string()
    };
    Measured {
        level,
        vertices: vesicle.n_vertices(),
        values: [scalars.energy, scalars.tension, scalars.pressure],
        n_neg: eq.n_neg,
        physical_escapes: eq.physical_escapes,
        class,
        iterations: eq.iterations(),
        wall_s,
    }
}

fn prolate(levels: &[u32]) -> Result<Case> {
    let reference = axisymmetric::solve(Branch::Prolate, PROLATE_VBAR, REFERENCE_MODES)
        .ok()
        .map(|a| [a.energy, a.tension, a.pressure]);
    let mut out = Vec::new();
    for &level in levels {
        let state = fluid_state(level, PROLATE_ASPECT, PROLATE_VBAR)?;
        let v = &state.vesicle;
        out.push(Level {
            level,
            vertices: v.n_vertices(),
            outcome: state
                .result
                .as_ref()
                .map(|eq| measured(v, level, eq, state.wall_s))
                .map_err(|f| StudyError::Solve(f.clone())),
            wall_s: state.wall_s,
        });
    }
    Ok(Case {
        name: "Fluid prolate, v̄ = 0.8",
        short: "prolate",
        levels: out,
        reference,
    })
}

fn composite(levels: &[u32]) -> Result<Case> {
    let mut out = Vec::new();
    let mut vesicle = Vesicle::new(&icosphere(levels[0])?, cap_parameters(COMPOSITE_TBAR))?;
    // The coarser level's equilibrium, subdivided onto the current net.
    let mut start: Option<State> = None;
    let mut cumulative = 0.0;
    for (i, &level) in levels.iter().enumerate() {
        if i > 0 {
            let (finer, refined) = match start.take() {
                Some(s) => {
                    let (finer, refined) = vesicle.refined_with(&s)?;
                    (finer, Some(refined))
                }
                None => (vesicle.refined()?, None),
            };
            vesicle = finer;
            start = refined;
        }
        let mut sweep = Sweep::new(&vesicle)?;
        let row = match start.take() {
            Some(s) => sweep.solve_from(s, COMPOSITE_VBAR),
            None => sweep.solve(None, COMPOSITE_VBAR),
        };
        cumulative += row.as_ref().map_or(0.0, |r| r.wall_s);
        start = row.as_ref().ok().map(|r| r.eq.state.clone());
        out.push(Level {
            level,
            vertices: vesicle.n_vertices(),
            outcome: row.map(|row| measured(&vesicle, level, &row.eq, cumulative)),
            wall_s: cumulative,
        });
    }
    Ok(Case {
        name: "Composite Φ = 0.15, t̄ = 1e-2, v̄ = 0.95 (levels by refinement)",
        short: "composite",
        levels: out,
        reference: None,
    })
}

impl Case {
    /// The measured quantity `k` of three consecutive converged levels ending at
    /// position `end` of the levels (`None` if any failed or they are not consecutive).
    fn triple(&self, end: usize, k: usize) -> Option<[f64; 3]> {
        let rows = self.levels.get(end.checked_sub(2)?..=end)?;
        let mut q = [0.0; 3];
        for (i, row) in rows.iter().enumerate() {
            let m = row.outcome.as_ref().ok()?;
            if m.level != rows[0].level + i as u32 {
                return None;
            }
            q[i] = m.values[k];
        }
        Some(q)
    }
    /// Every level converged to a stable state (n_neg = 0) of one shape class.
    fn one_stable_state(&self) -> bool {
        let mut classes = self.levels.iter().map(|l| match &l.outcome {
            Ok(m) if m.n_neg == 0 => Some(m.class.as_str()),
            _ => None,
        });
        let first = classes.next().flatten();
        first.is_some() && classes.all(|c| c == first)
    }
    /// The extrapolation of quantity `k` from the three finest levels.
    fn extrapolation(&self, k: usize) -> Option<Extrapolation> {
        richardson(self.triple(self.levels.len().checked_sub(1)?, k)?)
    }
}

/// Relative deviation of `q` from `q0`.
fn relative(q: f64, q0: f64) -> f64 {
    (q - q0) / q0.abs()
}

fn error_cell(e: Option<f64>) -> String {
    e.map_or("—".to_string(), |e| format!("{e:+.2e}"))
}

/// Everything measured of one case.
fn case_markdown(md: &mut String, case: &Case) {
    writeln!(md, "**{}**\n", case.name).ok();
    writeln!(md, "| level | vertices | Ē | γ̄ | P̄ | Ē − ref | γ̄ − ref | P̄ − ref | Ē − extr. | γ̄ − extr. | P̄ − extr. | p(Ē) | p(γ̄) | p(P̄) | n_neg | escapes | shape | iterations | wall (s) |").ok();
    writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    .ok();
    let extrapolations: Vec<Option<Extrapolation>> =
        (0..3).map(|k| case.extrapolation(k)).collect();
    for (i, level) in case.levels.iter().enumerate() {
        let m = match &level.outcome {
            Ok(m) => m,
            Err(why) => {
                writeln!(
                    md,
                    "| {} | {} | failed: {why} | | | | | | | | | | | | | | | | {:.1} |",
                    level.level, level.vertices, level.wall_s
                )
                .ok();
                continue;
            }
        };
        let mut row = format!("| {} | {} |", m.level, m.vertices);
        for v in m.values {
            write!(row, " {v:.8} |").ok();
        }
        for k in 0..3 {
            let e = case.reference.map(|r| relative(m.values[k], r[k]));
            write!(row, " {} |", error_cell(e)).ok();
        }
        for (k, x) in extrapolations.iter().enumerate() {
            let e = x.map(|x| relative(m.values[k], x.limit));
            write!(row, " {} |", error_cell(e)).ok();
        }
        for k in 0..3 {
            let p = case.triple(i, k).and_then(richardson);
            write!(
                row,
                " {} |",
                p.map_or("—".to_string(), |p| format!("{:.2}", p.order))
            )
            .ok();
        }
        writeln!(
            row,
            " {} | {} | {} | {} | {:.1} |",
            m.n_neg, m.physical_escapes, m.class, m.iterations, m.wall_s
        )
        .ok();
        md.push_str(&row);
    }
    writeln!(md).ok();
    if case.reference.is_some() {
        scale_identity_markdown(md, case);
    }
}

/// The fluid's scale identity per level: E, A and V of the discrete fluid are
/// homogeneous of degree 0, 2 and 3 under X → sX (quadrature included), so at an
/// equilibrium of E + γA − PV, 2γ̄ = P̄v̄ exactly; what is left measures the tangential
/// stabilization's pull towards its anchor (validation/AXISYMMETRIC_CHECK.md), not the
/// discretization error.
fn scale_identity_markdown(md: &mut String, case: &Case) {
    let cells: Vec<String> = case
        .levels
        .iter()
        .filter_map(|l| l.outcome.as_ref().ok())
        .map(|m| {
            let [_, gamma, pressure] = m.values;
            let residual = (2.0 * gamma - pressure * PROLATE_VBAR) / (2.0 * gamma).abs();
            format!("level {} {residual:+.1e}", m.level)
        })
        .collect();
    writeln!(md, "Scale identity (2γ̄ − P̄v̄)/|2γ̄|, exactly 0 at a discrete equilibrium of a fluid: {}. It is the stabilization's bias: the fluid levels stop where the tangential stabilization (module doc of vesicle::solve::newton) holds them near their anchors, so their differences mix discretization error with anchor bias of the same size (validation/AXISYMMETRIC_CHECK.md).\n", cells.join(", ")).ok();
}

/// The converged values and orders of each quantity of a case.
fn summary_markdown(md: &mut String, case: &Case) {
    let finest = case
        .levels
        .iter()
        .rev()
        .find_map(|l| l.outcome.as_ref().ok());
    let fine_pair: Vec<&Measured> = case
        .levels
        .iter()
        .rev()
        .take(2)
        .filter_map(|l| l.outcome.as_ref().ok())
        .collect();
    for (k, name) in QUANTITIES.iter().enumerate() {
        let x = case.extrapolation(k);
        let reference = case.reference.map(|r| r[k]);
        // The two-level order against the exact value: log₂ of the ratio of errors.
        let order_vs_reference = match (reference, fine_pair.as_slice()) {
            (Some(r), [fine, coarse]) if fine.level == coarse.level + 1 => {
                let ratio = (coarse.values[k] - r) / (fine.values[k] - r);
                (ratio > 0.0).then(|| format!("{:.2}", ratio.log2()))
            }
            _ => None,
        };
        writeln!(
            md,
            "| {} | {name} | {} | {} | {} | {} | {} | {} |",
            case.short,
            reference.map_or("—".to_string(), |r| format!("{r:.8}")),
            x.map_or("not monotone".to_string(), |x| format!("{:.8}", x.limit)),
            x.map_or("—".to_string(), |x| format!("{:.2}", x.order)),
            order_vs_reference.unwrap_or_else(|| "—".to_string()),
            error_cell(finest.zip(reference).map(|(m, r)| relative(m.values[k], r))),
            error_cell(finest.zip(x).map(|(m, x)| relative(m.values[k], x.limit))),
        )
        .ok();
    }
}

/// |relative error| against wall time, one series per case and quantity: against the
/// reference where there is one, else against the extrapolation; the fluid energy
/// also against its extrapolation, to show how far the extrapolation is to be trusted.
fn error_figure(cases: &[Case]) -> Figure {
    let mut figure = Figure::new(900, 650)
        .title("relative error against wall time of the solve")
        .x_label("wall time of the solve (s)")
        .y_label("|relative error|")
        .x_scale(Scale::Log10)
        .y_scale(Scale::Log10);
    for case in cases {
        for (k, name) in PLOT_QUANTITIES.iter().enumerate() {
            let against_extrapolation = case.extrapolation(k).map(|x| x.limit);
            let mut curves = Vec::new();
            if let Some(r) = case.reference {
                curves.push((r[k], "axisym.", MarkerShape::Circle));
            }
            if let (Some(x), true) = (against_extrapolation, case.reference.is_none() || k == 0) {
                curves.push((x, "extrap.", MarkerShape::Square));
            }
            for (q0, what, marker) in curves {
                let points: Vec<(f64, f64)> = case
                    .levels
                    .iter()
                    .filter_map(|l| l.outcome.as_ref().ok())
                    .map(|m| (m.wall_s, relative(m.values[k], q0).abs()))
                    .filter(|&(t, e)| t > 0.0 && e > 0.0 && e.is_finite())
                    .collect();
                if !points.is_empty() {
                    let label = format!("{} {name} vs {what}", case.short);
                    figure = figure.series(Series::curve(&label, &points).markers(marker));
                }
            }
        }
    }
    figure
}

/// The study (module doc) on the given icosphere levels, with the error-against-time
/// plot written to `figure` (its directory created if missing).
pub fn convergence(levels: &[u32], figure: &Path) -> Result<Section> {
    let t0 = Instant::now();
    let cases = [prolate(levels)?, composite(levels)?];
    let mut md = String::new();
    let shown: Vec<String> = levels.iter().map(u32::to_string).collect();
    writeln!(
        md,
        "Levels run: {} on {} thread(s). Errors are relative, (q − q₀)/|q₀|, against the axisymmetric reference (ref) and the Richardson extrapolation of the three finest levels (extr.); p is the order observed on the level and the two before it.\n",
        shown.join(", "),
        rayon::current_num_threads()
    )
    .ok();
    for case in &cases {
        case_markdown(&mut md, case);
    }
    writeln!(md, "| case | quantity | reference | extrapolated | p (three finest) | p vs reference (two finest) | finest − ref | finest − extr. |").ok();
    writeln!(md, "|---|---|---|---|---|---|---|---|").ok();
    for case in &cases {
        summary_markdown(&mut md, case);
    }
    writeln!(md).ok();
    embed_figure(
        &mut md,
        &error_figure(&cases),
        figure,
        "relative error against wall time",
    )?;
    let passed = verdict(&cases, &mut md);
    Ok(Section {
        name: "convergence",
        passed,
        markdown: md,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// The tolerances of the study (justified in the module doc), stated and checked
/// below the tables: every level converged on one stable state; the fluid's finest-level Ē within [`ENERGY_TOLERANCE`] of
/// the reference; the energy's observed order at least [`MIN_ORDER`] in both cases.
fn verdict(cases: &[Case], md: &mut String) -> bool {
    let mut passed = true;
    for case in cases {
        let one = case.one_stable_state();
        passed &= one;
        writeln!(
            md,
            "- {}: every level converged to n_neg = 0 with one shape class: {}.",
            case.short,
            if one { "met" } else { "NOT met" }
        )
        .ok();
        let order = case.extrapolation(0).map(|x| x.order);
        let ok = order.is_some_and(|p| p >= MIN_ORDER);
        passed &= ok;
        writeln!(
            md,
            "- {}: observed order of Ē {} (must be ≥ {MIN_ORDER}): {}.",
            case.short,
            order.map_or("undefined".to_string(), |p| format!("{p:.2}")),
            if ok { "met" } else { "NOT met" }
        )
        .ok();
        if let Some(r) = case.reference {
            let finest = case.levels.last().and_then(|l| l.outcome.as_ref().ok());
            let error = finest.map(|m| relative(m.values[0], r[0]));
            let ok = error.is_some_and(|e| e.abs() < ENERGY_TOLERANCE);
            passed &= ok;
            writeln!(
                md,
                "- {}: finest-level Ē against the reference {} (must be below {ENERGY_TOLERANCE:.0e} in magnitude): {}.",
                case.short,
                error_cell(error),
                if ok { "met" } else { "NOT met" }
            )
            .ok();
        }
    }
    writeln!(md).ok();
    passed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn richardson_recovers_order_and_limit_of_a_power_law() {
        // q(h) = 2 − 0.3 h^1.7 + 0.01 h^3.4 on h = 1, 1/2, 1/4: the leading order with
        // a small higher-order term, as a discretization error looks.
        let q = |h: f64| 2.0 - 0.3 * h.powf(1.7) + 0.01 * h.powf(3.4);
        let x = richardson([q(1.0), q(0.5), q(0.25)]).unwrap();
        assert!((x.order - 1.7).abs() < 0.05, "order {}", x.order);
        assert!((x.limit - 2.0).abs() < 2e-3, "limit {}", x.limit);
        // Without the higher-order term both are exact.
        let exact = |h: f64| 2.0 - 0.3 * h.powf(1.7);
        let x = richardson([exact(1.0), exact(0.5), exact(0.25)]).unwrap();
        assert!((x.order - 1.7).abs() < 1e-12 && (x.limit - 2.0).abs() < 1e-12);
    }

    #[test]
    fn richardson_refuses_non_monotone_or_diverging_sequences() {
        assert_eq!(richardson([1.0, 1.1, 1.05]), None, "oscillating");
        assert_eq!(richardson([1.0, 1.1, 1.3]), None, "growing differences");
        assert_eq!(richardson([1.0, 1.0, 1.0]), None, "no differences");
        assert_eq!(richardson([1.0, 1.1, f64::NAN]), None);
    }
}
