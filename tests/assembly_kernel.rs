//! The optimized assembly against a straightforward reference, and its independence
//! of the number of threads.

mod common;

use common::Rng;
use nalgebra::Vector3;
use vesicle::assembly::Assembly;
use vesicle::energy::{DensityDerivs, Order};
use vesicle::model::{Parameters, Vesicle};

/// Values, gradients and the dense (full, symmetric) Hessian of Σ c_t F_t, element
/// by element, quadrature point by point, entry by entry: no symmetry, sparsity,
/// colouring or blocking.
struct Reference {
    values: Vec<f64>,
    gradients: Vec<Vec<f64>>,
    hessian: Vec<Vec<f64>>,
}

fn reference(v: &Vesicle, x: &[Vector3<f64>], coefs: &[f64]) -> Reference {
    let terms = v.integrands();
    let s = &v.surface;
    let nd = 3 * s.n_vertices();
    let mut r = Reference {
        values: vec![0.0; terms.len()],
        gradients: vec![vec![0.0; nd]; terms.len()],
        hessian: vec![vec![0.0; nd]; nd],
    };
    for e in 0..s.n_elements() {
        let ctrl = s.control_points(e);
        for q in 0..s.n_quadrature_points(e) {
            let (jet, phi, w) = (s.jet(e, q, x), s.basis(e, q), s.weight(e, q));
            for (t, term) in terms.iter().enumerate() {
                if !term.covers(e) {
                    continue;
                }
                let mut d = DensityDerivs::zero();
                term.accumulate(e, q, &jet, Order::Hessian, w, &mut d);
                r.values[t] += d.value;
                for (pa, &i) in phi.iter().zip(ctrl) {
                    for (k, nak) in pa.iter().enumerate() {
                        for c in 0..3 {
                            r.gradients[t][3 * i as usize + c] += nak * d.gradient[3 * k + c];
                        }
                    }
                }
                for (a, &i) in ctrl.iter().enumerate() {
                    for (b, &j) in ctrl.iter().enumerate() {
                        for rr in 0..3 {
                            for cc in 0..3 {
                                let mut sum = 0.0;
                                for k in 0..6 {
                                    for l in 0..6 {
                                        sum += phi[a][k]
                                            * phi[b][l]
                                            * d.hessian[3 * k + rr][3 * l + cc];
                                    }
                                }
                                r.hessian[3 * i as usize + rr][3 * j as usize + cc] +=
                                    coefs[t] * sum;
                            }
                        }
                    }
                }
            }
        }
    }
    r
}

/// Largest |a − b| over the largest |b|.
fn relative_max_error(a: &[f64], b: &[f64]) -> f64 {
    let err = a
        .iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    err / b.iter().map(|b| b.abs()).fold(0.0, f64::max)
}

/// A vesicle on a level-`level` icosphere (12 valence-5 vertices) and a randomly
/// perturbed state, so that no symmetry hides an indexing error.
fn setup(level: u32, solid: Option<f64>) -> (Vesicle, Vec<Vector3<f64>>) {
    let parameters = Parameters {
        solid_fraction: solid,
        ..Parameters::default()
    };
    let v = Vesicle::new(&common::icosphere(level), parameters).expect("valid vesicle");
    let mut rng = Rng(7);
    let x = v
        .mesh
        .vertices
        .iter()
        .map(|p| p + 0.02 * rng.vector())
        .collect();
    (v, x)
}

/// Coefficients with a zero (that term then stays out of the Hessian) and signs.
fn coefficients(n: usize) -> Vec<f64> {
    [1.0, -0.7, 0.0, 2.5, 0.3]
        .iter()
        .cycle()
        .take(n)
        .copied()
        .collect()
}

fn check_against_reference(solid: Option<f64>) {
    let (v, x) = setup(2, solid);
    let coefs = coefficients(v.terms.len());
    let mut ws = v.workspace();
    v.assemble(&x, &coefs, Order::Hessian, &mut ws);
    let r = reference(&v, &x, &coefs);
    assert!(relative_max_error(&ws.values, &r.values) < 1e-14);
    for (g, rg) in ws.gradients.iter().zip(&r.gradients) {
        assert!(relative_max_error(g, rg) < 1e-14);
    }
    // The reference's upper triangle, in the pattern's CSC order; every coupled
    // entry must be in the pattern (all others zero).
    let p = v.assembler.pattern();
    let mut upper = Vec::with_capacity(p.nnz());
    for col in 0..p.n_dofs() {
        for &row in &p.row_idx()[p.col_ptr()[col]..p.col_ptr()[col + 1]] {
            upper.push(r.hessian[row][col]);
        }
    }
    let stored: f64 = upper.iter().map(|h| h * h).sum();
    let all: f64 = (0..p.n_dofs())
        .flat_map(|c| (0..=c).map(move |r| (r, c)))
        .map(|(row, col)| r.hessian[row][col].powi(2))
        .sum();
    assert!(all - stored <= 1e-28 * all, "entries outside the pattern");
    let err = relative_max_error(&ws.hessian, &upper);
    assert!(err < 1e-14, "Hessian differs from the reference by {err:e}");
}

#[test]
fn hessian_matches_reference_fluid() {
    check_against_reference(None);
}

#[test]
fn hessian_matches_reference_with_solid() {
    check_against_reference(Some(0.15));
}

fn assemble_with_threads(v: &Vesicle, x: &[Vector3<f64>], threads: usize) -> Assembly {
    let coefs = coefficients(v.terms.len());
    let mut ws = v.workspace();
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| v.assemble(x, &coefs, Order::Hessian, &mut ws));
    ws
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn bitwise_identical_for_one_and_two_threads() {
    let (v, x) = setup(4, Some(0.15));
    let one = assemble_with_threads(&v, &x, 1);
    let two = assemble_with_threads(&v, &x, 2);
    assert_eq!(bits(&one.values), bits(&two.values));
    for (g1, g2) in one.gradients.iter().zip(&two.gradients) {
        assert_eq!(bits(g1), bits(g2));
    }
    assert_eq!(bits(&one.hessian), bits(&two.hessian));
}
