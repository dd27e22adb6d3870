//! Energy crossings of two traced branches: the reduced volumes v̄ at which two
//! coexisting branches (prolate and oblate, roll and fold) have equal energy,
//! Ē_A(v̄) = Ē_B(v̄). Such a crossing is a first-order transition of the vesicle, not a
//! bifurcation: the two states are different shapes, and nothing singular happens on
//! either branch there, so the continuation's fold and branch-point detection
//! (`vesicle::numerics::continuation::detect`) cannot see it. It reads what a
//! continuation produces (the accepted states of a trace, in trace order) and
//! completes its list of special points (the `/special_points` table reserves the
//! kind "crossing"), yet it needs no problem, factorization or run file: the inputs
//! are plain numbers, so it is tested on analytic branches.
//!
//! # Method
//!
//! - **Segments.** A branch may fold in v̄, so it is not a function of v̄. It is split
//!   into segments on which v̄ is strictly monotone (a turning state ends one segment
//!   and starts the next; a step of exactly zero length in v̄ only separates them), and
//!   every segment of A is compared with every segment of B over the v̄ interval they
//!   share.
//! - **Interpolant.** On a segment Ē is the piecewise cubic Hermite interpolant of the
//!   states with the exact slope dĒ/dv̄ = P̄/6 at each of them: at an equilibrium
//!   dE/dV = P (the pressure is the multiplier of the volume constraint, and the area
//!   constraint is held fixed along a branch), and with Ē = E/(8πB_f), v̄ = V/(4πR³/3),
//!   P̄ = PR³/B_f this is dĒ/dv̄ = P (4πR³/3)/(8πB_f) = P̄/6 (tests/newton.rs checks it
//!   by finite differences of solves; tests/compare.rs on a stored trace, where the
//!   stabilization anchored at the previous state, part of P̄ but not of Ē, leaves
//!   up to 1.6e-3 relative on the level-2 prolate and 2e-6 on the oblate). The
//!   error is O(h⁴) in the spacing h of the states, against O(h²) for the chord. P̄
//!   at a crossing is 6 times the interpolant's slope (a quadratic that meets every
//!   stored P̄); γ̄ has no known slope and is interpolated linearly.
//! - **Roots.** On the shared interval both interpolants are single cubics between
//!   consecutive breakpoints of either segment, so ΔĒ = Ē_A − Ē_B is a cubic there;
//!   each such cell is further cut at the zeros of ΔĒ' (a quadratic), so that ΔĒ is
//!   monotone on every piece. A sign change of ΔĒ across a piece is then exactly one
//!   crossing, located by bisection to [`VBAR_TOLERANCE`] (no root can be missed
//!   between samples, and a monotone piece needs no safeguard). A touching without a
//!   sign change is not a crossing (the order of the branches does not exchange); it
//!   shows as the smallest |ΔĒ|, which on monotone pieces is attained at their ends.
//! - **Error estimate.** Besides the Hermite root, each crossing carries the root of
//!   the two chords through the states that bracket it on either branch
//!   (`linear_vbar`). The chord is second-order and the Hermite cubic fourth-order, so
//!   `vbar_uncertainty` = |Hermite − chord| overestimates the Hermite root's error by a
//!   factor of order (spacing)⁻²: a conservative bound, with the spacings reported
//!   beside it.

use serde::Serialize;

/// Width of the bisection bracket at which a crossing's v̄ is accepted (v̄ ≤ 1, so an
/// absolute width; ~450 ulp of 1, well above round-off of the cubic's evaluation).
pub const VBAR_TOLERANCE: f64 = 1e-13;

/// One accepted state of a branch, the columns of the run file's `/branch` table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BranchState {
    /// Index of the state in its run (its position in trace order).
    pub index: usize,
    pub vbar: f64,
    /// Ē = E/8πB_f.
    pub energy: f64,
    /// P̄ = PR³/B_f (6 dĒ/dv̄).
    pub pressure: f64,
    /// γ̄ = γR²/B_f.
    pub tension: f64,
    pub n_neg: usize,
    pub stable: bool,
}

/// A branch: its name (for messages) and its states in trace order.
#[derive(Clone, Debug)]
pub struct Branch {
    pub name: String,
    pub states: Vec<BranchState>,
}

/// The branches of a comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Which {
    A,
    B,
}

/// Why two branches cannot be compared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CrossingError {
    #[error("{branch}: a branch needs at least 2 states to be interpolated, it has {states}")]
    TooFewStates { branch: String, states: usize },
    #[error("{branch}: state {index} has a non-finite {field} ({value})")]
    NotFinite {
        branch: String,
        index: usize,
        field: &'static str,
        value: f64,
    },
    #[error(
        "{branch}: all {states} states have the same v̄ = {vbar}; the branch spans no v̄ interval"
    )]
    NoExtent {
        branch: String,
        states: usize,
        vbar: f64,
    },
}

