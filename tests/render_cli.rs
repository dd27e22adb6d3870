//! Tests of `vesicle render`, `vesicle plot` and `vesicle stability` on small run
//! files made by `vesicle solve`: the pictures they write (size, how much of the image
//! the drawing covers, the solid's colour), the numbers `stability --json` reports
//! against those the run stored, and the errors of bad input (exit code 2, no panic).

mod common;

use common::cli::{arg, fails_with, json, number, scratch, solved, write_icosphere};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A fluid prolate on the level-2 icosphere at v̄ = 0.95 and 0.9 (two states).
fn fluid_run() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let mesh = scratch("level-2.off");
        write_icosphere(2, &mesh);
        solved("fluid.h5", &["--mesh", arg(&mesh), "--vbar", "0.95,0.9"])
    })
}

/// A composite (Φ = 0.15, t̄ = 0.01) on the level-3 icosphere at v̄ = 0.95.
fn composite_run() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        solved(
            "composite.h5",
            &[
                "--mesh",
                "meshes/icosphere-3.off",
                "--solid-fraction",
                "0.15",
                "--tbar",
                "1e-2",
                "--vbar",
                "0.95",
                // The first equilibrium from the flat cap, the axisymmetric saddle
                // (n_neg = 2): an unstable state for the plots and the stability count.
                "--escapes",
                "0",
            ],
        )
    })
}

/// The pixels of an 8-bit RGB PNG, with its size.
fn read_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let file = std::fs::File::open(path).expect("the PNG exists");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("a PNG");
    let mut buffer = vec![0; reader.output_buffer_size().expect("a size")];
    let info = reader.next_frame(&mut buffer).expect("one frame");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let pixels = buffer[..info.buffer_size()]
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, pixels)
}

/// Fraction of the pixels that satisfy `test`.
fn fraction(pixels: &[[u8; 3]], test: impl Fn(&[u8; 3]) -> bool) -> f64 {
    pixels.iter().filter(|p| test(p)).count() as f64 / pixels.len() as f64
}

fn not_white(p: &[u8; 3]) -> bool {
    p.iter().any(|&c| c < 245)
}

#[test]
fn render_draws_the_stored_shape_in_the_reported_size() {
    let png = scratch("fluid.png");
    let run = fluid_run();
    let report = json(&[
        "render",
        arg(run),
        "--state",
        "1",
        "--views",
        "x,z",
        "--width",
        "240",
        "-o",
        arg(&png),
        "--json",
    ]);
    assert_eq!(report["state"], 1);
    assert_eq!(report["views"], "x,z");
    assert!((number(&report, "vbar") - 0.9).abs() < 1e-9, "{report}");
    let (w, h, pixels) = read_png(&png);
    assert_eq!(w as f64, number(&report, "width_px"));
    assert_eq!(h as f64, number(&report, "height_px"));
    // Two views of a 240-px panel side by side, plus the title and the colour bar.
    assert!(h > 240 && h < 320, "height {h}");
    assert!(w > 2 * 100 && w < 2 * 240 + 200, "width {w}");
    let covered = fraction(&pixels, not_white);
    assert!(
        covered > 0.15 && covered < 0.9,
        "{covered} of the image drawn"
    );

    // The output is not replaced without --force, and is with it.
    let before = std::fs::read(&png).unwrap();
    fails_with(
        &["render", arg(run), "-o", arg(&png)],
        &[arg(&png), "--force"],
    );
    assert_eq!(std::fs::read(&png).unwrap(), before);
    json(&[
        "render",
        arg(run),
        "--view",
        "iso",
        "--width",
        "200",
        "-o",
        arg(&png),
        "--force",
        "--json",
    ]);
    assert_ne!(std::fs::read(&png).unwrap(), before);
}

