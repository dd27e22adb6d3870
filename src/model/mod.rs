//! The discretized vesicle: its Loop surface, the solid domain's reference state and
//! the energy integrands placed on the mesh.
//!
//! `F = E_bend + E_strain + γ (A_f − A_f0) − P (V − V0)` (docs/conventions.md) is
//! assembled from four integrands:
//! - [`Bending`]: `(B/2)(2H − c0)² dA` on every element, `B = B_f` on fluid and
//!   `B_s = β B_f` on solid elements;
//! - [`Membrane`]: St Venant–Kirchhoff strain energy on solid elements, against the
//!   reference metric `G` of the flat reference configuration at each quadrature point;
//! - [`Placed`] area ([`area_of`]): the area of the fluid (constraint) or of the
//!   solid (output);
//! - [`Placed`] volume ([`enclosed_volume`]): `⅓ ∮ x·n dA`.
//!
//! A pure-fluid vesicle has no [`SolidPart`] and builds no solid data at all.
//!
//! # Reduced integration of the membrane (`membrane_quadrature = reduced`)
//! Against membrane locking of thin solids (the stiff-case study of `vesicle validate`, src/studies/stiff.rs) the strain energy
//! alone may be integrated with one point per element — Dunavant degree 1, the
//! centroid, composite towards extraordinary corners as the main rule (one point per
//! piece) — while bending, areas and volume keep the main rule (bending needs it:
//! with one point for every term the composite ends on a saddle). Fewer membrane
//! points impose fewer discrete inextensibility constraints (3 per point, against
//! about 4.5 control-point degrees of freedom per element), so more nearly isometric
//! shapes stay available as Y grows.
//!
//! Decision: a second [`LoopSurface`] with the one-point rule on the same control
//! net, the [`Membrane`] integrand placed on it ([`Integrand::quadrature`]), and the
//! assembler running each element through the points of both rules into one
//! workspace and Hessian pattern (which depend on the control net only). Not the
//! element-averaged strain `ε̄ = Σ_q w_q J_q ε(q) / A_e` with `W(ε̄)`: that energy is
//! not a sum of point densities, so it would need its own element kernel (the chain
//! rule through all points of an element) beside the per-point one; the point rule
//! reuses the density, its derivatives and their tests unchanged.
//!
//! Weights: at the reduced points the reference area element is scaled per element
//! so that the element's reference area is the main rule's,
//! `J'_q = J_q A_e^main / Σ_q' w_q' J_q'` ([`SolidPart::with_membrane_rule`]). A
//! constant strain (W constant over the element) then has exactly the energy
//! `W A_e` under both rules — the patch test — and A_s0 is one number for both;
//! without it the one-point rule would integrate the reference area `∫ sqrt(det G)`,
//! not constant on a Loop element, with its own O(h²) error.
//!
//! # The vertex rule of the membrane (`membrane_quadrature = vertex`)
//! The remedy for membrane locking of thin solids. Locking is a count: each point of
//! the membrane's rule imposes three inextensibility constraints as Y → ∞, against
//! three degrees of freedom per control point, about half a point per element. The
//! 12-point rule imposes 36 per element, the one-point rule 3 per element (6 per
//! control point): both leave too few nearly isometric shapes, and both lock (the
//! stiff-case study). The vertex rule imposes 3 per control point: the strain is
//! taken at the limit points of the control vertices, each weighted by a third of the
//! reference area of its elements,
//!
//! ```text
//! E_vertex = Σ_v m_v W(ε(v)),   m_v = Σ_{e ∋ v} A_e/3,
//! ```
//!
//! a nodal quadrature of order h². It is assembled element by element, as any rule:
//! the element's three corners are three more points of its table
//! ([`LoopSurface::with_vertex_points`]), whose tangents are the limit tangents of the
//! corner vertex (exact at extraordinary ones) and whose weights carry A_e/3
//! ([`SolidPart::with_vertex_membrane`]); the limit tangent plane at a vertex is the
//! same from all its elements (the surface is C1), so the corner points sum to
//! E_vertex, and the Hessian pattern is that of the element stencils.
//!
//! Three constraints per control point leave spurious modes: on the flat regular
//! lattice, translating each of its three colour classes (no two neighbours alike)
//! by its own in-plane vector strains no vertex's limit tangents, four in-plane
//! hourglass modes (tests/membrane_quadrature.rs counts them). They are held by a
//! share of the main rule whose stiffness is that of bending on the element's scale:
//!
//! ```text
//! E_strain = Σ_e [(1 − s_e) E_vertex,e + s_e E_main,e],   s_e = c t²/(c t² + A_e),
//! ```
//!
//! t² = B_s/Y = (t̄R)², c = [`HOURGLASS_CONTROL`] = 1. For a mesh finer than the
//! thickness (A_e ≪ t²) s_e → 1 and the rule is the main one; for a thin solid s_e Y →
//! c B_s/A_e, a membrane of thickness about h that stiffens the hourglass modes as
//! mesh-scale bending stiffens the out-of-plane ones, and whose own locking does not
//! grow as t̄ falls (its ratio (h/t_eff)² is 1/c). Its energy on a nearly isometric
//! state is that of the strain between the vertices, O(h²). Both parts are the
//! [`Membrane`] density at its points, so the derivatives and their checks are those
//! of every rule; a constant strain has the energy W A_e under both (the patch test).
//! The share depends on t̄, so E_strain is not linear in Y on this rule (the t̄
//! derivative of a trace is a difference there, [`crate::solve::trace`]).
//!
//! # The fluid's parametrization (`fluid_motion`)
//! The fluid has no in-plane stiffness: its energy, area and volume depend on the
//! shape only, so moving its control points along the surface changes them only by
//! discretization error. Those tangential motions are near-zero modes of either sign
//! of the discrete Hessian, and the discrete energy over all control-point positions
//! is flat and not convex along them (validation/NEWTON.md): it has several
//! stationary points, reached by different paths. Three discrete problems are offered:
//! - `stabilized`: all control points free, the tangential modes held by the
//!   Newton solver's tangential penalty ([`crate::solve::stabilization`]), whose
//!   force carries the fluid's tangential residual; the state is biased by it.
//! - `radial`: a fluid control point (of no solid element) moves only along its ray
//!   `x_i = ρ_i d_i`, d_i the unit vector from the origin to its position on the
//!   control mesh; solid control points move freely. The nets of a star-shaped
//!   fluid surface are then fixed by the shape (the rays are a property of the mesh,
//!   not of a solve): the stationary point of the Lagrangian on that set has no
//!   stabilization, does not depend on the path that reached it, and satisfies the
//!   scale identity 2γA_f = 3PV of a fluid exactly (the scaling x → λx moves every
//!   point along its ray). Its residual is the force along the rays (and the whole
//!   force on solid vertices); the force across the rays is what the restriction
//!   carries, a discretization error that vanishes as the net is refined
//!   (validation/CONVERGENCE.md). Shapes must be star-shaped about the origin
//!   (prolates, oblates, inflated composites; not stomatocytes).
//! - `ale`: a fluid control point balances the force along its limit normal, and
//!   where it sits on the surface is fixed by the tangential balance of a harmonic
//!   spring net with the input net's cotangent weights, both solved at once by
//!   Newton ([`crate::solve::ale`]); solid control points move freely. No
//!   stabilization is left and there are no rays to cross, so the net follows a
//!   composite's solid wherever its rim moves; the force across the surface is not
//!   balanced, and since the root is not a stationary point of the discrete energy
//!   its energies converge at first order only. Composites only (the solid pins the
//!   net's conformal freedom); solved by `vesicle solve` (not yet by traces).
//!
//! Units: lengths in units of the control mesh, `B_f = 1`. Reduced quantities are
//! formed by [`Reduced`] with `R = sqrt(A/4π)`, `A = A_f0 + A_s0`.

