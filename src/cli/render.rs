//! `vesicle render RUN.h5`: a PNG of one stored state, seen from one or several sides
//! and coloured by a field of the limit surface.
//!
//! The picture is drawn from the state's sampled surface as the run file stores it
//! (`/states/NNNNNN/surface_points`, `H`, `K`, `strain` on the once-refined mesh, with
//! the mesh's `refined_solid` mask and `boundary_edges`; see
//! [`vesicle::io::run_file`]): the fields the solve wrote are the ones shown, and no
//! vesicle has to be rebuilt. Colour maps follow [`vesicle::render::colormap`]: signed
//! curvatures on the diverging map (zero white, limits ±max|field|), the strain norm on
//! the sequential one. `--color solid` paints solid and fluid triangles in two flat
//! colours. For both solid fields the refined vertices of solid triangles are
//! duplicated so that no colour is interpolated across the boundary: the strain stays
//! on the solid (0 on the fluid side of a boundary vertex) instead of bleeding a
//! triangle's width into the fluid. The solid's
//! boundary is drawn in every colouring. The output is replaced only with `--force`,
//! and written atomically ([`vesicle::files::write_atomically`]).

use super::{check_overwrite, shown, state_caption, stored_state, Report};
use clap::{Args, ValueEnum};
use nalgebra::Vector3;
use std::borrow::Cow;
use std::path::PathBuf;
use std::time::Instant;
use vesicle::error::Result;
use vesicle::model::sampled::SampledSurface;
use vesicle::render::shape::{self, ShapeOptions};
use vesicle::render::{Coloring, Surface, View};

/// The field a shape is coloured by.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColorField {
    /// Mean curvature H (R units; −1 on the unit sphere, outward normal).
    #[value(name = "H")]
    MeanCurvature,
    /// Gaussian curvature K.
    #[value(name = "K")]
    GaussianCurvature,
    /// Solid (red) and fluid (blue) in flat colours.
    Solid,
    /// Norm of the Green–Lagrange strain of the solid (0 on the fluid).
    Strain,
}

/// A side to look from (the render module's views).
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ViewName {
    X,
    Y,
    Z,
    Iso,
}

impl From<ViewName> for View {
    fn from(v: ViewName) -> View {
        match v {
            ViewName::X => View::X,
            ViewName::Y => View::Y,
            ViewName::Z => View::Z,
            ViewName::Iso => View::Iso,
        }
    }
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The run file (written by `vesicle solve -o RUN.h5`).
    #[arg(value_name = "RUN.h5")]
    run: PathBuf,
    /// The state to draw (default: the last one).
    #[arg(long, value_name = "K")]
    state: Option<usize>,
    /// What colours the surface.
    #[arg(long, value_enum, value_name = "FIELD", default_value = "H")]
    color: ColorField,
    /// One view (the camera looks along -x, -y, -z or from (1,1,1)).
    #[arg(long, value_enum, value_name = "SIDE", conflicts_with = "views")]
    view: Option<ViewName>,
    /// Several views side by side, comma-separated (default: x,z).
    #[arg(long, value_enum, value_name = "SIDES", value_delimiter = ',')]
    views: Vec<ViewName>,
    /// Height in pixels of each view (a view is at most this wide).
    #[arg(long, value_name = "PX", default_value_t = ShapeOptions::new(&[View::X]).panel_size)]
    width: u32,
    /// The PNG to write.
    #[arg(short = 'o', long = "out", value_name = "PNG")]
    out: PathBuf,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
}

/// Flat-colour values of `--color solid` on the diverging map: fluid blue, solid red.
const FLUID_VALUE: f64 = -0.55;
const SOLID_VALUE: f64 = 0.8;

