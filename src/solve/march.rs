//! Marches of equilibria in the reduced volume: solves of one vesicle at targets
//! v̄₁, v̄₂, …, each started at the equilibrium reached before it.
//!
//! One loop, configured by
//! - its [`Course`]: the targets as a given list (one solve each; the first failure
//!   ends the march), or stepped from the start towards an [`End`] under step
//!   control ([`Steps`]);
//! - its [`Policy`]: the solves tried in turn at a target, each from the previous
//!   equilibrium, with a fresh stabilization anchor at it ([`NewtonSolver::solve`])
//!   or with its final anchor kept ([`NewtonSolver::restart`]), in a given
//!   [`Mode`]; whether a converged solve of more than a given number of iterations
//!   counts as a failed step (on a branch followed as stationary points, a long solve
//!   has left the quadratic basin and may have jumped to another branch); and a last
//!   resort tried only at the smallest step;
//! - an observer, which sees every accepted equilibrium (to measure, record or
//!   report it) and may end the march.
//!
//! Step control of a stepped course: the next target is the last target plus the
//! step towards the end, or the end itself once it is within the step (and within
//! [`REACHED`] of the end the march is done). A failed step is halved; a step s with
//! s/2 < s_min is the smallest, and its failure runs the last resort, if any, or ends
//! the march with a [`StepFailure`]. After an accepted step the course's rule chooses
//! the next step from the step taken, the iterations of its solve and the last two
//! equilibria (e.g. growth by a factor after a fast solve up to a largest step, or a
//! step aimed at a given change of log γ̄).

use super::newton::{Equilibrium, Failure, Mode, NewtonSolver};
use super::stabilization::Anchor;
use crate::model::{State, Targets};
use std::fmt;

/// Distance in v̄ within which a stepped march has reached its end.
pub const REACHED: f64 = 1e-12;

/// Which stabilization anchor a solve from the previous equilibrium starts with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchoring {
    /// A new anchor at the previous state.
    Fresh,
    /// The previous equilibrium's final anchor (an exact restart at its own target).
    Kept,
}

/// One way to solve at a target from the previous equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attempt {
    pub anchoring: Anchoring,
    /// The solver's mode for this solve; `None`: the mode of its settings.
    pub mode: Option<Mode>,
}

impl Attempt {
    pub const fn new(anchoring: Anchoring, mode: Option<Mode>) -> Self {
        Attempt { anchoring, mode }
    }
}

impl fmt::Display for Attempt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let anchor = match self.anchoring {
            Anchoring::Fresh => "a fresh anchor",
            Anchoring::Kept => "the kept anchor",
        };
        match self.mode {
            Some(Mode::Minimize) => write!(f, "minimizing with {anchor}"),
            Some(Mode::Stationary) => write!(f, "stationary with {anchor}"),
            None => write!(f, "with {anchor}"),
        }
    }
}

/// The solves tried at a target and what counts as a failed step.
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    /// Tried in turn until one converges.
    pub attempts: Vec<Attempt>,
    /// A converged solve of more Newton iterations than this is a failed step,
    /// except at the smallest step, where it is accepted.
    pub slow: Option<usize>,
    /// Tried at the smallest step after every attempt failed.
    pub last_resort: Option<Attempt>,
}

impl Policy {
    /// One attempt per target, nothing else.
    pub fn single(attempt: Attempt) -> Self {
        Policy {
            attempts: vec![attempt],
            slow: None,
            last_resort: None,
        }
    }
}

/// An accepted equilibrium at its target v̄.
#[derive(Clone, Debug)]
pub struct Reached {
    pub vbar: f64,
    pub eq: Equilibrium,
}

/// Where a march along a given list starts: a state that is no equilibrium of this
/// march (an initial shape, a stored state). The first target is solved from it by
/// the policy's attempts with fresh anchors, or restarted with `anchor` if given
/// (exactly, when the first target is the one it was solved for).
pub struct Start {
    pub state: State,
    pub anchor: Option<Anchor>,
}

/// The end of a stepped course.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum End {
    /// The march lands on this v̄ (its last step shortened) and is done there.
    At(f64),
    /// The march goes on while its next target stays on this side of this v̄, and
    /// stops, without solving there, when the next one would pass it.
    Within(f64),
}

/// The step after an accepted one (see [`Steps::rule`]).
pub struct Taken<'r> {
    /// The step just taken.
    pub step: f64,
    /// Newton iterations of its solve.
    pub iterations: usize,
    /// Whether it was the last resort's.
    pub last_resort: bool,
    /// The equilibrium before it (none when the march started from a bare state).
    pub previous: Option<&'r Reached>,
    pub last: &'r Reached,
}

