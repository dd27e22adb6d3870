//! `vesicle compare A.h5 B.h5`: where the energies of two traced branches cross in v̄
//! (a first-order transition between coexisting shapes, e.g. prolate and oblate, roll
//! and fold), from the `/branch` tables of two run files, by
//! [`vesicle::analysis::crossing`] (Hermite interpolation with dĒ/dv̄ = P̄/6 on
//! every segment monotone in v̄, so folded branches are handled).
//!
//! Decisions:
//! - **Same vesicle.** A crossing means something only between states of one physical
//!   system: the physical parameters stored as root attributes must agree to a
//!   relative [`SAME_PARAMETER`] — Φ (a fluid and a composite never compare), c̄0, and
//!   with a solid t̄, β, ν (a pure fluid's file carries defaults for those that no
//!   term uses, so they are not compared there). Otherwise the error names the field
//!   and both values. The discretization may differ (mesh, quadrature degree): it is
//!   reported (`same_mesh`, each run's mesh and `quadrature_degree`), not refused,
//!   because comparing levels is how one converges a crossing.
//! - **Incomplete runs** (a trace still running, or killed) are compared with a
//!   warning on stderr: the states a run file counts are final (see
//!   [`vesicle::io::run_file`]).
//! - **No overlap in v̄** is an answer, not an input mistake: `result` is
//!   `no overlap`, `overlap` and `crossings` are empty, exit code 0. A run with fewer
//!   than 2 states, or whose states all have one v̄, cannot be interpolated: an error.
//! - Branches A and B are named `a` and `b` in the output (`lower_below`,
//!   `lower_above`, `lower`); ΔĒ is Ē_A − Ē_B.
//!
//! To see the two branches, `vesicle plot A.h5 B.h5 -o branches.png` draws both from
//! the same tables.

use super::{shown, Report};
use clap::Args;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use vesicle::analysis::crossing::{compare, Branch, Comparison, Which};
use vesicle::error::{Error, Result};
use vesicle::io::run_file::RunFile;

/// Relative agreement required of the physical parameters of the two runs.
pub const SAME_PARAMETER: f64 = 1e-12;

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The first run file (branch A), written by `vesicle trace` or `vesicle solve`.
    #[arg(value_name = "A.h5")]
    a: PathBuf,
    /// The second run file (branch B).
    #[arg(value_name = "B.h5")]
    b: PathBuf,
}

/// One run as the report shows it.
#[derive(serde::Serialize)]
struct RunSummary {
    run: String,
    states: usize,
    complete: bool,
    segments: usize,
    vbar_range: [f64; 2],
    mesh: String,
    mesh_level: Option<u32>,
    vertices: usize,
    quadrature_degree: u32,
}

/// The branch of a run file: its `/branch` rows in state order.
pub(super) use vesicle::campaign::collect::branch_of;

/// Refuses two runs of different vesicles (module doc), naming the first field that
/// differs.
fn check_same_vesicle(a: &RunFile, b: &RunFile) -> Result<()> {
    let (pa, pb) = (a.parameters(), b.parameters());
    let differ = |x: f64, y: f64| (x - y).abs() > SAME_PARAMETER * x.abs().max(y.abs());
    let refuse = |field: &'static str, value_a: String, value_b: String| {
        Err(Error::DifferentSystems {
            field,
            path_a: a.path().to_string(),
            value_a,
            path_b: b.path().to_string(),
            value_b,
            tolerance: SAME_PARAMETER,
        })
    };
    let phi = |p: Option<f64>| p.map_or_else(|| "none (a pure fluid)".into(), |x| x.to_string());
    match (pa.solid_fraction, pb.solid_fraction) {
        (None, None) => {}
        (Some(x), Some(y)) if !differ(x, y) => {}
        (x, y) => return refuse("solid_fraction", phi(x), phi(y)),
    }
    let mut fields = vec![(
        "spontaneous_curvature",
        pa.spontaneous_curvature,
        pb.spontaneous_curvature,
    )];
    if pa.solid_fraction.is_some() {
        fields.extend([
            ("tbar", pa.tbar, pb.tbar),
            ("beta", pa.beta, pb.beta),
            ("poisson", pa.poisson, pb.poisson),
        ]);
    }
    match fields.into_iter().find(|&(_, x, y)| differ(x, y)) {
        Some((field, x, y)) => refuse(field, x.to_string(), y.to_string()),
        None => Ok(()),
    }
}

fn summary(run: &RunFile, branch: &Branch, segments: usize) -> Result<RunSummary> {
    let header = run.header();
    let range = branch
        .states
        .iter()
        .fold([f64::INFINITY, f64::NEG_INFINITY], |r, s| {
            [r[0].min(s.vbar), r[1].max(s.vbar)]
        });
    Ok(RunSummary {
        run: run.path().to_string(),
        states: branch.states.len(),
        complete: run.is_complete(),
        segments,
        vbar_range: range,
        mesh: header.mesh_name.clone(),
        mesh_level: header.mesh_level,
        vertices: run.mesh()?.reference_points.len(),
        quadrature_degree: header.parameters.quadrature_degree,
    })
}

/// Opens a run, warning when it is not complete.
fn open(path: &Path) -> Result<RunFile> {
    let run = RunFile::open(path)?;
    if !run.is_complete() {
        // Nothing sensible is left to do if stderr itself is gone.
        let _ = writeln!(
            std::io::stderr(),
            "warning: {} is not complete (a run still going or interrupted); comparing its {} stored states",
            shown(path),
            run.n_states()
        );
    }
    Ok(run)
}

/// The title line: the answer in words.
fn title(c: &Comparison) -> String {
    match (&c.overlap, c.crossings.as_slice(), c.lower) {
        (None, ..) => "no overlap in v̄: the branches share no reduced volume".into(),
        (Some(_), [], Some(lower)) => format!(
            "no crossing: branch {} is lower wherever both exist",
            match lower {
                Which::A => "A",
                Which::B => "B",
            }
        ),
        (Some(_), [], None) => "no crossing (the lower branch depends on the segment)".into(),
        (Some(_), crossings, _) => crossings
            .iter()
            .map(|x| format!("Ē_A = Ē_B at v̄ = {:.6} (Ē = {:.6})", x.vbar, x.energy))
            .collect::<Vec<_>>()
            .join("; "),
    }
}

pub fn run(args: &CompareArgs) -> Result<Report> {
    let (run_a, run_b) = (open(&args.a)?, open(&args.b)?);
    check_same_vesicle(&run_a, &run_b)?;
    let (a, b) = (branch_of(&run_a)?, branch_of(&run_b)?);
    let comparison = compare(&a, &b)?;
    let same_mesh = {
        let (ma, mb) = (run_a.mesh()?, run_b.mesh()?);
        ma.faces == mb.faces && ma.input_points == mb.input_points
    };

    let mut report = Report::new(title(&comparison));
    report.put("a", summary(&run_a, &a, comparison.segments_a)?)?;
    report.put("b", summary(&run_b, &b, comparison.segments_b)?)?;
    report.put("same_mesh", same_mesh)?;
    report.put("parameters", run_a.parameters())?;
    let result = match (&comparison.overlap, comparison.crossings.len()) {
        (None, _) => "no overlap",
        (Some(_), 0) => "no crossing",
        _ => "crossing",
    };
    report.put("result", result)?;
    report.put("overlap", comparison.overlap)?;
    report.put("crossings", &comparison.crossings)?;
    report.put("lower", comparison.lower)?;
    report.put("closest", comparison.closest)?;
    report.put("overlaps", &comparison.overlaps)?;
    Ok(report)
}
