//! `vesicle plot phase TABLE --x strain-tension --y tbar-inverse [--log-x --log-y] -o
//! phase.png`: the phase diagram of a collected campaign table
//! ([`vesicle::campaign::phase`]): each cell coloured by the class of the lowest-energy
//! stable state in it, the located transitions drawn as black lines, a legend of the
//! classes. Drawn on the axes of [`vesicle::render::plot::Figure`] (ticks, labels,
//! log axes), the cells painted translucent over its grid.

use super::{check_overwrite, shown, Report};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use vesicle::campaign::collect::{Cell, Table, COLUMNS};
use vesicle::campaign::phase::phase_map;
use vesicle::error::Result;
use vesicle::render::axis::Scale;
use vesicle::render::canvas::{HAlign, Rgb, TextStyle, VAlign};
use vesicle::render::colormap::series_color;
use vesicle::render::plot::{Figure, Series};

/// The x axis: a quantity that varies along a trace.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum PhaseX {
    /// γ̃ = t̄²γ̄/(βΦ).
    StrainTension,
    /// γ̄ = γR²/B_f.
    Tension,
    /// v̄.
    Vbar,
}

/// The y axis: a parameter of the grid.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum PhaseY {
    /// 1/t̄.
    TbarInverse,
    Tbar,
    SolidFraction,
    Beta,
    Poisson,
    SpontaneousCurvature,
}

#[derive(Args, Debug)]
pub struct PhaseArgs {
    /// The table of `vesicle campaign collect` (.csv or .h5).
    #[arg(value_name = "TABLE")]
    table: PathBuf,
    #[arg(long, value_enum, default_value = "strain-tension")]
    x: PhaseX,
    #[arg(long, value_enum, default_value = "tbar-inverse")]
    y: PhaseY,
    /// log10 x axis.
    #[arg(long)]
    log_x: bool,
    /// log10 y axis.
    #[arg(long)]
    log_y: bool,
    /// Cells along x.
    #[arg(long, value_name = "N", default_value_t = 24)]
    bins: usize,
    #[arg(long, value_name = "PX", default_value_t = 800)]
    width: u32,
    #[arg(long, value_name = "PX", default_value_t = 600)]
    height: u32,
    /// The PNG to write.
    #[arg(short = 'o', long = "out", value_name = "PNG")]
    out: PathBuf,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
}

impl PhaseX {
    fn column(self) -> &'static str {
        match self {
            PhaseX::StrainTension => "strain_tension",
            PhaseX::Tension => "tension",
            PhaseX::Vbar => "vbar",
        }
    }
    fn label(self) -> &'static str {
        match self {
            PhaseX::StrainTension => "strain tension t^{2}γR^{2}/(βΦB_{f})",
            PhaseX::Tension => "tension γR^{2}/B_{f}",
            PhaseX::Vbar => "reduced volume v = 3V/(4πR^{3})",
        }
    }
}

impl PhaseY {
    fn label(self) -> &'static str {
        match self {
            PhaseY::TbarInverse => "inverse thickness R/sqrt(B_{s}/Y)",
            PhaseY::Tbar => "thickness sqrt(B_{s}/Y)/R",
            PhaseY::SolidFraction => "solid fraction Φ",
            PhaseY::Beta => "bending ratio B_{s}/B_{f}",
            PhaseY::Poisson => "Poisson ratio ν",
            PhaseY::SpontaneousCurvature => "spontaneous curvature c_{0}R",
        }
    }
    fn value(self, row: &[Cell]) -> Option<f64> {
        let get =
            |name: &str| row[COLUMNS.iter().position(|c| *c == name).expect("a column")].num();
        match self {
            PhaseY::TbarInverse => get("tbar").map(|t| 1.0 / t),
            PhaseY::Tbar => get("tbar"),
            PhaseY::SolidFraction => get("solid_fraction"),
            PhaseY::Beta => get("beta"),
            PhaseY::Poisson => get("poisson"),
            PhaseY::SpontaneousCurvature => get("spontaneous_curvature"),
        }
    }
}

