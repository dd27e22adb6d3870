//! Stability of equilibria (vesicle::stability): the reduced Hessian is the
//! restriction of the control-point Hessian; shift-invert Lanczos agrees with a
//! dense generalized eigensolver; the inertia certificate finds the partner of a
//! double eigenvalue; the count n_neg separates stable from unstable states, and an
//! instability it reports is confirmed by the energy alone.

mod common;

use common::dense::{dense_eigenvalues, dense_residual};
use common::states::{composite, fluid_at, fluid_to};
use common::Rng;
use nalgebra::Vector3;
use vesicle::energy::Order;
use vesicle::model::{Parameters, State, Targets, Vesicle};
use vesicle::numerics::linear::symmetric_product;
use vesicle::solve::newton::{Equilibrium, Mode, NewtonSettings, NewtonSolver};
use vesicle::stability::{Stability, StabilityError, StabilitySettings};

fn flat(u: &[Vector3<f64>]) -> Vec<f64> {
    u.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The lowest six Lanczos eigenvalues against the dense ones, the count n_neg
/// against the dense count, and the eigenvectors' properties.
fn assert_matches_dense(v: &Vesicle, eq: &Equilibrium) {
    let mut stability = Stability::new(v).unwrap();
    let p = stability.reduced_problem(&eq.state).unwrap();
    let dense = dense_eigenvalues(&stability, &p);
    let spectrum = stability.lowest(&eq.state, 6, None).unwrap();
    // Measured (`cargo test --release --test stability -- --nocapture`, temporary
    // print): Lanczos against dense ≤ 4.3e-14 relative, residuals ≤ 1.9e-11 (the
    // composite and the fluid prolate). Tolerances 5-7x over.
    for (l, d) in spectrum.eigenvalues.iter().zip(&dense) {
        assert!(
            (l - d).abs() <= 3e-13 * d.abs().max(1.0),
            "Lanczos {:?} vs dense {:?}",
            spectrum.eigenvalues,
            &dense[..6]
        );
    }
    let eps = stability.settings.zero_tolerance;
    let dense_negative = dense.iter().filter(|&&d| d < -eps).count();
    assert_eq!(stability.count_negative(&eq.state).unwrap(), dense_negative);
    assert_eq!(
        eq.n_neg, dense_negative,
        "the solver reports the physical count"
    );
    assert_eq!(spectrum.certificate.below_pole, 0);
    assert!(spectrum.certificate.below_upper >= 6);
    assert!(
        spectrum.residuals.iter().all(|&r| r < 1e-10),
        "{spectrum:?}"
    );
    // Eigenvectors: M-orthonormal, tangent to the constraint manifold (checked with
    // the full, unreduced constraint gradients) and M-orthogonal to the rigid modes.
    let n = stability.space().dim();
    let reduced: Vec<Vec<f64>> = spectrum
        .vectors
        .iter()
        .map(|u| {
            let mut q = vec![0.0; n];
            stability.space().restrict(&p.normals, &flat(u), &mut q);
            q
        })
        .collect();
    let m_dot = |x: &[f64], y: &[f64]| -> f64 {
        x.iter()
            .zip(y)
            .zip(&p.mass)
            .map(|((x, y), m)| m * x * y)
            .sum()
    };
    for (a, qa) in reduced.iter().enumerate() {
        for (b, qb) in reduced.iter().enumerate() {
            let expected = if a == b { 1.0 } else { 0.0 };
            assert!((m_dot(qa, qb) - expected).abs() < 1e-10, "vectors {a}, {b}");
        }
        for c in &p.constraints {
            assert!(
                m_dot(qa, c).abs() < 1e-10,
                "vector {a} against a constraint"
            );
        }
    }
    let mut ws = v.workspace();
    v.assemble(
        &eq.state.x,
        &vec![0.0; v.terms.len()],
        Order::Gradient,
        &mut ws,
    );
    let i = v.index;
    for (a, u) in spectrum.vectors.iter().enumerate() {
        let u = flat(u);
        for g in [&ws.gradients[i.fluid_area], &ws.gradients[i.volume]] {
            let scale = dot(g, g).sqrt() * dot(&u, &u).sqrt();
            assert!(
                dot(g, &u).abs() < 1e-9 * scale,
                "vector {a} leaves the manifold"
            );
        }
    }
}

#[test]
fn reduced_hessian_is_the_restriction_of_the_control_point_hessian() {
    // A composite at its flat-cap start (any state will do): normal coordinates on
    // fluid vertices, full ones on solid vertices.
    let v = common::states::composite_vesicle(2, 0.1);
    let state = State {
        x: v.mesh.vertices.clone(),
        tension: 0.3,
        pressure: -0.7,
    };
    let mut stability = Stability::new(&v).unwrap();
    let space = stability.space().clone();
    let nv = v.n_vertices();
    let solid = (0..nv).filter(|&i| space.is_full(i)).count();
    assert!(solid > 0 && solid < nv);
    assert_eq!(space.dim(), nv + 2 * solid);
    let p = stability.reduced_problem(&state).unwrap();

    let mut ws = v.workspace();
    let mut coefficients = vec![0.0; v.terms.len()];
    v.lagrangian_coefficients(state.tension, state.pressure, &mut coefficients);
    v.assemble(&state.x, &coefficients, Order::Hessian, &mut ws);
    let pattern = v.assembler.pattern();
    let mut rng = Rng(11);
    let n = space.dim();
    let (a, b): (Vec<f64>, Vec<f64>) = (0..n).map(|_| (rng.next(), rng.next())).unzip();
    // bᵀ H_T a against (T b)ᵀ H (T a).
    let mut ha = vec![0.0; n];
    symmetric_product(space.col_ptr(), space.row_idx(), &p.hessian, &a, &mut ha);
    let (ta, tb) = (
        flat(&space.extend(&p.normals, &a)),
        flat(&space.extend(&p.normals, &b)),
    );
    let mut hta = vec![0.0; 3 * nv];
    symmetric_product(
        pattern.col_ptr(),
        pattern.row_idx(),
        &ws.hessian,
        &ta,
        &mut hta,
    );
    let (reduced, full) = (dot(&b, &ha), dot(&tb, &hta));
    assert!(
        (reduced - full).abs() < 1e-11 * dot(&tb, &tb).sqrt() * dot(&hta, &hta).sqrt(),
        "{reduced} vs {full}"
    );
    // Tᵀ T = I: restricting an extended vector gives it back.
    let mut back = vec![0.0; n];
    space.restrict(&p.normals, &ta, &mut back);
    assert!(back.iter().zip(&a).all(|(x, y)| (x - y).abs() < 1e-14));
    // Constraint directions: M-orthonormal, the first two along M⁻¹Tᵀ∇A_f, M⁻¹Tᵀ∇V.
    let m_dot = |x: &[f64], y: &[f64]| -> f64 {
        x.iter()
            .zip(y)
            .zip(&p.mass)
            .map(|((x, y), m)| m * x * y)
            .sum()
    };
    for (i, c) in p.constraints.iter().enumerate() {
        for (j, d) in p.constraints.iter().enumerate() {
            let expected = if i == j { 1.0 } else { 0.0 };
            assert!((m_dot(c, d) - expected).abs() < 1e-12);
        }
    }
    // ⟨c_0, a⟩_M ∝ ∇A_f · T a.
    let ratio = m_dot(&p.constraints[0], &a) / dot(&ws.gradients[v.index.fluid_area], &ta);
    let ratio_b = m_dot(&p.constraints[0], &b) / dot(&ws.gradients[v.index.fluid_area], &tb);
    assert!(
        (ratio - ratio_b).abs() < 1e-10 * ratio.abs(),
        "{ratio} {ratio_b}"
    );
    // The six rigid motions of the solid-carrying shape all keep a normal part.
    assert_eq!(p.rigid_modes, 6);
}

#[test]
fn lanczos_matches_dense_on_a_fluid_prolate() {
    let (v, eq) = fluid_to(2, 1.5, 0.9, NewtonSettings::default());
    assert_matches_dense(&v, &eq);
}

#[test]
fn lanczos_matches_dense_on_a_composite() {
    let (v, eq) = composite(2, 0.1, NewtonSettings::default());
    assert_matches_dense(&v, &eq);
}

#[test]
fn the_certificate_finds_the_partner_of_a_double_eigenvalue() {
    // The prolate's lowest mode is an O(2) pair (m = 2, split by the mesh only in
    // the last digits). Asked for one eigenvalue, a single Krylov space yields one
    // member; the inertia count just above it says two, and a second run, locked to
    // the first vector, finds the other.
    let (v, eq) = fluid_to(2, 1.5, 0.9, NewtonSettings::default());
    let mut stability = Stability::new(&v).unwrap();
    let pair = stability.lowest(&eq.state, 2, None).unwrap();
    let (a, b) = (pair.eigenvalues[0], pair.eigenvalues[1]);
    assert!((a - b).abs() < 1e-9 * a.abs() && a > 1.0, "{a} {b}");

    let one = stability.lowest(&eq.state, 1, None).unwrap();
    assert_eq!(one.stats.runs, 2, "{:?}", one.stats);
    assert_eq!(one.certificate.below_upper, 2);
    assert!((one.eigenvalues[0] - a).abs() < 1e-9 * a);

    // Without the second start vector the miss is reported, not returned.
    stability.settings = StabilitySettings {
        max_start_vectors: 1,
        ..StabilitySettings::default()
    };
    match stability.lowest(&eq.state, 1, None) {
        Err(StabilityError::Certificate { counted, found, .. }) => {
            assert_eq!((counted, found), (2, 1))
        }
        other => panic!("expected a certificate failure, got {other:?}"),
    }
}

/// Azimuthal Fourier moduli |Σ_v m_v φ_v e^{i m ϕ_v}|, m = 0..=6, of a normal
/// displacement field (ϕ the angle about the z axis).
fn azimuthal_moduli(
    x: &[Vector3<f64>],
    u: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    mass: &[f64],
) -> Vec<f64> {
    (0..=6)
        .map(|m| {
            let (mut re, mut im) = (0.0, 0.0);
            for v in 0..x.len() {
                let phi = u[v].dot(&normals[v]) * mass[v];
                let angle = m as f64 * x[v].y.atan2(x[v].x);
                re += phi * angle.cos();
                im += phi * angle.sin();
            }
            re.hypot(im)
        })
        .collect()
}

#[test]
fn fluid_prolate_is_stable_and_oblate_is_a_saddle_at_vbar_0_9() {
    // Level 3. The prolate is the stable branch. The oblate at v̄ = 0.9 is unstable
    // to the pair of m = 2 (ellipsoidal) modes: near the sphere the l = 2 energy on
    // the sphere of fixed v̄ is a cubic invariant whose minimum is the prolate and
    // whose maximum is the oblate (see the module doc of vesicle::stability). The
    // old count (stabilized Hessian) reported 13 here.
    let (v, prolate) = fluid_to(3, 1.5, 0.9, NewtonSettings::default());
    let mut stability = Stability::new(&v).unwrap();
    assert_eq!(prolate.n_neg, 0);
    let s = stability.lowest(&prolate.state, 2, None).unwrap();
    assert!(s.eigenvalues[0] > 1.0, "{:?}", s.eigenvalues);
    // Nothing near zero: the rigid and tangential near-zero modes are gone.
    assert_eq!(stability.count_below(&prolate.state, 1.0).unwrap(), 0);

    let stationary = NewtonSettings {
        mode: Mode::Stationary,
        ..NewtonSettings::default()
    };
    let (v, oblate) = fluid_to(3, 0.6, 0.9, stationary);
    let mut stability = Stability::new(&v).unwrap();
    assert_eq!(
        oblate.n_neg, 2,
        "stabilized count {}",
        oblate.stabilized_n_neg
    );
    assert_eq!(stability.count_below(&oblate.state, -1.0).unwrap(), 2);
    assert_eq!(stability.count_below(&oblate.state, 1.0).unwrap(), 2);
    let s = stability.lowest(&oblate.state, 3, None).unwrap();
    let a = assert_unstable_pair(&s.eigenvalues);
    assert!(s.eigenvalues[2] > 1.0);
    assert_eq!(s.n_below_shift, 2);

    let p = stability.reduced_problem(&oblate.state).unwrap();
    let x = &oblate.state.x;
    for u in &s.vectors[..2] {
        // The unstable pair is azimuthal order 2.
        let moduli = azimuthal_moduli(x, u, &p.normals, &p.mass);
        let others = moduli
            .iter()
            .enumerate()
            .filter(|&(m, _)| m != 2)
            .map(|(_, c)| *c)
            .fold(0.0, f64::max);
        // Measured as above: the m = 2 modulus 2.4e11 times the others.
        assert!(moduli[2] > 1e10 * others, "{moduli:?}");

        // The energy alone confirms it: the second difference of the Lagrangian
        // along the (M-normalized) mode is λ, negative.
        let lagrangian = |s: f64| -> f64 {
            let y: Vec<Vector3<f64>> = x.iter().zip(u).map(|(p, d)| p + s * d).collect();
            let e = v.energies(&y);
            e.bending + oblate.state.tension * e.fluid_area - oblate.state.pressure * e.volume
        };
        let largest = u.iter().map(|d| d.norm()).fold(0.0, f64::max);
        let h = 1e-3 * v.reduced.radius / largest;
        let second = (lagrangian(h) - 2.0 * lagrangian(0.0) + lagrangian(-h)) / (h * h);
        let lambda = a * p.unit;
        // Measured as above: 5.1e-6 relative (the O(h²) of the difference); 6x.
        assert!(
            (second - lambda).abs() < 3e-5 * lambda.abs(),
            "second difference {second} vs λ {lambda}"
        );
    }
    // Further down the branch (v̄ < 0.75) the pair is stable: the oblate at v̄ = 0.7
    // is asserted stable in tests/newton.rs.
}

/// The two lowest eigenvalues are a clearly negative, nearly degenerate pair (an
/// O(2)-symmetric shape's unstable mode and its rotated copy); returns the lowest.
/// Measured as above: split by 2.5e-13 (fluid oblate) and 1.3e-13 (composite saddle)
/// relative, the icosphere's 5-fold axis keeping the pair double; 8x.
fn assert_unstable_pair(eigenvalues: &[f64]) -> f64 {
    let (a, b) = (eigenvalues[0], eigenvalues[1]);
    assert!(
        a < -1.0 && (a - b).abs() < 2e-12 * a.abs(),
        "{eigenvalues:?}"
    );
    a
}

#[test]
fn the_axisymmetric_composite_saddle_is_unstable() {
    // Φ = 0.15, t̄ = 0.1, level 3: from the flat cap, Newton without escapes converges
    // to the axisymmetric equilibrium, a saddle with a pair of unstable modes; the
    // minimizer leaves it and ends at a stable state (asserted in tests/newton.rs).
    let saddle_only = NewtonSettings {
        max_escapes: 0,
        max_physical_escapes: 0,
        ..NewtonSettings::default()
    };
    let (v, saddle) = composite(3, 0.1, saddle_only);
    assert_eq!((saddle.escapes, saddle.physical_escapes), (0, 0));
    assert_eq!(saddle.n_neg, 2);
    let mut stability = Stability::new(&v).unwrap();
    let s = stability.lowest(&saddle.state, 3, None).unwrap();
    assert_unstable_pair(&s.eigenvalues);
    assert!(s.eigenvalues[2] > 0.0);
}

/// The fluid oblate at v̄ = 0.9 on level 2 (the unstable pair at λ̄ ≈ −3.89, module
/// doc of vesicle::stability) built on the unit sphere's net scaled by `size`.
fn oblate_of_size(size: f64) -> (Vesicle, Equilibrium) {
    let mut mesh = common::icosphere(2).ellipsoid(0.6);
    mesh.vertices.iter_mut().for_each(|p| *p *= size);
    let v = Vesicle::new(&mesh, Parameters::default()).unwrap();
    let stationary = NewtonSettings {
        mode: Mode::Stationary,
        ..NewtonSettings::default()
    };
    fluid_at(v, 0.9, stationary)
}

#[test]
fn n_neg_counts_below_minus_epsilon_in_reduced_units_once_per_state_and_tolerance() {
    // The bending energy is scale-free, so the oblate 3 or 1/100 times as large has
    // the same reduced spectrum λ̄ = λR⁴/B_f while its unit B_f/R⁴ is 1/81 or 1e8
    // times the first's: a count that mixed reduced and unreduced shifts or
    // tolerances would differ, and so would a singularity test of the constraints'
    // Schur complement (entries ∝ R⁴) that was not relative to its size.
    let mut spectra = Vec::new();
    for size in [1.0, 3.0, 0.01] {
        let (v, oblate) = oblate_of_size(size);
        assert_eq!(oblate.n_neg, 2, "size {size}");
        let mut stability = Stability::new(&v).unwrap();
        let spectrum = stability.lowest(&oblate.state, 3, None).unwrap();
        // The spectrum's count of factorizations is the factor's own.
        assert_eq!(
            spectrum.stats.factorizations,
            stability.linear_solver().factorizations
        );
        // The pole is −ε moved down by whole decades of the unit (−ε − 1 still has the
        // pair below it, −ε − 10 has nothing), at exactly that shift.
        let pole = -StabilitySettings::default().zero_tolerance - 10.0;
        assert!(
            (spectrum.certificate.pole - pole).abs() < 1e-13 * pole.abs()
                && spectrum.certificate.below_pole == 0,
            "size {size}: {:?}",
            spectrum.certificate
        );
        let pair = assert_unstable_pair(&spectrum.eigenvalues).abs();
        let third = spectrum.eigenvalues[2];
        assert!(third > 0.0, "size {size}: {:?}", spectrum.eigenvalues);

        // Once per state and tolerance: the second count is the first's, unfactored.
        assert_eq!(stability.count_negative(&oblate.state).unwrap(), 2);
        let factored = stability.linear_solver().factorizations;
        assert_eq!(stability.count_negative(&oblate.state).unwrap(), 2);
        assert_eq!(stability.linear_solver().factorizations, factored);

        // ε in units of B_f/R⁴: inside the gap the pair still counts; beyond the pair
        // nothing does (the count is below −ε, not below +ε, which would take the
        // pair and every eigenvalue under ε).
        stability.settings.zero_tolerance = 0.5 * pair;
        assert_eq!(stability.count_negative(&oblate.state).unwrap(), 2);
        stability.settings.zero_tolerance = 1.5 * pair;
        assert_eq!(stability.count_negative(&oblate.state).unwrap(), 0);
        assert!(stability.linear_solver().factorizations > factored);
        // Shifts in reduced units too.
        assert_eq!(
            stability.count_below(&oblate.state, -0.5 * pair).unwrap(),
            2
        );
        assert_eq!(
            stability.count_below(&oblate.state, -1.5 * pair).unwrap(),
            0
        );
        assert_eq!(
            stability
                .count_below(&oblate.state, 0.5 * (third - pair))
                .unwrap(),
            2
        );

        // Another state of the same vesicle at the same tolerance is counted afresh:
        // the oblate at v̄ = 0.7 is stable (tests/newton.rs).
        stability.settings.zero_tolerance = StabilitySettings::default().zero_tolerance;
        let deflated = {
            let mut solver = NewtonSolver::new(&v, NewtonSettings::default()).unwrap();
            let start = solver.start_at(&oblate.state.x);
            let targets = Targets {
                fluid_area: oblate.energies.fluid_area,
                volume: v.reduced.volume_at(0.7),
            };
            solver.solve(start, targets).unwrap()
        };
        assert_eq!(deflated.n_neg, 0);
        assert_eq!(stability.count_negative(&deflated.state).unwrap(), 0);
        assert_eq!(stability.count_negative(&oblate.state).unwrap(), 2);
        spectra.push(spectrum.eigenvalues);
    }
    println!("spectra {spectra:?}");
    for other in &spectra[1..] {
        for (a, b) in spectra[0].iter().zip(other) {
            // Measured (`cargo test --release --test stability -- n_neg_counts
            // --nocapture`): 2.5e-14 relative at most; 40x.
            assert!((a - b).abs() < 1e-12 * a.abs(), "{spectra:?}");
        }
    }
}

#[test]
fn each_reported_residual_is_the_weinstein_bound_of_its_pair() {
    // Lanczos stopped early (tolerance 1e-3 in its own metric, a 7-vector basis) leaves
    // residuals far above round-off; each reported one is the dense least-squares
    // residual of its pair, and an exact eigenvalue lies within it (Weinstein).
    let (v, oblate) = oblate_of_size(1.0);
    let loose = StabilitySettings {
        tolerance: 1e-3,
        krylov_dimension: 7,
        max_relative_residual: 1.0,
        ..StabilitySettings::default()
    };
    let mut stability = Stability::with_settings(&v, loose).unwrap();
    let p = stability.reduced_problem(&oblate.state).unwrap();
    let dense = dense_eigenvalues(&stability, &p);
    let spectrum = stability.lowest(&oblate.state, 3, None).unwrap();
    let n = stability.space().dim();
    for ((u, &lambda), &reported) in spectrum
        .vectors
        .iter()
        .zip(&spectrum.eigenvalues)
        .zip(&spectrum.residuals)
    {
        let mut q = vec![0.0; n];
        stability.space().restrict(&p.normals, &flat(u), &mut q);
        let independent = dense_residual(&stability, &p, lambda, &q);
        let nearest = dense
            .iter()
            .map(|d| (d - lambda).abs())
            .fold(f64::INFINITY, f64::min);
        println!("λ {lambda} residual {reported:e} dense {independent:e} error {nearest:e}");
        // Measured (`cargo test --release --test stability -- each_reported
        // --nocapture`): residuals 3.1e-8, 0.74 and 5.0e-5, the two computations at
        // most 2e-6 apart relative (round-off of the products, ~6e-14 absolute); 50x.
        // The eigenvalues' errors: 9e-14, 2.2e-6 and 4e-13.
        assert!(independent > 1e-10, "residual {independent:e} at round-off");
        assert!(
            (reported - independent).abs() < 1e-4 * independent,
            "reported {reported:e}, dense {independent:e}"
        );
        assert!(nearest <= independent, "{nearest:e} > {independent:e}");
    }
}

#[test]
fn a_count_at_an_exactly_singular_shift_is_taken_just_below_it() {
    // A shift that makes the diagonal entry of a leaf of the elimination exactly zero
    // gives an exact zero pivot: the factorization fails, and the count is taken
    // again at σ − 1e-7 max(|σ|, B_f/R⁴). Found by trying, for each reduced dof, the
    // reduced shifts next to H_jj/(m_j unit) that make H_jj − (σ unit) m_j exactly 0
    // (the arithmetic of the shifted factorization); a dof that is no leaf gives a
    // nonzero pivot and one factorization. Sizes 1 and 1/100 (unit 1e8): a step not
    // relative to max(|σ|, unit) would vanish below the ulp of σ there. (Which side
    // of σ the second count is taken on shows only when an eigenvalue lies within
    // 1e-7|σ| of it.)
    for size in [1.0, 0.01] {
        let (v, oblate) = oblate_of_size(size);
        let mut stability = Stability::new(&v).unwrap();
        let p = stability.reduced_problem(&oblate.state).unwrap();
        let (col_ptr, row_idx) = (
            stability.space().col_ptr().to_vec(),
            stability.space().row_idx().to_vec(),
        );
        let mut retried = 0;
        for j in 0..stability.space().dim() {
            let Some(d) = (col_ptr[j]..col_ptr[j + 1]).find(|&q| row_idx[q] == j) else {
                continue;
            };
            let (h, m) = (p.hessian[d], p.mass[j]);
            let mut reduced = h / m / p.unit;
            for _ in 0..64 {
                reduced = f64::from_bits(reduced.to_bits() - 1);
            }
            let Some(shift) = (0..128)
                .map(|i| f64::from_bits(reduced.to_bits() + i))
                .find(|&s| h - (s * p.unit) * m == 0.0)
            else {
                continue;
            };
            let before = stability.linear_solver().factorizations;
            let count = stability.count_below(&oblate.state, shift).unwrap();
            if stability.linear_solver().factorizations - before == 1 {
                continue;
            }
            retried += 1;
            assert_eq!(stability.linear_solver().factorizations - before, 2);
            let s = shift * p.unit;
            let below = (s - 1e-7 * s.abs().max(p.unit)) / p.unit;
            assert_eq!(count, stability.count_below(&oblate.state, below).unwrap());
            if retried == 3 {
                break;
            }
        }
        // Measured (`cargo test --release --test stability -- a_count_at --nocapture`,
        // temporary print, all dofs tried): 10 and 8 exact zero pivots at sizes 1 and
        // 1/100, on dofs 0–11 (the base net's vertices), counts 24 and 127.
        assert!(retried > 0, "size {size}: no exact zero pivot");
    }
}
