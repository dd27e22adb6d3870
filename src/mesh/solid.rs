//! The solid domain: which elements are solid, its boundary loop, and its flat,
//! stress-free reference configuration (the paper's "isoperimetric" start).
//!
//! The solid is the polar cap around +z of area fraction Φ on a control mesh of the
//! unit sphere: a spherical cap of polar angle θ_c has area 2π(1 − cos θ_c), a
//! fraction (1 − cos θ_c)/2 of the sphere, so cos θ_c = 1 − 2Φ. A face is solid when
//! its centroid direction lies inside the cap.
//!
//! Two departures from that bare rule, both needed for a usable mesh:
//! - Faces with two or three edges on the labelled boundary are relabelled (fluid
//!   notches filled, then solid ears removed). All corners of such a face are boundary
//!   vertices, so once the boundary is put on a circle a notch turns inside out and an
//!   ear becomes a sliver.
//! - Moving the boundary-loop vertices onto the circle θ = θ_c (radially, keeping their
//!   azimuth) squashes the triangles whose third corner lies near the circle: without
//!   more, the smallest angle fell to about 10° at level 5. So the boundary vertices
//!   are then slid along the circle towards even spacing and the two rings of vertices
//!   on either side are relaxed on the sphere (umbrella smoothing), which keeps every
//!   angle above 20° for levels 3-6 and Φ in 0.01..0.3.
//!
//! The solid must be a topological disc (the model's domain); this is checked rather
//! than assumed, since on a coarse mesh a small Φ labels too few faces to carry any
//! interior control point.
//!
//! Finally every control point that influences the Loop limit surface over a solid
//! element (the vertices of all faces sharing a vertex with a solid face: the solid
//! vertices and their one-rings, N + 6 points for an element with a valence-N corner)
//! is put on the cap's plane z = cos θ_c. The Loop limit surface of a planar control
//! net is planar, so the solid's limit surface is exactly flat; that net is both the
//! initial shape and the solid's reference (unstrained) configuration. The default
//! projection is conformal ([`ReferenceProjection::Conformal`]): the paper projects
//! along z, which gives the same flat disc (the continuum reference is identical) but
//! compresses the rim elements radially by cos θ (angles down to about 9° at Φ = 0.3),
//! degrading the membrane discretization exactly where the solid meets the fluid; the
//! conformal map keeps every angle above 22.7° (meshes/README.md). Either way the flat disc has radius
//! sin θ_c and area 4πΦ(1 − Φ), smaller than the cap's 4πΦ: the reference area A_s0
//! must be measured on the reference, not taken as 4πΦ.

use super::{MeshError, TriMesh};
use nalgebra::Vector3;
use std::collections::{HashMap, HashSet};

/// How far (relative) a control-mesh vertex may lie off the unit sphere: the cap
/// labelling and alignment assume a sphere, so a mesh of another size or shape is
/// refused instead of silently given a meaningless cap.
pub const UNIT_SPHERE_TOLERANCE: f64 = 0.05;

