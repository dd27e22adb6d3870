//! Detection and localization of folds and branch points between two accepted
//! states a and b.
//!
//! # Detection
//!
//! - **Fold**: the λ-component of the unit tangent (dλ/ds) changes sign. Tangents
//!   are oriented by the previous one ([`super::curve`]), so the sign change is
//!   that of λ's direction of travel.
//! - **Branch point**: the inertia indicator ([`InertiaInfo::indicator`]: the count
//!   of negative eigenvalues, else the determinant's sign) differs between a and b
//!   while λ keeps its direction. A fold changes it too (one eigenvalue of `G_u`
//!   passes through zero there), so a change by exactly one across a fold is the
//!   fold's; any other change across a fold is recorded as unresolved
//!   ([`CountChange`]). Two crossings of opposite direction within one step cancel
//!   in the count and are missed: steps must stay short compared with the spacing
//!   of eigenvalue crossings, which `max_angle` and `ds_max` control.
//!
//! # Localization
//!
//! The curve between a and b is parametrized by `σ = ⟨t_a, x − x_a⟩_W` (unique as
//! long as the tangent turns by less than π/2 in the step, which the angle control
//! guarantees): a point at σ is the corrector's solution from the predictor
//! `x_a + σ t_a` on that hyperplane. A bracket [σ_lo, σ_hi] is shrunk by the
//! Illinois variant of regula falsi on a continuous test function, with bisection
//! whenever the secant is unavailable or the bracket did not halve in two
//! iterations, and every new point is assigned to a side by a robust criterion:
//!
//! - folds: test function f = dλ/ds at the point (its tangent oriented along t_a),
//!   side by its sign. Converged when |f| (scaled by `√w_λ`, dimensionless) is
//!   below `test_tolerance`, or the estimated λ error `f² / 2|d²λ/ds²|` (λ is
//!   quadratic in σ at a fold, so the bracket's λ-width says nothing) is below
//!   `lambda_tolerance`, or the bracket is shorter than `arclength_tolerance`.
//! - branch points: the side is decided by the inertia indicator; the secant uses
//!   the eigenvalue that crosses. With counts, it is known by its index: when the
//!   count falls from n at the bracket's start, eigenvalue number n (ascending) is
//!   the one that turns positive first; when it rises, number n + 1. At a point
//!   whose own count is n_c, that eigenvalue is the (n_c − n)-th negative one
//!   counted from zero, or the (n − n_c)-th non-negative one, and it is picked
//!   from the signed Ritz values of a block of |Δn| + 2 vectors carried from point
//!   to point by block inverse iteration ([`super::nullspace`]). Unlike "the
//!   eigenvalue nearest zero", this stays the same eigenvalue when another one,
//!   of the pair an O(2) symmetry splits slightly, is nearer, so the secant keeps
//!   its superlinear rate there (for a non-symmetric `G_u` the Ritz values are
//!   only estimates; the count still decides the sides, so the search stays
//!   correct, only slower). Converged when the bracket's λ-width is below
//!   `lambda_tolerance` or its arclength below `arclength_tolerance`; the secant
//!   point is kept just inside that tolerance from the bracket's ends, so that a
//!   secant that hits the root is followed by one point just across it. When the
//!   count changes by more than one in the step, the first crossing is located,
//!   then the search resumes past it, so a pair split by a mesh gives two branch
//!   points; a pair closer than the tolerance gives one point whose null space
//!   has the dimension of the change.
//!
//! # On the problem's own stability count
//!
//! When the problem supplies its stability ([`ContinuationProblem::stability`]: the
//! vesicle's physical count, not that of its stabilized `G_u`), the accepted nodes
//! carry that count ([`InertiaInfo::stability`]) and it replaces the inertia of
//! `G_u` above: branch points are detected where it changes, every point of a
//! search (fold or branch point) gets its count, the crossing eigenvalue is picked
//! by the same index rule from the problem's lowest eigenvalues (all negative ones
//! and the next two positive ones), and the null vectors at the located point are
//! the problem's eigenvectors of the eigenvalues nearest zero. The Ritz block of
//! `G_u` is then not used: its near-zero eigenvalues are exactly the unphysical ones.
//!
//! A point whose correction or factorization fails (exactly singular `G_u`: a
//! secant step on the linear test function of an analytic sample hits the root
//! exactly) is moved slightly towards the bracket's middle and retried; if that
//! fails too, localization ends: the best point so far is recorded with
//! `located = false` and the trace goes on.

