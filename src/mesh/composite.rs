//! Problem-fitted composite control nets: a triangulation of the unit sphere made for
//! one solid fraction Φ, whose solid cap around +z has its rim exactly on the cap's
//! circle, with N rim vertices evenly spaced along it, elements of the rim's size inside
//! the solid and in a band around the rim, and a spacing growing geometrically (ratio
//! at most the grading G between neighbouring rings) to a coarse spacing H in the far
//! fluid. The net carries its solid labels ([`TriMesh::with_solid_labels`]); the
//! flat-cap construction ([`crate::mesh::flat_cap`]) then keeps them and its rim.
//!
//! Layout. The cap is the one of area fraction Φ' = Φ/(1 − Φ)
//! ([`super::solid::cap_fraction_of`]), polar angle θ_c with cos θ_c = 1 − 2Φ', rim
//! radius W = sin θ_c (the radius of the flat reference disc), rim spacing
//! h = 2πW/N along the circle. Points lie on rings of constant polar angle θ_k: ring k
//! carries n_k = round(2π sin θ_k / s_k) points of spacing s_k, rings are
//! (√3/2)·(s_k + s_{k+1})/2 apart (the height of equilateral triangles). Inside the
//! cap s = h; the innermost ring, at θ = h, has 6 points around one centre point
//! (valence 6, not a valence-5 pole). Outside, [`BAND_RINGS`] rings keep s = h, then
//! s_{k+1} = min(G s_k, H); the fluid rings are stretched slightly so the last one sits
//! at distance s from the south pole, which closes the net.
//!
//! The rim and the two rings next to it, one on each side, form a regular strip: both
//! rings have N points at the rim's azimuths shifted by half a step, without jitter,
//! and no edge at the rim is flipped, so every rim vertex has valence 6 and a one-ring
//! mirror-symmetric across the rim. The limit rim depends on these three rings only (a
//! Loop basis function vanishes on the boundary of its vertex's two-ring); the outer
//! ring's radius is chosen so that the Loop limit of every rim vertex of the conformally
//! flattened reference lies exactly on the circle ([`mirrored_ring_angle`]), and between
//! the vertices the limit rim of this regular strip departs from the circle by O(h²).
//! With an irregular one-ring the in/out imbalance of the limit mask moves it by O(h). Every other ring gets a random phase
//! and each of its points a jitter of [`JITTER`]·s in both directions (seeded): no
//! rotation about the axis maps the net onto itself, and nothing beyond the rim strip
//! (whose N-fold symmetry is the rim's own) marks one azimuth.
//!
//! Triangulation. Neighbouring rings are stitched into a strip (at each step the
//! shorter of the two possible new edges), the centre and south pole close the ends
//! as fans; the rim's edges are then edges of the net by construction. Edges are then
//! flipped to the Delaunay condition of their two triangles (opposite angles summing
//! to at most π) except those at the rim, and except where a flip would bring a valence
//! below [`MIN_VALENCE`] or join two rim vertices across the solid; then a few damped
//! umbrella-smoothing sweeps on the sphere (the rim strip fixed, no vertex crossing the rim)
//! and a second flipping pass. A face is solid when its centroid lies above the
//! rim's plane.
//!
//! Bad input is refused before anything is built, naming the field: Φ outside
//! (0, 1/3), N below [`MIN_RIM_VERTICES`] or asking for more than [`MAX_VERTICES`]
//! vertices with the spacings given, H outside [h, [`MAX_FLUID_SPACING`]], G outside
//! [`GRADING_RANGE`].

use super::quality::MeshQuality;
use super::solid::cap_fraction_of;
use super::{MeshError, SolidError, TriMesh};
use crate::numerics::random::SplitMix;
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;

