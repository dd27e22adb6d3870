//! Energy densities of the jet: hand-written gradients and Hessians against automatic
//! differentiation (num-dual, on independent textbook formulas: normal, b_αβ, H; matrix
//! products for the strain) and against central differences; symmetry, slots, rigid
//! motions, scaling, reparameterization, and closed-form values on spheres, cylinders
//! and stretched sheets.
//!
//! Timing: `cargo test --release --test energy_density -- --ignored --nocapture timing`.

use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Instant;

use nalgebra::{Matrix2, Rotation3, SMatrix, SVector, Vector3};
use num_dual::{hessian, Dual2SVec64, DualNum};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use vesicle::energy::{
    Area, Density, DensityDerivs, Helfrich, Order, ReferenceMetric, SvkMaterial, SvkMembrane,
    Volume,
};
use vesicle::geometry::{slot, Jet, SurfacePoint, JET_LEN};

type Ad = Dual2SVec64<JET_LEN>;
type AdJet = SVector<Ad, JET_LEN>;
type Reference = Box<dyn Fn(AdJet) -> Ad>;

/// Hand-written against num-dual: max |Δ| / max |reference|. Both are exact up to
/// rounding, so this is a few ulps times the conditioning (measured by `cargo test
/// --release --test energy_density -- --nocapture`: ≤ 8.3e-14, the bending Hessian);
/// a wrong term is O(1). 6x over.
const TOL_AD: f64 = 5e-13;
/// Hand-written against central differences (step 1e-5): measured ≤ 1.8e-8 (the
/// bending Hessian, printed as above). 5.5x over.
const TOL_FD: f64 = 1e-7;

mod common;

use common::reference::{reference_area, reference_bending, reference_membrane, reference_volume};

// ---------------------------------------------------------------- jets and terms

fn rand_vec(rng: &mut StdRng, r: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.random_range(-r..r))
}

/// Well-conditioned random tangents: neither short nor nearly parallel.
fn random_tangents(rng: &mut StdRng) -> (Vector3<f64>, Vector3<f64>) {
    loop {
        let (a1, a2) = (rand_vec(rng, 1.5), rand_vec(rng, 1.5));
        let (n1, n2) = (a1.norm(), a2.norm());
        if n1 > 0.5 && n2 > 0.5 && a1.cross(&a2).norm() > 0.4 * n1 * n2 {
            return (a1, a2);
        }
    }
}

fn random_jet(rng: &mut StdRng) -> Jet {
    let (a1, a2) = random_tangents(rng);
    let mut j = Jet::zero();
    j.set_vec(slot::X, rand_vec(rng, 2.0));
    j.set_vec(slot::A1, a1);
    j.set_vec(slot::A2, a2);
    for s in [slot::A11, slot::A12, slot::A22] {
        j.set_vec(s, rand_vec(rng, 1.0));
    }
    j
}

type Param = Dual2SVec64<2>;

/// The exact jet of a parameterized surface at `xi0` (derivatives by num-dual).
fn surface_jet(x: impl Fn(Param, Param) -> [Param; 3], xi0: [f64; 2]) -> Jet {
    let mut j = Jet::zero();
    for comp in 0..3 {
        let (v, g, h) = hessian(
            |xi: SVector<Param, 2>| x(xi[0], xi[1])[comp],
            &SVector::from(xi0),
        );
        for (s, value) in [v, g[0], g[1], h[(0, 0)], h[(0, 1)], h[(1, 1)]]
            .into_iter()
            .enumerate()
        {
            j.0[3 * s + comp] = value;
        }
    }
    j
}

/// Sphere of radius `r` in spherical coordinates `(θ, φ)` (outward for this order).
fn sphere_jet(r: f64, theta: f64, phi: f64) -> Jet {
    surface_jet(
        |t, p| [t.sin() * p.cos() * r, t.sin() * p.sin() * r, t.cos() * r],
        [theta, phi],
    )
}

/// Cylinder of radius `r` around the z axis in coordinates `(φ, z)` (outward).
fn cylinder_jet(r: f64, phi: f64, z: f64) -> Jet {
    surface_jet(|p, z| [p.cos() * r, p.sin() * r, z], [phi, z])
}