use crate::assembly::Integrand;
use crate::energy::{
    Area, Density, DensityDerivs, Helfrich, Order, ReferenceMetric, SvkMaterial, SvkMembrane,
    Volume,
};
use crate::geometry::{GeometryError, Jet};
use crate::subdivision::LoopSurface;
use nalgebra::Vector3;
use std::f64::consts::PI;
use std::ops::Range;
use std::sync::Arc;

pub mod check;
pub mod error;
pub mod parameter;
pub mod rim;
pub mod sampled;
pub mod state;
pub mod vesicle;

pub use error::ModelError;
pub use parameter::{Moduli, ModuliValues, Parameter};
pub use sampled::{SampledSurface, SurfaceSampler};
pub use state::{limit_normals, lumped_areas, ReducedScalars, State, Targets};
pub use vesicle::{
    check_reduced_volume, check_solid_fraction, flat_cap_start, Energies, FluidMotion,
    MembraneQuadrature, Parameters, TermIndex, Vesicle, VBAR_MAX_SOLID,
};

/// Reference metrics of the solid elements at the points of one quadrature rule.
#[derive(Clone, Debug)]
struct PointMetrics {
    start: Vec<usize>,
    metrics: Vec<ReferenceMetric>,
    /// Reference area of each element by this rule (0 on fluid elements).
    element_area: Vec<f64>,
}

