//! The phase map of a collected campaign: at every cell of a (x, y) grid the class of
//! the lowest-energy stable state there, and the transitions between classes.
//!
//! The rows of the map are the distinct y values of the table (the grid points: t̄⁻¹,
//! Φ, ...); along x (γ̃, γ̄ or v̄, which vary along each trace) the range of the
//! stable, classified states is cut into `bins` equal cells (equal in log10 x on a log
//! axis). A cell takes the class of its lowest-Ē stable state (states of every trace of
//! that row compete: coexisting branches are resolved by energy). A transition is
//! located on a row between two neighbouring filled cells of different class, at
//! the midpoint of the two states that decided them (in the axis' scale); transitions
//! of the same pair of classes on consecutive rows are joined into one line.

use super::collect::Table;
use crate::error::{Error, Result};

/// One filled cell.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseCell {
    pub row: usize,
    pub bin: usize,
    pub class: String,
    /// x of the state that decided it.
    pub x: f64,
    pub energy: f64,
}

/// A transition on one row.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub row: usize,
    pub x: f64,
    pub below: String,
    pub above: String,
}

/// The map.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseMap {
    /// The y value of every row, increasing.
    pub rows: Vec<f64>,
    /// The x edges of the cells (bins + 1 values, increasing).
    pub edges: Vec<f64>,
    pub cells: Vec<PhaseCell>,
    pub transitions: Vec<Transition>,
    /// The classes present, in order of first appearance.
    pub classes: Vec<String>,
}

/// A transition line: the classes below and above it and its points (x, y) in row
/// order.
pub type PhaseLine = (String, String, Vec<(f64, f64)>);

impl PhaseMap {
    /// Transitions joined into lines ([`PhaseLine`]).
    pub fn lines(&self) -> Vec<PhaseLine> {
        // Each line with the last row it reached.
        let mut lines: Vec<(PhaseLine, usize)> = Vec::new();
        for t in &self.transitions {
            let y = self.rows[t.row];
            match lines
                .iter_mut()
                .find(|(l, last)| l.0 == t.below && l.1 == t.above && last + 1 == t.row)
            {
                Some((l, last)) => {
                    l.2.push((t.x, y));
                    *last = t.row;
                }
                None => lines.push(((t.below.clone(), t.above.clone(), vec![(t.x, y)]), t.row)),
            }
        }
        lines.into_iter().map(|(l, _)| l).collect()
    }
}

/// The map of `table` with x from column `x` and y = `y_of(row)` (module doc).
pub fn phase_map(
    table: &Table,
    x: &str,
    y_of: &dyn Fn(&[super::collect::Cell]) -> Option<f64>,
    log_x: bool,
    bins: usize,
) -> Result<PhaseMap> {
    let ix = super::collect::COLUMNS
        .iter()
        .position(|c| *c == x)
        .ok_or(Error::Choice {
            field: "x",
            value: x.into(),
            allowed: "a column of the table",
        })?;
    let col = |name: &str| {
        super::collect::COLUMNS
            .iter()
            .position(|c| *c == name)
            .expect("a column")
    };
    let (kind, stable, class, energy) = (col("kind"), col("stable"), col("class"), col("energy"));
    let scale = |v: f64| if log_x { v.log10() } else { v };
    let points: Vec<(f64, f64, String, f64)> = table
        .rows
        .iter()
        .filter(|r| r[kind].text() == Some("state") && r[stable].num() == Some(1.0))
        .filter_map(|r| {
            let xv = r[ix].num()?;
            let e = r[energy].num()?;
            let c = r[class].text()?.to_string();
            let yv = y_of(r.as_slice())?;
            (xv.is_finite() && yv.is_finite() && (!log_x || xv > 0.0)).then_some((xv, yv, c, e))
        })
        .collect();
    if points.is_empty() {
        return Err(Error::Missing {
            field: "stable analysed states",
            how: "a campaign whose analyze step stored the classes (`analyze RUN --all --store`), with stable states that have the x and y quantities",
        });
    }
    let mut rows: Vec<f64> = points.iter().map(|p| p.1).collect();
    rows.sort_by(f64::total_cmp);
    rows.dedup();
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(scale(p.0)), hi.max(scale(p.0)))
        });
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, hi + 0.5)
    };
    let bins = bins.max(1);
    let unscale = |s: f64| if log_x { 10f64.powf(s) } else { s };
    let edges: Vec<f64> = (0..=bins)
        .map(|i| unscale(lo + (hi - lo) * i as f64 / bins as f64))
        .collect();
    let mut best: Vec<Option<(f64, f64, String)>> = vec![None; rows.len() * bins];
    for (xv, yv, c, e) in &points {
        let row = rows.iter().position(|r| r == yv).expect("a row of its y");
        let bin = (((scale(*xv) - lo) / (hi - lo) * bins as f64) as usize).min(bins - 1);
        let slot = &mut best[row * bins + bin];
        if slot.as_ref().is_none_or(|b| *e < b.1) {
            *slot = Some((*xv, *e, c.clone()));
        }
    }
    let mut classes: Vec<String> = Vec::new();
    let mut cells = Vec::new();
    for (i, b) in best.iter().enumerate() {
        if let Some((xv, e, c)) = b {
            if !classes.contains(c) {
                classes.push(c.clone());
            }
            cells.push(PhaseCell {
                row: i / bins,
                bin: i % bins,
                class: c.clone(),
                x: *xv,
                energy: *e,
            });
        }
    }
    let mut transitions = Vec::new();
    for pair in cells.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if a.row == b.row && a.class != b.class {
            transitions.push(Transition {
                row: a.row,
                x: unscale(0.5 * (scale(a.x) + scale(b.x))),
                below: a.class.clone(),
                above: b.class.clone(),
            });
        }
    }
    Ok(PhaseMap {
        rows,
        edges,
        cells,
        transitions,
        classes,
    })
}