/// Fewest rim vertices accepted: below, the solid has one ring or none inside.
pub const MIN_RIM_VERTICES: usize = 12;
/// Most vertices a net may have (an absurd N for the spacing is refused, not built).
pub const MAX_VERTICES: usize = 2_000_000;
/// Coarsest far-fluid spacing on the unit sphere: a sphere needs a few dozen vertices
/// at least for its Loop surface to be a sphere at all.
pub const MAX_FLUID_SPACING: f64 = 0.5;
/// Allowed spacing ratios between neighbouring rings.
pub const GRADING_RANGE: (f64, f64) = (1.05, 1.5);
/// The default grading G.
pub const DEFAULT_GRADING: f64 = 1.2;
/// The default far-fluid spacing, in rim spacings (capped at [`DEFAULT_FLUID_SPACING_MAX`]):
/// refining N refines the fluid too.
pub const DEFAULT_FLUID_SPACING_RATIO: f64 = 3.0;
pub const DEFAULT_FLUID_SPACING_MAX: f64 = 0.25;
/// Rings of rim spacing outside the rim before the spacing grows.
pub const BAND_RINGS: usize = 4;
/// Jitter of each non-rim point, in local spacings (each direction uniform in ±JITTER/2).
pub const JITTER: f64 = 0.15;
/// No flip may leave a vertex with fewer neighbours.
pub const MIN_VALENCE: usize = 4;
const SMOOTHING_SWEEPS: usize = 3;
const SMOOTHING_STEP: f64 = 0.5;

/// What to build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompositeNetSpec {
    /// Φ = A_s0/A, in (0, 1/3).
    pub solid_fraction: f64,
    /// N, the number of vertices on the solid's rim.
    pub rim_vertices: usize,
    /// H, the far-fluid spacing on the unit sphere; `None`: [`DEFAULT_FLUID_SPACING_RATIO`]·h.
    pub fluid_spacing: Option<f64>,
    /// G, the largest spacing ratio between neighbouring rings.
    pub grading: f64,
    /// Seed of the ring phases and the jitter.
    pub seed: u64,
    /// A rotation of the whole net about the solid's axis, in radians.
    pub rotation: f64,
}

impl CompositeNetSpec {
    pub fn new(solid_fraction: f64, rim_vertices: usize) -> Self {
        CompositeNetSpec {
            solid_fraction,
            rim_vertices,
            fluid_spacing: None,
            grading: DEFAULT_GRADING,
            seed: 1,
            rotation: 0.0,
        }
    }
}

/// Why a composite net cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompositeNetError {
    #[error("solid_fraction = {value} is outside the allowed range (0, 1/3)")]
    SolidFraction { value: f64 },
    #[error("rim_vertices = {value} is too few: the allowed range is {MIN_RIM_VERTICES} or more")]
    TooFewRimVertices { value: usize },
    #[error("rim_vertices = {value} asks for about {estimated} vertices with fluid_spacing = {fluid_spacing}; at most {MAX_VERTICES} are allowed: use fewer rim vertices or a coarser fluid_spacing")]
    TooManyVertices {
        value: usize,
        estimated: usize,
        fluid_spacing: f64,
    },
    #[error("fluid_spacing = {value} cannot be met: the allowed range is [{min}, {MAX_FLUID_SPACING}] (from the rim spacing 2πW/N of these rim_vertices to the coarsest that still makes a sphere)")]
    FluidSpacing { value: f64, min: f64 },
    #[error(
        "grading = {value} is outside the allowed range [{}, {}]",
        GRADING_RANGE.0,
        GRADING_RANGE.1
    )]
    Grading { value: f64 },
    #[error("rotation = {value} is not a finite angle")]
    Rotation { value: f64 },
    #[error("the generated net is invalid (a bug): {0}")]
    Mesh(#[from] MeshError),
    #[error("the generated solid labels are invalid (a bug): {0}")]
    Solid(#[from] SolidError),
    #[error("the generated net folds over at face {face} (a bug)")]
    Inverted { face: usize },
}

/// Figures of a built net (lengths on the unit sphere; W is the rim radius sin θ_c).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CompositeNetStats {
    pub solid_fraction: f64,
    pub cap_fraction: f64,
    pub vertices: usize,
    pub faces: usize,
    pub solid_faces: usize,
    pub solid_vertices: usize,
    pub rim_vertices: usize,
    /// Vertices of valence other than 6.
    pub irregular_vertices: usize,
    pub min_valence: usize,
    pub max_valence: usize,
    pub min_angle_deg: f64,
    pub max_angle_deg: f64,
    /// Chord between neighbouring rim vertices, 2W sin(π/N).
    pub rim_spacing: f64,
    /// W = sin θ_c.
    pub rim_radius: f64,
    #[serde(rename = "rim_spacing_over_W")]
    pub rim_spacing_over_w: f64,
    pub fluid_spacing: f64,
    pub grading: f64,
    /// Largest ratio of the sizes (square roots of the areas) of two faces sharing an edge.
    pub max_neighbour_size_ratio: f64,
    /// The wrinkle-number limit at the rim, two vertices per wave: m(W)/√Φ = N/(2√Φ).
    pub max_wrinkles_at_rim_over_sqrt_phi: f64,
    /// Its radial average over r in [W/2, W] with m(r) ∝ (r/W)^{3/2}, as the paper's
    /// appendix on mesh resolution does: ⟨m⟩/√Φ = 0.659 m(W)/√Φ.
    pub mean_wrinkles_over_sqrt_phi: f64,
}