use super::curve::{Curve, Hyperplane, Node, Orientation};
use super::nullspace::{inverse_iterate, nearest_zero, null_vectors, ritz_values, start_block};
use super::problem::{ContinuationProblem, InertiaInfo};
use super::record::{CountChange, Rejection, SpecialKind, SpecialPoint};
use super::space::Extended;
use super::Settings;
use crate::numerics::roots::{self, Bracketed};

/// Block inverse iterations for the Ritz values at the first point, and at every
/// later one (warm start).
const COLD_ITERATIONS: usize = 10;
const WARM_ITERATIONS: usize = 3;

/// A corrected point of the bracket.
#[derive(Clone)]
struct Sample {
    sigma: f64,
    x: Extended,
    t: Extended,
    inertia: InertiaInfo,
    test: f64,
    /// Signed Ritz values of `G_u` near zero (branch-point searches only).
    ritz: Vec<f64>,
}

impl Sample {
    fn of(node: &Node, sigma: f64, test: f64) -> Self {
        Sample {
            sigma,
            x: node.x.clone(),
            t: node.t.clone(),
            inertia: node.inertia,
            test,
            ritz: Vec::new(),
        }
    }
}

/// The point at σ from a (module doc), with its tangent, and with `count` the
/// problem's stability count; leaves `G_u` prepared there.
fn sample_at<P: ContinuationProblem + ?Sized>(
    curve: &mut Curve<'_, P>,
    a: &Node,
    sigma: f64,
    count: bool,
) -> Result<Sample, Rejection> {
    let mut x = a.x.clone();
    x.add_scaled(sigma, &a.t);
    let plane = Hyperplane::arclength(&curve.scaling, &a.x, &a.t, sigma);
    curve.correct(&mut x, &plane)?;
    let (t, mut inertia) = curve.tangent(&x, Orientation::Along(&a.t))?;
    if count {
        inertia = curve.with_stability(&x, inertia)?;
    }
    Ok(Sample {
        sigma,
        x,
        t,
        inertia,
        test: f64::NAN,
        ritz: Vec::new(),
    })
}

impl Bracketed for Sample {
    fn abscissa(&self) -> f64 {
        self.sigma
    }
    fn value(&self) -> f64 {
        self.test
    }
}

/// A search's bracket; an evaluation that fails (after [`evaluate_near`]'s retries)
/// ends it unconverged.
type Search = roots::Search<Sample, ()>;

/// The Illinois search of [`crate::numerics::roots`] in σ, each point evaluated by
/// [`evaluate_near`].
fn search(
    lo: Sample,
    hi: Sample,
    max_iterations: usize,
    mut evaluate: impl FnMut(f64) -> Result<Sample, Rejection>,
    on_lo_side: impl Fn(&Sample) -> bool,
    converged: impl Fn(&Sample, &Sample) -> bool,
    margin: impl Fn(&Sample, &Sample) -> f64,
) -> Search {
    roots::illinois(
        lo,
        hi,
        max_iterations,
        |sigma, lo, hi| evaluate_near(&mut evaluate, sigma, lo.sigma, hi.sigma).ok_or(()),
        on_lo_side,
        converged,
        margin,
    )
}

