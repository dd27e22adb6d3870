//! `vesicle trace`: follows a branch of equilibria in the reduced volume v̄, or in
//! another scalar parameter at fixed v̄, by pseudo-arclength continuation
//! ([`vesicle::solve::trace`]), through folds,
//! locating folds and branch points, and writes every accepted state and every
//! located point to a run file as it goes.
//!
//! The inputs are those of `vesicle solve` ([`super::solve`]: mesh, physics flags,
//! `--scene`, `--init`, one `--vbar` as the start), plus `--from RUN.h5[:STATE]` (the
//! same as `--init RUN.h5[:STATE]`: the stored state and its stabilization, an exact
//! restart, and the start v̄ is the stored state's). The start is converged by the
//! ordinary solver at its v̄ and then traced towards `--vbar-end` (the step that would
//! pass it is shortened to end on it and corrected at fixed v̄, so the last state is
//! at `--vbar-end` itself; should that landing step be rejected, the trace goes on
//! with ordinary steps and stops at the first state beyond it) or for `--steps`
//! accepted steps. Step lengths `--ds`, `--ds-min`, `--ds-max` are in the
//! problem's scaled arclength (≈ RMS displacement in units of R, plus δλ).
//!
//! - **Other parameters**: `--parameter tbar|beta|nu|spontaneous-curvature --end VALUE
//!   [--log]` continues in that parameter ([`vesicle::model::Parameter`], in ln p with
//!   `--log`, t̄ and β only) at the start's v̄, towards `--end` (checked against the
//!   parameter's range before anything runs); `--vbar-end V` is `--parameter vbar
//!   --end V`. Each state's value is a branch column of the parameter's name, the
//!   table's attributes say which and whether logarithmic, each special point records
//!   its value.
//! - **The run's own parameter**: a resume and a branch switch continue a run's trace,
//!   so they are in its parameter and scale: `--parameter` and `--log` must be those of
//!   the run's `/branch` attributes `continuation_parameter` and
//!   `continuation_logarithmic` (v̄, linear, for a run without them), or the command
//!   is refused naming the attribute, before anything is written.
//!
//! - **Branch switching**: `--from RUN.h5 --branch-point K [--direction +|-]
//!   [--mode I]` leaves the run's special point K (a branch point, as listed by the
//!   trace's `--json` summary and stored in `/special_points`) along its null vector
//!   number I (0: the eigenvalue nearest zero; an O(2) pair split by the mesh has two,
//!   located as two nearby points or one point with two vectors), on the side
//!   `--direction` of it, with a first step `--ds`, with the stabilization it was
//!   located with. Its λ is the point's value of the traced parameter (v̄, or the
//!   parameter's column of `/special_points`, its logarithm in a trace in ln p:
//!   [`SpecialPointRecord::point`]), the vesicle's parameter is set to that value, and
//!   the point's v̄ is held. The new branch is written to `--out` (a new run, whose
//!   recipe holds the point's value).
//! - **Resume**: `--resume` with an existing `--out` continues that trace from its
//!   last state (exactly: its stored stabilization, and in a material parameter the
//!   state's value of it), with λ's direction of travel from the parameter's column
//!   (its last two states, else towards the end), appending states and points to the
//!   same tables (the parameter's and `arclength` columns go on). The step length
//!   restarts at `--ds`, so the states after the resume differ from an uninterrupted
//!   trace's by the corrector tolerance (they lie on the same branch); with `--ds` the
//!   step length in force at the last state they can be its very steps (the ln t̄
//!   trace of tests/trace_parameter.rs: the same states to 2e-15). A point located
//!   after the last stored state is dropped on reopening and found again.
//!
//! Every accepted state, the start included, is appended to `--out` and flushed, with
//! its physical n_neg ([`vesicle::stability`]); the points located between two states
//! are written just before the later one; a progress line per accepted step and per
//! located point goes to stderr; the `--json` summary lists the folds and branch
//! points (their index in the file, v̄, Ē, γ̄, γ̃, P̄, the stability count on either
//! side, the crossing eigenvalue and the null vectors' eigenvalues).

