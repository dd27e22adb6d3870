//! x-y figures of solution branches (and other curves: errors against step size,
//! wrinkle laws) with auto-ranged 1-2-5 axes, optional log10 axes, a title, axis
//! labels and a legend.
//!
//! Conventions of a branch diagram:
//! - each [`Series`] (a branch) gets its own colour, in order, from
//!   [`super::colormap::series_color`] unless given one;
//! - a branch is a polyline through its points in order; a segment between two
//!   stable points is drawn solid, a segment with an unstable end dashed, in the same
//!   colour and width, the dash phase running on along consecutive unstable segments.
//!   So a stability change at a fold shows exactly at the marked point;
//! - special points ([`SpecialPoint`]) are dark markers with a white outline, by kind:
//!   fold ▲, branch point ■, crossing ●; each has its text label beside it;
//! - the legend names the series, then (if any branch is unstable somewhere) the two
//!   line styles, then the kinds of special point present. It goes in the corner of
//!   the axes with the least data under it.
//!
//! The data → pixel transform of a rendered figure is returned by
//! [`Figure::render_with_axes`] ([`PlotAxes::to_pixel`]), for tests and callers that
//! annotate.

pub use super::axis::Scale;
use super::axis::{auto_range, check_range, Axis};
use super::canvas::{
    text_size, Canvas, HAlign, MarkerShape, PixelRect, Point, Rgb, Stroke, TextStyle, VAlign,
};
use super::colorbar::INK;
use super::colormap::series_color;
use super::RenderError;
use std::path::Path;

/// One computed state on a branch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BranchPoint {
    pub x: f64,
    pub y: f64,
    pub stable: bool,
}

impl BranchPoint {
    pub fn new(x: f64, y: f64, stable: bool) -> Self {
        BranchPoint { x, y, stable }
    }
}

/// A branch or curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<BranchPoint>,
    pub color: Option<Rgb>,
    /// Join the points by lines.
    pub line: bool,
    /// A marker at every point.
    pub marker: Option<MarkerShape>,
}

impl Series {
    pub fn new(label: &str, points: Vec<BranchPoint>) -> Self {
        Series {
            label: label.to_string(),
            points,
            color: None,
            line: true,
            marker: None,
        }
    }

    /// A curve without stability information (all solid), from (x, y) pairs.
    pub fn curve(label: &str, xy: &[(f64, f64)]) -> Self {
        Series::new(
            label,
            xy.iter()
                .map(|&(x, y)| BranchPoint::new(x, y, true))
                .collect(),
        )
    }

    pub fn color(mut self, color: Rgb) -> Self {
        self.color = Some(color);
        self
    }

    pub fn markers(mut self, shape: MarkerShape) -> Self {
        self.marker = Some(shape);
        self
    }

    /// Markers only (measured data rather than a branch).
    pub fn without_line(mut self) -> Self {
        self.line = false;
        self.marker = self.marker.or(Some(MarkerShape::Circle));
        self
    }
}

/// Kinds of special points on branches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    Fold,
    BranchPoint,
    Crossing,
}

impl PointKind {
    pub fn marker(self) -> MarkerShape {
        match self {
            PointKind::Fold => MarkerShape::Triangle,
            PointKind::BranchPoint => MarkerShape::Square,
            PointKind::Crossing => MarkerShape::Circle,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            PointKind::Fold => "fold",
            PointKind::BranchPoint => "branch point",
            PointKind::Crossing => "crossing",
        }
    }

    const ALL: [PointKind; 3] = [PointKind::Fold, PointKind::BranchPoint, PointKind::Crossing];
}

#[derive(Clone, Debug, PartialEq)]
pub struct SpecialPoint {
    pub x: f64,
    pub y: f64,
    pub kind: PointKind,
    pub label: String,
}

impl SpecialPoint {
    pub fn new(x: f64, y: f64, kind: PointKind, label: &str) -> Self {
        SpecialPoint {
            x,
            y,
            kind,
            label: label.to_string(),
        }
    }
}

