//! The special points of a run: folds and branch points located by `vesicle trace`
//! ([`crate::numerics::continuation`]), and what is needed to leave a branch point onto the
//! new branch later (`vesicle trace --from RUN.h5 --branch-point K`).
//!
//! # Layout (docs/hdf5-layout.md)
//!
//! - `/special_points/<column>`: the table, one row per point, columns of
//!   [`SpecialScalars`] (`kind`: 0 fold, 1 branch point, 2 crossing; counts unknown
//!   to the engine are −1; `eigenvalue_known` says whether `eigenvalue` was measured,
//!   an unmeasured one is stored as 0, never NaN). In a trace in a material parameter
//!   (`vesicle trace --parameter tbar`, ...) the row also has that parameter's column
//!   (`tbar`) and its error (`tbar_error`); `vbar` is then the held v̄ and `vbar_error` 0.
//! - `/special_point_states/NNNNNN`: the point's unknowns (`control_points`, attributes
//!   `gamma`, `P`) as located, the stabilization anchor in force when it was located
//!   (`anchor_points`, `anchor_theta`, `anchor_mean_diagonal`: the anchor of the
//!   state after it, which is the previous state's position), the traced branch's
//!   unit tangent there (`tangent`, 3n + 2 entries in the unknowns' order
//!   x₀ y₀ z₀ … γ P, attribute `tangent_vbar`), and the null vectors
//!   (`null_vectors`, k × (3n + 2), attributes `null_eigenvalues` and
//!   `null_residuals`: λ̄ = λR⁴/B_f of the physical constrained Hessian and its
//!   residual bound).
//! - Root attribute `n_special_points`, written last: a reader counts only those
//!   rows and groups.
//!
//! # Kill and resume
//!
//! The points found between two accepted states are written just before the later
//! state. A resumed trace starts again from the last stored state, so a point that
//! lies beyond it (written, but its state was not: a kill in between) is removed on
//! reopening ([`truncate`]) and found again.

use super::{
    append_row, get_attr, get_opt, points, put, put_points, read_state_core, set_attr,
    write_state_core, At, Result, RunFile, RunFileError, RunWriter, Scalar, SPECIAL_POINTS,
};
use crate::model::{ModelError, Parameter, ReducedScalars, State, Vesicle};
use crate::numerics::continuation::{NullVector, SpecialKind, SpecialPoint};
use crate::solve::newton::Anchor;
use crate::solve::trace::Continued;
use hdf5_metno as h5;

/// The group of the special points' states.
pub const SPECIAL_POINT_STATES: &str = "special_point_states";

/// What kind of point a row is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpecialPointKind {
    Fold,
    BranchPoint,
    Crossing,
}

impl SpecialPointKind {
    fn code(self) -> i64 {
        match self {
            SpecialPointKind::Fold => 0,
            SpecialPointKind::BranchPoint => 1,
            SpecialPointKind::Crossing => 2,
        }
    }

    fn of_code(code: i64) -> Option<Self> {
        match code {
            0 => Some(SpecialPointKind::Fold),
            1 => Some(SpecialPointKind::BranchPoint),
            2 => Some(SpecialPointKind::Crossing),
            _ => None,
        }
    }
}

/// The table row of a special point (reduced units as the branch table's).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SpecialScalars {
    pub kind: SpecialPointKind,
    /// The accepted step after which it was found.
    pub step: usize,
    /// The stored state just before it along the run.
    pub state_before: usize,
    pub vbar: f64,
    pub energy: f64,
    pub bending: f64,
    pub strain: f64,
    pub tension: f64,
    /// γ̃ (only with a solid).
    pub strain_tension: Option<f64>,
    pub pressure: f64,
    /// The stability count on either side of the located point.
    pub n_neg_before: Option<usize>,
    pub n_neg_after: Option<usize>,
    /// Whether the tolerance was met.
    pub located: bool,
    /// Estimated error of `vbar` (0 in a trace in another parameter).
    pub vbar_error: f64,
    /// In a trace in another parameter than v̄: its value there and error (the
    /// table's columns `<name>` and `<name>_error`, e.g. `tbar`, `tbar_error`).
    pub parameter: Option<ParameterValue>,
    /// The test function at the point: the crossing eigenvalue λ̄ of a branch point,
    /// the scaled dv̄/ds of a fold.
    pub eigenvalue: Option<f64>,
}

