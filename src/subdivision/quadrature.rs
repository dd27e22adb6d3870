//! Symmetric Gauss quadrature on the parametric triangle
//! `{(ξ¹, ξ²) = (v, w) : v ≥ 0, w ≥ 0, v + w ≤ 1}` (area ½).
//!
//! Rules of Dunavant (1985), "High degree efficient symmetrical Gaussian quadrature
//! rules for the triangle", IJNME 21: degree 1 (1 point), 2 (3), 4 (6), 5 (7) and
//! 6 (12). The degree-5 rule is written in closed form (points (6 ± √15)/21); the
//! others use Dunavant's 15-digit tables. Every rule is tested to integrate all
//! monomials up to its degree exactly. Weights sum to ½, so Σ w f ≈ ∫ f dv dw.

/// A quadrature rule: points `(v, w)` and weights summing to the triangle's area ½.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleRule {
    pub degree: u32,
    pub points: Vec<[f64; 2]>,
    pub weights: Vec<f64>,
}

/// The polynomial degrees for which a rule is available.
pub const AVAILABLE_DEGREES: [u32; 5] = [1, 2, 4, 5, 6];

/// Error for an unsupported quadrature degree.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("quadrature degree {degree} is not available; allowed: 1, 2, 4, 5, 6")]
pub struct UnknownDegree {
    pub degree: u32,
}

impl TriangleRule {
    /// The Dunavant rule exact to polynomial degree `degree`.
    pub fn dunavant(degree: u32) -> Result<Self, UnknownDegree> {
        // Orbits in barycentric coordinates: (weight, a, b) stands for all distinct
        // permutations of (a, b, 1 - a - b); the weight is per point (sum of all = 1).
        let orbits: Vec<(f64, f64, f64)> = match degree {
            1 => vec![(1.0, 1.0 / 3.0, 1.0 / 3.0)],
            2 => vec![(1.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0)],
            4 => vec![
                (0.223381589678011, 0.445948490915965, 0.445948490915965),
                (0.109951743655322, 0.091576213509771, 0.091576213509771),
            ],
            5 => {
                let s15 = 15f64.sqrt();
                let a1 = (6.0 - s15) / 21.0;
                let a2 = (6.0 + s15) / 21.0;
                vec![
                    (9.0 / 40.0, 1.0 / 3.0, 1.0 / 3.0),
                    ((155.0 - s15) / 1200.0, a1, a1),
                    ((155.0 + s15) / 1200.0, a2, a2),
                ]
            }
            6 => vec![
                (0.116786275726379, 0.249286745170910, 0.249286745170910),
                (0.050844906370207, 0.063089014491502, 0.063089014491502),
                (0.082851075618374, 0.053145049844817, 0.310352451033784),
            ],
            _ => return Err(UnknownDegree { degree }),
        };
        let mut points = Vec::new();
        let mut weights = Vec::new();
        for (wt, a, b) in orbits {
            let c = 1.0 - a - b;
            let perms = [[a, b], [b, c], [c, a], [b, a], [a, c], [c, b]];
            let mut distinct: Vec<[f64; 2]> = Vec::new();
            for p in perms {
                if !distinct
                    .iter()
                    .any(|q| (p[0] - q[0]).abs() < 1e-14 && (p[1] - q[1]).abs() < 1e-14)
                {
                    distinct.push(p);
                }
            }
            for p in distinct {
                points.push(p);
                weights.push(0.5 * wt);
            }
        }
        Ok(TriangleRule {
            degree,
            points,
            weights,
        })
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

impl Default for TriangleRule {
    /// Degree 6 (12 points). On perturbed icospheres the degree-5 rule leaves
    /// Gauss–Bonnet errors ~100x larger than degree 6 at 1.7x fewer points
    /// (validation/RESULTS.md, "Quadrature"), so curvature integrals use degree 6.
    fn default() -> Self {
        TriangleRule::dunavant(6).expect("degree 6 is available")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫_T v^i w^j dv dw = i! j! / (i + j + 2)!
    fn exact_monomial(i: u32, j: u32) -> f64 {
        let f = |n: u32| (1..=n).map(|k| k as f64).product::<f64>();
        f(i) * f(j) / f(i + j + 2)
    }

    #[test]
    fn rules_integrate_their_degree_exactly_and_fail_one_above() {
        for &d in &AVAILABLE_DEGREES {
            let rule = TriangleRule::dunavant(d).unwrap();
            let total: f64 = rule.weights.iter().sum();
            assert!(
                (total - 0.5).abs() < 1e-14,
                "degree {d}: weights sum {total}"
            );
            for p in &rule.points {
                assert!(
                    p[0] > 0.0 && p[1] > 0.0 && p[0] + p[1] < 1.0,
                    "interior points"
                );
            }
            let mut worst_above: f64 = 0.0;
            for i in 0..=d + 1 {
                for j in 0..=(d + 1 - i) {
                    let q: f64 = rule
                        .points
                        .iter()
                        .zip(&rule.weights)
                        .map(|(p, w)| w * p[0].powi(i as i32) * p[1].powi(j as i32))
                        .sum();
                    let err = (q - exact_monomial(i, j)).abs() / exact_monomial(i, j);
                    if i + j <= d {
                        assert!(err < 1e-13, "degree {d}: v^{i} w^{j} error {err:e}");
                    } else {
                        worst_above = worst_above.max(err);
                    }
                }
            }
            assert!(worst_above > 1e-8, "degree {d} is exact one degree higher?");
        }
    }

    #[test]
    fn unknown_degree_is_an_error() {
        assert_eq!(TriangleRule::dunavant(3), Err(UnknownDegree { degree: 3 }));
    }
}