/// A figure, built by chaining; [`Figure::render`] or [`Figure::save`] draws it.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub width: u32,
    pub height: u32,
    pub title: Option<String>,
    pub x_label: String,
    pub y_label: String,
    pub x_scale: Scale,
    pub y_scale: Scale,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
    pub specials: Vec<SpecialPoint>,
    pub legend: bool,
    pub grid: bool,
}

/// The placed axes of a rendered figure.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotAxes {
    pub x: Axis,
    pub y: Axis,
    /// The plotting area inside the frame.
    pub area: PixelRect,
    /// The legend box, if drawn.
    pub legend: Option<PixelRect>,
}

impl PlotAxes {
    /// Pixel position of the data point (x, y).
    pub fn to_pixel(&self, x: f64, y: f64) -> Point {
        [self.x.to_pixel(x), self.y.to_pixel(y)]
    }
}

/// Light grey of grid lines.
const GRID: Rgb = Rgb::hex(0xe4e4e4);

impl Figure {
    pub fn new(width: u32, height: u32) -> Self {
        Figure {
            width,
            height,
            title: None,
            x_label: String::new(),
            y_label: String::new(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            specials: Vec::new(),
            legend: true,
            grid: true,
        }
    }

    pub fn title(mut self, title: &str) -> Self {
        self.title = Some(title.to_string());
        self
    }

    pub fn x_label(mut self, label: &str) -> Self {
        self.x_label = label.to_string();
        self
    }

    pub fn y_label(mut self, label: &str) -> Self {
        self.y_label = label.to_string();
        self
    }

    pub fn x_scale(mut self, scale: Scale) -> Self {
        self.x_scale = scale;
        self
    }

    pub fn y_scale(mut self, scale: Scale) -> Self {
        self.y_scale = scale;
        self
    }

    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    pub fn series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    pub fn special(mut self, point: SpecialPoint) -> Self {
        self.specials.push(point);
        self
    }

    pub fn legend(mut self, on: bool) -> Self {
        self.legend = on;
        self
    }

    pub fn grid(mut self, on: bool) -> Self {
        self.grid = on;
        self
    }

    /// Text scale: 2 for an 800 × 600 figure.
    pub fn text_scale(&self) -> u32 {
        ((self.width.min(self.height * 4 / 3) as f64 / 400.0).round() as u32).max(1)
    }

    /// Draws the figure and writes it to `path` as PNG (atomically).
    pub fn save(&self, path: &Path) -> Result<(), RenderError> {
        self.render()?.save_png(path)
    }

    pub fn render(&self) -> Result<Canvas, RenderError> {
        Ok(self.render_with_axes()?.0)
    }

    /// The figure and its axes (the data → pixel transform).
    pub fn render_with_axes(&self) -> Result<(Canvas, PlotAxes), RenderError> {
        self.check_data()?;
        let mut canvas = Canvas::new(self.width, self.height, Rgb::WHITE)?;
        let u = self.text_scale();
        let uf = u as f64;
        let axes = self.layout(u)?;
        let area = axes.area;
        let (ax0, ay0, ax1, ay1) = (
            area.x0 as f64,
            area.y0 as f64,
            area.x1 as f64,
            area.y1 as f64,
        );

        if self.grid {
            let grid = Stroke::solid(1.0, GRID);
            for &t in &axes.x.ticks {
                let x = snap(axes.x.to_pixel(t));
                canvas.stroke(&[[x, ay0], [x, ay1]], &grid);
            }
            for &t in &axes.y.ticks {
                let y = snap(axes.y.to_pixel(t));
                canvas.stroke(&[[ax0, y], [ax1, y]], &grid);
            }
        }

        canvas.set_clip(Some(area));
        let line_width = 1.25 * uf;
        for (k, s) in self.series.iter().enumerate() {
            let color = s.color.unwrap_or_else(|| series_color(k));
            let pixels: Vec<Point> = s.points.iter().map(|p| axes.to_pixel(p.x, p.y)).collect();
            if s.line {
                let (solid, dashed) = stability_runs(&s.points, &pixels);
                canvas.stroke_paths(&solid, &Stroke::solid(line_width, color));
                canvas.stroke_paths(&dashed, &dashed_stroke(line_width, color, uf));
                if pixels.len() == 1 && s.marker.is_none() {
                    canvas.marker(pixels[0], MarkerShape::Circle, 2.0 * uf, color, None);
                }
            }
            if let Some(shape) = s.marker {
                for &p in &pixels {
                    canvas.marker(p, shape, 3.5 * uf, color, Some((Rgb::WHITE, 0.5 * uf)));
                }
            }
        }
        let label_style = TextStyle::new(u, INK)
            .align(HAlign::Left, VAlign::Bottom)
            .halo(Rgb::WHITE);
        for sp in &self.specials {
            let p = axes.to_pixel(sp.x, sp.y);
            canvas.marker(
                p,
                sp.kind.marker(),
                special_radius(uf),
                INK,
                Some((Rgb::WHITE, 0.75 * uf)),
            );
        }
        canvas.set_clip(None);
        for sp in &self.specials {
            let p = axes.to_pixel(sp.x, sp.y);
            let off = special_radius(uf) + 1.5 * uf;
            canvas.text([p[0] + off, p[1] - off], &sp.label, &label_style);
        }

        self.draw_frame(&mut canvas, &axes, u);
        let legend = if self.legend {
            self.draw_legend(&mut canvas, &axes, u)
        } else {
            None
        };
        Ok((canvas, PlotAxes { legend, ..axes }))
    }

    fn check_data(&self) -> Result<(), RenderError> {
        let mut any = false;
        for s in &self.series {
            for (index, p) in s.points.iter().enumerate() {
                any = true;
                if !(p.x.is_finite() && p.y.is_finite()) {
                    return Err(RenderError::NonFinitePoint {
                        series: s.label.clone(),
                        index,
                        x: p.x,
                        y: p.y,
                    });
                }
                let what = || format!("series {:?}, point {index},", s.label);
                check_positive(self.x_scale, "x", p.x, what)?;
                check_positive(self.y_scale, "y", p.y, what)?;
            }
        }
        for (index, p) in self.specials.iter().enumerate() {
            any = true;
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(RenderError::NonFinitePoint {
                    series: format!("special point {:?}", p.label),
                    index,
                    x: p.x,
                    y: p.y,
                });
            }
            let what = || format!("special point {:?}", p.label);
            check_positive(self.x_scale, "x", p.x, what)?;
            check_positive(self.y_scale, "y", p.y, what)?;
        }
        if !any && (self.x_range.is_none() || self.y_range.is_none()) {
            return Err(RenderError::NoData);
        }
        if let Some((lo, hi)) = self.x_range {
            check_range("x", self.x_scale, lo, hi)?;
        }
        if let Some((lo, hi)) = self.y_range {
            check_range("y", self.y_scale, lo, hi)?;
        }
        Ok(())
    }

