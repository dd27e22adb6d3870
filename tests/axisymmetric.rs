//! The axisymmetric reference (src/validation/axisymmetric.rs): input checks, the
//! sphere limit, spectral convergence, the exact identities 2γ̄ = P̄v̄ and
//! P̄ = 6 dĒ/dv̄, the pointwise shape equation, the prolate/oblate ordering and their
//! crossing (Seifert, Berndl & Lipowsky 1991), and the committed reference table.

use std::time::Instant;
use vesicle::validation::axisymmetric::{
    branch, prolate_oblate_crossing, solve, AxisymmetricError, AxisymmetricShape, Branch,
    REFERENCE_RESOLUTION, REFERENCE_TABLE,
};

const BRANCHES: [Branch; 2] = [Branch::Prolate, Branch::Oblate];
const TABLE_VBARS: [f64; 8] = [0.95, 0.9, 0.85, 0.8, 0.75, 0.7, 0.65, 0.6];

/// v̄ of the crossing at REFERENCE_RESOLUTION, committed as a regression value.
const CROSSING_VBAR: f64 = 0.6510764838471624;

#[test]
fn bad_input_is_rejected_without_panicking() {
    for v in [0.0, 1.0, 1.5, -0.2, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(
                solve(Branch::Prolate, v, 16),
                Err(AxisymmetricError::InvalidReducedVolume(_))
            ),
            "v̄ = {v}"
        );
    }
    for m in [0, 3, 100_000] {
        assert_eq!(
            solve(Branch::Oblate, 0.9, m),
            Err(AxisymmetricError::InvalidResolution(m))
        );
    }
    assert!(matches!(
        branch(Branch::Oblate, &[0.9, 2.0], 16),
        Err(AxisymmetricError::InvalidReducedVolume(v)) if v == 2.0
    ));
    // The oblate (discocyte) branch ends where its poles touch, near v̄ ≈ 0.50.
    let err = solve(Branch::Oblate, 0.45, 16).unwrap_err();
    match &err {
        AxisymmetricError::BranchLost { reached, .. } => {
            assert!((0.49..0.52).contains(reached), "{err}")
        }
        _ => panic!("expected BranchLost, got {err}"),
    }
    println!("oblate below its end: {err}");
    // No prolate/oblate crossing between 0.7 and 0.9; an empty bracket is refused.
    for (lo, hi) in [(0.7, 0.9), (0.7, 0.6)] {
        assert_eq!(
            prolate_oblate_crossing(lo, hi, 8),
            Err(AxisymmetricError::NoCrossing { lo, hi })
        );
    }
}

/// v̄ → 1: Ē → 1 with slope dĒ/dv̄ → −2, and γ̄ → −6 = −l(l+1), P̄ → 2γ̄ for the
/// l = 2 mode that the sphere deforms along; the corrections are O(√(1 − v̄)) and of
/// opposite sign on the two branches (cubic term of the energy in the amplitude).
#[test]
fn sphere_limit() {
    for b in BRANCHES {
        let shapes = branch(b, &[0.999, 0.9999, 0.99999], 16).unwrap();
        for s in &shapes {
            let d = 1.0 - s.vbar;
            let slope = (s.energy - 1.0) / d;
            println!(
                "{b:?} v̄ = {}: Ē − 1 = {:.6e}, (Ē−1)/(1−v̄) = {slope:.8}, γ̄ = {:.8}, P̄ = {:.8}",
                s.vbar,
                s.energy - 1.0,
                s.tension,
                s.pressure
            );
            assert!(s.energy > 1.0);
            // The √(1 − v̄) corrections' coefficients, measured (temporary print of
            // |Δ|/√(1 − v̄), `cargo test --release --test axisymmetric sphere_limit`):
            // slope 0.48–0.50, tension 2.08–2.34, pressure 4.30–4.54 on both branches,
            // converging as v̄ → 1. Asserted within ±0.1, ±0.4, ±0.5 of 0.49, 2.2, 4.4
            // (a factor 3 on either correction fails; the old bounds 1, 3, 6 let a
            // doubled one pass).
            let coefficient = |x: f64| x.abs() / d.sqrt();
            assert!(
                (coefficient(slope - 2.0) - 0.49).abs() < 0.1,
                "{b:?} {slope}"
            );
            assert!(
                (coefficient(s.tension + 6.0) - 2.2).abs() < 0.4,
                "{b:?} {}",
                s.tension
            );
            assert!(
                (coefficient(s.pressure + 12.0) - 4.4).abs() < 0.5,
                "{b:?} {}",
                s.pressure
            );
            // The reported multipliers come from one λ: exact (measured 0; was 1e-8).
            assert!((2.0 * s.tension - s.pressure * s.vbar).abs() < 1e-12);
        }
        // The sign of the √(1 − v̄) correction tells the branches apart.
        let sign = if b == Branch::Prolate { 1.0 } else { -1.0 };
        assert!(shapes.iter().all(|s| sign * (s.tension + 6.0) > 0.0));
    }
}

