//! Reading and writing control meshes as OFF and ASCII PLY.
//!
//! Meshes are inputs of long runs, so a bad file must be rejected at once with an
//! error naming the file, the line and what is wrong, never with a panic or a
//! half-read mesh; every parsed mesh then goes through [`TriMesh::new`]'s validation.
//! Coordinates are written in Rust's shortest round-trip notation, so a written mesh
//! reads back bit for bit (the shipped `meshes/` files rely on this), and writes are
//! atomic (temporary file in the same directory, then rename) so an interrupted run
//! never leaves a truncated mesh behind.
//!
//! Accepted OFF: an `OFF` line (the three counts may follow on it), the counts
//! `vertices faces edges` (the edge count is not checked: many writers put 0), one
//! vertex `x y z` per line, one face `3 i j k` per line; `#` starts a comment. Vertex
//! colours and other OFF variants (`COFF`, `NOFF`, ...) are refused rather than guessed.
//! Accepted PLY: `format ascii 1.0`, any elements and properties, a `vertex` element
//! with `x y z` and a `face` element with a `vertex_indices` (or `vertex_index`) list.
//! A scalar face property `solid` (0 or 1), when present, labels the solid faces of a
//! composite net; the labels are checked on reading (the solid one disc with interior
//! vertices, its rim a simple loop: [`TriMesh::with_solid_labels`]) and written back.

use super::{MeshError, SolidError, TriMesh};
use nalgebra::Vector3;
use std::fmt::{self, Write as _};
use std::path::{Path, PathBuf};

/// Mesh file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Off,
    Ply,
}

impl fmt::Display for MeshFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MeshFormat::Off => "OFF",
            MeshFormat::Ply => "PLY",
        })
    }
}

impl MeshFormat {
    /// The format named by a path's extension (`.off` or `.ply`, any case).
    pub fn from_extension(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "off" => Some(MeshFormat::Off),
            "ply" => Some(MeshFormat::Ply),
            _ => None,
        }
    }

    /// The format announced by a file's first word (`OFF...` or `ply`).
    fn from_magic(text: &str) -> Option<Self> {
        let first = text.split_whitespace().next()?;
        if first.starts_with("OFF") {
            Some(MeshFormat::Off)
        } else if first == "ply" {
            Some(MeshFormat::Ply)
        } else {
            None
        }
    }
}

/// What went wrong reading or writing a mesh file. Line numbers start at 1.
#[derive(Debug, thiserror::Error)]
pub enum MeshIoError {
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: unknown mesh format: expected the extension .off or .ply, or a file starting with `OFF` or `ply`", path.display())]
    UnknownFormat { path: PathBuf },
    #[error("{}:{line}: not a text file (invalid UTF-8)", path.display())]
    NotText { path: PathBuf, line: usize },
    #[error("{}:{line}: bad {format} header: expected {expected}, found `{found}`", path.display())]
    BadHeader {
        path: PathBuf,
        line: usize,
        format: MeshFormat,
        expected: String,
        found: String,
    },
    #[error("{}:{line}: unsupported: {what}", path.display())]
    Unsupported {
        path: PathBuf,
        line: usize,
        what: String,
    },
    #[error("{}:{line}: wrong number of values for {item}: expected {expected}, found {found}", path.display())]
    WrongCount {
        path: PathBuf,
        line: usize,
        item: String,
        expected: String,
        found: usize,
    },
    #[error("{}:{line}: `{token}` is not a valid {expected}", path.display())]
    NotNumeric {
        path: PathBuf,
        line: usize,
        token: String,
        expected: &'static str,
    },
    #[error("{}:{line}: face {face} has {n_corners} vertices; only triangles are supported", path.display())]
    NotTriangle {
        path: PathBuf,
        line: usize,
        face: usize,
        n_corners: usize,
    },
    #[error("{}:{line}: face {face} references vertex {vertex}, but the file declares {n_vertices} vertices", path.display())]
    VertexIndexOutOfRange {
        path: PathBuf,
        line: usize,
        face: usize,
        vertex: u64,
        n_vertices: usize,
    },
    #[error("{}:{line}: file ends early: expected {expected} (do the header counts match the data?)", path.display())]
    Truncated {
        path: PathBuf,
        line: usize,
        expected: String,
    },
    #[error("{}:{line}: unexpected data after the last declared face: `{found}` (do the header counts match the data?)", path.display())]
    TrailingData {
        path: PathBuf,
        line: usize,
        found: String,
    },
    #[error("{}: invalid mesh: {source}", path.display())]
    InvalidMesh { path: PathBuf, source: MeshError },
    #[error("{}: invalid solid labels (face property `solid`): {source}", path.display())]
    InvalidSolid { path: PathBuf, source: SolidError },
    #[error("{}:{line}: face {face} has solid = `{token}`; the face property `solid` must be 0 (fluid) or 1 (solid)", path.display())]
    BadSolidLabel {
        path: PathBuf,
        line: usize,
        face: usize,
        token: String,
    },
    #[error("{}: the mesh carries solid labels, which only PLY stores (face property `solid`): write it as .ply", path.display())]
    LabelsNeedPly { path: PathBuf },
}

