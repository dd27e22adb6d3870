//! The pseudo-arclength engine on the analytic samples of
//! `vesicle::numerics::continuation::samples`: folds passed and located, branch points
//! located and switched, the near-double pair, step rejection, hooks, summaries.

use vesicle::numerics::continuation::bordered::BorderedSystem;
use vesicle::numerics::continuation::problem::Result;
use vesicle::numerics::continuation::samples::{
    bratu_fold, Bratu, Dense, DenseSystem, Fold, LogFold, Pitchfork, SplitPair, Spurious,
    Transcritical,
};
use vesicle::numerics::continuation::{
    AcceptedState, Continuation, ContinuationError, ContinuationProblem, Flow, InertiaInfo,
    LocateSettings, ProblemChange, Scaling, Settings, Sign, SpecialPoint, StopReason,
    SwitchDirection, Trace,
};

fn quiet(_: &vesicle::numerics::continuation::Progress) -> Flow {
    Flow::Continue
}

fn settings() -> Settings {
    Settings {
        ds: 0.05,
        ds_max: 0.1,
        keep_solutions: true,
        ..Settings::default()
    }
}

fn trace<P: ContinuationProblem>(
    problem: &mut P,
    settings: Settings,
    u0: &[f64],
    lambda0: f64,
) -> Trace {
    Continuation::new(problem, settings)
        .unwrap()
        .trace(u0, lambda0, Sign::Plus, quiet)
        .unwrap()
}

#[test]
fn fold_is_located_and_passed() {
    let mut problem = Dense::new(Fold);
    let t = trace(
        &mut problem,
        Settings {
            lambda_min: -1.0,
            ..settings()
        },
        &[-1.0],
        -1.0,
    );
    assert_eq!(t.folds.len(), 1, "{:?}", t.folds);
    assert!(t.branch_points.is_empty());
    let fold = &t.folds[0];
    assert!(fold.located);
    // Measured (`cargo test --release --test continuation -- --nocapture` with the
    // values printed): λ = −7.0e-15, u = −8.3e-8 (√|λ|), |u² + λ| ≤ 3.6e-11 along the
    // trace. Tolerances 5-7x over.
    assert!(fold.lambda.abs() < 5e-14, "fold at λ = {}", fold.lambda);
    assert!(fold.u[0].abs() < 5e-7, "fold at u = {}", fold.u[0]);
    assert_eq!((fold.n_neg_before, fold.n_neg_after), (Some(1), Some(0)));
    assert_eq!(
        (fold.det_sign_before, fold.det_sign_after),
        (Some(-1), Some(1))
    );
    assert!((fold.null_vectors[0].vector[0] - 1.0).abs() < 1e-12);
    // Its pseudo-arclength lies between its step's states', near the length of
    // λ = −u² from u = −1 to 0, √5/2 + asinh(2)/4 = 1.478943 (the sum of the steps'
    // projections on their tangents falls short by O(ds²): measured 1.47716, printed
    // by a temporary print).
    let b = t.states.iter().position(|s| s.step == fold.step).unwrap();
    assert!(t.states[b - 1].arclength < fold.arclength && fold.arclength < t.states[b].arclength);
    let length = 5f64.sqrt() / 2.0 + 2f64.asinh() / 4.0;
    assert!(
        (fold.arclength - length).abs() < 5e-3,
        "{} against {length}",
        fold.arclength
    );
    // Through the fold and down the other side.
    assert_eq!(t.stop, StopReason::ParameterBound);
    let (last, u_last) = (t.states.last().unwrap(), t.solutions.last().unwrap()[0]);
    assert!(
        last.lambda < -1.0 && u_last > 1.0,
        "ended at λ = {}, u = {u_last}",
        last.lambda
    );
    for (s, u) in t.states.iter().zip(&t.solutions) {
        assert!((u[0] * u[0] + s.lambda).abs() < 2e-10);
        assert_eq!(s.n_neg, Some(usize::from(u[0] < 0.0)));
    }
}

/// With `land_on_bounds` the trace through the fold of u² + λ = 0 ends on the bound
/// λ = −1 itself, on the curve (u = 1 to the corrector's tolerance), after the same
/// fold; without it, one step past the bound (the test above).
#[test]
fn a_trace_that_lands_ends_on_its_bound() {
    let mut problem = Dense::new(Fold);
    let t = trace(
        &mut problem,
        Settings {
            lambda_min: -1.0,
            land_on_bounds: true,
            ..settings()
        },
        &[-1.0],
        -1.0,
    );
    assert_eq!(t.folds.len(), 1, "{:?}", t.folds);
    assert_eq!(t.stop, StopReason::ParameterBound);
    let (last, u_last) = (t.states.last().unwrap(), t.solutions.last().unwrap()[0]);
    // The landing step is corrected at fixed λ: exactly the bound.
    assert_eq!(last.lambda, -1.0);
    // Measured |u − 1| = 0 to print precision (the corrector's tolerance is 1e-10 on
    // |G| = |u² + λ|, so |u − 1| ≤ 5e-11).
    assert!((u_last - 1.0).abs() < 5e-11, "u = {u_last}");
    // The ordinary trace takes the same steps and replaces only the last one, which
    // ends past the bound (here the state before it is at λ = −0.99976, 2.4e-4 short).
    let mut ordinary = Dense::new(Fold);
    let o = trace(
        &mut ordinary,
        Settings {
            lambda_min: -1.0,
            ..settings()
        },
        &[-1.0],
        -1.0,
    );
    assert_eq!(o.states.len(), t.states.len());
    let n = t.states.len() - 1;
    for (a, b) in t.states[..n].iter().zip(&o.states[..n]) {
        assert_eq!(a.lambda, b.lambda);
    }
    assert!(o.states[n].lambda < -1.0 && t.states[n - 1].lambda > -1.0);
}

/// The engine does not care what λ is: a parameter p continued in λ = ln p, whose
/// G_λ = p varies along the branch, folds where the closed form says.
#[test]
fn fold_in_a_logarithmic_parameter_is_located_and_passed() {
    let mut problem = Dense::new(LogFold);
    let u0 = 0.9_f64;
    let lambda0 = (u0 - u0.powi(3)).ln();
    let t = trace(
        &mut problem,
        Settings {
            lambda_min: 0.05f64.ln(),
            ..settings()
        },
        &[u0],
        lambda0,
    );
    assert_eq!(t.folds.len(), 1, "{:?}", t.folds);
    let fold = &t.folds[0];
    assert!(fold.located);
    let error = (fold.lambda - LogFold::fold()).abs();
    eprintln!(
        "fold at λ = {} (error {error:.1e}), u = {}",
        fold.lambda, fold.u[0]
    );
    assert!(error < 1e-9, "fold at λ = {}", fold.lambda);
    assert!(
        (fold.u[0] - 3f64.sqrt().recip()).abs() < 1e-4,
        "u = {}",
        fold.u[0]
    );
    assert_eq!((fold.n_neg_before, fold.n_neg_after), (Some(0), Some(1)));
    // Through the fold and down the middle branch to the bound.
    assert_eq!(t.stop, StopReason::ParameterBound);
    let u_last = t.solutions.last().unwrap()[0];
    assert!(u_last < 3f64.sqrt().recip() && u_last > 0.0, "u = {u_last}");
    for (s, u) in t.states.iter().zip(&t.solutions) {
        assert!((u[0].powi(3) - u[0] + s.lambda.exp()).abs() < 1e-9);
    }
}