#[test]
fn render_paints_the_solid_and_its_boundary() {
    let run = composite_run();
    let solid = scratch("solid.png");
    json(&[
        "render",
        arg(run),
        "--color",
        "solid",
        "--view",
        "z",
        "--width",
        "300",
        "-o",
        arg(&solid),
        "--json",
    ]);
    let (_, _, pixels) = read_png(&solid);
    let red = |p: &[u8; 3]| p[0] as i32 > p[2] as i32 + 50;
    let blue = |p: &[u8; 3]| p[2] as i32 > p[0] as i32 + 30;
    let dark = |p: &[u8; 3]| p.iter().all(|&c| c < 50);
    // Seen from +z the solid cap (15 % of the area) is a disc inside the fluid.
    let (r, b, d) = (
        fraction(&pixels, red),
        fraction(&pixels, blue),
        fraction(&pixels, dark),
    );
    assert!(r > 0.05 && b > 0.05, "red {r}, blue {b}");
    assert!(d > 0.002, "boundary line: {d}");

    // Coloured by the strain, the fluid (strain 0) is the dark end of the map and
    // the solid's rim the bright end.
    let strain = scratch("strain.png");
    json(&[
        "render",
        arg(run),
        "--color",
        "strain",
        "--width",
        "200",
        "-o",
        arg(&strain),
        "--json",
    ]);
    let (_, _, pixels) = read_png(&strain);
    assert!(fraction(&pixels, not_white) > 0.25);
}

#[test]
fn plot_draws_one_series_per_file() {
    let png = scratch("branch.png");
    let report = json(&[
        "plot",
        arg(fluid_run()),
        arg(composite_run()),
        "--y",
        "energy",
        "--x",
        "vbar",
        "-o",
        arg(&png),
        "--json",
    ]);
    let series = report["series"].as_array().expect("series");
    assert_eq!(series.len(), 2);
    assert_eq!(series[0]["points"], 2);
    assert_eq!(series[1]["points"], 1);
    // The composite at v̄ = 0.95, t̄ = 0.01 is unstable (n_neg = 2, the stored column).
    assert_eq!(series[1]["unstable"], 1);
    assert_eq!(series[0]["special_points"], 0);
    let (w, h, pixels) = read_png(&png);
    assert_eq!((w, h), (800, 600));
    let drawn = fraction(&pixels, not_white);
    assert!(drawn > 0.02 && drawn < 0.5, "{drawn}");

    // n_neg on a log x axis of the tension magnitude is refused: γ̄ < 0 here.
    fails_with(
        &[
            "plot",
            arg(fluid_run()),
            "--x",
            "tension",
            "--log-x",
            "-o",
            arg(&png),
            "--force",
        ],
        &["log10"],
    );
    // A pure fluid has no γ̃ column.
    fails_with(
        &[
            "plot",
            arg(fluid_run()),
            "--x",
            "strain_tension",
            "-o",
            arg(&png),
            "--force",
        ],
        &["no column `strain_tension`", "energy"],
    );
}

#[test]
fn plot_relative_to_a_branch_subtracts_its_interpolated_energy() {
    let png = scratch("relative.png");
    let absolute = json(&["plot", arg(fluid_run()), "-o", arg(&png), "--json"]);
    let relative = json(&[
        "plot",
        arg(fluid_run()),
        "--relative-to",
        arg(fluid_run()),
        "-o",
        arg(&png),
        "--force",
        "--json",
    ]);
    let range = |r: &serde_json::Value| -> [f64; 2] {
        let y = &r["series"][0]["y_range"];
        [y[0].as_f64().unwrap(), y[1].as_f64().unwrap()]
    };
    // At its own states the interpolant is the branch itself.
    let [lo, hi] = range(&relative);
    assert!(lo.abs() < 1e-12 && hi.abs() < 1e-12, "{relative}");
    assert!(range(&absolute)[0] > 1.0, "{absolute}");
    fails_with(
        &[
            "plot",
            arg(fluid_run()),
            "--relative-to",
            arg(fluid_run()),
            "--y",
            "tension",
            "-o",
            arg(&png),
            "--force",
        ],
        &["relative_to", "--y energy"],
    );
}