pub fn run(args: &RenderArgs) -> Result<Report> {
    check_overwrite(&args.out, args.force, std::slice::from_ref(&args.run))?;
    let t0 = Instant::now();
    let (run, state) = stored_state(&args.run, args.state)?;
    let views: Vec<View> = match (args.view, args.views.as_slice()) {
        (Some(v), _) => vec![v.into()],
        (None, []) => vec![View::X, View::Z],
        (None, vs) => vs.iter().map(|&v| v.into()).collect(),
    };
    let surface = &state.surface;
    // Curvatures in units of R (H R, K R²): the reduced values, comparable between runs.
    let radius = run.header().radius;
    let reduced = |field: &[f64], power: i32| -> Vec<f64> {
        field.iter().map(|f| f * radius.powi(power)).collect()
    };
    // The solid's own fields are split at its boundary (see [`SolidSplit`]).
    let split = match args.color {
        ColorField::Solid => Some((
            SolidSplit::of(surface, |_| SOLID_VALUE, |_| FLUID_VALUE),
            "solid",
        )),
        ColorField::Strain => Some((
            SolidSplit::of(surface, |v| surface.strain[v], |_| 0.0),
            "strain",
        )),
        _ => None,
    };
    let (positions, triangles, values, label): (Cow<[_]>, Cow<[_]>, Vec<f64>, &str) = match split {
        Some((split, label)) => (
            split.positions.into(),
            split.triangles.into(),
            split.values,
            label,
        ),
        None => {
            let (values, label) = if args.color == ColorField::MeanCurvature {
                (reduced(&surface.mean_curvature, 1), "H")
            } else {
                (reduced(&surface.gaussian_curvature, 2), "K")
            };
            (
                surface.positions.as_slice().into(),
                surface.triangles.as_slice().into(),
                values,
                label,
            )
        }
    };
    let coloring = match args.color {
        ColorField::MeanCurvature => Coloring::diverging(&values, "mean curvature H R"),
        ColorField::GaussianCurvature => Coloring::diverging(&values, "Gaussian curvature K R^{2}"),
        ColorField::Strain => Coloring::sequential(&values, "strain |ε|"),
        ColorField::Solid => Coloring::diverging(&values, "solid").with_range(-1.0, 1.0),
    };
    let picture = Surface {
        positions: &positions,
        triangles: &triangles,
        coloring,
        boundary_edges: &surface.boundary_edges,
    };
    let mut options = ShapeOptions::new(&views)
        .panel_size(args.width)
        .title(&state_caption(&state));
    // Two flat colours need no bar; the title says which is which.
    if args.color == ColorField::Solid {
        options.colorbar = false;
        options.title = Some(format!(
            "{}   (solid red, fluid blue)",
            state_caption(&state)
        ));
    }
    let canvas = shape::render(&picture, &options)?;
    canvas.save_png(&args.out)?;

    let mut report = Report::new(format!(
        "picture of state {} of {} coloured by {label}",
        state.index,
        run.path()
    ));
    report.put("run", run.path())?;
    report.put("state", state.index)?;
    report.put("color", label)?;
    report.put(
        "views",
        views.iter().map(|v| v.name()).collect::<Vec<_>>().join(","),
    )?;
    report.put("out", shown(&args.out))?;
    report.put("width_px", canvas.width())?;
    report.put("height_px", canvas.height())?;
    report.put("vbar", state.scalars.vbar)?;
    report.put("energy", state.scalars.energy)?;
    report.put("tension", state.scalars.tension)?;
    report.put("wall_s", t0.elapsed().as_secs_f64())?;
    Ok(report)
}

/// The sampled surface with the vertices of solid triangles duplicated, carrying
/// `solid(v)` on solid triangles and `fluid(v)` on fluid ones, so that no colour is
/// interpolated across the boundary (a boundary vertex belongs to both sides).
struct SolidSplit {
    positions: Vec<Vector3<f64>>,
    triangles: Vec<[u32; 3]>,
    values: Vec<f64>,
}

impl SolidSplit {
    fn of(
        surface: &SampledSurface,
        solid: impl Fn(usize) -> f64,
        fluid: impl Fn(usize) -> f64,
    ) -> Self {
        let n = surface.positions.len();
        let mut positions = surface.positions.clone();
        let mut values: Vec<f64> = (0..n).map(fluid).collect();
        // copy[v]: the index of the solid copy of vertex v, made when first needed.
        let mut copy = vec![u32::MAX; n];
        let triangles = surface
            .triangles
            .iter()
            .zip(&surface.solid_triangle)
            .map(|(t, &is_solid)| {
                if !is_solid {
                    return *t;
                }
                t.map(|v| {
                    let v = v as usize;
                    if copy[v] == u32::MAX {
                        copy[v] = positions.len() as u32;
                        positions.push(surface.positions[v]);
                        values.push(solid(v));
                    }
                    copy[v]
                })
            })
            .collect();
        SolidSplit {
            positions,
            triangles,
            values,
        }
    }
}
