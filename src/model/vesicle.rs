//! A vesicle ready to be evaluated: control mesh, Loop surface, solid domain,
//! energy integrands, assembler and the reduced units of its parameters.
//!
//! Construction from a control mesh of the unit sphere and [`Parameters`]:
//! - pure fluid (no `solid_fraction`): the mesh as given; the fluid-area target is
//!   the area of its limit surface;
//! - with a solid fraction Φ: the flat-cap start ([`crate::mesh::flat_cap`]); the
//!   solid's reference area `A_s0` is measured on its flat reference and the fluid
//!   area target is set to `A_f0 = A_s0 (1 − Φ)/Φ`, so that Φ = A_s0/(A_f0 + A_s0)
//!   holds exactly rather than approximately as the labelled faces would give.
//!   Flattening a spherical cap of area fraction Φ' leaves a disc of area
//!   4πΦ'(1 − Φ') beside a fluid of area 4π(1 − Φ'): their ratio is Φ'/(1 + Φ'). The
//!   cap is therefore cut with Φ' = Φ/(1 − Φ), which makes the initial shape satisfy
//!   the area constraint up to the rim's discretization (with Φ' = Φ it would be
//!   18% off at Φ = 0.15, too far for a Newton start). Hence Φ < 1/3.
//!
//! Refinement ([`Vesicle::refined`]): one global Loop subdivision of the control net,
//! of the initial shape and of the solid's reference alike, the children of solid
//! faces solid. The limit surfaces, and so the solid's rim, its reference metric and
//! A_s0, are those of the coarse vesicle (A_s0 and A_f0 are re-integrated on the finer
//! elements, so they move by the coarse quadrature error only), while the space of
//! shapes contains the coarse one: an equilibrium of level L, subdivided, is the start
//! of level L + 1. This is how thin solids reach fine meshes: a level-4 composite at
//! t̄ = 1e-3 does not converge from its own flat cap, whose wrinkles must form at
//! once, but does from the subdivided level-3 equilibrium. The rim stays that of the
//! level the solid was labelled on (a flat cap built directly on the finer icosphere
//! would have a smoother one); that is a choice of domain, not an error of the
//! solution, and the same for every level of a refinement study.
//!
//! Moduli: `B_f = 1`, `B_s = β`, `Y = B_s/(t̄ R)²` with `R = sqrt((A_f0 + A_s0)/4π)`,
//! spontaneous curvature `c0 = c̄0 / R` (on fluid and solid alike).

use super::error::{ModelError, Result};
use super::{
    area_of, enclosed_volume, Bending, Membrane, Moduli, ModuliValues, Parameter, Reduced,
    SolidPart, State,
};
use crate::assembly::{Assembler, Assembly, Integrand};
use crate::checks::check_open_range;
use crate::energy::Order;
use crate::mesh::solid::{cap_fraction_of, solid_fraction_of_cap};
use crate::mesh::{flat_cap, SolidDomain, SolidError, TriMesh};
use crate::subdivision::refine::{loop_subdivide, subdivide_points};
use crate::subdivision::SurfaceIntegrals;
use crate::subdivision::{LoopSurface, TriangleRule};
use nalgebra::Vector3;
use std::sync::{Arc, Mutex};

/// Checks Φ against its range (0, 1/3) (see the module doc for the upper bound).
pub fn check_solid_fraction(phi: f64) -> Result<f64> {
    Ok(check_open_range(
        "solid_fraction",
        phi,
        0.0,
        1.0 / 3.0,
        "(0, 1/3)",
    )?)
}

/// The largest reduced volume accepted, with a solid: v̄ is measured with the
/// *reference* area A = A_f0 + A_s0, and the solid's area is elastic, so an inflated
/// composite whose stretched solid encloses more than the reference sphere has v̄ > 1.
/// The cap regime of the wrinkle law, γ̃ = γ/(YΦ) up to about 0.5, stretches the solid
/// by ε ≈ γ̃Φ(1 − ν) and reaches v̄ ≈ (1 + 2εΦ)^{3/2} ≈ 1 + 3γ̃(1 − ν)Φ², 1.06 at
/// Φ = 1/3 and γ̃ = 0.8; 1.1 leaves room above that.
pub const VBAR_MAX_SOLID: f64 = 1.1;