/// A composite net and its figures.
#[derive(Clone, Debug)]
pub struct CompositeNet {
    /// The labelled net on the unit sphere (the rim on the cap's circle).
    pub mesh: TriMesh,
    pub stats: CompositeNetStats,
}

/// One ring of points at polar angle `theta`, `count` points of spacing `spacing`.
#[derive(Clone, Copy, Debug)]
struct Ring {
    theta: f64,
    count: usize,
    spacing: f64,
    is_rim: bool,
    /// The rings next to the rim: N points each, at the rim's azimuths shifted by half
    /// a step, without jitter (module doc).
    matched: bool,
}

/// The checked inputs and the derived lengths.
struct Layout {
    cap_height: f64,
    cap_angle: f64,
    rim_spacing: f64,
    fluid_spacing: f64,
    rings: Vec<Ring>,
}

fn layout(spec: &CompositeNetSpec) -> Result<Layout, CompositeNetError> {
    let phi = spec.solid_fraction;
    if !(phi > 0.0 && phi < 1.0 / 3.0) {
        return Err(CompositeNetError::SolidFraction { value: phi });
    }
    let n = spec.rim_vertices;
    if n < MIN_RIM_VERTICES {
        return Err(CompositeNetError::TooFewRimVertices { value: n });
    }
    let g = spec.grading;
    if !(g >= GRADING_RANGE.0 && g <= GRADING_RANGE.1) {
        return Err(CompositeNetError::Grading { value: g });
    }
    if !spec.rotation.is_finite() {
        return Err(CompositeNetError::Rotation {
            value: spec.rotation,
        });
    }
    let cap_height = 1.0 - 2.0 * cap_fraction_of(phi);
    let cap_angle = cap_height.acos();
    let h = 2.0 * PI * cap_angle.sin() / n as f64;
    let fluid_spacing = spec.fluid_spacing.unwrap_or(
        (DEFAULT_FLUID_SPACING_RATIO * h)
            .min(DEFAULT_FLUID_SPACING_MAX)
            .max(h),
    );
    if !(fluid_spacing >= h && fluid_spacing <= MAX_FLUID_SPACING) {
        return Err(CompositeNetError::FluidSpacing {
            value: fluid_spacing,
            min: h,
        });
    }
    // Refuse an absurd request before laying out rings: the solid and its band at
    // spacing h, the rest at H at least (equilateral triangles: 2/(√3 s²) vertices per area).
    let density = |s: f64| 2.0 / (3f64.sqrt() * s * s);
    let fine_area = 2.0 * PI * (1.0 - (cap_angle + BAND_RINGS as f64 * h).min(PI).cos());
    let estimate =
        fine_area * density(h) + (4.0 * PI - fine_area).max(0.0) * density(fluid_spacing);
    if !estimate.is_finite() || estimate > MAX_VERTICES as f64 {
        return Err(CompositeNetError::TooManyVertices {
            value: n,
            estimated: estimate.min(1e18) as usize,
            fluid_spacing,
        });
    }
    let rings = rings(cap_angle, n, h, fluid_spacing, g);
    Ok(Layout {
        cap_height,
        cap_angle,
        rim_spacing: h,
        fluid_spacing,
        rings,
    })
}