#[test]
fn pitchfork_is_located_and_both_sides_of_the_new_branch_followed() {
    // Curved branches (λ enters as p = λ + 0.3 λ²): the test functions are not linear.
    let sample = Pitchfork { bend: 0.3 };
    let lambda_bp = sample.branch_point();
    let mut problem = Dense::new(Pitchfork { bend: 0.3 });
    let s = Settings {
        lambda_max: 2.0,
        ..settings()
    };
    let t = trace(&mut problem, s, &[0.0, 0.0], 0.0);
    assert!(t.folds.is_empty());
    assert_eq!(t.branch_points.len(), 1);
    let bp = &t.branch_points[0];
    assert!(bp.located);
    // 6 evaluations (measured, printed by a temporary print): the secant from the
    // bracket's first step on, with the Ritz values carried to a; a bisection there
    // costs more.
    assert!(bp.iterations <= 6, "{} evaluations", bp.iterations);
    // Measured (printed by a run of this test): λ − λ_bp = −5.8e-11, u₀ − 1 = −8.6e-11,
    // null-vector residual 8.6e-11, primary branch off by ≤ 1.7e-15; the secondary
    // branches by ≤ 5.9e-11 (a) and 4.9e-10 (b). Tolerances 6-9x over.
    assert!(
        (bp.lambda - lambda_bp).abs() < 5e-10,
        "branch point at λ = {}, exact {lambda_bp}",
        bp.lambda
    );
    assert!((bp.u[0] - 1.0).abs() < 5e-10 && bp.u[1].abs() < 1e-12);
    assert_eq!((bp.n_neg_before, bp.n_neg_after), (Some(0), Some(1)));
    let phi = &bp.null_vectors[0];
    assert!((phi.vector[1] - 1.0).abs() < 1e-9 && phi.residual < 5e-10);
    for (state, u) in t.states.iter().zip(&t.solutions) {
        let [a, b] = sample.primary(state.lambda);
        assert!((u[0] - a).abs() < 1e-14 && (u[1] - b).abs() < 1e-12);
    }

    let mut engine = Continuation::new(&mut problem, s).unwrap();
    for (direction, side) in [
        (SwitchDirection::Bifurcation { null_vector: 0 }, Sign::Plus),
        (SwitchDirection::Bifurcation { null_vector: 0 }, Sign::Minus),
        (SwitchDirection::NullVector { index: 0 }, Sign::Plus),
    ] {
        let branch = engine
            .switch_branch(bp, direction, side, 0.05, quiet)
            .unwrap();
        assert_eq!(branch.stop, StopReason::ParameterBound);
        assert!(branch.states.len() > 5);
        for (state, u) in branch.states.iter().zip(&branch.solutions) {
            let [a, b] = sample.secondary(state.lambda);
            assert!(
                (u[0] - a).abs() < 5e-10,
                "a = {} at λ = {}",
                u[0],
                state.lambda
            );
            assert!(
                (u[1] - side.value() * b).abs() < 3e-9,
                "b = {} at λ = {}",
                u[1],
                state.lambda
            );
            // The supercritical branch is stable.
            assert_eq!(state.n_neg, Some(0));
        }
    }
}

/// A problem whose factorization counts a spurious mode (as the vesicle's stabilized
/// K does) but which supplies its true stability: only the real pitchfork is found,
/// located on the true spectrum, with the true null vector, and switching works.
/// Without the problem's own stability the spurious change would be reported.
#[test]
fn branch_points_are_found_on_the_problems_own_stability() {
    let sample = Pitchfork { bend: 0.3 };
    let lambda_bp = sample.branch_point();
    let s = Settings {
        lambda_max: 2.0,
        ..settings()
    };
    let spurious_at = 0.41;
    let mut blind = Spurious {
        dense: Dense::new(Pitchfork { bend: 0.3 }),
        spurious_at,
        own_stability: false,
    };
    let t = trace(&mut blind, s, &[0.0, 0.0], 0.0);
    assert!(
        t.branch_points
            .iter()
            .any(|p| (p.lambda - spurious_at).abs() < 0.05),
        "the spurious count change is seen without the problem's stability"
    );

    let mut problem = Spurious {
        dense: Dense::new(Pitchfork { bend: 0.3 }),
        spurious_at,
        own_stability: true,
    };
    let t = trace(&mut problem, s, &[0.0, 0.0], 0.0);
    assert_eq!(t.branch_points.len(), 1, "{:?}", t.branch_points);
    let bp = &t.branch_points[0];
    assert!(bp.located);
    // 6 evaluations, as without the problem's own spectrum (measured).
    assert!(bp.iterations <= 6, "{} evaluations", bp.iterations);
    // Measured as in the pitchfork above: λ − λ_bp = −5.8e-11, null vector exact,
    // its eigenvalue 8.6e-11, the switched branch off by ≤ 5.9e-11 (a), 4.9e-10 (b).
    assert!(
        (bp.lambda - lambda_bp).abs() < 5e-10,
        "branch point at λ = {}, exact {lambda_bp}",
        bp.lambda
    );
    assert_eq!((bp.n_neg_before, bp.n_neg_after), (Some(0), Some(1)));
    let phi = &bp.null_vectors[0];
    assert!(phi.vector[0].abs() < 1e-12 && (phi.vector[1] - 1.0).abs() < 1e-9);
    assert!(phi.rayleigh.abs() < 5e-10, "eigenvalue {}", phi.rayleigh);
    // The summary's counts are the true ones on both sides of the spurious λ_s.
    for state in &t.states {
        let expected = usize::from(sample.p(state.lambda) > 1.0);
        assert_eq!(state.n_neg, Some(expected), "at λ = {}", state.lambda);
    }
    let mut engine = Continuation::new(&mut problem, s).unwrap();
    let branch = engine
        .switch_branch(
            bp,
            SwitchDirection::NullVector { index: 0 },
            Sign::Plus,
            0.05,
            quiet,
        )
        .unwrap();
    assert!(branch.states.len() > 5);
    assert!(branch.branch_points.is_empty());
    for (state, u) in branch.states.iter().zip(&branch.solutions) {
        let [a, b] = sample.secondary(state.lambda);
        assert!((u[0] - a).abs() < 5e-10 && (u[1] - b).abs() < 3e-9);
        assert_eq!(state.n_neg, Some(0));
    }
}

#[test]
fn bifurcation_equation_gives_the_transcritical_direction() {
    let mut problem = Dense::new(Transcritical);
    let s = Settings {
        lambda_max: 1.0,
        ..settings()
    };
    let t = trace(&mut problem, s, &[0.0], -1.0);
    let bp = &t.branch_points[0];
    // Measured: λ = 5.8e-11, the branch u = λ followed to 5.8e-11, the first point
    // exact to 7e-18. Tolerances 8x over (the first point: a few ulps).
    assert!(bp.lambda.abs() < 5e-10);
    let mut engine = Continuation::new(&mut problem, s).unwrap();
    let ds = 0.05;
    let branch = engine
        .switch_branch(
            bp,
            SwitchDirection::Bifurcation { null_vector: 0 },
            Sign::Plus,
            ds,
            quiet,
        )
        .unwrap();
    // The new branch u = λ is straight: a first step along its tangent (1, 1)/√2
    // lands exactly at u = λ = ds/√2.
    let first = branch.solutions[0][0];
    assert!(
        (first - ds / 2f64.sqrt()).abs() < 1e-15,
        "first point u = {first}"
    );
    for (state, u) in branch.states.iter().zip(&branch.solutions) {
        assert!((u[0] - state.lambda).abs() < 5e-10);
    }
    assert!(branch.states.last().unwrap().lambda > 1.0);
}

/// The split of the pair's two eigenvalues, μ = (0, SPLIT).
const SPLIT: f64 = 1e-3;