/// `evaluate(σ)`, retried twice at points moved by 0.1 % and 1 % of the bracket
/// towards its middle: a secant step on an exactly linear test function (the
/// analytic samples) lands on the singular point, where the factorization fails.
fn evaluate_near(
    evaluate: &mut impl FnMut(f64) -> Result<Sample, Rejection>,
    sigma: f64,
    lo: f64,
    hi: f64,
) -> Option<Sample> {
    let towards_middle = if sigma < 0.5 * (lo + hi) { 1.0 } else { -1.0 };
    [0.0, 1e-3, 1e-2]
        .into_iter()
        .find_map(|shift| evaluate(sigma + towards_middle * shift * (hi - lo)).ok())
}

/// What was found between a and b.
pub(super) struct Detected {
    pub points: Vec<SpecialPoint>,
    pub unresolved: Option<CountChange>,
}

/// Detects and locates the special points between accepted nodes a and b (b
/// reached from a by accepted step `step`). Expects `G_u` prepared at b, as the
/// step that reached b leaves it.
pub(super) fn special_points<P: ContinuationProblem + ?Sized>(
    curve: &mut Curve<'_, P>,
    a: &Node,
    b: &Node,
    settings: &Settings,
    step: usize,
) -> Detected {
    let mut detected = Detected {
        points: Vec::new(),
        unresolved: None,
    };
    let fold = settings.detect_folds && a.t.lambda * b.t.lambda < 0.0;
    if fold {
        detected
            .points
            .push(locate_fold(curve, a, b, settings, step));
    }
    if let (true, Some(ia), Some(ib)) = (
        settings.detect_branch_points,
        a.inertia.indicator(),
        b.inertia.indicator(),
    ) {
        if fold && (ib - ia).abs() != 1 {
            detected.unresolved = Some(CountChange {
                step,
                lambda_before: a.x.lambda,
                lambda_after: b.x.lambda,
                indicator_before: ia,
                indicator_after: ib,
            });
        } else if !fold && ia != ib {
            detected
                .points
                .extend(locate_branch_points(curve, a, b, settings, step, ib));
        }
    }
    detected
}

/// σ of b in a's parametrization.
fn sigma_of<P: ContinuationProblem + ?Sized>(curve: &Curve<'_, P>, a: &Node, b: &Node) -> f64 {
    let mut d = b.x.clone();
    d.add_scaled(-1.0, &a.x);
    curve.scaling.dot(&a.t, &d)
}

fn locate_fold<P: ContinuationProblem + ?Sized>(
    curve: &mut Curve<'_, P>,
    a: &Node,
    b: &Node,
    settings: &Settings,
    step: usize,
) -> SpecialPoint {
    let lo = Sample::of(a, 0.0, a.t.lambda);
    let hi = Sample::of(b, sigma_of(curve, a, b), b.t.lambda);
    let lo_sign = lo.test.signum();
    let tolerances = settings.locate;
    let scale = curve.scaling.lambda.sqrt();
    let s = search(
        lo,
        hi,
        tolerances.max_iterations,
        |sigma| {
            let mut c = sample_at(curve, a, sigma, a.inertia.stability.is_some())?;
            c.test = c.t.lambda;
            Ok(c)
        },
        |c| c.test.signum() == lo_sign,
        |lo, hi| {
            let best = if lo.test.abs() <= hi.test.abs() {
                lo
            } else {
                hi
            };
            best.test.abs() * scale <= tolerances.test_tolerance
                || hi.sigma - lo.sigma <= tolerances.arclength_tolerance
                || fold_lambda_error(lo, hi) <= tolerances.lambda_tolerance
        },
        |_, _| 0.45 * tolerances.arclength_tolerance,
    );
    let lambda_error = fold_lambda_error(&s.lo, &s.hi);
    let start = s.best().t.u.clone();
    record(
        curve,
        SpecialKind::Fold,
        &s,
        step,
        a,
        lambda_error,
        &start,
        settings,
    )
}

