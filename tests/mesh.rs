//! Integration tests of the mesh layer: icospheres, mesh validation, OFF/PLY files,
//! quality figures and the solid cap with its flat reference.

use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use vesicle::mesh::io::{format_off, format_ply, parse_mesh};
use vesicle::mesh::{
    align_cap, flat_cap, flat_cap_with, icosphere, read_mesh, write_mesh, write_off, write_ply,
    IcosphereError, MeshError, MeshIoError, MeshQuality, ReferenceProjection, SolidError, TriMesh,
};

// ---------------------------------------------------------------- helpers

/// A fresh empty directory for one test's files.
fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vesicle-mesh-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn face_normal(mesh: &TriMesh, f: usize) -> Vector3<f64> {
    let [a, b, c] = mesh.faces[f].map(|i| mesh.vertices[i as usize]);
    (b - a).cross(&(c - a))
}

fn face_centroid(mesh: &TriMesh, f: usize) -> Vector3<f64> {
    mesh.faces[f]
        .iter()
        .map(|&i| mesh.vertices[i as usize])
        .sum::<Vector3<f64>>()
        / 3.0
}

fn face_area(mesh: &TriMesh, f: usize) -> f64 {
    face_normal(mesh, f).norm() / 2.0
}

/// The same mesh with every coordinate's bits, for exact comparison.
fn bits(mesh: &TriMesh) -> (Vec<[u64; 3]>, Vec<[u32; 3]>) {
    let v = mesh
        .vertices
        .iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect();
    (v, mesh.faces.clone())
}

fn tetrahedron_faces(o: u32) -> Vec<[u32; 3]> {
    vec![
        [o, o + 2, o + 1],
        [o, o + 1, o + 3],
        [o + 1, o + 2, o + 3],
        [o + 2, o, o + 3],
    ]
}

fn tetrahedron_vertices(shift: Vector3<f64>) -> Vec<Vector3<f64>> {
    [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ]
    .iter()
    .map(|&[x, y, z]| Vector3::new(x, y, z) + shift)
    .collect()
}

/// An `n × n` grid on a torus (major radius 2, minor 1), each square split in two.
fn torus(n: u32) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let id = |i: u32, j: u32| (i % n) * n + (j % n);
    let mut vertices = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (u, w) = (
                2.0 * PI * i as f64 / n as f64,
                2.0 * PI * j as f64 / n as f64,
            );
            let r = 2.0 + w.cos();
            vertices.push(Vector3::new(r * u.cos(), r * u.sin(), w.sin()));
        }
    }
    let mut faces = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    (vertices, faces)
}

/// Directed edge -> face index.
fn face_of_directed_edge(mesh: &TriMesh) -> HashMap<(u32, u32), usize> {
    let mut map = HashMap::new();
    for (f, &[a, b, c]) in mesh.faces.iter().enumerate() {
        for e in [(a, b), (b, c), (c, a)] {
            map.insert(e, f);
        }
    }
    map
}

// ---------------------------------------------------------------- icospheres

#[test]
fn icosphere_counts_valences_and_euler_characteristic() {
    for level in 0..=6u32 {
        let mesh = icosphere(level).unwrap();
        let p = 4usize.pow(level);
        let (v, f, e) = (mesh.n_vertices(), mesh.n_faces(), mesh.topology().n_edges());
        assert_eq!((v, f, e), (10 * p + 2, 20 * p, 30 * p), "level {level}");
        assert_eq!(v as i64 - e as i64 + f as i64, 2);

        let q = MeshQuality::of(&mesh);
        let mut expected = BTreeMap::from([(5, 12)]);
        if level > 0 {
            expected.insert(6, v - 12);
        }
        assert_eq!(q.valence_histogram, expected, "level {level}");

        // Loop elements need at most one extraordinary corner each.
        if level > 0 {
            let topo = mesh.topology();
            for face in &mesh.faces {
                let n5 = face.iter().filter(|&&i| topo.valence(i) == 5).count();
                assert!(
                    n5 <= 1,
                    "level {level}: face {face:?} has {n5} valence-5 corners"
                );
            }
        }
    }
}