/// Step control of a stepped course (module doc).
pub struct Steps<'r> {
    pub end: End,
    /// The first step (its sign is taken from the direction of the end).
    pub first: f64,
    /// A step s with s/2 < `min` is the smallest.
    pub min: f64,
    /// The next step after an accepted one.
    pub rule: Box<dyn FnMut(&Taken) -> f64 + 'r>,
}

impl<'r> Steps<'r> {
    /// Growth by `factor` after each accepted step, up to `max`.
    pub fn growing(end: End, max: f64, min: f64, factor: f64) -> Self {
        Steps {
            end,
            first: max,
            min,
            rule: Box::new(move |t: &Taken| (factor * t.step).min(max)),
        }
    }
}

/// The targets of a march and where it starts.
// Built once per march: the size of its variants does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Course<'r> {
    /// These targets in turn, one step each (no step control).
    Given { from: Start, targets: Vec<f64> },
    /// From an equilibrium under step control.
    Stepped { from: Reached, steps: Steps<'r> },
}

/// What the observer wants after seeing an equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
}

/// Why a march ended without a failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// The end of a stepped course, or the last target of a given list.
    Done,
    /// The observer stopped it.
    Stopped,
    /// The next target would have passed the bound of [`End::Within`].
    Bound,
}

/// The end of a march: its last two equilibria (the start counts, if it was one).
#[derive(Clone, Debug)]
pub struct Marched {
    pub previous: Option<Reached>,
    pub last: Option<Reached>,
    pub ended: Ended,
}

/// The failed step that ended a march: its target and step, and each solve tried.
#[derive(Clone, Debug, PartialEq)]
pub struct StepFailure {
    pub target: f64,
    /// The step of a stepped course.
    pub step: Option<f64>,
    pub failures: Vec<(Attempt, Failure)>,
}

impl StepFailure {
    /// The last solve's failure (the only one of a single attempt), if a solve
    /// failed (a step fails without one when its solves were all too slow).
    pub fn into_last_failure(mut self) -> Option<Failure> {
        self.failures.pop().map(|(_, f)| f)
    }
}

impl fmt::Display for StepFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at v̄ = {}", self.target)?;
        if let Some(step) = self.step {
            write!(f, " (step {step:.0e})")?;
        }
        if self.failures.is_empty() {
            write!(f, ": every solve was too slow")?;
        }
        for (k, (attempt, failure)) in self.failures.iter().enumerate() {
            let sep = if k == 0 { ": " } else { "; then " };
            write!(f, "{sep}{attempt}: {failure}")?;
        }
        Ok(())
    }
}

impl std::error::Error for StepFailure {}

/// A march that did not end as planned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MarchError<E> {
    #[error(transparent)]
    Step(StepFailure),
    /// The observer's own error.
    #[error("{0}")]
    Observer(E),
}

/// The march of the module doc on `solver`'s vesicle.
pub fn march<E>(
    solver: &mut NewtonSolver,
    course: Course,
    policy: &Policy,
    mut observe: impl FnMut(&Reached) -> Result<Control, E>,
) -> Result<Marched, MarchError<E>> {
    let mut previous: Option<Reached> = None;
    match course {
        Course::Given { from, targets } => {
            let mut last: Option<Reached> = None;
            let mut restart = Some((from.state, from.anchor));
            for target in targets {
                let at = Step {
                    target,
                    step: None,
                    smallest: true,
                };
                let (reached, _) = match restart.take() {
                    Some((state, anchor)) => {
                        at.solve_from_state(solver, &state, anchor.as_ref(), policy)
                    }
                    None => at.solve_from_last(
                        solver,
                        last.as_ref().expect("a state to start from"),
                        policy,
                    ),
                }
                .map_err(MarchError::Step)?;
                let control = observe(&reached).map_err(MarchError::Observer)?;
                previous = last.replace(reached);
                if control == Control::Stop {
                    return Ok(Marched::new(previous, last, Ended::Stopped));
                }
            }
            Ok(Marched::new(previous, last, Ended::Done))
        }
        Course::Stepped { from, mut steps } => {
            let end = match steps.end {
                End::At(v) | End::Within(v) => v,
            };
            let mut vbar = from.vbar;
            let mut last = from;
            let direction = (end - vbar).signum();
            let mut step = steps.first.abs();
            loop {
                let remaining = end - vbar;
                let target = match steps.end {
                    End::At(_) if remaining.abs() <= REACHED => {
                        return Ok(Marched::new(previous, Some(last), Ended::Done));
                    }
                    End::At(_) if remaining.abs() <= step => end,
                    End::At(_) => vbar + direction * step,
                    End::Within(_) => {
                        let target = vbar + direction * step;
                        if (target - end) * direction > 0.0 {
                            return Ok(Marched::new(previous, Some(last), Ended::Bound));
                        }
                        target
                    }
                };
                let at = Step {
                    target,
                    step: Some(step),
                    smallest: step / 2.0 < steps.min,
                };
                match at.solve_from_last(solver, &last, policy) {
                    Ok((reached, last_resort)) => {
                        let control = observe(&reached).map_err(MarchError::Observer)?;
                        vbar = target;
                        let before = std::mem::replace(&mut last, reached);
                        if control == Control::Stop {
                            return Ok(Marched::new(Some(before), Some(last), Ended::Stopped));
                        }
                        if matches!(steps.end, End::At(_)) && target == end {
                            return Ok(Marched::new(Some(before), Some(last), Ended::Done));
                        }
                        step = (steps.rule)(&Taken {
                            step,
                            iterations: last.eq.iterations(),
                            last_resort,
                            previous: Some(&before),
                            last: &last,
                        });
                        previous = Some(before);
                    }
                    Err(failure) if at.smallest => return Err(MarchError::Step(failure)),
                    Err(_) => step /= 2.0,
                }
            }
        }
    }
}

