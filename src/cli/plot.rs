//! `vesicle plot RUN.h5 [MORE.h5 ...]`: a branch diagram (PNG) of one or more runs,
//! one series per file, drawn from each file's `/branch` table.
//!
//! A point is a finished state; the `stable` column (n_neg = 0 by the stability
//! analysis of [`vesicle::stability`]) decides solid or dashed segments. The points
//! are joined in state order, which is the order of a sweep or of a continuation.
//! Special points (folds, branch points) are marked when a file has the optional
//! `/special_points` table ([`vesicle::io::run_file::RunFile::special_points`]); a
//! file without one simply has none. Quantities are the reduced groups the run file
//! stores (docs/conventions.md); the axis labels spell them out, because the picture
//! font has no macron (v̄ is written v). A column a file lacks (γ̃ of a pure fluid) is
//! an error naming the file and its columns, not an empty series.
//!
//! `--relative-to REF.h5` draws Ē − Ē_REF(v̄) against v̄ instead of Ē: coexisting
//! branches (roll and fold of a thin solid) differ by 1e-3 of Ē or less, invisible on
//! Ē itself, and their crossing is where a curve meets zero. Ē_REF is the Hermite
//! interpolant of [`vesicle::analysis::crossing`] (the one `vesicle compare`
//! locates crossings on) on REF's first segment monotone in v̄ that holds the state's
//! v̄; states outside REF's range are left out, with a warning on stderr saying how
//! many (and `dropped_outside_reference` in the report).

use super::compare::branch_of as branch_of_run;
use super::{check_overwrite, shown, Report};
use clap::{Args, ValueEnum};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use vesicle::analysis::crossing::Branch;
use vesicle::error::{Error, Result};
use vesicle::io::run_file::{BranchColumn, RunFile};
use vesicle::render::axis::Scale;
use vesicle::render::canvas::MarkerShape;
use vesicle::render::plot::{BranchPoint, Figure, PointKind, Series, SpecialPoint};

/// A branch column that can be plotted, by its name in the run file.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum Quantity {
    /// Reduced volume v̄ = 3V/(4πR³).
    Vbar,
    /// Ē = E/8πB_f (bending + strain).
    Energy,
    /// Bending energy over 8πB_f.
    Bending,
    /// Strain energy over 8πB_f.
    Strain,
    /// γ̄ = γR²/B_f.
    Tension,
    /// γ̃ = t̄²γ̄/(βΦ) (runs with a solid).
    StrainTension,
    /// P̄ = PR³/B_f.
    Pressure,
    /// Unstable directions of the constrained Hessian.
    NNeg,
}

impl Quantity {
    /// The column's name in `/branch`.
    fn column(self) -> &'static str {
        match self {
            Quantity::Vbar => "vbar",
            Quantity::Energy => "energy",
            Quantity::Bending => "bending",
            Quantity::Strain => "strain",
            Quantity::Tension => "tension",
            Quantity::StrainTension => "strain_tension",
            Quantity::Pressure => "pressure",
            Quantity::NNeg => "n_neg",
        }
    }

    /// The axis label: the reduced group written out.
    fn label(self) -> &'static str {
        match self {
            Quantity::Vbar => "reduced volume v = 3V/(4πR^{3})",
            Quantity::Energy => "energy E/8πB_{f}",
            Quantity::Bending => "bending energy E_{b}/8πB_{f}",
            Quantity::Strain => "strain energy E_{s}/8πB_{f}",
            Quantity::Tension => "tension γR^{2}/B_{f}",
            Quantity::StrainTension => "strain tension t^{2}γR^{2}/(βΦB_{f})",
            Quantity::Pressure => "pressure PR^{3}/B_{f}",
            Quantity::NNeg => "unstable modes n_{neg}",
        }
    }
}

/// The x axis of a branch diagram (the continuation parameters).
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum Abscissa {
    Vbar,
    Tension,
    StrainTension,
}

