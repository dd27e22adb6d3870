//! Problem-fitted composite nets: the generator's guarantees (a round rim of N evenly
//! spaced vertices, a disc of solid labels, valences and angles, the grading, no
//! symmetry about the axis), the labelled PLY file and its validation on reading, the
//! flat reference built from a net (its limit rim and A_s0), and the CLI's refusals.

mod common;

use common::cli::{arg, fails_with, json, remove_run, scratch, stderr};
use std::f64::consts::PI;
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
    assert!(
        (mean_edge(true) / h - 1.0).abs() < 0.15,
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
    assert!(best_symmetric_fraction(&mesh, 48) < 0.05);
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
fn the_flat_reference_of_a_net_is_the_round_disc_to_second_order() {
    // The limit rim's radial deviation and the area error against h = 2πW/N.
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
        assert!(order > 1.8, "rim deviation order {order}: {f0:?} → {f1:?}");
        // A_s0 is the quadrature of the limit surface inside that rim: πW² up to the
        // composite rule's relative error on the extraordinary elements, which does not
        // shrink with h (a few 1e-6, validation/COMPOSITE_NETS.md).
        assert!(
            (f1.reference_area / f1.disc_area - 1.0).abs() < 1e-5,
            "{f1:?}"
        );
        assert!(f1.max_height_deviation < 1e-12);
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
    let first = json(&[
        "solve",
        "--mesh",
        arg(&net_path),
        "--solid-fraction",
        "0.15",
        "--vbar",
        "0.98",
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