/// The jet in new parameters `ξ = M η` (at the same point): `a'_α = a_β M_βα`,
/// `a'_αβ = M_γα M_δβ a_γδ`.
fn reparameterize(j: &Jet, m: &Matrix2<f64>) -> Jet {
    let a = [j.vec(slot::A1), j.vec(slot::A2)];
    let aa = [
        [j.vec(slot::A11), j.vec(slot::A12)],
        [j.vec(slot::A12), j.vec(slot::A22)],
    ];
    let mut out = *j;
    for al in 0..2 {
        out.set_vec(slot::A1 + al, a[0] * m[(0, al)] + a[1] * m[(1, al)]);
    }
    for (s, (al, be)) in [
        (slot::A11, (0, 0)),
        (slot::A12, (0, 1)),
        (slot::A22, (1, 1)),
    ] {
        let mut v = Vector3::zeros();
        for ga in 0..2 {
            for de in 0..2 {
                v += aa[ga][de] * (m[(ga, al)] * m[(de, be)]);
            }
        }
        out.set_vec(s, v);
    }
    out
}

fn random_reparameterization(rng: &mut StdRng) -> Matrix2<f64> {
    loop {
        let m = Matrix2::from_fn(|_, _| rng.random_range(-1.5..1.5));
        if m.determinant() > 0.3 && m.norm() < 2.5 {
            return m;
        }
    }
}

fn transform(j: &Jet, rot: &Rotation3<f64>, shift: &Vector3<f64>) -> Jet {
    let mut out = *j;
    for s in 0..6 {
        out.set_vec(s, rot * j.vec(s));
    }
    out.set_vec(slot::X, out.vec(slot::X) + shift);
    out
}

fn random_rotation(rng: &mut StdRng) -> Rotation3<f64> {
    Rotation3::from_scaled_axis(rand_vec(rng, PI))
}

/// Random jets, then sphere, cylinder and ellipsoid jets with random reparameterization,
/// rotation and translation (realistic curvature, non-orthogonal parameters).
fn test_jets(rng: &mut StdRng, n_random: usize, n_surface: usize) -> Vec<Jet> {
    let mut jets: Vec<Jet> = (0..n_random).map(|_| random_jet(rng)).collect();
    for k in 0..n_surface {
        let r = rng.random_range(0.3..3.0);
        let (u, v) = (rng.random_range(0.3..2.8), rng.random_range(-3.0..3.0));
        let base = match k % 3 {
            0 => sphere_jet(r, u, v),
            1 => cylinder_jet(r, v, u),
            _ => {
                let (ax, ay, az) = (r, 0.7 * r, 1.6 * r);
                surface_jet(
                    |t, p| [t.sin() * p.cos() * ax, t.sin() * p.sin() * ay, t.cos() * az],
                    [u, v],
                )
            }
        };
        let m = random_reparameterization(rng);
        let shift = rand_vec(rng, 2.0);
        jets.push(transform(
            &reparameterize(&base, &m),
            &random_rotation(rng),
            &shift,
        ));
    }
    jets
}

fn random_reference(rng: &mut StdRng) -> [f64; 3] {
    let (a1, a2) = random_tangents(rng);
    [a1.dot(&a1), a1.dot(&a2), a2.dot(&a2)]
}

/// One term with random parameters and its independent reference formula.
struct Case {
    name: &'static str,
    density: Box<dyn Density>,
    reference: Reference,
}

fn case(rng: &mut StdRng, term: usize) -> Case {
    match term {
        0 => {
            let b = rng.random_range(0.5..2.0);
            let c0 = if rng.random_bool(0.3) {
                0.0
            } else {
                rng.random_range(-2.0..2.0)
            };
            Case {
                name: "bending",
                density: Box::new(Helfrich::with_spontaneous_curvature(b, c0)),
                reference: Box::new(move |j| reference_bending(&j, b, c0)),
            }
        }
        1 => {
            let (young, poisson) = (rng.random_range(0.5..5.0), rng.random_range(-0.5..0.49));
            let g0 = random_reference(rng);
            let material = SvkMaterial { young, poisson };
            Case {
                name: "membrane",
                density: Box::new(SvkMembrane::new(material, ReferenceMetric::new(g0))),
                reference: Box::new(move |j| reference_membrane(&j, young, poisson, g0)),
            }
        }
        2 => Case {
            name: "area",
            density: Box::new(Area),
            reference: Box::new(|j| reference_area(&j)),
        },
        _ => Case {
            name: "volume",
            density: Box::new(Volume),
            reference: Box::new(|j| reference_volume(&j)),
        },
    }
}

