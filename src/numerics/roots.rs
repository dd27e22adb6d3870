//! Bracketed scalar root finding: the Illinois variant of regula falsi with a
//! bisection safeguard (Dowell & Jarratt 1971).
//!
//! A bracket [a, b] holds two evaluated points on opposite sides of the root. Each
//! step evaluates the secant point
//!
//! ```text
//! x = a − f(a) (b − a) / (f(b) − f(a)),
//! ```
//!
//! kept a distance `margin(a, b)` inside the bracket, and replaces the end on the
//! new point's side. Plain regula falsi keeps one end for ever when f is convex or
//! concave across the bracket and then converges linearly; Illinois halves the
//! stored value of an end that was kept twice in a row, which restores superlinear
//! convergence (order ≈ 1.44). When the secant is unavailable (a non-finite value,
//! or values of equal sign: the side of a point may be decided by something other
//! than the sign of f, e.g. an eigenvalue count) or the bracket did not halve over
//! the last two steps, the step bisects instead, so the bracket always shrinks at
//! least geometrically.
//!
//! The points carry whatever the caller needs beside (x, f) — a solved state to
//! warm-start the next evaluation from, a tangent — through [`Bracketed`].

/// A point of a bracket: its abscissa and test-function value.
pub trait Bracketed {
    fn abscissa(&self) -> f64;
    fn value(&self) -> f64;
}

impl Bracketed for (f64, f64) {
    fn abscissa(&self) -> f64 {
        self.0
    }
    fn value(&self) -> f64 {
        self.1
    }
}

/// How a search ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome<E> {
    /// `converged(lo, hi)` held.
    Converged,
    /// The evaluation budget ran out first.
    Exhausted,
    /// An evaluation failed; the bracket is the last one evaluated.
    Failed(E),
}

/// The final bracket of a search.
#[derive(Clone, Debug)]
pub struct Search<S, E> {
    pub lo: S,
    pub hi: S,
    /// Evaluations made (the two ends given are not counted).
    pub evaluations: usize,
    pub outcome: Outcome<E>,
}

impl<S: Bracketed, E> Search<S, E> {
    /// The end with the smaller |f|.
    pub fn best(&self) -> &S {
        if self.lo.value().abs() <= self.hi.value().abs() {
            &self.lo
        } else {
            &self.hi
        }
    }

    pub fn converged(&self) -> bool {
        matches!(self.outcome, Outcome::Converged)
    }
}

/// The Illinois search of the module doc from the bracket (`lo`, `hi`), `lo` the end
/// of smaller abscissa. `evaluate(x, lo, hi)` evaluates a point inside the current
/// bracket; `on_lo_side` assigns a new point to the side of `lo`; `converged` is
/// tested after every step; `margin(lo, hi)` keeps the secant point that far inside
/// the bracket (at most half its width), so that a secant which hits the root at an
/// end is followed by a point just across it.
pub fn illinois<S: Bracketed, E>(
    mut lo: S,
    mut hi: S,
    max_evaluations: usize,
    mut evaluate: impl FnMut(f64, &S, &S) -> Result<S, E>,
    on_lo_side: impl Fn(&S) -> bool,
    converged: impl Fn(&S, &S) -> bool,
    margin: impl Fn(&S, &S) -> f64,
) -> Search<S, E> {
    let (mut f_lo, mut f_hi) = (lo.value(), hi.value());
    // > 0: lo was replaced that many times in a row; < 0: hi was.
    let mut streak = 0i32;
    let mut widths = [hi.abscissa() - lo.abscissa(); 2];
    let mut force_bisection = false;
    for evaluations in 1..=max_evaluations {
        let (a, b) = (lo.abscissa(), hi.abscissa());
        let w = b - a;
        let secant = !force_bisection && f_lo.is_finite() && f_hi.is_finite() && f_lo * f_hi < 0.0;
        let x = if secant {
            let m = margin(&lo, &hi).clamp(0.0, 0.5 * w);
            (a - f_lo * w / (f_hi - f_lo)).clamp(a + m, b - m)
        } else {
            a + 0.5 * w
        };
        let c = match evaluate(x, &lo, &hi) {
            Ok(c) => c,
            Err(e) => {
                return Search {
                    lo,
                    hi,
                    evaluations,
                    outcome: Outcome::Failed(e),
                }
            }
        };
        if on_lo_side(&c) {
            lo = c;
            f_lo = lo.value();
            if streak > 0 {
                f_hi *= 0.5;
            }
            streak = streak.max(0) + 1;
        } else {
            hi = c;
            f_hi = hi.value();
            if streak < 0 {
                f_lo *= 0.5;
            }
            streak = streak.min(0) - 1;
        }
        if converged(&lo, &hi) {
            return Search {
                lo,
                hi,
                evaluations,
                outcome: Outcome::Converged,
            };
        }
        let width = hi.abscissa() - lo.abscissa();
        force_bisection = width > 0.5 * widths[0];
        widths = [widths[1], width];
    }
    Search {
        lo,
        hi,
        evaluations: max_evaluations,
        outcome: Outcome::Exhausted,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solve(f: impl Fn(f64) -> f64, a: f64, b: f64, tolerance: f64) -> Search<(f64, f64), ()> {
        let (fa, fb) = (f(a), f(b));
        illinois(
            (a, fa),
            (b, fb),
            100,
            |x, _, _| Ok((x, f(x))),
            |c| c.1.signum() == fa.signum(),
            |lo, hi| lo.1.abs().min(hi.1.abs()) <= tolerance,
            |_, _| 0.0,
        )
    }

    #[test]
    fn superlinear_on_a_convex_function_where_plain_regula_falsi_crawls() {
        // e^x − 2 on [0, 3], convex across the bracket, where plain regula falsi keeps
        // the right end and converges only linearly. Measured with this code: 19
        // evaluations to |f| ≤ 1e-13.
        let s = solve(|x| x.exp() - 2.0, 0.0, 3.0, 1e-13);
        assert!(s.converged());
        assert!((s.best().0 - 2f64.ln()).abs() < 1e-12, "{}", s.best().0);
        assert!(s.evaluations <= 22, "{} evaluations", s.evaluations);
    }

    #[test]
    fn bisection_when_the_sides_are_not_decided_by_the_sign() {
        // A step function: no secant information at all; bisection halves the bracket.
        let (a, b) = (0.0, 1.0);
        let root = 0.3;
        let s: Search<(f64, f64), ()> = illinois(
            (a, 1.0),
            (b, 1.0),
            60,
            |x, _, _| Ok((x, 1.0)),
            |c| c.0 < root,
            |lo, hi| hi.0 - lo.0 <= 1e-12,
            |_, _| 0.0,
        );
        assert!(s.converged());
        assert!(s.lo.0 <= root && root <= s.hi.0);
        assert!(s.evaluations <= 41, "{}", s.evaluations);
    }

    #[test]
    fn a_failed_evaluation_ends_the_search_with_its_bracket() {
        let s: Search<(f64, f64), &str> = illinois(
            (0.0, -1.0),
            (1.0, 1.0),
            10,
            |x, _, _| if x > 0.2 { Err("no") } else { Ok((x, x - 0.1)) },
            |c| c.1 < 0.0,
            |_, _| false,
            |_, _| 0.0,
        );
        assert_eq!(s.outcome, Outcome::Failed("no"));
        assert!(s.lo.0 <= s.hi.0);
    }
}