    fn range(
        &self,
        fixed: Option<(f64, f64)>,
        scale: Scale,
        pick: fn(&BranchPoint) -> f64,
        pick_special: fn(&SpecialPoint) -> f64,
    ) -> (f64, f64) {
        fixed.unwrap_or_else(|| {
            let values = self
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(pick))
                .chain(self.specials.iter().map(pick_special));
            // check_data guarantees at least one point when a range is automatic.
            auto_range(scale, values).unwrap_or((0.0, 1.0))
        })
    }

    /// Margins from the sizes of the labels, then the axes in the remaining area.
    fn layout(&self, u: u32) -> Result<PlotAxes, RenderError> {
        let (w, h) = (self.width as f64, self.height as f64);
        let uf = u as f64;
        let pad = 6.0 * uf;
        let tick = 4.0 * uf;
        let gap = 3.0 * uf;
        let (_, label_h) = text_size("0", u);
        let label_h = label_h as f64;
        let title_h = self
            .title
            .as_ref()
            .map_or(0.0, |t| text_size(t, u + 1).1 as f64 + gap);
        let x_label_h = if self.x_label.is_empty() {
            0.0
        } else {
            text_size(&self.x_label, u).1 as f64 + gap
        };
        let y_label_h = if self.y_label.is_empty() {
            0.0
        } else {
            text_size(&self.y_label, u).1 as f64 + gap
        };

        let (xlo, xhi) = self.range(self.x_range, self.x_scale, |p| p.x, |p| p.x);
        let (ylo, yhi) = self.range(self.y_range, self.y_scale, |p| p.y, |p| p.y);
        // Tick density from a first guess of the area: labels about 40u (x) and 30u (y) apart.
        let guess_w = w - 2.0 * pad - y_label_h - 40.0 * uf;
        let guess_h = h - 2.0 * pad - title_h - x_label_h - label_h - tick;
        let x = Axis::new(
            self.x_scale,
            xlo,
            xhi,
            ((guess_w / (45.0 * uf)) as usize).clamp(3, 10),
        );
        let y = Axis::new(
            self.y_scale,
            ylo,
            yhi,
            ((guess_h / (30.0 * uf)) as usize).clamp(3, 10),
        );
        let y_tick_w = y
            .labels
            .iter()
            .map(|l| text_size(l, u).0)
            .max()
            .unwrap_or(0) as f64;
        let x_tick_h = x
            .labels
            .iter()
            .map(|l| text_size(l, u).1)
            .max()
            .unwrap_or(0) as f64;
        let last_x_w = x.labels.last().map_or(0, |l| text_size(l, u).0) as f64;

        let left = (pad + y_label_h + y_tick_w + gap + tick).round();
        let right = (w - pad - (0.5 * last_x_w).max(pad)).round();
        let top = (pad + title_h + 0.5 * label_h).round();
        let bottom = (h - pad - x_label_h - x_tick_h - gap - tick).round();
        if right - left < 20.0 || bottom - top < 20.0 {
            return Err(RenderError::ImageSize {
                width: self.width as u64,
                height: self.height as u64,
            });
        }
        let area = PixelRect {
            x0: left as i32,
            y0: top as i32,
            x1: right as i32,
            y1: bottom as i32,
        };
        Ok(PlotAxes {
            x: x.placed(left, right),
            y: y.placed(bottom, top),
            area,
            legend: None,
        })
    }

    fn draw_frame(&self, canvas: &mut Canvas, axes: &PlotAxes, u: u32) {
        let uf = u as f64;
        let (ax0, ay0, ax1, ay1) = (
            axes.area.x0 as f64,
            axes.area.y0 as f64,
            axes.area.x1 as f64,
            axes.area.y1 as f64,
        );
        canvas.outline(axes.area, INK);
        let (tick, minor, gap) = (4.0 * uf, 2.0 * uf, 3.0 * uf);
        let tick_stroke = Stroke::solid(1.0, INK);
        let x_style = TextStyle::new(u, INK).align(HAlign::Center, VAlign::Top);
        for (&t, label) in axes.x.ticks.iter().zip(&axes.x.labels) {
            let x = snap(axes.x.to_pixel(t));
            canvas.stroke(&[[x, ay1 + 0.5], [x, ay1 + 0.5 + tick]], &tick_stroke);
            let top_of_label = ay1 + tick + gap - font_top_offset(label, u);
            canvas.text([x, top_of_label], label, &x_style);
        }
        for &t in &axes.x.minor {
            let x = snap(axes.x.to_pixel(t));
            canvas.stroke(&[[x, ay1 + 0.5], [x, ay1 + 0.5 + minor]], &tick_stroke);
        }
        let y_style = TextStyle::new(u, INK).align(HAlign::Right, VAlign::Center);
        for (&t, label) in axes.y.ticks.iter().zip(&axes.y.labels) {
            let y = snap(axes.y.to_pixel(t));
            canvas.stroke(&[[ax0 - 0.5 - tick, y], [ax0 - 0.5, y]], &tick_stroke);
            canvas.text([ax0 - tick - gap, y], label, &y_style);
        }
        for &t in &axes.y.minor {
            let y = snap(axes.y.to_pixel(t));
            canvas.stroke(&[[ax0 - 0.5 - minor, y], [ax0 - 0.5, y]], &tick_stroke);
        }
        let pad = 6.0 * uf;
        if !self.x_label.is_empty() {
            let style = TextStyle::new(u, INK).align(HAlign::Center, VAlign::Bottom);
            canvas.text(
                [0.5 * (ax0 + ax1), self.height as f64 - pad],
                &self.x_label,
                &style,
            );
        }
        if !self.y_label.is_empty() {
            let style = TextStyle::new(u, INK)
                .align(HAlign::Center, VAlign::Top)
                .rotated();
            canvas.text(
                [pad - font_top_offset(&self.y_label, u), 0.5 * (ay0 + ay1)],
                &self.y_label,
                &style,
            );
        }
        if let Some(title) = &self.title {
            let style = TextStyle::new(u + 1, INK).align(HAlign::Center, VAlign::Top);
            canvas.text(
                [0.5 * (ax0 + ax1), pad - font_top_offset(title, u + 1)],
                title,
                &style,
            );
        }
    }

    /// Legend entries: (label, what to draw as the sample).
    fn legend_entries(&self) -> Vec<(String, Sample)> {
        let mut entries: Vec<(String, Sample)> = self
            .series
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.label.is_empty())
            .map(|(k, s)| {
                let color = s.color.unwrap_or_else(|| series_color(k));
                (
                    s.label.clone(),
                    Sample::Series {
                        color,
                        line: s.line,
                        marker: s.marker,
                    },
                )
            })
            .collect();
        let branch = |s: &Series| s.line && s.points.len() > 1;
        let unstable = self
            .series
            .iter()
            .filter(|s| branch(s))
            .any(|s| s.points.iter().any(|p| !p.stable));
        if unstable {
            entries.push(("stable".into(), Sample::Line { dashed: false }));
            entries.push(("unstable".into(), Sample::Line { dashed: true }));
        }
        for kind in PointKind::ALL {
            if self.specials.iter().any(|p| p.kind == kind) {
                entries.push((kind.name().into(), Sample::Special(kind)));
            }
        }
        entries
    }

    fn draw_legend(&self, canvas: &mut Canvas, axes: &PlotAxes, u: u32) -> Option<PixelRect> {
        let entries = self.legend_entries();
        if entries.is_empty() {
            return None;
        }
        let uf = u as f64;
        let (pad, sample_w, row_h) = (5.0 * uf, 22.0 * uf, 13.0 * uf);
        let text_w = entries
            .iter()
            .map(|(l, _)| text_size(l, u).0)
            .max()
            .unwrap_or(0) as f64;
        let (bw, bh) = (
            pad * 3.0 + sample_w + text_w,
            pad * 2.0 + row_h * entries.len() as f64,
        );
        let inset = 6.0 * uf;
        let a = axes.area;
        let corners = [
            [a.x1 as f64 - inset - bw, a.y0 as f64 + inset],
            [a.x0 as f64 + inset, a.y0 as f64 + inset],
            [a.x1 as f64 - inset - bw, a.y1 as f64 - inset - bh],
            [a.x0 as f64 + inset, a.y1 as f64 - inset - bh],
        ];
        let occupied = self.data_pixels(axes);
        let crowd = |c: &[f64; 2]| {
            occupied
                .iter()
                .filter(|p| p[0] >= c[0] && p[0] <= c[0] + bw && p[1] >= c[1] && p[1] <= c[1] + bh)
                .count()
        };
        let best = corners
            .iter()
            .min_by_key(|c| crowd(c))
            .copied()
            .unwrap_or(corners[0]);
        let [x0, y0] = [best[0].round(), best[1].round()];
        canvas.fill_rect([x0, y0], [x0 + bw, y0 + bh], Rgb::WHITE);
        let inner = PixelRect {
            x0: x0 as i32 + 1,
            y0: y0 as i32 + 1,
            x1: (x0 + bw) as i32 - 1,
            y1: (y0 + bh) as i32 - 1,
        };
        canvas.outline(inner, Rgb::hex(0xb0b0b0));
        let style = TextStyle::new(u, INK).align(HAlign::Left, VAlign::Center);
        for (i, (label, sample)) in entries.iter().enumerate() {
            let cy = y0 + pad + row_h * (i as f64 + 0.5);
            let (sx0, sx1) = (x0 + pad, x0 + pad + sample_w);
            let mid = [0.5 * (sx0 + sx1), cy];
            let line_width = 1.25 * uf;
            match *sample {
                Sample::Series {
                    color,
                    line,
                    marker,
                } => {
                    if line {
                        canvas.stroke(&[[sx0, cy], [sx1, cy]], &Stroke::solid(line_width, color));
                    }
                    if let Some(shape) = marker {
                        canvas.marker(mid, shape, 3.5 * uf, color, Some((Rgb::WHITE, 0.5 * uf)));
                    }
                }
                Sample::Line { dashed } => {
                    let grey = Rgb::hex(0x555555);
                    let stroke = if dashed {
                        dashed_stroke(line_width, grey, uf)
                    } else {
                        Stroke::solid(line_width, grey)
                    };
                    canvas.stroke(&[[sx0, cy], [sx1, cy]], &stroke);
                }
                Sample::Special(kind) => {
                    canvas.marker(
                        mid,
                        kind.marker(),
                        special_radius(uf),
                        INK,
                        Some((Rgb::WHITE, 0.75 * uf)),
                    );
                }
            }
            canvas.text([sx1 + pad, cy], label, &style);
        }
        Some(PixelRect {
            x0: x0 as i32,
            y0: y0 as i32,
            x1: (x0 + bw) as i32,
            y1: (y0 + bh) as i32,
        })
    }

    /// Pixels the data passes through: every point and samples every 4 px along lines.
    fn data_pixels(&self, axes: &PlotAxes) -> Vec<Point> {
        let mut out = Vec::new();
        for s in &self.series {
            let pixels: Vec<Point> = s.points.iter().map(|p| axes.to_pixel(p.x, p.y)).collect();
            out.extend_from_slice(&pixels);
            if s.line {
                for w in pixels.windows(2) {
                    let len = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
                    let n = (len / 4.0).ceil().min(10_000.0) as usize;
                    out.extend((1..n).map(|i| {
                        let t = i as f64 / n as f64;
                        [
                            w[0][0] + t * (w[1][0] - w[0][0]),
                            w[0][1] + t * (w[1][1] - w[0][1]),
                        ]
                    }));
                }
            }
        }
        out.extend(self.specials.iter().map(|p| axes.to_pixel(p.x, p.y)));
        out
    }
}