/// The value of the continued parameter at a special point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ParameterValue {
    pub parameter: Parameter,
    pub value: f64,
    pub error: f64,
}

impl ParameterValue {
    /// The error column's name.
    fn error_name(&self) -> &'static str {
        match self.parameter {
            Parameter::Vbar => "vbar_error",
            Parameter::Tbar => "tbar_error",
            Parameter::Beta => "beta_error",
            Parameter::Poisson => "poisson_error",
            Parameter::SpontaneousCurvature => "spontaneous_curvature_error",
        }
    }
}

/// A special point with everything a branch switch needs (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct SpecialPointRecord {
    pub scalars: SpecialScalars,
    pub state: State,
    pub anchor: Anchor,
    pub tangent: Vec<f64>,
    pub tangent_vbar: f64,
    pub null_vectors: Vec<Vec<f64>>,
    pub null_eigenvalues: Vec<f64>,
    pub null_residuals: Vec<f64>,
}

impl SpecialPointRecord {
    /// The record of a point located along a vesicle trace in `continued` (reduced
    /// units), with `anchor` the stabilization in force when it was located and
    /// `state_before` the stored state before it. The vesicle's parameter is set to
    /// the point's value (an error outside its range) and left there.
    pub fn located(
        vesicle: &Vesicle,
        continued: &Continued,
        point: &SpecialPoint,
        anchor: &Anchor,
        state_before: usize,
    ) -> std::result::Result<Self, ModelError> {
        let state = State::from_unknowns(&point.u);
        continued.apply(vesicle, point.lambda)?;
        let r = ReducedScalars::of(vesicle, &vesicle.energies(&state.x), &state);
        let in_vbar = continued.parameter == Parameter::Vbar;
        // dp/dλ at the point converts λ's error (λ = ln p: p δλ).
        let slope = if continued.logarithmic {
            continued.value(point.lambda)
        } else {
            1.0
        };
        Ok(SpecialPointRecord {
            scalars: SpecialScalars {
                kind: match point.kind {
                    SpecialKind::Fold => SpecialPointKind::Fold,
                    SpecialKind::BranchPoint => SpecialPointKind::BranchPoint,
                },
                step: point.step,
                state_before,
                vbar: continued.vbar_at(point.lambda),
                energy: r.energy,
                bending: r.bending,
                strain: r.strain,
                tension: r.tension,
                strain_tension: r.strain_tension,
                pressure: r.pressure,
                n_neg_before: point.n_neg_before,
                n_neg_after: point.n_neg_after,
                located: point.located,
                vbar_error: if in_vbar { point.lambda_error } else { 0.0 },
                parameter: (!in_vbar).then(|| ParameterValue {
                    parameter: continued.parameter,
                    value: continued.value(point.lambda),
                    error: slope * point.lambda_error,
                }),
                eigenvalue: point
                    .test_function
                    .is_finite()
                    .then_some(point.test_function),
            },
            state,
            anchor: anchor.clone(),
            tangent: point.tangent_u.clone(),
            tangent_vbar: point.tangent_lambda,
            null_vectors: point
                .null_vectors
                .iter()
                .map(|v| v.vector.clone())
                .collect(),
            null_eigenvalues: point.null_vectors.iter().map(|v| v.rayleigh).collect(),
            null_residuals: point.null_vectors.iter().map(|v| v.residual).collect(),
        })
    }

    /// The continued parameter's value at the point: its column in a trace in a
    /// material parameter, else v̄.
    pub fn value(&self) -> f64 {
        self.scalars
            .parameter
            .map_or(self.scalars.vbar, |p| p.value)
    }