/// Why a solid domain could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolidError {
    #[error("solid_fraction = {value} is outside the allowed range (0, 0.5)")]
    SolidFractionOutOfRange { value: f64 },
    #[error("vertex {vertex} is at radius {radius}; the solid cap needs a control mesh of the unit sphere (radius 1 ± {UNIT_SPHERE_TOLERANCE})")]
    NotOnUnitSphere { vertex: usize, radius: f64 },
    #[error("solid_fraction = {solid_fraction} labels only {n_solid_faces} faces of this mesh, with no interior vertex: use solid_fraction in ({min_solid_fraction}, 0.5) on this mesh, or refine the mesh")]
    TooFewSolidFaces {
        solid_fraction: f64,
        n_solid_faces: usize,
        min_solid_fraction: f64,
    },
    #[error(
        "the solid faces form {components} separate patches; the solid domain must be one disc"
    )]
    NotConnected { components: usize },
    #[error("the solid domain is pinched at vertex {vertex} (its boundary passes through it twice); it must be a disc")]
    PinchedBoundary { vertex: u32 },
    #[error("the solid domain has Euler characteristic {chi} and {boundary_loops} boundary loops; a disc has 1 and 1")]
    NotADisc { chi: i64, boundary_loops: usize },
    #[error("aligning the solid boundary or flattening its reference inverts face {face}")]
    InvertedFace { face: usize },
    #[error("the initial shape is not a valid mesh: {0}")]
    InvalidMesh(#[from] MeshError),
    #[error(
        "the solid labels number {labels}, but the mesh has {faces} faces (one label per face)"
    )]
    LabelCount { labels: usize, faces: usize },
    #[error("the solid labels leave no vertex inside the solid (every solid vertex is on its rim); a solid domain needs interior control points")]
    NoInteriorVertex,
    #[error("solid_fraction = {given} does not match the composite net, which was made for solid_fraction = {net} (its solid rim lies on that cap's circle): give solid_fraction = {net}, or generate a net for {given}")]
    FractionMismatch { given: f64, net: f64 },
    #[error("rim vertex {vertex} of the labelled solid is at height z = {height} and radius {radius}, not on the circle z = {expected} of the unit sphere: the net's rim must lie on the cap's circle")]
    RimOffCapCircle {
        vertex: u32,
        height: f64,
        radius: f64,
        expected: f64,
    },
}

/// How far a rim vertex of a labelled net may lie from the cap's circle: the rim is
/// written at the circle to the last bits, so anything more is a different cap.
pub const RIM_CIRCLE_TOLERANCE: f64 = 1e-9;

/// The area fraction Φ' of the spherical cap cut for a solid fraction Φ, Φ' = Φ/(1 − Φ):
/// its flattened disc beside the remaining fluid has the area ratio Φ (derivation in
/// [`crate::model::vesicle`]). A composite net puts its rim on the circle of this cap.
pub fn cap_fraction_of(solid_fraction: f64) -> f64 {
    solid_fraction / (1.0 - solid_fraction)
}

/// The inverse of [`cap_fraction_of`]: Φ = Φ'/(1 + Φ').
pub fn solid_fraction_of_cap(cap_fraction: f64) -> f64 {
    cap_fraction / (1.0 + cap_fraction)
}

impl TriMesh {
    /// Attaches solid labels (one per face) to the net, checking that the solid faces
    /// form one disc with at least one interior vertex and a simple boundary loop.
    pub fn with_solid_labels(mut self, labels: Vec<bool>) -> Result<TriMesh, SolidError> {
        if labels.len() != self.n_faces() {
            return Err(SolidError::LabelCount {
                labels: labels.len(),
                faces: self.n_faces(),
            });
        }
        let rim = disc_boundary(&self, &labels)?;
        if vertices_of_faces(&self, &labels).len() <= rim.len() {
            return Err(SolidError::NoInteriorVertex);
        }
        self.solid_labels = Some(labels);
        Ok(self)
    }

    /// The rim of the labelled solid (as [`SolidDomain::boundary_vertices`]), if any.
    pub fn solid_rim(&self) -> Option<Vec<u32>> {
        let labels = self.solid_labels()?;
        disc_boundary(self, labels).ok()
    }

    /// The cap fraction Φ' whose circle carries the labelled solid's rim
    /// ((1 − z)/2 at the rim's mean height), if the net is labelled.
    pub fn rim_cap_fraction(&self) -> Option<f64> {
        let rim = self.solid_rim()?;
        let mean_height = rim
            .iter()
            .map(|&v| self.vertices[v as usize].z)
            .sum::<f64>()
            / rim.len() as f64;
        Some((1.0 - mean_height) / 2.0)
    }
}

