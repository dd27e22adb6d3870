//! `vesicle info RUN.h5`: what a run file holds, in a few lines: how it was made (the
//! recipe: mesh, parameters, start, program and command), its states (how many, the
//! range of v̄ and Ē, how many unstable), its special points, its trace segments and
//! whether it is complete. Reads only the root attributes, the branch table and the
//! optional tables, so it is instant on any run and safe on a run being written.

use super::{shown, Report};
use clap::Args;
use serde_json::json;
use std::path::PathBuf;
use vesicle::error::Result;
use vesicle::io::run_file::{xdmf_path, RunFile};
use vesicle::io::xdmf;
use vesicle::model::Parameter;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// The run file.
    #[arg(value_name = "RUN.h5")]
    run: PathBuf,
}

/// Smallest and largest of some values, `None` when there are none.
fn range(values: &[f64]) -> Option<[f64; 2]> {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (!values.is_empty()).then_some([lo, hi])
}

pub fn run(args: &InfoArgs) -> Result<Report> {
    let run = RunFile::open(&args.run)?;
    let h = run.header();
    let p = &h.parameters;
    let n = run.n_states();
    let mut report = Report::new(format!(
        "{}: {} run of {} with {n} state(s), format version {}",
        shown(&args.run),
        if run.is_complete() {
            "complete"
        } else {
            "incomplete (running or killed)"
        },
        h.mesh_name,
        run.format_version()
    ));
    report.put("format_version", run.format_version())?;
    report.put("migration", run.migration())?;
    report.put("complete", run.is_complete())?;
    report.put(
        "written_by",
        format!("vesicle {} ({})", h.program_version, h.git_commit),
    )?;
    report.put("command_line", &h.command_line)?;
    let init_run = run.init_run()?;
    report.put(
        "recipe",
        json!({
            "mesh": h.mesh_name,
            "mesh_level": h.mesh_level,
            "refinements": h.refinements,
            "init": h.init,
            "init_run": init_run.as_ref().map(|(path, _)| shown(path)),
            "init_run_found": init_run.as_ref().map(|(path, _)| path.is_file()),
            "aspect": h.aspect,
            "solid_fraction": p.solid_fraction,
            "tbar": p.tbar,
            "beta": p.beta,
            "poisson": p.poisson,
            "spontaneous_curvature": p.spontaneous_curvature,
            "tolerance": h.tolerance,
        }),
    )?;
    let vbar = run.branch_column("vbar")?;
    let energy = run.branch_column("energy")?;
    let stable = run.branch_column("stable")?;
    let arclength = run.branch_column("arclength")?;
    let (axis, _) = xdmf::times(&run.xdmf_scalars()?);
    report.put(
        "states",
        json!({
            "count": n,
            "vbar_first": vbar.first(),
            "vbar_last": vbar.last(),
            "vbar_range": range(&vbar),
            "energy_range": range(&energy),
            "unstable": stable.iter().filter(|&&s| s == 0.0).count(),
            "arclength_last": arclength.last(),
            "xdmf_time": axis.name(),
        }),
    )?;
    let (parameter, logarithmic) = run.continued()?;
    // A trace in a material parameter: its column in both tables.
    let parameter_column = (parameter != Parameter::Vbar).then(|| parameter.name());
    if let Some(name) = parameter_column {
        let values = run.branch_column(name)?;
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        report.put(
            "continuation",
            json!({
                "parameter": name,
                "logarithmic": logarithmic,
                "first": values.first(),
                "last": values.last(),
                "range": (!values.is_empty()).then_some([lo, hi]),
            }),
        )?;
    }
    let specials = run.special_points()?.unwrap_or_default();
    let column = |name: &str| specials.iter().find(|c| c.name == name);
    let points: Vec<_> = match (column("kind"), column("vbar"), column("energy")) {
        (Some(kind), Some(v), Some(e)) => kind
            .values
            .iter()
            .zip(&v.values)
            .zip(&e.values)
            .enumerate()
            .map(|(i, ((k, v), e))| {
                let mut point = json!({
                    "index": i,
                    "kind": match k.as_f64() as i64 {
                        0 => "fold",
                        1 => "branch point",
                        _ => "crossing",
                    },
                    "vbar": v.as_f64(),
                    "energy": e.as_f64(),
                });
                if let Some(c) = parameter_column.and_then(&column) {
                    point[c.name.as_str()] = c.values.get(i).map(|x| x.as_f64()).into();
                }
                point
            })
            .collect(),
        _ => Vec::new(),
    };
    report.put("special_points", points)?;
    let segments: Vec<_> = run
        .trace_segments()?
        .iter()
        .map(|s| {
            json!({
                "first_state": s.first_state,
                "from": s.from,
                "ds": s.ds,
                "ds_min": s.ds_min,
                "ds_max": s.ds_max,
                "vbar_end": s.vbar_end,
                "parameter": s.parameter.name(),
                "logarithmic": s.logarithmic,
                "parameter_end": s.parameter_end,
                "max_steps": s.max_steps,
                "resumed": s.resumed,
            })
        })
        .collect();
    report.put("trace_segments", segments)?;
    let sidecar = xdmf_path(&args.run);
    report.put("xdmf", sidecar.is_file().then(|| shown(&sidecar)))?;
    Ok(report)
}