const TERMS: [usize; 4] = [0, 1, 2, 3];

// ---------------------------------------------------------------- comparisons

fn hessian_entries(d: &DensityDerivs) -> impl Iterator<Item = f64> + '_ {
    d.hessian.iter().flatten().copied()
}

/// max |got − want| / max |want|.
fn rel_err(got: impl Iterator<Item = f64>, want: impl Iterator<Item = f64>) -> f64 {
    let (mut diff, mut scale) = (0.0f64, 0.0f64);
    for (g, w) in got.zip(want) {
        diff = diff.max((g - w).abs());
        scale = scale.max(w.abs());
    }
    diff / scale
}

fn autodiff(reference: &Reference, j: &Jet) -> DensityDerivs {
    let (value, g, h) = hessian(reference, &SVector::from(j.0));
    let h: SMatrix<f64, JET_LEN, JET_LEN> = h;
    DensityDerivs {
        value,
        gradient: std::array::from_fn(|i| g[i]),
        hessian: std::array::from_fn(|r| std::array::from_fn(|c| h[(r, c)])),
    }
}

/// Errors of the hand-written derivatives against num-dual: (value, gradient, Hessian).
fn autodiff_errors(c: &Case, j: &Jet) -> [f64; 3] {
    let got = c.density.evaluate(j, Order::Hessian);
    let want = autodiff(&c.reference, j);
    [
        ((got.value - want.value) / want.value).abs(),
        rel_err(got.gradient.into_iter(), want.gradient.into_iter()),
        rel_err(hessian_entries(&got), hessian_entries(&want)),
    ]
}

/// Central differences of the hand-written value (→ gradient) and gradient (→ Hessian).
fn finite_differences(d: &dyn Density, j: &Jet) -> DensityDerivs {
    let h = 1e-5;
    let mut out = DensityDerivs::zero();
    out.value = d.value(j);
    for i in 0..JET_LEN {
        let (mut jp, mut jm) = (*j, *j);
        jp.0[i] += h;
        jm.0[i] -= h;
        out.gradient[i] = (d.value(&jp) - d.value(&jm)) / (2.0 * h);
        let (gp, gm) = (
            d.evaluate(&jp, Order::Gradient),
            d.evaluate(&jm, Order::Gradient),
        );
        for r in 0..JET_LEN {
            out.hessian[r][i] = (gp.gradient[r] - gm.gradient[r]) / (2.0 * h);
        }
    }
    out
}

fn outside_slots(d: &dyn Density, i: usize) -> bool {
    !d.slots().contains(&(i / 3))
}

// ---------------------------------------------------------------- tests

fn check_autodiff(term: usize, seed: u64) {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut worst = [0.0f64; 3];
    for j in test_jets(&mut rng, 120, 60) {
        let c = case(&mut rng, term);
        let err = autodiff_errors(&c, &j);
        for k in 0..3 {
            worst[k] = worst[k].max(err[k]);
        }
        assert!(
            err.iter().all(|e| *e < TOL_AD),
            "{}: errors (value, gradient, Hessian) = {err:?} at {j:?}",
            c.name
        );
        // The declared slots are exactly the reference's dependencies.
        let want = autodiff(&c.reference, &j);
        for r in 0..JET_LEN {
            if outside_slots(c.density.as_ref(), r) {
                assert_eq!(
                    want.gradient[r], 0.0,
                    "{}: gradient {r} outside slots",
                    c.name
                );
                for col in 0..JET_LEN {
                    assert_eq!(
                        want.hessian[r][col], 0.0,
                        "{}: Hessian outside slots",
                        c.name
                    );
                }
            }
        }
    }
    eprintln!(
        "{}: worst AD errors (value, gradient, Hessian) = {:?}",
        case(&mut rng, term).name,
        worst.map(|x| format!("{x:.1e}"))
    );
}