/// The rings from the centre's first ring to the last before the south pole (module doc).
fn rings(cap_angle: f64, n: usize, h: f64, big_h: f64, grading: f64) -> Vec<Ring> {
    let row = |s: f64, t: f64| 0.5 * 3f64.sqrt() * (s + t) / 2.0;
    let ring = |theta: f64, spacing: f64| Ring {
        theta,
        count: ((2.0 * PI * theta.sin() / spacing).round() as usize).max(3),
        spacing,
        is_rim: false,
        matched: false,
    };
    // Inside: the first ring at θ = h, then evenly up to the rim.
    let mut rings = Vec::new();
    // At least two rings inside: the one next to the rim has N points (the rim strip),
    // too many to close around the centre point.
    let first = h.min(0.5 * cap_angle);
    let gaps = (((cap_angle - first) / row(h, h)).round() as usize).max(2);
    for j in 0..gaps {
        rings.push(ring(
            first + (cap_angle - first) * j as f64 / gaps as f64,
            h,
        ));
    }
    if let Some(last) = rings.last_mut() {
        last.count = n;
        last.matched = true;
    }
    rings.push(Ring {
        theta: cap_angle,
        count: n,
        spacing: h,
        is_rim: true,
        matched: false,
    });
    // Outside: the band at h, then graded, until the next ring would come within its
    // spacing of the south pole.
    let mut fluid = Vec::new();
    let (mut theta, mut s) = (cap_angle, h);
    for k in 0.. {
        let next = if k < BAND_RINGS {
            h
        } else {
            (s * grading).min(big_h)
        };
        let at = theta + row(s, next);
        if PI - at < next {
            break;
        }
        fluid.push((at, next));
        theta = at;
        s = next;
    }
    // Stretch the fluid rings so the last sits at its spacing from the pole.
    if let Some(&(last, spacing)) = fluid.last() {
        let stretch = (PI - spacing - cap_angle) / (last - cap_angle);
        for (k, (at, spacing)) in fluid.into_iter().enumerate() {
            let mut outer = ring(cap_angle + (at - cap_angle) * stretch, spacing);
            if k == 0 {
                outer.count = n;
                outer.matched = true;
                outer.theta = mirrored_ring_angle(cap_angle, rings[rings.len() - 2].theta, n);
            }
            rings.push(outer);
        }
    }
    rings
}

/// The polar angle of the outer matched ring that puts the Loop limit of every rim
/// vertex of the flat reference exactly on the circle, given the inner ring's angle.
///
/// On the reference (the conformal projection, radius ρ(θ) = W tan(θ/2)/tan(θ_c/2)) a
/// rim vertex at radius W has valence 6: its two rim neighbours at azimuth ±2π/N and
/// radius W, two inner neighbours at ±π/N and ρ_in, two outer at ±π/N and ρ_out. Its
/// limit point is the vertex with weight 1/2 plus each neighbour with 1/12, at radius
/// W + [2W(cos(2π/N) − 1) + 2 cos(π/N)(ρ_in + ρ_out) − 4W]/12, which is W when
/// ρ_in + ρ_out = W (3 − cos(2π/N))/cos(π/N).
fn mirrored_ring_angle(cap_angle: f64, inner: f64, n: usize) -> f64 {
    let w = cap_angle.sin();
    let half = (cap_angle / 2.0).tan();
    let radius = |theta: f64| w * (theta / 2.0).tan() / half;
    let step = PI / n as f64;
    let outer = w * (3.0 - (2.0 * step).cos()) / step.cos() - radius(inner);
    2.0 * (outer * half / w).atan()
}