/// Steps long enough that both crossings of the split pair, traced from λ = −0.47,
/// fall into one, with the location settings `locate`.
fn split_pair_settings(locate: LocateSettings) -> Settings {
    Settings {
        ds: 0.1,
        ds_max: 0.25,
        lambda_max: 0.5,
        null_space_dimension: 2,
        locate,
        ..settings()
    }
}

#[test]
fn split_pair_gives_two_branch_points_with_both_null_vectors() {
    let split = SPLIT;
    let mut problem = Dense::new(SplitPair { mu: [0.0, split] });
    let s = split_pair_settings(LocateSettings::default());
    let t = trace(&mut problem, s, &[0.0, 0.0], -0.47);
    // Both crossings fall into one step (the count drops 2 → 0 at once).
    assert!(
        t.states
            .windows(2)
            .any(|w| w[0].n_neg == Some(2) && w[1].n_neg == Some(0)),
        "{:?}",
        t.states
    );
    assert_eq!(t.branch_points.len(), 2, "{:?}", t.branch_points);
    let (first, second) = (&t.branch_points[0], &t.branch_points[1]);
    // Measured: first λ = 3.9e-11, second λ − split = 9e-19, x-mode residual and
    // y-mode eigenvalue + split 3.9e-11, branches |u_m² − r²| ≤ 3.7e-11 and the other
    // component ≤ 1e-30. Tolerances 5-8x over (round-off level: 1e-12, 1e-15).
    assert!(first.lambda.abs() < 3e-10 && (second.lambda - split).abs() < 1e-12);
    assert_eq!((first.n_neg_before, first.n_neg_after), (Some(2), Some(1)));
    assert_eq!(
        (second.n_neg_before, second.n_neg_after),
        (Some(1), Some(0))
    );
    // At the first point: the x-mode (null), then the y-mode (eigenvalue −split).
    let [x_mode, y_mode] = [&first.null_vectors[0], &first.null_vectors[1]];
    assert!((x_mode.vector[0] - 1.0).abs() < 1e-9 && x_mode.residual < 3e-10);
    assert!((y_mode.vector[1] - 1.0).abs() < 1e-9);
    assert!(
        (y_mode.rayleigh + split).abs() < 3e-10,
        "{}",
        y_mode.rayleigh
    );

    let mut engine = Continuation::new(&mut problem, s).unwrap();
    let on_branch = |branch: &Trace, mode: usize| {
        assert!(branch.states.len() > 3);
        for (state, u) in branch.states.iter().zip(&branch.solutions) {
            let r2 = state.lambda - [0.0, split][mode];
            assert!(u[1 - mode].abs() < 1e-15 && (u[mode] * u[mode] - r2).abs() < 2e-10);
        }
    };
    let x_branch = engine
        .switch_branch(
            first,
            SwitchDirection::NullVector { index: 0 },
            Sign::Plus,
            0.05,
            quiet,
        )
        .unwrap();
    on_branch(&x_branch, 0);
    // The caller may pick the other mode of the pair at the same point ...
    let y_branch = engine
        .switch_branch(
            first,
            SwitchDirection::NullVector { index: 1 },
            Sign::Plus,
            0.05,
            quiet,
        )
        .unwrap();
    on_branch(&y_branch, 1);
    // ... or leave from the second point, whose simple null vector is the y-mode.
    let y_again = engine
        .switch_branch(
            second,
            SwitchDirection::Bifurcation { null_vector: 0 },
            Sign::Minus,
            0.05,
            quiet,
        )
        .unwrap();
    on_branch(&y_again, 1);
    assert!(y_again.solutions[1][1] < 0.0);
}

#[test]
fn too_long_steps_are_rejected_and_the_trace_recovers() {
    let mut problem = Dense::new(Fold);
    let t = trace(
        &mut problem,
        Settings {
            ds: 2.0,
            ds_max: 2.0,
            lambda_min: -1.0,
            ..settings()
        },
        &[-1.0],
        -1.0,
    );
    assert!(t.rejected_steps > 0);
    assert_eq!(t.rejections.len(), t.rejected_steps);
    assert_eq!(t.rejections[0].from_step, 0);
    assert!(t.rejections[0].ds == 2.0);
    assert_eq!(t.folds.len(), 1);
    // Measured: λ = 4.7e-12 (6x).
    assert!(t.folds[0].lambda.abs() < 3e-11);
    assert_eq!(t.stop, StopReason::ParameterBound);
}

/// G = (u₁ − λ, u₂ − λ²) with the u₂ row of its Jacobian reported at 0.4 of its
/// true size: every corrector step in u₂ is 2.5 times too long, so a full step
/// multiplies that error by −1.5 and a halved one by −0.25 (a stiff term whose step
/// overshoots, as on the thin solids). Only the halved steps of the corrector
/// converge.
struct Overshooting;

impl DenseSystem for Overshooting {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = u[0] - lambda;
        out[1] = u[1] - lambda * lambda;
    }
    fn jacobian(&self, _: &[f64], _: f64) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.4])
    }
    fn d_lambda(&self, _: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = -1.0;
        out[1] = -2.0 * lambda;
    }
}

#[test]
fn a_corrector_whose_full_steps_overshoot_converges_by_halving_them() {
    let mut problem = Dense::new(Overshooting);
    let t = Continuation::new(
        &mut problem,
        Settings {
            ds: 1e-4,
            ds_max: 1e-4,
            tolerance: 1e-12,
            max_steps: 20,
            detect_folds: false,
            detect_branch_points: false,
            keep_solutions: true,
            ..Settings::default()
        },
    )
    .unwrap()
    .trace(&[0.0, 0.0], 0.0, Sign::Plus, quiet)
    .unwrap();
    // Every step's corrector converged (without the halvings the first one diverges
    // at its second iteration and the step falls below ds_min).
    assert_eq!(t.stop, StopReason::MaxSteps, "{:?}", t.rejections);
    assert_eq!(t.rejected_steps, 0, "{:?}", t.rejections);
    for (s, u) in t.states.iter().zip(&t.solutions) {
        assert!(
            (u[1] - s.lambda * s.lambda).abs() < 1e-12,
            "{u:?} at {}",
            s.lambda
        );
    }
    assert!(t.states.last().unwrap().lambda > 1e-4);
}

#[test]
fn a_step_below_ds_min_is_a_clear_failure_with_the_partial_trace() {
    let mut problem = Dense::new(Fold);
    let s = Settings {
        ds: 0.04,
        ds_min: 0.01,
        max_angle: 1e-4,
        ..settings()
    };
    let err = Continuation::new(&mut problem, s)
        .unwrap()
        .trace(&[-1.0], -1.0, Sign::Plus, quiet)
        .unwrap_err();
    let message = err.to_string();
    let ContinuationError::StepTooSmall {
        ds_min,
        trace,
        lambda,
        ..
    } = err
    else {
        panic!("unexpected error {err:?}");
    };
    assert_eq!(ds_min, 0.01);
    assert_eq!(lambda, -1.0);
    assert_eq!(trace.states.len(), 1);
    assert_eq!(trace.rejected_steps, 3);
    assert!(
        message.contains("ds_min") && message.contains("tangent turned"),
        "{message}"
    );
}