    /// The engine's point back from its record, to leave it by
    /// [`crate::solve::trace::Departure::BranchPoint`] in `continued`, the run's own
    /// continuation ([`RunFile::continued`]): λ and its error from the parameter's
    /// value (ln p and δp/p in a logarithmic trace), as [`Self::located`] converted
    /// them.
    pub fn point(&self, continued: &Continued) -> SpecialPoint {
        let record = self;
        let s = &record.scalars;
        debug_assert_eq!(
            s.parameter.map_or(Parameter::Vbar, |p| p.parameter),
            continued.parameter,
            "a point left in the parameter it was located in"
        );
        let value = self.value();
        let (lambda, lambda_error) = match s.parameter {
            Some(p) if continued.logarithmic => (continued.lambda(value), p.error / value),
            Some(p) => (value, p.error),
            None => (value, s.vbar_error),
        };
        SpecialPoint {
            kind: match s.kind {
                SpecialPointKind::Fold => SpecialKind::Fold,
                _ => SpecialKind::BranchPoint,
            },
            step: s.step,
            lambda,
            arclength: 0.0,
            n_neg_before: s.n_neg_before,
            n_neg_after: s.n_neg_after,
            det_sign_before: None,
            det_sign_after: None,
            test_function: s.eigenvalue.unwrap_or(f64::NAN),
            lambda_error,
            iterations: 0,
            located: s.located,
            null_vectors: record
                .null_vectors
                .iter()
                .zip(&record.null_eigenvalues)
                .zip(&record.null_residuals)
                .map(|((v, &rayleigh), &residual)| NullVector {
                    vector: v.clone(),
                    residual,
                    rayleigh,
                })
                .collect(),
            u: record.state.unknowns(),
            tangent_u: record.tangent.clone(),
            tangent_lambda: record.tangent_vbar,
        }
    }
}

impl SpecialScalars {
    /// The table's columns, in order.
    fn named(&self) -> Vec<(&'static str, Scalar)> {
        use Scalar::{Float, Int};
        let count = |n: Option<usize>| Int(n.map_or(-1, |n| n as i64));
        let mut columns = vec![
            ("kind", Int(self.kind.code())),
            ("step", Int(self.step as i64)),
            ("state_before", Int(self.state_before as i64)),
            ("vbar", Float(self.vbar)),
            ("energy", Float(self.energy)),
            ("bending", Float(self.bending)),
            ("strain", Float(self.strain)),
            ("tension", Float(self.tension)),
            ("pressure", Float(self.pressure)),
            ("n_neg_before", count(self.n_neg_before)),
            ("n_neg_after", count(self.n_neg_after)),
            ("located", Int(i64::from(self.located))),
            ("vbar_error", Float(self.vbar_error)),
            ("eigenvalue", Float(self.eigenvalue.unwrap_or(0.0))),
            (
                "eigenvalue_known",
                Int(i64::from(self.eigenvalue.is_some())),
            ),
        ];
        if let Some(g) = self.strain_tension {
            columns.push(("strain_tension", Float(g)));
        }
        if let Some(p) = &self.parameter {
            columns.push((p.parameter.name(), Float(p.value)));
            columns.push((p.error_name(), Float(p.error)));
        }
        columns
    }
}

/// Whether every number of the record is finite (checked before anything is written).
fn finite(r: &SpecialPointRecord) -> bool {
    let s = &r.scalars;
    [
        s.vbar,
        s.energy,
        s.bending,
        s.strain,
        s.tension,
        s.pressure,
        s.vbar_error,
        s.strain_tension.unwrap_or(0.0),
        s.parameter.map_or(0.0, |p| p.value),
        s.parameter.map_or(0.0, |p| p.error),
        s.eigenvalue.unwrap_or(0.0),
        r.state.tension,
        r.state.pressure,
        r.tangent_vbar,
    ]
    .iter()
    .chain(&r.tangent)
    .chain(r.null_vectors.iter().flatten())
    .chain(&r.null_eigenvalues)
    .chain(&r.null_residuals)
    .all(|x| x.is_finite())
        && r.state.x.iter().all(|p| p.iter().all(|c| c.is_finite()))
}

