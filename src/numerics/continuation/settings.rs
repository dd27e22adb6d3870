//! Tunables of the continuation engine, with their checks. Lengths (ds, tolerances
//! in arclength) are in the problem's scaled norm ([`super::Scaling`]).

use super::engine::{ContinuationError, Result};

/// Step control and detection.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Settings {
    /// First step length.
    pub ds: f64,
    /// A step that has to be halved below this ends the trace with an error.
    pub ds_min: f64,
    pub ds_max: f64,
    /// The corrector stops when `residual_norm(G) ≤ tolerance`.
    pub tolerance: f64,
    /// ... or when the residual stagnates (does not halve in an iteration) below
    /// `floor_band · tolerance`: the round-off floor of a stiff problem.
    pub floor_band: f64,
    pub max_corrector_iterations: usize,
    /// Corrector iterations the step length is adapted to (the next ds is scaled by
    /// `target / iterations`, within [½, 2]).
    pub target_iterations: usize,
    /// Largest angle (rad, scaled norm) between successive tangents; a step that
    /// turns more is rejected, and the next step aims at half of it.
    pub max_angle: f64,
    /// Largest distance of the corrected point from the predictor, in step lengths:
    /// a longer correction is taken for a jump to another branch and rejected.
    pub max_correction: f64,
    /// Steps of iterative refinement after each block elimination
    /// ([`super::bordered`]).
    pub refinement_steps: usize,
    pub max_steps: usize,
    /// The trace ends at the first state outside `[lambda_min, lambda_max]` that
    /// moves away from the range (or, with `land_on_bounds`, on the bound itself).
    pub lambda_min: f64,
    pub lambda_max: f64,
    /// End a trace that reaches a finite bound exactly on it: the step whose
    /// predictor would pass the bound is shortened to end there and corrected at
    /// fixed λ (engine module doc).
    pub land_on_bounds: bool,
    pub max_arclength: f64,
    pub detect_folds: bool,
    pub detect_branch_points: bool,
    /// Null vectors computed at every special point (at least the size of the
    /// inertia change there): 2 for O(2)-symmetric problems whose pairs of zero
    /// eigenvalues are split slightly by the mesh.
    pub null_space_dimension: usize,
    pub locate: LocateSettings,
    /// Step of the finite differences of G in the algebraic bifurcation equation, in
    /// the scaled norm relative to `max(1, ‖x‖_W)`.
    pub bifurcation_difference_step: f64,
    /// Keep every state's u in [`super::Trace::solutions`] (the vesicle keeps them in
    /// its output file instead).
    pub keep_solutions: bool,
}

/// When a special point counts as located.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LocateSettings {
    /// Branch points: the bracket's λ-width. Folds: the estimated λ error.
    pub lambda_tolerance: f64,
    /// Folds: |dλ/ds| (scaled, dimensionless).
    pub test_tolerance: f64,
    /// Either kind: the bracket's width in scaled arclength.
    pub arclength_tolerance: f64,
    pub max_iterations: usize,
    /// Inverse (subspace) iterations for the null vectors.
    pub null_iterations: usize,
}

impl Default for LocateSettings {
    fn default() -> Self {
        LocateSettings {
            lambda_tolerance: 1e-9,
            test_tolerance: 1e-10,
            arclength_tolerance: 1e-10,
            max_iterations: 60,
            null_iterations: 30,
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            ds: 1e-2,
            ds_min: 1e-8,
            ds_max: 1e-1,
            tolerance: 1e-10,
            floor_band: 10.0,
            max_corrector_iterations: 10,
            target_iterations: 4,
            max_angle: 0.3,
            max_correction: 1.0,
            refinement_steps: 1,
            max_steps: 1000,
            lambda_min: f64::NEG_INFINITY,
            lambda_max: f64::INFINITY,
            land_on_bounds: false,
            max_arclength: f64::INFINITY,
            detect_folds: true,
            detect_branch_points: true,
            null_space_dimension: 1,
            locate: LocateSettings::default(),
            bifurcation_difference_step: 1e-4,
            keep_solutions: false,
        }
    }
}

fn parameter(
    field: &'static str,
    value: impl ToString,
    allowed: &'static str,
) -> ContinuationError {
    ContinuationError::Setting {
        field,
        value: value.to_string(),
        allowed,
    }
}

fn positive(field: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(parameter(field, value, "finite and > 0"))
    }
}

impl Settings {
    /// Every field in its allowed range, named in the error otherwise.
    pub fn check(&self) -> Result<()> {
        positive("continuation.ds_min", self.ds_min)?;
        positive("continuation.ds_max", self.ds_max)?;
        if !(self.ds >= self.ds_min && self.ds <= self.ds_max) {
            return Err(parameter(
                "continuation.ds",
                self.ds,
                "ds_min ≤ ds ≤ ds_max",
            ));
        }
        positive("continuation.tolerance", self.tolerance)?;
        if !(self.floor_band.is_finite() && self.floor_band >= 1.0) {
            return Err(parameter(
                "continuation.floor_band",
                self.floor_band,
                "finite and ≥ 1",
            ));
        }
        positive("continuation.max_correction", self.max_correction)?;
        positive(
            "continuation.bifurcation_difference_step",
            self.bifurcation_difference_step,
        )?;
        if !(self.max_angle > 0.0 && self.max_angle <= std::f64::consts::FRAC_PI_2) {
            return Err(parameter(
                "continuation.max_angle",
                self.max_angle,
                "0 < max_angle ≤ π/2",
            ));
        }
        if self.max_corrector_iterations == 0 {
            return Err(parameter("continuation.max_corrector_iterations", 0, "≥ 1"));
        }
        if self.target_iterations == 0 {
            return Err(parameter("continuation.target_iterations", 0, "≥ 1"));
        }
        if self.lambda_min.is_nan()
            || self.lambda_max.is_nan()
            || self.lambda_min >= self.lambda_max
        {
            return Err(parameter(
                "continuation.lambda_min",
                self.lambda_min,
                "lambda_min < lambda_max",
            ));
        }
        if self.max_arclength.is_nan() || self.max_arclength <= 0.0 {
            return Err(parameter(
                "continuation.max_arclength",
                self.max_arclength,
                "> 0",
            ));
        }
        positive(
            "continuation.locate.lambda_tolerance",
            self.locate.lambda_tolerance,
        )?;
        positive(
            "continuation.locate.test_tolerance",
            self.locate.test_tolerance,
        )?;
        positive(
            "continuation.locate.arclength_tolerance",
            self.locate.arclength_tolerance,
        )?;
        if self.locate.null_iterations == 0 {
            return Err(parameter("continuation.locate.null_iterations", 0, "≥ 1"));
        }
        Ok(())
    }
}