/// The solid domain on a control mesh and its flat reference configuration.
#[derive(Clone, Debug)]
pub struct SolidDomain {
    /// The requested solid area fraction Φ (the labelled faces only approximate it).
    pub solid_fraction_target: f64,
    /// Polar angle θ_c of the cap, cos θ_c = 1 − 2Φ.
    pub cap_angle: f64,
    /// Per face of the control mesh: does it belong to the solid?
    pub face_is_solid: Vec<bool>,
    /// The vertices shared by solid and fluid faces, in order along the boundary,
    /// counter-clockwise around +z (the solid on the left, seen from outside).
    pub boundary_vertices: Vec<u32>,
    /// The stress-free reference positions of all control points (flattened near the
    /// solid, elsewhere the initial positions). Fixed while the shape moves.
    pub reference_vertices: Vec<Vector3<f64>>,
}

impl SolidDomain {
    pub fn n_solid_faces(&self) -> usize {
        self.face_is_solid.iter().filter(|&&s| s).count()
    }

    /// Whether `face` is solid (false for an index beyond the mesh).
    pub fn is_solid(&self, face: usize) -> bool {
        self.face_is_solid.get(face).copied().unwrap_or(false)
    }

    /// The vertices of solid faces of `mesh` (the mesh the domain was built on), sorted.
    pub fn solid_vertices(&self, mesh: &TriMesh) -> Vec<u32> {
        vertices_of_faces(mesh, &self.face_is_solid)
    }

    /// Height of the cap's plane, cos θ_c = 1 − 2Φ, where the reference lies (exactly
    /// the z of every flattened control point).
    pub fn reference_plane_height(&self) -> f64 {
        1.0 - 2.0 * self.solid_fraction_target
    }
}

/// How many rings of vertices on each side of the solid boundary are relaxed after
/// the boundary is moved onto the circle, and how many relaxation sweeps are made.
const RELAXED_RINGS: usize = 2;
const RELAXATION_SWEEPS: usize = 20;

/// The control mesh with its solid cap labelled and its boundary aligned with the
/// circle θ = θ_c; still a mesh of the unit sphere (the curved-cap start).
#[derive(Clone, Debug)]
pub struct CapAlignment {
    /// All vertices on the unit sphere, the boundary loop on the circle θ = θ_c.
    pub aligned: TriMesh,
    /// Polar angle θ_c of the cap, cos θ_c = 1 − 2Φ.
    pub cap_angle: f64,
    pub face_is_solid: Vec<bool>,
    /// As [`SolidDomain::boundary_vertices`].
    pub boundary_vertices: Vec<u32>,
}

/// Labels the polar cap of area fraction `solid_fraction` (0 < Φ < 0.5) on a control
/// mesh of the unit sphere and aligns its boundary with the circle θ = θ_c (see the
/// module doc); the vertices near the boundary are relaxed on the sphere to keep the
/// triangles well shaped.
pub fn align_cap(mesh: &TriMesh, solid_fraction: f64) -> Result<CapAlignment, SolidError> {
    // Written so that NaN fails too.
    if !(solid_fraction > 0.0 && solid_fraction < 0.5) {
        return Err(SolidError::SolidFractionOutOfRange {
            value: solid_fraction,
        });
    }
    if let Some((vertex, radius)) = mesh
        .vertices
        .iter()
        .map(|v| v.norm())
        .enumerate()
        .find(|&(_, r)| (r - 1.0).abs() > UNIT_SPHERE_TOLERANCE)
    {
        return Err(SolidError::NotOnUnitSphere { vertex, radius });
    }

    if let Some(labels) = mesh.solid_labels() {
        return align_labelled(mesh, labels, solid_fraction);
    }
    let cap_height = 1.0 - 2.0 * solid_fraction;
    let cap_angle = cap_height.acos();
    let face_fraction: Vec<f64> = (0..mesh.n_faces())
        .map(|f| cap_fraction_of_face(mesh, f))
        .collect();
    let mut face_is_solid: Vec<bool> = face_fraction
        .iter()
        .map(|&phi| phi < solid_fraction)
        .collect();
    smooth_boundary(mesh, &mut face_is_solid);

    // A vertex is interior to the raw labelling once Φ exceeds the cap fraction of all
    // its faces; the smallest such Φ over the mesh is a usable solid fraction.
    let mut vertex_fraction = vec![0.0f64; mesh.n_vertices()];
    for (face, &phi) in mesh.faces.iter().zip(&face_fraction) {
        for &v in face {
            vertex_fraction[v as usize] = vertex_fraction[v as usize].max(phi);
        }
    }
    let has_interior_vertex = {
        let mut touches_fluid = vec![false; mesh.n_vertices()];
        for (face, &solid) in mesh.faces.iter().zip(&face_is_solid) {
            for &v in face {
                touches_fluid[v as usize] |= !solid;
            }
        }
        touches_fluid.iter().any(|&t| !t)
    };
    if !has_interior_vertex {
        return Err(SolidError::TooFewSolidFaces {
            solid_fraction,
            n_solid_faces: face_is_solid.iter().filter(|&&s| s).count(),
            min_solid_fraction: vertex_fraction
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
        });
    }

    let boundary_vertices = disc_boundary(mesh, &face_is_solid)?;

    let mut positions = mesh.vertices.clone();
    let circle_radius = cap_angle.sin();
    for &v in &boundary_vertices {
        // A boundary vertex on the axis has no azimuth; any choice is as good, and a
        // resulting fold is caught below.
        let p = positions[v as usize];
        positions[v as usize] =
            on_cap_circle(p, cap_height).unwrap_or(Vector3::new(circle_radius, 0.0, cap_height));
    }
    relax_near_boundary(
        mesh,
        &face_is_solid,
        &boundary_vertices,
        cap_height,
        &mut positions,
    );
    check_not_inverted(mesh, &positions)?;

    Ok(CapAlignment {
        aligned: TriMesh::new(positions, mesh.faces.clone())?,
        cap_angle,
        face_is_solid,
        boundary_vertices,
    })
}