/// λ* of the Bratu problem from two meshes (h and h/2), Richardson-extrapolated.
#[test]
fn bratu_fold_matches_the_closed_form() {
    let exact = bratu_fold();
    assert!((exact - 3.513_830_719).abs() < 1e-9, "λ* = {exact}");
    let fold_on = |n: usize| -> SpecialPoint {
        let mut problem = Bratu::new(n).unwrap();
        let t = trace(
            &mut problem,
            Settings {
                ds: 0.1,
                ds_max: 0.5,
                lambda_min: 1.0,
                ..settings()
            },
            &vec![0.0; n],
            0.0,
        );
        assert_eq!(t.stop, StopReason::ParameterBound);
        assert_eq!(t.folds.len(), 1);
        assert!(t.branch_points.is_empty());
        let fold = t.folds[0].clone();
        assert!(fold.located);
        assert_eq!((fold.n_neg_before, fold.n_neg_after), (Some(0), Some(1)));
        // Past the fold: the upper branch, with larger u.
        let max_norm = t.states.iter().map(|s| s.u_norm).fold(0.0, f64::max);
        assert!(t.states.last().unwrap().u_norm == max_norm);
        println!(
            "N = {n}: fold λ = {:.10} (error estimate {:.1e}), {} steps, {} rejected, {:.3} s",
            fold.lambda, fold.lambda_error, t.accepted_steps, t.rejected_steps, t.wall_s
        );
        fold
    };
    let (coarse, fine) = (fold_on(63), fold_on(127));
    let extrapolated = (4.0 * fine.lambda - coarse.lambda) / 3.0;
    println!(
        "λ* = {exact:.10}; h = 1/64: {:.2e}, h = 1/128: {:.2e}, extrapolated: {:.2e}",
        coarse.lambda - exact,
        fine.lambda - exact,
        extrapolated - exact
    );
    // O(h²) on each mesh, O(h⁴) extrapolated. Measured (printed above): h = 1/128 off
    // by 1.12e-4, the ratio of the errors 3.98, extrapolated off by 8.4e-9.
    assert!((fine.lambda - exact).abs() < 5e-4);
    assert!((coarse.lambda - exact).abs() > 3.5 * (fine.lambda - exact).abs());
    assert!((extrapolated - exact).abs() < 5e-8);
}

/// The fold of the discrete Bratu problem and of the quadratic fold, located with the
/// default tolerances (`LocateSettings`: estimated λ error 1e-9, |dλ/ds| 1e-10,
/// bracket 1e-10), against a second trace with every location tolerance and the
/// corrector's a thousand times tighter and steps a fifth as long (so another
/// bracket): the two agree within the stated λ tolerance, and the default run's own
/// error estimate is within it too.
#[test]
fn folds_are_located_to_the_stated_tolerance_against_a_tighter_run() {
    let default = Settings {
        lambda_min: -1.0,
        ..settings()
    };
    let tight = Settings {
        ds: default.ds / 5.0,
        ds_max: default.ds_max / 5.0,
        tolerance: 1e-3 * default.tolerance,
        locate: LocateSettings {
            lambda_tolerance: 1e-3 * default.locate.lambda_tolerance,
            test_tolerance: 1e-3 * default.locate.test_tolerance,
            arclength_tolerance: 1e-3 * default.locate.arclength_tolerance,
            max_iterations: 200,
            ..default.locate
        },
        ..default
    };
    let stated = default.locate.lambda_tolerance;
    let compare = |name: &str, fold: &dyn Fn(Settings) -> SpecialPoint| {
        let (coarse, fine) = (fold(default), fold(tight));
        assert!(coarse.located && fine.located);
        let difference = (coarse.lambda - fine.lambda).abs();
        println!(
            "{name}: fold λ = {:.15} (default) vs {:.15} (tight), difference {difference:.1e}, estimates {:.1e} and {:.1e}",
            coarse.lambda, fine.lambda, coarse.lambda_error, fine.lambda_error
        );
        assert!(difference <= stated, "{name}: {difference:e}");
        assert!(
            coarse.lambda_error <= stated,
            "{name}: {}",
            coarse.lambda_error
        );
        fine
    };
    let n = 63;
    compare("Bratu N = 63", &|s: Settings| {
        let mut problem = Bratu::new(n).unwrap();
        let s = Settings {
            ds: 2.0 * s.ds,
            ds_max: 5.0 * s.ds_max,
            lambda_min: 3.0,
            ..s
        };
        trace(&mut problem, s, &vec![0.0; n], 0.0).folds[0].clone()
    });
    let fine = compare("u² + λ", &|s: Settings| {
        trace(&mut Dense::new(Fold), s, &[-1.0], -1.0).folds[0].clone()
    });
    // u² + λ = 0 folds at λ = 0 exactly.
    assert!(
        fine.lambda.abs() <= tight.locate.lambda_tolerance,
        "{}",
        fine.lambda
    );
    // The tight run's own estimate is within its own tolerance.
    assert!(
        fine.lambda_error <= tight.locate.lambda_tolerance,
        "{}",
        fine.lambda_error
    );
}

/// Block elimination next to a singular G_u, with and without one refinement step.
#[test]
fn bordered_refinement_near_fold() {
    let n = 127;
    let mut problem = Bratu::new(n).unwrap();
    let t = trace(
        &mut problem,
        Settings {
            ds: 0.1,
            ds_max: 0.5,
            lambda_min: 3.0,
            ..settings()
        },
        &vec![0.0; n],
        0.0,
    );
    let fold = &t.folds[0];
    println!(
        "smallest eigenvalue at the fold: {:.2e}",
        fold.null_vectors[0].rayleigh
    );
    // Measured −1.3e-10 with CI's build (no LTO, 16 codegen units) and −1.22e-9 with
    // the release profile's thin LTO and one codegen unit (against eigenvalues ~π² of
    // the Bratu operator): the fold's location is converged to the locator's
    // tolerance, and what is left differs with the compiled code. Bound 4x over the
    // larger.
    assert!(fold.null_vectors[0].rayleigh.abs() < 5e-9);
    problem.prepare(&fold.u, fold.lambda).unwrap();
    let mut g_lambda = vec![0.0; n];
    problem
        .d_residual_d_parameter(&fold.u, fold.lambda, &mut g_lambda)
        .unwrap();
    // The arclength border of the fold's tangent, and a right-hand side of order one.
    let h = problem.spacing();
    let c: Vec<f64> = fold.tangent_u.iter().map(|x| h * x).collect();
    let d = fold.tangent_lambda;
    let f: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let g = 0.5;
    let mut residuals = Vec::new();
    for steps in [0, 1] {
        let mut bordered = BorderedSystem::new(n);
        bordered.set_column(&mut problem, &g_lambda).unwrap();
        let mut y = f.clone();
        let eta = bordered
            .solve(&mut problem, &c, d, &mut y, g, steps)
            .unwrap();
        let mut r = vec![0.0; n];
        problem.apply_jacobian(&y, &mut r).unwrap();
        let top: f64 = (0..n)
            .map(|i| (r[i] + g_lambda[i] * eta - f[i]).powi(2))
            .sum();
        let last: f64 = (0..n).map(|i| c[i] * y[i]).sum::<f64>() + d * eta - g;
        let rhs: f64 = (f.iter().map(|x| x * x).sum::<f64>() + g * g).sqrt();
        residuals.push((top + last * last).sqrt() / rhs);
    }
    println!(
        "relative residual of M: BED {:.2e}, BED + 1 refinement {:.2e}",
        residuals[0], residuals[1]
    );
    // Measured: 8.7e-10 without, 1.4e-15 with one refinement step (7x).
    assert!(residuals[1] < 1e-14 && residuals[1] <= residuals[0]);
}

/// A problem that changes at every accepted state: the fold with a proximal term
/// `μ (u − u_a)` anchored at the last accepted state, as the vesicle's tangential
/// stabilization is.
struct Anchored {
    inner: Dense<Fold>,
    anchor: f64,
    mu: f64,
    accepted: usize,
}