/// Checks a target reduced volume: v̄ in (0, 1] for a pure fluid (its area is fixed,
/// and no closed surface encloses more than the sphere of its area), in
/// (0, [`VBAR_MAX_SOLID`]] with a solid (see there); `has_solid` is `None` while the
/// vesicle is not known yet (the widest range, with both named).
pub fn check_reduced_volume(
    field: &'static str,
    vbar: f64,
    has_solid: Option<bool>,
) -> Result<f64> {
    let (hi, allowed) = match has_solid {
        Some(true) => (VBAR_MAX_SOLID, "(0, 1.1] with a solid"),
        Some(false) => (
            1.0,
            "(0, 1] for a pure fluid (above 1 only with a solid, whose area stretches)",
        ),
        None => (
            VBAR_MAX_SOLID,
            "(0, 1] for a pure fluid, (0, 1.1] with a solid",
        ),
    };
    Ok(check_open_range(
        field,
        vbar,
        0.0,
        hi * (1.0 + f64::EPSILON),
        allowed,
    )?)
}

/// The flat-cap initial shape and solid domain for a solid fraction Φ on a control
/// mesh of the unit sphere: the cap is cut at Φ' = Φ/(1 − Φ) (module doc).
///
/// A composite net (one carrying its solid labels, [`crate::mesh::composite`]) keeps
/// its labels and rim; it must have been made for this Φ.
pub fn flat_cap_start(sphere: &TriMesh, phi: f64) -> Result<(TriMesh, SolidDomain)> {
    let phi = check_solid_fraction(phi)?;
    if let Some(cap) = sphere.rim_cap_fraction() {
        let net = solid_fraction_of_cap(cap);
        if (net - phi).abs() > 1e-9 {
            return Err(SolidError::FractionMismatch { given: phi, net }.into());
        }
    }
    Ok(flat_cap(sphere, cap_fraction_of(phi))?)
}

/// The rays of `fluid_motion = radial` need every control point well away from the
/// origin (1e-6 of the mesh's radius: closer, a ray's direction is round-off).
fn check_rays(points: &[Vector3<f64>]) -> Result<()> {
    let radius = points.iter().map(|p| p.norm()).fold(0.0, f64::max);
    // (A NaN norm fails the check too.)
    let near = |p: &Vector3<f64>| {
        p.norm().partial_cmp(&(1e-6 * radius)) != Some(std::cmp::Ordering::Greater)
    };
    match points.iter().position(near) {
        Some(vertex) => Err(ModelError::RayAtOrigin {
            vertex,
            distance: points[vertex].norm(),
            radius,
        }),
        None => Ok(()),
    }
}

/// How the solid's membrane (strain) energy is integrated ([`super`] module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MembraneQuadrature {
    /// The main rule of every term (`quadrature_degree`).
    #[default]
    Full,
    /// One point per element (Dunavant degree 1, the centroid), composite at
    /// extraordinary elements as the main rule.
    Reduced,
    /// The limit points of the control vertices (nodal quadrature), blended with
    /// the main rule by the share c t²/(c t² + A_e) that keeps spurious modes out
    /// ([`super`] module doc); the remedy for membrane locking.
    Vertex,
}

/// `name`, `Display` and `FromStr` of a parameter that is one of a few named
/// choices: the name is what run files, scenes and the command line spell, and a
/// name outside the list is an error naming the field and the allowed values.
macro_rules! named_choice {
    ($kind:ident, $field:literal, $first:ident => $first_name:literal
        $(, $variant:ident => $name:literal)*) => {
        impl $kind {
            /// The name in run files, scenes and on the command line.
            pub fn name(self) -> &'static str {
                match self {
                    $kind::$first => $first_name,
                    $($kind::$variant => $name,)*
                }
            }
        }

        impl std::fmt::Display for $kind {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $kind {
            type Err = ModelError;
            fn from_str(s: &str) -> Result<Self> {
                match s {
                    $first_name => Ok($kind::$first),
                    $($name => Ok($kind::$variant),)*
                    _ => Err(ModelError::Choice {
                        field: $field,
                        value: s.to_string(),
                        allowed: concat!($first_name $(, ", ", $name)*),
                    }),
                }
            }
        }
    };
}

named_choice!(MembraneQuadrature, "membrane_quadrature", Full => "full", Reduced => "reduced", Vertex => "vertex");

