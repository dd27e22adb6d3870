//! The fluid branches traced by pseudo-arclength continuation: the prolate
//! from v̄ = 0.97 down to 0.6 and the oblate from 0.97 down to 0.55 on one icosphere
//! level, every accepted state against the independent axisymmetric reference
//! ([`vesicle::validation::axisymmetric::branch`], 48 modes), the physical stability
//! count along both, the branch points located on it, and the prolate/oblate energy
//! crossing ([`vesicle::analysis::crossing`], cubic Hermite in v̄ with
//! dĒ/dv̄ = P̄/6) against the reference crossing
//! ([`vesicle::validation::axisymmetric::prolate_oblate_crossing`]). It also writes the
//! branch diagram Ē(v̄) with stable and unstable parts.
//!
//! Both traces start from an ellipsoid (aspect 1.5 and 0.6) solved in the
//! stationary mode (the oblate at 0.97 is a saddle, which the minimizer would leave
//! for the prolate) and use the CLI's defaults otherwise, with `ds_max` = 0.03 so
//! that the crossing is bracketed by states 0.02 apart in v̄.
//!
//! Pass: every state converged, energies within `ENERGY_TOLERANCE` of the reference,
//! the prolate stable all along, the oblate's branch point found with n_neg 2 → 0,
//! and the crossing within `CROSSING_TOLERANCE` of the reference's.

use super::{Section, StudyError};
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;
use vesicle::analysis::crossing::{self, Branch as CrossingBranch, BranchState};
use vesicle::error::Result;
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, ReducedScalars, Targets, Vesicle};
use vesicle::numerics::continuation::{Flow, Settings, Sign, SpecialPoint};
use vesicle::render::plot::{BranchPoint, Figure, PointKind, Series, SpecialPoint as Marker};
use vesicle::solve::newton::{Mode, NewtonSettings, NewtonSolver};
use vesicle::solve::trace::{trace_vesicle, Anchoring, Continued, Departure, TracedState};
use vesicle::validation::axisymmetric::{self, Branch};

/// Relative energy error allowed on level 4 (measured: ≤ 5e-5 for direct solves,
/// RESULTS.md "fluid branches").
const ENERGY_TOLERANCE: f64 = 1e-4;
/// |v̄ crossing − reference| allowed.
const CROSSING_TOLERANCE: f64 = 1e-4;

/// One traced state, in reduced units.
struct Row {
    vbar: f64,
    energy: f64,
    tension: f64,
    pressure: f64,
    n_neg: usize,
    iterations: usize,
    step_s: f64,
}

struct Traced {
    rows: Vec<Row>,
    branch_points: Vec<SpecialPoint>,
    folds: usize,
    rejected: usize,
    wall_s: f64,
    failure: Option<StudyError>,
}

fn trace_branch(level: u32, aspect: f64, vbar_end: f64) -> Result<Traced> {
    let ellipsoid = icosphere(level)?.ellipsoid(aspect);
    let vesicle = Vesicle::new(&ellipsoid, Parameters::default())?;
    let settings = NewtonSettings {
        mode: Mode::Stationary,
        ..NewtonSettings::default()
    };
    let mut solver = NewtonSolver::new(&vesicle, settings)?;
    let start = solver.start_at(&ellipsoid.vertices);
    let vbar0 = 0.97;
    let targets = Targets::at(&vesicle, vbar0);
    let t0 = Instant::now();
    let start = match solver.solve(start, targets) {
        Ok(eq) => eq,
        Err(f) => {
            return Ok(Traced {
                rows: Vec::new(),
                branch_points: Vec::new(),
                folds: 0,
                rejected: 0,
                wall_s: t0.elapsed().as_secs_f64(),
                failure: Some(StudyError::from(f).in_stage("start")),
            })
        }
    };
    let trace_settings = Settings {
        ds: 0.02,
        ds_max: 0.03,
        lambda_min: vbar_end,
        null_space_dimension: 2,
        ..Settings::default()
    };
    let mut rows = Vec::new();
    let mut last = Instant::now();
    let result = trace_vesicle(
        &mut solver,
        Continued::VBAR,
        Departure::State {
            start: &start,
            lambda0: vbar0,
            direction: Sign::Minus,
        },
        trace_settings,
        Anchoring::MOVING,
        |s: &TracedState<'_>| {
            let eq = s.equilibrium;
            let scalars = ReducedScalars::of(&vesicle, &eq.energies, &eq.state);
            rows.push(Row {
                vbar: s.vbar,
                energy: scalars.energy,
                tension: scalars.tension,
                pressure: scalars.pressure,
                n_neg: eq.n_neg,
                iterations: s.iterations,
                step_s: last.elapsed().as_secs_f64(),
            });
            last = Instant::now();
            Ok(())
        },
        |_| Flow::Continue,
    );
    let wall_s = t0.elapsed().as_secs_f64();
    Ok(match result {
        Ok(trace) => Traced {
            rows,
            branch_points: trace.branch_points,
            folds: trace.folds.len(),
            rejected: trace.rejected_steps,
            wall_s,
            failure: None,
        },
        Err(e) => Traced {
            rows,
            branch_points: Vec::new(),
            folds: 0,
            rejected: 0,
            wall_s,
            failure: Some(StudyError::from(e)),
        },
    })
}

