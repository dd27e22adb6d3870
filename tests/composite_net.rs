//! Problem-fitted composite nets: the generator's guarantees (a round rim of N evenly
//! spaced vertices, a disc of solid labels, valences and angles, the grading, no
//! symmetry about the axis), the labelled PLY file and its validation on reading, the
//! flat reference built from a net (its limit rim and A_s0), the CLI's refusals, a
//! scene's generated net (the same net as the CLI's, the same refusals), and a run on
//! a generated net refined and traced with its labels.

mod common;

use common::cli::{arg, fails_with, json, number, remove_run, scratch, stderr};
use serde_json::Value;
use std::collections::HashSet;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use vesicle::io::run_file::RunFile;
use vesicle::mesh::composite::{composite_net, CompositeNetSpec};
use vesicle::mesh::io::parse_mesh;
use vesicle::mesh::solid::cap_fraction_of;
use vesicle::mesh::{read_mesh, write_mesh, TriMesh};
use vesicle::model::rim::RimFidelity;
use vesicle::model::{Parameters, Vesicle};

/// Smallest angle every net must keep, and the valence range (Loop elements need ≥ 3).
const MIN_ANGLE_DEG: f64 = 25.0;
const VALENCES: std::ops::RangeInclusive<usize> = 4..=8;
/// Largest size ratio of two faces sharing an edge (the grading G = 1.2 and the ring
/// counts' rounding).
const MAX_SIZE_RATIO: f64 = 1.8;

fn net(phi: f64, n: usize, seed: u64) -> TriMesh {
    let spec = CompositeNetSpec {
        seed,
        ..CompositeNetSpec::new(phi, n)
    };
    composite_net(&spec).unwrap().mesh
}

fn rim_of(mesh: &TriMesh) -> Vec<u32> {
    mesh.solid_rim().expect("a labelled net has a rim")
}

#[test]
fn the_rim_is_n_vertices_evenly_spaced_on_the_cap_circle() {
    for (phi, n) in [(0.03, 24), (0.15, 48), (0.15, 97), (0.3, 64)] {
        let spec = CompositeNetSpec::new(phi, n);
        let built = composite_net(&spec).unwrap();
        let mesh = &built.mesh;
        let rim = rim_of(mesh);
        assert_eq!(rim.len(), n, "Φ = {phi}");
        let height = 1.0 - 2.0 * cap_fraction_of(phi);
        let radius = (1.0 - height * height).sqrt();
        let azimuths: Vec<f64> = rim
            .iter()
            .map(|&v| {
                let p = mesh.vertices[v as usize];
                assert_eq!(p.z, height, "rim vertex {v} off the cap's plane");
                assert!((p.x.hypot(p.y) - radius).abs() < 1e-14);
                p.y.atan2(p.x)
            })
            .collect();
        for k in 0..n {
            // The loop runs counter-clockwise seen from outside, i.e. increasing azimuth.
            let step = (azimuths[(k + 1) % n] - azimuths[k]).rem_euclid(2.0 * PI);
            assert!((step - 2.0 * PI / n as f64).abs() < 1e-12, "step {step}");
        }
        assert_eq!(built.stats.rim_vertices, n);
        assert!((built.stats.rim_spacing_over_w - 2.0 * (PI / n as f64).sin()).abs() < 1e-12);
    }
}

#[test]
fn nets_have_bounded_valences_angles_and_grading() {
    for (phi, n, seed) in [
        (0.03, 12, 1),
        (0.03, 173, 2),
        (0.08, 96, 3),
        (0.15, 48, 4),
        (0.15, 192, 5),
        (0.32, 40, 6),
    ] {
        let built = composite_net(&CompositeNetSpec {
            seed,
            ..CompositeNetSpec::new(phi, n)
        })
        .unwrap();
        let s = &built.stats;
        assert!(
            VALENCES.contains(&s.min_valence) && VALENCES.contains(&s.max_valence),
            "Φ = {phi}, N = {n}: valences {}..{}",
            s.min_valence,
            s.max_valence
        );
        assert!(
            s.min_angle_deg >= MIN_ANGLE_DEG,
            "Φ = {phi}, N = {n}: {}°",
            s.min_angle_deg
        );
        assert!(
            s.max_neighbour_size_ratio <= MAX_SIZE_RATIO,
            "Φ = {phi}, N = {n}: size ratio {}",
            s.max_neighbour_size_ratio
        );
        // The spacing reaches the far fluid's: coarse faces exist far from the solid.
        let mesh = &built.mesh;
        let longest = mesh
            .topology()
            .edges()
            .iter()
            .map(|&(a, b)| (mesh.vertices[a as usize] - mesh.vertices[b as usize]).norm())
            .fold(0.0, f64::max);
        assert!(
            longest > 0.8 * s.fluid_spacing,
            "longest edge {longest}, H = {}",
            s.fluid_spacing
        );
    }
}