/// How the control points of the fluid move ([`super`] module doc, "The fluid's
/// parametrization"): which discrete problem an equilibrium solves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FluidMotion {
    /// Every control point moves freely; the fluid's tangential near-zero modes are
    /// held by the tangential stabilization of the Newton solver, whose force biases
    /// the converged state.
    #[default]
    Stabilized,
    /// A fluid control point moves only along its ray from the origin through its
    /// position on the control mesh; solid control points move freely. A stationary
    /// point of the Lagrangian on that set of nets has no stabilization at all.
    Radial,
    /// Arbitrary Lagrangian–Eulerian: each fluid control point balances the force
    /// along its limit normal, and its position on the surface is fixed by the
    /// tangential balance of a harmonic spring net, both solved at once by Newton
    /// ([`crate::solve::ale`]); solid control points move freely. No stabilization
    /// is left at the solution. Composites only.
    Ale,
}

named_choice!(FluidMotion, "fluid_motion", Stabilized => "stabilized", Radial => "radial", Ale => "ale");

/// Physical and numerical parameters of a vesicle, in the reduced groups.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Parameters {
    /// Φ = A_s0 / A, in (0, 1/3); `None` for a pure-fluid vesicle.
    pub solid_fraction: Option<f64>,
    /// t̄ = sqrt(B_s/Y)/R, in (0, 10].
    pub tbar: f64,
    /// β = B_s/B_f, in (0, 1e4).
    pub beta: f64,
    /// Poisson ratio ν of the solid, in (−1, 1) (default 1/3; the paper gives none).
    #[serde(alias = "nu")]
    pub poisson: f64,
    /// Reduced spontaneous curvature c̄0 = c0 R (preferred 2H; a sphere of radius R0
    /// prefers c0 = −2/R0 with the outward normal).
    pub spontaneous_curvature: f64,
    /// Polynomial degree of the triangle quadrature (1, 2, 4, 5 or 6).
    pub quadrature_degree: u32,
    /// The rule of the membrane term alone: `full` (the main rule) or `reduced`
    /// (one point per element); absent in older run files and scenes, read as full.
    pub membrane_quadrature: MembraneQuadrature,
    /// How the fluid's control points move: `stabilized` or `radial`; absent in
    /// older run files and scenes, read as stabilized.
    pub fluid_motion: FluidMotion,
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            solid_fraction: None,
            tbar: 1e-2,
            beta: 1.0,
            poisson: 1.0 / 3.0,
            spontaneous_curvature: 0.0,
            quadrature_degree: 6,
            membrane_quadrature: MembraneQuadrature::Full,
            fluid_motion: FluidMotion::Stabilized,
        }
    }
}

impl Parameters {
    /// γ̃ = t̄²γ̄/(βΦ): a reduced tension γ̄ in units of the solid's stretching
    /// modulus (docs/conventions.md); `None` for a pure fluid.
    pub fn strain_tension(&self, tension: f64) -> Option<f64> {
        self.solid_fraction
            .map(|phi| self.tbar.powi(2) * tension / (self.beta * phi))
    }

    /// Checks every field's range, naming the first one outside it.
    pub fn validate(&self) -> Result<()> {
        if let Some(phi) = self.solid_fraction {
            check_solid_fraction(phi)?;
            for p in [Parameter::Tbar, Parameter::Beta, Parameter::Poisson] {
                p.check(p.name(), p.of(self).unwrap_or(f64::NAN))?;
            }
        }
        let c0 = Parameter::SpontaneousCurvature;
        c0.check(c0.name(), self.spontaneous_curvature)?;
        TriangleRule::dunavant(self.quadrature_degree)?;
        Ok(())
    }
}

/// Positions of the terms in [`Vesicle::terms`].
#[derive(Clone, Copy, Debug)]
pub struct TermIndex {
    pub bending: usize,
    pub strain: Option<usize>,
    pub fluid_area: usize,
    pub solid_area: Option<usize>,
    pub volume: usize,
}

/// The energies and constrained quantities of a state (unreduced, B_f = 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Energies {
    pub bending: f64,
    pub strain: f64,
    pub fluid_area: f64,
    pub solid_area: f64,
    pub volume: f64,
}