impl ContinuationProblem for Anchored {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        self.inner.residual(u, lambda, out)?;
        out[0] += self.mu * (u[0] - self.anchor);
        Ok(())
    }
    fn prepare(&mut self, u: &[f64], lambda: f64) -> Result<InertiaInfo> {
        // G_u = 2u + μ: shift the point the inner Jacobian is evaluated at.
        self.inner.prepare(&[u[0] + 0.5 * self.mu], lambda)
    }
    fn solve(&mut self, rhs: &mut [f64], k: usize) -> Result<()> {
        self.inner.solve(rhs, k)
    }
    fn apply_jacobian(&mut self, v: &[f64], out: &mut [f64]) -> Result<()> {
        self.inner.apply_jacobian(v, out)
    }
    fn scaling(&self) -> Scaling {
        Scaling::identity(1)
    }
    fn accepted(&mut self, state: &AcceptedState<'_>) -> Result<ProblemChange> {
        self.accepted += 1;
        self.anchor = state.u[0];
        Ok(ProblemChange::Changed)
    }
}

#[test]
fn a_problem_changed_by_the_hook_is_recorrected() {
    let mu = 1e-2;
    let mut problem = Anchored {
        inner: Dense::new(Fold),
        anchor: -1.0,
        mu,
        accepted: 0,
    };
    let t = trace(
        &mut problem,
        Settings {
            lambda_min: -1.0,
            ..settings()
        },
        &[-1.0],
        -1.0,
    );
    assert_eq!(problem.accepted, t.states.len());
    assert_eq!(t.folds.len(), 1);
    // The fold of u² + λ + μ(u − u_a) with u_a one step behind: |λ| = O(μ · ds).
    assert!(t.folds[0].lambda.abs() < mu * settings().ds_max);
    for (s, u) in t.states.iter().zip(&t.solutions) {
        assert!((u[0] * u[0] + s.lambda).abs() < mu * settings().ds_max);
    }
    assert_eq!(t.stop, StopReason::ParameterBound);
}

#[test]
fn progress_reports_every_step_and_can_cancel() {
    let mut problem = Dense::new(Pitchfork { bend: 0.0 });
    let mut seen = Vec::new();
    let t = Continuation::new(&mut problem, settings())
        .unwrap()
        .trace(&[0.0, 0.0], 0.0, Sign::Plus, |p| {
            seen.push((p.step, p.lambda, p.ds, p.corrector_iterations, p.accepted));
            if p.step == 5 {
                Flow::Stop
            } else {
                Flow::Continue
            }
        })
        .unwrap();
    assert_eq!(t.stop, StopReason::Cancelled);
    assert_eq!(t.states.len(), 6);
    assert_eq!(seen.len(), 5);
    for (i, (step, lambda, ds, _, accepted)) in seen.iter().enumerate() {
        assert_eq!(*step, i + 1);
        assert!(accepted);
        assert_eq!(*lambda, t.states[i + 1].lambda);
        assert_eq!(*ds, t.states[i + 1].ds);
    }
}

#[test]
fn trace_summary_is_json() {
    let mut problem = Dense::new(Pitchfork { bend: 0.0 });
    let t = trace(
        &mut problem,
        Settings {
            lambda_max: 1.5,
            ..settings()
        },
        &[0.0, 0.0],
        0.0,
    );
    let json = serde_json::to_value(&t).unwrap();
    assert_eq!(json["accepted_steps"], t.accepted_steps);
    assert_eq!(json["rejected_steps"], 0);
    assert_eq!(json["stop"], "ParameterBound");
    let bp = &json["branch_points"][0];
    assert_eq!(bp["kind"], "BranchPoint");
    assert_eq!(
        (bp["n_neg_before"].clone(), bp["n_neg_after"].clone()),
        (0.into(), 1.into())
    );
    // Measured: 1.1e-16.
    assert!((bp["lambda"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!(bp.get("u").is_none() && bp["null_vectors"][0].get("vector").is_none());
    assert!(json["wall_s"].as_f64().unwrap() >= 0.0);
    assert_eq!(json["states"].as_array().unwrap().len(), t.states.len());
}

#[test]
fn bad_settings_and_inputs_are_named() {
    let mut problem = Dense::new(Fold);
    let bad = Settings {
        ds: 1.0,
        ds_max: 0.1,
        ..Settings::default()
    };
    let err = Continuation::new(&mut problem, bad).err().unwrap();
    assert!(err.to_string().contains("continuation.ds"), "{err}");
    let err = Continuation::new(&mut problem, Settings::default())
        .unwrap()
        .trace(&[0.0, 1.0], 0.0, Sign::Plus, quiet)
        .unwrap_err();
    assert!(matches!(
        err,
        ContinuationError::Dimension {
            expected: 1,
            found: 2
        }
    ));
    // Exactly at the fold the tangent is not defined by λ's direction.
    let err = Continuation::new(&mut problem, Settings::default())
        .unwrap()
        .trace(&[0.0], 0.0, Sign::Plus, quiet)
        .unwrap_err();
    assert!(matches!(err, ContinuationError::Start { .. }), "{err}");
    // A malformed sparse pattern is an error, not a panic.
    let err =
        vesicle::numerics::linear::SymmetricFactor::with_pattern(2, vec![0, 1, 2], vec![0, 0])
            .err();
    assert!(err.unwrap().to_string().contains("column 1"));
}

/// The transcritical sample with a residual floor: evaluation k adds
/// `(−1)ᵏ floor (1 + 0.1 sin k)`, which no Newton step can cancel (the next evaluation
/// flips it), as round-off leaves a floor in a thin solid's residual.
struct Floored {
    floor: f64,
    evaluations: std::cell::Cell<usize>,
}

impl DenseSystem for Floored {
    fn dim(&self) -> usize {
        Transcritical.dim()
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        Transcritical.residual(u, lambda, out);
        let k = self.evaluations.get() + 1;
        self.evaluations.set(k);
        let sign = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        out[0] += sign * self.floor * (1.0 + 0.1 * (k as f64).sin());
    }
    fn jacobian(&self, u: &[f64], lambda: f64) -> nalgebra::DMatrix<f64> {
        Transcritical.jacobian(u, lambda)
    }
    fn d_lambda(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        Transcritical.d_lambda(u, lambda, out)
    }
}

/// A corrector that stagnates within FLOOR_BAND of the tolerance has converged as far
/// as the arithmetic allows (module doc of solve::newton); a floor further above the
/// tolerance still fails the trace.
#[test]
fn a_residual_floor_within_the_band_is_converged_and_one_above_it_is_not() {
    let floor = 1e-9;
    let run = |tolerance: f64| {
        let mut problem = Dense::new(Floored {
            floor,
            evaluations: std::cell::Cell::new(0),
        });
        let settings = Settings {
            tolerance,
            max_steps: 5,
            detect_branch_points: false,
            detect_folds: false,
            ..settings()
        };
        Continuation::new(&mut problem, settings)
            .unwrap()
            .trace(&[1.0], 1.0, Sign::Plus, quiet)
    };
    let t = run(floor / 3.0).expect("converged at the floor");
    assert_eq!(t.accepted_steps, 5);
    assert!(
        run(floor / 30.0).is_err(),
        "a floor 30x the tolerance must fail"
    );
}

/// `(u² + λ, s(u)·v)`: the fold of u² + λ with a second unknown whose eigenvalue
/// s(u) is −1 (a count of one more throughout: 2 → 1 across the fold) or u (crossing
/// zero at the fold itself: 2 → 0). Symmetric at v = 0, the branch followed.
struct FoldWithSecondMode {
    crosses_at_the_fold: bool,
}

impl DenseSystem for FoldWithSecondMode {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = u[0] * u[0] + lambda;
        out[1] = self.second(u[0]) * u[1];
    }
    fn jacobian(&self, u: &[f64], _: f64) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_row_slice(2, 2, &[2.0 * u[0], 0.0, 0.0, self.second(u[0])])
    }
    fn d_lambda(&self, _: &[f64], _: f64, out: &mut [f64]) {
        out.copy_from_slice(&[1.0, 0.0]);
    }
}

impl FoldWithSecondMode {
    fn second(&self, u: f64) -> f64 {
        if self.crosses_at_the_fold {
            u
        } else {
            -1.0
        }
    }
}

#[test]
fn a_fold_changes_the_count_by_one_from_any_count_and_more_is_unresolved() {
    let run = |crosses_at_the_fold| {
        let mut problem = Dense::new(FoldWithSecondMode {
            crosses_at_the_fold,
        });
        trace(
            &mut problem,
            Settings {
                lambda_min: -1.0,
                ..settings()
            },
            &[-1.0, 0.0],
            -1.0,
        )
    };
    // 2 → 1: the fold's own change, from a count other than zero.
    let t = run(false);
    assert_eq!(t.folds.len(), 1);
    assert!(t.folds[0].located && t.folds[0].lambda.abs() < 5e-14);
    assert_eq!(
        (t.folds[0].n_neg_before, t.folds[0].n_neg_after),
        (Some(2), Some(1))
    );
    assert!(t.unresolved.is_empty(), "{:?}", t.unresolved);
    assert!(t.branch_points.is_empty());
    // 2 → 0: a second eigenvalue crossing at the fold is reported as unresolved, at
    // the fold's step, and not located as a branch point.
    let t = run(true);
    assert_eq!(t.folds.len(), 1);
    assert!(t.branch_points.is_empty());
    assert_eq!(t.unresolved.len(), 1, "{:?}", t.unresolved);
    let change = &t.unresolved[0];
    assert_eq!((change.indicator_before, change.indicator_after), (2, 0));
    assert_eq!(change.step, t.folds[0].step);
    assert!(change.lambda_before < 0.0 && change.lambda_after < 0.0);
}

/// The solves, products and λ-derivative of a wrapper problem, taken from its `inner`
/// problem unchanged (the wrappers change the factorization's outcome or the scaling).
macro_rules! linear_algebra_of_inner {
    () => {
        fn solve(&mut self, rhs: &mut [f64], k: usize) -> Result<()> {
            self.inner.solve(rhs, k)
        }
        fn apply_jacobian(&mut self, v: &[f64], out: &mut [f64]) -> Result<()> {
            self.inner.apply_jacobian(v, out)
        }
        fn d_residual_d_parameter(
            &mut self,
            u: &[f64],
            lambda: f64,
            out: &mut [f64],
        ) -> Result<()> {
            self.inner.d_residual_d_parameter(u, lambda, out)
        }
    };
}

/// A factorization of u² + λ's G_u, seen from the last accepted state a: its
/// σ = ⟨t_a, x − x_a⟩ (every point of one correction has the same σ), u, and whether
/// it was made to fail.
#[derive(Clone, Copy, Debug)]
struct Factorization {
    anchor_step: usize,
    sigma: f64,
    u: f64,
    failed: bool,
}

/// u² + λ whose factorization fails at the first point of a correction near the fold
/// (|u| < `near` there: the predictor, at a new σ) unless the previous new point failed,
/// so that each point fails once and its retry (a new σ) does not; with `always`,
/// every new point there fails. This is what an exactly singular G_u does where a
/// secant step of the fold search lands on the fold. A σ seen before never fails (the
/// located point's null vectors are computed there again).
struct FailingNearTheFold {
    inner: Dense<Fold>,
    near: f64,
    always: bool,
    anchor: (usize, [f64; 2], [f64; 2]),
    seen: Vec<f64>,
    last_failed: bool,
    log: Vec<Factorization>,
}

impl FailingNearTheFold {
    fn new(near: f64, always: bool) -> Self {
        FailingNearTheFold {
            inner: Dense::new(Fold),
            near,
            always,
            anchor: (0, [f64::NAN; 2], [f64::NAN; 2]),
            seen: Vec::new(),
            last_failed: false,
            log: Vec::new(),
        }
    }
}

impl ContinuationProblem for FailingNearTheFold {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        self.inner.residual(u, lambda, out)
    }
    fn prepare(&mut self, u: &[f64], lambda: f64) -> Result<InertiaInfo> {
        let (anchor_step, x, t) = self.anchor;
        let sigma = t[0] * (u[0] - x[0]) + t[1] * (lambda - x[1]);
        let new = !self.seen.iter().any(|s| (s - sigma).abs() < 1e-13);
        let mut failed = false;
        if new {
            self.seen.push(sigma);
            failed = u[0].abs() < self.near && (self.always || !self.last_failed);
            self.last_failed = failed;
        }
        self.log.push(Factorization {
            anchor_step,
            sigma,
            u: u[0],
            failed,
        });
        if failed {
            return Err("G_u made singular near the fold".into());
        }
        self.inner.prepare(u, lambda)
    }
    linear_algebra_of_inner!();
    fn accepted(&mut self, state: &AcceptedState<'_>) -> Result<ProblemChange> {
        self.anchor = (
            state.step,
            [state.u[0], state.lambda],
            [state.tangent_u[0], state.tangent_lambda],
        );
        self.seen.clear();
        Ok(ProblemChange::Unchanged)
    }
}