/// Ritz convergence in the number of sine modes at the hardest table points:
/// exponential, from above, and at the round-off level well before 64 modes.
#[test]
fn energy_converges_spectrally_with_resolution() {
    let resolutions = [4, 6, 8, 12, 16, 24, 32, 48];
    for b in BRANCHES {
        for v in [0.9, 0.6] {
            let t0 = Instant::now();
            let finest = solve(b, v, 64).unwrap().energy;
            let errors: Vec<f64> = resolutions
                .iter()
                .map(|&m| solve(b, v, m).unwrap().energy - finest)
                .collect();
            println!(
                "{b:?} v̄ = {v}: Ē(64) = {finest:.15}; Ē(M) − Ē(64) for M = {resolutions:?}: {:?} ({:.2} s)",
                errors.iter().map(|e| format!("{e:.1e}")).collect::<Vec<_>>(),
                t0.elapsed().as_secs_f64()
            );
            // From above (Ritz), up to round-off.
            assert!(errors.iter().all(|&e| e > -1e-13), "{errors:?}");
            // Geometric decrease until the round-off floor is reached...
            for w in errors.windows(2) {
                assert!(w[1] < 0.5 * w[0] || w[1] < 1e-13, "{errors:?}");
            }
            // ...which the last three resolutions are at.
            assert!(errors[5..].iter().all(|e| e.abs() < 1e-12), "{errors:?}");
        }
    }
}

/// The multipliers at every table point: the scale identity 2γ̄ = P̄v̄ on the
/// reported values, agreement with the unreduced KKT least-squares multipliers
/// (an independent check of P̄ = 6λ, γ̄ = 3λv̄), and the pointwise shape equation.
#[test]
fn multipliers_satisfy_identities_and_shape_equation() {
    for b in BRANCHES {
        for s in branch(b, &TABLE_VBARS, 32).unwrap() {
            // Measured over the table (temporary print, `cargo test --release --test
            // axisymmetric multipliers`): 2γ̄ − P̄v̄ = 0; KKT residual ≤ 1.9e-14, its
            // multipliers within 4.1e-14 (γ̄) and 2.5e-14 (P̄) relative of the
            // reported ones, its own 2γ̄ − P̄v̄ ≤ 1.7e-13. The bounds were 1e-8 and 1e-12.
            let id = 2.0 * s.tension - s.pressure * s.vbar;
            assert!(id.abs() < 1e-12, "{b:?} v̄ = {}: 2γ̄ − P̄v̄ = {id:e}", s.vbar);
            let kkt = s.full_kkt().unwrap();
            assert!(kkt.relative_residual < 1e-13, "{b:?} {kkt:?}");
            assert!(
                (kkt.tension - s.tension).abs() < 2e-13 * s.tension.abs(),
                "{kkt:?}"
            );
            assert!(
                (kkt.pressure - s.pressure).abs() < 2e-13 * s.pressure.abs(),
                "{kkt:?}"
            );
            assert!((2.0 * kkt.tension - kkt.pressure * s.vbar).abs() < 1e-12);
            let shape = s.shape_equation_residual().unwrap();
            assert!(
                shape < 1e-10,
                "{b:?} v̄ = {}: shape equation residual {shape:e}",
                s.vbar
            );
        }
    }
}

/// P̄ = 6 dĒ/dv̄ (A fixed: dE/dV = P, and Ē = E/8π, v̄ = 3V/4π at R = 1), by
/// Richardson-extrapolated central differences of neighbouring solutions: O(h⁴),
/// ~1e-10 relative at h = 2e-3: measured 8.9e-13 to 7.4e-10 over the six points
/// (the printed rel, `cargo test --release --test axisymmetric pressure -- --nocapture`),
/// asserted below 5e-9 (was 1e-7).
#[test]
fn pressure_is_six_times_the_energy_slope() {
    let h = 2e-3;
    for b in BRANCHES {
        for v in [0.9, 0.75, 0.6] {
            let pts = [v + h, v + h / 2.0, v, v - h / 2.0, v - h];
            let s = branch(b, &pts, 24).unwrap();
            let coarse = (s[0].energy - s[4].energy) / (2.0 * h);
            let fine = (s[1].energy - s[3].energy) / h;
            let slope = (4.0 * fine - coarse) / 3.0;
            let rel = (6.0 * slope - s[2].pressure).abs() / s[2].pressure.abs();
            println!(
                "{b:?} v̄ = {v}: P̄ = {:.12}, 6 dĒ/dv̄ = {:.12}, rel {rel:.1e}",
                s[2].pressure,
                6.0 * slope
            );
            assert!(rel < 5e-9, "{b:?} v̄ = {v}: {rel:e}");
        }
    }
}