/// The cap of a net that carries its solid labels (a composite net): the labels are
/// kept as they are and the rim must already lie on the circle θ = θ_c (to
/// [`RIM_CIRCLE_TOLERANCE`]); it is put exactly on the cap's plane, and nothing is
/// relaxed (the net was made for this cap).
fn align_labelled(
    mesh: &TriMesh,
    labels: &[bool],
    cap_fraction: f64,
) -> Result<CapAlignment, SolidError> {
    let cap_height = 1.0 - 2.0 * cap_fraction;
    let boundary_vertices = disc_boundary(mesh, labels)?;
    let mut positions = mesh.vertices.clone();
    for &v in &boundary_vertices {
        let p = &mut positions[v as usize];
        let radius = p.norm();
        if (p.z - cap_height).abs() > RIM_CIRCLE_TOLERANCE
            || (radius - 1.0).abs() > RIM_CIRCLE_TOLERANCE
        {
            return Err(SolidError::RimOffCapCircle {
                vertex: v,
                height: p.z,
                radius,
                expected: cap_height,
            });
        }
        p.z = cap_height;
    }
    check_not_inverted(mesh, &positions)?;
    Ok(CapAlignment {
        aligned: TriMesh::new(positions, mesh.faces.clone())?,
        cap_angle: cap_height.acos(),
        face_is_solid: labels.to_vec(),
        boundary_vertices,
    })
}

/// How the solid's control points are brought onto the cap's plane z = cos θ_c. Both
/// keep the azimuth and map the boundary circle onto itself, so the reference is the
/// same flat disc; they differ in how the control points are spread over it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReferenceProjection {
    /// Straight down along z, keeping x and y (the paper's "projecting down"). Near the
    /// rim it compresses the elements radially by cos θ, down to about 0.4 at Φ = 0.3.
    AlongAxis,
    /// The conformal (stereographic) map of the sphere onto the plane, scaled so the
    /// circle θ_c stays put: radius sin θ_c · tan(θ/2) / tan(θ_c/2). It keeps the
    /// elements' angles and shrinks them isotropically (by cos²(θ_c/2) at the pole).
    /// The default (see the module doc).
    #[default]
    Conformal,
}