impl RunWriter {
    /// Appends a special point (table row and state group) and flushes; returns its
    /// index. A record with a non-finite number is refused before anything is
    /// written.
    pub fn append_special_point(
        &mut self,
        record: &SpecialPointRecord,
    ) -> crate::io::Result<usize> {
        let p = self.path.clone();
        let p = p.as_str();
        let k = special_count(&self.file);
        let what = format!("write special point {k}");
        if !finite(record) {
            return Err(RunFileError::Hdf5 {
                path: p.into(),
                what,
                message: "the point has a non-finite number; nothing was written".into(),
            }
            .into());
        }
        (|| -> h5::Result<()> {
            let table = match self.file.group(SPECIAL_POINTS) {
                Ok(g) => g,
                Err(_) => self.file.create_group(SPECIAL_POINTS)?,
            };
            let states = match self.file.group(SPECIAL_POINT_STATES) {
                Ok(g) => g,
                Err(_) => self.file.create_group(SPECIAL_POINT_STATES)?,
            };
            let group = states.create_group(&format!("{k:06}"))?;
            write_state_core(&group, &record.state)?;
            put_points(&group, "anchor_points", &record.anchor.x)?;
            set_attr(&group, "anchor_theta", &record.anchor.theta)?;
            set_attr(&group, "anchor_mean_diagonal", &record.anchor.mean_diagonal)?;
            put(&group, "tangent", &[record.tangent.len()], &record.tangent)?;
            set_attr(&group, "tangent_vbar", &record.tangent_vbar)?;
            let n = record.tangent.len();
            let nulls: Vec<f64> = record.null_vectors.iter().flatten().copied().collect();
            put(
                &group,
                "null_vectors",
                &[record.null_vectors.len(), n],
                &nulls,
            )?;
            put(
                &group,
                "null_eigenvalues",
                &[record.null_eigenvalues.len()],
                &record.null_eigenvalues,
            )?;
            put(
                &group,
                "null_residuals",
                &[record.null_residuals.len()],
                &record.null_residuals,
            )?;
            for (name, value) in record.scalars.named() {
                append_row(&table, name, value, k)?;
            }
            // Last: it is what makes the point count (module doc).
            set_attr(&self.file, "n_special_points", &((k + 1) as u64))?;
            self.file.flush()
        })()
        .at(p, &what)?;
        Ok(k)
    }
}

fn special_count(file: &h5::File) -> usize {
    get_opt::<u64>(file, "n_special_points")
        .ok()
        .flatten()
        .unwrap_or(0) as usize
}

/// Keeps the special points that lie before the last of `n_states` stored states
/// (module doc), removing later rows and groups.
pub(super) fn truncate(file: &h5::File, n_states: usize, path: &str) -> Result<()> {
    if !file.link_exists(SPECIAL_POINTS) {
        return Ok(());
    }
    let n = special_count(file);
    let table = file
        .group(SPECIAL_POINTS)
        .at(path, "open /special_points")?;
    let before = table
        .dataset("state_before")
        .and_then(|d| d.read_raw::<i64>())
        .at(path, "read /special_points/state_before")?;
    let keep = before
        .iter()
        .take(n)
        .take_while(|&&s| (s as usize) + 1 < n_states)
        .count();
    for name in table.member_names().at(path, "list /special_points")? {
        let ds = table
            .dataset(&name)
            .at(path, "open a special-point column")?;
        if ds.shape()[0] != keep {
            ds.resize(keep)
                .at(path, "truncate a special-point column")?;
        }
    }
    if let Ok(states) = file.group(SPECIAL_POINT_STATES) {
        for name in states
            .member_names()
            .at(path, "list /special_point_states")?
        {
            if name.parse::<usize>().is_ok_and(|k| k >= keep) {
                states
                    .unlink(&name)
                    .at(path, "remove a special point beyond the last state")?;
            }
        }
    }
    set_attr(file, "n_special_points", &(keep as u64)).at(path, "n_special_points")
}

