//! Headless pictures: shapes of vesicles coloured by a field, and plots of branches.
//! Everything is drawn by this module on one RGB [`Canvas`] and written as PNG; no
//! plotting library and no system font is used, so a picture is the same on every
//! machine.
//!
//! Decision: the 2-D plots stay on this module rather than the plotters crate, which
//! was measured against it (validation/PLOTS.md): plotters would add 13 crates and an
//! embedded TrueType font to the build, draws aliased lines in its bitmap backend and
//! mis-places the combining macron of v̄, and would still need our own elements for
//! stability-split branches, special points and colour bars. Its one gain, SVG, is
//! smaller to get from this module's own drawing calls.
//!
//! Modules, one job each:
//! - [`font`]: the crate's own 5×9 bitmap font and text layout (with `^{}`/`_{}`);
//! - [`canvas`]: the image, anti-aliased strokes, filled shapes, markers, text, PNG;
//! - [`ticks`]: nice 1-2-5 ticks on linear and log10 axes and their labels;
//! - [`colormap`]: a perceptually uniform sequential map and a blue-white-red
//!   diverging map, both defined in OKLab;
//! - [`colorbar`]: the colour bar with ticks and a label;
//! - [`camera`]: the orthographic views (x, y, z, iso) of a shape;
//! - [`raster`]: the z-buffered triangle rasterizer;
//! - [`shape`]: pictures of a surface from one or several sides;
//! - [`axis`]: one plot axis: scale, range, data → pixel map, ticks;
//! - [`plot`]: x-y figures of branches with stable/unstable segments and special points.
//!
//! # The API the CLI calls
//!
//! ```no_run
//! use vesicle::render::{shape, plot, Coloring, Surface, View};
//! # fn main() -> vesicle::error::Result<()> {
//! # let (positions, triangles, mean_curvature, boundary_edges) = (vec![], vec![], vec![], vec![]);
//! // A shape coloured by H (diverging map, limits symmetric about 0), seen from x and z:
//! let surface = Surface {
//!     positions: &positions,          // &[Vector3<f64>]: limit positions
//!     triangles: &triangles,          // &[[u32; 3]]
//!     coloring: Coloring::diverging(&mean_curvature, "mean curvature H"),
//!     boundary_edges: &boundary_edges, // &[[u32; 2]], e.g. shape::loop_edges(&solid.boundary_vertices)
//! };
//! let options = shape::ShapeOptions::new(&[View::X, View::Z]).title("v = 0.85");
//! shape::render(&surface, &options)?.save_png("shape.png".as_ref())?;
//!
//! // A branch diagram: stable segments solid, unstable dashed, folds marked.
//! use plot::{BranchPoint, Figure, PointKind, Series, SpecialPoint};
//! Figure::new(800, 600)
//!     .title("prolate branch")
//!     .x_label("reduced volume v")
//!     .y_label("E / 8πB")
//!     .series(Series::new("prolate", vec![BranchPoint::new(0.9, 1.2, true)]))
//!     .special(SpecialPoint::new(0.9, 1.2, PointKind::Fold, "F1"))
//!     .save("branch.png".as_ref())?;
//! # Ok(()) }
//! ```
//!
//! `shape::render_picture` and `plot::Figure::render_with_axes` return the same
//! images with their layout (panels and projections; axes and the data → pixel
//! transform), for tests and for callers that annotate. Every error is a
//! [`RenderError`] naming the bad field, index or range, or the file that could not
//! be written.

pub mod axis;
pub mod camera;
pub mod canvas;
pub mod colorbar;
pub mod colormap;
pub mod font;
pub mod plot;
pub mod raster;
pub mod shape;
pub mod ticks;

pub use camera::View;
pub use canvas::{Canvas, HAlign, Rgb, Rotation, Stroke, TextStyle, VAlign};
pub use colormap::ColorMap;
pub use shape::{Coloring, FieldRange, Surface};

/// The largest image side accepted, in pixels (a 16k × 16k RGB image is 768 MiB).
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// Why a picture could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    #[error("image size {width}×{height} is outside the allowed range 1..={MAX_IMAGE_SIDE} pixels per side")]
    ImageSize { width: u64, height: u64 },
    #[error("the surface has no triangles")]
    NoTriangles,
    #[error("{path}: {reason}")]
    Write { path: String, reason: String },
    #[error("a shape picture needs at least one view (x, y, z or iso)")]
    NoViews,
    #[error("vertex {vertex} has a non-finite position")]
    NonFinitePosition { vertex: usize },
    #[error(
        "triangle {triangle} references vertex {vertex}, but the surface has {n_vertices} vertices"
    )]
    TriangleIndex {
        triangle: usize,
        vertex: u32,
        n_vertices: usize,
    },
    #[error("boundary edge {edge} references vertex {vertex}, but the surface has {n_vertices} vertices")]
    BoundaryEdgeIndex {
        edge: usize,
        vertex: u32,
        n_vertices: usize,
    },
    #[error("field {field:?} has {len} values, but the surface has {n_vertices} vertices (one value per vertex)")]
    FieldLength {
        field: String,
        len: usize,
        n_vertices: usize,
    },
    #[error("field {field:?} is not finite at vertex {vertex}")]
    NonFiniteField { field: String, vertex: usize },
    #[error("colour range of {field:?} is [{lo}, {hi}]; it must be finite with lo < hi")]
    FieldRange { field: String, lo: f64, hi: f64 },
    #[error("the figure has no data points")]
    NoData,
    #[error("series {series:?}, point {index}: ({x}, {y}) is not finite")]
    NonFinitePoint {
        series: String,
        index: usize,
        x: f64,
        y: f64,
    },
    #[error("{what} has {axis} = {value}, which a log10 axis cannot show (values must be > 0)")]
    NotPositiveOnLogAxis {
        what: String,
        axis: &'static str,
        value: f64,
    },
    #[error("{axis} range [{lo}, {hi}] is not allowed: it must be finite with lo < hi (and lo > 0 on a log10 axis)")]
    AxisRange {
        axis: &'static str,
        lo: f64,
        hi: f64,
    },
    #[error("cannot encode the PNG: {0}")]
    Encode(String),
}