#[test]
fn icosphere_vertices_on_unit_sphere_and_faces_outward() {
    for level in 0..=6u32 {
        let mesh = icosphere(level).unwrap();
        for (i, p) in mesh.vertices.iter().enumerate() {
            assert!(
                (p.norm() - 1.0).abs() < 1e-15,
                "level {level} vertex {i}: |p| = {}",
                p.norm()
            );
        }
        for f in 0..mesh.n_faces() {
            let n = face_normal(&mesh, f);
            let c = face_centroid(&mesh, f);
            // Outward and nearly radial: the angle to the radius stays small.
            assert!(
                n.normalize().dot(&c.normalize()) > 0.95,
                "level {level} face {f}"
            );
        }
        let volume = mesh.polyhedral_volume();
        assert!(volume > 0.0 && volume < 4.0 * PI / 3.0);
    }
}

#[test]
fn icosphere_has_a_corner_on_each_pole() {
    let mesh = icosphere(3).unwrap();
    assert_eq!(mesh.vertices[0], Vector3::new(0.0, 0.0, 1.0));
    assert_eq!(mesh.vertices[11], Vector3::new(0.0, 0.0, -1.0));
    assert_eq!(mesh.topology().valence(0), 5);
}

#[test]
fn icosphere_level_out_of_range_names_the_field() {
    let err = icosphere(8).unwrap_err();
    assert_eq!(err, IcosphereError::LevelOutOfRange { level: 8 });
    assert!(err.to_string().contains("level") && err.to_string().contains("0..=7"));
}

#[test]
fn icosphere_quality_is_good() {
    for level in 1..=5u32 {
        let q = MeshQuality::of(&icosphere(level).unwrap());
        // Measured on levels 1–5 (temporary print of q, `cargo test --release --test
        // mesh icosphere_quality`): angles 54.006°–71.988°, edge ratio 1.131–1.195,
        // approaching the limits of the icosahedron's subdivided faces. Were 50°, 75°
        // and 1.25.
        assert!(
            q.min_angle_deg > 53.5 && q.max_angle_deg < 72.5,
            "level {level}: {q:?}"
        );
        assert!(q.edge_length_ratio < 1.2, "level {level}: {q:?}");
    }
}

// ---------------------------------------------------------------- shipped files

#[test]
fn shipped_meshes_equal_the_generated_ones() {
    for level in [3u32, 4, 5] {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("meshes/icosphere-{level}.off"));
        let shipped = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let generated = format_off(&icosphere(level).unwrap());
        assert!(
            shipped == generated.as_bytes(),
            "{} differs from icosphere({level})",
            path.display()
        );
        // And it reads back to exactly the generated mesh.
        assert_eq!(
            bits(&read_mesh(&path).unwrap()),
            bits(&icosphere(level).unwrap())
        );
    }
}

/// Rewrites the shipped meshes: `cargo test --release --test mesh -- --ignored regenerate`
/// (the same files as `vesicle mesh icosphere --level L -o meshes/icosphere-L.off`).
#[test]
#[ignore]
fn regenerate_shipped_meshes() {
    for level in [3u32, 4, 5] {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("meshes/icosphere-{level}.off"));
        write_off(&icosphere(level).unwrap(), &path).unwrap();
    }
}

// ---------------------------------------------------------------- round trips

/// A valid mesh with coordinates of every kind of magnitude and awkward digits.
fn awkward_mesh(scale: f64, seed: u64) -> TriMesh {
    let sphere = icosphere(2).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let vertices = sphere
        .vertices
        .iter()
        .map(|p| p * (scale * rng.random_range(0.8..1.2)))
        .collect();
    TriMesh::new(vertices, sphere.faces.clone()).unwrap()
}