impl PointMetrics {
    /// `G_αβ = A_α·A_β` of the limit surface of `reference` at `surface`'s points of
    /// the solid elements.
    fn new(
        surface: &LoopSurface,
        is_solid: &[bool],
        reference: &[Vector3<f64>],
    ) -> Result<Self, GeometryError> {
        let mut start = Vec::with_capacity(surface.n_elements() + 1);
        let mut metrics = Vec::new();
        let mut element_area = vec![0.0; surface.n_elements()];
        for (e, &solid) in is_solid.iter().enumerate() {
            start.push(metrics.len());
            if !solid {
                continue;
            }
            for q in 0..surface.n_quadrature_points(e) {
                let j = surface.jet(e, q, reference);
                let (a1, a2) = (j.vec(1), j.vec(2));
                let g = [a1.dot(&a1), a1.dot(&a2), a2.dot(&a2)];
                let det = a1.cross(&a2).norm_squared();
                if det.is_nan() || det <= 0.0 {
                    return Err(GeometryError::Degenerate {
                        area_element: det.sqrt(),
                    });
                }
                let rm = ReferenceMetric::new(g);
                element_area[e] += surface.weight(e, q) * rm.area_element;
                metrics.push(rm);
            }
        }
        start.push(metrics.len());
        Ok(PointMetrics {
            start,
            metrics,
            element_area,
        })
    }

    fn at(&self, e: usize, q: usize) -> &ReferenceMetric {
        &self.metrics[self.start[e] + q]
    }
}

/// The solid domain on the discretized surface: which elements are solid and the
/// reference metric at each of their quadrature points (and at the membrane's
/// points when the membrane has a rule of its own).
#[derive(Clone, Debug)]
pub struct SolidPart {
    pub is_solid: Vec<bool>,
    /// Control points of the stress-free reference (kept to refine the vesicle).
    pub reference_points: Vec<Vector3<f64>>,
    reference: PointMetrics,
    /// At the points of the membrane's own rule ([`SolidPart::with_membrane_rule`],
    /// [`SolidPart::with_vertex_membrane`]);
    /// `None`: the membrane is integrated with the main rule.
    membrane: Option<PointMetrics>,
    /// The membrane's rule is the vertex rule ([`SolidPart::with_vertex_membrane`]).
    vertex_membrane: bool,
    /// `A_s0`: area of the stress-free reference configuration.
    pub reference_area: f64,
}

impl SolidPart {
    /// Reference metrics `G_αβ = A_α·A_β` of the limit surface of `reference` (control
    /// points of the stress-free state) at the quadrature points of solid elements.
    pub fn new(
        surface: &LoopSurface,
        is_solid: Vec<bool>,
        reference: &[Vector3<f64>],
    ) -> Result<Self, GeometryError> {
        let metrics = PointMetrics::new(surface, &is_solid, reference)?;
        Ok(SolidPart {
            reference_area: metrics.element_area.iter().sum(),
            is_solid,
            reference_points: reference.to_vec(),
            reference: metrics,
            membrane: None,
            vertex_membrane: false,
        })
    }

    /// The same solid with the membrane integrated on `membrane`'s (reduced) rule:
    /// reference metrics at its points, their area elements scaled per element so
    /// that the element's reference area is that of the main rule (module doc: a
    /// constant strain then has the same energy under both rules).
    pub fn with_membrane_rule(mut self, membrane: &LoopSurface) -> Result<Self, GeometryError> {
        let mut metrics = PointMetrics::new(membrane, &self.is_solid, &self.reference_points)?;
        for e in 0..membrane.n_elements() {
            if !self.is_solid[e] {
                continue;
            }
            let ratio = self.reference.element_area[e] / metrics.element_area[e];
            for rm in &mut metrics.metrics[metrics.start[e]..metrics.start[e + 1]] {
                rm.area_element *= ratio;
            }
            metrics.element_area[e] = self.reference.element_area[e];
        }
        self.membrane = Some(metrics);
        Ok(self)
    }

