//! The KKT system's Newton step checked against the system itself, for the full and
//! the radial (restricted) unknowns.

use vesicle::model::{lumped_areas, State, Targets, Vesicle};
use vesicle::solve::kkt::KktStep;
use vesicle::solve::newton::{SolveError, Timings};
use vesicle::solve::KktSystem;
use vesicle::subdivision::SurfaceIntegrals;

/// At a displaced state of `v` (seed `seed`) off both constraints, for δ = 0 and
/// δ = 0.3 (in units of a stated d̄): the step (δX, δλ), δλ = (δγ, −δP), satisfies
/// [K + δd̄M  Cᵀ; C  0](δX, δλ) = (−P(r + ∇S), −c), with K and C applied by the
/// system's own product ([`KktSystem::apply`]: restricted to the rays for radial
/// motion, P the projector onto them, the identity otherwise) and the shift δd̄M
/// added here from the lumped areas; its reported curvature is δXᵀ(K + δd̄M)δX; the
/// shift changes the step. Each factorization is counted and timed, and a token from
/// before the last one is refused by the step and by the solve.
pub fn check_steps(v: &Vesicle, seed: u64) -> Vec<KktStep> {
    let g = SurfaceIntegrals::of(&v.surface, &v.mesh.vertices).unwrap();
    let targets = Targets {
        fluid_area: v.fluid_area_target * 1.002,
        volume: g.volume * 0.99,
    };
    let mut x = super::displaced(&v.mesh.vertices, 1e-3, seed);
    v.onto_rays(&mut x);
    let s = State {
        x,
        tension: 0.3,
        pressure: 0.7,
    };
    let mut kkt = KktSystem::new(v).unwrap();
    let mut timings = Timings::default();
    assert!(kkt.assemble(&s, &mut timings));
    let mean_diag = 2.5;
    let stab = kkt.stabilization(&s.x, 0.1, mean_diag);
    let (_, merit) = kkt.load(&s, &targets, &stab);
    let c = merit.constraints(&targets);
    let n = 3 * s.x.len();
    let mut force = vec![0.0; n];
    kkt.evaluate(&s, &targets, &stab, Some(&mut force), &mut timings)
        .unwrap();
    // P(r + ∇S): the force along each fluid vertex's ray for radial motion.
    if let Some(rays) = v.fluid_rays() {
        for ((i, d), fluid) in rays.iter().enumerate().zip(v.fluid_vertices()) {
            if fluid {
                let along = d.x * force[3 * i] + d.y * force[3 * i + 1] + d.z * force[3 * i + 2];
                for k in 0..3 {
                    force[3 * i + k] = along * d[k];
                }
            }
        }
    }
    let areas = lumped_areas(v, &s.x);
    let mean_area = areas.iter().sum::<f64>() / areas.len() as f64;
    let norm = |u: &[f64]| u.iter().map(|a| a * a).sum::<f64>().sqrt();
    let scale = norm(&force) + c[0].hypot(c[1]);

    let mut steps = Vec::new();
    for (k, shift) in [0.0, 0.3].into_iter().enumerate() {
        let before = (timings.factorization_s, timings.solve_s);
        let f = kkt.factor(&stab, shift, &mut timings).unwrap();
        assert_eq!(timings.factorizations, k + 1);
        assert!(timings.factorization_s > before.0 && timings.solve_s > before.1);
        assert_eq!(f.shift, shift);
        let step = kkt.step(&f, c).unwrap().unwrap();
        let mut u = step.dx.clone();
        u.extend([step.dtension, -step.dpressure]);
        let mut out = vec![0.0; n + 2];
        kkt.apply(&u, &mut out);
        let mut kdx = vec![0.0; n];
        kkt.hessian_product(&step.dx, &mut kdx);
        for q in 0..n {
            let shifted = shift * mean_diag * areas[q / 3] / mean_area * step.dx[q];
            out[q] += shifted;
            kdx[q] += shifted;
        }
        for (o, f) in out.iter_mut().zip(&force) {
            *o += f;
        }
        let residual = norm(&out[..n]) + (out[n] + c[0]).hypot(out[n + 1] + c[1]);
        let curvature: f64 = step.dx.iter().zip(&kdx).map(|(a, b)| a * b).sum();
        // The reported curvature is δX·(−P(r + ∇S)) + c·δλ, a difference of larger
        // terms: its error is relative to their size.
        let terms =
            norm(&step.dx) * norm(&force) + c[0].hypot(c[1]) * step.dtension.hypot(step.dpressure);
        let off = (step.curvature - curvature).abs() / terms;
        println!(
            "δ = {shift}: KKT residual {:.2e} relative, curvature {:e} off by {off:.1e} of its terms ({terms:e})",
            residual / scale,
            step.curvature,
        );
        // Measured (`cargo test --release --test newton --test radial kkt_step --
        // --nocapture`; composites on level 2, full and radial): residuals up to
        // 3.0e-13 relative, curvatures off by up to 3e-14 of their terms; asserted
        // at 10x.
        assert!(
            residual < 3e-12 * scale,
            "δ = {shift}: residual {residual:e}"
        );
        assert!(
            off < 3e-13,
            "δ = {shift}: curvature {} against {curvature}",
            step.curvature
        );
        steps.push(step);
    }
    let change = steps[0]
        .dx
        .iter()
        .zip(&steps[1].dx)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!("largest change of δX by the shift {change:e}");
    assert!(
        change > 1e-6,
        "the shift did not change the step ({change:e})"
    );

    let old = kkt.factor(&stab, 0.0, &mut timings).unwrap();
    let new = kkt.factor(&stab, 0.0, &mut timings).unwrap();
    assert_eq!(timings.factorizations, 4);
    assert_eq!(
        kkt.step(&old, c).unwrap_err(),
        SolveError::StaleFactorization
    );
    let mut rhs = vec![0.0; n + 2];
    assert_eq!(
        kkt.solve(&old, &mut rhs, 1).unwrap_err(),
        SolveError::StaleFactorization
    );
    assert!(kkt.step(&new, c).unwrap().is_some());
    assert!(kkt.solve(&new, &mut rhs, 1).is_ok());
    steps
}