/// Prolate is the lower branch from the sphere down to the crossing, oblate below;
/// Seifert, Berndl & Lipowsky (1991) place the crossing at v̄ ≈ 0.652.
#[test]
fn prolate_oblate_ordering_and_crossing() {
    let p = branch(Branch::Prolate, &TABLE_VBARS, 24).unwrap();
    let o = branch(Branch::Oblate, &TABLE_VBARS, 24).unwrap();
    for (p, o) in p.iter().zip(&o) {
        if p.vbar >= 0.7 {
            assert!(
                p.energy < o.energy,
                "v̄ = {}: {} vs {}",
                p.vbar,
                p.energy,
                o.energy
            );
        } else {
            assert!(
                p.energy > o.energy,
                "v̄ = {}: {} vs {}",
                p.vbar,
                p.energy,
                o.energy
            );
        }
    }
    let t0 = Instant::now();
    let c = prolate_oblate_crossing(0.6, 0.7, REFERENCE_RESOLUTION).unwrap();
    println!(
        "crossing: v̄ = {:.12}, Ē = {:.12} ({} evaluations, {:.2} s)",
        c.vbar,
        c.energy,
        c.evaluations,
        t0.elapsed().as_secs_f64()
    );
    // Seifert et al. give three digits from 1991 shooting computations; the
    // energy difference changes by only ~1.2 per unit v̄ there, so a 1e-3 error
    // in their energies moves the crossing by ~1e-3: allow ±3e-3.
    assert!((c.vbar - 0.652).abs() < 3e-3, "{c:?}");
    // Our own value is converged to round-off: pin it.
    assert!((c.vbar - CROSSING_VBAR).abs() < 1e-9, "{c:?}");
    // Same crossing at a lower resolution (spectral convergence of the root).
    let coarse = prolate_oblate_crossing(0.6, 0.7, 24).unwrap();
    assert!((coarse.vbar - c.vbar).abs() < 1e-10, "{coarse:?}");
}

/// The meridian polyline: closed at the axis, mirror-symmetric, uniformly spaced.
#[test]
fn meridian_samples_are_consistent() {
    for b in BRANCHES {
        let s = solve(b, 0.7, 24).unwrap();
        let m = &s.meridian;
        let n = m.len();
        assert!(m[0][0].abs() < 1e-13 && m[n - 1][0].abs() < 1e-13);
        for i in 0..n {
            assert!((m[i][0] - m[n - 1 - i][0]).abs() < 1e-12);
            assert!((m[i][1] + m[n - 1 - i][1]).abs() < 1e-12);
        }
        let ds = 2.0 * s.half_length / (n - 1) as f64;
        for w in m.windows(2) {
            let seg = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            // Chord ≤ arc; equal to O(ds² κ²).
            assert!(
                seg <= ds * (1.0 + 1e-12) && seg > ds * 0.99,
                "{seg} vs {ds}"
            );
        }
        // Area of the polyline surface of revolution (trapezoidal: O(ds²)).
        let area: f64 = m
            .windows(2)
            .map(|w| PI * (w[0][0] + w[1][0]) * ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])))
            .sum();
        // Measured −1.4e-5 (oblate), −1.5e-5 (prolate), temporary print of
        // area/4π − 1, `cargo test --release --test axisymmetric`; was 1e-3.
        assert!((area / (4.0 * PI) - 1.0).abs() < 1e-4, "{b:?} area {area}");
        let height = m.iter().fold(0.0f64, |h, p| h.max(p[1])) * 2.0;
        let diameter = m.iter().fold(0.0f64, |d, p| d.max(p[0])) * 2.0;
        assert_eq!(height > diameter, b == Branch::Prolate);
    }
}

use std::f64::consts::PI;

fn row(s: &AxisymmetricShape) -> [f64; 3] {
    [s.energy, s.tension, s.pressure]
}

