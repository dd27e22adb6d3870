//! `vesicle analyze RUN.h5 [--state K | --all] [--store]`: the shape features and the shape
//! class of a stored state's solid domain ([`vesicle::analysis`]).
//!
//! The vesicle is rebuilt from the run's recipe ([`RunFile::vesicle`], checked bit for
//! bit against the stored reference net) and analysed at the stored control points, so
//! the limit surface is exactly the solved one and material points are located on the
//! run's own reference. The human form is a short table (class, decisions, scalar
//! features, the radial wrinkle profile, the rim peaks); `--json` adds every sampled
//! profile (spectra at four radii, the rim curvature profile, the crumple ring).
//!
//! `--store` writes every feature into the run file as the group `/analysis/NNNNNN`
//! (NNNNNN the state, docs/hdf5-layout.md) with [`annotate`] (`--all`: every state's
//! group in one [`annotate_groups`]): copied, written and renamed, never edited in
//! place, and only for a run marked complete. The group is
//! beside `/states`, not inside a state, because a state's members are its per-vertex
//! arrays (read as such by `RunFile::field`) and its attributes feed the branch table,
//! which demands every later state to carry them.
//!
//! [`RunFile::vesicle`]: vesicle::io::run_file::RunFile::vesicle

use super::{stored_state, Report};
use clap::Args;
use std::io::Write as _;
use std::path::PathBuf;
use vesicle::analysis::{analyze, Analysis, AnalysisError};
use vesicle::error::Result;
use vesicle::io::run_file::{annotate, annotate_groups, Annotation, Array, RunFile, Scalar};

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// The run file (written by `vesicle solve -o RUN.h5` or `vesicle trace`).
    #[arg(value_name = "RUN.h5")]
    run: PathBuf,
    /// The state to analyse (default: the last one).
    #[arg(long, value_name = "K", conflicts_with = "all")]
    state: Option<usize>,
    /// Analyse every state of the run (with --store: store every one); the report
    /// lists each state's class.
    #[arg(long)]
    all: bool,
    /// Store the features in the run file as /analysis/NNNNNN (the run must be
    /// complete; the file is replaced atomically).
    #[arg(long)]
    store: bool,
}

/// Radii (r/W) whose spectra the JSON form lists.
const SPECTRUM_RADII: [f64; 4] = [0.25, 0.5, 0.75, 0.95];

#[derive(serde::Serialize)]
struct Spectrum {
    r: f64,
    /// a_m/W for m = 0..=M.
    amplitudes: Vec<f64>,
}

/// The group of state k's analysis in the run file.
pub fn analysis_group(k: usize) -> String {
    format!("analysis/{k:06}")
}

pub fn run(args: &AnalyzeArgs, json: bool) -> Result<Report> {
    if args.all {
        return run_all(args);
    }
    let (run, stored) = stored_state(&args.run, args.state)?;
    if run.parameters().solid_fraction.is_none() {
        return Err(AnalysisError::NoSolidInRun {
            path: run.path().to_string(),
        }
        .into());
    }
    let vesicle = run.vesicle()?;
    let a = analyze(&vesicle, &stored.state.x)?;
    let path = run.path().to_string();
    drop(run);
    let stored_group = if args.store {
        let group = analysis_group(stored.index);
        annotate(&args.run, &group, &annotation(&a))?;
        Some(format!("/{group}"))
    } else {
        None
    };

    let c = &a.classification;
    let d = &a.deflection;
    let mut report = Report::new(format!(
        "shape analysis of state {} of {path} (v̄ = {}): {} (margin {:.3})",
        stored.index,
        stored.scalars.vbar,
        c.class.name(),
        c.margin
    ));
    report.put("run", &path)?;
    report.put("state", stored.index)?;
    report.put("vbar", stored.scalars.vbar)?;
    report.put("class", c.class)?;
    report.put("margin", c.margin)?;
    report.put("decisions", &c.path)?;
    report.put("solid_radius_over_r", a.solid_radius_over_r)?;
    report.put("mean_abs_h_r", a.curvature.mean_abs_h)?;
    report.put("mean_abs_k_r2", a.curvature.mean_abs_k)?;
    report.put("strain_fraction", a.strain_fraction)?;
    report.put("turning_angle", a.curvature.turning_angle)?;
    report.put("bend_direction", a.curvature.bend_direction)?;
    report.put("principal_bends_r", a.curvature.principal_bends)?;
    report.put("wrinkle_length_over_w", d.wrinkle_length)?;
    report.put("wrinkle_onset_over_w", d.wrinkle_onset)?;
    report.put("wrinkle_number", d.wrinkle_number)?;
    report.put("mode_concentration", d.concentration)?;
    report.put("max_wrinkle_slope", d.max_slope)?;
    report.put("max_nonaxisymmetry", d.max_nonaxisymmetry)?;
    report.put("rim_median_kappa_r", a.rim.median_kappa)?;
    report.put("rim_peaks", &a.rim.peaks)?;
    report.put("crumples", a.crumples.count)?;
    report.put("crumple_max_k_w2", a.crumples.max_k)?;
    report.put("stored", stored_group)?;
    report.put("radial_profile", &d.profile)?;
    if json {
        report.put("max_mode", d.max_mode)?;
        let spectra: Vec<Spectrum> = SPECTRUM_RADII
            .iter()
            .map(|&r| {
                let (i, s) = d
                    .profile
                    .iter()
                    .enumerate()
                    .min_by(|x, y| (x.1.r - r).abs().total_cmp(&(y.1.r - r).abs()))
                    .expect("the profile has radii");
                Spectrum {
                    r: s.r,
                    amplitudes: d.spectra[i].clone(),
                }
            })
            .collect();
        report.put("spectra", spectra)?;
        report.put("rim_profile", &a.rim.samples)?;
        report.put("crumple_ring_k_w2", &a.crumples.ring_k)?;
        report.put("deformed_frame", a.frame)?;
    }
    Ok(report)
}