/// Builds the net (module doc).
pub fn composite_net(spec: &CompositeNetSpec) -> Result<CompositeNet, CompositeNetError> {
    let layout = layout(spec)?;
    let mut rng = SplitMix(spec.seed ^ 0x5DEE_CE66_D1CE_5EED);
    let mut uniform = || 0.5 * (rng.next() + 1.0);
    let on_sphere = |theta: f64, azimuth: f64| {
        Vector3::new(
            theta.sin() * azimuth.cos(),
            theta.sin() * azimuth.sin(),
            theta.cos(),
        )
    };

    let mut points = Vec::new();
    // The centre point, off the axis by the jitter.
    points.push(on_sphere(
        JITTER * layout.rim_spacing * uniform(),
        2.0 * PI * uniform(),
    ));
    let mut ring_members: Vec<Vec<u32>> = Vec::new();
    let mut rim = Vec::new();
    let mut held = HashSet::new();
    let rim_phase = 2.0 * PI * uniform();
    for ring in &layout.rings {
        let phase = 2.0 * PI * uniform();
        let mut members = Vec::with_capacity(ring.count);
        for i in 0..ring.count {
            let step = 2.0 * PI / ring.count as f64;
            let (theta, azimuth) = if ring.is_rim {
                (ring.theta, rim_phase + step * i as f64)
            } else if ring.matched {
                (ring.theta, rim_phase + step * (i as f64 + 0.5))
            } else {
                let along = JITTER * (uniform() - 0.5);
                let across = JITTER * ring.spacing * (uniform() - 0.5);
                (
                    ring.theta + across,
                    phase + 2.0 * PI * (i as f64 + along) / ring.count as f64,
                )
            };
            members.push(points.len() as u32);
            points.push(on_sphere(theta, azimuth));
        }
        if ring.is_rim || ring.matched {
            held.extend(members.iter().copied());
        }
        if ring.is_rim {
            // Exactly on the plane of the cap (the flat cap demands it to the bit).
            for &v in &members {
                points[v as usize].z = layout.cap_height;
            }
            rim = members.clone();
        }
        ring_members.push(members);
    }
    let south = points.len() as u32;
    points.push(on_sphere(
        PI - JITTER * layout.fluid_spacing * uniform(),
        2.0 * PI * uniform(),
    ));

    let mut faces = Vec::new();
    fan(0, &ring_members[0], false, &mut faces);
    for pair in ring_members.windows(2) {
        stitch(&points, &pair[0], &pair[1], &mut faces);
    }
    if let Some(last) = ring_members.last() {
        fan(south, last, true, &mut faces);
    }

    let rim_set: HashSet<u32> = rim.iter().copied().collect();
    flip_to_delaunay(&points, &mut faces, &rim_set);
    smooth(&mut points, &faces, &held, layout.cap_height);
    flip_to_delaunay(&points, &mut faces, &rim_set);

    if let Some(face) = faces.iter().position(|f| {
        let [a, b, c] = f.map(|i| points[i as usize]);
        (b - a).cross(&(c - a)).dot(&(a + b + c)) <= 0.0
    }) {
        return Err(CompositeNetError::Inverted { face });
    }
    if spec.rotation != 0.0 {
        let (s, c) = spec.rotation.sin_cos();
        for p in &mut points {
            *p = Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z);
        }
    }
    let labels: Vec<bool> = faces
        .iter()
        .map(|f| f.iter().map(|&i| points[i as usize].z).sum::<f64>() / 3.0 > layout.cap_height)
        .collect();
    let mesh = TriMesh::new(points, faces)?.with_solid_labels(labels)?;
    let stats = stats_of(spec, &layout, &mesh);
    Ok(CompositeNet { mesh, stats })
}

/// Faces joining `centre` to a ring (counter-clockwise seen from outside: the ring
/// runs with increasing azimuth, which is clockwise seen from below at the south pole).
fn fan(centre: u32, ring: &[u32], south: bool, faces: &mut Vec<[u32; 3]>) {
    let n = ring.len();
    for k in 0..n {
        let (a, b) = (ring[k], ring[(k + 1) % n]);
        faces.push(if south {
            [centre, b, a]
        } else {
            [centre, a, b]
        });
    }
}

/// Triangulates the strip between ring `north` and the next ring `south` (both with
/// increasing azimuth): from the pair of nearest points, each step adds the triangle
/// whose new edge is the shorter.
fn stitch(points: &[Vector3<f64>], north: &[u32], south: &[u32], faces: &mut Vec<[u32; 3]>) {
    let (a, b) = (north.len(), south.len());
    let p = |v: u32| points[v as usize];
    let start = (0..b)
        .min_by(|&x, &y| {
            let dx = (p(south[x]) - p(north[0])).norm();
            let dy = (p(south[y]) - p(north[0])).norm();
            dx.total_cmp(&dy)
        })
        .unwrap_or(0);
    let (mut i, mut j) = (0usize, 0usize);
    while i < a || j < b {
        let ni = north[i % a];
        let sj = south[(start + j) % b];
        let ni1 = north[(i + 1) % a];
        let sj1 = south[(start + j + 1) % b];
        let advance_north = if i == a {
            false
        } else if j == b {
            true
        } else {
            (p(ni1) - p(sj)).norm() < (p(ni) - p(sj1)).norm()
        };
        if advance_north {
            faces.push([ni, sj, ni1]);
            i += 1;
        } else {
            faces.push([ni, sj, sj1]);
            j += 1;
        }
    }
}

