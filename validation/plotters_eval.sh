#!/usr/bin/env bash
# Builds the plotters evaluation of validation/PLOTS.md in a scratch crate outside
# the repository and draws its figure (PNG and SVG): the branch figure of
# `vesicle plot` with plotters' bitmap and SVG backends and an embedded TrueType font
# (Debian's DejaVu Sans). Prints the build's CPU time, the crates it adds and the
# figure files. Usage: bash validation/plotters_eval.sh [DIR]  (default /tmp/plotters-eval)
set -euo pipefail
dir=${1:-/tmp/plotters-eval}
font=/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
[ -f "$font" ] || { echo "needs $font (Debian: fonts-dejavu-core)" >&2; exit 2; }
mkdir -p "$dir/src"
cat > "$dir/Cargo.toml" <<'TOML'
[package]
name = "plotters-eval"
version = "0.1.0"
edition = "2021"

[dependencies]
plotters = { version = "0.3.7", default-features = false, features = ["bitmap_backend", "bitmap_encoder", "line_series", "point_series", "ab_glyph", "svg_backend"] }
TOML
cat > "$dir/src/main.rs" <<'RS'
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let curve = |a: f64, p: f64| -> Vec<(f64, f64)> {
        (0..60)
            .map(|i| {
                let v = 0.6 + 0.4 * i as f64 / 59.0;
                (v, a + 2.0 * (1.0 - v).powf(p))
            })
            .collect()
    };
    let mut chart = ChartBuilder::on(&root)
        .caption("Energy along the branches", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(0.6f64..1.0, 0.9f64..2.2)?;
    chart
        .configure_mesh()
        .x_desc("reduced volume v̄")
        .y_desc("Ē = E/8πB")
        .draw()?;
    for (name, colour, a, p) in [("prolate", BLUE, 1.0, 1.5), ("oblate", RED, 1.05, 1.3)] {
        chart
            .draw_series(LineSeries::new(curve(a, p), &colour))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let font = std::fs::read("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")?;
    let font: &'static [u8] = Box::leak(font.into_boxed_slice());
    register_font("sans-serif", FontStyle::Normal, font).map_err(|_| "font")?;
    let out = std::env::args().nth(1).unwrap_or_else(|| ".".into());
    draw(BitMapBackend::new(&format!("{out}/branches.png"), (800, 560)).into_drawing_area())?;
    draw(SVGBackend::new(&format!("{out}/branches.svg"), (800, 560)).into_drawing_area())?;
    Ok(())
}
RS
cd "$dir"
rm -rf target
/usr/bin/time -f "build: %e s wall, %U s user CPU" cargo build --release -j 1 2>&1 | tail -2
echo "crates (normal dependencies, the evaluation crate included): $(cargo tree -e normal --prefix none | sort -u | wc -l)"
./target/release/plotters-eval "$dir"
ls -l "$dir/branches.png" "$dir/branches.svg" "$dir/target/release/plotters-eval"
