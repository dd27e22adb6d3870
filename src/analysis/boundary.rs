//! The curvature profile just outside the solid, on the fluid side of its boundary,
//! against the boundary's material azimuth, and its peaks.
//!
//! The fluid is not Lagrangian, so it has no material points to follow; the solid's
//! boundary is, and every point of it is a point of the control mesh's boundary edges
//! (between a solid and a fluid face). The profile is therefore sampled in the fluid
//! faces along those edges: at the edge parameters t = 1/6, 1/2, 5/6 moved a fraction
//! [`FLUID_OFFSET`] of the way towards the face's opposite corner (barycentric
//! λ = (1 − δ)((1 − t) e_i + t e_j) + δ e_k), i.e. about a tenth of an element into the
//! fluid: close enough to see the boundary, far enough to be on the fluid's side of
//! the curvature jump that the bending-modulus and strain contrast can put there.
//! Each sample's azimuth is that of the edge point (δ = 0) on the reference, φ about
//! the reference axis ([`super::frame::MaterialFrame`]).
//!
//! The profile value is the largest principal curvature magnitude
//! κ = |H| + sqrt(max(H² − K, 0)) (times R): a fold's virtual singularity is a point of
//! concentrated bending at the rim, seen by κ whatever the sign of K.
//!
//! A *peak* is a sample that is the largest within ±[`PEAK_WINDOW`] of azimuth and
//! exceeds [`PEAK_RATIO`] times the profile's median. The window, π/8, separates the
//! up-to-six singularities of a hexagonal fold (60° apart) and merges the samples of
//! one. The ratio, 2, asks for a localized excess: a smooth roll or cap modulates the
//! rim curvature by its cos 2φ anisotropy, far less than twofold, whereas a virtual
//! singularity's curvature grows without bound as t̄ → 0 (paper, appendix B).
//! Measured highest window maximum / median (tests/analysis.rs and
//! `vesicle analyze` on the level-3 composite of meshes/scenes/composite.toml): roll
//! 1.30, flat disc 1.22, imposed wrinkles 1.41, solved composite cap 1.33, and 1.66
//! for the imposed cap, whose fluid control net has a crease where the mapped
//! points meet the unmapped sphere: the closest call, 17% below the threshold.
//! Calibration against the traced gallery is pending (module doc of
//! [`super::classify`]).

use super::frame::MaterialFrame;
use super::AnalysisError;
use crate::geometry::{Jet, SurfacePoint};
use crate::model::Vesicle;
use crate::subdivision::patch;
use nalgebra::Vector3;
use std::collections::HashMap;
use std::f64::consts::PI;

/// Fraction of the way from a boundary edge to the fluid face's opposite corner.
pub const FLUID_OFFSET: f64 = 0.1;
/// Edge parameters of the samples of one boundary edge.
const EDGE_PARAMETERS: [f64; 3] = [1.0 / 6.0, 0.5, 5.0 / 6.0];
/// Half-width of the azimuth window of a peak.
pub const PEAK_WINDOW: f64 = PI / 8.0;
/// A peak exceeds the profile's median by this factor.
pub const PEAK_RATIO: f64 = 2.0;

/// One sample of the profile.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RimSample {
    /// Material azimuth φ (radians, in (−π, π]).
    pub phi: f64,
    /// κR, the largest principal curvature magnitude.
    pub kappa: f64,
    /// HR.
    pub h: f64,
    /// KR².
    pub k: f64,
}

/// A peak of the profile.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Peak {
    pub phi: f64,
    pub kappa: f64,
    /// κ / median κ.
    pub ratio: f64,
}

/// The fluid-side rim profile and its peaks (module doc).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RimProfile {
    /// Samples sorted by azimuth.
    pub samples: Vec<RimSample>,
    pub median_kappa: f64,
    pub peaks: Vec<Peak>,
    /// κ/median of the highest window maximum that is not a peak (1 if none): how
    /// close the profile came to one more peak.
    pub highest_non_peak_ratio: f64,
}