#[test]
fn bending_matches_autodiff() {
    check_autodiff(0, 1);
}

#[test]
fn membrane_matches_autodiff() {
    check_autodiff(1, 2);
}

#[test]
fn area_matches_autodiff() {
    check_autodiff(2, 3);
}

#[test]
fn volume_matches_autodiff() {
    check_autodiff(3, 4);
}

#[test]
fn all_terms_match_finite_differences() {
    let mut rng = StdRng::seed_from_u64(5);
    for term in TERMS {
        let mut worst = [0.0f64; 2];
        for j in test_jets(&mut rng, 20, 12) {
            let c = case(&mut rng, term);
            let got = c.density.evaluate(&j, Order::Hessian);
            let fd = finite_differences(c.density.as_ref(), &j);
            let err = [
                rel_err(got.gradient.into_iter(), fd.gradient.into_iter()),
                rel_err(hessian_entries(&got), hessian_entries(&fd)),
            ];
            worst = [worst[0].max(err[0]), worst[1].max(err[1])];
            assert!(
                err.iter().all(|e| *e < TOL_FD),
                "{}: FD errors {err:?}",
                c.name
            );
        }
        eprintln!(
            "{}: worst FD errors (gradient, Hessian) = {:?}",
            case(&mut rng, term).name,
            worst.map(|x| format!("{x:.1e}"))
        );
    }
}

#[test]
fn hessians_are_exactly_symmetric_and_zero_outside_slots() {
    let mut rng = StdRng::seed_from_u64(6);
    for term in TERMS {
        for j in test_jets(&mut rng, 30, 15) {
            let c = case(&mut rng, term);
            let d = c.density.evaluate(&j, Order::Hessian);
            for r in 0..JET_LEN {
                if outside_slots(c.density.as_ref(), r) {
                    assert_eq!(d.gradient[r], 0.0, "{}", c.name);
                }
                for col in 0..JET_LEN {
                    assert_eq!(
                        d.hessian[r][col], d.hessian[col][r],
                        "{} ({r},{col})",
                        c.name
                    );
                    if outside_slots(c.density.as_ref(), r) {
                        assert_eq!(d.hessian[r][col], 0.0, "{}", c.name);
                    }
                }
            }
        }
    }
}

#[test]
fn orders_agree_and_accumulate_adds_scaled_terms() {
    let mut rng = StdRng::seed_from_u64(7);
    for term in TERMS {
        let j = random_jet(&mut rng);
        let c = case(&mut rng, term);
        let full = c.density.evaluate(&j, Order::Hessian);
        let grad = c.density.evaluate(&j, Order::Gradient);
        assert_eq!(c.density.value(&j), full.value, "{}", c.name);
        assert_eq!(
            c.density.evaluate(&j, Order::Value).value,
            full.value,
            "{}",
            c.name
        );
        assert_eq!(
            (grad.value, grad.gradient),
            (full.value, full.gradient),
            "{}",
            c.name
        );
        assert!(
            grad.hessian.iter().flatten().all(|x| *x == 0.0),
            "{}",
            c.name
        );

        // Accumulating onto another term with scale s adds s times this term.
        let other = case(&mut rng, (term + 1) % 4);
        let mut acc = other.density.evaluate(&j, Order::Hessian);
        let before = acc.clone();
        let s = -1.7;
        c.density.accumulate(&j, Order::Hessian, s, &mut acc);
        let expect = |b: f64, f: f64| b + s * f;
        assert!(
            (acc.value - expect(before.value, full.value)).abs() < 1e-12 * (1.0 + acc.value.abs())
        );
        for r in 0..JET_LEN {
            let e = expect(before.gradient[r], full.gradient[r]);
            assert!(
                (acc.gradient[r] - e).abs() < 1e-12 * (1.0 + e.abs()),
                "{}",
                c.name
            );
            for col in 0..JET_LEN {
                let e = expect(before.hessian[r][col], full.hessian[r][col]);
                assert!(
                    (acc.hessian[r][col] - e).abs() < 1e-12 * (1.0 + e.abs()),
                    "{}",
                    c.name
                );
            }
        }
        acc.clear(Order::Hessian);
        assert_eq!(acc, DensityDerivs::zero());
    }
}

fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol * want.abs().max(1e-300),
        "{what}: got {got:e}, want {want:e}"
    );
}

#[test]
fn rigid_motions_leave_densities_unchanged() {
    let mut rng = StdRng::seed_from_u64(8);
    for term in TERMS {
        for j in test_jets(&mut rng, 20, 10) {
            let c = case(&mut rng, term);
            let rot = random_rotation(&mut rng);
            let f = c.density.value(&j);
            assert_rel(
                c.density.value(&transform(&j, &rot, &Vector3::zeros())),
                f,
                1e-12,
                c.name,
            );
            if c.name != "volume" {
                let moved = transform(&j, &rot, &rand_vec(&mut rng, 5.0));
                assert_rel(c.density.value(&moved), f, 1e-12, c.name);
            }
        }
    }
}

#[test]
fn scaling_laws() {
    let mut rng = StdRng::seed_from_u64(9);
    for j in test_jets(&mut rng, 20, 10) {
        let s = rng.random_range(0.2..5.0);
        let mut scaled = j;
        scaled.0.iter_mut().for_each(|x| *x *= s);
        let bend = Helfrich::with_spontaneous_curvature(1.3, 0.0);
        assert_rel(
            bend.value(&scaled),
            bend.value(&j),
            1e-12,
            "(2H)² J is scale invariant",
        );
        assert_rel(
            Area.value(&scaled),
            s * s * Area.value(&j),
            1e-12,
            "area ~ s²",
        );
        assert_rel(
            Volume.value(&scaled),
            s.powi(3) * Volume.value(&j),
            1e-12,
            "volume ~ s³",
        );
    }
}

#[test]
fn densities_transform_with_the_parameterization() {
    // Per parametric area: f' = det(M) f for ξ = M η; the membrane's reference metric
    // transforms like g, G' = Mᵀ G M.
    let mut rng = StdRng::seed_from_u64(10);
    for j in test_jets(&mut rng, 20, 10) {
        let m = random_reparameterization(&mut rng);
        let det = m.determinant();
        let jr = reparameterize(&j, &m);
        let bend = Helfrich::with_spontaneous_curvature(0.8, rng.random_range(-1.0..1.0));
        assert_rel(bend.value(&jr), det * bend.value(&j), 1e-11, "bending");
        assert_rel(Area.value(&jr), det * Area.value(&j), 1e-12, "area");
        assert_rel(Volume.value(&jr), det * Volume.value(&j), 1e-12, "volume");
        let g0 = random_reference(&mut rng);
        let gm = m.transpose() * Matrix2::new(g0[0], g0[1], g0[1], g0[2]) * m;
        let material = SvkMaterial {
            young: 2.0,
            poisson: 0.3,
        };
        let before = SvkMembrane::new(material, ReferenceMetric::new(g0));
        let after = SvkMembrane::new(
            material,
            ReferenceMetric::new([gm[(0, 0)], gm[(0, 1)], gm[(1, 1)]]),
        );
        assert_rel(after.value(&jr), det * before.value(&j), 1e-11, "membrane");
    }
}

#[test]
fn sphere_and_cylinder_curvature() {
    let mut rng = StdRng::seed_from_u64(11);
    let b = 1.7;
    for _ in 0..20 {
        let r = rng.random_range(0.2..5.0);
        let m = random_reparameterization(&mut rng);
        let sph = reparameterize(
            &sphere_jet(r, rng.random_range(0.2..2.9), rng.random_range(-3.0..3.0)),
            &m,
        );
        let p = SurfacePoint::from_jet(&sph).unwrap();
        assert_rel(2.0 * p.mean_curvature, -2.0 / r, 1e-12, "sphere 2H");
        assert_rel(p.gaussian_curvature, 1.0 / (r * r), 1e-12, "sphere K");
        let helfrich = Helfrich::new(b);
        assert_rel(
            helfrich.value(&sph),
            0.5 * b * 4.0 / (r * r) * p.area_element,
            1e-12,
            "sphere f",
        );
        // A sphere whose curvature is the spontaneous one carries no bending stress.
        let relaxed =
            Helfrich::with_spontaneous_curvature(b, -2.0 / r).evaluate(&sph, Order::Gradient);
        assert!(relaxed.value.abs() < 1e-12 && relaxed.gradient.iter().all(|g| g.abs() < 1e-10));

        let cyl = reparameterize(
            &cylinder_jet(r, rng.random_range(-3.0..3.0), rng.random_range(-2.0..2.0)),
            &m,
        );
        let p = SurfacePoint::from_jet(&cyl).unwrap();
        assert_rel(2.0 * p.mean_curvature, -1.0 / r, 1e-12, "cylinder 2H");
        assert!(p.gaussian_curvature.abs() < 1e-12 / (r * r));
        assert_rel(
            helfrich.value(&cyl),
            0.5 * b / (r * r) * p.area_element,
            1e-12,
            "cylinder f",
        );
    }
}