impl From<Abscissa> for Quantity {
    fn from(x: Abscissa) -> Quantity {
        match x {
            Abscissa::Vbar => Quantity::Vbar,
            Abscissa::Tension => Quantity::Tension,
            Abscissa::StrainTension => Quantity::StrainTension,
        }
    }
}

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct PlotArgs {
    /// `vesicle plot phase TABLE ...`: the phase diagram of a campaign table.
    #[command(subcommand)]
    phase: Option<PlotCommand>,
    /// Run files (written by `vesicle solve -o RUN.h5`); one series each.
    #[arg(value_name = "RUN.h5", required = true)]
    runs: Vec<PathBuf>,
    /// The quantity on the y axis.
    #[arg(long, value_enum, value_name = "COLUMN", default_value = "energy")]
    y: Quantity,
    /// The quantity on the x axis.
    #[arg(long, value_enum, value_name = "COLUMN", default_value = "vbar")]
    x: Abscissa,
    /// log10 x axis (values must be > 0).
    #[arg(long)]
    log_x: bool,
    /// log10 y axis (values must be > 0).
    #[arg(long)]
    log_y: bool,
    /// Image size in pixels.
    #[arg(long, value_name = "PX", default_value_t = 800)]
    width: u32,
    #[arg(long, value_name = "PX", default_value_t = 600)]
    height: u32,
    /// The PNG to write. (An `Option` only so that `plot phase`, which has its own,
    /// parses: a required plain field would be demanded with the subcommand too.)
    #[arg(short = 'o', long = "out", value_name = "PNG", required = true)]
    out: Option<PathBuf>,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
    /// Plot Ē minus the energy of this run's branch at the same v̄ (only with
    /// --y energy --x vbar; module doc).
    #[arg(long, value_name = "REF.h5")]
    relative_to: Option<PathBuf>,
}

/// One file's branch: points in state order and its special points.
fn branch_of(
    path: &Path,
    x: Quantity,
    y: Quantity,
) -> Result<(String, Vec<BranchPoint>, Vec<SpecialPoint>)> {
    let run = RunFile::open(path)?;
    let (xs, ys, stable) = (
        run.column(x.column())?,
        run.column(y.column())?,
        run.column("stable")?,
    );
    let points: Vec<BranchPoint> = (0..run.n_states())
        .filter_map(|k| {
            Some(BranchPoint::new(
                xs.at_state(k)?,
                ys.at_state(k)?,
                stable.at_state(k)? != 0.0,
            ))
        })
        .collect();
    let label = path
        .file_stem()
        .map_or_else(|| shown(path), |s| s.to_string_lossy().into_owned());
    let specials = match run.special_points()? {
        None => Vec::new(),
        Some(columns) => special_points(&columns, x, y),
    };
    Ok((label, points, specials))
}

/// The special points of a `/special_points` table that has the plotted columns and
/// a known `kind`; rows without them are left out (nothing to place them by).
fn special_points(columns: &[BranchColumn], x: Quantity, y: Quantity) -> Vec<SpecialPoint> {
    let find = |name: &str| columns.iter().find(|c| c.name == name);
    let (Some(xs), Some(ys), Some(kinds)) = (find(x.column()), find(y.column()), find("kind"))
    else {
        return Vec::new();
    };
    let mut counts = [0usize; 3];
    xs.values
        .iter()
        .zip(&ys.values)
        .zip(&kinds.values)
        .filter_map(|((px, py), kind)| {
            let (kind, prefix, slot) = match kind.as_f64() as i64 {
                0 => (PointKind::Fold, "F", 0),
                1 => (PointKind::BranchPoint, "BP", 1),
                2 => (PointKind::Crossing, "C", 2),
                _ => return None,
            };
            counts[slot] += 1;
            let label = format!("{prefix}{}", counts[slot]);
            Some(SpecialPoint::new(px.as_f64(), py.as_f64(), kind, &label))
        })
        .collect()
}

/// A branch with a marker at each state: the states are the computed points, and a
/// coarse sweep should not look like a smooth curve.
fn branch_series(label: &str, points: Vec<BranchPoint>) -> Series {
    Series::new(label, points).markers(MarkerShape::Circle)
}

