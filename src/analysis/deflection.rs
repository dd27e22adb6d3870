//! Normal deflection of the solid on material circles, its angular spectrum, and the
//! wrinkle features derived from it: amplitude and slope profiles, the wrinkle zone
//! L/W and the wrinkle number m.
//!
//! On the material circle of reference radius r (module [`super::material`]) the
//! deformed surface is sampled at N = 4M azimuths, and its normal deflection relative
//! to the deformed solid's axis is w(φ) = (x(r, φ) − c)·n̂ ([`super::frame`]). Its mode
//! m = 0 is the axisymmetric fit (the circle's mean height; a spherical cap, a flat
//! disc or any surface of revolution about n̂ has nothing else); m = 1 is a tilt of
//! the circle, m = 2 its ellipticity (the saddle or trough of a roll or a fold), and
//! the modes m ≥ [`WRINKLE_MIN_MODE`] = 3 are what wrinkles are made of. From the
//! amplitudes a_m(r) ([`super::fourier`]):
//!
//! - wrinkle amplitude a(r) = sqrt(Σ_{m≥3} a_m²/2), the RMS of the m ≥ 3 part of w;
//! - wrinkle slope s(r) = sqrt(Σ_{m≥3} (m a_m / r)²/2), the RMS of its azimuthal
//!   slope ∂w/(r∂φ). The zone is decided on the slope, not the amplitude: a wrinkle is
//!   the slope it puts into the sheet (the excess arc length it absorbs is s²/2 of the
//!   circumference), and a slope threshold is dimensionless and independent of how
//!   fine the wrinkles are. [`WRINKLE_SLOPE`] = 0.05 (3°, an excess length of 0.13%).
//!   A cylindrical roll of radius ρ has only the even harmonics of its height
//!   −(r cos φ)²/2ρ + (r cos φ)⁴/24ρ³ − …, whose m = 4 part a₄ = r⁴/192ρ³ gives
//!   s = r³/(48√2 ρ³): 0.0044 at r = W for the roll of tests/analysis.rs (ρ = 1.5W;
//!   measured max s = 0.0046), 0.035 for the tightest roll the solid can make
//!   (ρ = 0.75W, turning angle 2.7 rad), still below, and its dominant mode 4 fails
//!   the classifier's ⟨m⟩ test anyway. An imposed wrinkle of amplitude 0.01W and
//!   m = 12 at r = 0.8W has s = 0.11, twice above (tests/analysis.rs imposes 0.02W and
//!   measures max s = 0.17 after the Loop limit's smoothing);
//! - non-axisymmetry t(r) = sqrt(Σ_{m≥2} a_m²/2)/r, the RMS of the non-axisymmetric,
//!   untilted part of w as a slope (used to tell a cap from everything else);
//! - wrinkle zone: the contiguous run of radii with s(r) ≥ [`WRINKLE_SLOPE`] that
//!   contains the outermost such radius, its ends interpolated linearly between the
//!   sampled radii (an end at the outermost radius is taken to be W); L = its length,
//!   reported as L/W (0 when no radius is above the threshold);
//! - wrinkle number m(r) = the dominant mode, argmax_{m≥3} a_m(r); its average ⟨m⟩
//!   over the radii of the zone within [0.5W, W] (absent when that set is empty), and
//!   the *concentration* q(r) = (a²_{m−1} + a²_m + a²_{m+1}) / Σ_{m≥3} a², the fraction
//!   of the wrinkle power in the dominant mode and its neighbours, averaged over the
//!   same radii: periodic wrinkles have q near 1, a localized crumple spreads its
//!   power over many modes.
//!
//! Radii: r_j = (j + ½) W / [`N_RADII`] (the centre, where φ means nothing, and the
//! rim, which the mesh resolves only up to its wiggle, are left out); the resolution
//! of L/W is 1/[`N_RADII`] ≈ 0.04, finer than the element size (about W/12 at level 4).

use super::fourier::{amplitudes, rms_from};
use super::frame::DeformedFrame;
use super::material::MaterialMap;
use super::AnalysisError;
use nalgebra::Vector3;

/// Sampled radii across the solid.
pub const N_RADII: usize = 24;
/// The lowest wrinkle mode (m = 1 is a tilt, m = 2 the roll's or fold's ellipticity).
pub const WRINKLE_MIN_MODE: usize = 3;
/// Wrinkle-slope threshold of the wrinkle zone (module doc).
pub const WRINKLE_SLOPE: f64 = 0.05;
/// Azimuthal samples per resolved mode (N = 4M).
pub const SAMPLES_PER_MODE: usize = 4;

/// The deflection features at one radius.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RadialSample {
    /// r/W.
    pub r: f64,
    /// a(r)/W: RMS of the m ≥ 3 deflection.
    pub amplitude: f64,
    /// s(r): RMS wrinkle slope.
    pub slope: f64,
    /// t(r): non-axisymmetric (m ≥ 2) deflection as a slope.
    pub nonaxisymmetry: f64,
    /// m(r): dominant mode ≥ 3.
    pub mode: usize,
    /// q(r): share of the m ≥ 3 power in modes m(r) − 1 ..= m(r) + 1.
    pub concentration: f64,
}