/// A stored state that brackets a crossing, with its stability.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bracket {
    pub index: usize,
    pub vbar: f64,
    pub energy: f64,
    pub n_neg: usize,
    pub stable: bool,
}

impl From<&BranchState> for Bracket {
    fn from(s: &BranchState) -> Self {
        Bracket {
            index: s.index,
            vbar: s.vbar,
            energy: s.energy,
            n_neg: s.n_neg,
            stable: s.stable,
        }
    }
}

/// Where Ē_A = Ē_B (module doc).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Crossing {
    pub vbar: f64,
    /// Ē of both branches there (their mean; they differ by round-off).
    pub energy: f64,
    pub tension_a: f64,
    pub tension_b: f64,
    pub pressure_a: f64,
    pub pressure_b: f64,
    /// The branch of lower energy just below and just above the crossing in v̄.
    pub lower_below: Which,
    pub lower_above: Which,
    /// The segments (0-based, in trace order) of each branch the crossing lies on.
    pub segment_a: usize,
    pub segment_b: usize,
    /// The stored states of each branch on either side of the crossing (lower v̄
    /// first).
    pub bracket_a: [Bracket; 2],
    pub bracket_b: [Bracket; 2],
    /// The crossing of the chords through the bracketing states (`None` when the
    /// chords are parallel, and then no estimate below either).
    pub linear_vbar: Option<f64>,
    /// |vbar − linear_vbar|: a conservative bound on the interpolation error of vbar.
    pub vbar_uncertainty: Option<f64>,
    /// |Ē of the Hermite crossing − Ē of the chords' crossing|, the same for Ē.
    pub energy_uncertainty: Option<f64>,
    /// The larger v̄ spacing of the bracketing states of A and of B.
    pub spacing: f64,
}

/// Where |ΔĒ| is smallest over a shared interval, and ΔĒ = Ē_A − Ē_B there.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Closest {
    pub vbar: f64,
    pub energy_difference: f64,
}

/// The comparison of one segment of A with one of B over their shared v̄ interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SegmentOverlap {
    pub segment_a: usize,
    pub segment_b: usize,
    pub vbar_min: f64,
    pub vbar_max: f64,
    pub crossings: usize,
    /// The lower branch over the whole interval, when they do not cross on it.
    pub lower: Option<Which>,
    pub closest: Closest,
}

/// Everything [`compare`] finds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Monotone segments of each branch (1 + the number of folds in v̄).
    pub segments_a: usize,
    pub segments_b: usize,
    /// The v̄ interval both branches cover, `None` if they share none.
    pub overlap: Option<[f64; 2]>,
    pub overlaps: Vec<SegmentOverlap>,
    /// In increasing v̄.
    pub crossings: Vec<Crossing>,
    /// The lower branch wherever both exist, when there is no crossing and every
    /// segment pair agrees (a folded branch can lie above and below the other).
    pub lower: Option<Which>,
    /// The smallest |ΔĒ| over all shared intervals (`None` without overlap).
    pub closest: Option<Closest>,
}

/// A cubic Σ c_k (v − v0)^k.
#[derive(Clone, Copy, Debug)]
struct Cubic {
    v0: f64,
    c: [f64; 4],
}

impl Cubic {
    /// The Hermite cubic with values e and slopes s at v0 and v1 (v1 ≠ v0).
    fn hermite(v0: f64, e0: f64, s0: f64, v1: f64, e1: f64, s1: f64) -> Self {
        let h = v1 - v0;
        let chord = (e1 - e0) / h;
        Cubic {
            v0,
            c: [
                e0,
                s0,
                (3.0 * chord - 2.0 * s0 - s1) / h,
                (s0 + s1 - 2.0 * chord) / (h * h),
            ],
        }
    }

    /// Its Taylor coefficients about v (value, slope, p''/2, p'''/6).
    fn about(&self, v: f64) -> [f64; 4] {
        let t = v - self.v0;
        let c = &self.c;
        [
            c[0] + t * (c[1] + t * (c[2] + t * c[3])),
            c[1] + t * (2.0 * c[2] + t * 3.0 * c[3]),
            c[2] + t * 3.0 * c[3],
            c[3],
        ]
    }

    fn value(&self, v: f64) -> f64 {
        self.about(v)[0]
    }

    fn slope(&self, v: f64) -> f64 {
        self.about(v)[1]
    }
}

/// A segment: states in increasing v̄ and the Hermite cubic of each interval.
struct Segment<'a> {
    states: Vec<&'a BranchState>,
    cubics: Vec<Cubic>,
}