use super::solve::{
    linear_solver_json, new_writer, origin, refused, Inputs, SolveArgs, Start, StartState,
};
use super::{check_not_an_input, shown, CommandError, Report};
use clap::{ArgMatches, Args};
use std::io::Write as _;
use std::path::Path;
use vesicle::error::{check_open_range, Error};
use vesicle::io::run_file::{
    command_line, Array, RunFile, RunFileError, RunWriter, Scalar, SpecialPointKind,
    SpecialPointRecord, StateRecord, StateScalars, TraceSegment,
};
use vesicle::io::Scene;
use vesicle::model::Targets;
use vesicle::model::{check_reduced_volume, Parameter, SurfaceSampler};
use vesicle::numerics::continuation::{Flow, Settings, Sign, SwitchDirection};
use vesicle::solve::newton::NewtonSolver;
use vesicle::solve::trace::{trace_vesicle, Anchoring, Continued, Departure, TracedState};

#[derive(Args, Debug)]
pub struct TraceArgs {
    #[command(flatten)]
    solve: SolveArgs,
    /// Start from a stored state RUN.h5[:STATE] (same as --init RUN.h5[:STATE]).
    #[arg(long, value_name = "RUN.h5[:STATE]", conflicts_with = "init")]
    from: Option<String>,
    /// Trace until v̄ passes this value, in (0, 1] (up to 1.1 with a solid, whose area
    /// stretches); the same as --parameter vbar --end V.
    #[arg(
        long,
        value_name = "V",
        allow_negative_numbers = true,
        conflicts_with = "end"
    )]
    vbar_end: Option<f64>,
    /// The parameter to trace in: vbar, tbar, beta, nu or spontaneous-curvature (any
    /// but vbar at the fixed start v̄) [default: vbar].
    #[arg(long, value_name = "NAME")]
    parameter: Option<String>,
    /// Trace until the parameter passes this value (in its range: t̄ in (0, 10], β in
    /// (0, 1e4), ν in (-1, 1)).
    #[arg(long, value_name = "VALUE", allow_negative_numbers = true)]
    end: Option<f64>,
    /// Continue in ln(parameter) (t̄ and β only): steps uniform over decades.
    #[arg(long)]
    log: bool,
    /// Accepted steps to take (default: until --vbar-end, at most 1000).
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// First step length (scaled arclength).
    #[arg(
        long,
        value_name = "DS",
        default_value_t = 0.02,
        allow_negative_numbers = true
    )]
    ds: f64,
    /// Smallest step length before the trace gives up.
    #[arg(
        long,
        value_name = "DS",
        default_value_t = 1e-5,
        allow_negative_numbers = true
    )]
    ds_min: f64,
    /// θ of the tangential stabilization along the trace (relative to the mean
    /// Hessian diagonal) [default: the start's final θ].
    #[arg(long, value_name = "THETA", allow_negative_numbers = true)]
    trace_stiffness: Option<f64>,
    /// Largest step length.
    #[arg(
        long,
        value_name = "DS",
        default_value_t = 0.1,
        allow_negative_numbers = true
    )]
    ds_max: f64,
    /// Keep the start's stabilization anchor along the whole trace instead of moving
    /// it to every accepted state (needed for thin solids, t̄ ≲ 1e-2: module doc of
    /// vesicle::solve::trace).
    #[arg(long)]
    fixed_anchor: bool,
    /// Store the K lowest eigenvalues λ̄ = λR⁴/B_f of the physical constrained
    /// Hessian with every state (array `eigenvalues`, vesicle::stability).
    #[arg(long, value_name = "K")]
    eigenvalues: Option<usize>,
    /// Leave the special point K of the --from run onto the new branch.
    #[arg(long, value_name = "K", requires = "from")]
    branch_point: Option<usize>,
    /// The side of the branch point to leave it on: + or -.
    #[arg(
        long,
        value_name = "+|-",
        default_value = "+",
        requires = "branch_point"
    )]
    direction: String,
    /// Which null vector of the branch point to leave along (0: nearest zero).
    #[arg(long, value_name = "I", default_value_t = 0, requires = "branch_point")]
    mode: usize,
}