pub fn run(a: &PhaseArgs) -> Result<Report> {
    check_overwrite(&a.out, a.force, std::slice::from_ref(&a.table))?;
    let table = Table::read(&a.table)?;
    let map = phase_map(&table, a.x.column(), &|r| a.y.value(r), a.log_x, a.bins)?;
    // Row extents: halfway to the neighbours, in the axis' scale.
    let fy = |v: f64| if a.log_y { v.log10() } else { v };
    let gy = |s: f64| if a.log_y { 10f64.powf(s) } else { s };
    let n = map.rows.len();
    let half = |i: usize| -> f64 {
        if n == 1 {
            0.5
        } else if i + 1 < n {
            0.5 * (fy(map.rows[i + 1]) - fy(map.rows[i]))
        } else {
            0.5 * (fy(map.rows[i]) - fy(map.rows[i - 1]))
        }
    };
    let row_span = |i: usize| {
        let below = if i == 0 { half(0) } else { half(i - 1) };
        (gy(fy(map.rows[i]) - below), gy(fy(map.rows[i]) + half(i)))
    };
    let scale = |log: bool| if log { Scale::Log10 } else { Scale::Linear };
    let (y0, y1) = (row_span(0).0, row_span(n - 1).1);
    let color_of =
        |class: &str| series_color(map.classes.iter().position(|c| c == class).unwrap_or(0));
    let mut figure = Figure::new(a.width, a.height)
        .title("lowest-energy stable class")
        .x_label(a.x.label())
        .y_label(a.y.label())
        .x_scale(scale(a.log_x))
        .y_scale(scale(a.log_y))
        .x_range(map.edges[0], *map.edges.last().expect("edges"))
        .y_range(y0, y1)
        .legend(false);
    let lines = map.lines();
    for (below, above, points) in &lines {
        let points = if points.len() == 1 {
            // A transition on one row only: a tick across that row.
            let (x, y) = points[0];
            let row = map.rows.iter().position(|r| *r == y).expect("a row");
            let (lo, hi) = row_span(row);
            vec![(x, lo), (x, hi)]
        } else {
            points.clone()
        };
        figure = figure.series(
            Series::curve(&format!("{below} | {above}"), &points).color(Rgb::hex(0x000000)),
        );
    }
    let (mut canvas, axes) = figure.render_with_axes()?;
    canvas.set_clip(Some(axes.area));
    for c in &map.cells {
        let (lo, hi) = row_span(c.row);
        let p0 = axes.to_pixel(map.edges[c.bin], hi);
        let p1 = axes.to_pixel(map.edges[c.bin + 1], lo);
        let color = color_of(&c.class);
        for y in p0[1].round() as i32..p1[1].round() as i32 {
            for x in p0[0].round() as i32..p1[0].round() as i32 {
                canvas.blend(x, y, color, 0.55);
            }
        }
    }
    canvas.set_clip(None);
    // The legend: a swatch and the name of every class, top right inside the axes.
    let u = figure.text_scale();
    let style = TextStyle::new(u, Rgb::hex(0x000000))
        .align(HAlign::Left, VAlign::Center)
        .halo(Rgb::WHITE);
    let step = 12.0 * u as f64;
    let right = axes.area.x1 as f64 - 8.0 * u as f64;
    let width = map
        .classes
        .iter()
        .map(|c| vesicle::render::canvas::text_size(c, u).0)
        .max()
        .unwrap_or(0) as f64;
    for (i, class) in map.classes.iter().enumerate() {
        let y = axes.area.y0 as f64 + step * (i as f64 + 1.0);
        let x = right - width - 2.0 * step;
        canvas.fill_rect(
            [x, y - 0.35 * step],
            [x + 0.7 * step, y + 0.35 * step],
            color_of(class),
        );
        canvas.text([x + step, y], class, &style);
    }
    canvas.save_png(&a.out)?;
    let mut r = Report::new(format!(
        "phase diagram of {} ({} rows, {} cells, classes {}, {} transitions) written to {}",
        shown(&a.table),
        n,
        map.cells.len(),
        map.classes.join(", "),
        map.transitions.len(),
        shown(&a.out)
    ));
    r.put("out", shown(&a.out))?;
    r.put("rows", &map.rows)?;
    r.put("classes", &map.classes)?;
    r.put(
        "transitions",
        map.transitions
            .iter()
            .map(|t| (map.rows[t.row], t.x, &t.below, &t.above))
            .collect::<Vec<_>>(),
    )?;
    Ok(r)
}