#[derive(Clone, Copy, Debug)]
enum Sample {
    Series {
        color: Rgb,
        line: bool,
        marker: Option<MarkerShape>,
    },
    Line {
        dashed: bool,
    },
    Special(PointKind),
}

fn check_positive(
    scale: Scale,
    axis: &'static str,
    value: f64,
    what: impl Fn() -> String,
) -> Result<(), RenderError> {
    if scale == Scale::Log10 && value <= 0.0 {
        return Err(RenderError::NotPositiveOnLogAxis {
            what: what(),
            axis,
            value,
        });
    }
    Ok(())
}

/// The middle of the pixel containing `v`, so that 1-px lines are crisp.
fn snap(v: f64) -> f64 {
    v.floor() + 0.5
}

fn special_radius(uf: f64) -> f64 {
    5.0 * uf
}

/// The dash pattern of unstable segments: 5u on, 3.5u off.
fn dashed_stroke(width: f64, color: Rgb, uf: f64) -> Stroke {
    Stroke::solid(width, color).dashed(5.0 * uf, 3.5 * uf)
}

/// How far above the cap top the text's highest glyph reaches (superscripts), so a
/// label placed by its top does not run into what is above it.
fn font_top_offset(text: &str, scale: u32) -> f64 {
    let l = super::font::layout(text, scale);
    (-(super::font::CAP_HEIGHT as i32 * scale as i32) - l.top) as f64
}