/// Reads a mesh, choosing the format by extension, or by the first word of the file
/// for other extensions.
pub fn read_mesh(path: impl AsRef<Path>) -> Result<TriMesh, MeshIoError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| MeshIoError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_mesh(&bytes, path)
}

/// Parses the contents of a mesh file; `path` chooses the format (as in [`read_mesh`])
/// and names the file in errors.
pub fn parse_mesh(bytes: &[u8], path: &Path) -> Result<TriMesh, MeshIoError> {
    let text = std::str::from_utf8(bytes).map_err(|e| MeshIoError::NotText {
        path: path.to_path_buf(),
        line: 1 + bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count(),
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let format = MeshFormat::from_extension(path)
        .or_else(|| MeshFormat::from_magic(text))
        .ok_or_else(|| MeshIoError::UnknownFormat {
            path: path.to_path_buf(),
        })?;
    let mut lines = DataLines::new(text, path);
    let (vertices, faces, labels) = match format {
        MeshFormat::Off => parse_off(&mut lines)?,
        MeshFormat::Ply => parse_ply(&mut lines)?,
    };
    let mesh = TriMesh::new(vertices, faces).map_err(|source| MeshIoError::InvalidMesh {
        path: path.to_path_buf(),
        source,
    })?;
    match labels {
        Some(labels) => {
            mesh.with_solid_labels(labels)
                .map_err(|source| MeshIoError::InvalidSolid {
                    path: path.to_path_buf(),
                    source,
                })
        }
        None => Ok(mesh),
    }
}

/// The mesh as OFF text.
pub fn format_off(mesh: &TriMesh) -> String {
    let mut out = String::new();
    // Writing into a String cannot fail.
    let _ = writeln!(out, "OFF");
    let _ = writeln!(
        out,
        "{} {} {}",
        mesh.n_vertices(),
        mesh.n_faces(),
        mesh.topology().n_edges()
    );
    write_body(mesh, &mut out);
    out
}

/// The mesh as ASCII PLY text (double-precision coordinates); a composite net's solid
/// labels follow each face's indices as the face property `uchar solid` (1 solid, 0 fluid).
pub fn format_ply(mesh: &TriMesh) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty double x\nproperty double y\n\
         property double z\nelement face {}\nproperty list uchar int vertex_indices\n",
        mesh.n_vertices(),
        mesh.n_faces()
    );
    if mesh.solid_labels().is_some() {
        out.push_str("property uchar solid\n");
    }
    out.push_str("end_header\n");
    write_body(mesh, &mut out);
    out
}

/// Writes the mesh as OFF, atomically. OFF has no place for solid labels: a labelled
/// net is refused rather than written without them.
pub fn write_off(mesh: &TriMesh, path: impl AsRef<Path>) -> Result<(), MeshIoError> {
    if mesh.solid_labels().is_some() {
        return Err(MeshIoError::LabelsNeedPly {
            path: path.as_ref().to_path_buf(),
        });
    }
    write_atomically(path.as_ref(), format_off(mesh).as_bytes())
}