/// Recomputes the committed table at REFERENCE_RESOLUTION and matches it to 1e-9;
/// prints it (with --nocapture) in a form that can be pasted back.
#[test]
fn reference_table() {
    let t0 = Instant::now();
    let p = branch(Branch::Prolate, &TABLE_VBARS, REFERENCE_RESOLUTION).unwrap();
    let o = branch(Branch::Oblate, &TABLE_VBARS, REFERENCE_RESOLUTION).unwrap();
    println!("table computed in {:.2} s", t0.elapsed().as_secs_f64());
    println!("| v̄ | Ē prolate | γ̄ prolate | P̄ prolate | Ē oblate | γ̄ oblate | P̄ oblate |");
    for (p, o) in p.iter().zip(&o) {
        println!(
            "| {:.2} | {:.10} | {:.10} | {:.10} | {:.10} | {:.10} | {:.10} |",
            p.vbar, p.energy, p.tension, p.pressure, o.energy, o.tension, o.pressure
        );
    }
    for (p, o) in p.iter().zip(&o) {
        let [a, b, c] = row(p);
        let [d, e, f] = row(o);
        println!(
            "    ({:.2}, [{a:?}, {b:?}, {c:?}], [{d:?}, {e:?}, {f:?}]),",
            p.vbar
        );
    }
    for ((p, o), (v, rp, ro)) in p.iter().zip(&o).zip(REFERENCE_TABLE) {
        assert_eq!(p.vbar, v);
        for (got, want) in row(p).iter().zip(rp).chain(row(o).iter().zip(ro)) {
            assert!(
                (got - want).abs() < 1e-9 * want.abs().max(1.0),
                "v̄ = {v}: {got} vs {want}"
            );
        }
    }
}

/// The equal-area map of the unit sphere onto a shape: the poles and the equator go
/// to the shape's, every image lies on the meridian, and a direction at cos θ = c
/// goes to the point whose cap from the lower pole holds (1 + c)/2 of the area
/// (both measured on the meridian samples, independently of the map's own tables).
#[test]
fn the_equal_area_map_keeps_cap_areas_and_lands_on_the_meridian() {
    use nalgebra::Vector3;
    for (branch, vbar) in [(Branch::Prolate, 0.6), (Branch::Oblate, 0.7)] {
        let s = solve(branch, vbar, 24).unwrap();
        let map = s.equal_area_map();
        let m = &s.meridian;
        // Cumulative cap area along the samples (pole to pole, trapezoidal in r ds).
        let mut caps = vec![0.0];
        for w in m.windows(2) {
            let ds = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            caps.push(caps.last().unwrap() + PI * (w[0][0] + w[1][0]) * ds);
        }
        let total = *caps.last().unwrap();
        let bottom = m[0][1];
        // (The prolate at v̄ = 0.6 has a waist there: the equator is the middle sample.)
        let r_equator = m[m.len() / 2][0];
        let low = map.point(&Vector3::new(0.0, 0.0, -1.0));
        let high = map.point(&Vector3::new(0.0, 0.0, 1.0));
        assert!(
            low.xy().norm() < 1e-12 && (low.z - bottom).abs() < 1e-6,
            "{low:?} {bottom}"
        );
        assert!((high.z + bottom).abs() < 1e-6, "{high:?}");
        let equator = map.point(&Vector3::new(1.0, 0.0, 0.0));
        assert!(
            equator.z.abs() < 1e-9 && (equator.x - r_equator).abs() < 1e-6,
            "{equator:?} {r_equator}"
        );
        let mut last_sample = 0;
        for k in 1..40 {
            let c = -1.0 + 2.0 * k as f64 / 40.0;
            let phi = 0.7 * k as f64;
            let sin = (1.0 - c * c).sqrt();
            let p = map.point(&Vector3::new(sin * phi.cos(), sin * phi.sin(), c));
            let (r, z) = (p.xy().norm(), p.z);
            // The azimuth is kept.
            assert!((p.y.atan2(p.x) - phi.sin().atan2(phi.cos())).abs() < 1e-12);
            // On the meridian: the nearest sample segment passes through (r, z).
            let distance = m
                .windows(2)
                .map(|w| {
                    let (a, b) = (
                        Vector3::new(w[0][0], w[0][1], 0.0),
                        Vector3::new(w[1][0], w[1][1], 0.0),
                    );
                    let q = Vector3::new(r, z, 0.0);
                    let t = ((q - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
                    (a + t * (b - a) - q).norm()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(distance < 1e-4, "c = {c}: {distance:e} off the meridian");
            // Its cap holds the sphere cap's fraction of the area.
            let k_near = m
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    let d = |p: &[f64; 2]| (p[0] - r).powi(2) + (p[1] - z).powi(2);
                    d(a.1).total_cmp(&d(b.1))
                })
                .unwrap()
                .0;
            let fraction = caps[k_near] / total;
            assert!(
                (fraction - 0.5 * (1.0 + c)).abs() < 2e-3,
                "c = {c}: fraction {fraction}"
            );
            // The images advance along the meridian (its z need not: the oblate's
            // poles are dimpled).
            assert!(k_near >= last_sample);
            last_sample = k_near;
        }
    }
}
