//! A point of the constrained problem and what is measured on it: the control points
//! X with the multipliers γ (tension) and P (pressure), the constraint targets
//! A_f0 and V0, and two per-vertex quantities of the limit surface that the solver
//! and the stability analysis weigh displacements with: the lumped area
//! m_i = Σ_{faces f ∋ i} A_f/3 and the limit normal n_i; and the state's scalars in
//! the reduced groups of docs/conventions.md, the one list every report, table and
//! run file of a state is made from.

use super::{Energies, Vesicle};
use nalgebra::Vector3;

/// The constraint targets A_f0 and V0.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Targets {
    pub fluid_area: f64,
    pub volume: f64,
}

impl Targets {
    /// The vesicle's own fluid area A_f0 and the volume V0 = v̄·4πR³/3 of reduced
    /// volume `vbar` (R from the reference area, see [`super::Reduced`]).
    pub fn at(vesicle: &Vesicle, vbar: f64) -> Self {
        Targets {
            fluid_area: vesicle.fluid_area_target,
            volume: vesicle.reduced.volume_at(vbar),
        }
    }
}

/// A point of the constrained problem.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub x: Vec<Vector3<f64>>,
    /// γ (unreduced).
    pub tension: f64,
    /// P (unreduced).
    pub pressure: f64,
}

/// The reduced scalars of a state (docs/conventions.md): v̄ = V/(4πR³/3),
/// Ē = (E_bend + E_strain)/8πB_f with its two parts, γ̄ = γR²/B_f, the strain
/// tension γ̃ = t̄²γ̄/(βΦ) of a composite, and P̄ = PR³/B_f.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ReducedScalars {
    pub vbar: f64,
    pub energy: f64,
    pub bending: f64,
    pub strain: f64,
    pub tension: f64,
    /// Only with a solid.
    pub strain_tension: Option<f64>,
    pub pressure: f64,
}

impl ReducedScalars {
    /// Their names, in the order of the run file's branch table.
    pub const NAMES: [&'static str; 7] = [
        "vbar",
        "energy",
        "bending",
        "strain",
        "tension",
        "strain_tension",
        "pressure",
    ];

    /// The scalars of `state` of `vesicle`, whose energies are `energies`.
    pub fn of(vesicle: &Vesicle, energies: &Energies, state: &State) -> Self {
        let r = &vesicle.reduced;
        let tension = r.tension(state.tension);
        ReducedScalars {
            vbar: r.volume(energies.volume),
            energy: r.energy(energies.bending + energies.strain),
            bending: r.energy(energies.bending),
            strain: r.energy(energies.strain),
            tension,
            strain_tension: vesicle.parameters().strain_tension(tension),
            pressure: r.pressure(state.pressure),
        }
    }
}

impl State {
    /// The state from its unknowns u = (x₀, y₀, z₀, x₁, …, γ, P), the order of the
    /// continuation problem.
    pub fn from_unknowns(u: &[f64]) -> Self {
        let n = u.len() - 2;
        State {
            x: u[..n]
                .chunks_exact(3)
                .map(|p| Vector3::new(p[0], p[1], p[2]))
                .collect(),
            tension: u[n],
            pressure: u[n + 1],
        }
    }

    /// The unknowns u = (x₀, y₀, z₀, x₁, …, γ, P).
    pub fn unknowns(&self) -> Vec<f64> {
        let mut u: Vec<f64> = self.x.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        u.push(self.tension);
        u.push(self.pressure);
        u
    }
}

/// Lumped area per vertex: a third of each incident face's limit-surface area.
pub fn lumped_areas(v: &Vesicle, x: &[Vector3<f64>]) -> Vec<f64> {
    let s = &v.surface;
    let mut area = vec![0.0; x.len()];
    for e in 0..s.n_elements() {
        let a: f64 = (0..s.n_quadrature_points(e))
            .map(|q| {
                let j = s.jet(e, q, x);
                s.weight(e, q) * j.vec(1).cross(&j.vec(2)).norm()
            })
            .sum();
        for &c in &s.face(e) {
            area[c as usize] += a / 3.0;
        }
    }
    area
}

/// Limit-surface unit normals at the vertices (from the limit tangent masks
/// Σ cos(2πk/n) x_k, Σ sin(2πk/n) x_k over the counter-clockwise one-ring).
pub fn limit_normals(v: &Vesicle, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let top = v.mesh.topology();
    (0..x.len() as u32)
        .map(|i| {
            let ring = top.one_ring(i);
            let n = ring.len() as f64;
            let (mut t1, mut t2) = (Vector3::zeros(), Vector3::zeros());
            for (k, &u) in ring.iter().enumerate() {
                let a = 2.0 * std::f64::consts::PI * k as f64 / n;
                t1 += a.cos() * x[u as usize];
                t2 += a.sin() * x[u as usize];
            }
            let c = t1.cross(&t2);
            let len = c.norm();
            if len > 0.0 {
                c / len
            } else {
                Vector3::zeros()
            }
        })
        .collect()
}