/// A discretized vesicle (see the module doc).
pub struct Vesicle {
    /// The parameters in force: those it was built with unless
    /// [`Vesicle::set_parameter`] changed one ([`Vesicle::parameters`]).
    parameters: Mutex<Parameters>,
    /// The moduli of `parameters`, read by the integrands.
    moduli: Arc<Moduli>,
    /// The control mesh (connectivity and the initial control points).
    pub mesh: TriMesh,
    pub surface: LoopSurface,
    /// The membrane's own rule on the same control net, for a solid with
    /// `membrane_quadrature = reduced` or `vertex` ([`Vesicle::surfaces`]).
    pub membrane_surface: Option<LoopSurface>,
    pub assembler: Assembler,
    pub solid: Option<Arc<SolidPart>>,
    pub terms: Vec<Box<dyn Integrand + Send>>,
    pub index: TermIndex,
    pub reduced: Reduced,
    /// A_f0: the fluid area held fixed.
    pub fluid_area_target: f64,
    /// Global Loop subdivisions of the control net since it was built on the input
    /// mesh ([`Vesicle::refined`]); part of the recipe.
    pub refinements: u32,
}

impl Vesicle {
    /// Builds the vesicle on a control mesh of the unit sphere (see the module doc).
    pub fn new(sphere: &TriMesh, parameters: Parameters) -> Result<Self> {
        parameters.validate()?;
        let (mesh, solid) = match parameters.solid_fraction {
            Some(phi) => {
                let (shape, domain) = flat_cap_start(sphere, phi)?;
                (
                    shape,
                    Some((domain.face_is_solid, domain.reference_vertices)),
                )
            }
            None if sphere.solid_labels().is_some() => {
                return Err(ModelError::Missing {
                    field: "solid_fraction",
                    how: "--solid-fraction PHI (or solid_fraction in the scene's [parameters]): the mesh is a composite net with a labelled solid",
                })
            }
            None => (sphere.clone(), None),
        };
        Self::on_control_net(mesh, solid, parameters, 0)
    }

    /// The same vesicle on a once Loop-subdivided control net (module doc): the
    /// initial shape and the solid's reference are subdivided, so their limit
    /// surfaces are unchanged; the four children of a solid face are solid. Every
    /// state of this vesicle is a state of the refined one
    /// ([`crate::subdivision::refine::subdivide_points`]).
    pub fn refined(&self) -> Result<Self> {
        let mesh = loop_subdivide(&self.mesh)?;
        let solid = match &self.solid {
            Some(s) => Some((
                s.is_solid.iter().flat_map(|&solid| [solid; 4]).collect(),
                subdivide_points(&self.mesh, &s.reference_points)?,
            )),
            None => None,
        };
        Self::on_control_net(mesh, solid, self.parameters(), self.refinements + 1)
    }

    /// This vesicle refined ([`Self::refined`]) and `state` carried onto the finer
    /// net: its control points subdivided (the same limit surface), γ and P as they
    /// are. The stabilization anchor of a coarse equilibrium does not carry over: a
    /// solve of the refined state starts with a fresh one.
    pub fn refined_with(&self, state: &State) -> Result<(Self, State)> {
        let x = subdivide_points(&self.mesh, &state.x)?;
        let refined = State {
            x,
            tension: state.tension,
            pressure: state.pressure,
        };
        Ok((self.refined()?, refined))
    }

