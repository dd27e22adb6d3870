//! The RGB image every picture is drawn on, with the few primitives pictures need:
//! anti-aliased strokes (solid or dashed), filled polygons and rectangles, markers,
//! text in the crate's bitmap font, and atomic PNG writing.
//!
//! Coordinates are pixels, x to the right and y down; pixel (i, j) covers the unit
//! square [i, i+1) × [j, j+1), so its centre is (i + ½, j + ½). Anti-aliasing is by
//! coverage: a stroke is the set of points within width/2 of the path (round caps
//! and joins), each pixel is blended by how far its centre is inside that set; a
//! polygon is covered exactly along each of 8 sub-rows per pixel row (non-zero
//! winding). Coverage of one stroke or polygon is gathered into a mask first and
//! blended once, so overlapping pieces of one path do not darken each other.
//! Blending is in sRGB values, as in most drawing programs.
//!
//! Everything can be clipped to a rectangle ([`Canvas::set_clip`]), which is how a
//! plot keeps its data inside the axes.

use super::font::{self, CAP_HEIGHT, GLYPH_HEIGHT, GLYPH_WIDTH};
use super::{RenderError, MAX_IMAGE_SIDE};
use std::path::Path;

/// A point in pixel coordinates.
pub type Point = [f64; 2];

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb {
    pub r: u8,
    pub g: u8,
    pub b: u8,
}

impl Rgb {
    pub const WHITE: Rgb = Rgb::hex(0xffffff);
    pub const BLACK: Rgb = Rgb::hex(0x000000);

    pub const fn new(r: u8, g: u8, b: u8) -> Self {
        Rgb { r, g, b }
    }

    /// From `0xRRGGBB`.
    pub const fn hex(rgb: u32) -> Self {
        Rgb::new((rgb >> 16) as u8, (rgb >> 8) as u8, rgb as u8)
    }

    /// `self` moved the fraction `t` (0..1) of the way to `other`.
    pub fn lerp(self, other: Rgb, t: f64) -> Rgb {
        let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * t).round() as u8;
        Rgb::new(
            mix(self.r, other.r),
            mix(self.g, other.g),
            mix(self.b, other.b),
        )
    }

    /// Every channel multiplied by `factor` (clamped to 0..=255).
    pub fn scaled(self, factor: f64) -> Rgb {
        let s = |a: u8| (a as f64 * factor).round().clamp(0.0, 255.0) as u8;
        Rgb::new(s(self.r), s(self.g), s(self.b))
    }

    /// Largest channel difference to `other`: the tests' measure of "the same colour".
    pub fn distance(self, other: Rgb) -> u8 {
        [
            self.r.abs_diff(other.r),
            self.g.abs_diff(other.g),
            self.b.abs_diff(other.b),
        ]
        .into_iter()
        .max()
        .unwrap_or(0)
    }

    /// Rec. 709 luma, 0 (black) to 1 (white).
    pub fn luma(self) -> f64 {
        (0.2126 * self.r as f64 + 0.7152 * self.g as f64 + 0.0722 * self.b as f64) / 255.0
    }
}

/// How a path is stroked: width in pixels, colour, opacity, and an optional dash
/// pattern `[on, off]` in pixels along the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stroke {
    pub width: f64,
    pub color: Rgb,
    pub opacity: f64,
    pub dash: Option<[f64; 2]>,
}

impl Stroke {
    pub fn solid(width: f64, color: Rgb) -> Self {
        Stroke {
            width,
            color,
            opacity: 1.0,
            dash: None,
        }
    }

    pub fn dashed(self, on: f64, off: f64) -> Self {
        Stroke {
            dash: Some([on, off]),
            ..self
        }
    }

    pub fn opacity(self, opacity: f64) -> Self {
        Stroke { opacity, ..self }
    }
}

/// Marker shapes of plots; all are sized by the radius of their circumscribed circle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarkerShape {
    Circle,
    Square,
    Diamond,
    Triangle,
    Cross,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HAlign {
    Left,
    Center,
    Right,
}