#[test]
fn the_solid_is_refined_and_the_far_fluid_coarse() {
    let built = composite_net(&CompositeNetSpec::new(0.15, 96)).unwrap();
    let mesh = &built.mesh;
    let labels = mesh.solid_labels().unwrap();
    let mean_edge = |solid: bool| {
        let (sum, count) = mesh
            .faces
            .iter()
            .zip(labels)
            .filter(|(f, &s)| s == solid && (solid || mesh.vertices[f[0] as usize].z < -0.5))
            .fold((0.0, 0), |(sum, count), (f, _)| {
                let [a, b, c] = f.map(|i| mesh.vertices[i as usize]);
                (
                    sum + ((b - a).norm() + (c - b).norm() + (a - c).norm()) / 3.0,
                    count + 1,
                )
            });
        sum / count as f64
    };
    let h = built.stats.rim_spacing;
    // Measured 2.2e-3 off h; far fluid edges 3.05 h (temporary print,
    // `cargo test --release --test composite_net`). Was 0.15.
    assert!(
        (mean_edge(true) / h - 1.0).abs() < 2e-2,
        "solid edges {} vs h = {h}",
        mean_edge(true)
    );
    assert!(
        mean_edge(false) > 2.5 * h,
        "far fluid edges {} vs h = {h}",
        mean_edge(false)
    );
}

/// The largest fraction of the solid's vertices off the rim strip that a rotation about
/// z by 2πj/N (j = 1..N−1, the only rotations that map the rim onto itself) carries
/// onto a vertex: 1 if the net had that symmetry.
fn best_symmetric_fraction(mesh: &TriMesh, n: usize) -> f64 {
    // The rim strip (the rim and its neighbours) has the N-fold symmetry of the rim itself.
    let rim: std::collections::HashSet<u32> = rim_of(mesh)
        .into_iter()
        .flat_map(|v| std::iter::once(v).chain(mesh.topology().one_ring(v).iter().copied()))
        .collect();
    let solid: Vec<_> = (0..mesh.n_vertices() as u32)
        .filter(|v| !rim.contains(v) && mesh.vertices[*v as usize].z > 0.0)
        .map(|v| mesh.vertices[v as usize])
        .collect();
    (1..n)
        .map(|j| {
            let (s, c) = (2.0 * PI * j as f64 / n as f64).sin_cos();
            let hits = solid
                .iter()
                .filter(|p| {
                    let q = nalgebra::Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z);
                    solid.iter().any(|r| (r - q).norm() < 1e-6)
                })
                .count();
            hits as f64 / solid.len() as f64
        })
        .fold(0.0, f64::max)
}

#[test]
fn no_rotation_about_the_axis_maps_the_net_onto_itself() {
    let mesh = net(0.15, 48, 7);
    // Measured 0: no vertex off the rim strip is carried onto another (was < 0.05).
    assert!(best_symmetric_fraction(&mesh, 48) < 0.01);
    // The centre of the solid is a regular vertex, not a five-fold pole.
    let topology = mesh.topology();
    let centre = (0..mesh.n_vertices() as u32)
        .max_by(|&a, &b| {
            mesh.vertices[a as usize]
                .z
                .total_cmp(&mesh.vertices[b as usize].z)
        })
        .unwrap();
    assert_eq!(topology.valence(centre), 6);
}