/// The points of a branch with Ē replaced by Ē − Ē_ref(v̄) (module doc), and how
/// many were left out (outside the reference's range of v̄).
fn relative_points(
    points: Vec<BranchPoint>,
    reference: &Branch,
) -> Result<(Vec<BranchPoint>, usize)> {
    let total = points.len();
    let mut relative = Vec::with_capacity(total);
    for p in points {
        if let Some(e) = reference.energy_at(p.x).map_err(Error::from)? {
            relative.push(BranchPoint::new(p.x, p.y - e, p.stable));
        }
    }
    let dropped = total - relative.len();
    Ok((relative, dropped))
}

/// Plots of other inputs than run files.
#[derive(clap::Subcommand, Debug)]
pub enum PlotCommand {
    /// Phase diagram (PNG) of a `vesicle campaign collect` table: the lowest-energy
    /// stable class at each point, transitions as lines.
    Phase(super::phase::PhaseArgs),
}

pub fn run(args: &PlotArgs) -> Result<Report> {
    if let Some(PlotCommand::Phase(phase)) = &args.phase {
        return super::phase::run(phase);
    }
    let out = args.out.as_deref().ok_or(Error::Missing {
        field: "--out",
        how: "-o PNG, the image to write",
    })?;
    check_overwrite(out, args.force, &args.runs)?;
    let (x, y) = (Quantity::from(args.x), args.y);
    let reference = match &args.relative_to {
        None => None,
        Some(path) if x == Quantity::Vbar && y == Quantity::Energy => {
            Some((path, branch_of_run(&RunFile::open(path)?)?))
        }
        Some(_) => {
            return Err(Error::Parameter {
                field: "relative_to",
                value: format!("--x {} --y {}", x.column(), y.column()),
                allowed: "only with --x vbar --y energy",
            })
        }
    };
    let scale = |log: bool| if log { Scale::Log10 } else { Scale::Linear };
    let mut figure = Figure::new(args.width, args.height)
        .x_label(x.label())
        .y_label(&match &reference {
            None => y.label().to_string(),
            Some((path, _)) => format!(
                "energy minus that of {} (E/8πB_{{f}})",
                path.file_stem()
                    .map_or_else(|| shown(path), |s| s.to_string_lossy().into_owned())
            ),
        })
        .x_scale(scale(args.log_x))
        .y_scale(scale(args.log_y));
    let mut series = Vec::new();
    for path in &args.runs {
        let (label, points, specials) = branch_of(path, x, y)?;
        let (points, specials, dropped) = match &reference {
            None => (points, specials, None),
            // Special points sit on the absolute curve: not drawn on the relative one.
            Some((ref_path, r)) => {
                let (points, dropped) = relative_points(points, r)?;
                if dropped > 0 {
                    let _ = writeln!(
                        std::io::stderr(),
                        "warning: {dropped} of the {} states of {} lie outside the v̄ range \
                         of {} and are not drawn",
                        dropped + points.len(),
                        shown(path),
                        shown(ref_path)
                    );
                }
                (points, Vec::new(), Some(dropped))
            }
        };
        let mut entry = Report::new(String::new());
        entry.put("run", shown(path))?;
        entry.put("points", points.len())?;
        entry.put("dropped_outside_reference", dropped)?;
        entry.put("unstable", points.iter().filter(|p| !p.stable).count())?;
        let ys = points.iter().map(|p| p.y);
        entry.put(
            "y_range",
            (!points.is_empty()).then(|| {
                [
                    ys.clone().fold(f64::INFINITY, f64::min),
                    ys.fold(f64::NEG_INFINITY, f64::max),
                ]
            }),
        )?;
        entry.put("special_points", specials.len())?;
        series.push(entry);
        figure = specials.into_iter().fold(
            figure.series(branch_series(&label, points)),
            Figure::special,
        );
    }
    figure.save(out)?;

    let mut report = Report::new(format!(
        "branch diagram of {} against {} from {} run file(s)",
        y.column(),
        x.column(),
        args.runs.len()
    ));
    report.put("out", shown(out))?;
    report.put("x", x.column())?;
    report.put("y", y.column())?;
    report.put("series", series)?;
    Ok(report)
}