/// `--all`: every state's class (and, with `--store`, its stored features), one
/// progress line per state on stderr.
fn run_all(args: &AnalyzeArgs) -> Result<Report> {
    let run = RunFile::open(&args.run)?;
    if run.parameters().solid_fraction.is_none() {
        return Err(AnalysisError::NoSolidInRun {
            path: run.path().to_string(),
        }
        .into());
    }
    let vesicle = run.vesicle()?;
    let path = run.path().to_string();
    let mut analyses = Vec::new();
    for k in 0..run.n_states() {
        let stored = run.state(k)?;
        let a = analyze(&vesicle, &stored.state.x)?;
        let c = &a.classification;
        let _ = writeln!(
            std::io::stderr(),
            "state {k}: v̄ = {}: {} (margin {:.3})",
            stored.scalars.vbar,
            c.class.name(),
            c.margin
        );
        analyses.push((k, stored.scalars.vbar, a));
    }
    drop(run);
    if args.store {
        let groups: Vec<(String, Annotation)> = analyses
            .iter()
            .map(|(k, _, a)| (analysis_group(*k), annotation(a)))
            .collect();
        annotate_groups(&args.run, &groups)?;
    }
    #[derive(serde::Serialize)]
    struct Row {
        state: usize,
        vbar: f64,
        class: &'static str,
        margin: f64,
    }
    let rows: Vec<Row> = analyses
        .iter()
        .map(|(k, vbar, a)| Row {
            state: *k,
            vbar: *vbar,
            class: a.classification.class.name(),
            margin: a.classification.margin,
        })
        .collect();
    let mut report = Report::new(format!(
        "shape analysis of the {} states of {path}{}",
        rows.len(),
        if args.store {
            " (stored as /analysis/NNNNNN)"
        } else {
            ""
        }
    ));
    report.put("run", &path)?;
    report.put("states", &rows)?;
    report.put("stored", args.store)?;
    Ok(report)
}

/// Every feature as scalars, strings and arrays for the run file.
fn annotation(a: &Analysis) -> Annotation {
    let d = &a.deflection;
    let c = &a.curvature;
    let f = Scalar::Float;
    let mut scalars = vec![
        ("class_code", Scalar::Int(a.classification.class.code())),
        ("margin", f(a.classification.margin)),
        ("solid_radius", f(a.solid_radius)),
        ("solid_radius_over_r", f(a.solid_radius_over_r)),
        ("mean_abs_h_r", f(c.mean_abs_h)),
        ("mean_abs_k_r2", f(c.mean_abs_k)),
        ("strain_fraction", f(a.strain_fraction)),
        ("turning_angle", f(c.turning_angle)),
        ("bend_direction", f(c.bend_direction)),
        ("principal_bend_1_r", f(c.principal_bends[0])),
        ("principal_bend_2_r", f(c.principal_bends[1])),
        ("wrinkle_length_over_w", f(d.wrinkle_length)),
        ("max_wrinkle_slope", f(d.max_slope)),
        ("max_nonaxisymmetry", f(d.max_nonaxisymmetry)),
        ("max_mode", Scalar::Int(d.max_mode as i64)),
        ("rim_median_kappa_r", f(a.rim.median_kappa)),
        ("rim_peaks", Scalar::Int(a.rim.peaks.len() as i64)),
        ("crumples", Scalar::Int(a.crumples.count as i64)),
        ("crumple_max_k_w2", f(a.crumples.max_k)),
    ];
    // Absent features are left out, never written as NaN (docs/hdf5-layout.md).
    for (name, value) in [
        ("wrinkle_onset_over_w", d.wrinkle_onset),
        ("wrinkle_number", d.wrinkle_number),
        ("mode_concentration", d.concentration),
    ] {
        if let Some(x) = value {
            scalars.push((name, f(x)));
        }
    }
    let column = |name: &str, data: Vec<f64>| Array {
        name: name.into(),
        shape: vec![data.len()],
        data,
    };
    let p = &d.profile;
    let rim = &a.rim.samples;
    let arrays = vec![
        column("profile_r", p.iter().map(|s| s.r).collect()),
        column("profile_amplitude", p.iter().map(|s| s.amplitude).collect()),
        column("profile_slope", p.iter().map(|s| s.slope).collect()),
        column(
            "profile_nonaxisymmetry",
            p.iter().map(|s| s.nonaxisymmetry).collect(),
        ),
        column("profile_mode", p.iter().map(|s| s.mode as f64).collect()),
        column(
            "profile_concentration",
            p.iter().map(|s| s.concentration).collect(),
        ),
        Array {
            name: "spectra".into(),
            shape: vec![d.spectra.len(), d.max_mode + 1],
            data: d.spectra.iter().flatten().copied().collect(),
        },
        column("rim_phi", rim.iter().map(|s| s.phi).collect()),
        column("rim_kappa_r", rim.iter().map(|s| s.kappa).collect()),
        column("rim_h_r", rim.iter().map(|s| s.h).collect()),
        column("rim_k_r2", rim.iter().map(|s| s.k).collect()),
        column("peak_phi", a.rim.peaks.iter().map(|s| s.phi).collect()),
        column("peak_ratio", a.rim.peaks.iter().map(|s| s.ratio).collect()),
        column("crumple_ring_k_w2", a.crumples.ring_k.clone()),
    ];
    Annotation {
        scalars: scalars
            .into_iter()
            .map(|(n, v)| (n.to_string(), v))
            .collect(),
        strings: vec![("class".into(), a.classification.class.name().into())],
        arrays,
    }
}