/// Archimedes' parameterization of a sphere by `(φ, z)`: `J = R`, outward.
fn archimedes_jet(r: f64, phi: f64, z: f64, center: Vector3<f64>) -> Jet {
    surface_jet(
        |p, z| {
            let rho = (z * z * -1.0 + r * r).sqrt();
            [
                rho * p.cos() + center.x,
                rho * p.sin() + center.y,
                z + center.z,
            ]
        },
        [phi, z],
    )
}

#[test]
fn volume_area_and_bending_of_a_sphere() {
    let mut rng = StdRng::seed_from_u64(12);
    for _ in 0..5 {
        let r = rng.random_range(0.3..3.0);
        let center = rand_vec(&mut rng, 3.0);
        // Pointwise, about the sphere's own centre: f = (1/3) R J.
        let j0 = sphere_jet(r, rng.random_range(0.2..2.9), rng.random_range(-3.0..3.0));
        let p = SurfacePoint::from_jet(&j0).unwrap();
        assert_rel(
            Volume.value(&j0),
            r * p.area_element / 3.0,
            1e-12,
            "volume density",
        );
        // Integrated with the midpoint rule in (φ, z), exact here (trigonometric in φ,
        // odd in z): V, A and E_bend = 8πB of a sphere whose centre is off the origin.
        let (n_phi, n_z) = (16, 12);
        let (dphi, dz) = (2.0 * PI / n_phi as f64, 2.0 * r / n_z as f64);
        let (mut v, mut a, mut e) = (0.0, 0.0, 0.0);
        let helfrich = Helfrich::new(1.0);
        for i in 0..n_phi {
            for k in 0..n_z {
                let j = archimedes_jet(
                    r,
                    (i as f64 + 0.5) * dphi,
                    -r + (k as f64 + 0.5) * dz,
                    center,
                );
                v += Volume.value(&j) * dphi * dz;
                a += Area.value(&j) * dphi * dz;
                e += helfrich.value(&j) * dphi * dz;
            }
        }
        assert_rel(v, 4.0 / 3.0 * PI * r.powi(3), 1e-12, "sphere volume");
        assert_rel(a, 4.0 * PI * r * r, 1e-12, "sphere area");
        assert_rel(e, 8.0 * PI, 1e-12, "sphere bending energy");
    }
}

fn stretched(j: &Jet, a1: Vector3<f64>, a2: Vector3<f64>) -> Jet {
    let mut out = *j;
    out.set_vec(slot::A1, a1);
    out.set_vec(slot::A2, a2);
    out
}

#[test]
fn membrane_vanishes_at_reference_with_positive_semidefinite_hessian() {
    let mut rng = StdRng::seed_from_u64(13);
    for _ in 0..30 {
        let j = random_jet(&mut rng);
        let (a1, a2) = (j.vec(slot::A1), j.vec(slot::A2));
        let g0 = [a1.dot(&a1), a1.dot(&a2), a2.dot(&a2)];
        let material = SvkMaterial {
            young: rng.random_range(0.5..5.0),
            poisson: rng.random_range(-0.9..0.9),
        };
        let mem = SvkMembrane::new(material, ReferenceMetric::new(g0));
        let d = mem.evaluate(&j, Order::Hessian);
        assert!(d.value.abs() < 1e-14, "{}", d.value);
        assert!(d.gradient.iter().all(|g| g.abs() < 1e-13));
        let h = SMatrix::<f64, JET_LEN, JET_LEN>::from_fn(|r, c| d.hessian[r][c]);
        let eig = h.symmetric_eigenvalues();
        let scale = eig.amax();
        assert!(eig.iter().all(|l| *l > -1e-12 * scale), "{eig}");
        // In-plane stretches of the tangents cost energy: three positive modes
        // (the three strain components), the rest are rotations and other slots.
        assert_eq!(eig.iter().filter(|l| **l > 1e-8 * scale).count(), 3);
        let inv = mem.strain_invariants(&j).unwrap();
        assert!(inv.trace.abs() < 1e-14 && inv.principal.iter().all(|e| e.abs() < 1e-7));
    }
}