/// The angle at `c` of the triangle (a, b, c).
fn angle_at(a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>) -> f64 {
    let (u, w) = (a - c, b - c);
    u.cross(&w).norm().atan2(u.dot(&w))
}

/// Flips every edge whose two triangles violate the Delaunay condition (opposite
/// angles summing to more than π), except the edges at the rim (which keep the rim's
/// one-rings those of the matched rings), until none is left; no flip brings a vertex
/// below [`MIN_VALENCE`], creates an existing edge, joins two rim vertices or folds a
/// triangle.
fn flip_to_delaunay(points: &[Vector3<f64>], faces: &mut [[u32; 3]], rim: &HashSet<u32>) {
    let mut face_of: HashMap<(u32, u32), usize> = HashMap::with_capacity(3 * faces.len());
    let mut valence = vec![0usize; points.len()];
    for (f, &[a, b, c]) in faces.iter().enumerate() {
        for (x, y) in [(a, b), (b, c), (c, a)] {
            face_of.insert((x, y), f);
            valence[x as usize] += 1;
        }
    }
    let p = |v: u32| points[v as usize];
    let outward = |[a, b, c]: [u32; 3]| {
        let (a, b, c) = (p(a), p(b), p(c));
        (b - a).cross(&(c - a)).dot(&(a + b + c)) > 0.0
    };
    // Bounded sweeps: each flip raises the smallest angle, so this ends long before.
    for _ in 0..100 {
        let mut flipped = false;
        for f in 0..faces.len() {
            for k in 0..3 {
                let [a, b, c] = [faces[f][k], faces[f][(k + 1) % 3], faces[f][(k + 2) % 3]];
                if rim.contains(&a) || rim.contains(&b) {
                    continue;
                }
                let Some(&g) = face_of.get(&(b, a)) else {
                    continue;
                };
                let d = faces[g]
                    .iter()
                    .copied()
                    .find(|&v| v != a && v != b)
                    .unwrap_or(a);
                if angle_at(p(a), p(b), p(c)) + angle_at(p(a), p(b), p(d)) <= PI + 1e-12
                    || valence[a as usize] <= MIN_VALENCE
                    || valence[b as usize] <= MIN_VALENCE
                    || face_of.contains_key(&(c, d))
                    || face_of.contains_key(&(d, c))
                    || (rim.contains(&c) && rim.contains(&d))
                {
                    continue;
                }
                let (first, second) = ([a, d, c], [d, b, c]);
                if !outward(first) || !outward(second) {
                    continue;
                }
                for (x, y) in [(a, b), (b, c), (c, a)] {
                    face_of.remove(&(x, y));
                }
                for (x, y) in [(b, a), (a, d), (d, b)] {
                    face_of.remove(&(x, y));
                }
                faces[f] = first;
                faces[g] = second;
                for (h, [x, y, z]) in [(f, first), (g, second)] {
                    for (u, w) in [(x, y), (y, z), (z, x)] {
                        face_of.insert((u, w), h);
                    }
                }
                valence[a as usize] -= 1;
                valence[b as usize] -= 1;
                valence[c as usize] += 1;
                valence[d as usize] += 1;
                flipped = true;
                break;
            }
        }
        if !flipped {
            break;
        }
    }
}