/// `f² / 2|λ''|` with λ'' from the bracket's two slopes (module doc).
fn fold_lambda_error(lo: &Sample, hi: &Sample) -> f64 {
    let curvature = (hi.test - lo.test) / (hi.sigma - lo.sigma);
    let f = lo.test.abs().min(hi.test.abs());
    f * f / (2.0 * curvature.abs())
}

fn locate_branch_points<P: ContinuationProblem + ?Sized>(
    curve: &mut Curve<'_, P>,
    a: &Node,
    b: &Node,
    settings: &Settings,
    step: usize,
    target: i64,
) -> Vec<SpecialPoint> {
    let mut points = Vec::new();
    let tolerances = settings.locate;
    let change = (target - a.inertia.indicator().unwrap_or(target)).unsigned_abs() as usize;
    let n = curve.n;
    let own = a.inertia.stability.is_some();
    // The problem's eigenvalues: all negative ones and two more (module doc).
    let wanted = a.inertia.count().max(b.inertia.count()).unwrap_or(0) + 2;
    // Ritz values at both ends, the block carried from b (whose factor is the
    // prepared one) to a; or the problem's own lowest eigenvalues.
    let mut block = start_block(&[], n, (change + 2).min(n));
    // The eigenvalues near zero at x, and the problem's count there when it has one
    // (its spectrum carries it: no second factorization for the count).
    let eigenvalues_at = |curve: &mut Curve<'_, P>,
                          block: &mut Vec<f64>,
                          x: &Extended,
                          iterations|
     -> Result<(Vec<f64>, Option<usize>), Rejection> {
        if own {
            let spectrum = curve.problem.stability(&x.u, x.lambda, wanted)?;
            Ok(spectrum.map_or((Vec::new(), None), |s| (s.eigenvalues, Some(s.n_neg))))
        } else {
            inverse_iterate(curve.problem, block, iterations)?;
            Ok((ritz_values(curve.problem, block)?, None))
        }
    };
    let ritz_b = eigenvalues_at(curve, &mut block, &b.x, COLD_ITERATIONS)
        .map(|(values, _)| values)
        .unwrap_or_default();
    // The block is carried to a on a's factor; the problem's own spectrum needs none.
    let ritz_a = if own || curve.prepare(&a.x).is_ok() {
        eigenvalues_at(curve, &mut block, &a.x, WARM_ITERATIONS)
            .map(|(values, _)| values)
            .unwrap_or_default()
    } else {
        Vec::new()
    };
    let mut end = Sample::of(b, sigma_of(curve, a, b), f64::NAN);
    end.ritz = ritz_b;
    let mut lo = Sample::of(a, 0.0, f64::NAN);
    lo.ritz = ritz_a;
    // One round per crossing (module doc).
    for _ in 0..change.max(1) {
        let reference = lo.inertia.indicator();
        let index = crossing_index(lo.inertia.count(), b.inertia.count());
        lo.test = crossing_eigenvalue(&lo.ritz, index, lo.inertia.count());
        end.test = crossing_eigenvalue(&end.ritz, index, end.inertia.count());
        let s = search(
            lo,
            end.clone(),
            tolerances.max_iterations,
            |sigma| {
                let mut c = sample_at(curve, a, sigma, false)?;
                let (values, count) = eigenvalues_at(curve, &mut block, &c.x, WARM_ITERATIONS)?;
                c.ritz = values;
                c.inertia.stability = count;
                c.test = crossing_eigenvalue(&c.ritz, index, c.inertia.count());
                Ok(c)
            },
            |c| c.inertia.indicator() == reference,
            |lo, hi| {
                (hi.x.lambda - lo.x.lambda).abs() <= tolerances.lambda_tolerance
                    || hi.sigma - lo.sigma <= tolerances.arclength_tolerance
            },
            // Just inside either tolerance, λ interpolated linearly across the bracket.
            |lo, hi| {
                let w = hi.sigma - lo.sigma;
                let by_lambda = w * tolerances.lambda_tolerance / (hi.x.lambda - lo.x.lambda).abs();
                0.45 * by_lambda.max(tolerances.arclength_tolerance)
            },
        );
        let lambda_error = (s.hi.x.lambda - s.lo.x.lambda).abs();
        points.push(record(
            curve,
            SpecialKind::BranchPoint,
            &s,
            step,
            a,
            lambda_error,
            &block,
            settings,
        ));
        if !s.converged() || s.hi.inertia.indicator() == Some(target) {
            break;
        }
        lo = s.hi;
    }
    points
}