/// Splits a branch into maximal runs of solid (both ends stable) and dashed (an end
/// unstable) segments, as pixel polylines.
pub fn stability_runs(
    points: &[BranchPoint],
    pixels: &[Point],
) -> (Vec<Vec<Point>>, Vec<Vec<Point>>) {
    let (mut solid, mut dashed) = (Vec::new(), Vec::new());
    let mut run: Vec<Point> = Vec::new();
    let mut run_stable = true;
    for i in 1..points.len() {
        let stable = points[i - 1].stable && points[i].stable;
        if run.is_empty() || stable != run_stable {
            if run.len() > 1 {
                if run_stable {
                    solid.push(std::mem::take(&mut run))
                } else {
                    dashed.push(std::mem::take(&mut run))
                }
            }
            run = vec![pixels[i - 1]];
            run_stable = stable;
        }
        run.push(pixels[i]);
    }
    if run.len() > 1 {
        if run_stable {
            solid.push(run)
        } else {
            dashed.push(run)
        }
    }
    (solid, dashed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_is_dashed_when_either_end_is_unstable() {
        let stab = [true, true, false, false, true, true];
        let points: Vec<BranchPoint> = stab
            .iter()
            .enumerate()
            .map(|(i, &s)| BranchPoint::new(i as f64, 0.0, s))
            .collect();
        let pixels: Vec<Point> = points.iter().map(|p| [p.x, p.y]).collect();
        let (solid, dashed) = stability_runs(&points, &pixels);
        let xs = |runs: &Vec<Vec<Point>>| {
            runs.iter()
                .map(|r| r.iter().map(|p| p[0] as i32).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        assert_eq!(xs(&solid), vec![vec![0, 1], vec![4, 5]]);
        assert_eq!(xs(&dashed), vec![vec![1, 2, 3, 4]]);
    }

    #[test]
    fn bad_data_is_refused_with_its_place() {
        let nan = Figure::new(400, 300).series(Series::curve("a", &[(0.0, 1.0), (f64::NAN, 2.0)]));
        assert!(matches!(
            nan.render(),
            Err(RenderError::NonFinitePoint { index: 1, .. })
        ));
        let log = Figure::new(400, 300)
            .y_scale(Scale::Log10)
            .series(Series::curve("e", &[(1.0, 0.0)]));
        let err = log.render().unwrap_err();
        assert!(err.to_string().contains("series \"e\", point 0"), "{err}");
        assert_eq!(
            Figure::new(400, 300).render().unwrap_err(),
            RenderError::NoData
        );
        let range = Figure::new(400, 300)
            .x_range(2.0, 1.0)
            .series(Series::curve("a", &[(0.0, 1.0)]));
        assert!(matches!(
            range.render(),
            Err(RenderError::AxisRange { axis: "x", .. })
        ));
        let tiny = Figure::new(30, 30).series(Series::curve("a", &[(0.0, 1.0)]));
        assert!(matches!(tiny.render(), Err(RenderError::ImageSize { .. })));
    }
}