    /// The vesicle on a control net `mesh` (its initial shape), with the solid's
    /// face mask and stress-free reference control points if any.
    fn on_control_net(
        mesh: TriMesh,
        solid: Option<(Vec<bool>, Vec<Vector3<f64>>)>,
        parameters: Parameters,
        refinements: u32,
    ) -> Result<Self> {
        if parameters.fluid_motion == FluidMotion::Radial {
            check_rays(&mesh.vertices)?;
        }
        if parameters.fluid_motion == FluidMotion::Ale && solid.is_none() {
            // The net's harmonic springs fix the fluid's points only up to the
            // sphere's conformal maps, which the solid's points pin
            // (crate::solve::ale, module doc).
            return Err(ModelError::Choice {
                field: "fluid_motion",
                value: "ale".into(),
                allowed: "stabilized or radial for a vesicle with no solid (ale needs a solid domain: give --solid-fraction or a composite net)",
            });
        }
        let rule = TriangleRule::dunavant(parameters.quadrature_degree)?;
        let surface = LoopSurface::new(&mesh, rule.clone())?;
        let assembler = Assembler::new(&surface);
        let (solid, membrane_surface) = match solid {
            Some((face_is_solid, reference)) => {
                let part = SolidPart::new(&surface, face_is_solid, &reference)?;
                match parameters.membrane_quadrature {
                    MembraneQuadrature::Full => (Some(Arc::new(part)), None),
                    MembraneQuadrature::Reduced => {
                        let reduced = LoopSurface::new(&mesh, TriangleRule::dunavant(1)?)?;
                        let part = part.with_membrane_rule(&reduced)?;
                        (Some(Arc::new(part)), Some(reduced))
                    }
                    MembraneQuadrature::Vertex => {
                        let vertex = LoopSurface::with_vertex_points(&mesh, rule.clone())?;
                        let part = part.with_vertex_membrane(&vertex)?;
                        (Some(Arc::new(part)), Some(vertex))
                    }
                }
            }
            None => (None, None),
        };
        let (fluid_area_target, total_area) = match (&solid, parameters.solid_fraction) {
            (Some(s), Some(phi)) => {
                let af = s.reference_area * (1.0 - phi) / phi;
                (af, af + s.reference_area)
            }
            _ => {
                let a = SurfaceIntegrals::of(&surface, &mesh.vertices)?.area;
                (a, a)
            }
        };
        let reduced = Reduced::new(1.0, total_area);
        let moduli = Arc::new(Moduli::new(ModuliValues::of(
            &parameters,
            &reduced,
            solid.is_some(),
        )));
        let mut terms: Vec<Box<dyn Integrand + Send>> = Vec::new();
        let mut push = |t: Box<dyn Integrand + Send>| {
            terms.push(t);
            terms.len() - 1
        };
        let bending = push(Box::new(Bending {
            moduli: moduli.clone(),
            is_solid: solid.clone(),
        }));
        let strain = solid.as_ref().map(|s| {
            push(Box::new(Membrane {
                moduli: moduli.clone(),
                solid: s.clone(),
            }))
        });
        let fluid_area = push(Box::new(area_of(solid.as_ref(), false)));
        let solid_area = solid
            .as_ref()
            .map(|s| push(Box::new(area_of(Some(s), true))));
        let volume = push(Box::new(enclosed_volume()));
        Ok(Vesicle {
            parameters: Mutex::new(parameters),
            moduli,
            mesh,
            surface,
            membrane_surface,
            assembler,
            solid,
            terms,
            index: TermIndex {
                bending,
                strain,
                fluid_area,
                solid_area,
                volume,
            },
            reduced,
            fluid_area_target,
            refinements,
        })
    }

