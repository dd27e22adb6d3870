//! Crumples: localized regions of strong Gaussian curvature at the solid's rim.
//!
//! The paper's crumples are inverted half-crumples at the boundary, patches of the
//! sheet where K ≠ 0 in an otherwise nearly isometric (K ≈ 0) bend. They are counted
//! on the material circle r = [`CRUMPLE_RADIUS`] W (inside the rim by about one
//! element at level 4, so every sample is a solid point): the N samples with
//! |K| W² > [`CRUMPLE_K`] form circular runs, and every run narrower than
//! [`CRUMPLE_MAX_WIDTH`] is one crumple. Justification of the thresholds:
//! - K W² = 5: a spherical cap of geodesic radius W has K W² = (W/R_cap)² = θ², θ its
//!   polar half-angle; even a hemispherical cap (θ = π/2) has π²/4 ≈ 2.5, so no
//!   smooth cap the solid can form reaches twice that, while isometric bends (rolls,
//!   folds) have K ≈ 0. Anything above it is curvature concentrated on a length
//!   below W/√5 ≈ 0.45W.
//! - width < π: a run around half the circle or more is not localized (it is the
//!   curvature of the whole rim, e.g. of a strongly curved cap).
//!
//! Measured max |K|W² on the ring (tests/analysis.rs, `vesicle analyze` of the
//! level-3 composite): flat disc 0, roll 0.06, imposed cap 0.26 (its (W/R_cap)² =
//! 0.25), imposed wrinkles 0.16, solved composite cap 0.50; all a decade or more
//! below. Calibration against the traced gallery is pending.

use super::material::MaterialMap;
use super::AnalysisError;
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Material radius r/W of the ring the crumples are counted on.
pub const CRUMPLE_RADIUS: f64 = 0.9;
/// |K| W² above which a ring sample belongs to a crumple.
pub const CRUMPLE_K: f64 = 5.0;
/// The widest run (azimuth) that still counts as one localized crumple.
pub const CRUMPLE_MAX_WIDTH: f64 = PI;

/// The crumple count and the ring it was read from.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Crumples {
    pub count: usize,
    /// max |K| W² on the ring.
    pub max_k: f64,
    /// K W² at φ_k = 2πk/N on the ring.
    pub ring_k: Vec<f64>,
}

/// Counts crumples of the state with control points `x` on `n` ring samples.
pub fn crumples(
    map: &MaterialMap,
    x: &[Vector3<f64>],
    n: usize,
) -> Result<Crumples, AnalysisError> {
    let w2 = map.frame.radius.powi(2);
    let ring_k: Vec<f64> = map
        .circle(CRUMPLE_RADIUS * map.frame.radius, n, x)?
        .iter()
        .map(|p| p.gaussian_curvature * w2)
        .collect();
    let above: Vec<bool> = ring_k.iter().map(|k| k.abs() > CRUMPLE_K).collect();
    let width = 2.0 * PI / n as f64;
    let count = circular_runs(&above)
        .into_iter()
        .filter(|&len| (len as f64) * width < CRUMPLE_MAX_WIDTH)
        .count();
    Ok(Crumples {
        count,
        max_k: ring_k.iter().fold(0.0, |m, k| m.max(k.abs())),
        ring_k,
    })
}

/// Lengths of the runs of `true` in a circular sequence (a run may wrap around).
pub fn circular_runs(mask: &[bool]) -> Vec<usize> {
    let n = mask.len();
    let Some(start) = (0..n).find(|&i| !mask[i]) else {
        return if n == 0 { Vec::new() } else { vec![n] };
    };
    let mut runs = Vec::new();
    let mut len = 0;
    for k in 1..=n {
        if mask[(start + k) % n] {
            len += 1;
        } else if len > 0 {
            runs.push(len);
            len = 0;
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::circular_runs;

    #[test]
    fn runs_wrap_around_the_circle() {
        let m = [true, false, true, true, false, false, true];
        assert_eq!(circular_runs(&m), vec![2, 2]);
        assert_eq!(circular_runs(&[true; 4]), vec![4]);
        assert!(circular_runs(&[false; 4]).is_empty());
    }
}