impl<'a> Segment<'a> {
    fn new(mut states: Vec<&'a BranchState>) -> Self {
        if states[0].vbar > states[states.len() - 1].vbar {
            states.reverse();
        }
        let cubics = states
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                Cubic::hermite(
                    a.vbar,
                    a.energy,
                    a.pressure / 6.0,
                    b.vbar,
                    b.energy,
                    b.pressure / 6.0,
                )
            })
            .collect();
        Segment { states, cubics }
    }

    fn range(&self) -> [f64; 2] {
        [self.states[0].vbar, self.states[self.states.len() - 1].vbar]
    }

    /// The interval containing v (the last one at a shared end; v in range).
    fn cell(&self, v: f64) -> usize {
        let above = self.states.partition_point(|s| s.vbar <= v);
        above.clamp(1, self.cubics.len()) - 1
    }

    fn energy(&self, v: f64) -> f64 {
        self.cubics[self.cell(v)].value(v)
    }

    /// Linear interpolation of γ̄ on the interval containing v.
    fn tension(&self, v: f64) -> f64 {
        let i = self.cell(v);
        let (a, b) = (self.states[i], self.states[i + 1]);
        a.tension + (b.tension - a.tension) * (v - a.vbar) / (b.vbar - a.vbar)
    }

    /// The chord of Ē through the states of the interval containing v, as (value at
    /// the interval's start, slope).
    fn chord(&self, v: f64) -> (f64, f64, f64) {
        let i = self.cell(v);
        let (a, b) = (self.states[i], self.states[i + 1]);
        (a.vbar, a.energy, (b.energy - a.energy) / (b.vbar - a.vbar))
    }

    fn bracket(&self, v: f64) -> [Bracket; 2] {
        let i = self.cell(v);
        [self.states[i].into(), self.states[i + 1].into()]
    }
}

impl Branch {
    /// Ē at v̄ by the Hermite interpolant of the module doc, on the first segment
    /// (in trace order) whose v̄ range holds v̄; `None` outside the branch. The
    /// energy of one branch relative to another (`vesicle plot --relative-to`) is
    /// read off this: tiny differences between coexisting branches are invisible on
    /// Ē itself.
    pub fn energy_at(&self, vbar: f64) -> Result<Option<f64>, CrossingError> {
        Ok(segments(self)?.iter().find_map(|segment| {
            let [lo, hi] = segment.range();
            (lo..=hi).contains(&vbar).then(|| segment.energy(vbar))
        }))
    }
}

/// Checks a branch and splits it into segments monotone in v̄ (module doc).
fn segments(branch: &Branch) -> Result<Vec<Segment<'_>>, CrossingError> {
    let states = &branch.states;
    if states.len() < 2 {
        return Err(CrossingError::TooFewStates {
            branch: branch.name.clone(),
            states: states.len(),
        });
    }
    for s in states {
        for (field, value) in [
            ("vbar", s.vbar),
            ("energy", s.energy),
            ("pressure", s.pressure),
            ("tension", s.tension),
        ] {
            if !value.is_finite() {
                return Err(CrossingError::NotFinite {
                    branch: branch.name.clone(),
                    index: s.index,
                    field,
                    value,
                });
            }
        }
    }
    let mut out = Vec::new();
    let mut current: Vec<&BranchState> = vec![&states[0]];
    let mut direction = 0.0;
    for s in &states[1..] {
        let last = current[current.len() - 1];
        let step = s.vbar - last.vbar;
        if step == 0.0 {
            // A repeated v̄ is no interval: end the segment, start anew from here.
            if current.len() > 1 {
                out.push(Segment::new(std::mem::take(&mut current)));
            }
            current = vec![s];
            direction = 0.0;
        } else if direction * step < 0.0 {
            // A fold: the turning state ends this segment and starts the next.
            out.push(Segment::new(std::mem::replace(&mut current, vec![last, s])));
            direction = step.signum();
        } else {
            current.push(s);
            direction = step.signum();
        }
    }
    if current.len() > 1 {
        out.push(Segment::new(current));
    }
    if out.is_empty() {
        return Err(CrossingError::NoExtent {
            branch: branch.name.clone(),
            states: states.len(),
            vbar: states[0].vbar,
        });
    }
    Ok(out)
}

/// The zeros of c1 + 2 c2 t + 3 c3 t² in (0, w), ascending (the critical points of
/// a cubic with Taylor coefficients c about the cell's start).
fn critical_points(c: [f64; 4], w: f64) -> Vec<f64> {
    let (a, b, q) = (3.0 * c[3], 2.0 * c[2], c[1]);
    let mut roots = Vec::new();
    if a == 0.0 {
        if b != 0.0 {
            roots.push(-q / b);
        }
    } else {
        let disc = b * b - 4.0 * a * q;
        if disc >= 0.0 {
            // The stable form: no cancellation between -b and the root.
            let m = -0.5 * (b + b.signum() * disc.sqrt());
            if m != 0.0 {
                roots.extend([m / a, q / m]);
            } else {
                roots.push(0.0);
            }
        }
    }
    roots.retain(|&t| t > 0.0 && t < w);
    roots.sort_by(f64::total_cmp);
    roots
}