/// The fold search's evaluations, in order, as (σ, u, whether its first factorization
/// failed), from the log of the fold's step (a = its previous state): the points
/// after the last one at b's σ, which the corrector's hyperplane makes the step's ds.
fn fold_search(problem: &FailingNearTheFold, a_step: usize, sigma_b: f64) -> Vec<(f64, f64, bool)> {
    let log: Vec<_> = problem
        .log
        .iter()
        .filter(|f| f.anchor_step == a_step)
        .collect();
    let start = log
        .iter()
        .rposition(|f| (f.sigma - sigma_b).abs() < 1e-12)
        .expect("b's correction is in the log");
    let mut points: Vec<(f64, f64, bool)> = Vec::new();
    for f in &log[start + 1..] {
        match points.last_mut() {
            Some(p) if (p.0 - f.sigma).abs() < 1e-13 => p.1 = f.u,
            _ => points.push((f.sigma, f.u, f.failed)),
        }
    }
    points
}

#[test]
fn a_search_point_whose_factorization_fails_is_retried_towards_the_middle() {
    let settings = Settings {
        lambda_min: -1.0,
        ..settings()
    };
    let mut problem = FailingNearTheFold::new(3e-2, false);
    let t = trace(&mut problem, settings, &[-1.0], -1.0);
    assert_eq!(t.folds.len(), 1);
    let fold = &t.folds[0];
    // Located to the stated λ tolerance (1e-9; the exact fold is at λ = 0).
    assert!(fold.located, "{fold:?}");
    assert!(fold.lambda.abs() <= 1e-9, "fold at λ = {}", fold.lambda);
    assert_eq!(t.stop, StopReason::ParameterBound);
    // Replay the bracket [σ_lo, σ_hi] = [0, σ_b]: a point is on a's side while u < 0
    // (dλ/ds > 0 there). Each failed point is followed by its retry, moved by 0.1 %
    // of the bracket towards its middle.
    let b = t.states.iter().position(|s| s.step == fold.step).unwrap();
    let (sa, sb) = (&t.states[b - 1], &t.states[b]);
    assert!(t.solutions[b - 1][0] < 0.0 && t.solutions[b][0] > 0.0);
    let points = fold_search(&problem, sa.step, sb.arclength - sa.arclength);
    let (mut lo, mut hi) = (0.0, sb.arclength - sa.arclength);
    // Retries from below and from above the middle.
    let mut retried = [0, 0];
    let mut evaluated = points.iter();
    while let Some(&(sigma, u, failed)) = evaluated.next() {
        let (sigma, u) = if failed {
            let &(retry, u, retry_failed) = evaluated.next().expect("a retry follows");
            assert!(!retry_failed);
            let above = sigma > 0.5 * (lo + hi);
            let expected = sigma + if above { -1e-3 } else { 1e-3 } * (hi - lo);
            assert!(
                (retry - expected).abs() <= 1e-9 * (hi - lo),
                "failed at {sigma} in [{lo}, {hi}]: retried at {retry}, not {expected}"
            );
            retried[usize::from(above)] += 1;
            (retry, u)
        } else {
            (sigma, u)
        };
        assert!(lo < sigma && sigma < hi, "{sigma} outside [{lo}, {hi}]");
        if u < 0.0 {
            lo = sigma;
        } else {
            hi = sigma;
        }
    }
    // Both directions were exercised (if not, the injected failures must move).
    assert!(
        retried[0] > 0 && retried[1] > 0,
        "retries from below and above the middle: {retried:?}, search {points:?}"
    );
    // When the retries fail too, the search ends there unlocated and the trace goes on.
    let mut problem = FailingNearTheFold::new(1e-3, true);
    let t = trace(&mut problem, settings, &[-1.0], -1.0);
    assert_eq!(t.folds.len(), 1);
    let fold = &t.folds[0];
    assert!(!fold.located);
    // Its first point failed with both retries: the best end of the step is kept.
    assert_eq!(fold.iterations, 1, "{fold:?}");
    let b = t.states.iter().position(|s| s.step == fold.step).unwrap();
    assert!(
        [t.states[b - 1].lambda, t.states[b].lambda].contains(&fold.lambda),
        "{fold:?}"
    );
    assert_eq!(t.stop, StopReason::ParameterBound);
}

