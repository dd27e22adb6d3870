//! The dense 2×2 solve and inertia (vesicle::numerics::two_by_two) against
//! independent answers: closed-form cases, the residual of the solve, and the signs of
//! a general symmetric eigen-decomposition (nalgebra's).

mod common;

use common::Rng;
use nalgebra::{Matrix2, SymmetricEigen};
use vesicle::numerics::two_by_two::{positive_eigenvalues, solve};

#[test]
fn the_solve_satisfies_the_system_and_refuses_a_singular_one() {
    // Closed form: [[2, 1], [1, 3]] x = (3, 5) at x = (4/5, 7/5).
    let x = solve([[2.0, 1.0], [1.0, 3.0]], [3.0, 5.0]).unwrap();
    assert!(
        (x[0] - 0.8).abs() < 1e-15 && (x[1] - 1.4).abs() < 1e-15,
        "{x:?}"
    );
    // A non-symmetric one: [[1, 2], [3, 4]] x = (5, 6) at x = (−4, 9/2).
    let x = solve([[1.0, 2.0], [3.0, 4.0]], [5.0, 6.0]).unwrap();
    assert!(
        (x[0] + 4.0).abs() < 1e-14 && (x[1] - 4.5).abs() < 1e-14,
        "{x:?}"
    );

    // Measured (`cargo test --release --test two_by_two -- --nocapture`): the largest
    // residual over the 200 systems, relative to max(|x|, 1), printed; 1e-13 is over
    // 10x the 7.4e-15 of 1e5 such systems.
    let mut rng = Rng(0x2b2);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let s = [[rng.next(), rng.next()], [rng.next(), rng.next()]];
        let b = [rng.next(), rng.next()];
        let det: f64 = s[0][0] * s[1][1] - s[0][1] * s[1][0];
        if det.abs() < 1e-3 {
            continue;
        }
        let x = solve(s, b).unwrap();
        let scale = x[0].abs().max(x[1].abs()).max(1.0);
        for row in 0..2 {
            let r = s[row][0] * x[0] + s[row][1] * x[1] - b[row];
            worst = worst.max(r.abs() / scale);
        }
    }
    println!("largest relative residual {worst:e}");
    assert!(worst < 1e-13, "residual {worst:e}");

    // Singular: exactly (rank one), below the threshold, or not finite.
    assert_eq!(solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0]), None);
    assert_eq!(solve([[1e-151, 0.0], [0.0, 1e-151]], [1.0, 1.0]), None);
    assert_eq!(solve([[f64::INFINITY, 0.0], [0.0, 1.0]], [1.0, 1.0]), None);
    assert_eq!(solve([[f64::NAN, 0.0], [0.0, 1.0]], [1.0, 1.0]), None);
    // Just above the threshold it still solves: det = 1e-298.
    let x = solve([[1e-149, 0.0], [0.0, 1e-149]], [1e-149, 2e-149]).unwrap();
    assert!(
        (x[0] - 1.0).abs() < 1e-15 && (x[1] - 2.0).abs() < 1e-15,
        "{x:?}"
    );
}

#[test]
fn the_inertia_counts_the_positive_eigenvalues_of_the_symmetric_part() {
    let cases: [([[f64; 2]; 2], usize); 9] = [
        ([[2.0, 0.0], [0.0, 3.0]], 2),
        ([[2.0, 0.0], [0.0, -3.0]], 1),
        ([[-2.0, 0.0], [0.0, -3.0]], 0),
        // Eigenvalues 3 and −1: positive diagonal, indefinite matrix.
        ([[1.0, 2.0], [2.0, 1.0]], 1),
        // Eigenvalues 1 and −3.
        ([[-1.0, 2.0], [2.0, -1.0]], 1),
        // Eigenvalues 2 and 0: a zero eigenvalue is not positive.
        ([[1.0, 1.0], [1.0, 1.0]], 1),
        ([[0.0, 0.0], [0.0, 0.0]], 0),
        // Non-symmetric: its symmetric part is [[1, 2], [2, 1]].
        ([[1.0, 3.0], [1.0, 1.0]], 1),
        // Positive definite with unequal diagonal: eigenvalues 5 ± √2.
        ([[6.0, 1.0], [1.0, 4.0]], 2),
    ];
    for (s, expected) in cases {
        assert_eq!(positive_eigenvalues(s), expected, "{s:?}");
    }

    let mut rng = Rng(0x5e6);
    for _ in 0..500 {
        let (a, d, b, skew) = (rng.next(), rng.next(), rng.next(), rng.next());
        let s = [[a, b + skew], [b - skew, d]];
        let eigen = SymmetricEigen::new(Matrix2::new(a, b, b, d)).eigenvalues;
        // Far from a sign change only: nalgebra's round-off differs from the closed form.
        if eigen.iter().any(|l| l.abs() < 1e-9) {
            continue;
        }
        let expected = eigen.iter().filter(|&&l| l > 0.0).count();
        assert_eq!(positive_eigenvalues(s), expected, "{s:?}: {eigen:?}");
    }
}
