//! The physical saddle escape of `Mode::Minimize` (module doc of
//! vesicle::solve::newton, step 4): from an axisymmetric saddle with an unstable
//! m = 2 pair the minimizer moves along the pair, solves again and returns a stable
//! state of lower energy; `Mode::Stationary` and exact restarts still return the
//! saddle (continuation follows unstable branches).

mod common;

use common::states::{composite_vesicle, fluid_to};
use nalgebra::{Matrix3, Vector3};
use vesicle::geometry::SurfacePoint;
use vesicle::model::Targets;
use vesicle::model::Vesicle;
use vesicle::solve::newton::{Equilibrium, Mode, NewtonSettings, NewtonSolver};

/// Ē = (E_bend + E_strain)/8πB_f.
fn energy(v: &Vesicle, eq: &Equilibrium) -> f64 {
    v.reduced.energy(eq.energies.bending + eq.energies.strain)
}

fn no_physical_escape() -> NewtonSettings {
    NewtonSettings {
        max_physical_escapes: 0,
        ..NewtonSettings::default()
    }
}

/// Eigenvalues (ascending) of the area-weighted gyration tensor of the limit surface
/// about its centroid: a prolate has one large and two equal small ones, an oblate
/// two equal large ones and one small.
fn gyration(v: &Vesicle, x: &[Vector3<f64>]) -> [f64; 3] {
    let s = &v.surface;
    let points: Vec<(f64, Vector3<f64>)> = (0..s.n_elements())
        .flat_map(|e| {
            (0..s.n_quadrature_points(e)).map(move |q| {
                let p = SurfacePoint::from_jet(&s.jet(e, q, x)).unwrap();
                (s.weight(e, q) * p.area_element, p.position)
            })
        })
        .collect();
    let area: f64 = points.iter().map(|(w, _)| w).sum();
    let centre = points.iter().fold(Vector3::zeros(), |c, (w, p)| c + *w * p) / area;
    let tensor = points.iter().fold(Matrix3::zeros(), |t, (w, p)| {
        let d = p - centre;
        t + *w * d * d.transpose()
    }) / area;
    let mut e: Vec<f64> = tensor.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(f64::total_cmp);
    [e[0], e[1], e[2]]
}

/// Bending anisotropy of the solid, ⟨(κ₁ − κ₂)²⟩/⟨(κ₁ + κ₂)²⟩ = ⟨H² − K⟩/⟨H²⟩ over
/// its area: 0 for a spherical cap (umbilic), 1 for a cylindrical roll (K = 0), and
/// the area-mean principal curvatures (R units) ⟨κ_max⟩, ⟨κ_min⟩ by |κ|.
fn solid_bending(v: &Vesicle, x: &[Vector3<f64>]) -> (f64, f64, f64) {
    let s = &v.surface;
    let solid = v.solid.as_ref().expect("a composite");
    let radius = v.reduced.radius;
    let (mut area, mut h2, mut k, mut big, mut small) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for e in (0..s.n_elements()).filter(|&e| solid.is_solid[e]) {
        for q in 0..s.n_quadrature_points(e) {
            let p = SurfacePoint::from_jet(&s.jet(e, q, x)).unwrap();
            let w = s.weight(e, q) * p.area_element;
            let (hh, kk) = (p.mean_curvature, p.gaussian_curvature);
            let root = (hh * hh - kk).max(0.0).sqrt();
            let (k1, k2) = (hh - root, hh + root);
            let (kmax, kmin) = if k1.abs() >= k2.abs() {
                (k1, k2)
            } else {
                (k2, k1)
            };
            area += w;
            h2 += w * hh * hh;
            k += w * kk;
            big += w * kmax.abs();
            small += w * kmin.abs();
        }
    }
    ((h2 - k) / h2, big / area * radius, small / area * radius)
}