/// `G = k u² + λ`: the fold at (0, 0), λ = −k u², curvature |d²λ/ds²| = 2k there.
struct Parabola {
    k: f64,
}

impl DenseSystem for Parabola {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        out[0] = self.k * u[0] * u[0] + lambda;
    }
    fn jacobian(&self, u: &[f64], _: f64) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_element(1, 1, 2.0 * self.k * u[0])
    }
    fn d_lambda(&self, _: &[f64], _: f64, out: &mut [f64]) {
        out[0] = 1.0;
    }
}

/// The located fold of k u² + λ traced from u0 (on the branch) through the fold and
/// back to λ0, with the arclength weight `w_lambda` on λ.
fn parabola_fold(k: f64, w_lambda: f64, u0: f64, locate: LocateSettings) -> SpecialPoint {
    let lambda0 = -k * u0 * u0;
    let t = trace(
        &mut WeightedLambda {
            inner: Dense::new(Parabola { k }),
            w_lambda,
        },
        Settings {
            lambda_min: lambda0,
            locate,
            ..settings()
        },
        &[u0],
        lambda0,
    );
    assert_eq!(t.folds.len(), 1);
    assert_eq!(t.stop, StopReason::ParameterBound);
    let fold = t.folds[0].clone();
    assert!(fold.located, "{locate:?}: {fold:?}");
    println!(
        "k = {k}, w_λ = {w_lambda}, {locate:?}: λ = {:e}, u = {:e}, dλ/ds = {:e}, λ error estimate {:e}, {} evaluations",
        fold.lambda, fold.u[0], fold.test_function, fold.lambda_error, fold.iterations
    );
    fold
}

/// Each of the fold search's three stopping criteria (`LocateSettings`) stops it on
/// its own, the other two set out of reach: |dλ/ds| below its tolerance, the bracket
/// shorter than its, or the estimated λ error below its. Each result is checked
/// against the criterion that stopped it and against the exact fold (0, 0).
#[test]
fn each_fold_criterion_stops_the_search_on_its_own() {
    let out_of_reach = 1e-300;
    let locate = |test, arclength, lambda| LocateSettings {
        test_tolerance: test,
        arclength_tolerance: arclength,
        lambda_tolerance: lambda,
        max_iterations: 100,
        ..LocateSettings::default()
    };
    // |dλ/ds| (w_λ = 1): the located point's own test function; λ = −u² to the
    // corrector's tolerance (1e-10).
    let f = parabola_fold(1.0, 1.0, -1.0, locate(1e-10, out_of_reach, out_of_reach));
    assert!(f.test_function.abs() <= 1e-10, "{f:?}");
    // The criterion is on the bracket's better end: 6 evaluations (printed); asking it
    // of the worse end, which Illinois moves less often, takes more.
    assert!(f.iterations <= 6, "{} evaluations", f.iterations);
    assert!(f.u[0].abs() <= 1e-10 && f.lambda.abs() <= 1e-10, "{f:?}");
    // Scaled by √w_λ (dimensionless): with w_λ = 10⁶ the tolerance on dλ/ds itself is
    // a thousand times smaller.
    let f = parabola_fold(1.0, 1e6, -1e-2, locate(1e-10, out_of_reach, out_of_reach));
    assert!(f.test_function.abs() * 1e3 <= 1e-10, "{f:?}");
    // The bracket: the fold (u = 0, σ within the bracket) within its length of the point.
    let f = parabola_fold(1.0, 1.0, -1.0, locate(out_of_reach, 1e-10, out_of_reach));
    assert!(f.u[0].abs() <= 1e-10, "{f:?}");
    // The λ error estimate f²/2|λ''|, on a curvature 2k = 10 (not 2 + 2 = 2·2), and the
    // true λ error within it.
    let f = parabola_fold(5.0, 1.0, -1.0, locate(out_of_reach, out_of_reach, 1e-9));
    assert!(f.lambda_error <= 1e-9, "{f:?}");
    assert!(f.lambda.abs() <= 1e-9, "{f:?}");
    assert!(
        (f.lambda_error / f.lambda.abs() - 1.0).abs() < 0.1,
        "estimate {} for the error {}",
        f.lambda_error,
        f.lambda.abs()
    );
}

/// A dense system with the arclength weight `w_lambda` on λ.
struct WeightedLambda<S> {
    inner: Dense<S>,
    w_lambda: f64,
}

impl<S: DenseSystem> ContinuationProblem for WeightedLambda<S> {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        self.inner.residual(u, lambda, out)
    }
    fn prepare(&mut self, u: &[f64], lambda: f64) -> Result<InertiaInfo> {
        self.inner.prepare(u, lambda)
    }
    linear_algebra_of_inner!();
    fn scaling(&self) -> Scaling {
        Scaling {
            u: vec![1.0],
            lambda: self.w_lambda,
        }
    }
}

/// Decoupled modes, `G_i = μ_i u_i + u_i³` (the gradient of Σ ½μ_i u_i² + ¼u_i⁴),
/// μ = (λ − 1 for each of the first `crossing` modes, then −0.3, −0.2, 0.004, −0.004):
/// a pitchfork of the first modes at λ = 1 on the trivial branch u = 0, where the
/// count falls by `crossing` (4 → 3 for one), while two eigenvalues ±0.004 lie nearer
/// zero than the crossing ones at every step's ends (|λ − 1| ≥ 0.004).
struct CrowdedPitchfork {
    crossing: usize,
}

const CROWD: [f64; 4] = [-0.3, -0.2, 0.004, -0.004];

impl CrowdedPitchfork {
    fn mu(&self, lambda: f64) -> Vec<f64> {
        let mut mu = vec![lambda - 1.0; self.crossing];
        mu.extend(CROWD);
        mu
    }
}