/// Deflection spectra and wrinkle features of one state (module doc).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Deflection {
    /// The highest mode M of the spectra.
    pub max_mode: usize,
    pub profile: Vec<RadialSample>,
    /// a_m(r)/W for m = 0..=M, one row per radius of `profile`.
    pub spectra: Vec<Vec<f64>>,
    /// L/W of the wrinkle zone (0 without one).
    pub wrinkle_length: f64,
    /// The zone's inner radius r_in/W (absent without a zone).
    pub wrinkle_onset: Option<f64>,
    /// ⟨m⟩ over the zone within [0.5W, W].
    pub wrinkle_number: Option<f64>,
    /// ⟨q⟩ over the same radii.
    pub concentration: Option<f64>,
    /// max_r s(r).
    pub max_slope: f64,
    /// max_r t(r).
    pub max_nonaxisymmetry: f64,
}

/// The highest mode resolved for a solid with `n_boundary` boundary control vertices:
/// about as many modes as boundary vertices (Nyquist of the refined boundary), and at
/// least 32, rounded up to a multiple of 8.
pub fn max_mode_for(n_boundary: usize) -> usize {
    n_boundary.max(32).div_ceil(8) * 8
}

/// The spectra on [`N_RADII`] circles of the solid of control points `x`.
pub fn deflection(
    map: &MaterialMap,
    frame: &DeformedFrame,
    x: &[Vector3<f64>],
    max_mode: usize,
) -> Result<Deflection, AnalysisError> {
    let w_ref = map.frame.radius;
    let n_phi = SAMPLES_PER_MODE * max_mode;
    let mut profile = Vec::with_capacity(N_RADII);
    let mut spectra = Vec::with_capacity(N_RADII);
    for j in 0..N_RADII {
        let rho = (j as f64 + 0.5) / N_RADII as f64;
        let r = rho * w_ref;
        let heights: Vec<f64> = map
            .circle(r, n_phi, x)?
            .iter()
            .map(|p| frame.deflection(p.position))
            .collect();
        let a = amplitudes(&heights, max_mode);
        let power = |m: usize| a.get(m).map_or(0.0, |x| x * x);
        let wrinkle_power: f64 = (WRINKLE_MIN_MODE..=max_mode).map(power).sum();
        let mode = (WRINKLE_MIN_MODE..=max_mode)
            .max_by(|&i, &k| a[i].total_cmp(&a[k]))
            .unwrap_or(WRINKLE_MIN_MODE);
        let slope = ((WRINKLE_MIN_MODE..=max_mode)
            .map(|m| (m as f64 * a[m] / r).powi(2))
            .sum::<f64>()
            / 2.0)
            .sqrt();
        let below = if mode > WRINKLE_MIN_MODE {
            power(mode - 1)
        } else {
            0.0
        };
        let concentration = if wrinkle_power > 0.0 {
            (below + power(mode) + power(mode + 1)) / wrinkle_power
        } else {
            0.0
        };
        profile.push(RadialSample {
            r: rho,
            amplitude: rms_from(&a, WRINKLE_MIN_MODE) / w_ref,
            slope,
            nonaxisymmetry: rms_from(&a, 2) / r,
            mode,
            concentration,
        });
        spectra.push(a.iter().map(|x| x / w_ref).collect());
    }
    let zone = wrinkle_zone(&profile);
    let in_average: Vec<&RadialSample> = match zone {
        Some((r_in, r_out)) => profile
            .iter()
            .filter(|s| s.r >= 0.5 && s.r >= r_in && s.r <= r_out)
            .collect(),
        None => Vec::new(),
    };
    let mean = |f: &dyn Fn(&RadialSample) -> f64| {
        (!in_average.is_empty())
            .then(|| in_average.iter().map(|s| f(s)).sum::<f64>() / in_average.len() as f64)
    };
    let max_of = |f: &dyn Fn(&RadialSample) -> f64| profile.iter().map(f).fold(0.0, f64::max);
    Ok(Deflection {
        max_mode,
        wrinkle_length: zone.map_or(0.0, |(a, b)| b - a),
        wrinkle_onset: zone.map(|(a, _)| a),
        wrinkle_number: mean(&|s| s.mode as f64),
        concentration: mean(&|s| s.concentration),
        max_slope: max_of(&|s| s.slope),
        max_nonaxisymmetry: max_of(&|s| s.nonaxisymmetry),
        profile,
        spectra,
    })
}

/// (r_in, r_out)/W of the wrinkle zone (module doc), `None` without one.
fn wrinkle_zone(profile: &[RadialSample]) -> Option<(f64, f64)> {
    let above = |i: usize| profile[i].slope >= WRINKLE_SLOPE;
    let last = (0..profile.len()).rev().find(|&i| above(i))?;
    let first = (0..=last).rev().take_while(|&i| above(i)).last()?;
    // Where the slope crosses the threshold between samples i (below) and k (above).
    let crossing = |i: usize, k: usize| {
        let (a, b) = (&profile[i], &profile[k]);
        a.r + (WRINKLE_SLOPE - a.slope) / (b.slope - a.slope) * (b.r - a.r)
    };
    let r_in = if first == 0 {
        0.0
    } else {
        crossing(first - 1, first)
    };
    let r_out = if last + 1 == profile.len() {
        1.0
    } else {
        crossing(last + 1, last)
    };
    Some((r_in, r_out))
}