#[test]
fn off_and_ply_round_trips_are_bit_identical() {
    let dir = scratch_dir("roundtrip");
    for (k, scale) in [1.0, 1.0 / 3.0, 1e-9, 1e-300, 7e12, 1e200]
        .into_iter()
        .enumerate()
    {
        let mesh = awkward_mesh(scale, k as u64);
        for ext in ["off", "ply"] {
            let path = dir.join(format!("m{k}.{ext}"));
            write_mesh(&mesh, &path).unwrap();
            let back = read_mesh(&path).unwrap();
            assert_eq!(bits(&back), bits(&mesh), "scale {scale} via {ext}");
        }
    }
    // Format by header when the extension says nothing.
    let mesh = awkward_mesh(1.0, 9);
    std::fs::write(dir.join("a.mesh"), format_ply(&mesh)).unwrap();
    std::fs::write(dir.join("b.mesh"), format_off(&mesh)).unwrap();
    assert_eq!(bits(&read_mesh(dir.join("a.mesh")).unwrap()), bits(&mesh));
    assert_eq!(bits(&read_mesh(dir.join("b.mesh")).unwrap()), bits(&mesh));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn writes_are_atomic_and_leave_no_temporary_file() {
    let dir = scratch_dir("atomic");
    let path = dir.join("m.off");
    std::fs::write(&path, "old contents").unwrap();
    let mesh = icosphere(1).unwrap();
    write_off(&mesh, &path).unwrap();
    write_ply(&mesh, dir.join("m.ply")).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["m.off", "m.ply"]);
    assert_eq!(std::fs::read_to_string(&path).unwrap(), format_off(&mesh));

    let missing_dir = dir.join("no/such/dir/m.off");
    assert!(matches!(
        write_off(&mesh, &missing_dir),
        Err(MeshIoError::Write { .. })
    ));
    assert!(matches!(
        write_mesh(&mesh, dir.join("m.stl")),
        Err(MeshIoError::UnknownFormat { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn off_text_is_the_documented_format() {
    let text = format_off(&icosphere(0).unwrap());
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "OFF");
    assert_eq!(lines[1], "12 20 30");
    assert_eq!(lines[2], "0 0 1");
    assert_eq!(lines[14], "3 0 1 2");
    assert_eq!(lines.len(), 2 + 12 + 20);
}

// ---------------------------------------------------------------- invalid meshes

#[test]
fn open_mesh_is_rejected() {
    let sphere = icosphere(1).unwrap();
    let faces = sphere.faces[1..].to_vec();
    let err = TriMesh::new(sphere.vertices.clone(), faces).unwrap_err();
    assert!(matches!(err, MeshError::OpenEdge { .. }), "{err:?}");
    // The open edge is one of the removed face's.
    let [a, b, c] = sphere.faces[0];
    let MeshError::OpenEdge { a: p, b: q } = err else {
        unreachable!()
    };
    let removed = [(a, b), (b, c), (c, a)];
    assert!(removed.contains(&(p, q)) || removed.contains(&(q, p)));
}

#[test]
fn flipped_face_is_rejected() {
    let sphere = icosphere(1).unwrap();
    let mut faces = sphere.faces.clone();
    faces[7].swap(1, 2);
    let err = TriMesh::new(sphere.vertices.clone(), faces).unwrap_err();
    assert!(
        matches!(err, MeshError::NonManifoldEdge { count: 2, .. }),
        "{err:?}"
    );
}

#[test]
fn edge_with_three_faces_is_rejected() {
    let mut vertices = tetrahedron_vertices(Vector3::zeros());
    vertices.push(Vector3::new(0.5, -1.0, -1.0));
    let mut faces = tetrahedron_faces(0);
    faces.push([0, 1, 4]); // a fin on edge (0, 1)
    let err = TriMesh::new(vertices, faces).unwrap_err();
    assert_eq!(
        err,
        MeshError::NonManifoldEdge {
            a: 0,
            b: 1,
            count: 2
        }
    );
}

#[test]
fn torus_has_the_wrong_genus() {
    let (vertices, faces) = torus(4);
    let err = TriMesh::new(vertices, faces).unwrap_err();
    assert_eq!(
        err,
        MeshError::WrongGenus {
            chi: 0,
            v: 16,
            e: 48,
            f: 32
        }
    );
}

#[test]
fn two_tetrahedra_sharing_a_vertex_are_pinched() {
    let mut vertices = tetrahedron_vertices(Vector3::zeros());
    // The second tetrahedron's vertex 0 is the first one's vertex 3.
    vertices.extend(
        tetrahedron_vertices(Vector3::new(0.0, 0.0, 1.0))
            .into_iter()
            .skip(1),
    );
    let mut faces = tetrahedron_faces(0);
    faces.extend(tetrahedron_faces(3));
    let err = TriMesh::new(vertices, faces).unwrap_err();
    assert!(
        matches!(
            err,
            MeshError::NonManifoldVertex {
                vertex: 3,
                walked: 3,
                total: 6
            }
        ),
        "{err:?}"
    );
}

#[test]
fn invalid_mesh_in_a_file_reports_the_mesh_error() {
    let (vertices, faces) = torus(4);
    let mut text = format!("OFF\n{} {} 0\n", vertices.len(), faces.len());
    for v in &vertices {
        text += &format!("{} {} {}\n", v.x, v.y, v.z);
    }
    for [a, b, c] in &faces {
        text += &format!("3 {a} {b} {c}\n");
    }
    let err = parse_mesh(text.as_bytes(), Path::new("torus.off")).unwrap_err();
    assert!(
        matches!(
            &err,
            MeshIoError::InvalidMesh {
                source: MeshError::WrongGenus { chi: 0, .. },
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().starts_with("torus.off: "), "{err}");
}

// ---------------------------------------------------------------- bad files

/// The icosahedron as OFF text with line `line` (1-based) replaced.
fn off_with_line(line: usize, replacement: &str) -> String {
    let text = format_off(&icosphere(0).unwrap());
    let mut lines: Vec<&str> = text.lines().collect();
    lines[line - 1] = replacement;
    lines.join("\n") + "\n"
}

fn parse_off_text(text: &str) -> MeshIoError {
    parse_mesh(text.as_bytes(), Path::new("bad.off")).unwrap_err()
}

/// The error's message, checked to name the file and the line.
fn message_at(err: &MeshIoError, line: usize) -> String {
    let msg = err.to_string();
    assert!(msg.starts_with(&format!("bad.off:{line}: ")), "{msg}");
    msg
}

#[test]
fn missing_file_is_a_read_error_naming_it() {
    let err = read_mesh("/nonexistent/dir/sphere.off").unwrap_err();
    assert!(matches!(err, MeshIoError::Read { .. }));
    assert!(err.to_string().contains("/nonexistent/dir/sphere.off"));
}

#[test]
fn garbage_header_is_rejected() {
    let err = parse_off_text(&off_with_line(1, "COFF"));
    assert!(
        matches!(err, MeshIoError::BadHeader { line: 1, .. }),
        "{err:?}"
    );
    assert!(message_at(&err, 1).contains("COFF"));

    let err = parse_mesh(b"hello world\n", Path::new("x.mesh")).unwrap_err();
    assert!(matches!(err, MeshIoError::UnknownFormat { .. }), "{err:?}");

    let err = parse_mesh(
        b"ply\nformat binary_little_endian 1.0\nend_header\n",
        Path::new("b.ply"),
    )
    .unwrap_err();
    assert!(
        matches!(err, MeshIoError::Unsupported { line: 2, .. }),
        "{err:?}"
    );

    let err = parse_mesh(
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n",
        Path::new("c.ply"),
    )
    .unwrap_err();
    assert!(matches!(err, MeshIoError::BadHeader { .. }), "{err:?}");
}

#[test]
fn wrong_counts_are_rejected_at_the_line_where_data_disagrees() {
    // Header claims 13 vertices: the first face line is read as a vertex and has 4 values.
    let err = parse_off_text(&off_with_line(2, "13 20 30"));
    assert!(
        matches!(
            err,
            MeshIoError::WrongCount {
                line: 15,
                found: 4,
                ..
            }
        ),
        "{err:?}"
    );
    message_at(&err, 15);
    // Header claims 11 vertices: the 12th vertex `0 0 -1` is read as a face of 0 corners.
    let err = parse_off_text(&off_with_line(2, "11 20 30"));
    assert!(
        matches!(
            err,
            MeshIoError::NotTriangle {
                line: 14,
                n_corners: 0,
                ..
            }
        ),
        "{err:?}"
    );
    // Header claims 10: the 11th vertex's first coordinate is no corner count.
    let err = parse_off_text(&off_with_line(2, "10 20 30"));
    assert!(
        matches!(err, MeshIoError::NotNumeric { line: 13, .. }),
        "{err:?}"
    );
    // Header claims 19 faces: the last one is left over.
    let err = parse_off_text(&off_with_line(2, "12 19 30"));
    assert!(
        matches!(err, MeshIoError::TrailingData { line: 34, .. }),
        "{err:?}"
    );
    // Only two counts.
    let err = parse_off_text(&off_with_line(2, "12 20"));
    assert!(
        matches!(
            err,
            MeshIoError::WrongCount {
                line: 2,
                found: 2,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn non_numeric_token_is_rejected() {
    let err = parse_off_text(&off_with_line(5, "0.5 abc 0.25"));
    assert!(
        matches!(&err, MeshIoError::NotNumeric { line: 5, token, .. } if token == "abc"),
        "{err:?}"
    );
    assert!(message_at(&err, 5).contains("`abc`"));
    let err = parse_off_text(&off_with_line(20, "3 1 -2 4"));
    assert!(
        matches!(err, MeshIoError::NotNumeric { line: 20, .. }),
        "{err:?}"
    );
}

#[test]
fn polygon_that_is_not_a_triangle_is_rejected() {
    let err = parse_off_text(&off_with_line(16, "4 0 1 2 3"));
    assert!(
        matches!(
            err,
            MeshIoError::NotTriangle {
                line: 16,
                face: 1,
                n_corners: 4,
                ..
            }
        ),
        "{err:?}"
    );
    message_at(&err, 16);
}

#[test]
fn vertex_index_out_of_range_is_rejected() {
    let err = parse_off_text(&off_with_line(16, "3 0 1 12"));
    assert!(
        matches!(
            err,
            MeshIoError::VertexIndexOutOfRange {
                line: 16,
                vertex: 12,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn truncated_file_is_rejected() {
    let text = format_off(&icosphere(0).unwrap());
    let cut: String = text.lines().take(20).collect::<Vec<_>>().join("\n");
    let err = parse_off_text(&cut);
    assert!(
        matches!(err, MeshIoError::Truncated { line: 20, .. }),
        "{err:?}"
    );
    assert!(message_at(&err, 20).contains("face 6 of 20"));
    assert!(matches!(
        parse_off_text(""),
        MeshIoError::Truncated { line: 1, .. }
    ));
}

#[test]
fn comments_blank_lines_and_counts_on_the_header_line_are_accepted() {
    let text = format_off(&icosphere(0).unwrap());
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[0] = "OFF 12 20 0   # counts on the header line".into();
    lines[1] = "\n# a comment\n".into();
    let mesh = parse_mesh(lines.join("\r\n").as_bytes(), Path::new("ok.off")).unwrap();
    assert_eq!(bits(&mesh), bits(&icosphere(0).unwrap()));
}

#[test]
fn ply_with_extra_properties_and_elements_is_read() {
    let mesh = icosphere(0).unwrap();
    let mut text = String::from(
        "ply\nformat ascii 1.0\ncomment extra stuff\nelement vertex 12\nproperty float nx\nproperty float z\n\
         property float y\nproperty float x\nelement face 20\nproperty uchar flag\n\
         property list uchar int vertex_index\nelement edge 1\nproperty int a\nproperty int b\nend_header\n",
    );
    for p in &mesh.vertices {
        text += &format!("7 {} {} {}\n", p.z, p.y, p.x);
    }
    for [a, b, c] in &mesh.faces {
        text += &format!("1 3 {a} {b} {c}\n");
    }
    text += "0 1\n";
    let back = parse_mesh(text.as_bytes(), Path::new("extra.ply")).unwrap();
    assert_eq!(bits(&back), bits(&mesh));
    // A quad in a PLY face list.
    let quad = text.replacen("1 3 0 1 2\n", "1 4 0 1 2 3\n", 1);
    let err = parse_mesh(quad.as_bytes(), Path::new("extra.ply")).unwrap_err();
    assert!(
        matches!(err, MeshIoError::NotTriangle { n_corners: 4, .. }),
        "{err:?}"
    );
}

#[test]
fn random_and_damaged_files_never_panic() {
    let mut rng = StdRng::seed_from_u64(20240601);
    let mesh = icosphere(1).unwrap();
    let valid = [
        format_off(&mesh).into_bytes(),
        format_ply(&mesh).into_bytes(),
    ];
    let names = [Path::new("f.off"), Path::new("f.ply"), Path::new("f.bin")];
    let alphabet =
        b"0123456789 .-+eE\n#OFFplyformatasciielementvertexfacepropertylistend_header\xff\x00";

    for (k, text) in valid.iter().enumerate() {
        // Every truncation before the final newline is an error, and none panics.
        for cut in 0..text.len() - 1 {
            assert!(
                parse_mesh(&text[..cut], names[k]).is_err(),
                "cut at {cut} of file {k}"
            );
        }
        for _ in 0..3000 {
            let mut damaged = text.clone();
            for _ in 0..rng.random_range(1..4) {
                let at = rng.random_range(0..damaged.len());
                match rng.random_range(0..3) {
                    0 => damaged[at] = alphabet[rng.random_range(0..alphabet.len())],
                    1 => {
                        damaged.remove(at);
                    }
                    _ => damaged.insert(at, alphabet[rng.random_range(0..alphabet.len())]),
                }
            }
            let _ = parse_mesh(&damaged, names[k]);
        }
    }
    for _ in 0..3000 {
        let len = rng.random_range(0..200);
        let bytes: Vec<u8> = if rng.random_bool(0.5) {
            (0..len).map(|_| rng.random()).collect()
        } else {
            (0..len)
                .map(|_| alphabet[rng.random_range(0..alphabet.len())])
                .collect()
        };
        for name in names {
            assert!(parse_mesh(&bytes, name).is_err());
        }
    }
    // A lying header must not allocate its way to an abort.
    let huge = b"OFF\n4000000000 4000000000 0\n0 0 0\n";
    assert!(matches!(
        parse_mesh(huge, names[0]),
        Err(MeshIoError::Truncated { .. })
    ));
}

// ---------------------------------------------------------------- solid cap

const CAP_FRACTIONS: [f64; 3] = [0.03, 0.15, 0.3];

#[test]
fn solid_cap_labels_a_disc_of_the_requested_area() {
    for level in 3..=5u32 {
        let sphere = icosphere(level).unwrap();
        let total: f64 = (0..sphere.n_faces()).map(|f| face_area(&sphere, f)).sum();
        let max_edge = sphere
            .topology()
            .edges()
            .iter()
            .map(|&(a, b)| (sphere.vertices[a as usize] - sphere.vertices[b as usize]).norm())
            .fold(0.0, f64::max);
        for phi in CAP_FRACTIONS {
            let (_, solid) = flat_cap(&sphere, phi).unwrap();
            assert_eq!(solid.face_is_solid.len(), sphere.n_faces());
            let labelled: f64 = (0..sphere.n_faces())
                .filter(|&f| solid.is_solid(f))
                .map(|f| face_area(&sphere, f))
                .sum();
            // The labelling can only miss or add faces straddling the circle: a band
            // of half an edge on either side of the boundary.
            let perimeter = 2.0 * PI * solid.cap_angle.sin();
            let tolerance = perimeter * max_edge / 2.0 / total;
            let fraction = labelled / total;
            assert!(
                (fraction - phi).abs() < tolerance,
                "level {level} phi {phi}: labelled fraction {fraction}, tolerance {tolerance}"
            );

            // Disc: connected faces with V - E + F = 1.
            let solid_faces: Vec<[u32; 3]> = (0..sphere.n_faces())
                .filter(|&f| solid.is_solid(f))
                .map(|f| sphere.faces[f])
                .collect();
            assert_eq!(solid.n_solid_faces(), solid_faces.len());
            let mut edges = HashSet::new();
            for &[a, b, c] in &solid_faces {
                for (p, q) in [(a, b), (b, c), (c, a)] {
                    edges.insert((p.min(q), p.max(q)));
                }
            }
            let vertices = solid.solid_vertices(&sphere);
            let chi = vertices.len() as i64 - edges.len() as i64 + solid_faces.len() as i64;
            assert_eq!(chi, 1, "level {level} phi {phi}");
        }
    }
}

#[test]
fn solid_boundary_is_one_counter_clockwise_loop_on_the_cap_circle() {
    for level in 3..=5u32 {
        let sphere = icosphere(level).unwrap();
        let edge_face = face_of_directed_edge(&sphere);
        for phi in CAP_FRACTIONS {
            let (shape, solid) = flat_cap(&sphere, phi).unwrap();
            let theta_c = solid.cap_angle;
            assert!((theta_c.cos() - (1.0 - 2.0 * phi)).abs() < 1e-15);

            // The loop is exactly the set of vertices shared by solid and fluid faces.
            let mut in_solid = vec![false; sphere.n_vertices()];
            let mut in_fluid = vec![false; sphere.n_vertices()];
            for (f, face) in sphere.faces.iter().enumerate() {
                for &v in face {
                    if solid.is_solid(f) {
                        in_solid[v as usize] = true;
                    } else {
                        in_fluid[v as usize] = true;
                    }
                }
            }
            let mut shared: Vec<u32> = (0..sphere.n_vertices() as u32)
                .filter(|&v| in_solid[v as usize] && in_fluid[v as usize])
                .collect();
            let mut looped = solid.boundary_vertices.clone();
            looped.sort_unstable();
            shared.sort_unstable();
            assert_eq!(
                looped, shared,
                "level {level} phi {phi}: boundary vertex repeated or missing"
            );

            let n = solid.boundary_vertices.len();
            let mut turned = 0.0;
            let mut steps = Vec::with_capacity(n);
            for k in 0..n {
                let (a, b) = (
                    solid.boundary_vertices[k],
                    solid.boundary_vertices[(k + 1) % n],
                );
                // Consecutive vertices: an edge with solid on the left, fluid on the right.
                assert!(solid.is_solid(edge_face[&(a, b)]), "edge ({a}, {b})");
                assert!(!solid.is_solid(edge_face[&(b, a)]), "edge ({a}, {b})");
                // Exactly on the circle θ = θ_c of the unit sphere.
                let p = shape.vertices[a as usize];
                assert!((p.norm() - 1.0).abs() < 1e-14);
                assert!((p.x.hypot(p.y).atan2(p.z) - theta_c).abs() < 1e-14);
                // Counter-clockwise around +z: the azimuth only increases.
                let q = shape.vertices[b as usize];
                let step = (p.x * q.y - p.y * q.x).atan2(p.x * q.x + p.y * q.y);
                assert!(step > 0.0);
                turned += step;
                steps.push(step);
            }
            assert!((turned - 2.0 * PI).abs() < 1e-12, "loop winds {turned}");
            // Slid towards even spacing along the circle.
            let (shortest, longest) = steps.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &s| {
                (lo.min(s), hi.max(s))
            });
            // Measured 1.0000002–1.227 over levels 3–5 and Φ = 0.03, 0.15, 0.3
            // (temporary print, `cargo test --release --test mesh`); was 2.0.
            assert!(
                longest / shortest < 1.4,
                "level {level} phi {phi}: spacing ratio {}",
                longest / shortest
            );
        }
    }
}

/// Vertices within `rings` rings of the given ones (themselves included).
fn ring_neighbourhood(mesh: &TriMesh, seeds: &[u32], rings: usize) -> HashSet<u32> {
    let mut near: HashSet<u32> = seeds.iter().copied().collect();
    let mut front: Vec<u32> = seeds.to_vec();
    for _ in 0..rings {
        front = front
            .iter()
            .flat_map(|&v| mesh.topology().one_ring(v).to_vec())
            .filter(|w| near.insert(*w))
            .collect();
    }
    near
}

#[test]
fn aligned_cap_stays_on_the_sphere_and_well_shaped() {
    for level in 3..=5u32 {
        let sphere = icosphere(level).unwrap();
        for phi in CAP_FRACTIONS {
            let cap = align_cap(&sphere, phi).unwrap();
            // Only the boundary and two rings on either side move.
            let band = ring_neighbourhood(&sphere, &cap.boundary_vertices, 2);
            for (v, (p, s)) in cap
                .aligned
                .vertices
                .iter()
                .zip(&sphere.vertices)
                .enumerate()
            {
                assert!((p.norm() - 1.0).abs() < 1e-14, "vertex {v} off the sphere");
                if !band.contains(&(v as u32)) {
                    assert_eq!(p, s, "vertex {v} far from the boundary moved");
                }
            }
            // Each phase stays on its side of the circle.
            let cos_c = cap.cap_angle.cos();
            let on_boundary: HashSet<u32> = cap.boundary_vertices.iter().copied().collect();
            for (f, face) in sphere.faces.iter().enumerate() {
                for &v in face.iter().filter(|v| !on_boundary.contains(v)) {
                    let z = cap.aligned.vertices[v as usize].z;
                    assert_eq!(
                        z > cos_c,
                        cap.face_is_solid[f],
                        "vertex {v} of face {f} crossed the circle"
                    );
                }
            }
            assert!(TriMesh::new(cap.aligned.vertices.clone(), cap.aligned.faces.clone()).is_ok());
            let q = MeshQuality::of(&cap.aligned);
            assert!(q.min_angle_deg > 20.0, "level {level} phi {phi}: {q:?}");
        }
    }
}

#[test]
fn solid_reference_is_flat_over_every_solid_element() {
    for projection in [
        ReferenceProjection::AlongAxis,
        ReferenceProjection::Conformal,
    ] {
        for level in 3..=5u32 {
            let sphere = icosphere(level).unwrap();
            for phi in CAP_FRACTIONS {
                check_flat_reference(&sphere, phi, projection, level);
            }
        }
    }
}

fn check_flat_reference(sphere: &TriMesh, phi: f64, projection: ReferenceProjection, level: u32) {
    let what = format!("level {level} phi {phi} {projection:?}");
    let cap = align_cap(sphere, phi).unwrap();
    let (shape, solid) = flat_cap_with(sphere, phi, projection).unwrap();
    if projection == ReferenceProjection::default() {
        assert!(
            bits(&flat_cap(sphere, phi).unwrap().0) == bits(&shape),
            "flat_cap uses the default projection"
        );
    }
    assert_eq!(solid.face_is_solid, cap.face_is_solid);
    assert_eq!(solid.boundary_vertices, cap.boundary_vertices);
    let height = 1.0 - 2.0 * phi;
    assert_eq!(solid.reference_plane_height(), height);
    assert!((solid.cap_angle.cos() - height).abs() < 1e-15);

    // Control points of the solid elements, from the definition: all vertices of
    // faces sharing a vertex with a solid face.
    let solid_vertices: HashSet<u32> = solid.solid_vertices(sphere).into_iter().collect();
    let flat: HashSet<u32> = sphere
        .faces
        .iter()
        .filter(|f| f.iter().any(|v| solid_vertices.contains(v)))
        .flatten()
        .copied()
        .collect();
    for f in (0..sphere.n_faces()).filter(|&f| solid.is_solid(f)) {
        let valences: usize = sphere.faces[f]
            .iter()
            .map(|&v| sphere.topology().valence(v))
            .sum();
        let patch: HashSet<u32> = sphere
            .faces
            .iter()
            .filter(|g| g.iter().any(|v| sphere.faces[f].contains(v)))
            .flatten()
            .copied()
            .collect();
        // 12 points for a regular element, N + 6 with a valence-N corner.
        assert_eq!(patch.len(), valences - 6, "{what}: face {f}");
        assert!(patch.is_subset(&flat));
    }

    let rim = solid.cap_angle.sin();
    assert_eq!(solid.reference_vertices.len(), sphere.n_vertices());
    for (v, (r, a)) in solid
        .reference_vertices
        .iter()
        .zip(&cap.aligned.vertices)
        .enumerate()
    {
        let v32 = v as u32;
        assert_eq!(*r, shape.vertices[v]);
        if !flat.contains(&v32) {
            assert_eq!(
                r, a,
                "{what}: vertex {v} outside the solid's elements moved"
            );
            continue;
        }
        assert_eq!(r.z, height, "{what}: vertex {v} not on the plane");
        // Same azimuth; inside the rim for the solid, outside for the fluid.
        assert!(
            (a.x * r.y - a.y * r.x).abs() < 1e-15,
            "{what}: vertex {v} turned"
        );
        let radius = r.x.hypot(r.y);
        if solid.boundary_vertices.contains(&v32) {
            assert_eq!(r, a, "{what}: boundary vertex {v} moved");
        } else if solid_vertices.contains(&v32) {
            assert!(radius < rim, "{what}: solid vertex {v} outside the rim");
        } else {
            assert!(radius > rim, "{what}: fluid vertex {v} inside the rim");
        }
        if projection == ReferenceProjection::AlongAxis {
            assert_eq!((r.x, r.y), (a.x, a.y), "{what}: vertex {v} moved sideways");
        }
    }
    assert!(TriMesh::new(shape.vertices.clone(), shape.faces.clone()).is_ok());
    // Along the axis the rim elements are compressed radially by cos θ (down to about
    // 0.4 at phi = 0.3); the conformal map keeps their angles.
    let q = MeshQuality::of(&shape);
    let bound = match projection {
        ReferenceProjection::AlongAxis => 5.0,
        ReferenceProjection::Conformal => 20.0,
    };
    assert!(q.min_angle_deg > bound, "{what}: {q:?}");
}

#[test]
fn solid_fraction_out_of_range_is_rejected() {
    let sphere = icosphere(3).unwrap();
    for phi in [0.0, 0.5, -0.1, 0.7, f64::NAN, f64::INFINITY] {
        let err = flat_cap(&sphere, phi).unwrap_err();
        assert!(
            matches!(err, SolidError::SolidFractionOutOfRange { .. }),
            "{phi}: {err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("solid_fraction") && msg.contains("(0, 0.5)"),
            "{msg}"
        );
    }
}

#[test]
fn too_small_a_cap_for_the_mesh_reports_the_usable_range() {
    let sphere = icosphere(3).unwrap();
    let err = flat_cap(&sphere, 1e-4).unwrap_err();
    let SolidError::TooFewSolidFaces {
        min_solid_fraction,
        n_solid_faces,
        ..
    } = err
    else {
        panic!("{err:?}")
    };
    assert_eq!(n_solid_faces, 0);
    assert!(err.to_string().contains("solid_fraction"));
    // The reported bound is sharp: just above it works, just below it does not.
    let (_, solid) = flat_cap(&sphere, min_solid_fraction * (1.0 + 1e-9)).unwrap();
    assert_eq!(solid.n_solid_faces(), 5, "the five faces around the pole");
    assert!(flat_cap(&sphere, min_solid_fraction * (1.0 - 1e-9)).is_err());
}

#[test]
fn solid_cap_needs_a_unit_sphere() {
    let sphere = icosphere(3).unwrap();
    let big = sphere.with_vertices(sphere.vertices.iter().map(|p| p * 2.0).collect());
    assert!(matches!(
        flat_cap(&big, 0.1),
        Err(SolidError::NotOnUnitSphere { vertex: 0, .. })
    ));
}