/// Vertical anchor of text: the top or middle of the capitals, the baseline, or the
/// bottom of the descenders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VAlign {
    Top,
    Center,
    Baseline,
    Bottom,
}

/// Text direction: left to right, or bottom to top (turned 90° counter-clockwise,
/// as y-axis labels are).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rotation {
    None,
    Ccw90,
}

/// How text is drawn. The alignment is relative to the text's own direction, so a
/// rotated label centred on an axis stays centred.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextStyle {
    pub scale: u32,
    pub color: Rgb,
    pub halign: HAlign,
    pub valign: VAlign,
    pub rotation: Rotation,
    /// A border of this colour around every glyph, so text stays readable over lines.
    pub halo: Option<Rgb>,
}

impl TextStyle {
    pub fn new(scale: u32, color: Rgb) -> Self {
        TextStyle {
            scale,
            color,
            halign: HAlign::Left,
            valign: VAlign::Baseline,
            rotation: Rotation::None,
            halo: None,
        }
    }

    pub fn align(self, halign: HAlign, valign: VAlign) -> Self {
        TextStyle {
            halign,
            valign,
            ..self
        }
    }

    pub fn rotated(self) -> Self {
        TextStyle {
            rotation: Rotation::Ccw90,
            ..self
        }
    }

    pub fn halo(self, color: Rgb) -> Self {
        TextStyle {
            halo: Some(color),
            ..self
        }
    }
}

/// Width and height in pixels of `text` at `scale`, unrotated (height from the top of
/// the highest superscript to the bottom of the descenders).
pub fn text_size(text: &str, scale: u32) -> (u32, u32) {
    let l = font::layout(text, scale);
    (l.width as u32, (l.bottom - l.top) as u32)
}

/// An integer pixel rectangle `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl PixelRect {
    fn intersect(self, o: PixelRect) -> PixelRect {
        PixelRect {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        }
    }

    fn is_empty(self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    /// The pixels touched by the real box `[lo, hi]`.
    fn covering(lo: Point, hi: Point) -> PixelRect {
        let f = |v: f64| v.clamp(-1e9, 1e9).floor() as i32;
        PixelRect {
            x0: f(lo[0]),
            y0: f(lo[1]),
            x1: f(hi[0]) + 1,
            y1: f(hi[1]) + 1,
        }
    }
}

/// An RGB image, 8 bits per channel, rows top to bottom.
#[derive(Clone, Debug)]
pub struct Canvas {
    width: u32,
    height: u32,
    data: Vec<u8>,
    clip: PixelRect,
}

impl Canvas {
    /// A `width × height` image filled with `background`; each side in
    /// `1..=MAX_IMAGE_SIDE`.
    pub fn new(width: u32, height: u32, background: Rgb) -> Result<Self, RenderError> {
        if !(1..=MAX_IMAGE_SIDE).contains(&width) || !(1..=MAX_IMAGE_SIDE).contains(&height) {
            return Err(RenderError::ImageSize {
                width: width as u64,
                height: height as u64,
            });
        }
        let data = [background.r, background.g, background.b].repeat((width * height) as usize);
        Ok(Canvas {
            width,
            height,
            data,
            clip: Self::full(width, height),
        })
    }

