//! The shape class of a solid: roll, edge-fold, polygonal-fold, crumple, wrinkle or
//! cap (paper, appendix B), by a decision tree on the features of this module's
//! siblings, with the margin of every decision.
//!
//! The tree, in the order the tests are made (each threshold is a named constant; the
//! justifications are in the feature modules, the structure is argued here):
//!
//! ```text
//! 1. wrinkle zone?      max_r s(r) ≥ WRINKLE_SLOPE (0.05)              [deflection]
//!    and fine?          ⟨m⟩ ≥ WRINKLE_MIN_NUMBER (8)
//!    and periodic?      ⟨q⟩ ≥ PERIODIC_CONCENTRATION (0.5)            → wrinkle
//! 2. crumples?          count ≥ 1 (|K|W² > CRUMPLE_K = 5 on r = 0.9W,
//!                       runs narrower than π)
//!    and low strain?    E_strain/E < STRETCHED_STRAIN_FRACTION (1/2)   → crumple
//! 3. axisymmetric?      max_r t(r) < AXISYMMETRY_SLOPE (0.02)
//!    and no rim peak?   rim peaks = 0 (PEAK_RATIO = 2)                 → cap
//! 4. stretched?         E_strain/E ≥ STRETCHED_STRAIN_FRACTION (1/2)
//!                       and rim peaks ≥ 3                              → wrinkle
//!                       otherwise                                      → cap
//! 5. rim peaks          ≥ 3                                            → polygonal-fold
//!                       1 or 2                                         → edge-fold
//!                       0                                              → roll
//! ```
//!
//! Why this order: wrinkles first, because a wrinkled annulus also has strong,
//! alternating K at the rim (2m runs above the crumple threshold) and a rim curvature
//! modulated m times; a crumple next, because its K is what the isometric classes
//! lack; a cap (which includes the flat disc, a cap of infinite radius) is what is
//! left when the deflection has no non-axisymmetric part; the three nearly isometric
//! bends are then told apart by their rim: a roll bends the sheet smoothly with
//! parallel generators (no rim singularity), an edge-fold focuses the bend into two
//! opposite virtual singularities, a polygonal fold into the 4 or 6 corners of its
//! skeleton.
//!
//! - STRETCHED_STRAIN_FRACTION = 1/2: rolls and folds are nearly isometric, their
//!   energy is bending (the paper's Fig. 4B: E_strain ≪ E_bend up to the crumples);
//!   where E_strain overtakes E_bend the solid is stretched and cannot be a roll or a
//!   fold, whatever its rim. The paper's own tree sends stretched, non-developable
//!   states to "wrinkle" when the rim carries waves (its boundary peak count) and to
//!   "cap" otherwise; test 4 does the same. Its crumple is "sharp, localized
//!   deformation but low global strain", hence the strain condition of test 2 (the
//!   same fraction). Added after the level-4 inflation at Φ = 0.15, t̄ = 1e-3
//!   (validation/GALLERY.md): without it the fading wrinkles at γ̃ = 0.10–0.25, with
//!   E_strain/E = 0.94–0.99, L/W shrinking from 0.25 to 0.04 along the law and
//!   ⟨q⟩ < 0.5, were called crumples, after wrinkles and before the cap, where the
//!   paper has only wrinkles; the crumples its test 2 finds there are the strong,
//!   alternating K of the rim wrinkles. Added after the level-4 inflations of
//!   the inflation study of `vesicle validate` (Φ = 0.08, t̄ = 1e-3), whose fading wrinkles at
//!   γ̃ = 0.13–0.19 (E_strain/E = 0.83–0.90, ⟨m⟩ = 10, ⟨q⟩ = 0.35–0.48 below the
//!   periodicity threshold: the icosphere's five-fold pole puts power into m = 5, 15)
//!   fell through to the rim count and were called polygonal folds; the folds of the
//!   same inflation have E_strain/E ≤ 0.17.
//! - WRINKLE_MIN_NUMBER = 8: a polygonal fold's skeleton is square or hexagonal, so its
//!   deflection is dominated by m ≤ 6; 8 leaves a margin of two modes. The paper's
//!   wrinkles have m/√Φ ≳ 50, i.e. m ≳ 20 at Φ = 0.15.
//! - PERIODIC_CONCENTRATION = 0.5: a pure cosine has q = 1; a bump of angular width δφ
//!   spreads its power over ~2π/δφ modes, so a crumple (δφ ≲ π/4) has q ≲ 3/8.
//! - AXISYMMETRY_SLOPE = 0.02: a cylindrical bend of radius ρ has an m = 2 deflection
//!   a₂ = r²/4ρ, so t(W) = W/(4√2ρ) = Θ/(8√2) with Θ = 2W/ρ its turning angle (the
//!   roll of tests/analysis.rs: Θ = 1.33, t = 0.118 predicted, 0.111 measured at
//!   r = 0.98W); t < 0.02 allows an anisotropic turn of at most 0.23 rad (13°) across
//!   the whole solid. The imposed cap measured t = 1e-4, the solved level-3 composite
//!   cap (v̄ = 0.95) 8e-4, its m = 5 being the icosphere's five-fold pole.
//!
//! The *margin* of a decision is the relative distance of its deciding feature from
//! its threshold, |value/threshold − 1| (for a count, of the continuous feature behind
//! it: the weakest counted or the strongest uncounted peak ratio, the largest |K|W²);
//! the class's margin is the smallest along its path (conservative: a test that
//! passed before a failing one of the same conjunction counts too): 0.1 means a 10%
//! change of one feature could change the class.
//!
//! **Calibration is pending**: the thresholds come from the definitions and from the
//! synthetic surfaces of tests/analysis.rs (imposed wrinkles, a roll, a cap), not yet
//! from the traced gallery of pattern states; once that exists, each threshold should
//! be checked against it (and the margins show which states are borderline).

