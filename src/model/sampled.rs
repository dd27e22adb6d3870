//! The limit surface of a state sampled on the once-Loop-refined control mesh, with
//! its curvatures and the solid's strain: what pictures and ParaView draw.
//!
//! The refined mesh is [`loop_subdivide`] of the control mesh: its vertex `i < n`
//! is control vertex `i`, the others are edge points, and face `f` has the four
//! children `4f..4f+3` (numbering of [`crate::subdivision::refine`]). Its vertex
//! positions are not the subdivided control points but exact points of the *limit*
//! surface of the original control net: refined vertex `i < n` is the limit point of
//! control vertex `i` (so the first `n` rows are what `LoopSurface::limit_positions`
//! gives), and the edge point of edge (a, b) is the limit surface at the edge's
//! parametric midpoint, e.g. `(v, w) = (½, 0)` of a face (a, b, c). Each sample is an
//! exact patch evaluation ([`patch::evaluate`]) in one original element, so the
//! curvatures H, K (docs/conventions.md: H = −1/R on a sphere) are those of the
//! surface the energies integrate, not of a polyhedral approximation.
//!
//! The basis at every sample is tabulated once per mesh ([`SurfaceSampler::new`]);
//! sampling a state ([`SurfaceSampler::sample`]) only forms jets, a few ms at level 4,
//! so it can run once per accepted state without slowing a sweep.
//!
//! Decisions:
//! - **Extraordinary vertices** (valence ≠ 6): the limit surface is only C1 there and
//!   its curvature has no limit (Loop's μ ≠ λ²; see [`crate::subdivision::surface`]).
//!   Position is the exact limit point; H, K and strain are the mean of the values at
//!   the vertex's refined one-ring (edge points at half an element's distance), a
//!   smooth stand-in that no picture mistakes for a spike.
//! - **Strain** is the norm of the mixed Green–Lagrange strain ε = ½ G⁻¹(g − G)
//!   against the flat reference (the energy's ε, [`SvkMembrane::strain_invariants`]),
//!   ‖ε‖ = sqrt(tr ε²) = sqrt(ε₁² + ε₂²), zero on the fluid. A vertex on the solid
//!   boundary takes the solid side's value (it is sampled in a solid element): the
//!   strain jumps there, and the solid is what carries it.
//! - The solid mask is per refined triangle (children of a solid face are solid), and
//!   `boundary_edges` are the refined edges between a solid and a fluid triangle,
//!   oriented as in their solid triangle (the solid on the left seen from outside).

use super::error::Result;
use super::Vesicle;
use crate::energy::{ReferenceMetric, SvkMaterial, SvkMembrane};
use crate::geometry::{slot, GeometryError, Jet, SurfacePoint};
use crate::subdivision::refine::loop_subdivide;
use crate::subdivision::{patch, BasisJet};
use nalgebra::Vector3;
use std::collections::HashMap;

/// A state's limit surface on the refined mesh (see the module doc). Plain data, in
/// the order of the refined mesh's vertices and triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledSurface {
    /// Limit-surface points; the first `n_control` are those of the control vertices.
    pub positions: Vec<Vector3<f64>>,
    pub triangles: Vec<[u32; 3]>,
    /// H (−1/R on a sphere with the outward normal).
    pub mean_curvature: Vec<f64>,
    /// K (1/R² on a sphere).
    pub gaussian_curvature: Vec<f64>,
    /// ‖ε‖ of the Green–Lagrange strain, 0 on the fluid.
    pub strain: Vec<f64>,
    /// Outward unit normals (empty when read from a run file of format version 1).
    pub normals: Vec<Vector3<f64>>,
    pub solid_triangle: Vec<bool>,
    pub boundary_edges: Vec<[u32; 2]>,
}

/// Where a refined vertex is evaluated: element and basis of its control points there.
#[derive(Clone, Debug)]
struct Site {
    element: usize,
    solid: bool,
    basis: Vec<BasisJet>,
}