    /// The same solid with the membrane on the vertex rule: `membrane` is the main
    /// rule followed by the three corners of every element
    /// ([`LoopSurface::with_vertex_points`]). The main points keep their area
    /// elements; at each corner point the area element is set so that the point
    /// carries a third of the element's reference area, `w_q J'_q = A_e/3`, so that
    /// the corner points of all elements sum to the nodal rule Σ_v m_v W(v) with
    /// m_v = Σ_{e ∋ v} A_e/3 (module doc).
    pub fn with_vertex_membrane(mut self, membrane: &LoopSurface) -> Result<Self, GeometryError> {
        let mut metrics = PointMetrics::new(membrane, &self.is_solid, &self.reference_points)?;
        for e in 0..membrane.n_elements() {
            if !self.is_solid[e] {
                continue;
            }
            let area = self.reference.element_area[e];
            let points = &mut metrics.metrics[metrics.start[e]..metrics.start[e + 1]];
            let first_corner = points.len() - 3;
            for (q, rm) in points.iter_mut().enumerate().skip(first_corner) {
                rm.area_element = area / (3.0 * membrane.weight(e, q));
            }
            metrics.element_area[e] = area;
        }
        self.membrane = Some(metrics);
        self.vertex_membrane = true;
        Ok(self)
    }

    /// The factor of the membrane's point q on element e: 1 on the main or the
    /// reduced rule; on the vertex rule the main points' share `s_e = c t²/(c t² +
    /// A_e)` and the corners' `1 − s_e`, with `t² = B_s/Y` and c =
    /// [`HOURGLASS_CONTROL`] (module doc).
    pub fn membrane_share(&self, e: usize, q: usize, thickness_squared: f64) -> f64 {
        if !self.vertex_membrane {
            return 1.0;
        }
        let metrics = self.membrane.as_ref().unwrap_or(&self.reference);
        let n = metrics.start[e + 1] - metrics.start[e];
        let ct2 = HOURGLASS_CONTROL * thickness_squared;
        let main = ct2 / (ct2 + self.reference.element_area[e]);
        if q + 3 < n {
            main
        } else {
            1.0 - main
        }
    }

    /// Whether the membrane is on the vertex rule ([`SolidPart::with_vertex_membrane`]).
    pub fn has_vertex_membrane(&self) -> bool {
        self.vertex_membrane
    }

    /// Reference metric of solid element e at its quadrature point q (main rule).
    pub fn reference_metric(&self, e: usize, q: usize) -> &ReferenceMetric {
        self.reference.at(e, q)
    }

    /// Whether the membrane has a rule of its own ([`SolidPart::with_membrane_rule`]).
    pub fn has_membrane_rule(&self) -> bool {
        self.membrane.is_some()
    }

    /// Reference metric of solid element e at point q of the membrane's rule (the
    /// main rule's unless [`SolidPart::with_membrane_rule`]).
    pub fn membrane_metric(&self, e: usize, q: usize) -> &ReferenceMetric {
        self.membrane.as_ref().unwrap_or(&self.reference).at(e, q)
    }

    pub fn n_solid_elements(&self) -> usize {
        self.is_solid.iter().filter(|&&s| s).count()
    }
}

/// Helfrich bending on all elements, `B_f = 1` on fluid and the solid's modulus on
/// solid elements, with the shared spontaneous curvature ([`Moduli`]).
pub struct Bending {
    pub moduli: Arc<Moduli>,
    pub is_solid: Option<Arc<SolidPart>>,
}

impl Integrand for Bending {
    fn covers(&self, _e: usize) -> bool {
        true
    }
    fn slots(&self) -> Range<usize> {
        Helfrich::new(1.0).slots()
    }
    #[inline]
    fn accumulate(
        &self,
        e: usize,
        _q: usize,
        jet: &Jet,
        order: Order,
        scale: f64,
        out: &mut DensityDerivs,
    ) {
        let modulus = match &self.is_solid {
            Some(solid) if solid.is_solid[e] => self.moduli.bending_solid(),
            _ => 1.0,
        };
        Helfrich::with_spontaneous_curvature(modulus, self.moduli.spontaneous_curvature())
            .accumulate(jet, order, scale, out)
    }
}

/// St Venant–Kirchhoff membrane energy of the solid elements, with the shared Y and
/// ν ([`Moduli`]).
pub struct Membrane {
    pub moduli: Arc<Moduli>,
    pub solid: Arc<SolidPart>,
}

impl Membrane {
    pub fn material(&self) -> SvkMaterial {
        SvkMaterial {
            young: self.moduli.young(),
            poisson: self.moduli.poisson(),
        }
    }
}

/// c of the vertex rule's share of the main rule, `s_e = c t²/(c t² + A_e)`
/// ([`SolidPart::membrane_share`]): the membrane stiffness that the main points keep
/// in the thin limit, `s_e Y → c B_s/A_e`, is that of bending on the element's
/// scale (module doc).
pub const HOURGLASS_CONTROL: f64 = 1.0;