#[test]
fn plot_marks_the_special_points_of_a_file_that_has_them() {
    // A copy of the fluid run with a `/special_points` table (docs/hdf5-layout.md):
    // a fold and a branch point, and a row of an unknown kind that is skipped.
    let run = scratch("special.h5");
    std::fs::copy(fluid_run(), &run).unwrap();
    {
        let file = hdf5_metno::File::open_rw(&run).unwrap();
        let g = file.create_group("special_points").unwrap();
        let column = |name: &str, values: &[f64]| {
            g.new_dataset_builder()
                .with_data(values)
                .create(name)
                .unwrap();
        };
        column("vbar", &[0.93, 0.91, 0.92]);
        column("energy", &[1.15, 1.17, 1.16]);
        g.new_dataset_builder()
            .with_data(&[0i64, 1, 7])
            .create("kind")
            .unwrap();
    }
    let png = scratch("special.png");
    let report = json(&["plot", arg(&run), "-o", arg(&png), "--json"]);
    assert_eq!(report["series"][0]["special_points"], 2, "{report}");
    // Without the plotted columns there is nothing to place them by.
    let report = json(&[
        "plot",
        arg(&run),
        "--y",
        "pressure",
        "-o",
        arg(&png),
        "--force",
        "--json",
    ]);
    assert_eq!(report["series"][0]["special_points"], 0, "{report}");
}

fn eigenvalues(report: &Value) -> Vec<f64> {
    report["eigenpairs"]
        .as_array()
        .expect("eigenpairs")
        .iter()
        .map(|p| number(p, "eigenvalue"))
        .collect()
}

#[test]
fn stability_agrees_with_the_stored_n_neg() {
    for (run, state, k) in [(fluid_run(), "1", "4"), (composite_run(), "0", "5")] {
        let report = json(&["stability", arg(run), "--state", state, "--k", k, "--json"]);
        let lambda = eigenvalues(&report);
        assert_eq!(lambda.len().to_string(), k);
        assert!(lambda.windows(2).all(|w| w[0] <= w[1]), "{lambda:?}");
        let n_neg = number(&report, "n_neg") as usize;
        assert_eq!(n_neg, number(&report, "stored_n_neg") as usize);
        // k exceeds n_neg in both runs: the negative ones are all among those found.
        assert_eq!(lambda.iter().filter(|&&l| l < -1e-6).count(), n_neg);
        for pair in report["eigenpairs"].as_array().unwrap() {
            assert!(number(pair, "residual") < 1e-6, "{pair}");
        }
        assert!(number(&report["certificate"], "below_upper") as usize >= lambda.len());
    }
    // The fluid prolate is stable, the stiff composite at v̄ = 0.95 is not.
    let fluid = json(&["stability", arg(fluid_run()), "--json"]);
    assert_eq!(fluid["n_neg"], 0);
    let composite = json(&["stability", arg(composite_run()), "--json"]);
    assert!(number(&composite, "n_neg") > 0.0, "{composite}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let png = scratch("bad.png");
    let out = arg(&png);
    let text = scratch("not-hdf5.h5");
    std::fs::write(&text, "not a run file\n").unwrap();
    let run = arg(fluid_run());
    for command in [&["render"][..], &["plot"], &["stability"]] {
        let with = |extra: &[&str]| {
            let mut args = command.to_vec();
            args.extend_from_slice(extra);
            if command[0] != "stability" {
                args.extend(["-o", out]);
            }
            args.into_iter().map(String::from).collect::<Vec<_>>()
        };
        let check = |extra: &[&str], needles: &[&str]| {
            let args = with(extra);
            let refs: Vec<&str> = args.iter().map(String::as_str).collect();
            fails_with(&refs, needles);
        };
        check(&["no-such-run.h5"], &["no-such-run.h5", "no such run file"]);
        check(&[arg(&text)], &["not an HDF5 file"]);
        if command[0] != "plot" {
            check(&[run, "--state", "9"], &["no state 9", "0..=1"]);
        }
    }
    fails_with(
        &["render", run, "--color", "curl", "-o", out],
        &["curl", "H, K, solid, strain"],
    );
    fails_with(&["render", run, "--views", "x,w", "-o", out], &["'w'"]);
    fails_with(
        &["plot", run, "--y", "colour", "-o", out],
        &["colour", "energy", "strain_tension", "n_neg"],
    );
    fails_with(&["stability", run, "--k", "0"], &["k = 0"]);
    // --force never turns the run file itself into a picture.
    for command in ["render", "plot"] {
        fails_with(
            &[command, run, "-o", run, "--force"],
            &["out", "other than the run files"],
        );
    }
    assert!(vesicle::io::run_file::RunFile::open(fluid_run()).is_ok());
    assert!(!png.exists(), "no picture from bad input");
}
