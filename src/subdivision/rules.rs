//! Loop's subdivision weights (Loop 1987) and the limit-position weights that
//! follow from the eigen-structure of the subdivision matrix.
//!
//! - new vertex point: `(1 − nβ_n) x + β_n Σ x_i`,
//!   `β_n = (1/n) (5/8 − (3/8 + ¼ cos 2π/n)²)` (β_6 = 1/16);
//! - new edge point: `⅜ (x_a + x_b) + ⅛ (x_c + x_d)` with c, d the opposite vertices;
//! - limit position: `(1 − nχ_n) x + χ_n Σ x_i`, `χ_n = 1 / (n + 3/(8β_n))`
//!   (χ_6 = 1/12).

use std::f64::consts::PI;

/// Loop's vertex weight β_n for valence n.
pub fn vertex_weight(n: usize) -> f64 {
    let c = 0.375 + 0.25 * (2.0 * PI / n as f64).cos();
    (0.625 - c * c) / n as f64
}

/// Weight of each neighbour in the limit position of a vertex of valence n.
pub fn limit_weight(n: usize) -> f64 {
    1.0 / (n as f64 + 3.0 / (8.0 * vertex_weight(n)))
}

/// Edge-point weights: the two edge ends, the two opposite vertices.
pub const EDGE_END: f64 = 0.375;
pub const EDGE_OPPOSITE: f64 = 0.125;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_weights() {
        assert!((vertex_weight(6) - 1.0 / 16.0).abs() < 1e-15);
        assert!((limit_weight(6) - 1.0 / 12.0).abs() < 1e-15);
        // Warren's valence-3 weight is 3/16 for Loop's original β.
        assert!((vertex_weight(3) - 3.0 / 16.0).abs() < 1e-15);
    }
}