impl RunFile {
    /// The number of special points stored.
    pub fn n_special_points(&self) -> usize {
        special_count(&self.file)
    }

    /// Special point k with its state, anchor, tangent and null vectors.
    pub fn special_point(&self, k: usize) -> crate::io::Result<SpecialPointRecord> {
        let n = self.n_special_points();
        let p = self.path.as_str();
        if k >= n {
            return Err(crate::checks::OutOfRange {
                field: "branch_point",
                value: k.to_string(),
                allowed: match n {
                    0 => "none: the run has no special point",
                    _ => "0 ≤ K < the run's number of special points (vesicle trace --json lists them)",
                },
            }
            .into());
        }
        let what = format!("read special point {k}");
        let table = self
            .columns(SPECIAL_POINTS, false)?
            .into_iter()
            .map(|c| (c.name, c.values.get(k).copied()))
            .collect::<Vec<_>>();
        let column = |name: &str| -> Result<Scalar> {
            table
                .iter()
                .find(|(n, _)| n == name)
                .and_then(|(_, v)| *v)
                .ok_or_else(|| RunFileError::Hdf5 {
                    path: p.into(),
                    what: what.clone(),
                    message: format!("the special-point table lacks `{name}`"),
                })
        };
        let float = |name: &str| column(name).map(Scalar::as_f64);
        let int = |name: &str| -> Result<i64> {
            Ok(match column(name)? {
                Scalar::Int(i) => i,
                Scalar::Float(x) => x as i64,
            })
        };
        let count = |name: &str| -> Result<Option<usize>> { Ok(usize::try_from(int(name)?).ok()) };
        let kind_code = int("kind")?;
        let kind = SpecialPointKind::of_code(kind_code).ok_or_else(|| RunFileError::Hdf5 {
            path: p.into(),
            what: what.clone(),
            message: format!("unknown kind {kind_code}"),
        })?;
        let scalars = SpecialScalars {
            kind,
            step: int("step")? as usize,
            state_before: int("state_before")? as usize,
            vbar: float("vbar")?,
            energy: float("energy")?,
            bending: float("bending")?,
            strain: float("strain")?,
            tension: float("tension")?,
            strain_tension: float("strain_tension").ok(),
            pressure: float("pressure")?,
            n_neg_before: count("n_neg_before")?,
            n_neg_after: count("n_neg_after")?,
            located: int("located")? != 0,
            vbar_error: float("vbar_error")?,
            // ALL[0] is v̄, whose columns every point has.
            parameter: Parameter::ALL[1..].iter().find_map(|&parameter| {
                let mut v = ParameterValue {
                    parameter,
                    value: float(parameter.name()).ok()?,
                    error: 0.0,
                };
                v.error = float(v.error_name()).ok()?;
                Some(v)
            }),
            eigenvalue: (int("eigenvalue_known")? != 0)
                .then(|| float("eigenvalue"))
                .transpose()?,
        };
        let group = self
            .file
            .group(&format!("{SPECIAL_POINT_STATES}/{k:06}"))
            .at(p, &what)?;
        let read = |name: &str| -> Result<Vec<f64>> {
            group
                .dataset(name)
                .and_then(|d| d.read_raw::<f64>())
                .at(p, &what)
        };
        let tangent = read("tangent")?;
        let n = tangent.len();
        let nulls = read("null_vectors")?;
        Ok(SpecialPointRecord {
            scalars,
            state: read_state_core(&group).at(p, &what)?,
            anchor: Anchor {
                x: points(&read("anchor_points")?),
                theta: get_attr(&group, "anchor_theta").at(p, &what)?,
                mean_diagonal: get_attr(&group, "anchor_mean_diagonal").at(p, &what)?,
            },
            tangent_vbar: get_attr(&group, "tangent_vbar").at(p, &what)?,
            tangent,
            null_vectors: nulls.chunks_exact(n.max(1)).map(<[f64]>::to_vec).collect(),
            null_eigenvalues: read("null_eigenvalues")?,
            null_residuals: read("null_residuals")?,
        })
    }
}