impl Marched {
    fn new(previous: Option<Reached>, last: Option<Reached>, ended: Ended) -> Self {
        Marched {
            previous,
            last,
            ended,
        }
    }
}

/// One target of a march.
#[derive(Clone, Copy)]
struct Step {
    target: f64,
    step: Option<f64>,
    /// No smaller step follows a failure here.
    smallest: bool,
}

impl Step {
    /// From a bare state: restarted with `anchor` if given, else the policy's
    /// attempts with fresh anchors.
    fn solve_from_state(
        &self,
        solver: &mut NewtonSolver,
        state: &State,
        anchor: Option<&Anchor>,
        policy: &Policy,
    ) -> Result<(Reached, bool), StepFailure> {
        match anchor {
            Some(anchor) => {
                let attempt = Attempt::new(Anchoring::Kept, None);
                match self.run(solver, attempt, state, Some(anchor)) {
                    Ok(eq) => Ok((self.reached(eq), false)),
                    Err(f) => Err(self.failed(vec![(attempt, f)])),
                }
            }
            None => self.attempts(solver, state, None, policy),
        }
    }

    /// From the previous equilibrium, by the policy.
    fn solve_from_last(
        &self,
        solver: &mut NewtonSolver,
        last: &Reached,
        policy: &Policy,
    ) -> Result<(Reached, bool), StepFailure> {
        self.attempts(solver, &last.eq.state, Some(&last.eq.anchor), policy)
    }

    /// The policy's attempts, then its last resort at the smallest step; the flag
    /// says whether the last resort gave the equilibrium.
    fn attempts(
        &self,
        solver: &mut NewtonSolver,
        state: &State,
        anchor: Option<&Anchor>,
        policy: &Policy,
    ) -> Result<(Reached, bool), StepFailure> {
        let mut failures = Vec::new();
        for &attempt in &policy.attempts {
            match self.run(solver, attempt, state, anchor) {
                Ok(eq) if policy.slow.is_some_and(|n| eq.iterations() > n) && !self.smallest => {
                    // Too slow: the step is retried smaller, as after a failure.
                    return Err(self.failed(failures));
                }
                Ok(eq) => return Ok((self.reached(eq), false)),
                Err(f) => failures.push((attempt, f)),
            }
        }
        if let (true, Some(attempt)) = (self.smallest, policy.last_resort) {
            match self.run(solver, attempt, state, anchor) {
                Ok(eq) => return Ok((self.reached(eq), true)),
                Err(f) => failures.push((attempt, f)),
            }
        }
        Err(self.failed(failures))
    }

    /// One solve in the attempt's mode (the solver's own restored after it).
    fn run(
        &self,
        solver: &mut NewtonSolver,
        attempt: Attempt,
        state: &State,
        anchor: Option<&Anchor>,
    ) -> Result<Equilibrium, Failure> {
        let targets = Targets::at(solver.vesicle(), self.target);
        let mode = solver.settings.mode;
        solver.settings.mode = attempt.mode.unwrap_or(mode);
        let result = match (attempt.anchoring, anchor) {
            (Anchoring::Kept, Some(anchor)) => solver.restart(state.clone(), anchor, targets),
            _ => solver.solve(state.clone(), targets),
        };
        solver.settings.mode = mode;
        result
    }

    fn reached(&self, eq: Equilibrium) -> Reached {
        Reached {
            vbar: self.target,
            eq,
        }
    }

    fn failed(&self, failures: Vec<(Attempt, Failure)>) -> StepFailure {
        StepFailure {
            target: self.target,
            step: self.step,
            failures,
        }
    }
}