/// Labels and aligns the solid cap ([`align_cap`]), then flattens every control point
/// of the solid's elements onto the plane z = cos θ_c with the default (conformal)
/// projection. Returns the initial shape and the domain, whose reference is that same
/// flattened net.
pub fn flat_cap(mesh: &TriMesh, solid_fraction: f64) -> Result<(TriMesh, SolidDomain), SolidError> {
    flat_cap_with(mesh, solid_fraction, ReferenceProjection::default())
}

/// [`flat_cap`] with a choice of projection onto the cap's plane.
pub fn flat_cap_with(
    mesh: &TriMesh,
    solid_fraction: f64,
    projection: ReferenceProjection,
) -> Result<(TriMesh, SolidDomain), SolidError> {
    let cap = align_cap(mesh, solid_fraction)?;
    // Not cos(cap_angle), which can differ in the last bit from the plane of the boundary.
    let cap_height = 1.0 - 2.0 * solid_fraction;
    let rim_radius = cap.cap_angle.sin();
    let half_angle_tan = (cap.cap_angle / 2.0).tan();
    let mut positions = cap.aligned.vertices.clone();
    let on_boundary: HashSet<u32> = cap.boundary_vertices.iter().copied().collect();
    for v in solid_control_points(mesh, &cap.face_is_solid) {
        let p = &mut positions[v as usize];
        // The boundary is on the plane already, exactly on the circle: leave it there.
        if on_boundary.contains(&v) {
            continue;
        }
        if projection == ReferenceProjection::Conformal {
            let r = p.x.hypot(p.y);
            let polar_angle = r.atan2(p.z);
            let radius = rim_radius * (polar_angle / 2.0).tan() / half_angle_tan;
            let scale = if r > 0.0 { radius / r } else { 0.0 };
            p.x *= scale;
            p.y *= scale;
        }
        p.z = cap_height;
    }
    check_not_inverted(mesh, &positions)?;
    let initial = TriMesh::new(positions, mesh.faces.clone())?;
    let domain = SolidDomain {
        solid_fraction_target: solid_fraction,
        cap_angle: cap.cap_angle,
        face_is_solid: cap.face_is_solid,
        boundary_vertices: cap.boundary_vertices,
        reference_vertices: initial.vertices.clone(),
    };
    Ok((initial, domain))
}

/// The point of the circle θ = θ_c (at height `cap_height`) on the unit sphere with
/// the azimuth of `p`; `None` on the axis, where the azimuth is undefined.
fn on_cap_circle(p: Vector3<f64>, cap_height: f64) -> Option<Vector3<f64>> {
    let r = p.x.hypot(p.y);
    let circle_radius = (1.0 - cap_height * cap_height).sqrt();
    (r > 0.0).then(|| Vector3::new(circle_radius * p.x / r, circle_radius * p.y / r, cap_height))
}

/// The aligned and the flattened nets are star-shaped about the centre: a face whose
/// normal points inwards has been folded over.
fn check_not_inverted(mesh: &TriMesh, positions: &[Vector3<f64>]) -> Result<(), SolidError> {
    match mesh.faces.iter().position(|f| {
        let [a, b, c] = f.map(|i| positions[i as usize]);
        (b - a).cross(&(c - a)).dot(&(a + b + c)) <= 0.0
    }) {
        Some(face) => Err(SolidError::InvertedFace { face }),
        None => Ok(()),
    }
}