fn median(mut x: Vec<f64>) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

fn crossing_branch(name: &str, rows: &[Row]) -> CrossingBranch {
    CrossingBranch {
        name: name.into(),
        states: rows
            .iter()
            .enumerate()
            .map(|(index, r)| BranchState {
                index,
                vbar: r.vbar,
                energy: r.energy,
                pressure: r.pressure,
                tension: r.tension,
                n_neg: r.n_neg,
                stable: r.n_neg == 0,
            })
            .collect(),
    }
}

fn branch_series(label: &str, rows: &[Row]) -> Series {
    Series::new(
        label,
        rows.iter()
            .map(|r| BranchPoint::new(r.vbar, r.energy, r.n_neg == 0))
            .collect(),
    )
}

/// The study on icosphere `level`, writing the branch diagram to `figure`.
pub fn fluid_traces(level: u32, figure: &Path) -> Result<Section> {
    let t0 = Instant::now();
    let mut md = String::new();
    let mut passed = true;
    let mut traced = Vec::new();
    for (branch, aspect, end, name) in [
        (Branch::Prolate, 1.5, 0.6, "prolate"),
        (Branch::Oblate, 0.6, 0.55, "oblate"),
    ] {
        let t = trace_branch(level, aspect, end)?;
        let vbars: Vec<f64> = t.rows.iter().map(|r| r.vbar).collect();
        let reference = axisymmetric::branch(branch, &vbars, 48).ok();
        let errors: Vec<f64> = match &reference {
            Some(shapes) => t
                .rows
                .iter()
                .zip(shapes)
                .map(|(r, s)| (r.energy - s.energy) / s.energy)
                .collect(),
            None => Vec::new(),
        };
        let worst = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        let unstable = t.rows.iter().filter(|r| r.n_neg > 0).count();
        let steps: Vec<f64> = t.rows.iter().skip(1).map(|r| r.step_s).collect();
        let iterations: Vec<f64> = t.rows.iter().skip(1).map(|r| r.iterations as f64).collect();
        writeln!(
            md,
            "**{name}** (level {level}, {} states, {} rejected steps, {} folds, wall {:.0} s, median {:.2} s and {} Newton iterations per step{}): max |Ē − Ē_ref|/Ē_ref = {worst:.2e}{}\n",
            t.rows.len(),
            t.rejected,
            t.folds,
            t.wall_s,
            median(steps),
            median(iterations),
            t.failure.as_ref().map_or(String::new(), |f| format!(", **failed: {f}**")),
            if reference.is_none() { " (no reference)" } else { "" },
        )
        .ok();
        writeln!(md, "| v̄ | Ē | Ē reference | rel. error | γ̄ | P̄ | n_neg |").ok();
        writeln!(md, "|---|---|---|---|---|---|---|").ok();
        for (k, r) in t.rows.iter().enumerate() {
            let (re, err) = match &reference {
                Some(s) => (format!("{:.8}", s[k].energy), format!("{:+.2e}", errors[k])),
                None => ("—".into(), "—".into()),
            };
            writeln!(
                md,
                "| {:.6} | {:.8} | {re} | {err} | {:.4} | {:.4} | {} |",
                r.vbar, r.energy, r.tension, r.pressure, r.n_neg
            )
            .ok();
        }
        for p in &t.branch_points {
            writeln!(
                md,
                "\nBranch point at v̄ = {:.8} (± {:.1e}, located: {}), n_neg {} → {}, crossing eigenvalue λ̄ = {:.2e}, null eigenvalues {:?}.",
                p.lambda,
                p.lambda_error,
                p.located,
                p.n_neg_before.map_or("?".into(), |n| n.to_string()),
                p.n_neg_after.map_or("?".into(), |n| n.to_string()),
                p.test_function,
                p.null_vectors.iter().map(|v| format!("{:.2e}", v.rayleigh)).collect::<Vec<_>>(),
            )
            .ok();
        }
        writeln!(md).ok();
        let ok = t.failure.is_none()
            && reference.is_some()
            && worst <= ENERGY_TOLERANCE
            && match branch {
                Branch::Prolate => unstable == 0 && t.branch_points.is_empty(),
                Branch::Oblate => t
                    .branch_points
                    .iter()
                    .any(|p| p.n_neg_before == Some(2) && p.n_neg_after == Some(0)),
            };
        passed &= ok;
        traced.push((name, t));
    }
    let (prolate, oblate) = (&traced[0].1, &traced[1].1);
    let reference = axisymmetric::prolate_oblate_crossing(0.62, 0.68, 48).ok();
    match crossing::compare(
        &crossing_branch("prolate", &prolate.rows),
        &crossing_branch("oblate", &oblate.rows),
    ) {
        Ok(c) if !c.crossings.is_empty() => {
            let x = &c.crossings[0];
            let (rv, re) = reference
                .as_ref()
                .map_or((f64::NAN, f64::NAN), |r| (r.vbar, r.energy));
            writeln!(
                md,
                "**Crossing** (`vesicle compare`'s Hermite interpolation of the traced states): v̄ = {:.8} (reference {rv:.8}, difference {:+.1e}; interpolation bound {:.1e}), Ē = {:.8} (reference {re:.8}), γ̄ = {:.4} (prolate) and {:.4} (oblate); the oblate is lower below.\n",
                x.vbar,
                x.vbar - rv,
                x.vbar_uncertainty.unwrap_or(f64::NAN),
                x.energy,
                x.tension_a,
                x.tension_b,
            )
            .ok();
            passed &= (x.vbar - rv).abs() <= CROSSING_TOLERANCE;
        }
        Ok(_) => {
            writeln!(md, "**Crossing**: none found over the shared v̄ range.\n").ok();
            passed = false;
        }
        Err(e) => {
            writeln!(md, "**Crossing**: {e}\n").ok();
            passed = false;
        }
    }
    let mut fig = Figure::new(900, 600)
        .title(&format!("fluid branches, icosphere level {level}"))
        .x_label("reduced volume v = 3V/(4πR^{3})")
        .y_label("energy E/8πB_{f}");
    for (name, t) in &traced {
        fig = fig.series(branch_series(name, &t.rows));
        for p in &t.branch_points {
            // Ē at the point, between the states that bracket it (the point's own
            // state is not kept by the study).
            let e = t
                .rows
                .windows(2)
                .find(|w| (w[0].vbar - p.lambda) * (w[1].vbar - p.lambda) <= 0.0)
                .map_or(f64::NAN, |w| {
                    let s = (p.lambda - w[0].vbar) / (w[1].vbar - w[0].vbar);
                    w[0].energy + s * (w[1].energy - w[0].energy)
                });
            fig = fig.special(Marker::new(
                p.lambda,
                e,
                PointKind::BranchPoint,
                "m = 2 pair",
            ));
        }
    }
    fig.save(figure)?;
    writeln!(
        md,
        "Figure: `{}` (solid: stable, dashed: unstable).",
        figure.display()
    )
    .ok();
    Ok(Section {
        name: "fluid-traces",
        passed,
        markdown: md,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