/// Damped umbrella smoothing on the unit sphere: every vertex but the `held` ones (the
/// rim and its matched rings) moves half way to the mean of its neighbours, back onto
/// the sphere, unless that would carry it across the rim's plane or fold one of its
/// triangles.
fn smooth(points: &mut [Vector3<f64>], faces: &[[u32; 3]], held: &HashSet<u32>, cap_height: f64) {
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); points.len()];
    let mut faces_of: Vec<Vec<usize>> = vec![Vec::new(); points.len()];
    for (f, &[a, b, c]) in faces.iter().enumerate() {
        for (x, y) in [(a, b), (b, c), (c, a)] {
            neighbours[x as usize].push(y);
            faces_of[x as usize].push(f);
        }
    }
    for _ in 0..SMOOTHING_SWEEPS {
        for v in 0..points.len() {
            if held.contains(&(v as u32)) {
                continue;
            }
            let mean: Vector3<f64> = neighbours[v]
                .iter()
                .map(|&w| points[w as usize])
                .sum::<Vector3<f64>>()
                / neighbours[v].len() as f64;
            let old = points[v];
            let moved = (old + SMOOTHING_STEP * (mean - old)).normalize();
            if !moved.iter().all(|c| c.is_finite())
                || (moved.z > cap_height) != (old.z > cap_height)
            {
                continue;
            }
            points[v] = moved;
            let folds = faces_of[v].iter().any(|&f| {
                let [a, b, c] = faces[f].map(|i| points[i as usize]);
                (b - a).cross(&(c - a)).dot(&(a + b + c)) <= 0.0
            });
            if folds {
                points[v] = old;
            }
        }
    }
}

fn stats_of(spec: &CompositeNetSpec, layout: &Layout, mesh: &TriMesh) -> CompositeNetStats {
    let quality = MeshQuality::of(mesh);
    let labels = mesh.solid_labels().unwrap_or(&[]);
    let topology = mesh.topology();
    let valences: Vec<usize> = (0..mesh.n_vertices() as u32)
        .map(|v| topology.valence(v))
        .collect();
    let area = |f: usize| {
        let [a, b, c] = mesh.faces[f].map(|i| mesh.vertices[i as usize]);
        (b - a).cross(&(c - a)).norm() / 2.0
    };
    let mut face_of: HashMap<(u32, u32), usize> = HashMap::new();
    for (f, &[a, b, c]) in mesh.faces.iter().enumerate() {
        for e in [(a, b), (b, c), (c, a)] {
            face_of.insert(e, f);
        }
    }
    let max_ratio = face_of
        .iter()
        .filter_map(|(&(a, b), &f)| face_of.get(&(b, a)).map(|&g| (area(f) / area(g)).sqrt()))
        .fold(1.0f64, f64::max);
    let mut solid_vertices: Vec<u32> = mesh
        .faces
        .iter()
        .zip(labels)
        .filter(|(_, &s)| s)
        .flat_map(|(f, _)| *f)
        .collect();
    solid_vertices.sort_unstable();
    solid_vertices.dedup();
    let n = spec.rim_vertices;
    let w = layout.cap_angle.sin();
    let rim_spacing = 2.0 * w * (PI / n as f64).sin();
    let rim_wrinkles = n as f64 / 2.0 / spec.solid_fraction.sqrt();
    // (1/(W/2)) ∫_{W/2}^{W} (r/W)^{3/2} dr = 2 (1 − 2^{−5/2}) / (5/2).
    let radial_average = 0.8 * (1.0 - 2f64.powf(-2.5));
    CompositeNetStats {
        solid_fraction: spec.solid_fraction,
        cap_fraction: cap_fraction_of(spec.solid_fraction),
        vertices: mesh.n_vertices(),
        faces: mesh.n_faces(),
        solid_faces: labels.iter().filter(|&&s| s).count(),
        solid_vertices: solid_vertices.len(),
        rim_vertices: mesh.solid_rim().map_or(0, |r| r.len()),
        irregular_vertices: valences.iter().filter(|&&k| k != 6).count(),
        min_valence: valences.iter().copied().min().unwrap_or(0),
        max_valence: valences.iter().copied().max().unwrap_or(0),
        min_angle_deg: quality.min_angle_deg,
        max_angle_deg: quality.max_angle_deg,
        rim_spacing,
        rim_radius: w,
        rim_spacing_over_w: rim_spacing / w,
        fluid_spacing: layout.fluid_spacing,
        grading: spec.grading,
        max_neighbour_size_ratio: max_ratio,
        max_wrinkles_at_rim_over_sqrt_phi: rim_wrinkles,
        mean_wrinkles_over_sqrt_phi: radial_average * rim_wrinkles,
    }
}