/// Writes the mesh as ASCII PLY, atomically.
pub fn write_ply(mesh: &TriMesh, path: impl AsRef<Path>) -> Result<(), MeshIoError> {
    write_atomically(path.as_ref(), format_ply(mesh).as_bytes())
}

/// Writes the mesh in the format named by the path's extension (`.off` or `.ply`).
pub fn write_mesh(mesh: &TriMesh, path: impl AsRef<Path>) -> Result<(), MeshIoError> {
    let path = path.as_ref();
    match MeshFormat::from_extension(path) {
        Some(MeshFormat::Off) => write_off(mesh, path),
        Some(MeshFormat::Ply) => write_ply(mesh, path),
        None => Err(MeshIoError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Vertex and face lines, shared by both formats.
fn write_body(mesh: &TriMesh, out: &mut String) {
    for v in &mesh.vertices {
        let [x, y, z] = [v.x, v.y, v.z].map(RoundTrip);
        let _ = writeln!(out, "{x} {y} {z}");
    }
    match mesh.solid_labels() {
        Some(labels) => {
            for ([a, b, c], &solid) in mesh.faces.iter().zip(labels) {
                let _ = writeln!(out, "3 {a} {b} {c} {}", u8::from(solid));
            }
        }
        None => {
            for [a, b, c] in &mesh.faces {
                let _ = writeln!(out, "3 {a} {b} {c}");
            }
        }
    }
}

/// An `f64` printed in the shortest notation that parses back to the same bits:
/// positional for ordinary magnitudes, scientific for tiny or huge ones (where the
/// positional form would spell out hundreds of zeros).
struct RoundTrip(f64);

impl fmt::Display for RoundTrip {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let magnitude = self.0.abs();
        if magnitude == 0.0 || (1e-4..1e15).contains(&magnitude) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

fn write_atomically(path: &Path, contents: &[u8]) -> Result<(), MeshIoError> {
    crate::files::write_atomically(path, contents).map_err(|source| MeshIoError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// The non-blank lines of a file, split into tokens, with `#` comments removed.
struct DataLines<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    path: &'a Path,
    /// Number of the last line handed out (or of the last line of the file, at its end).
    line: usize,
}

impl<'a> DataLines<'a> {
    fn new(text: &'a str, path: &'a Path) -> Self {
        DataLines {
            lines: text.lines().enumerate(),
            path,
            line: 0,
        }
    }

    /// The next line with at least one token, or `None` at the end of the file.
    fn next_tokens(&mut self) -> Option<Vec<&'a str>> {
        for (index, raw) in self.lines.by_ref() {
            self.line = index + 1;
            let content = raw.split('#').next().unwrap_or("");
            let tokens: Vec<&str> = content.split_whitespace().collect();
            if !tokens.is_empty() {
                return Some(tokens);
            }
        }
        None
    }

    /// The next line with tokens; at the end of the file, a [`MeshIoError::Truncated`]
    /// saying what was still expected.
    fn expect_tokens(
        &mut self,
        expected: impl FnOnce() -> String,
    ) -> Result<Vec<&'a str>, MeshIoError> {
        self.next_tokens().ok_or_else(|| MeshIoError::Truncated {
            path: self.path.to_path_buf(),
            line: self.line.max(1),
            expected: expected(),
        })
    }

    /// Fails if anything but blank lines and comments is left.
    fn expect_end(&mut self) -> Result<(), MeshIoError> {
        match self.next_tokens() {
            None => Ok(()),
            Some(tokens) => Err(MeshIoError::TrailingData {
                path: self.path.to_path_buf(),
                line: self.line,
                found: tokens.join(" "),
            }),
        }
    }

    fn number<T: std::str::FromStr>(
        &self,
        token: &str,
        expected: &'static str,
    ) -> Result<T, MeshIoError> {
        token.parse().map_err(|_| MeshIoError::NotNumeric {
            path: self.path.to_path_buf(),
            line: self.line,
            token: token.to_string(),
            expected,
        })
    }

    fn wrong_count(&self, item: String, expected: impl Into<String>, found: usize) -> MeshIoError {
        MeshIoError::WrongCount {
            path: self.path.to_path_buf(),
            line: self.line,
            item,
            expected: expected.into(),
            found,
        }
    }

    fn bad_header(
        &self,
        format: MeshFormat,
        expected: impl Into<String>,
        found: &[&str],
    ) -> MeshIoError {
        MeshIoError::BadHeader {
            path: self.path.to_path_buf(),
            line: self.line,
            format,
            expected: expected.into(),
            found: found.join(" "),
        }
    }

    /// A vertex position from three coordinate tokens.
    fn position(&self, tokens: &[&str]) -> Result<Vector3<f64>, MeshIoError> {
        let mut p = Vector3::zeros();
        for (c, token) in p.iter_mut().zip(tokens) {
            *c = self.number(token, "coordinate (a floating-point number)")?;
        }
        Ok(p)
    }

    /// Face `face` from the corner count token and the index tokens that follow it;
    /// `tokens` must hold exactly the list.
    fn triangle(
        &self,
        face: usize,
        tokens: &[&str],
        n_vertices: usize,
    ) -> Result<[u32; 3], MeshIoError> {
        let Some(first) = tokens.first() else {
            return Err(self.wrong_count(format!("face {face}"), "`3` and 3 vertex indices", 0));
        };
        let n_corners: usize = self.number(first, "corner count of a face (an integer)")?;
        if n_corners != 3 {
            return Err(MeshIoError::NotTriangle {
                path: self.path.to_path_buf(),
                line: self.line,
                face,
                n_corners,
            });
        }
        if tokens.len() != 4 {
            return Err(self.wrong_count(
                format!("face {face}"),
                "`3` and 3 vertex indices",
                tokens.len(),
            ));
        }
        let mut corners = [0u32; 3];
        for (corner, token) in corners.iter_mut().zip(&tokens[1..]) {
            let index: u64 = self.number(token, "vertex index (a non-negative integer)")?;
            if index >= n_vertices as u64 {
                return Err(MeshIoError::VertexIndexOutOfRange {
                    path: self.path.to_path_buf(),
                    line: self.line,
                    face,
                    vertex: index,
                    n_vertices,
                });
            }
            // Cannot truncate: n_vertices <= u32::MAX + 1 is checked with the header.
            *corner = index as u32;
        }
        Ok(corners)
    }

    /// An element count from the header, small enough for `u32` vertex indices.
    fn element_count(&self, token: &str, what: &'static str) -> Result<usize, MeshIoError> {
        let n: u64 = self.number(token, what)?;
        if n > u32::MAX as u64 {
            return Err(MeshIoError::Unsupported {
                path: self.path.to_path_buf(),
                line: self.line,
                what: format!("{n} elements (at most {} are supported)", u32::MAX),
            });
        }
        Ok(n as usize)
    }
}

/// Capacity to reserve for `n` declared items: a lying header must not make us
/// allocate gigabytes before the data runs out.
fn capacity_for(n: usize) -> usize {
    n.min(1 << 20)
}

/// Vertices, faces and the solid labels if the file has them.
type MeshData = (Vec<Vector3<f64>>, Vec<[u32; 3]>, Option<Vec<bool>>);

fn parse_off(lines: &mut DataLines) -> Result<MeshData, MeshIoError> {
    let header = lines.expect_tokens(|| "the `OFF` header".into())?;
    if header[0] != "OFF" {
        return Err(lines.bad_header(MeshFormat::Off, "`OFF`", &header[..1]));
    }
    let counts = if header.len() > 1 {
        header[1..].to_vec()
    } else {
        lines.expect_tokens(|| "the counts `vertices faces edges`".into())?
    };
    if counts.len() != 3 {
        return Err(lines.wrong_count(
            "the OFF counts".into(),
            "3 (vertices faces edges)",
            counts.len(),
        ));
    }
    let n_vertices = lines.element_count(counts[0], "vertex count (a non-negative integer)")?;
    let n_faces = lines.element_count(counts[1], "face count (a non-negative integer)")?;
    let _: u64 = lines.number(counts[2], "edge count (a non-negative integer)")?;

    let mut vertices = Vec::with_capacity(capacity_for(n_vertices));
    for i in 0..n_vertices {
        let tokens = lines.expect_tokens(|| format!("vertex {i} of {n_vertices}"))?;
        if tokens.len() != 3 {
            return Err(lines.wrong_count(format!("vertex {i}"), "3 coordinates", tokens.len()));
        }
        vertices.push(lines.position(&tokens)?);
    }
    let mut faces = Vec::with_capacity(capacity_for(n_faces));
    for f in 0..n_faces {
        let tokens = lines.expect_tokens(|| format!("face {f} of {n_faces}"))?;
        faces.push(lines.triangle(f, &tokens, n_vertices)?);
    }
    lines.expect_end()?;
    Ok((vertices, faces, None))
}

/// One declared PLY property: a scalar, or a list with its length in front.
#[derive(Debug)]
struct PlyProperty<'a> {
    name: &'a str,
    is_list: bool,
}

#[derive(Debug)]
struct PlyElement<'a> {
    name: &'a str,
    count: usize,
    properties: Vec<PlyProperty<'a>>,
}

const PLY_TYPES: [&str; 16] = [
    "char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "uint8", "int16",
    "uint16", "int32", "uint32", "float32", "float64",
];

fn parse_ply_header<'a>(lines: &mut DataLines<'a>) -> Result<Vec<PlyElement<'a>>, MeshIoError> {
    let ply = MeshFormat::Ply;
    let magic = lines.expect_tokens(|| "the `ply` header".into())?;
    if magic != ["ply"] {
        return Err(lines.bad_header(ply, "`ply`", &magic));
    }
    let format = lines.expect_tokens(|| "`format ascii 1.0`".into())?;
    match format.as_slice() {
        ["format", "ascii", "1.0"] => {}
        ["format", kind, _] if kind.starts_with("binary") => {
            return Err(MeshIoError::Unsupported {
                path: lines.path.to_path_buf(),
                line: lines.line,
                what: format!("{kind} PLY (only `format ascii 1.0` is read)"),
            });
        }
        _ => return Err(lines.bad_header(ply, "`format ascii 1.0`", &format)),
    }
    let mut elements: Vec<PlyElement> = Vec::new();
    loop {
        let tokens = lines.expect_tokens(|| "`end_header`".into())?;
        match tokens.as_slice() {
            ["end_header"] => return Ok(elements),
            ["comment", ..] | ["obj_info", ..] => {}
            ["element", name, count] => elements.push(PlyElement {
                name,
                count: lines.element_count(count, "element count (a non-negative integer)")?,
                properties: Vec::new(),
            }),
            ["property", rest @ ..] => {
                let property =
                    match rest {
                        ["list", count_type, item_type, name]
                            if PLY_TYPES.contains(count_type) && PLY_TYPES.contains(item_type) =>
                        {
                            PlyProperty {
                                name,
                                is_list: true,
                            }
                        }
                        [scalar_type, name] if PLY_TYPES.contains(scalar_type) => PlyProperty {
                            name,
                            is_list: false,
                        },
                        _ => return Err(lines.bad_header(
                            ply,
                            "`property TYPE NAME` or `property list TYPE TYPE NAME` with PLY types",
                            &tokens,
                        )),
                    };
                match elements.last_mut() {
                    Some(element) => element.properties.push(property),
                    None => {
                        return Err(lines.bad_header(
                            ply,
                            "an `element` before its properties",
                            &tokens,
                        ))
                    }
                }
            }
            _ => {
                return Err(lines.bad_header(
                    ply,
                    "`element`, `property`, `comment` or `end_header`",
                    &tokens,
                ))
            }
        }
    }
}