    fn full(width: u32, height: u32) -> PixelRect {
        PixelRect {
            x0: 0,
            y0: 0,
            x1: width as i32,
            y1: height as i32,
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The raw RGB bytes, row-major.
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    pub fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// Restricts drawing to `rect` (None: the whole image).
    pub fn set_clip(&mut self, rect: Option<PixelRect>) {
        let full = Self::full(self.width, self.height);
        self.clip = rect.map_or(full, |r| r.intersect(full));
    }

    /// The colour at pixel (x, y); panics outside the image (a caller's bug).
    pub fn pixel(&self, x: u32, y: u32) -> Rgb {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside the image"
        );
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Rgb::new(self.data[i], self.data[i + 1], self.data[i + 2])
    }

    /// Mixes `color` into pixel (x, y) with weight `alpha`; nothing outside the clip.
    pub fn blend(&mut self, x: i32, y: i32, color: Rgb, alpha: f64) {
        let c = self.clip;
        if x < c.x0 || x >= c.x1 || y < c.y0 || y >= c.y1 || alpha <= 0.0 {
            return;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        if alpha >= 1.0 {
            self.data[i..i + 3].copy_from_slice(&[color.r, color.g, color.b]);
        } else {
            let old = Rgb::new(self.data[i], self.data[i + 1], self.data[i + 2]);
            let new = old.lerp(color, alpha);
            self.data[i..i + 3].copy_from_slice(&[new.r, new.g, new.b]);
        }
    }

    /// Fills the real rectangle `[x0, x1] × [y0, y1]`, edge pixels by their covered area.
    pub fn fill_rect(&mut self, lo: Point, hi: Point, color: Rgb) {
        let (x0, x1) = (lo[0].min(hi[0]), lo[0].max(hi[0]));
        let (y0, y1) = (lo[1].min(hi[1]), lo[1].max(hi[1]));
        let r = PixelRect::covering([x0, y0], [x1, y1]).intersect(self.clip);
        let overlap = |a: f64, b: f64, i: i32| (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
        for y in r.y0..r.y1 {
            let cy = overlap(y0, y1, y);
            for x in r.x0..r.x1 {
                self.blend(x, y, color, cy * overlap(x0, x1, x));
            }
        }
    }

    /// Copies `src` with its top-left corner at (x, y) (clipped).
    pub fn blit(&mut self, src: &Canvas, x: i32, y: i32) {
        let target = PixelRect {
            x0: x,
            y0: y,
            x1: x + src.width as i32,
            y1: y + src.height as i32,
        }
        .intersect(self.clip);
        if target.is_empty() {
            return;
        }
        let n = 3 * (target.x1 - target.x0) as usize;
        for ty in target.y0..target.y1 {
            let (sx, sy) = ((target.x0 - x) as usize, (ty - y) as usize);
            let from = 3 * (sy * src.width as usize + sx);
            let to = 3 * (ty as usize * self.width as usize + target.x0 as usize);
            self.data[to..to + n].copy_from_slice(&src.data[from..from + n]);
        }
    }

    /// The image shrunk by the integer `factor`, each pixel the mean of a
    /// `factor × factor` block (how supersampled renderings are anti-aliased); a
    /// partial block at the right or bottom edge is dropped.
    pub fn downsampled(&self, factor: u32) -> Canvas {
        let f = factor.clamp(1, self.width.min(self.height)) as usize;
        let (w, h) = (self.width as usize / f, self.height as usize / f);
        let stride = 3 * self.width as usize;
        let mut data = vec![0u8; 3 * w * h];
        let mut sums = vec![0u32; 3 * w];
        let (area, half) = ((f * f) as u32, (f * f / 2) as u32);
        for (y, out) in data.chunks_exact_mut(3 * w).enumerate() {
            sums.iter_mut().for_each(|s| *s = 0);
            for sy in y * f..y * f + f {
                let row = &self.data[sy * stride..sy * stride + 3 * w * f];
                for (x, block) in row.chunks_exact(3 * f).enumerate() {
                    for px in block.chunks_exact(3) {
                        for c in 0..3 {
                            sums[3 * x + c] += px[c] as u32;
                        }
                    }
                }
            }
            for (o, &s) in out.iter_mut().zip(&sums) {
                *o = ((s + half) / area) as u8;
            }
        }
        Canvas {
            width: w as u32,
            height: h as u32,
            data,
            clip: Self::full(w as u32, h as u32),
        }
    }

    /// Strokes the polyline `path` (round caps and joins).
    pub fn stroke(&mut self, path: &[Point], stroke: &Stroke) {
        self.stroke_paths(std::slice::from_ref(&path.to_vec()), stroke);
    }

    /// Strokes several polylines as one shape (overlaps are not blended twice).
    pub fn stroke_paths(&mut self, paths: &[Vec<Point>], stroke: &Stroke) {
        let dashes: Vec<Vec<Point>>;
        let pieces = match stroke.dash {
            Some([on, off]) if on > 0.0 && off > 0.0 => {
                dashes = paths.iter().flat_map(|p| dash_pieces(p, on, off)).collect();
                &dashes
            }
            _ => paths,
        };
        let half = 0.5 * stroke.width.max(1.0);
        let thin = stroke.width.clamp(0.0, 1.0);
        let Some(mut mask) = Coverage::around(pieces.iter().flatten(), half + 1.0, self.clip)
        else {
            return;
        };
        for piece in pieces {
            if piece.len() == 1 {
                mask.add_segment(piece[0], piece[0], half, thin);
            }
            for w in piece.windows(2) {
                mask.add_segment(w[0], w[1], half, thin);
            }
        }
        mask.paint(self, stroke.color, stroke.opacity);
    }

    /// A straight line from `a` to `b`.
    pub fn line(&mut self, a: Point, b: Point, width: f64, color: Rgb) {
        self.stroke(&[a, b], &Stroke::solid(width, color));
    }

    /// Fills the polygon `points` (non-zero winding), anti-aliased.
    pub fn fill_polygon(&mut self, points: &[Point], color: Rgb) {
        const SUB_ROWS: usize = 8;
        if points.len() < 3 {
            return;
        }
        let Some(mut mask) = Coverage::around(points.iter(), 0.0, self.clip) else {
            return;
        };
        let mut crossings: Vec<(f64, i32)> = Vec::new();
        for row in 0..mask.h {
            let y = (mask.y0 + row as i32) as f64;
            for k in 0..SUB_ROWS {
                let ys = y + (k as f64 + 0.5) / SUB_ROWS as f64;
                crossings.clear();
                for (i, a) in points.iter().enumerate() {
                    let b = points[(i + 1) % points.len()];
                    if (a[1] <= ys) != (b[1] <= ys) {
                        let t = (ys - a[1]) / (b[1] - a[1]);
                        crossings
                            .push((a[0] + t * (b[0] - a[0]), if b[1] > a[1] { 1 } else { -1 }));
                    }
                }
                crossings.sort_by(|p, q| p.0.total_cmp(&q.0));
                let mut winding = 0;
                for pair in crossings.windows(2) {
                    winding += pair[0].1;
                    if winding != 0 {
                        mask.add_span(row, pair[0].0, pair[1].0, 1.0 / SUB_ROWS as f32);
                    }
                }
            }
        }
        mask.paint(self, color, 1.0);
    }

    /// A marker of circumradius `radius` centred at `center`: filled with `fill`, with
    /// an outline `(colour, width)` if given. A cross is stroked in `fill`.
    pub fn marker(
        &mut self,
        center: Point,
        shape: MarkerShape,
        radius: f64,
        fill: Rgb,
        outline: Option<(Rgb, f64)>,
    ) {
        let [cx, cy] = center;
        if shape == MarkerShape::Cross {
            let d = radius * std::f64::consts::FRAC_1_SQRT_2;
            let w = (0.35 * radius).max(1.5);
            let paths = vec![
                vec![[cx - d, cy - d], [cx + d, cy + d]],
                vec![[cx - d, cy + d], [cx + d, cy - d]],
            ];
            if let Some((edge, ew)) = outline {
                self.stroke_paths(&paths, &Stroke::solid(w + 2.0 * ew, edge));
            }
            self.stroke_paths(&paths, &Stroke::solid(w, fill));
            return;
        }
        // Corners on the unit circle and the ratio circumradius/inradius, by which an
        // outline of width e shrinks the circumradius of the inner fill.
        let (corners, inset): (Vec<f64>, f64) = match shape {
            MarkerShape::Circle => ((0..40).map(|k| k as f64 / 40.0).collect(), 1.0),
            MarkerShape::Square => (vec![0.125, 0.375, 0.625, 0.875], std::f64::consts::SQRT_2),
            MarkerShape::Diamond => (vec![0.0, 0.25, 0.5, 0.75], std::f64::consts::SQRT_2),
            MarkerShape::Triangle => (vec![0.75, 0.75 + 1.0 / 3.0, 0.75 + 2.0 / 3.0], 2.0),
            MarkerShape::Cross => unreachable!("handled above"),
        };
        let polygon = |r: f64| -> Vec<Point> {
            corners
                .iter()
                .map(|&f| {
                    let a = std::f64::consts::TAU * f;
                    [cx + r * a.cos(), cy + r * a.sin()]
                })
                .collect()
        };
        match outline {
            Some((edge, ew)) => {
                self.fill_polygon(&polygon(radius), edge);
                self.fill_polygon(&polygon((radius - ew * inset).max(0.0)), fill);
            }
            None => self.fill_polygon(&polygon(radius), fill),
        }
    }

    /// Draws `text` anchored at `anchor` (see [`TextStyle`]); pixels are whole font
    /// pixels `scale` wide, placed on the integer grid so glyphs stay crisp.
    pub fn text(&mut self, anchor: Point, text: &str, style: &TextStyle) {
        let layout = font::layout(text, style.scale);
        let s = style.scale.max(1) as i32;
        let dx = match style.halign {
            HAlign::Left => 0,
            HAlign::Center => -layout.width / 2,
            HAlign::Right => -layout.width,
        };
        let cap = CAP_HEIGHT as i32 * s;
        let dy = match style.valign {
            VAlign::Top => cap,
            VAlign::Center => (cap + 1) / 2,
            VAlign::Baseline => 0,
            VAlign::Bottom => -((GLYPH_HEIGHT - CAP_HEIGHT) as i32 * s),
        };
        let (ax, ay) = (anchor[0].round() as i32, anchor[1].round() as i32);
        // The canvas rectangle of a square of side `size` at text-local (u, v).
        let place = |u: i32, v: i32, size: i32| -> PixelRect {
            match style.rotation {
                Rotation::None => PixelRect {
                    x0: ax + u,
                    y0: ay + v,
                    x1: ax + u + size,
                    y1: ay + v + size,
                },
                Rotation::Ccw90 => PixelRect {
                    x0: ax + v,
                    y0: ay - u - size,
                    x1: ax + v + size,
                    y1: ay - u,
                },
            }
        };
        let mut squares = Vec::new();
        for g in &layout.glyphs {
            let gs = g.scale as i32;
            for row in 0..GLYPH_HEIGHT {
                for col in 0..GLYPH_WIDTH {
                    if g.glyph.ink(col, row) {
                        squares.push((dx + g.x + col as i32 * gs, dy + g.y + row as i32 * gs, gs));
                    }
                }
            }
        }
        if let Some(halo) = style.halo {
            let h = (s / 2).max(1);
            for &(u, v, size) in &squares {
                let r = place(u - h, v - h, size + 2 * h);
                self.fill_pixels(r, halo);
            }
        }
        for &(u, v, size) in &squares {
            self.fill_pixels(place(u, v, size), style.color);
        }
    }

    /// A one-pixel frame just outside `r` (crisp: whole pixels).
    pub fn outline(&mut self, r: PixelRect, color: Rgb) {
        let (x0, y0, x1, y1) = (r.x0 - 1, r.y0 - 1, r.x1 + 1, r.y1 + 1);
        for side in [
            PixelRect {
                x0,
                y0,
                x1,
                y1: y0 + 1,
            },
            PixelRect {
                x0,
                y0: y1 - 1,
                x1,
                y1,
            },
            PixelRect {
                x0,
                y0,
                x1: x0 + 1,
                y1,
            },
            PixelRect {
                x0: x1 - 1,
                y0,
                x1,
                y1,
            },
        ] {
            self.fill_pixels(side, color);
        }
    }

    fn fill_pixels(&mut self, r: PixelRect, color: Rgb) {
        let r = r.intersect(self.clip);
        for y in r.y0..r.y1 {
            for x in r.x0..r.x1 {
                self.blend(x, y, color, 1.0);
            }
        }
    }

    /// The image as a PNG file (8-bit RGB).
    pub fn encode_png(&self) -> Result<Vec<u8>, RenderError> {
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let encode = |e: png::EncodingError| RenderError::Encode(e.to_string());
        let mut writer = encoder.write_header().map_err(encode)?;
        writer.write_image_data(&self.data).map_err(encode)?;
        writer.finish().map_err(encode)?;
        Ok(bytes)
    }

    /// Writes the image to `path` as PNG, atomically (a temporary file renamed).
    pub fn save_png(&self, path: &Path) -> Result<(), RenderError> {
        let bytes = self.encode_png()?;
        crate::files::write_atomically(path, &bytes).map_err(|source| RenderError::Write {
            path: path.display().to_string(),
            reason: source.to_string(),
        })
    }
}

/// Splits a polyline into its dashes: `on` pixels drawn, `off` skipped, the phase
/// running on across corners so short segments still show the pattern.
pub fn dash_pieces(path: &[Point], on: f64, off: f64) -> Vec<Vec<Point>> {
    let mut pieces = Vec::new();
    let mut current: Vec<Point> = Vec::new();
    let (mut drawing, mut left) = (true, on);
    if let Some(&first) = path.first() {
        current.push(first);
    }
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let mut at = 0.0;
        while length - at > left {
            at += left;
            let t = at / length;
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            if drawing {
                current.push(p);
                pieces.push(std::mem::take(&mut current));
            } else {
                current = vec![p];
            }
            drawing = !drawing;
            left = if drawing { on } else { off };
        }
        left -= length - at;
        if drawing {
            current.push(b);
        }
    }
    if drawing && current.len() > 1 {
        pieces.push(current);
    }
    pieces
}

/// Per-pixel coverage of one shape over its bounding box, combined by maximum.
struct Coverage {
    x0: i32,
    y0: i32,
    w: usize,
    h: usize,
    values: Vec<f32>,
}

impl Coverage {
    /// A mask over the box of `points` grown by `pad`, cut to `clip` (None if empty).
    fn around<'a>(
        points: impl Iterator<Item = &'a Point>,
        pad: f64,
        clip: PixelRect,
    ) -> Option<Self> {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if !(lo[0].is_finite() && lo[1].is_finite() && hi[0].is_finite() && hi[1].is_finite()) {
            return None;
        }
        let r = PixelRect::covering([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad])
            .intersect(clip);
        if r.is_empty() {
            return None;
        }
        let (w, h) = ((r.x1 - r.x0) as usize, (r.y1 - r.y0) as usize);
        Some(Coverage {
            x0: r.x0,
            y0: r.y0,
            w,
            h,
            values: vec![0.0; w * h],
        })
    }

    /// Pixels within `half` of the segment ab, with the edge pixel by how far inside
    /// its centre is; `weight` < 1 fades lines thinner than a pixel.
    fn add_segment(&mut self, a: Point, b: Point, half: f64, weight: f64) {
        let reach = half + 0.5;
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let row_lo = ((a[1].min(b[1]) - reach).floor() as i32).max(self.y0);
        let row_hi = ((a[1].max(b[1]) + reach).ceil() as i32).min(self.y0 + self.h as i32);
        for y in row_lo..row_hi {
            let yc = y as f64 + 0.5;
            // The x-range of the segment's points within `reach` of this row, grown by `reach`.
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            if dy.abs() > 1e-12 {
                let (ta, tb) = ((yc - reach - a[1]) / dy, (yc + reach - a[1]) / dy);
                t0 = ta.min(tb).max(0.0);
                t1 = ta.max(tb).min(1.0);
                if t0 > t1 {
                    continue;
                }
            }
            let (xa, xb) = (a[0] + t0 * dx, a[0] + t1 * dx);
            let col_lo = ((xa.min(xb) - reach).floor() as i32).max(self.x0);
            let col_hi = ((xa.max(xb) + reach).ceil() as i32).min(self.x0 + self.w as i32);
            for x in col_lo..col_hi {
                let xc = x as f64 + 0.5;
                let t = if len2 > 0.0 {
                    (((xc - a[0]) * dx + (yc - a[1]) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = ((xc - a[0] - t * dx).powi(2) + (yc - a[1] - t * dy).powi(2)).sqrt();
                let c = ((reach - d).clamp(0.0, 1.0) * weight) as f32;
                let v = &mut self.values[(y - self.y0) as usize * self.w + (x - self.x0) as usize];
                *v = v.max(c);
            }
        }
    }

    /// Adds `amount` times the covered length of `[xa, xb]` to each pixel of a row.
    fn add_span(&mut self, row: usize, xa: f64, xb: f64, amount: f32) {
        let lo = ((xa.floor() as i32).max(self.x0) - self.x0) as usize;
        let hi = ((xb.ceil() as i32).min(self.x0 + self.w as i32) - self.x0).max(0) as usize;
        for col in lo..hi {
            let x = (self.x0 + col as i32) as f64;
            let covered = (xb.min(x + 1.0) - xa.max(x)).max(0.0) as f32;
            let v = &mut self.values[row * self.w + col];
            *v = (*v + amount * covered).min(1.0);
        }
    }

    fn paint(&self, canvas: &mut Canvas, color: Rgb, opacity: f64) {
        for row in 0..self.h {
            for col in 0..self.w {
                let c = self.values[row * self.w + col];
                if c > 0.0 {
                    canvas.blend(
                        self.x0 + col as i32,
                        self.y0 + row as i32,
                        color,
                        c as f64 * opacity,
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn canvas() -> Canvas {
        Canvas::new(60, 40, Rgb::WHITE).unwrap()
    }

    #[test]
    fn sizes_outside_the_allowed_range_are_refused() {
        assert!(matches!(
            Canvas::new(0, 10, Rgb::WHITE),
            Err(RenderError::ImageSize { .. })
        ));
        assert!(Canvas::new(MAX_IMAGE_SIDE + 1, 1, Rgb::WHITE).is_err());
    }

    #[test]
    fn a_thick_line_covers_its_width_and_fades_at_the_edge() {
        let mut c = canvas();
        c.line([5.0, 20.0], [55.0, 20.0], 4.0, Rgb::BLACK);
        assert_eq!(c.pixel(30, 19), Rgb::BLACK);
        assert_eq!(c.pixel(30, 18), Rgb::BLACK);
        assert_eq!(c.pixel(30, 21), Rgb::BLACK);
        assert_eq!(c.pixel(30, 23), Rgb::WHITE);
        assert_eq!(c.pixel(30, 16), Rgb::WHITE);
        // Round caps reach half the width past the ends, not more.
        assert!(c.pixel(3, 20).luma() < 0.2);
        assert_eq!(c.pixel(4, 20), Rgb::BLACK);
        assert_eq!(c.pixel(1, 20), Rgb::WHITE);
    }

    #[test]
    fn dashes_alternate_and_carry_their_phase_across_corners() {
        let path = [[0.0, 0.0], [3.0, 0.0], [10.0, 0.0], [10.0, 10.0]];
        let pieces = dash_pieces(&path, 4.0, 2.0);
        let length = |p: &Vec<Point>| -> f64 {
            p.windows(2)
                .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
                .sum()
        };
        // 20 px of path: dashes at 0-4, 6-10, 12-16, 18-20.
        let lengths: Vec<f64> = pieces.iter().map(length).collect();
        assert_eq!(lengths.len(), 4);
        for (l, want) in lengths.iter().zip([4.0, 4.0, 4.0, 2.0]) {
            assert!((l - want).abs() < 1e-12, "{lengths:?}");
        }
        assert_eq!(pieces[1].first(), Some(&[6.0, 0.0]));
        assert_eq!(pieces[1].last(), Some(&[10.0, 0.0]));
    }

    #[test]
    fn polygons_are_filled_with_exact_area_coverage() {
        let mut c = canvas();
        // A triangle of area 200: the darkness summed over pixels is its area.
        c.fill_polygon(&[[10.0, 10.0], [30.0, 10.0], [10.0, 30.0]], Rgb::BLACK);
        let ink: f64 = (0..40)
            .flat_map(|y| (0..60).map(move |x| (x, y)))
            .map(|(x, y)| 1.0 - c.pixel(x, y).luma())
            .sum();
        assert!((ink - 200.0).abs() < 2.0, "ink {ink}");
        let mut r = canvas();
        r.fill_rect([10.5, 10.0], [20.0, 12.0], Rgb::BLACK);
        assert_eq!(r.pixel(12, 11), Rgb::BLACK);
        assert_eq!(r.pixel(10, 11), Rgb::new(128, 128, 128));
    }

    #[test]
    fn clipping_keeps_drawing_inside_the_rectangle() {
        let mut c = canvas();
        c.set_clip(Some(PixelRect {
            x0: 10,
            y0: 0,
            x1: 20,
            y1: 40,
        }));
        c.line([0.0, 5.0], [60.0, 5.0], 3.0, Rgb::BLACK);
        assert_eq!(c.pixel(5, 5), Rgb::WHITE);
        assert_eq!(c.pixel(15, 5), Rgb::BLACK);
        assert_eq!(c.pixel(25, 5), Rgb::WHITE);
    }

    #[test]
    fn text_is_aligned_and_rotated_as_asked() {
        let mut c = Canvas::new(100, 100, Rgb::WHITE).unwrap();
        let style = TextStyle::new(2, Rgb::BLACK).align(HAlign::Center, VAlign::Center);
        c.text([50.0, 50.0], "I", &style);
        // 'I' is three columns wide at the top: x 47..53, caps y 43..57.
        assert_eq!(c.pixel(48, 44), Rgb::BLACK);
        assert_eq!(c.pixel(50, 50), Rgb::BLACK);
        assert_eq!(c.pixel(50, 41), Rgb::WHITE);
        let mut r = Canvas::new(100, 100, Rgb::WHITE).unwrap();
        r.text([50.0, 50.0], "L", &TextStyle::new(1, Rgb::BLACK).rotated());
        // The stem of an L turned counter-clockwise lies along x, above the baseline.
        for x in 43..50 {
            assert_eq!(r.pixel(x, 49), Rgb::BLACK, "x {x}");
        }
        // Its foot runs up the page (the direction of reading).
        for y in 45..50 {
            assert_eq!(r.pixel(49, y), Rgb::BLACK, "y {y}");
        }
        assert_eq!(text_size("L", 1), (5, 9));
    }

    #[test]
    fn downsampling_averages_each_block() {
        let mut c = Canvas::new(5, 4, Rgb::WHITE).unwrap();
        c.blend(0, 0, Rgb::BLACK, 1.0);
        c.blend(3, 2, Rgb::new(0, 0, 255), 1.0);
        let d = c.downsampled(2);
        assert_eq!((d.width(), d.height()), (2, 2));
        assert_eq!(d.pixel(0, 0), Rgb::new(191, 191, 191));
        assert_eq!(d.pixel(1, 1), Rgb::new(191, 191, 255));
        assert_eq!(d.pixel(1, 0), Rgb::WHITE);
    }

    #[test]
    fn png_round_trips_the_pixels() {
        let mut c = canvas();
        c.fill_rect([0.0, 0.0], [30.0, 40.0], Rgb::hex(0x123456));
        let bytes = c.encode_png().unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (60, 40));
        assert_eq!(&buf[..3], &[0x12, 0x34, 0x56]);
        assert_eq!(&buf[3 * 59..3 * 60], &[255, 255, 255]);
    }
}