/// The profile of the state with control points `x`.
pub fn rim_profile(
    vesicle: &Vesicle,
    frame: &MaterialFrame,
    x: &[Vector3<f64>],
) -> Result<RimProfile, AnalysisError> {
    let solid = vesicle.solid.as_ref().ok_or(AnalysisError::NoSolidDomain)?;
    let mesh = &vesicle.mesh;
    let faces = &mesh.faces;
    let owner: HashMap<(u32, u32), usize> = faces
        .iter()
        .enumerate()
        .flat_map(|(f, &[a, b, c])| [((a, b), f), ((b, c), f), ((c, a), f)])
        .collect();
    let radius = vesicle.reduced.radius;
    let mut samples = Vec::new();
    for (f, face) in faces.iter().enumerate() {
        if solid.is_solid[f] {
            continue;
        }
        let ctrl = vesicle.surface.control_points(f);
        for (i, j, k) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
            let twin = owner.get(&(face[j], face[i]));
            if !twin.is_some_and(|&g| solid.is_solid[g]) {
                continue;
            }
            for t in EDGE_PARAMETERS {
                let at = |delta: f64| {
                    let mut lambda = [0.0; 3];
                    lambda[i] = (1.0 - delta) * (1.0 - t);
                    lambda[j] = (1.0 - delta) * t;
                    lambda[k] = delta;
                    let basis =
                        patch::evaluate(mesh.topology(), *face, ctrl, lambda[1], lambda[2])?;
                    let jet = |p: &[Vector3<f64>]| Jet::from_basis(&basis, |c| p[ctrl[c] as usize]);
                    Ok::<_, AnalysisError>((jet(x), jet(&mesh.vertices)))
                };
                let (current, _) = at(FLUID_OFFSET)?;
                let (_, rest) = at(0.0)?;
                let p = SurfacePoint::from_jet(&current)?;
                let (h, kg) = (p.mean_curvature, p.gaussian_curvature);
                samples.push(RimSample {
                    phi: frame.azimuth(rest.vec(0)),
                    kappa: (h.abs() + (h * h - kg).max(0.0).sqrt()) * radius,
                    h: h * radius,
                    k: kg * radius * radius,
                });
            }
        }
    }
    if samples.is_empty() {
        return Err(AnalysisError::NoSolidDomain);
    }
    samples.sort_by(|a, b| a.phi.total_cmp(&b.phi));
    Ok(find_peaks(samples))
}

/// Peaks of a profile sorted by azimuth (module doc).
fn find_peaks(samples: Vec<RimSample>) -> RimProfile {
    let mut sorted: Vec<f64> = samples.iter().map(|s| s.kappa).collect();
    sorted.sort_by(f64::total_cmp);
    let median_kappa = sorted[sorted.len() / 2];
    let gap = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(2.0 * PI);
        d.min(2.0 * PI - d)
    };
    let mut peaks = Vec::new();
    let mut highest_non_peak_ratio: f64 = 1.0;
    for (i, s) in samples.iter().enumerate() {
        // The window maximum, ties to the first sample, so one plateau gives one peak.
        let is_max = samples.iter().enumerate().all(|(k, o)| {
            gap(o.phi, s.phi) > PEAK_WINDOW || o.kappa < s.kappa || (o.kappa == s.kappa && k >= i)
        });
        if !is_max {
            continue;
        }
        let ratio = if median_kappa > 0.0 {
            s.kappa / median_kappa
        } else {
            1.0
        };
        if ratio >= PEAK_RATIO {
            peaks.push(Peak {
                phi: s.phi,
                kappa: s.kappa,
                ratio,
            });
        } else {
            highest_non_peak_ratio = highest_non_peak_ratio.max(ratio);
        }
    }
    RimProfile {
        samples,
        median_kappa,
        peaks,
        highest_non_peak_ratio,
    }
}