/// The 1-based ascending index of the eigenvalue that crosses first when the count
/// goes from `from` to `to`: the largest negative one when it falls, the smallest
/// positive one when it rises. None without counts.
fn crossing_index(from: Option<usize>, to: Option<usize>) -> Option<usize> {
    match (from, to) {
        (Some(from), Some(to)) if to < from => Some(from),
        (Some(from), Some(_)) => Some(from + 1),
        _ => None,
    }
}

/// The branch-point test function (module doc): eigenvalue number `index` picked
/// from the Ritz values nearest zero by the point's own count of negative ones;
/// without counts, the Ritz value nearest zero. NaN when the block does not reach
/// it (the search then bisects).
fn crossing_eigenvalue(ritz: &[f64], index: Option<usize>, count: Option<usize>) -> f64 {
    match (index, count) {
        (Some(j), Some(count)) if j <= count => {
            // Negative here: the (count − j)-th negative value counted from zero.
            let negatives: Vec<f64> = ritz.iter().copied().filter(|x| *x < 0.0).collect();
            negatives.iter().rev().nth(count - j).copied()
        }
        (Some(j), Some(count)) => ritz
            .iter()
            .copied()
            .filter(|x| *x >= 0.0)
            .nth(j - count - 1),
        _ => ritz
            .iter()
            .copied()
            .min_by(|x, y| x.abs().total_cmp(&y.abs())),
    }
    .unwrap_or(f64::NAN)
}

/// The special point at the bracket's best end, with its null vectors.
#[allow(clippy::too_many_arguments)]
fn record<P: ContinuationProblem + ?Sized>(
    curve: &mut Curve<'_, P>,
    kind: SpecialKind,
    s: &Search,
    step: usize,
    a: &Node,
    lambda_error: f64,
    start: &[f64],
    settings: &Settings,
) -> SpecialPoint {
    let best = s.best();
    let change = match (s.lo.inertia.indicator(), s.hi.inertia.indicator()) {
        (Some(i), Some(j)) => (j - i).unsigned_abs() as usize,
        _ => 1,
    };
    let k = settings.null_space_dimension.max(change);
    let null_vectors = if best.inertia.stability.is_some() {
        // The problem's eigenvectors nearest zero (module doc).
        let wanted = s.lo.inertia.count().max(s.hi.inertia.count()).unwrap_or(0) + k + 1;
        curve
            .problem
            .stability(&best.x.u, best.x.lambda, wanted)
            .ok()
            .flatten()
            .map(|spectrum| nearest_zero(&spectrum, k))
    } else {
        curve.prepare(&best.x).ok().and_then(|_| {
            null_vectors(curve.problem, start, k, settings.locate.null_iterations).ok()
        })
    }
    .unwrap_or_default();
    SpecialPoint {
        kind,
        step,
        lambda: best.x.lambda,
        arclength: a.arclength + best.sigma,
        n_neg_before: s.lo.inertia.count(),
        n_neg_after: s.hi.inertia.count(),
        det_sign_before: s.lo.inertia.det_sign,
        det_sign_after: s.hi.inertia.det_sign,
        test_function: best.test,
        lambda_error,
        iterations: s.evaluations,
        located: s.converged(),
        null_vectors,
        u: best.x.u.clone(),
        tangent_u: best.t.u.clone(),
        tangent_lambda: best.t.lambda,
    }
}