use super::boundary::{RimProfile, PEAK_RATIO};
use super::crumples::{Crumples, CRUMPLE_K};
use super::deflection::{Deflection, WRINKLE_SLOPE};

/// The lowest ⟨m⟩ of a wrinkle pattern (module doc).
pub const WRINKLE_MIN_NUMBER: f64 = 8.0;
/// The lowest ⟨q⟩ of a periodic pattern (module doc).
pub const PERIODIC_CONCENTRATION: f64 = 0.5;
/// The smallest E_strain/E of a stretched (non-isometric) state (module doc).
pub const STRETCHED_STRAIN_FRACTION: f64 = 0.5;
/// The largest non-axisymmetric slope of a cap (module doc).
pub const AXISYMMETRY_SLOPE: f64 = 0.02;

/// The shape classes of the paper's appendix B.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeClass {
    Roll,
    EdgeFold,
    PolygonalFold,
    Crumple,
    Wrinkle,
    Cap,
}

impl ShapeClass {
    pub fn name(self) -> &'static str {
        match self {
            ShapeClass::Roll => "roll",
            ShapeClass::EdgeFold => "edge-fold",
            ShapeClass::PolygonalFold => "polygonal-fold",
            ShapeClass::Crumple => "crumple",
            ShapeClass::Wrinkle => "wrinkle",
            ShapeClass::Cap => "cap",
        }
    }

    /// An integer code for the run file (the order of the paper's inflation sequence).
    pub fn code(self) -> i64 {
        match self {
            ShapeClass::Roll => 0,
            ShapeClass::EdgeFold => 1,
            ShapeClass::PolygonalFold => 2,
            ShapeClass::Crumple => 3,
            ShapeClass::Wrinkle => 4,
            ShapeClass::Cap => 5,
        }
    }
}

/// One test of the tree.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Decision {
    pub test: &'static str,
    pub value: f64,
    pub threshold: f64,
    pub passed: bool,
    /// |value/threshold − 1|.
    pub margin: f64,
}

/// The class, the tests that led to it and the smallest margin among them.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Classification {
    pub class: ShapeClass,
    pub margin: f64,
    pub path: Vec<Decision>,
}

/// A test `value ≥ threshold` (or `<` with `below`), recorded on the path.
fn decide(
    path: &mut Vec<Decision>,
    test: &'static str,
    value: f64,
    threshold: f64,
    below: bool,
) -> bool {
    let passed = if below {
        value < threshold
    } else {
        value >= threshold
    };
    path.push(Decision {
        test,
        value,
        threshold,
        passed,
        margin: (value / threshold - 1.0).abs(),
    });
    passed
}