#[test]
fn membrane_uniform_and_uniaxial_stretch() {
    let mut rng = StdRng::seed_from_u64(14);
    for _ in 0..30 {
        let j = random_jet(&mut rng);
        let (a1, a2) = (j.vec(slot::A1), j.vec(slot::A2));
        let g0 = [a1.dot(&a1), a1.dot(&a2), a2.dot(&a2)];
        let material = SvkMaterial {
            young: rng.random_range(0.5..5.0),
            poisson: rng.random_range(-0.5..0.49),
        };
        let (y, nu) = (material.young, material.poisson);
        let reference = ReferenceMetric::new(g0);
        let mem = SvkMembrane::new(material, reference);
        let s = rng.random_range(-0.3..0.5);
        let e = ((1.0 + s) * (1.0 + s) - 1.0) / 2.0;
        let rot = random_rotation(&mut rng);

        // Uniform: g = (1+s)² G, ε = e I.
        let uniform = stretched(&j, rot * a1 * (1.0 + s), rot * a2 * (1.0 + s));
        assert_rel(
            mem.value(&uniform),
            y * e * e / (1.0 - nu) * reference.area_element,
            1e-12,
            "uniform",
        );
        let inv = mem.strain_invariants(&uniform).unwrap();
        assert_rel(inv.trace, 2.0 * e, 1e-12, "uniform trace");
        assert!(
            inv.principal.iter().all(|p| (p - e).abs() < 1e-7 * e.abs()),
            "{inv:?}"
        );
        assert_rel(
            inv.energy_density,
            y * e * e / (1.0 - nu),
            1e-12,
            "uniform W",
        );

        // Uniaxial along the unit tangent t1 = a1/|a1|: W = Y e²/(2(1 − ν²)).
        let t1 = a1.normalize();
        let stretch = |v: Vector3<f64>| rot * (v + t1 * (t1.dot(&v) * s));
        let uniaxial = stretched(&j, stretch(a1), stretch(a2));
        let inv = mem.strain_invariants(&uniaxial).unwrap();
        assert_rel(
            inv.principal[if e > 0.0 { 0 } else { 1 }],
            e,
            1e-12,
            "uniaxial strain",
        );
        assert!(inv.principal[if e > 0.0 { 1 } else { 0 }].abs() < 1e-12);
        assert_rel(
            inv.energy_density,
            y * e * e / (2.0 * (1.0 - nu * nu)),
            1e-12,
            "uniaxial W",
        );

        // Biaxial, unequal, along the orthonormal t1, t2 of the tangent plane: the
        // principal strains are e1, e2 ≠ 0 (the uniform and uniaxial cases have
        // det ε = 0 or equal roots, so they do not see det ε), and
        // W = μ [e1² + e2² + ν/(1−ν) (e1 + e2)²].
        let t2 = (a2 - t1 * t1.dot(&a2)).normalize();
        let s2 = rng.random_range(-0.3..0.5);
        let e2 = ((1.0 + s2) * (1.0 + s2) - 1.0) / 2.0;
        let stretch2 = |v: Vector3<f64>| rot * (v + t1 * (t1.dot(&v) * s) + t2 * (t2.dot(&v) * s2));
        let biaxial = stretched(&j, stretch2(a1), stretch2(a2));
        let inv = mem.strain_invariants(&biaxial).unwrap();
        // The roots come from a discriminant, whose rounding is ~ε·max|e|²/|e1 − e2|:
        // away from equal roots it is at most 4.0e-15 of the larger strain over these
        // 30 cases (measured by printing `error / scale`).
        let scale = e.abs().max(e2.abs());
        if (e - e2).abs() > 1e-3 {
            let (hi, lo) = (e.max(e2), e.min(e2));
            let error = (inv.principal[0] - hi)
                .abs()
                .max((inv.principal[1] - lo).abs());
            assert!(
                error <= 3e-14 * scale,
                "biaxial principal strains {inv:?}, want {hi:e}, {lo:e}"
            );
        }
        assert_rel(inv.trace, e + e2, 1e-12, "biaxial trace");
        let mu = y / (2.0 * (1.0 + nu));
        assert_rel(
            inv.energy_density,
            mu * (e * e + e2 * e2 + nu / (1.0 - nu) * (e + e2) * (e + e2)),
            1e-12,
            "biaxial W",
        );
    }
}