pub fn run(args: &TraceArgs, matches: &ArgMatches) -> Result<Report, CommandError> {
    let solve = &args.solve;
    let scene = solve.scene.as_deref().map(Scene::read).transpose()?;
    let mut inputs = Inputs::merge(solve, matches, scene.as_ref());
    if let Some(from) = &args.from {
        inputs.init = Some(from.clone());
    }
    let Some(out) = &solve.out else {
        return Err(Error::Missing {
            field: "out",
            how: "--out RUN.h5 (every traced state is written there)",
        }
        .into());
    };
    if out.extension().is_some_and(|e| e == "xdmf") {
        return Err(refused("out", shown(out), "a file name not ending in .xdmf").into());
    }
    let dir = out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(refused("out", shown(out), "a file in an existing directory").into());
    }
    let resuming = solve.resume && out.exists();
    if resuming && (args.from.is_some() || args.branch_point.is_some()) {
        return Err(refused(
            "resume",
            true,
            "alone: a resumed trace continues from the last state of --out",
        )
        .into());
    }
    let start = inputs.init.as_deref().map(Start::parse);
    if let Some(Start::Run { path, .. }) = &start {
        check_not_an_input(out, std::slice::from_ref(path))?;
    }
    if out.exists() && !solve.force && !resuming {
        return Err(Error::WouldOverwrite { path: shown(out) }.into());
    }
    let from_run = resuming || matches!(start, Some(Start::Run { .. }));
    if !from_run {
        let p = solve.parameters.parameters(&inputs.layers)?;
        // Refused before any solve (the library refuses it too, in trace_vesicle).
        if p.fluid_motion == vesicle::model::FluidMotion::Ale {
            return Err(Error::Choice {
                field: "fluid_motion",
                value: "ale".into(),
                allowed: "stabilized or radial in a trace (the ale Newton iteration is not a continuation corrector); vesicle solve takes ale",
            }
            .into());
        }
    }
    let side = match args.direction.as_str() {
        "+" => Sign::Plus,
        "-" => Sign::Minus,
        other => return Err(refused("direction", other, "+ or -").into()),
    };
    let vbar0 = match (inputs.vbar.as_slice(), from_run) {
        // The widest range here; the vesicle's own once it is built (below).
        ([v], _) => Some(check_reduced_volume("vbar", *v, None)?),
        ([], true) => None,
        ([], false) => {
            return Err(Error::Missing {
                field: "vbar",
                how: "--vbar V (the start of the trace), or --from RUN.h5[:STATE]",
            }
            .into())
        }
        (list, _) => return Err(refused("vbar", format!("{list:?}"), "one start value").into()),
    };
    if args.branch_point.is_some() && solve.refine > 0 {
        return Err(refused(
            "refine",
            solve.refine,
            "0 with --branch-point (the point belongs to the run's own net)",
        )
        .into());
    }
    if args.branch_point.is_some() && vbar0.is_some() {
        return Err(refused("vbar", "given", "none with --branch-point (the point's v̄)").into());
    }
    let parameter = match args.parameter.as_deref() {
        Some(name) => name.parse::<Parameter>().map_err(Error::from)?,
        None => Parameter::Vbar,
    };
    if args.vbar_end.is_some() && parameter != Parameter::Vbar {
        return Err(refused(
            "vbar_end",
            format!("given with --parameter {parameter}"),
            "only for a trace in vbar (use --end VALUE)",
        )
        .into());
    }
    if args.log && !parameter.may_be_logarithmic() {
        Continued::new(parameter, true, f64::NAN).map_err(Error::from)?;
    }
    // A resume goes on with the run's trace, a branch switch leaves the run's point:
    // both in the parameter (and scale) the run was traced in.
    let traced_run = match (&start, args.branch_point) {
        _ if resuming => Some(out.as_path()),
        (Some(Start::Run { path, .. }), Some(_)) if path.exists() => Some(path.as_path()),
        _ => None,
    };
    if let Some(run) = traced_run {
        check_continued(run, parameter, args.log)?;
    }
    let end = match (parameter, args.vbar_end.or(args.end)) {
        (Parameter::Vbar, Some(v)) => Some(check_reduced_volume("vbar_end", v, None)?),
        (p, Some(v)) => Some(p.check(end_field(p), v).map_err(Error::from)?),
        (_, None) => None,
    };
    if end.is_none() && args.steps.is_none() {
        return Err(match parameter {
            Parameter::Vbar => Error::Missing {
                field: "vbar_end",
                how: "--vbar-end V or --steps N",
            },
            _ => Error::Missing {
                field: "end",
                how: "--end VALUE or --steps N",
            },
        }
        .into());
    }
    if args.steps == Some(0) {
        return Err(refused("steps", 0, "1, 2, ...").into());
    }
    let tolerance = check_open_range("tolerance", inputs.tolerance, 0.0, 1.0, "(0, 1)")?;
    let max_iterations = inputs.max_iterations;
    // λ's range: v̄ stops past 1 as it always has, another parameter at its range.
    let (lambda_min, lambda_max) = match parameter {
        Parameter::Vbar => (f64::NEG_INFINITY, 1.0),
        p => {
            let (lo, hi) = p.bounds();
            match args.log {
                true => (lo.ln(), hi.ln()),
                false => (lo, hi),
            }
        }
    };
    let mut settings = Settings {
        ds: args.ds,
        ds_min: args.ds_min,
        ds_max: args.ds_max,
        tolerance,
        max_steps: args.steps.unwrap_or(1000),
        lambda_min,
        lambda_max,
        // Both vectors of an O(2) pair split by the mesh (module doc).
        null_space_dimension: 2,
        ..Settings::default()
    };
    settings.check()?;
    let trace_stiffness = args
        .trace_stiffness
        .map(|t| check_open_range("trace_stiffness", t, 0.0, f64::INFINITY, "(0, ∞)"))
        .transpose()?;

    let start = if resuming {
        Some(Start::Run {
            path: out.clone(),
            state: None,
        })
    } else {
        start
    };
    let origin = origin(solve, &inputs, start.as_ref())?;
    let vesicle = &origin.vesicle;
    let mut solver = NewtonSolver::new(vesicle, solve.newton(tolerance, max_iterations))
        .map_err(|e| refused("mesh", e, "a mesh whose Hessian pattern can be factored"))?;
    // The start: a stored branch point, or a state converged by the ordinary solver
    // (an exact restart from a run file).
    let branch_point = match (args.branch_point, &start) {
        (Some(k), Some(Start::Run { path, .. })) => {
            let record = RunFile::open(path)?.special_point(k)?;
            if record.scalars.kind != SpecialPointKind::BranchPoint {
                return Err(refused(
                    "branch_point",
                    k,
                    "the index of a branch point (this special point is a fold)",
                )
                .into());
            }
            if args.mode >= record.null_vectors.len() {
                return Err(Error::Parameter {
                    field: "mode",
                    value: args.mode.to_string(),
                    allowed:
                        "0 ≤ I < the point's number of null vectors (see its null_eigenvalues)",
                }
                .into());
            }
            Some(record)
        }
        _ => None,
    };
    let (current, stored) = match &origin.start {
        StartState::Stored(state, anchor, v) => (state.clone(), Some((anchor.clone(), *v))),
        StartState::Exact(state) | StartState::Subdivided(state, _) => (state.clone(), None),
        StartState::Initial => (solver.start_at(&vesicle.mesh.vertices), None),
    };
    // The v̄ a stored start was solved for (the trace starts there unless --vbar).
    let stored_vbar = match &origin.start {
        StartState::Stored(_, _, v) | StartState::Subdivided(_, v) => Some(*v),
        StartState::Exact(_) | StartState::Initial => None,
    };
    let vbar0 = match (&branch_point, vbar0.or(stored_vbar)) {
        (Some(record), _) => record.scalars.vbar,
        (None, Some(v)) => v,
        (None, None) => {
            return Err(Error::Missing {
                field: "vbar",
                how: "--vbar V (the start of the trace)",
            }
            .into())
        }
    };
    let has_solid = Some(vesicle.solid.is_some());
    check_reduced_volume("vbar", vbar0, has_solid)?;
    if parameter == Parameter::Vbar {
        if let Some(end) = end {
            check_reduced_volume("vbar_end", end, has_solid)?;
        }
    }
    if parameter.needs_solid() && vesicle.solid.is_none() {
        return Err(refused(
            "parameter",
            parameter,
            "vbar or spontaneous-curvature for a pure fluid (t̄, β and ν are the solid's)",
        )
        .into());
    }
    let continued = Continued::new(parameter, args.log, vbar0).map_err(Error::from)?;
    // A branch point's λ is its parameter's (v̄'s in a trace in v̄), and the vesicle
    // leaves it at its value there (the recipe of the new run holds that value).
    let point = branch_point.as_ref().map(|record| record.point(&continued));
    if let Some(point) = &point {
        continued
            .apply(vesicle, point.lambda)
            .map_err(Error::from)?;
    }
    // The parameter's value at the start (v̄ itself, or the vesicle's).
    let p0 = parameter.of(&vesicle.parameters()).unwrap_or(vbar0);
    let lambda0 = continued.lambda(p0);
    let start_eq = match (&branch_point, &stored) {
        (Some(_), _) => None,
        (None, Some((anchor, v))) if *v == vbar0 => {
            Some(solver.restart(current.clone(), anchor, Targets::at(vesicle, vbar0))?)
        }
        (None, _) => Some(solver.solve(current.clone(), Targets::at(vesicle, vbar0))?),
    };
    // A resumed trace goes on: its arclength column continues (the trace restarts at
    // s = 0), and λ keeps the direction its parameter's column last moved in. Read
    // before the writer opens the file (HDF5 refuses a second open with other locking
    // flags).
    let (arclength0, travelled) = match resuming {
        true => {
            let run = RunFile::open(out)?;
            let arclength = run.branch_column("arclength")?;
            (
                arclength.last().copied().unwrap_or(0.0),
                run.branch_column(parameter.name())?,
            )
        }
        false => (0.0, Vec::new()),
    };
    let direction = direction_of_travel(&travelled, end, p0);
    match (end.map(|e| continued.lambda(e)), direction) {
        (Some(end), Sign::Minus) => settings.lambda_min = end,
        (Some(end), Sign::Plus) => settings.lambda_max = end,
        (None, _) => {}
    }
    // The last state is the one asked for, at the end itself (module doc).
    settings.land_on_bounds = end.is_some();
    let mut writer = if resuming {
        RunWriter::append(out)?
    } else {
        let first = match (&branch_point, &start_eq) {
            (Some(record), _) => &record.state,
            (None, Some(eq)) => &eq.state,
            (None, None) => unreachable!("a start state or a branch point"),
        };
        new_writer(
            &origin,
            out,
            (tolerance, max_iterations),
            first,
            solve.force,
        )?
    };
    writer.set_continued(parameter, args.log)?;
    writer.begin_trace_segment(&TraceSegment {
        first_state: writer.n_states(),
        command_line: command_line(),
        from: match (&branch_point, &start) {
            (Some(_), _) => format!(
                "branch point {} of {} ({} side, null vector {})",
                args.branch_point.unwrap_or(0),
                origin.init,
                args.direction,
                args.mode
            ),
            (None, Some(Start::Run { path, state })) => format!(
                "state {} of {}",
                state.map_or("last".into(), |k| k.to_string()),
                shown(path)
            ),
            (None, _) if parameter == Parameter::Vbar => {
                format!("{} start at v̄ = {vbar0}", origin.init)
            }
            (None, _) => format!(
                "{} start at v̄ = {vbar0}, {} = {p0}",
                origin.init,
                parameter.name()
            ),
        },
        from_run: match &start {
            Some(Start::Run { path, .. }) => Some(path.clone()),
            _ => None,
        },
        ds: settings.ds,
        ds_min: settings.ds_min,
        ds_max: settings.ds_max,
        vbar_end: end.filter(|_| parameter == Parameter::Vbar),
        parameter,
        logarithmic: args.log,
        parameter_end: end.filter(|_| parameter != Parameter::Vbar),
        max_steps: Some(settings.max_steps),
        resumed: resuming,
        settings: serde_json::to_string(&settings).map_err(Error::from)?,
    })?;
    let sampler = SurfaceSampler::new(vesicle)?;
    // Its own workspace (the solver's is borrowed by the trace), on the solver's
    // symbolic analysis.
    let mut spectrum = match args.eigenvalues {
        Some(0) => return Err(refused("eigenvalues", 0, "1, 2, ...").into()),
        Some(k) => Some((k, solver.stability().clone())),
        None => None,
    };
    let linear_before = solver.linear_solver();
    let mut newton_iterations = Vec::new();
    // Wall time from one accepted state to the next (step, detection, writing).
    let mut step_s = Vec::new();
    let mut last_state = std::time::Instant::now();
    let mut last_index = writer.n_states().checked_sub(1);
    let mut located: Vec<(SpecialPointKind, serde_json::Value)> = Vec::new();
    let departure = match (&point, &branch_point, &start_eq) {
        (Some(point), Some(record), _) => Departure::BranchPoint {
            point,
            anchor: &record.anchor,
            direction: SwitchDirection::NullVector { index: args.mode },
            side,
            ds: args.ds,
        },
        (_, _, Some(eq)) => Departure::State {
            start: eq,
            lambda0,
            direction,
        },
        _ => unreachable!("a start state or a branch point"),
    };
    let trace = trace_vesicle(
        &mut solver,
        continued,
        departure,
        settings,
        Anchoring {
            theta: trace_stiffness,
            reanchor: !args.fixed_anchor,
        },
        |s: &TracedState<'_>| {
            // A resumed trace starts at the run's last state, which is stored.
            if resuming && s.step == 0 {
                return Ok(());
            }
            for p in s.special_points {
                let record = SpecialPointRecord::located(
                    vesicle,
                    &continued,
                    p,
                    &s.equilibrium.anchor,
                    last_index.unwrap_or(0),
                )
                .map_err(Error::from)?;
                let index = writer.append_special_point(&record)?;
                let sc = &record.scalars;
                let (name, value, error) = match &sc.parameter {
                    Some(v) => (v.parameter.name(), v.value, v.error),
                    None => ("v̄", sc.vbar, sc.vbar_error),
                };
                let _ = writeln!(
                    std::io::stderr(),
                    "{:?} {index} at {name} = {:.8} (± {:.1e}): Ē = {:.10}  γ̄ = {:.6e}  \
                     n_neg {} → {}  eigenvalue {}",
                    sc.kind,
                    value,
                    error,
                    sc.energy,
                    sc.tension,
                    count(sc.n_neg_before),
                    count(sc.n_neg_after),
                    sc.eigenvalue
                        .map_or("unknown".into(), |e| format!("{e:.3e}")),
                );
                let mut entry = serde_json::to_value(sc).map_err(|e| Error::Parameter {
                    field: "special point",
                    value: e.to_string(),
                    allowed: "a serializable point",
                })?;
                entry["index"] = index.into();
                entry["null_eigenvalues"] = record.null_eigenvalues.clone().into();
                located.push((sc.kind, entry));
            }
            // The special points' measurements moved the parameter: back to the state's.
            continued.apply(vesicle, s.lambda).map_err(Error::from)?;
            let mut record = StateRecord::new(vesicle, &sampler, s.equilibrium, s.vbar)?;
            record
                .extra_scalars
                .push(("arclength".into(), Scalar::Float(arclength0 + s.arclength)));
            if parameter != Parameter::Vbar {
                record
                    .extra_scalars
                    .push((parameter.name().into(), Scalar::Float(s.parameter)));
            }
            if let Some((count, stability)) = spectrum.as_mut() {
                let lowest = stability
                    .lowest(&s.equilibrium.state, *count, None)
                    .map_err(Error::from)?;
                record.extra_arrays.push(Array {
                    name: "eigenvalues".into(),
                    shape: vec![lowest.eigenvalues.len()],
                    data: lowest.eigenvalues,
                });
            }
            let k = writer.append_state(&record)?;
            last_index = Some(k);
            let scalars = StateScalars::of(vesicle, s.equilibrium, s.vbar);
            if s.step > 0 {
                newton_iterations.push(s.iterations);
                step_s.push(last_state.elapsed().as_secs_f64());
            }
            last_state = std::time::Instant::now();
            let shown_parameter = match parameter {
                Parameter::Vbar => String::new(),
                p => format!("{} = {:.8e}  ", p.name(), s.parameter),
            };
            let _ = writeln!(
                std::io::stderr(),
                "state {k}: step {}  {shown_parameter}v̄ = {:.8}  Ē = {:.10}  γ̄ = {:.6e}  n_neg = {}  ds = {:.3e}  \
                 {} Newton iterations",
                s.step,
                s.vbar,
                scalars.energy,
                scalars.tension,
                scalars.n_neg,
                s.ds,
                s.iterations
            );
            Ok(())
        },
        |p| {
            // Rejections are the first sign of trouble (a residual floor, a jump
            // between branches): shown as they happen, not only in the summary.
            if let Some(why) = &p.rejection {
                let _ = writeln!(
                    std::io::stderr(),
                    "  rejected: step from {} = {:.8} with ds = {:.3e}: {why}",
                    parameter.name(),
                    continued.value(p.lambda),
                    p.ds
                );
            }
            Flow::Continue
        },
    );
    let n_stored = writer.n_states();
    let trace = match trace {
        Ok(t) => t,
        Err(e) => {
            let _ = writeln!(
                std::io::stderr(),
                "{} keeps its {n_stored} traced states (incomplete)",
                shown(out)
            );
            return Err(e.into());
        }
    };
    writer.finish()?;
    let from = match &branch_point {
        Some(_) => format!(
            "branch point {} of {} at v̄ = {vbar0}",
            args.branch_point.unwrap_or(0),
            origin.init
        ),
        None => format!("{vbar0} ({} start)", origin.init),
    };
    let in_what = match (parameter, args.log) {
        (Parameter::Vbar, _) => "v̄".to_string(),
        (p, false) => format!("{} at v̄ = {vbar0}", p.name()),
        (p, true) => format!("ln {} at v̄ = {vbar0}", p.name()),
    };
    let from = match parameter {
        Parameter::Vbar => from,
        p => format!("{} = {p0}, {from}", p.name()),
    };
    let mut report = Report::new(format!(
        "trace of {} in {in_what} from {from}; energies reduced by 8πB_f",
        origin.mesh_name
    ));
    report.put("out", shown(out))?;
    report.put("states", n_stored)?;
    report.put("accepted_steps", trace.accepted_steps)?;
    report.put("rejected_steps", trace.rejected_steps)?;
    let iterations = newton_iterations.iter().sum();
    let iterations_max = newton_iterations.iter().max().copied();
    let steps_taken = newton_iterations.len();
    report.put("newton_iterations", newton_iterations)?;
    report.put("step_s", step_s)?;
    report.put("parameter", parameter.name())?;
    report.put("logarithmic", args.log)?;
    let first = trace.states.first().map(|s| continued.value(s.lambda));
    let last = trace.states.last().map(|s| continued.value(s.lambda));
    match parameter {
        Parameter::Vbar => {
            report.put("vbar_first", first)?;
            report.put("vbar_last", last)?;
        }
        _ => {
            report.put("vbar", vbar0)?;
            report.put("parameter_first", first)?;
            report.put("parameter_last", last)?;
            let mean = match steps_taken {
                0 => None,
                n => Some(iterations as f64 / n as f64),
            };
            report.put("newton_iterations_mean", mean)?;
            report.put("newton_iterations_max", iterations_max)?;
        }
    }
    report.put("stop", trace.stop)?;
    let of_kind = |kind| {
        located
            .iter()
            .filter(|(k, _)| *k == kind)
            .map(|(_, v)| v.clone())
            .collect::<Vec<_>>()
    };
    report.put("folds", of_kind(SpecialPointKind::Fold))?;
    report.put("branch_points", of_kind(SpecialPointKind::BranchPoint))?;
    report.put("resumed", resuming)?;
    report.put("wall_s", trace.wall_s)?;
    let analysis = solver.linear_solver();
    let mut work = (
        analysis.0.since(linear_before.0),
        analysis.1.since(linear_before.1),
    );
    if let Some((_, stability)) = &spectrum {
        work.1 = work.1 + stability.linear_solver();
    }
    report.put(
        "linear_solver",
        linear_solver_json(analysis, work, Some(iterations)),
    )?;
    report.put("settings", settings)?;
    Ok(report)
}

