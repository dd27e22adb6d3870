//! The model's scalar parameters that a trace may follow a branch in
//! ([`crate::solve::trace`]): the reduced volume v̄ (a constraint target) and the
//! material groups t̄, β, ν and c̄0 of [`super::Parameters`], each with its allowed
//! range and whether it may be continued in its logarithm (only the positive ones
//! whose range spans decades, t̄ and β).
//!
//! The material groups enter the energy through the [`Moduli`] the integrands read
//! at every quadrature point: `B_s = β` (bending of the solid), `Y = β/(t̄R)²`
//! (stretching of the solid), ν, and `c0 = c̄0/R` (fluid and solid alike).
//! [`super::Vesicle::set_parameter`] changes one of them in place, so a trace
//! rebuilds nothing (mesh, surfaces, solid reference metrics, Hessian pattern and
//! symbolic factorization stay) but four numbers.

use crate::checks::{check_open_range, OutOfRange};
use std::sync::atomic::{AtomicU64, Ordering};

/// A scalar parameter of the model (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// v̄ = V/(4πR³/3), the volume target.
    Vbar,
    /// t̄ = sqrt(B_s/Y)/R.
    Tbar,
    /// β = B_s/B_f.
    Beta,
    /// ν, the solid's Poisson ratio.
    Poisson,
    /// c̄0 = c0 R.
    SpontaneousCurvature,
}

impl Parameter {
    pub const ALL: [Parameter; 5] = [
        Parameter::Vbar,
        Parameter::Tbar,
        Parameter::Beta,
        Parameter::Poisson,
        Parameter::SpontaneousCurvature,
    ];

    /// Its name in [`super::Parameters`], run files (the branch column) and scenes.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::Vbar => "vbar",
            Parameter::Tbar => "tbar",
            Parameter::Beta => "beta",
            Parameter::Poisson => "poisson",
            Parameter::SpontaneousCurvature => "spontaneous_curvature",
        }
    }

    /// Its name on the command line (`vesicle trace --parameter`).
    pub fn cli_name(self) -> &'static str {
        match self {
            Parameter::Poisson => "nu",
            Parameter::SpontaneousCurvature => "spontaneous-curvature",
            p => p.name(),
        }
    }

    /// The names accepted by [`std::str::FromStr`].
    pub const CHOICES: &'static str = "vbar, tbar, beta, nu (or poisson), spontaneous-curvature";

    /// Whether it may be continued in ln(p): positive, with a range of decades.
    pub fn may_be_logarithmic(self) -> bool {
        matches!(self, Parameter::Tbar | Parameter::Beta)
    }

    /// Whether it is a property of the solid (a pure fluid has none).
    pub fn needs_solid(self) -> bool {
        matches!(self, Parameter::Tbar | Parameter::Beta | Parameter::Poisson)
    }

    /// The allowed range as text (v̄'s widest; see [`super::check_reduced_volume`]).
    pub fn allowed(self) -> &'static str {
        match self {
            Parameter::Vbar => "(0, 1] for a pure fluid, (0, 1.1] with a solid",
            Parameter::Tbar => "(0, 10]",
            Parameter::Beta => "(0, 1e4)",
            Parameter::Poisson => "(-1, 1)",
            Parameter::SpontaneousCurvature => "any finite number",
        }
    }

    /// The open bounds of the range (the upper one included for t̄ and v̄ by a
    /// rounding margin).
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Parameter::Vbar => (0.0, super::VBAR_MAX_SOLID * (1.0 + f64::EPSILON)),
            Parameter::Tbar => (0.0, 10.0 + f64::EPSILON),
            Parameter::Beta => (0.0, 1e4),
            Parameter::Poisson => (-1.0, 1.0),
            Parameter::SpontaneousCurvature => (f64::NEG_INFINITY, f64::INFINITY),
        }
    }

    /// Checks a value of this parameter against its range, naming `field` in the
    /// error (v̄'s widest range; the vesicle's own is [`super::check_reduced_volume`]).
    pub fn check(self, field: &'static str, value: f64) -> Result<f64, OutOfRange> {
        let (lo, hi) = self.bounds();
        check_open_range(field, value, lo, hi, self.allowed())
    }

    /// Its value in `p` (`None` for v̄, which is no material parameter).
    pub fn of(self, p: &super::Parameters) -> Option<f64> {
        match self {
            Parameter::Vbar => None,
            Parameter::Tbar => Some(p.tbar),
            Parameter::Beta => Some(p.beta),
            Parameter::Poisson => Some(p.poisson),
            Parameter::SpontaneousCurvature => Some(p.spontaneous_curvature),
        }
    }

    /// `p` with this parameter set to `value` (nothing for v̄).
    pub fn set(self, p: &mut super::Parameters, value: f64) {
        match self {
            Parameter::Vbar => {}
            Parameter::Tbar => p.tbar = value,
            Parameter::Beta => p.beta = value,
            Parameter::Poisson => p.poisson = value,
            Parameter::SpontaneousCurvature => p.spontaneous_curvature = value,
        }
    }
}