/// The decision tree of the module doc.
pub fn classify(
    deflection: &Deflection,
    crumples: &Crumples,
    rim: &RimProfile,
    strain_fraction: f64,
) -> Classification {
    let mut path = Vec::new();
    let class = 'tree: {
        if decide(
            &mut path,
            "wrinkle slope max s",
            deflection.max_slope,
            WRINKLE_SLOPE,
            false,
        ) && decide(
            &mut path,
            "wrinkle number <m>",
            deflection.wrinkle_number.unwrap_or(0.0),
            WRINKLE_MIN_NUMBER,
            false,
        ) && decide(
            &mut path,
            "mode concentration <q>",
            deflection.concentration.unwrap_or(0.0),
            PERIODIC_CONCENTRATION,
            false,
        ) {
            break 'tree ShapeClass::Wrinkle;
        }
        let crumpled = crumples.count >= 1;
        path.push(Decision {
            test: "crumples: max |K|W^2 on the ring",
            value: crumples.max_k,
            threshold: CRUMPLE_K,
            passed: crumpled,
            margin: (crumples.max_k / CRUMPLE_K - 1.0).abs(),
        });
        if crumpled
            && decide(
                &mut path,
                "low global strain: E_strain/E",
                strain_fraction,
                STRETCHED_STRAIN_FRACTION,
                true,
            )
        {
            break 'tree ShapeClass::Crumple;
        }
        let strongest = rim
            .peaks
            .iter()
            .map(|p| p.ratio)
            .fold(rim.highest_non_peak_ratio, f64::max);
        let mut ratios: Vec<f64> = rim.peaks.iter().map(|p| p.ratio).collect();
        ratios.sort_by(|a, b| b.total_cmp(a));
        if decide(
            &mut path,
            "non-axisymmetric slope max t",
            deflection.max_nonaxisymmetry,
            AXISYMMETRY_SLOPE,
            true,
        ) && decide(
            &mut path,
            "no rim peak: strongest rim ratio",
            strongest,
            PEAK_RATIO,
            true,
        ) {
            break 'tree ShapeClass::Cap;
        }
        let n = ratios.len();
        if decide(
            &mut path,
            "stretched: E_strain/E",
            strain_fraction,
            STRETCHED_STRAIN_FRACTION,
            false,
        ) {
            let waves = n >= 3;
            path.push(Decision {
                test: "rim waves: three peaks or more",
                value: n as f64,
                threshold: 3.0,
                passed: waves,
                margin: (ratios.get(2).copied().unwrap_or(rim.highest_non_peak_ratio) / PEAK_RATIO
                    - 1.0)
                    .abs(),
            });
            break 'tree if waves {
                ShapeClass::Wrinkle
            } else {
                ShapeClass::Cap
            };
        }
        // The count's margin: its weakest counted peak, or the strongest uncounted one.
        let (class, deciding) = match n {
            0 => (ShapeClass::Roll, rim.highest_non_peak_ratio),
            1 | 2 => (ShapeClass::EdgeFold, ratios[n - 1]),
            _ => (ShapeClass::PolygonalFold, ratios[2]),
        };
        let uncounted_margin = (rim.highest_non_peak_ratio / PEAK_RATIO - 1.0).abs();
        path.push(Decision {
            test: "rim peak count: weakest counted (or strongest uncounted) ratio",
            value: deciding,
            threshold: PEAK_RATIO,
            passed: n > 0,
            margin: (deciding / PEAK_RATIO - 1.0).abs().min(uncounted_margin),
        });
        class
    };
    let margin = path.iter().map(|d| d.margin).fold(f64::INFINITY, f64::min);
    Classification {
        class,
        margin,
        path,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::boundary::Peak;

    fn features(
        slope: f64,
        m: Option<f64>,
        q: Option<f64>,
        t: f64,
        crumple_k: f64,
        peaks: &[f64],
    ) -> (Deflection, Crumples, RimProfile) {
        let deflection = Deflection {
            max_mode: 32,
            profile: Vec::new(),
            spectra: Vec::new(),
            wrinkle_length: 0.0,
            wrinkle_onset: None,
            wrinkle_number: m,
            concentration: q,
            max_slope: slope,
            max_nonaxisymmetry: t,
        };
        let crumples = Crumples {
            count: usize::from(crumple_k > CRUMPLE_K),
            max_k: crumple_k,
            ring_k: Vec::new(),
        };
        let rim = RimProfile {
            samples: Vec::new(),
            median_kappa: 1.0,
            peaks: peaks
                .iter()
                .enumerate()
                .map(|(i, &ratio)| Peak {
                    phi: i as f64,
                    kappa: ratio,
                    ratio,
                })
                .collect(),
            highest_non_peak_ratio: 1.5,
        };
        (deflection, crumples, rim)
    }

    fn class_of(f: (Deflection, Crumples, RimProfile)) -> Classification {
        classify(&f.0, &f.1, &f.2, 0.1)
    }

    #[test]
    fn every_branch_of_the_tree_is_reached_with_its_margin() {
        let c = class_of(features(0.2, Some(12.0), Some(0.9), 0.1, 20.0, &[]));
        assert_eq!(c.class, ShapeClass::Wrinkle);
        // ⟨m⟩ = 12 against 8 is the closest call: 0.5.
        assert!((c.margin - 0.5).abs() < 1e-12);
        // Too coarse to be wrinkles: the crumples decide, at |K|W² = 20 against 5.
        let c = class_of(features(0.2, Some(5.0), Some(0.9), 0.1, 20.0, &[]));
        assert_eq!(c.class, ShapeClass::Crumple);
        let c = class_of(features(0.01, None, None, 0.01, 1.0, &[]));
        assert_eq!(c.class, ShapeClass::Cap);
        // t = 0.01 against 0.02 (0.5) and the rim's 1.5 against 2 (0.25).
        assert!((c.margin - 0.25).abs() < 1e-12);
        let c = class_of(features(0.01, None, None, 0.1, 1.0, &[]));
        assert_eq!(c.class, ShapeClass::Roll);
        let c = class_of(features(0.01, None, None, 0.1, 1.0, &[4.0, 3.0]));
        assert_eq!(c.class, ShapeClass::EdgeFold);
        let c = class_of(features(0.01, None, None, 0.1, 1.0, &[4.0, 3.0, 5.0, 2.2]));
        assert_eq!(c.class, ShapeClass::PolygonalFold);
        // A peak of a cap-like deflection makes it a fold, not a cap.
        let c = class_of(features(0.01, None, None, 0.01, 1.0, &[3.0, 3.0]));
        assert_eq!(c.class, ShapeClass::EdgeFold);
        // Stretched: rim waves make it a wrinkle, none a cap, never a fold.
        let f = features(
            0.06,
            Some(10.0),
            Some(0.35),
            0.05,
            1.0,
            &[4.0, 3.0, 5.0, 2.2],
        );
        let c = classify(&f.0, &f.1, &f.2, 0.85);
        assert_eq!(c.class, ShapeClass::Wrinkle);
        // The closest call is the slope, 0.06 against 0.05 (q: 0.3, E_strain/E: 0.7).
        assert!((c.margin - 0.2).abs() < 1e-12, "{}", c.margin);
        // Sharp K on the ring is a crumple only at low strain; stretched, the rim
        // decides between wrinkle and cap.
        let f = features(0.2, Some(5.0), Some(0.9), 0.1, 20.0, &[4.0, 3.0, 5.0]);
        assert_eq!(classify(&f.0, &f.1, &f.2, 0.4).class, ShapeClass::Crumple);
        assert_eq!(classify(&f.0, &f.1, &f.2, 0.9).class, ShapeClass::Wrinkle);
        let f = features(0.2, Some(5.0), Some(0.9), 0.1, 20.0, &[]);
        assert_eq!(classify(&f.0, &f.1, &f.2, 0.9).class, ShapeClass::Cap);
        let f = features(0.01, None, None, 0.05, 1.0, &[4.0, 3.0]);
        assert_eq!(classify(&f.0, &f.1, &f.2, 0.85).class, ShapeClass::Cap);
        assert_eq!(classify(&f.0, &f.1, &f.2, 0.2).class, ShapeClass::EdgeFold);
    }
}