/// Moving the boundary onto the circle squashes the triangles whose other corner lies
/// close to the circle, and the staircase of mesh edges leaves the boundary vertices
/// unevenly spaced along it. Jacobi sweeps of umbrella (uniform Laplacian) smoothing
/// fix both: each boundary vertex moves to the azimuth midway between its two loop
/// neighbours (staying on the circle), and each vertex within [`RELAXED_RINGS`] rings
/// of the boundary moves to the mean of its one-ring, back on the unit sphere. A move
/// that would carry a vertex across the circle (to the other phase's side) is not made.
/// The sweeps are few (the band is narrow); the point is shape, not convergence.
fn relax_near_boundary(
    mesh: &TriMesh,
    face_is_solid: &[bool],
    boundary: &[u32],
    cap_height: f64,
    positions: &mut [Vector3<f64>],
) {
    let topology = mesh.topology();
    let mut ring_distance = vec![usize::MAX; mesh.n_vertices()];
    let mut front: Vec<u32> = boundary.to_vec();
    for &v in boundary {
        ring_distance[v as usize] = 0;
    }
    let mut band = boundary.to_vec();
    for distance in 1..=RELAXED_RINGS {
        let mut next = Vec::new();
        for &v in &front {
            for &w in topology.one_ring(v) {
                if ring_distance[w as usize] == usize::MAX {
                    ring_distance[w as usize] = distance;
                    next.push(w);
                }
            }
        }
        band.extend_from_slice(&next);
        front = next;
    }
    band.sort_unstable();

    let mut in_solid = vec![false; mesh.n_vertices()];
    for (face, _) in mesh.faces.iter().zip(face_is_solid).filter(|(_, &s)| s) {
        for &v in face {
            in_solid[v as usize] = true;
        }
    }
    // Neighbours along the loop of each boundary vertex.
    let n = boundary.len();
    let loop_neighbours: HashMap<u32, [u32; 2]> = (0..n)
        .map(|k| {
            (
                boundary[k],
                [boundary[(k + n - 1) % n], boundary[(k + 1) % n]],
            )
        })
        .collect();
    for _ in 0..RELAXATION_SWEEPS {
        let moved: Vec<Vector3<f64>> = band
            .iter()
            .map(|&v| {
                let neighbours = match loop_neighbours.get(&v) {
                    Some(along_loop) => &along_loop[..],
                    None => topology.one_ring(v),
                };
                let mean: Vector3<f64> = neighbours.iter().map(|&w| positions[w as usize]).sum();
                mean.normalize()
            })
            .collect();
        for (&v, p) in band.iter().zip(moved) {
            if !p.iter().all(|c| c.is_finite()) {
                continue;
            }
            if ring_distance[v as usize] == 0 {
                // Boundary vertices slide along the circle, towards even spacing.
                if let Some(q) = on_cap_circle(p, cap_height) {
                    positions[v as usize] = q;
                }
            } else if (p.z > cap_height) == in_solid[v as usize] {
                positions[v as usize] = p;
            }
        }
    }
}

/// The cap fraction (1 − cos θ)/2 at the polar angle θ of the face's centroid: the
/// face is inside the cap of fraction Φ when this is below Φ. A face with its centroid
/// at the centre has no direction and is never inside.
fn cap_fraction_of_face(mesh: &TriMesh, face: usize) -> f64 {
    let centroid: Vector3<f64> = mesh.faces[face]
        .iter()
        .map(|&i| mesh.vertices[i as usize])
        .sum();
    let r = centroid.norm();
    if r > 0.0 {
        (1.0 - centroid.z / r) / 2.0
    } else {
        1.0
    }
}

/// Removes the notches and ears of the labelled boundary: faces with two or three
/// edges on it.
///
/// All corners of such a face lie on the boundary loop, so aligning the loop with a
/// circle puts the three corners on it: a fluid notch (a fluid face between two solid
/// neighbours) then turns inside out, a solid ear becomes a sliver. Notches are filled
/// first, then ears removed, each until none is left. Filling a notch can only create
/// notches (its fluid neighbour gains a solid side) and removing an ear only ears, so
/// the two passes end, and neither touches a face around a vertex interior to the solid.
fn smooth_boundary(mesh: &TriMesh, face_is_solid: &mut [bool]) {
    let face_of_edge: HashMap<(u32, u32), usize> = mesh
        .faces
        .iter()
        .enumerate()
        .flat_map(|(f, &[a, b, c])| [((a, b), f), ((b, c), f), ((c, a), f)])
        .collect();
    // The three faces across the edges of each face (the mesh is closed, so they exist).
    let neighbours: Vec<Vec<usize>> = mesh
        .faces
        .iter()
        .map(|&[a, b, c]| {
            [(b, a), (c, b), (a, c)]
                .iter()
                .filter_map(|e| face_of_edge.get(e).copied())
                .collect()
        })
        .collect();
    for label in [true, false] {
        // Faces not labelled `label` with at least two neighbours that are get relabelled.
        let mut changed = true;
        while changed {
            changed = false;
            for f in 0..face_is_solid.len() {
                let agreeing = neighbours[f]
                    .iter()
                    .filter(|&&g| face_is_solid[g] == label)
                    .count();
                if face_is_solid[f] != label && agreeing >= 2 {
                    face_is_solid[f] = label;
                    changed = true;
                }
            }
        }
    }
}