/// The root of f in [lo, hi] by bisection, given f(lo) and f(hi) of opposite signs.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, f_lo: f64) -> f64 {
    let lo_sign = f_lo.signum();
    while hi - lo > VBAR_TOLERANCE {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let f_mid = f(mid);
        if f_mid == 0.0 {
            return mid;
        }
        if f_mid.signum() == lo_sign {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The branch of lower energy where ΔĒ = Ē_A − Ē_B has the sign of `difference`.
fn lower(difference: f64) -> Which {
    if difference < 0.0 {
        Which::A
    } else {
        Which::B
    }
}

/// One segment pair over [lo, hi]: its crossings and its closest approach.
fn compare_segments(
    (ia, a): (usize, &Segment),
    (ib, b): (usize, &Segment),
    [lo, hi]: [f64; 2],
) -> (SegmentOverlap, Vec<Crossing>) {
    let difference = |v: f64| a.energy(v) - b.energy(v);
    // Breakpoints of either interpolant inside the interval, then the critical
    // points of ΔĒ in each cell: ΔĒ is monotone between consecutive points.
    let mut cells: Vec<f64> = a
        .states
        .iter()
        .chain(&b.states)
        .map(|s| s.vbar)
        .filter(|&v| v > lo && v < hi)
        .chain([lo, hi])
        .collect();
    cells.sort_by(f64::total_cmp);
    cells.dedup();
    let mut points = vec![lo];
    for w in cells.windows(2) {
        let mid = 0.5 * (w[0] + w[1]);
        let (ca, cb) = (a.cubics[a.cell(mid)], b.cubics[b.cell(mid)]);
        let (ta, tb) = (ca.about(w[0]), cb.about(w[0]));
        let c = [ta[0] - tb[0], ta[1] - tb[1], ta[2] - tb[2], ta[3] - tb[3]];
        points.extend(
            critical_points(c, w[1] - w[0])
                .into_iter()
                .map(|t| w[0] + t),
        );
        points.push(w[1]);
    }
    let values: Vec<f64> = points.iter().map(|&v| difference(v)).collect();

    let mut crossings = Vec::new();
    // The last point with ΔĒ ≠ 0 and its value: an exact zero at a point is a
    // crossing only if the sign on its two sides differs.
    let mut last_signed: Option<(usize, f64)> = None;
    for (i, &d) in values.iter().enumerate() {
        if d == 0.0 {
            continue;
        }
        if let Some((j, dj)) = last_signed {
            if dj.signum() != d.signum() {
                let v = if j + 1 == i {
                    bisect(difference, points[j], points[i], dj)
                } else {
                    points[j + 1]
                };
                crossings.push(crossing((ia, a), (ib, b), v, dj, d));
            }
        }
        last_signed = Some((i, d));
    }
    let closest = points
        .iter()
        .zip(&values)
        .map(|(&vbar, &energy_difference)| Closest {
            vbar,
            energy_difference,
        })
        .chain(crossings.iter().map(|c| Closest {
            vbar: c.vbar,
            energy_difference: difference(c.vbar),
        }))
        .min_by(|p, q| {
            p.energy_difference
                .abs()
                .total_cmp(&q.energy_difference.abs())
        })
        .expect("an interval has two ends");
    let overlap = SegmentOverlap {
        segment_a: ia,
        segment_b: ib,
        vbar_min: lo,
        vbar_max: hi,
        crossings: crossings.len(),
        lower: match last_signed {
            Some((_, d)) if crossings.is_empty() => Some(lower(d)),
            _ => None,
        },
        closest,
    };
    (overlap, crossings)
}

/// The record of a crossing at v, with ΔĒ = `below` and `above` on either side.
fn crossing(
    (ia, a): (usize, &Segment),
    (ib, b): (usize, &Segment),
    v: f64,
    below: f64,
    above: f64,
) -> Crossing {
    let (ea, eb) = (a.energy(v), b.energy(v));
    // The chords' crossing: e_a0 + s_a (x − v_a0) = e_b0 + s_b (x − v_b0).
    let ((va, e0a, sa), (vb, e0b, sb)) = (a.chord(v), b.chord(v));
    let linear_vbar = Some((e0b - e0a + sa * va - sb * vb) / (sa - sb)).filter(|v| v.is_finite());
    let linear_energy = linear_vbar.map(|x| e0a + sa * (x - va));
    let (bracket_a, bracket_b) = (a.bracket(v), b.bracket(v));
    let energy = 0.5 * (ea + eb);
    Crossing {
        vbar: v,
        energy,
        tension_a: a.tension(v),
        tension_b: b.tension(v),
        pressure_a: 6.0 * a.cubics[a.cell(v)].slope(v),
        pressure_b: 6.0 * b.cubics[b.cell(v)].slope(v),
        lower_below: lower(below),
        lower_above: lower(above),
        segment_a: ia,
        segment_b: ib,
        bracket_a,
        bracket_b,
        linear_vbar,
        vbar_uncertainty: linear_vbar.map(|x| (v - x).abs()),
        energy_uncertainty: linear_energy.map(|e| (energy - e).abs()),
        spacing: (bracket_a[1].vbar - bracket_a[0].vbar).max(bracket_b[1].vbar - bracket_b[0].vbar),
    }
}

/// Compares two branches: their shared v̄ interval, every crossing of their energies
/// and, without one, which is lower (module doc).
pub fn compare(a: &Branch, b: &Branch) -> Result<Comparison, CrossingError> {
    let (sa, sb) = (segments(a)?, segments(b)?);
    let span = |segments: &[Segment]| {
        segments
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |r, s| {
                let [lo, hi] = s.range();
                [r[0].min(lo), r[1].max(hi)]
            })
    };
    let (ra, rb) = (span(&sa), span(&sb));
    let shared = [ra[0].max(rb[0]), ra[1].min(rb[1])];
    let overlap = (shared[0] < shared[1]).then_some(shared);

    let mut overlaps = Vec::new();
    let mut crossings = Vec::new();
    for (ia, x) in sa.iter().enumerate() {
        for (ib, y) in sb.iter().enumerate() {
            let ([xl, xh], [yl, yh]) = (x.range(), y.range());
            let (lo, hi) = (xl.max(yl), xh.min(yh));
            if lo < hi {
                let (o, c) = compare_segments((ia, x), (ib, y), [lo, hi]);
                overlaps.push(o);
                crossings.extend(c);
            }
        }
    }
    crossings.sort_by(|p, q| p.vbar.total_cmp(&q.vbar));
    let first = overlaps.first().and_then(|o| o.lower);
    let lower = (crossings.is_empty() && overlaps.iter().all(|o| o.lower == first))
        .then_some(first)
        .flatten();
    let closest = overlaps.iter().map(|o| o.closest).min_by(|p, q| {
        p.energy_difference
            .abs()
            .total_cmp(&q.energy_difference.abs())
    });
    Ok(Comparison {
        segments_a: sa.len(),
        segments_b: sb.len(),
        overlap,
        overlaps,
        crossings,
        lower,
        closest,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A branch sampled from Ē(v̄) with its exact P̄ = 6 Ē' and γ̄ = `tension(v̄)`, at
    /// the v̄ of `path` in trace order.
    fn branch(
        name: &str,
        path: &[f64],
        energy: impl Fn(f64) -> f64,
        slope: impl Fn(f64) -> f64,
    ) -> Branch {
        Branch {
            name: name.into(),
            states: path
                .iter()
                .enumerate()
                .map(|(index, &vbar)| BranchState {
                    index,
                    vbar,
                    energy: energy(vbar),
                    pressure: 6.0 * slope(vbar),
                    tension: 2.0 * vbar - 1.0,
                    n_neg: index % 2,
                    stable: index % 2 == 0,
                })
                .collect(),
        }
    }

    fn uniform(from: f64, to: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| from + (to - from) * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// Cubic energies are interpolated exactly, so the crossing is the exact root.
    #[test]
    fn crossing_of_cubic_branches_is_exact_and_bracketed() {
        // Ē_A − Ē_B = (v − 0.65)(1 + v²)·0.3: one root at 0.65, A lower below.
        let ea = |v: f64| 1.0 + v * v * v - 0.2 * v;
        let sa = |v: f64| 3.0 * v * v - 0.2;
        let d = |v: f64| 0.3 * (v - 0.65) * (1.0 + v * v);
        let dd = |v: f64| 0.3 * (1.0 + v * v) + 0.6 * v * (v - 0.65);
        // Trace order from high v̄ to low, unequal spacings on the two branches.
        let a = branch("A", &uniform(0.75, 0.55, 6), ea, sa);
        let b = branch(
            "B",
            &uniform(0.8, 0.58, 4),
            |v| ea(v) - d(v),
            |v| sa(v) - dd(v),
        );
        let c = compare(&a, &b).unwrap();
        assert_eq!((c.segments_a, c.segments_b), (1, 1));
        assert_eq!(c.overlap, Some([0.58, 0.75]));
        assert_eq!(c.crossings.len(), 1, "{c:?}");
        let x = &c.crossings[0];
        assert!((x.vbar - 0.65).abs() < 1e-12, "{}", x.vbar);
        assert!((x.energy - ea(0.65)).abs() < 1e-12);
        assert!((x.pressure_a - 6.0 * sa(0.65)).abs() < 1e-10);
        assert!((x.pressure_b - 6.0 * (sa(0.65) - dd(0.65))).abs() < 1e-10);
        // γ̄ is linear in v̄ here, so linear interpolation is exact too.
        assert!((x.tension_a - 0.3).abs() < 1e-12 && (x.tension_b - 0.3).abs() < 1e-12);
        assert_eq!((x.lower_below, x.lower_above), (Which::A, Which::B));
        for br in [x.bracket_a, x.bracket_b] {
            assert!(br[0].vbar <= x.vbar && x.vbar <= br[1].vbar, "{br:?}");
            assert_eq!(br[0].index, br[1].index + 1, "neighbours in trace order");
        }
        assert_eq!(x.bracket_a[0].n_neg, x.bracket_a[0].index % 2);
        assert!(
            x.vbar_uncertainty.unwrap() > 1e-6,
            "the chords are not exact"
        );
        assert!(c.lower.is_none());
        assert!(c.closest.unwrap().energy_difference.abs() < 1e-12);
    }

    /// `energy_at` is the Hermite interpolant: exact on a cubic energy between the
    /// states, on the first segment holding v̄ of a folded branch, `None` outside.
    #[test]
    fn energy_at_interpolates_on_the_first_segment_holding_vbar() {
        let e = |v: f64| 1.0 + v * v * v - 0.2 * v;
        let s = |v: f64| 3.0 * v * v - 0.2;
        let a = branch("A", &uniform(0.75, 0.55, 6), e, s);
        for v in [0.55, 0.5512, 0.6, 0.6333, 0.75] {
            let got = a.energy_at(v).unwrap().unwrap();
            assert!((got - e(v)).abs() < 1e-13, "{v}: {got} vs {}", e(v));
        }
        assert_eq!(a.energy_at(0.76).unwrap(), None);
        // Folded: up from 0.6 to 0.7, then down to 0.62 on a branch 1 higher.
        let mut folded = branch("F", &uniform(0.6, 0.7, 5), e, s);
        let upper = branch("U", &uniform(0.7, 0.62, 5)[1..], |v| e(v) + 1.0, s);
        let n = folded.states.len();
        folded.states.extend(upper.states.into_iter().map(|mut st| {
            st.index += n;
            st
        }));
        let got = folded.energy_at(0.65).unwrap().unwrap();
        assert!((got - e(0.65)).abs() < 1e-13, "the first segment: {got}");
        assert!(branch("one", &[0.6], e, s).energy_at(0.6).is_err());
    }

    /// A smooth non-polynomial pair: the Hermite root converges as h⁴, and the chord
    /// estimate bounds the actual error.
    #[test]
    fn hermite_root_converges_fourth_order_and_is_within_its_bound() {
        let ea = |v: f64| (2.0 * v).exp();
        let sa = |v: f64| 2.0 * (2.0 * v).exp();
        let eb = |v: f64| 3.0 + (5.0 * v).sin();
        let sb = |v: f64| 5.0 * (5.0 * v).cos();
        // The exact root of e^{2v} = 3 + sin 5v near 0.68, by Newton on the functions.
        let mut root = 0.68;
        for _ in 0..50 {
            root -= (ea(root) - eb(root)) / (sa(root) - sb(root));
        }
        let mut errors = Vec::new();
        for n in [5, 9, 17] {
            let a = branch("A", &uniform(0.5, 0.9, n), ea, sa);
            let b = branch("B", &uniform(0.52, 0.88, n), eb, sb);
            let c = compare(&a, &b).unwrap();
            assert_eq!(c.crossings.len(), 1, "{c:?}");
            let x = &c.crossings[0];
            let error = (x.vbar - root).abs();
            let bound = x.vbar_uncertainty.unwrap();
            eprintln!("{n} states: error {error:.2e}, bound {bound:.2e}");
            assert!(error <= bound, "{error} vs {bound}");
            errors.push(error);
        }
        // Halving h divides the error by ≈ 16.
        for w in errors.windows(2) {
            assert!(w[1] < w[0] / 8.0, "{errors:?}");
        }
        assert!(errors[2] < 1e-7, "{errors:?}");
    }

    /// A fold as a trace sees it: v̄ = 0.7 − σ², Ē = 1 + (v̄ − 0.7)/2 + σ³ in the
    /// arclength-like σ (dĒ/dv̄ = 1/2 − 3σ/2 stays finite at the turn, as P̄/6 does;
    /// Ē(v̄) has the (0.7 − v̄)^{3/2} cusp of a real fold). B is the line
    /// Ē = 1.01 + (v̄ − 0.7), so ΔĒ = σ³ + σ²/2 − 0.01: one crossing on the upper
    /// segment (σ > 0) and two on the lower.
    #[test]
    fn folded_branch_crosses_on_both_segments() {
        let sigmas = uniform(-0.7, 0.7, 57);
        let a = Branch {
            name: "A".into(),
            states: sigmas
                .iter()
                .enumerate()
                .map(|(index, &s)| BranchState {
                    index,
                    vbar: 0.7 - s * s,
                    energy: 1.0 - 0.5 * s * s + s * s * s,
                    pressure: 6.0 * (0.5 - 1.5 * s),
                    tension: s,
                    n_neg: usize::from(s > 0.0),
                    stable: s <= 0.0,
                })
                .collect(),
        };
        let b = branch("B", &uniform(0.2, 0.75, 12), |v| 1.01 + (v - 0.7), |_| 1.0);
        // The exact roots of σ³ + σ²/2 − 0.01 by Newton, as v̄, ascending.
        let mut roots = [-0.45, -0.17, 0.13].map(|mut s: f64| {
            for _ in 0..50 {
                s -= (s * s * s + 0.5 * s * s - 0.01) / (3.0 * s * s + s);
            }
            0.7 - s * s
        });
        roots.sort_by(f64::total_cmp);
        let c = compare(&a, &b).unwrap();
        assert_eq!((c.segments_a, c.segments_b), (2, 1));
        let found: Vec<f64> = c.crossings.iter().map(|x| x.vbar).collect();
        assert_eq!(found.len(), 3, "{c:?}");
        for (x, r) in c.crossings.iter().zip(roots) {
            let error = (x.vbar - r).abs();
            eprintln!(
                "root {r}: error {error:.2e}, bound {:.2e}",
                x.vbar_uncertainty.unwrap()
            );
            assert!(error < 1e-8, "{} vs {r}", x.vbar);
            assert!(error <= x.vbar_uncertainty.unwrap());
        }
        // Roots 0 and 1 (σ ≈ −0.45, −0.18) are on the lower segment (stable states),
        // root 2 (σ ≈ 0.13) on the upper one.
        let segment: Vec<usize> = c.crossings.iter().map(|x| x.segment_a).collect();
        assert_eq!(segment, [0, 0, 1]);
        assert!(c.crossings[0]
            .bracket_a
            .iter()
            .all(|s| s.stable && s.n_neg == 0));
        assert!(c.crossings[2]
            .bracket_a
            .iter()
            .all(|s| !s.stable && s.n_neg == 1));
        // On the lower segment ΔĒ < 0 at σ = −0.7 (low v̄), > 0 between the roots
        // and < 0 again towards the turn; on the upper one ΔĒ > 0 at σ = 0.7 (low v̄)
        // and < 0 towards the turn.
        let order: Vec<(Which, Which)> = c
            .crossings
            .iter()
            .map(|x| (x.lower_below, x.lower_above))
            .collect();
        assert_eq!(
            order,
            [
                (Which::A, Which::B),
                (Which::B, Which::A),
                (Which::B, Which::A)
            ]
        );
        let [lo, hi] = c.overlap.unwrap();
        assert!((lo - 0.21).abs() < 1e-12 && (hi - 0.7).abs() < 1e-12);
        assert_eq!(c.overlaps.len(), 2);
        assert!(c.lower.is_none());
    }

    /// A fold whose two segments are cubics in v̄ meeting with a common value and
    /// slope at the turn (as at a real fold): Hermite is exact on both, so the two
    /// crossings are found to round-off.
    #[test]
    fn fold_with_cubic_segments_gives_both_roots_to_round_off() {
        // x = v̄ − 0.8. Going up: Ē = 1/2 + x/2 + x²; coming back: 1/2 + x/2 − 2x² + x³.
        let first = |x: f64| (0.5 + 0.5 * x + x * x, 0.5 + 2.0 * x);
        let second = |x: f64| {
            (
                0.5 + 0.5 * x - 2.0 * x * x + x * x * x,
                0.5 - 4.0 * x + 3.0 * x * x,
            )
        };
        let xs = [-0.3, -0.2, -0.1, 0.0, -0.06, -0.12, -0.18, -0.24, -0.3];
        let states: Vec<BranchState> = xs
            .iter()
            .enumerate()
            .map(|(index, &x)| {
                let (energy, slope) = if index <= 3 { first(x) } else { second(x) };
                BranchState {
                    index,
                    vbar: 0.8 + x,
                    energy,
                    pressure: 6.0 * slope,
                    tension: 0.0,
                    n_neg: usize::from(index > 3),
                    stable: index <= 3,
                }
            })
            .collect();
        let a = Branch {
            name: "A".into(),
            states,
        };
        // B: Ē = 0.53 + 1.3x; ΔĒ = x² − 0.8x − 0.03 on the first segment and
        // x³ − 2x² − 0.8x − 0.03 on the second.
        let b = branch("B", &[0.85, 0.45], |v| 0.53 + 1.3 * (v - 0.8), |_| 1.3);
        let c = compare(&a, &b).unwrap();
        assert_eq!(c.segments_a, 2);
        assert_eq!(c.crossings.len(), 2, "{c:?}");
        let on = |k: usize| c.crossings.iter().find(|x| x.segment_a == k).unwrap();
        let r0 = 0.8 + (0.8 - (0.64f64 + 0.12).sqrt()) / 2.0;
        assert!((on(0).vbar - r0).abs() < 1e-12, "{} vs {r0}", on(0).vbar);
        let mut x: f64 = -0.04;
        for _ in 0..50 {
            x -= (x * x * x - 2.0 * x * x - 0.8 * x - 0.03) / (3.0 * x * x - 4.0 * x - 0.8);
        }
        assert!(
            (on(1).vbar - (0.8 + x)).abs() < 1e-12,
            "{} vs {}",
            on(1).vbar,
            0.8 + x
        );
        // Bracketed by the turning state (the last of the first segment) and the
        // first unstable one after it.
        let indices = on(1).bracket_a.map(|s| s.index);
        assert_eq!(indices, [4, 3]);
        assert_eq!(on(1).bracket_a.map(|s| s.stable), [false, true]);
        for k in [0, 1] {
            assert_eq!((on(k).lower_below, on(k).lower_above), (Which::B, Which::A));
        }
    }

    #[test]
    fn disjoint_branches_have_no_overlap() {
        let a = branch("A", &[0.9, 0.8, 0.7], |v| v, |_| 1.0);
        let b = branch("B", &[0.65, 0.6], |v| v, |_| 1.0);
        let c = compare(&a, &b).unwrap();
        assert_eq!(c.overlap, None);
        assert!(c.overlaps.is_empty() && c.crossings.is_empty());
        assert_eq!((c.lower, c.closest), (None, None));
        // Touching at one v̄ is no overlap either.
        let b = branch("B", &[0.7, 0.6], |v| v, |_| 1.0);
        assert_eq!(compare(&a, &b).unwrap().overlap, None);
    }

    #[test]
    fn branches_that_do_not_cross_report_the_lower_and_the_closest_approach() {
        // Ē_B − Ē_A = 0.01 + (v − 0.7)²: B above everywhere, closest 0.01 at 0.7 —
        // inside a cell, where ΔĒ' = 0 splits it.
        let ea = |v: f64| v * v;
        let a = branch("A", &uniform(0.9, 0.5, 5), ea, |v| 2.0 * v);
        let b = branch(
            "B",
            &uniform(0.55, 0.95, 3),
            |v| ea(v) + 0.01 + (v - 0.7).powi(2),
            |v| 2.0 * v + 2.0 * (v - 0.7),
        );
        let c = compare(&a, &b).unwrap();
        assert!(c.crossings.is_empty());
        assert_eq!(c.overlap, Some([0.55, 0.9]));
        assert_eq!(c.lower, Some(Which::A));
        let closest = c.closest.unwrap();
        assert!((closest.vbar - 0.7).abs() < 1e-12, "{closest:?}");
        assert!(
            (closest.energy_difference + 0.01).abs() < 1e-12,
            "{closest:?}"
        );
    }

    /// A double root (touching without exchange) is no crossing; two close simple
    /// roots inside one cell are both found.
    #[test]
    fn roots_inside_one_cell_are_found_and_touching_is_not_a_crossing() {
        let ea = |v: f64| v;
        let a = branch("A", &[0.5, 0.9], ea, |_| 1.0);
        // ΔĒ = (v − 0.6)(v − 0.62) on one cell of both: two crossings.
        let d = |v: f64| (v - 0.6) * (v - 0.62);
        let b = branch(
            "B",
            &[0.5, 0.9],
            |v| ea(v) - d(v),
            |v| 1.0 - (2.0 * v - 1.22),
        );
        let c = compare(&a, &b).unwrap();
        let roots: Vec<f64> = c.crossings.iter().map(|x| x.vbar).collect();
        assert_eq!(roots.len(), 2, "{roots:?}");
        assert!((roots[0] - 0.6).abs() < 1e-12 && (roots[1] - 0.62).abs() < 1e-12);
        assert_eq!(c.crossings[0].lower_below, Which::B);
        assert_eq!(c.crossings[0].lower_above, Which::A);
        // ΔĒ = (v − 0.7)²: touching, no crossing; closest 0 at 0.7.
        let b = branch(
            "B",
            &[0.5, 0.9],
            |v| ea(v) - (v - 0.7).powi(2),
            |v| 1.0 - 2.0 * (v - 0.7),
        );
        let c = compare(&a, &b).unwrap();
        assert!(c.crossings.is_empty(), "{:?}", c.crossings);
        assert_eq!(c.lower, Some(Which::B));
        assert!(c.closest.unwrap().energy_difference.abs() < 1e-15);
        assert!((c.closest.unwrap().vbar - 0.7).abs() < 1e-12);
    }

    #[test]
    fn bad_branches_are_refused_by_name() {
        let ok = branch("A", &[0.9, 0.8], |v| v, |_| 1.0);
        let one = branch("short.h5", &[0.9], |v| v, |_| 1.0);
        assert_eq!(
            compare(&ok, &one).unwrap_err(),
            CrossingError::TooFewStates {
                branch: "short.h5".into(),
                states: 1
            }
        );
        let flat = branch("flat.h5", &[0.8, 0.8, 0.8], |v| v, |_| 1.0);
        assert!(matches!(
            compare(&flat, &ok).unwrap_err(),
            CrossingError::NoExtent { states: 3, .. }
        ));
        let mut nan = ok.clone();
        nan.states[1].energy = f64::NAN;
        let e = compare(&nan, &ok).unwrap_err();
        assert!(
            e.to_string().contains("state 1 has a non-finite energy"),
            "{e}"
        );
    }
}