/// The basis tables of the samples of one vesicle's mesh (see the module doc).
#[derive(Clone, Debug)]
pub struct SurfaceSampler {
    n_control: usize,
    triangles: Vec<[u32; 3]>,
    solid_triangle: Vec<bool>,
    boundary_edges: Vec<[u32; 2]>,
    /// One per refined vertex; `None` at extraordinary control vertices.
    sites: Vec<Option<Site>>,
    /// Extraordinary control vertices and their refined one-rings.
    extraordinary: Vec<(u32, Vec<u32>)>,
    material: SvkMaterial,
}

impl SurfaceSampler {
    pub fn new(vesicle: &Vesicle) -> Result<Self> {
        let mesh = &vesicle.mesh;
        let top = mesh.topology();
        let refined = loop_subdivide(mesh)?;
        let n_control = mesh.n_vertices();
        let face_solid = |f: usize| vesicle.solid.as_ref().is_some_and(|s| s.is_solid[f]);
        // (element, (v, w)) per refined vertex; a solid element wins, for the strain.
        let mut chosen: Vec<Option<(usize, [f64; 2])>> = vec![None; refined.n_vertices()];
        for (f, &[a, b, c]) in mesh.faces.iter().enumerate() {
            let child_a = refined.faces[4 * f];
            let child_b = refined.faces[4 * f + 1];
            let (eab, eca, ebc) = (child_a[1], child_a[2], child_b[2]);
            let samples = [
                (a, [0.0, 0.0]),
                (b, [1.0, 0.0]),
                (c, [0.0, 1.0]),
                (eab, [0.5, 0.0]),
                (ebc, [0.5, 0.5]),
                (eca, [0.0, 0.5]),
            ];
            for (vertex, vw) in samples {
                let i = vertex as usize;
                if i < n_control && top.valence(vertex) != 6 {
                    continue;
                }
                let replace = match chosen[i] {
                    None => true,
                    Some((g, _)) => face_solid(f) && !face_solid(g),
                };
                if replace {
                    chosen[i] = Some((f, vw));
                }
            }
        }
        let sites = chosen
            .into_iter()
            .map(|c| {
                c.map(|(element, [v, w])| {
                    let ctrl = vesicle.surface.control_points(element);
                    patch::evaluate(top, mesh.faces[element], ctrl, v, w).map(|basis| Site {
                        element,
                        solid: face_solid(element),
                        basis,
                    })
                })
                .transpose()
            })
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let refined_top = refined.topology();
        let extraordinary = (0..n_control as u32)
            .filter(|&v| top.valence(v) != 6)
            .map(|v| (v, refined_top.one_ring(v).to_vec()))
            .collect();
        let solid_triangle: Vec<bool> = (0..refined.n_faces()).map(|t| face_solid(t / 4)).collect();
        let boundary_edges = solid_boundary(&refined.faces, &solid_triangle);
        Ok(SurfaceSampler {
            n_control,
            triangles: refined.faces,
            solid_triangle,
            boundary_edges,
            sites,
            extraordinary,
            material: SvkMaterial {
                young: vesicle.young_modulus(),
                poisson: vesicle.parameters().poisson,
            },
        })
    }

    pub fn n_vertices(&self) -> usize {
        self.sites.len()
    }