/// Index of the membrane's own rule (reduced or vertex) among the surfaces of an assembly
/// ([`Vesicle::surfaces`]).
pub const MEMBRANE_RULE: usize = 1;

impl Integrand for Membrane {
    fn covers(&self, e: usize) -> bool {
        self.solid.is_solid[e]
    }
    fn slots(&self) -> Range<usize> {
        1..3
    }
    fn quadrature(&self) -> usize {
        if self.solid.has_membrane_rule() {
            MEMBRANE_RULE
        } else {
            0
        }
    }
    #[inline]
    fn accumulate(
        &self,
        e: usize,
        q: usize,
        jet: &Jet,
        order: Order,
        scale: f64,
        out: &mut DensityDerivs,
    ) {
        let share =
            self.solid
                .membrane_share(e, q, self.moduli.bending_solid() / self.moduli.young());
        SvkMembrane::new(self.material(), *self.solid.membrane_metric(e, q)).accumulate(
            jet,
            order,
            share * scale,
            out,
        )
    }
}

/// Which elements a [`Placed`] density covers.
pub enum Cover {
    All,
    /// The elements whose solid flag equals the given value.
    Part(Arc<SolidPart>, bool),
}

/// A density without per-element data on a set of elements: the fluid area (the
/// constraint), the solid area (output) and the enclosed volume `⅓ ∮ x·n dA`.
pub struct Placed<D> {
    pub density: D,
    pub cover: Cover,
}

/// The area of the fluid (all elements for a pure fluid) or of the solid.
pub fn area_of(solid: Option<&Arc<SolidPart>>, of_solid: bool) -> Placed<Area> {
    Placed {
        density: Area,
        cover: solid.map_or(Cover::All, |s| Cover::Part(s.clone(), of_solid)),
    }
}

/// The enclosed volume.
pub fn enclosed_volume() -> Placed<Volume> {
    Placed {
        density: Volume,
        cover: Cover::All,
    }
}

impl<D: Density + Sync> Integrand for Placed<D> {
    fn covers(&self, e: usize) -> bool {
        match &self.cover {
            Cover::All => true,
            Cover::Part(part, solid) => part.is_solid[e] == *solid,
        }
    }
    fn slots(&self) -> Range<usize> {
        self.density.slots()
    }
    #[inline]
    fn accumulate(
        &self,
        _e: usize,
        _q: usize,
        jet: &Jet,
        order: Order,
        scale: f64,
        out: &mut DensityDerivs,
    ) {
        self.density.accumulate(jet, order, scale, out)
    }
}

/// The reduction to the dimensionless groups of docs/conventions.md, for `B_f` and a total
/// reference area `A = A_f0 + A_s0`.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Reduced {
    pub bending_fluid: f64,
    pub total_area: f64,
    /// `R = sqrt(A / 4π)`.
    pub radius: f64,
}

impl Reduced {
    pub fn new(bending_fluid: f64, total_area: f64) -> Self {
        Reduced {
            bending_fluid,
            total_area,
            radius: (total_area / (4.0 * PI)).sqrt(),
        }
    }
    /// `Ē = E / 8πB_f`.
    pub fn energy(&self, e: f64) -> f64 {
        e / (8.0 * PI * self.bending_fluid)
    }
    /// `γ̄ = γR²/B_f`.
    pub fn tension(&self, gamma: f64) -> f64 {
        gamma * self.radius.powi(2) / self.bending_fluid
    }
    /// `P̄ = PR³/B_f`.
    pub fn pressure(&self, p: f64) -> f64 {
        p * self.radius.powi(3) / self.bending_fluid
    }
    /// `v̄ = V / (4πR³/3)`.
    pub fn volume(&self, v: f64) -> f64 {
        v / (4.0 * PI * self.radius.powi(3) / 3.0)
    }
    /// The volume `V = v̄ (4πR³/3)` of a reduced volume (the inverse of [`Self::volume`]).
    pub fn volume_at(&self, vbar: f64) -> f64 {
        vbar * 4.0 * PI * self.radius.powi(3) / 3.0
    }
    /// 2D Young modulus from `t̄ = sqrt(B_s/Y)/R`: `Y = B_s / (t̄ R)²`.
    pub fn young_modulus(&self, bending_solid: f64, tbar: f64) -> f64 {
        bending_solid / (tbar * self.radius).powi(2)
    }
}