impl DenseSystem for CrowdedPitchfork {
    fn dim(&self) -> usize {
        self.crossing + CROWD.len()
    }
    fn residual(&self, u: &[f64], lambda: f64, out: &mut [f64]) {
        for ((o, x), m) in out.iter_mut().zip(u).zip(self.mu(lambda)) {
            *o = m * x + x * x * x;
        }
    }
    fn jacobian(&self, u: &[f64], lambda: f64) -> nalgebra::DMatrix<f64> {
        let mu = self.mu(lambda);
        let n = mu.len();
        nalgebra::DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                mu[i] + 3.0 * u[i] * u[i]
            } else {
                0.0
            }
        })
    }
    fn d_lambda(&self, u: &[f64], _: f64, out: &mut [f64]) {
        out.fill(0.0);
        out[..self.crossing].copy_from_slice(&u[..self.crossing]);
    }
}

/// The branch point of [`CrowdedPitchfork`], found on the inertia of `G_u` (`own`
/// false) or on the problem's own spectrum, with the location settings `locate`,
/// traced up from λ = 0.5 (the count falls 4 → 3) or down from 1.5 (it rises 3 → 4).
fn crowded_branch_point(own: bool, down: bool, locate: LocateSettings) -> SpecialPoint {
    let mut problem = Spurious {
        dense: Dense::new(CrowdedPitchfork { crossing: 1 }),
        spurious_at: f64::INFINITY,
        own_stability: own,
    };
    let settings = Settings {
        lambda_min: 0.5,
        lambda_max: 1.5,
        locate,
        ..settings()
    };
    let (start, direction) = if down {
        (1.5, Sign::Minus)
    } else {
        (0.5, Sign::Plus)
    };
    let t = Continuation::new(&mut problem, settings)
        .unwrap()
        .trace(&[0.0; 5], start, direction, quiet)
        .unwrap();
    assert_eq!(t.branch_points.len(), 1, "{:?}", t.branch_points);
    let bp = t.branch_points[0].clone();
    println!(
        "own {own}, down {down}, {locate:?}: λ − 1 = {:e}, λ-width {:e}, {} evaluations",
        bp.lambda - 1.0,
        bp.lambda_error,
        bp.iterations
    );
    assert!(bp.located, "{bp:?}");
    // The secant hits the root of the linear μ₀ at once, and the next point is put just
    // inside the tolerance across it: the bracket's λ-width is 0.45 of the larger of
    // the two tolerances (dλ/ds = 1 on the trivial branch). Measured 0.45 to 2e-7
    // relative (printed), asserted to 1e-3: a point put needlessly closer, or outside
    // the tolerance, fails.
    let across = 0.45 * locate.lambda_tolerance.max(locate.arclength_tolerance);
    assert!(
        (bp.lambda_error - across).abs() <= 1e-3 * across,
        "λ-width {} against {across}",
        bp.lambda_error
    );
    let counts = if down { (3, 4) } else { (4, 3) };
    assert_eq!(
        (bp.n_neg_before, bp.n_neg_after),
        (Some(counts.0), Some(counts.1))
    );
    let phi = &bp.null_vectors[0];
    assert!((phi.vector[0].abs() - 1.0).abs() < 1e-9, "{phi:?}");
    bp
}

/// The crossing eigenvalue is followed by its index, not as the one nearest zero,
/// from a block (or the problem's spectrum) large enough to hold it: on the exactly
/// linear μ₀ = λ − 1 the secant lands on the root at once, where the eigenvalues
/// nearest zero (±0.004) would leave only bisection by the count.
#[test]
fn a_branch_point_among_eigenvalues_nearer_zero_is_found_by_the_secant() {
    // Measured (`cargo test --release --test continuation nearer_zero --
    // --nocapture`): 7 evaluations up (both), 3 and 2 down, |λ − 1| ≤ 4.4e-16; the
    // bounds are those counts: bisection from a step's λ-width (≥ 0.02) to 1e-9 takes
    // ≥ 25, and one bisection step where the secant had values (the Ritz values at a,
    // from the block carried there) already costs more.
    for (own, down, evaluations) in [
        (false, false, 7),
        (true, false, 7),
        (false, true, 3),
        (true, true, 2),
    ] {
        let bp = crowded_branch_point(own, down, LocateSettings::default());
        assert!((bp.lambda - 1.0).abs() <= 1e-9, "{bp:?}");
        assert!(
            bp.iterations <= evaluations,
            "own {own}, down {down}: {} evaluations",
            bp.iterations
        );
    }
}

/// Each of the branch-point search's two stopping criteria stops it on its own: the
/// bracket's λ-width, or its arclength, the other one out of reach.
#[test]
fn each_branch_point_criterion_stops_the_search_on_its_own() {
    let out_of_reach = 1e-300;
    let locate = |lambda, arclength| LocateSettings {
        lambda_tolerance: lambda,
        arclength_tolerance: arclength,
        max_iterations: 200,
        ..LocateSettings::default()
    };
    // Measured 7 evaluations in all four (printed), as with both criteria: the secant
    // point is kept just inside the criterion that applies, so that the root, hit at
    // once, is followed by one point just across it.
    for own in [false, true] {
        let bp = crowded_branch_point(own, false, locate(1e-9, out_of_reach));
        assert!(
            bp.lambda_error <= 1e-9 && (bp.lambda - 1.0).abs() <= 1e-9,
            "{bp:?}"
        );
        assert!(bp.iterations <= 10, "{} evaluations", bp.iterations);
        let bp = crowded_branch_point(own, false, locate(out_of_reach, 1e-10));
        // dλ/ds ≤ 1 on the trivial branch: the λ-error within the arclength's.
        assert!((bp.lambda - 1.0).abs() <= 1e-10, "{bp:?}");
        assert!(bp.iterations <= 10, "{} evaluations", bp.iterations);
    }
}

/// When the search for the first of two crossings in one step runs out of
/// evaluations, the step's localization ends there: one unlocated point, not a second
/// search started from an unconverged bracket.
#[test]
fn an_unconverged_first_crossing_ends_the_steps_localization() {
    let mut problem = Dense::new(SplitPair { mu: [0.0, SPLIT] });
    let s = split_pair_settings(LocateSettings {
        max_iterations: 1,
        ..LocateSettings::default()
    });
    let t = trace(&mut problem, s, &[0.0, 0.0], -0.47);
    assert_eq!(t.branch_points.len(), 1, "{:?}", t.branch_points);
    let bp = &t.branch_points[0];
    assert!(!bp.located && bp.iterations == 1, "{bp:?}");
    assert_eq!(bp.n_neg_before, Some(2));
    assert_eq!(t.stop, StopReason::ParameterBound);
}

/// Two eigenvalues crossing at the same λ (a pair closer than any tolerance): one
/// branch point, whose null space has the dimension of the count's change (2) though
/// `null_space_dimension` asks for one, spanned by the two crossing modes; blind and on
/// the problem's own spectrum.
#[test]
fn an_exactly_double_crossing_gives_one_point_with_a_two_dimensional_null_space() {
    for own in [false, true] {
        let mut problem = Spurious {
            dense: Dense::new(CrowdedPitchfork { crossing: 2 }),
            spurious_at: f64::INFINITY,
            own_stability: own,
        };
        let s = Settings {
            lambda_max: 1.5,
            ..settings()
        };
        assert_eq!(s.null_space_dimension, 1);
        let t = trace(&mut problem, s, &[0.0; 6], 0.5);
        assert_eq!(t.branch_points.len(), 1, "{:?}", t.branch_points);
        let bp = &t.branch_points[0];
        assert!(bp.located && (bp.lambda - 1.0).abs() <= 1e-9, "{bp:?}");
        assert_eq!((bp.n_neg_before, bp.n_neg_after), (Some(5), Some(3)));
        assert_eq!(bp.null_vectors.len(), 2, "own {own}: {:?}", bp.null_vectors);
        for phi in &bp.null_vectors {
            let outside: f64 = phi.vector[2..].iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!(outside < 1e-9, "own {own}: {:?}", phi.vector);
        }
    }
}