    pub fn n_triangles(&self) -> usize {
        self.triangles.len()
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    pub fn solid_triangle(&self) -> &[bool] {
        &self.solid_triangle
    }

    pub fn boundary_edges(&self) -> &[[u32; 2]] {
        &self.boundary_edges
    }

    /// The limit surface of control points `x` (the solid's reference is the
    /// vesicle's initial control net, `vesicle.mesh.vertices`).
    pub fn sample(&self, vesicle: &Vesicle, x: &[Vector3<f64>]) -> Result<SampledSurface> {
        let n = self.sites.len();
        let reference = &vesicle.mesh.vertices;
        let mut positions = vec![Vector3::zeros(); n];
        let mut mean_curvature = vec![0.0; n];
        let mut gaussian_curvature = vec![0.0; n];
        let mut strain = vec![0.0; n];
        let mut normals = vec![Vector3::zeros(); n];
        for (i, site) in self.sites.iter().enumerate() {
            let Some(site) = site else { continue };
            let ctrl = vesicle.surface.control_points(site.element);
            let jet = Jet::from_basis(&site.basis, |k| x[ctrl[k] as usize]);
            let point = SurfacePoint::from_jet(&jet)?;
            positions[i] = point.position;
            normals[i] = point.normal;
            mean_curvature[i] = point.mean_curvature;
            gaussian_curvature[i] = point.gaussian_curvature;
            if site.solid {
                let rest = Jet::from_basis(&site.basis, |k| reference[ctrl[k] as usize]);
                strain[i] = self.strain_norm(&jet, &rest)?;
            }
        }
        let limit = vesicle.surface.limit_positions(x);
        for (v, ring) in &self.extraordinary {
            let v = *v as usize;
            let mean = |field: &[f64]| {
                ring.iter().map(|&u| field[u as usize]).sum::<f64>() / ring.len() as f64
            };
            positions[v] = limit[v];
            // The limit surface is only C1 there: the normal of the ring's mean.
            let ring_normal: Vector3<f64> = ring.iter().map(|&u| normals[u as usize]).sum();
            normals[v] = ring_normal.normalize();
            mean_curvature[v] = mean(&mean_curvature);
            gaussian_curvature[v] = mean(&gaussian_curvature);
            let solid: Vec<f64> = ring
                .iter()
                .filter(|&&u| self.sites[u as usize].as_ref().is_some_and(|s| s.solid))
                .map(|&u| strain[u as usize])
                .collect();
            if !solid.is_empty() {
                strain[v] = solid.iter().sum::<f64>() / solid.len() as f64;
            }
        }
        Ok(SampledSurface {
            positions,
            triangles: self.triangles.clone(),
            mean_curvature,
            gaussian_curvature,
            strain,
            normals,
            solid_triangle: self.solid_triangle.clone(),
            boundary_edges: self.boundary_edges.clone(),
        })
    }

    /// Control vertices of the refined numbering (the first `n_control` vertices).
    pub fn n_control(&self) -> usize {
        self.n_control
    }

    /// ‖ε‖ = sqrt(tr ε²) at a point from the current and the reference jets.
    fn strain_norm(&self, jet: &Jet, rest: &Jet) -> std::result::Result<f64, GeometryError> {
        let (a1, a2) = (rest.vec(slot::A1), rest.vec(slot::A2));
        let g = [a1.dot(&a1), a1.dot(&a2), a2.dot(&a2)];
        let det = g[0] * g[2] - g[1] * g[1];
        // Written to reject NaN as well as a non-positive determinant.
        if det.is_nan() || det <= 0.0 {
            return Err(GeometryError::Degenerate {
                area_element: a1.cross(&a2).norm(),
            });
        }
        let membrane = SvkMembrane::new(self.material, ReferenceMetric::new(g));
        let [e1, e2] = membrane.strain_invariants(jet)?.principal;
        Ok(e1.hypot(e2))
    }
}

/// Edges between a solid and a fluid triangle, oriented as in the solid one.
fn solid_boundary(triangles: &[[u32; 3]], solid: &[bool]) -> Vec<[u32; 2]> {
    let owner: HashMap<(u32, u32), usize> = triangles
        .iter()
        .enumerate()
        .flat_map(|(t, &[a, b, c])| [((a, b), t), ((b, c), t), ((c, a), t)])
        .collect();
    let mut edges = Vec::new();
    for (t, &[a, b, c]) in triangles.iter().enumerate() {
        if !solid[t] {
            continue;
        }
        for (i, j) in [(a, b), (b, c), (c, a)] {
            if owner.get(&(j, i)).is_some_and(|&u| !solid[u]) {
                edges.push([i, j]);
            }
        }
    }
    edges
}