#[test]
fn seeds_change_the_net_and_the_same_seed_repeats_it() {
    let (a, b, again) = (net(0.15, 48, 1), net(0.15, 48, 2), net(0.15, 48, 1));
    assert_eq!(a.vertices, again.vertices);
    assert_eq!(a.faces, again.faces);
    assert!(a.vertices != b.vertices);
    // A rotated net is the same net turned: same connectivity, points rotated.
    let turned = composite_net(&CompositeNetSpec {
        rotation: 0.3,
        ..CompositeNetSpec::new(0.15, 48)
    })
    .unwrap()
    .mesh;
    assert_eq!(turned.faces, a.faces);
    let (s, c) = 0.3f64.sin_cos();
    for (p, q) in a.vertices.iter().zip(&turned.vertices) {
        assert!((c * p.x - s * p.y - q.x).abs() < 1e-15 && (p.z - q.z).abs() == 0.0);
    }
}

#[test]
fn the_labelled_ply_reads_back_bit_for_bit() {
    let mesh = net(0.08, 40, 3);
    let path = scratch("net.ply");
    write_mesh(&mesh, &path).unwrap();
    let back = read_mesh(&path).unwrap();
    assert_eq!(back.vertices, mesh.vertices);
    assert_eq!(back.faces, mesh.faces);
    assert_eq!(back.solid_labels(), mesh.solid_labels());
    // OFF cannot carry the labels: refused, nothing written.
    let off = scratch("net.off");
    let err = write_mesh(&mesh, &off).unwrap_err().to_string();
    assert!(err.contains(".ply"), "{err}");
    assert!(!off.exists());
    let _ = std::fs::remove_file(&path);
}

#[test]
fn labels_that_are_not_one_disc_are_refused_on_reading() {
    let mesh = net(0.15, 24, 1);
    let text = vesicle::mesh::io::format_ply(&mesh);
    let path = std::path::Path::new("bad.ply");
    // Relabel the far fluid's faces around the south pole solid: two patches.
    let south = (0..mesh.n_vertices() as u32)
        .min_by(|&a, &b| {
            mesh.vertices[a as usize]
                .z
                .total_cmp(&mesh.vertices[b as usize].z)
        })
        .unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let first_face = lines.iter().position(|l| l == "end_header").unwrap() + 1 + mesh.n_vertices();
    for (f, face) in mesh.faces.iter().enumerate() {
        if face.contains(&south) {
            let line = &mut lines[first_face + f];
            assert!(line.ends_with(" 0"));
            line.replace_range(line.len() - 1.., "1");
        }
    }
    let err = parse_mesh(lines.join("\n").as_bytes(), path)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("solid") && err.contains("2 separate patches"),
        "{err}"
    );
    // A label other than 0 or 1 names the face and the property.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[first_face].push('7');
    let err = parse_mesh(lines.join("\n").as_bytes(), path)
        .unwrap_err()
        .to_string();
    assert!(err.contains("face 0") && err.contains("`solid`"), "{err}");
}

#[test]
fn the_flat_reference_of_a_net_is_the_round_disc_to_fourth_order() {
    // The limit rim's radial deviation and the area error against h = 2πW/N: O(h²)
    // guaranteed (src/mesh/composite.rs), O(h⁴) observed.
    let phi = 0.15;
    let figures: Vec<(f64, RimFidelity)> = [24usize, 48, 96]
        .iter()
        .map(|&n| {
            let mesh = net(phi, n, 1);
            let v = Vesicle::new(
                &mesh,
                Parameters {
                    solid_fraction: Some(phi),
                    ..Parameters::default()
                },
            )
            .unwrap();
            // The labels and the rim survive the flat cap.
            let solid = v.solid.as_ref().unwrap();
            assert_eq!(&solid.is_solid[..], mesh.solid_labels().unwrap());
            (2.0 * PI / n as f64, RimFidelity::of(&v).unwrap().unwrap())
        })
        .collect();
    for w in figures.windows(2) {
        let ((h0, f0), (h1, f1)) = (&w[0], &w[1]);
        let order = (f0.max_radial_deviation / f1.max_radial_deviation).ln() / (h0 / h1).ln();
        // Measured 4.01 and 4.02 (temporary print, `cargo test --release --test
        // composite_net`): the limit rim deviates from the circle at O(h⁴). Was 1.8.
        assert!(order > 3.5, "rim deviation order {order}: {f0:?} → {f1:?}");
        // A_s0 is the quadrature of the limit surface inside that rim: πW² up to the
        // composite rule's relative error on the extraordinary elements, which does not
        // shrink with h (a few 1e-6, validation/COMPOSITE_NETS.md).
        assert!(
            (f1.reference_area / f1.disc_area - 1.0).abs() < 1e-5,
            "{f1:?}"
        );
        // Measured 2.2e-16 (was 1e-12).
        assert!(f1.max_height_deviation < 1e-14);
    }
}