impl std::fmt::Display for Parameter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.cli_name())
    }
}

impl std::str::FromStr for Parameter {
    type Err = super::ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "poisson" => return Ok(Parameter::Poisson),
            "spontaneous_curvature" => return Ok(Parameter::SpontaneousCurvature),
            _ => {}
        }
        Parameter::ALL
            .into_iter()
            .find(|p| p.cli_name() == s)
            .ok_or_else(|| super::ModelError::Choice {
                field: "parameter",
                value: s.to_string(),
                allowed: Parameter::CHOICES,
            })
    }
}

/// An `f64` read and written through `&self` (the bits in an [`AtomicU64`]): a relaxed
/// load is a plain load, cheap enough for every quadrature point.
#[derive(Debug, Default)]
struct SharedF64(AtomicU64);

impl SharedF64 {
    fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
    fn set(&self, x: f64) {
        self.0.store(x.to_bits(), Ordering::Relaxed)
    }
}

/// The moduli of the energy in mesh units (`B_f = 1`), shared by the vesicle and its
/// integrands, and changed only by [`super::Vesicle::set_parameter`] (never during an
/// assembly: the solver assembles and changes parameters on one thread).
#[derive(Debug, Default)]
pub struct Moduli {
    bending_solid: SharedF64,
    young: SharedF64,
    poisson: SharedF64,
    spontaneous_curvature: SharedF64,
}

/// One value of every modulus.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModuliValues {
    /// B_s = β B_f.
    pub bending_solid: f64,
    /// Y = B_s/(t̄R)² (0 for a pure fluid).
    pub young: f64,
    pub poisson: f64,
    /// c0 = c̄0/R.
    pub spontaneous_curvature: f64,
}

impl ModuliValues {
    /// The moduli of `p` for a vesicle of reduced units `reduced`, with or without a solid.
    pub fn of(p: &super::Parameters, reduced: &super::Reduced, has_solid: bool) -> Self {
        ModuliValues {
            bending_solid: p.beta,
            young: if has_solid {
                reduced.young_modulus(p.beta, p.tbar)
            } else {
                0.0
            },
            poisson: p.poisson,
            spontaneous_curvature: p.spontaneous_curvature / reduced.radius,
        }
    }
}

impl Moduli {
    pub fn new(values: ModuliValues) -> Self {
        let m = Moduli::default();
        m.set(values);
        m
    }

    pub fn get(&self) -> ModuliValues {
        ModuliValues {
            bending_solid: self.bending_solid.get(),
            young: self.young.get(),
            poisson: self.poisson.get(),
            spontaneous_curvature: self.spontaneous_curvature.get(),
        }
    }

    pub fn set(&self, v: ModuliValues) {
        self.bending_solid.set(v.bending_solid);
        self.young.set(v.young);
        self.poisson.set(v.poisson);
        self.spontaneous_curvature.set(v.spontaneous_curvature);
    }

    pub fn bending_solid(&self) -> f64 {
        self.bending_solid.get()
    }

    pub fn spontaneous_curvature(&self) -> f64 {
        self.spontaneous_curvature.get()
    }

    pub fn young(&self) -> f64 {
        self.young.get()
    }

    pub fn poisson(&self) -> f64 {
        self.poisson.get()
    }
}