fn parse_ply(lines: &mut DataLines) -> Result<MeshData, MeshIoError> {
    let elements = parse_ply_header(lines)?;
    let find = |name: &str| elements.iter().find(|e| e.name == name);
    let missing = |what: &str| MeshIoError::BadHeader {
        path: lines.path.to_path_buf(),
        line: lines.line,
        format: MeshFormat::Ply,
        expected: what.to_string(),
        found: "end_header".into(),
    };
    let vertex_element = find("vertex").ok_or_else(|| missing("an `element vertex`"))?;
    let n_vertices = vertex_element.count;
    let mut coordinate_slots = [0usize; 3];
    for (slot, axis) in coordinate_slots.iter_mut().zip(["x", "y", "z"]) {
        *slot = vertex_element
            .properties
            .iter()
            .position(|p| p.name == axis && !p.is_list)
            .ok_or_else(|| missing("scalar properties x, y and z of the vertices"))?;
    }
    let face_element = find("face").ok_or_else(|| missing("an `element face`"))?;
    let index_slot = face_element
        .properties
        .iter()
        .position(|p| p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index"))
        .ok_or_else(|| missing("a `property list ... vertex_indices` of the faces"))?;
    let solid_slot = face_element
        .properties
        .iter()
        .position(|p| !p.is_list && p.name == "solid");

    let mut vertices = Vec::with_capacity(capacity_for(n_vertices));
    let mut faces = Vec::with_capacity(capacity_for(face_element.count));
    let mut labels = solid_slot.map(|_| Vec::with_capacity(capacity_for(face_element.count)));
    for element in &elements {
        for item in 0..element.count {
            let tokens =
                lines.expect_tokens(|| format!("{} {item} of {}", element.name, element.count))?;
            let slots = split_ply_record(lines, element, item, &tokens)?;
            if element.name == "vertex" {
                let xyz = coordinate_slots.map(|s| tokens[slots[s].clone()][0]);
                vertices.push(lines.position(&xyz)?);
            } else if element.name == "face" {
                let list = &tokens[slots[index_slot].clone()];
                faces.push(lines.triangle(item, list, n_vertices)?);
                if let (Some(slot), Some(labels)) = (solid_slot, labels.as_mut()) {
                    let token = tokens[slots[slot].clone()][0];
                    labels.push(match token {
                        "0" => false,
                        "1" => true,
                        _ => {
                            return Err(MeshIoError::BadSolidLabel {
                                path: lines.path.to_path_buf(),
                                line: lines.line,
                                face: item,
                                token: token.to_string(),
                            })
                        }
                    });
                }
            }
        }
    }
    lines.expect_end()?;
    Ok((vertices, faces, labels))
}

/// Token ranges of each property of one element record (a list's range includes its
/// length token). Fails if the line has too few or too many tokens.
fn split_ply_record(
    lines: &DataLines,
    element: &PlyElement,
    item: usize,
    tokens: &[&str],
) -> Result<Vec<std::ops::Range<usize>>, MeshIoError> {
    let item_name = || format!("{} {item}", element.name);
    let mut slots = Vec::with_capacity(element.properties.len());
    let mut at = 0usize;
    for property in &element.properties {
        let len = if property.is_list {
            let Some(count) = tokens.get(at) else {
                return Err(lines.wrong_count(
                    item_name(),
                    "a value for each property",
                    tokens.len(),
                ));
            };
            let n: usize = lines.number(count, "list length (a non-negative integer)")?;
            n.saturating_add(1)
        } else {
            1
        };
        let end = at.saturating_add(len);
        if end > tokens.len() {
            return Err(lines.wrong_count(item_name(), format!("at least {end}"), tokens.len()));
        }
        slots.push(at..end);
        at = end;
    }
    if at != tokens.len() {
        return Err(lines.wrong_count(item_name(), at.to_string(), tokens.len()));
    }
    Ok(slots)
}