#[test]
fn a_composite_net_needs_its_own_solid_fraction() {
    let mesh = net(0.15, 24, 1);
    let with = |phi: Option<f64>| {
        Vesicle::new(
            &mesh,
            Parameters {
                solid_fraction: phi,
                ..Parameters::default()
            },
        )
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    let err = with(Some(0.1));
    assert!(
        err.contains("solid_fraction = 0.1") && err.contains("0.15"),
        "{err}"
    );
    let err = with(None);
    assert!(err.contains("solid_fraction"), "{err}");
}

// ------------------------------------------------------------------ CLI

#[test]
fn mesh_composite_writes_a_labelled_net_and_reports_it() {
    let path = scratch("composite.ply");
    let summary = json(&[
        "mesh",
        "composite",
        "--solid-fraction",
        "0.15",
        "--rim-vertices",
        "48",
        "--seed",
        "3",
        "-o",
        arg(&path),
        "--json",
    ]);
    for key in [
        "vertices",
        "faces",
        "solid_faces",
        "rim_vertices",
        "irregular_vertices",
        "min_valence",
        "max_valence",
        "min_angle_deg",
        "rim_spacing_over_W",
    ] {
        assert!(summary.get(key).is_some(), "{key} missing: {summary}");
    }
    assert_eq!(summary["rim_vertices"], 48);
    let mesh = read_mesh(&path).unwrap();
    assert_eq!(summary["vertices"], mesh.n_vertices());
    assert_eq!(
        summary["solid_faces"],
        mesh.solid_labels().unwrap().iter().filter(|&&s| s).count()
    );
    // Any command taking --mesh takes it with its solid fraction.
    let energy = json(&[
        "energy",
        "--mesh",
        arg(&path),
        "--solid-fraction",
        "0.15",
        "--json",
    ]);
    assert!(energy.to_string().contains("strain"), "{energy}");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn mesh_composite_refuses_bad_input_naming_the_field_and_writes_nothing() {
    let path = scratch("refused.ply");
    let base = ["mesh", "composite", "-o", arg(&path)];
    let cases: [(&[&str], &[&str]); 8] = [
        (
            &["--solid-fraction", "0.4", "--rim-vertices", "48"],
            &["solid_fraction = 0.4", "(0, 1/3)"],
        ),
        (
            &["--solid-fraction", "0", "--rim-vertices", "48"],
            &["solid_fraction = 0"],
        ),
        (
            &["--solid-fraction", "0.15", "--rim-vertices", "8"],
            &["rim_vertices = 8", "12"],
        ),
        (
            &["--solid-fraction", "0.15", "--rim-vertices", "100000"],
            &["rim_vertices = 100000", "at most"],
        ),
        (
            &[
                "--solid-fraction",
                "0.15",
                "--rim-vertices",
                "48",
                "--fluid-spacing",
                "0.01",
            ],
            &["fluid_spacing = 0.01", "cannot be met"],
        ),
        (
            &[
                "--solid-fraction",
                "0.15",
                "--rim-vertices",
                "48",
                "--fluid-spacing",
                "0.9",
            ],
            &["fluid_spacing = 0.9"],
        ),
        (
            &[
                "--solid-fraction",
                "0.15",
                "--rim-vertices",
                "48",
                "--grading",
                "2",
            ],
            &["grading = 2"],
        ),
        (
            &[
                "--solid-fraction",
                "0.15",
                "--rim-vertices",
                "48",
                "--rotation-deg",
                "nan",
            ],
            &["rotation"],
        ),
    ];
    for (extra, needles) in cases {
        fails_with(&[&base[..], extra].concat(), needles);
        assert!(!path.exists(), "{extra:?} wrote {}", path.display());
    }
    let off = scratch("refused.off");
    fails_with(
        &[
            "mesh",
            "composite",
            "--solid-fraction",
            "0.15",
            "--rim-vertices",
            "48",
            "-o",
            arg(&off),
        ],
        &["output", ".ply"],
    );
    assert!(!off.exists());
}

#[test]
fn solve_refuses_a_net_of_another_solid_fraction_or_without_one() {
    let path = scratch("net-0.15.ply");
    write_mesh(&net(0.15, 24, 1), &path).unwrap();
    let out = scratch("never.h5");
    let base = [
        "solve",
        "--mesh",
        arg(&path),
        "--vbar",
        "0.98",
        "--out",
        arg(&out),
    ];
    fails_with(
        &[&base[..], &["--solid-fraction", "0.2"]].concat(),
        &["solid_fraction = 0.2", "0.15"],
    );
    fails_with(&base, &["solid_fraction"]);
    assert!(!out.exists());
    let _ = std::fs::remove_file(&path);
    let _ = stderr;
}

#[test]
fn a_solve_on_a_net_restarts_from_its_run_file_exactly() {
    let net_path = scratch("restart-net.ply");
    write_mesh(&net(0.15, 24, 1), &net_path).unwrap();
    let run = scratch("restart-net.h5");
    // The first equilibrium from the flat cap (see `scene_run`).
    let first = json(&[
        "solve",
        "--mesh",
        arg(&net_path),
        "--solid-fraction",
        "0.15",
        "--vbar",
        "0.98",
        "--escapes",
        "0",
        "--max-iterations",
        "25",
        "-o",
        arg(&run),
        "--json",
    ]);
    let restarted = json(&["solve", "--init", arg(&run), "--vbar", "0.98", "--json"]);
    assert_eq!(restarted["iterations"], 0, "{restarted}");
    assert_eq!(restarted["energy"], first["energy"]);
    assert_eq!(restarted["tension"], first["tension"]);
    // The stored recipe is the labelled net: the same net is accepted beside the run,
    // a net of another seed is refused.
    let same = json(&[
        "solve",
        "--init",
        arg(&run),
        "--mesh",
        arg(&net_path),
        "--vbar",
        "0.98",
        "--json",
    ]);
    assert_eq!(same["iterations"], 0);
    let other = scratch("restart-other.ply");
    write_mesh(&net(0.15, 24, 2), &other).unwrap();
    fails_with(
        &[
            "solve",
            "--init",
            arg(&run),
            "--mesh",
            arg(&other),
            "--vbar",
            "0.98",
        ],
        &["mesh"],
    );
    remove_run(&run);
    for p in [net_path, other] {
        let _ = std::fs::remove_file(p);
    }
}

// ------------------------------------------------------- generated in a scene

/// A scene with a generated net, every generator parameter away from its default
/// (the same as [`NET_FLAGS`]).
const NET_SCENE: &str = "init = 'flat-cap'\nvbar = 0.98\n\
    [parameters]\nsolid_fraction = 0.15\n\
    [composite_net]\nrim_vertices = 24\nfluid_spacing = 0.3\ngrading = 1.3\nseed = 5\nrotation_deg = 17.5\n";
const NET_FLAGS: [&str; 12] = [
    "--solid-fraction",
    "0.15",
    "--rim-vertices",
    "24",
    "--fluid-spacing",
    "0.3",
    "--grading",
    "1.3",
    "--seed",
    "5",
    "--rotation-deg",
    "17.5",
];
const NET_RIM: usize = 24;

/// The run of [`NET_SCENE`] solved once for the tests below: the first equilibrium
/// from the flat cap (`--escapes 0`: the axisymmetric state, 34 Newton iterations at
/// 301 vertices; the minimizer's escape and its failing smaller-θ level take 10×
/// longer and are not what is tested here). Its path and its `--json` summary.
fn scene_run() -> &'static (PathBuf, Value) {
    static RUN: OnceLock<(PathBuf, Value)> = OnceLock::new();
    RUN.get_or_init(|| {
        let scene = scratch("generated.toml");
        std::fs::write(&scene, NET_SCENE).unwrap();
        let run = scratch("generated.h5");
        let summary = short_run(&["solve", "--scene", arg(&scene), "--escapes", "0"], &run);
        (run, summary)
    })
}

/// The state of [`scene_run`], for `--init` and `--from`.
fn scene_state() -> String {
    format!("{}:0", arg(&scene_run().0))
}

/// `vesicle ARGS` with at most 25 iterations per stabilization level, writing `out`:
/// its `--json` summary.
fn short_run(args: &[&str], out: &Path) -> Value {
    let tail = ["--max-iterations", "25", "--out", arg(out), "--json"];
    json(&[args, &tail].concat())
}

/// Vertices shared by a solid and a fluid face.
fn rim_vertices(faces: &[[u32; 3]], solid: &[bool]) -> usize {
    let of = |want: bool| -> HashSet<u32> {
        faces
            .iter()
            .zip(solid)
            .filter(|(_, &s)| s == want)
            .flat_map(|(f, _)| *f)
            .collect()
    };
    of(true).intersection(&of(false)).count()
}

#[test]
fn a_scene_generates_the_net_of_mesh_composite_bit_for_bit() {
    let (run, summary) = scene_run();
    assert!(
        summary["mesh"]
            .as_str()
            .unwrap()
            .ends_with("[composite_net]"),
        "{summary}"
    );
    let ply = scratch("generated-cli.ply");
    json(
        &[
            &["mesh", "composite"][..],
            &NET_FLAGS,
            &["-o", arg(&ply), "--json"],
        ]
        .concat(),
    );
    let cli = read_mesh(&ply).unwrap();
    let stored = RunFile::open(run).unwrap().mesh().unwrap();
    assert_eq!(stored.input_points, cli.vertices);
    assert_eq!(stored.input_faces, cli.faces);
    assert_eq!(stored.input_solid_labels.as_deref(), cli.solid_labels());
    // The PLY named by a scene is the same recipe: an exact restart accepts it.
    let scene = scratch("generated-ply.toml");
    std::fs::write(&scene, format!("mesh = '{}'\n", arg(&ply))).unwrap();
    let init = scene_state();
    let same = json(&[
        "solve",
        "--scene",
        arg(&scene),
        "--init",
        &init,
        "--vbar",
        "0.98",
        "--json",
    ]);
    assert_eq!(same["iterations"], 0, "{same}");
    for p in [ply, scene] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn a_scene_net_is_refused_as_the_cli_refuses_it_and_nothing_is_written() {
    let out = scratch("generated-refused.h5");
    let scene = scratch("generated-refused.toml");
    let base = "init = 'flat-cap'\nvbar = 0.98\n[parameters]\nsolid_fraction = 0.15\n";
    let cases: [(&str, &[&str]); 8] = [
        ("rim_vertices = 8\n", &["rim_vertices = 8", "12 or more"]),
        (
            "rim_vertices = 100000\n",
            &["rim_vertices = 100000", "at most"],
        ),
        (
            "rim_vertices = 48\nfluid_spacing = 0.01\n",
            &["fluid_spacing = 0.01", "allowed range"],
        ),
        (
            "rim_vertices = 48\ngrading = 2\n",
            &["grading = 2", "[1.05, 1.5]"],
        ),
        (
            "rim_vertices = 48\nsolid_fraction = 0.4\n",
            &["solid_fraction = 0.4", "(0, 1/3)"],
        ),
        ("rim_vertices = 48\nrotation_deg = nan\n", &["rotation"]),
        // Another Φ than the run's: the labelled net's own refusal.
        (
            "rim_vertices = 24\nsolid_fraction = 0.1\n",
            &["solid_fraction = 0.15", "0.1"],
        ),
        ("rim_vertice = 24\n", &["rim_vertice", "line 6"]),
    ];
    for (net, needles) in cases {
        std::fs::write(&scene, format!("{base}[composite_net]\n{net}")).unwrap();
        fails_with(&["solve", "--scene", arg(&scene), "-o", arg(&out)], needles);
        assert!(!out.exists(), "{net} wrote {}", out.display());
    }
    // A net needs a solid fraction; a scene names one mesh.
    std::fs::write(&scene, "vbar = 0.98\n[composite_net]\nrim_vertices = 24\n").unwrap();
    fails_with(
        &["solve", "--scene", arg(&scene), "-o", arg(&out)],
        &["solid_fraction is required", "[composite_net]"],
    );
    std::fs::write(
        &scene,
        format!("mesh = 'x.ply'\n{base}[composite_net]\nrim_vertices = 24\n"),
    )
    .unwrap();
    fails_with(
        &["solve", "--scene", arg(&scene), "-o", arg(&out)],
        &["mesh and [composite_net]"],
    );
    assert!(!out.exists());
    let _ = std::fs::remove_file(scene);
}

#[test]
fn a_refined_run_on_a_generated_net_keeps_its_labels_and_its_solid_area() {
    let (run, coarse) = scene_run();
    let fine = scratch("generated-refined.h5");
    // The nearest equilibrium (the coarse one's, on the finer net): 21 iterations.
    let init = scene_state();
    let refine = ["solve", "--init", &init, "--refine", "1", "--stationary"];
    let summary = short_run(&[&refine[..], &["--vbar", "0.98"]].concat(), &fine);
    let (coarse_run, fine_run) = (RunFile::open(run).unwrap(), RunFile::open(&fine).unwrap());
    let (c, f) = (coarse_run.mesh().unwrap(), fine_run.mesh().unwrap());
    assert_eq!(fine_run.header().refinements, 1);
    // The recipe is the generated net itself, labels included.
    assert_eq!(f.input_points, c.input_points);
    assert_eq!(f.input_solid_labels, c.input_solid_labels);
    let solid_faces = |s: &[bool]| s.iter().filter(|&&b| b).count();
    assert_eq!(
        solid_faces(&f.face_is_solid),
        4 * solid_faces(&c.face_is_solid)
    );
    assert_eq!(rim_vertices(&c.faces, &c.face_is_solid), NET_RIM);
    assert_eq!(rim_vertices(&f.faces, &f.face_is_solid), 2 * NET_RIM);
    // A_s0: the same limit surface, integrated on the finer elements.
    let area0 = |r: &RunFile| r.vesicle().unwrap().solid.as_ref().unwrap().reference_area;
    let (a_coarse, a_fine) = (area0(&coarse_run), area0(&fine_run));
    let moved = (a_fine / a_coarse - 1.0).abs();
    // The equilibria's solid areas: stretched by the tension only, alike on both nets.
    let stretch = |s: &Value, a0: f64| number(s, "solid_area") / a0 - 1.0;
    let (s_coarse, s_fine) = (stretch(coarse, a_coarse), stretch(&summary, a_fine));
    eprintln!(
        "A_s0 moved by {moved:.2e}; A_s/A_s0 - 1 = {s_coarse:.3e} coarse, {s_fine:.3e} refined"
    );
    // Measured (printed above, `cargo test --release --test composite_net a_refined_run
    // -- --nocapture`): 2.84e-6; -4.762e-4 and -4.744e-4 (the solid compressed by the
    // negative tension), 1.8e-6 apart. Bounds 3.5x, 4x and 5.5x over.
    assert!(moved < 1e-5, "A_s0 {a_coarse} → {a_fine}");
    assert!(s_fine.abs() < 2e-3, "A_s/A_s0 - 1 = {s_fine:e}");
    assert!(
        (s_fine - s_coarse).abs() < 1e-5,
        "{s_coarse:e} → {s_fine:e}"
    );
    remove_run(&fine);
}

#[test]
fn a_trace_on_a_generated_net_stores_its_labels_and_restarts_exactly() {
    let traced = scratch("generated-trace.h5");
    let from = scene_state();
    let steps = ["--vbar-end", "0.9", "--steps", "2", "--ds", "0.02"];
    let summary = short_run(&[&["trace", "--from", &from][..], &steps].concat(), &traced);
    assert_eq!(number(&summary, "accepted_steps"), 2.0, "{summary}");
    let file = RunFile::open(&traced).unwrap();
    let net = RunFile::open(&scene_run().0).unwrap().mesh().unwrap();
    let mesh = file.mesh().unwrap();
    assert_eq!(mesh.input_points, net.input_points);
    assert_eq!(mesh.input_solid_labels, net.input_solid_labels);
    assert_eq!(Some(mesh.face_is_solid.clone()), net.input_solid_labels);
    let k = file.n_states() - 1;
    assert_eq!(k, 2);
    let stored = file.state(k).unwrap();
    let init = format!("{}:{k}", arg(&traced));
    let vbar = format!("{}", stored.scalars.vbar_target);
    let restarted = json(&["solve", "--init", &init, "--vbar", &vbar, "--json"]);
    assert_eq!(restarted["iterations"], 0, "{restarted}");
    assert_eq!(number(&restarted, "energy"), stored.scalars.energy);
    remove_run(&traced);
}