/// The vertices of the marked faces, sorted.
fn vertices_of_faces(mesh: &TriMesh, marked: &[bool]) -> Vec<u32> {
    let mut vertices: Vec<u32> = mesh
        .faces
        .iter()
        .zip(marked)
        .filter(|(_, &m)| m)
        .flat_map(|(f, _)| *f)
        .collect();
    vertices.sort_unstable();
    vertices.dedup();
    vertices
}

/// Every control point of the Loop elements of the solid: the vertices of all faces
/// sharing a vertex with a solid face, i.e. the solid vertices and their one-rings.
pub fn solid_control_points(mesh: &TriMesh, face_is_solid: &[bool]) -> Vec<u32> {
    let topology = mesh.topology();
    let mut points: Vec<u32> = vertices_of_faces(mesh, face_is_solid)
        .into_iter()
        .flat_map(|v| std::iter::once(v).chain(topology.one_ring(v).iter().copied()))
        .collect();
    points.sort_unstable();
    points.dedup();
    points
}

/// Checks that the marked faces form one disc and returns its boundary loop, ordered
/// with the marked faces on the left (counter-clockwise seen from outside), starting at
/// its smallest vertex.
fn disc_boundary(mesh: &TriMesh, marked: &[bool]) -> Result<Vec<u32>, SolidError> {
    let marked_faces: Vec<usize> = (0..mesh.n_faces()).filter(|&f| marked[f]).collect();
    let mut face_of_edge: HashMap<(u32, u32), usize> =
        HashMap::with_capacity(3 * marked_faces.len());
    for &f in &marked_faces {
        let [a, b, c] = mesh.faces[f];
        for edge in [(a, b), (b, c), (c, a)] {
            face_of_edge.insert(edge, f);
        }
    }

    // Connected through shared edges (a shared vertex alone does not join patches).
    let mut seen: HashSet<usize> = HashSet::with_capacity(marked_faces.len());
    let mut components = 0;
    for &start in &marked_faces {
        if !seen.insert(start) {
            continue;
        }
        components += 1;
        let mut stack = vec![start];
        while let Some(f) = stack.pop() {
            let [a, b, c] = mesh.faces[f];
            for (p, q) in [(a, b), (b, c), (c, a)] {
                if let Some(&g) = face_of_edge.get(&(q, p)) {
                    if seen.insert(g) {
                        stack.push(g);
                    }
                }
            }
        }
    }
    if components != 1 {
        return Err(SolidError::NotConnected { components });
    }

    // Boundary edges: marked on the left, unmarked on the right. A disc's boundary
    // leaves each of its vertices exactly once.
    let mut next: HashMap<u32, u32> = HashMap::new();
    let mut boundary_edges: Vec<(u32, u32)> = face_of_edge
        .keys()
        .filter(|&&(a, b)| !face_of_edge.contains_key(&(b, a)))
        .copied()
        .collect();
    boundary_edges.sort_unstable();
    for &(a, b) in &boundary_edges {
        if next.insert(a, b).is_some() {
            return Err(SolidError::PinchedBoundary { vertex: a });
        }
    }

    // Each interior edge is seen from both sides, each boundary edge from one.
    let n_vertices = vertices_of_faces(mesh, marked).len() as i64;
    let n_edges = (3 * marked_faces.len() + boundary_edges.len()) as i64 / 2;
    let chi = n_vertices - n_edges + marked_faces.len() as i64;
    let loops = boundary_loops(&boundary_edges, &next);
    if chi != 1 || loops.len() != 1 {
        return Err(SolidError::NotADisc {
            chi,
            boundary_loops: loops.len(),
        });
    }
    Ok(loops.into_iter().next().unwrap_or_default())
}