/// The field naming a parameter's end value in errors.
fn end_field(p: Parameter) -> &'static str {
    match p {
        Parameter::Vbar => "vbar_end",
        Parameter::Tbar => "end (tbar)",
        Parameter::Beta => "end (beta)",
        Parameter::Poisson => "end (nu)",
        Parameter::SpontaneousCurvature => "end (spontaneous-curvature)",
    }
}

fn count(n: Option<usize>) -> String {
    n.map_or("?".into(), |n| n.to_string())
}

/// λ's direction of travel from the start value `p0`: that of the last two
/// `travelled` values (a resumed trace's column of its parameter), else towards
/// `end`, else down (module doc). λ = ln p moves with p.
fn direction_of_travel(travelled: &[f64], end: Option<f64>, p0: f64) -> Sign {
    match (travelled, end) {
        ([.., a, b], _) if b > a => Sign::Plus,
        ([.., a, b], _) if b < a => Sign::Minus,
        (_, Some(end)) if end >= p0 => Sign::Plus,
        _ => Sign::Minus,
    }
}

/// Refuses to continue the trace of `run` (a resume, a branch switch) in another
/// parameter or scale than its own (`/branch` attributes `continuation_parameter`,
/// `continuation_logarithmic`), before anything is written: its states, parameter
/// column and points are those of one λ.
fn check_continued(run: &Path, parameter: Parameter, logarithmic: bool) -> Result<(), Error> {
    let file = RunFile::open(run)?;
    if file.n_states() == 0 {
        return Ok(());
    }
    let (stored, stored_log) = file.continued()?;
    let mismatch = |field: &str, stored: String, given: String| RunFileError::Mismatch {
        path: file.path().into(),
        field: field.into(),
        stored,
        given,
    };
    if stored != parameter {
        return Err(mismatch(
            "parameter (/branch continuation_parameter)",
            stored.cli_name().into(),
            format!("--parameter {}", parameter.cli_name()),
        )
        .into());
    }
    if stored_log != logarithmic {
        let scale = |log: bool| if log { "ln " } else { "" };
        return Err(mismatch(
            "log (/branch continuation_logarithmic)",
            format!(
                "{stored_log} (a trace in {}{})",
                scale(stored_log),
                stored.cli_name()
            ),
            format!(
                "{} (a trace in {}{})",
                if logarithmic { "--log" } else { "no --log" },
                scale(logarithmic),
                parameter.cli_name()
            ),
        )
        .into());
    }
    Ok(())
}