#[test]
fn comparisons_catch_a_single_wrong_hessian_entry() {
    // The tolerances are tight enough that one entry off by 1e-11 (AD) or 1e-6 (FD) of
    // the Hessian's scale fails, wherever it sits.
    let mut rng = StdRng::seed_from_u64(15);
    for term in TERMS {
        let j = random_jet(&mut rng);
        let c = case(&mut rng, term);
        let good = c.density.evaluate(&j, Order::Hessian);
        let ad = autodiff(&c.reference, &j);
        let fd = finite_differences(c.density.as_ref(), &j);
        let scale = hessian_entries(&ad).fold(0.0, |m, x| f64::max(m, x.abs()));
        assert!(rel_err(hessian_entries(&good), hessian_entries(&ad)) < TOL_AD);
        for r in 0..JET_LEN {
            for col in 0..JET_LEN {
                let mut bad = good.clone();
                bad.hessian[r][col] += 1e-11 * scale;
                assert!(rel_err(hessian_entries(&bad), hessian_entries(&ad)) > TOL_AD);
                bad.hessian[r][col] += 1e-6 * scale;
                assert!(rel_err(hessian_entries(&bad), hessian_entries(&fd)) > TOL_FD);
            }
        }
    }
}

fn time_term<T: Density>(name: &str, term: &T, jets: &[Jet]) {
    let calls = 2_000_000;
    let mut out = DensityDerivs::zero();
    let mut sink = 0.0;
    let t0 = Instant::now();
    for k in 0..calls {
        sink += term.value(black_box(&jets[k % jets.len()]));
    }
    let value_ns = t0.elapsed().as_nanos() as f64 / calls as f64;
    black_box(sink);
    let mut per_order = [0.0; 2];
    for (slot_, order) in [Order::Gradient, Order::Hessian].into_iter().enumerate() {
        let t0 = Instant::now();
        for k in 0..calls {
            term.accumulate(black_box(&jets[k % jets.len()]), order, 1e-30, &mut out);
        }
        per_order[slot_] = t0.elapsed().as_nanos() as f64 / calls as f64;
        black_box(&out);
    }
    eprintln!(
        "{name:>9}: value {value_ns:6.1} ns, value+gradient {:6.1} ns, value+gradient+Hessian {:6.1} ns",
        per_order[0], per_order[1]
    );
}

#[test]
#[ignore = "timing; run with --ignored --nocapture"]
fn timing_ns_per_call() {
    let mut rng = StdRng::seed_from_u64(16);
    let jets = test_jets(&mut rng, 512, 512);
    let material = SvkMaterial {
        young: 2.0,
        poisson: 1.0 / 3.0,
    };
    time_term("bending", &Helfrich::new(1.0), &jets);
    time_term(
        "membrane",
        &SvkMembrane::new(material, ReferenceMetric::new([1.0, 0.3, 1.2])),
        &jets,
    );
    time_term("area", &Area, &jets);
    time_term("volume", &Volume, &jets);
    let mut out = DensityDerivs::zero();
    let calls = 2_000_000;
    let t0 = Instant::now();
    for _ in 0..calls {
        black_box(&mut out).clear(Order::Hessian);
    }
    eprintln!(
        "    clear: {:6.1} ns",
        t0.elapsed().as_nanos() as f64 / calls as f64
    );
}