/// The closed loops formed by the boundary edges (`next` maps each edge's start to its
/// end), each starting at its smallest vertex.
fn boundary_loops(edges: &[(u32, u32)], next: &HashMap<u32, u32>) -> Vec<Vec<u32>> {
    let mut visited: HashSet<u32> = HashSet::with_capacity(edges.len());
    let mut loops = Vec::new();
    // `edges` is sorted, so each loop is entered at its smallest vertex.
    for &(start, _) in edges {
        if visited.contains(&start) {
            continue;
        }
        let mut lp = Vec::new();
        let mut v = start;
        // On a closed manifold `next` is a permutation; the bound only guards the walk.
        while visited.insert(v) && lp.len() < edges.len() {
            lp.push(v);
            match next.get(&v) {
                Some(&w) => v = w,
                None => break,
            }
        }
        loops.push(lp);
    }
    loops
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere::icosphere;

    /// The faces around vertex `v`, as a marking.
    fn fan(mesh: &TriMesh, v: u32) -> Vec<bool> {
        mesh.faces.iter().map(|f| f.contains(&v)).collect()
    }

    fn regular_vertex(mesh: &TriMesh) -> u32 {
        // Vertex 12 is the first midpoint: valence 6, far enough from the corners at level 3.
        assert_eq!(mesh.topology().valence(12), 6);
        12
    }

    #[test]
    fn a_fan_is_a_disc_with_its_ring_as_boundary() {
        let mesh = icosphere(3).unwrap();
        let v = regular_vertex(&mesh);
        let boundary = disc_boundary(&mesh, &fan(&mesh, v)).unwrap();
        let ring = mesh.topology().one_ring(v);
        // Same cyclic sequence as the counter-clockwise one-ring.
        let shift = ring.iter().position(|&w| w == boundary[0]).unwrap();
        let rotated: Vec<u32> = ring
            .iter()
            .cycle()
            .skip(shift)
            .take(ring.len())
            .copied()
            .collect();
        assert_eq!(boundary, rotated);
    }

    #[test]
    fn two_patches_are_not_connected() {
        let mesh = icosphere(3).unwrap();
        let (a, b) = (fan(&mesh, 0), fan(&mesh, 11));
        let both: Vec<bool> = a.iter().zip(&b).map(|(x, y)| *x || *y).collect();
        assert_eq!(
            disc_boundary(&mesh, &both),
            Err(SolidError::NotConnected { components: 2 })
        );
    }

    #[test]
    fn an_annulus_is_not_a_disc() {
        let mesh = icosphere(3).unwrap();
        let v = regular_vertex(&mesh);
        let inner = fan(&mesh, v);
        let ring = mesh.topology().one_ring(v);
        let annulus: Vec<bool> = mesh
            .faces
            .iter()
            .zip(&inner)
            .map(|(f, &i)| !i && f.iter().any(|w| ring.contains(w)))
            .collect();
        assert_eq!(
            disc_boundary(&mesh, &annulus),
            Err(SolidError::NotADisc {
                chi: 0,
                boundary_loops: 2
            })
        );
    }

    #[test]
    fn a_domain_touching_itself_at_a_vertex_is_pinched() {
        // Remove from the sphere the fans of two vertices u, w opposite each other on
        // the ring of m: the holes touch only at m, where the boundary passes twice.
        let mesh = icosphere(3).unwrap();
        let m = regular_vertex(&mesh);
        let ring = mesh.topology().one_ring(m);
        let (u, w) = (ring[0], ring[3]);
        let marked: Vec<bool> = mesh
            .faces
            .iter()
            .map(|f| !f.contains(&u) && !f.contains(&w))
            .collect();
        assert_eq!(
            disc_boundary(&mesh, &marked),
            Err(SolidError::PinchedBoundary { vertex: m })
        );
    }
}