#[test]
fn minimizer_leaves_the_fluid_oblate_saddle_for_a_stable_lower_state() {
    // Level 3, v̄ = 0.9, from the aspect-0.6 oblate: without the physical escape the
    // minimizer stops at the oblate saddle (the m = 2 pair, λ̄ ≈ −4.6).
    let (v, saddle) = fluid_to(3, 0.6, 0.9, no_physical_escape());
    assert_eq!(saddle.n_neg, 2);
    let (_, eq) = fluid_to(3, 0.6, 0.9, NewtonSettings::default());
    assert!(eq.last.residual < 1e-10, "{:?}", eq.last);
    assert!(eq.smaller_theta_failure.is_none() && eq.escape_failure.is_none());
    assert_eq!(eq.physical_escapes, 1, "{eq:?}");
    assert_eq!(eq.history.iter().filter(|h| h.escape).count(), 1);
    assert_eq!(eq.n_neg, 0, "stable");
    let (before, after) = (energy(&v, &saddle), energy(&v, &eq));
    eprintln!("oblate saddle Ē = {before}, after the escape Ē = {after}");
    assert!(after < before - 1e-3, "Ē {after} vs the saddle's {before}");
    // A prolate: one long axis, the other two equal.
    let g = gyration(&v, &eq.state.x);
    let o = gyration(&v, &saddle.state.x);
    eprintln!("gyration: saddle {o:?}, after {g:?}");
    assert!(g[2] > 1.5 * g[1] && g[1] < 1.05 * g[0], "{g:?}");
    assert!(o[1] > 1.5 * o[0] && o[2] < 1.05 * o[1], "{o:?}");
}

#[test]
fn stationary_mode_and_restarts_still_return_the_oblate_saddle() {
    let stationary = NewtonSettings {
        mode: Mode::Stationary,
        ..NewtonSettings::default()
    };
    let (v, saddle) = fluid_to(3, 0.6, 0.9, stationary);
    assert_eq!(saddle.n_neg, 2);
    assert_eq!((saddle.physical_escapes, saddle.escapes), (0, 0));
    // An exact restart, even with the minimizer's settings, is its own solution.
    let mut solver = NewtonSolver::new(&v, NewtonSettings::default()).unwrap();
    let targets = Targets {
        fluid_area: saddle.energies.fluid_area,
        volume: saddle.energies.volume,
    };
    let again = solver
        .restart(saddle.state.clone(), &saddle.anchor, targets)
        .unwrap();
    assert_eq!(again.iterations(), 0);
    assert_eq!((again.n_neg, again.physical_escapes), (2, 0));
    assert_eq!(again.state, saddle.state);
}

#[test]
fn minimizer_leaves_the_axisymmetric_composite_saddle_at_tbar_1e_2() {
    // Φ = 0.15, t̄ = 1e-2, β = 1, v̄ = 0.95, level 3 from the flat cap. The θ = 1e-4
    // level after the escape does not converge (module doc); 100 iterations per
    // level instead of 300 make that failure cheaper, the result is the same.
    let v = composite_vesicle(3, 1e-2);
    let targets = Targets {
        fluid_area: v.fluid_area_target,
        volume: v.reduced.volume_at(0.95),
    };
    let solve = |settings: NewtonSettings| {
        let mut solver = NewtonSolver::new(&v, settings).unwrap();
        let start = solver.start_at(&v.mesh.vertices);
        solver.solve(start, targets).unwrap()
    };
    let saddle = solve(no_physical_escape());
    assert_eq!(saddle.n_neg, 2);
    let eq = solve(NewtonSettings {
        max_iterations: 100,
        ..NewtonSettings::default()
    });
    assert!(eq.last.residual < 1e-10, "{:?}", eq.last);
    assert!(
        eq.physical_escapes >= 1 && eq.escape_failure.is_none(),
        "{eq:?}"
    );
    assert_eq!(eq.n_neg, 0, "stable");
    let (before, after) = (energy(&v, &saddle), energy(&v, &eq));
    let (a0, kmax0, kmin0) = solid_bending(&v, &saddle.state.x);
    let (a, kmax, kmin) = solid_bending(&v, &eq.state.x);
    eprintln!(
        "composite saddle Ē = {before} (solid anisotropy {a0}, ⟨|κ|⟩R {kmax0}, {kmin0}); \
         after Ē = {after} (anisotropy {a}, ⟨|κ|⟩R {kmax}, {kmin}); gyration {:?} -> {:?}; \
         {} iterations, θ = {}",
        gyration(&v, &saddle.state.x),
        gyration(&v, &eq.state.x),
        eq.iterations(),
        eq.last.tangential_stiffness
    );
    assert!(after < before - 1e-3, "Ē {after} vs the saddle's {before}");
    // Quasi-prolate, with the solid bent mostly about one direction (a roll): its
    // larger principal curvature is ~5 times the smaller one on average (measured
    // 1.16/R and 0.24/R; anisotropy 0.43 against the saddle's 0.26).
    let g = gyration(&v, &eq.state.x);
    assert!(g[2] > 1.5 * g[1], "{g:?}");
    assert!(
        a > a0 + 0.1 && kmax > 3.0 * kmin,
        "{a} vs {a0}; {kmax} {kmin}"
    );
}