    /// The parameters in force (module doc of [`super::parameter`]).
    pub fn parameters(&self) -> Parameters {
        *self.parameters.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The moduli every assembly reads now.
    pub fn moduli_values(&self) -> ModuliValues {
        self.moduli.get()
    }

    /// Y, the solid's 2D Young modulus in force (0 for a pure fluid).
    pub fn young_modulus(&self) -> f64 {
        self.moduli.young()
    }

    /// Changes one material parameter in place: the moduli every later assembly
    /// uses, and [`Self::parameters`]. Refused for v̄ (a constraint target, see
    /// [`super::Targets`]), for a solid's parameter on a pure fluid, and outside the
    /// parameter's range (the error names it and the range). Not to be called while
    /// another thread assembles this vesicle.
    pub fn set_parameter(&self, parameter: Parameter, value: f64) -> Result<()> {
        if parameter == Parameter::Vbar {
            return Err(ModelError::Choice {
                field: "parameter",
                value: "vbar".into(),
                allowed: "a material parameter (v̄ is the volume target, not a modulus)",
            });
        }
        if parameter.needs_solid() && self.solid.is_none() {
            return Err(ModelError::Missing {
                field: "solid_fraction",
                how: "a composite vesicle (--solid-fraction PHI): a pure fluid has no solid to vary t̄, β or ν of",
            });
        }
        parameter.check(parameter.name(), value)?;
        let mut p = self.parameters.lock().unwrap_or_else(|e| e.into_inner());
        parameter.set(&mut p, value);
        self.moduli
            .set(ModuliValues::of(&p, &self.reduced, self.solid.is_some()));
        Ok(())
    }

    pub fn n_vertices(&self) -> usize {
        self.surface.n_vertices()
    }

    /// Vertices that are control points of no solid element. Only there is the
    /// surface fluid to every order: tangential motions of these control points
    /// change no energy in the continuum limit (reparametrizations), while moving a
    /// control point of a solid element strains the solid.
    pub fn fluid_vertices(&self) -> Vec<bool> {
        let mut fluid = vec![true; self.n_vertices()];
        if let Some(solid) = &self.solid {
            for e in 0..self.surface.n_elements() {
                if solid.is_solid[e] {
                    for &c in self.surface.control_points(e) {
                        fluid[c as usize] = false;
                    }
                }
            }
        }
        fluid
    }

    /// The unit rays d_i of the fluid's control points for `fluid_motion = radial`
    /// ([`super`] module doc), from the origin through the control mesh's points
    /// (on solid vertices too, unused there); `None` for `stabilized`.
    pub fn fluid_rays(&self) -> Option<Vec<Vector3<f64>>> {
        (self.parameters().fluid_motion == FluidMotion::Radial)
            .then(|| self.mesh.vertices.iter().map(|p| p.normalize()).collect())
    }

    /// `x` with every fluid control point moved onto its ray (the nearest point of
    /// the ray, `d_i (d_i · x_i)`): the start of a radial solve. Unchanged for
    /// `stabilized`.
    pub fn onto_rays(&self, x: &mut [Vector3<f64>]) {
        if let Some(rays) = self.fluid_rays() {
            for ((p, d), fluid) in x.iter_mut().zip(&rays).zip(self.fluid_vertices()) {
                if fluid {
                    *p = d * d.dot(p);
                }
            }
        }
    }

    /// The [`Vesicle::assemble`] coefficients whose Hessian is that of the
    /// Lagrangian `L = E_bend + E_strain + γ A_f − P V` (the solid's area, an output,
    /// gets 0), written into `out` (one per term).
    pub fn lagrangian_coefficients(&self, tension: f64, pressure: f64, out: &mut [f64]) {
        let i = self.index;
        out.fill(0.0);
        out[i.bending] = 1.0;
        if let Some(k) = i.strain {
            out[k] = 1.0;
        }
        out[i.fluid_area] = tension;
        out[i.volume] = -pressure;
    }

    /// Names of the terms, in the order of [`TermIndex`].
    pub fn term_names(&self) -> Vec<&'static str> {
        let i = &self.index;
        let mut names = vec![""; self.terms.len()];
        names[i.bending] = "bending";
        names[i.fluid_area] = "fluid_area";
        names[i.volume] = "volume";
        if let Some(k) = i.strain {
            names[k] = "strain";
        }
        if let Some(k) = i.solid_area {
            names[k] = "solid_area";
        }
        names
    }

    /// The integrands as trait objects, in the order of [`TermIndex`].
    pub fn integrands(&self) -> Vec<&dyn Integrand> {
        self.terms
            .iter()
            .map(|t| t.as_ref() as &dyn Integrand)
            .collect()
    }

    /// The surfaces of the quadrature rules of the terms: the main rule, then the
    /// membrane's own one if any (at [`super::MEMBRANE_RULE`]).
    pub fn surfaces(&self) -> Vec<&LoopSurface> {
        std::iter::once(&self.surface)
            .chain(self.membrane_surface.as_ref())
            .collect()
    }

    /// Buffers for [`Vesicle::assemble`].
    pub fn workspace(&self) -> Assembly {
        self.assembler
            .workspace(self.terms.len(), self.surface.n_elements())
    }

    /// Values (and derivatives up to `order`) of all terms at control points `x`;
    /// the Hessian is that of Σ_t `coefficients[t]` F_t.
    pub fn assemble(
        &self,
        x: &[Vector3<f64>],
        coefficients: &[f64],
        order: Order,
        ws: &mut Assembly,
    ) {
        self.assembler.assemble_on(
            &self.surfaces(),
            x,
            &self.integrands(),
            coefficients,
            order,
            ws,
        );
    }

    /// The energies and constrained quantities at `x`.
    pub fn energies(&self, x: &[Vector3<f64>]) -> Energies {
        let mut ws = self.workspace();
        let zeros = vec![0.0; self.terms.len()];
        self.assemble(x, &zeros, Order::Value, &mut ws);
        self.energies_from(&ws)
    }

    /// Reads the energies out of an assembled workspace.
    pub fn energies_from(&self, ws: &Assembly) -> Energies {
        let i = &self.index;
        Energies {
            bending: ws.values[i.bending],
            strain: i.strain.map_or(0.0, |k| ws.values[k]),
            fluid_area: ws.values[i.fluid_area],
            solid_area: i.solid_area.map_or(0.0, |k| ws.values[k]),
            volume: ws.values[i.volume],
        }
    }
}
