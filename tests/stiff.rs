//! The condition estimate the stiff-case study reports
//! (vesicle::stability::Stability::condition), on level-2 meshes; the study's own
//! machinery is tested beside it in the program (src/studies/stiff.rs).

mod common;

use common::dense::dense_eigenvalues;
use common::states::{composite, fluid_to};
use vesicle::model::Vesicle;
use vesicle::solve::newton::{Equilibrium, NewtonSettings};
use vesicle::stability::{Stability, LARGEST_TOLERANCE};

/// κ's two ends against the dense spectrum of the same reduced problem.
fn assert_condition_matches_dense(v: &Vesicle, eq: &Equilibrium) {
    let mut stability = Stability::new(v).unwrap();
    let p = stability.reduced_problem(&eq.state).unwrap();
    let dense = dense_eigenvalues(&stability, &p);
    let condition = stability.condition(&eq.state).unwrap();
    let largest = *dense.last().unwrap();
    let smallest = dense
        .iter()
        .copied()
        .min_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap();
    // The Ritz value is a Rayleigh quotient (never above λ_max) within its residual
    // of an eigenvalue: here of the largest.
    assert!(
        condition.largest <= largest * (1.0 + 1e-12)
            && condition.largest >= largest * (1.0 - 10.0 * LARGEST_TOLERANCE),
        "λ_max {} vs dense {largest}",
        condition.largest
    );
    assert!(
        (condition.smallest - smallest).abs() <= 1e-8 * smallest.abs().max(1.0),
        "min |λ| {} vs dense {smallest}",
        condition.smallest
    );
    assert_eq!(condition.n_neg, eq.n_neg);
    let kappa = largest / smallest.abs();
    assert!(
        (condition.kappa / kappa - 1.0).abs() < 1e-4,
        "{condition:?} vs {kappa}"
    );
}

#[test]
fn condition_estimate_matches_the_dense_spectrum() {
    let (v, eq) = fluid_to(2, 1.5, 0.9, NewtonSettings::default());
    assert_condition_matches_dense(&v, &eq);
    // A composite: the solid's in-plane stretching sets λ_max.
    let (v, eq) = composite(2, 1e-2, NewtonSettings::default());
    assert_condition_matches_dense(&v, &eq);
}

#[test]
fn condition_grows_with_the_solid_stiffness() {
    // λ_max of a composite is the solid's in-plane stiffness Y/h² ∝ 1/t̄²: from
    // t̄ = 1e-1 to 1e-2 it must grow by about 100 (the solid's modes dominate).
    let (v1, eq1) = composite(2, 1e-1, NewtonSettings::default());
    let (v2, eq2) = composite(2, 1e-2, NewtonSettings::default());
    let l1 = Stability::new(&v1).unwrap().largest(&eq1.state).unwrap().0;
    let l2 = Stability::new(&v2).unwrap().largest(&eq2.state).unwrap().0;
    let ratio = l2 / l1;
    assert!((50.0..200.0).contains(&ratio), "λ_max {l1:e} → {l2:e}");
}
