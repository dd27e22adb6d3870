//! Sparse LU factorization of a general (non-symmetric) square matrix on a fixed
//! CSC pattern, on faer's supernodal LU with partial pivoting (its own COLAMD
//! column ordering).
//!
//! The pattern is analysed once ([`GeneralFactor::new`]) and factored numerically
//! for any values on it; the solves apply `A⁻¹` in place to several columns. Used
//! where a Newton system is not symmetric, so the inertia-revealing LDLᵀ of
//! [`super::linear`] does not apply (the `ale` fluid motion of `vesicle::solve`,
//! whose mesh equations are not the gradient of the energy).

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::MatMut;

/// Why a general factorization failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeneralFactorError {
    #[error("sparse pattern: {0}")]
    Pattern(String),
    #[error("symbolic LU analysis failed: {0}")]
    Symbolic(String),
    #[error("numeric LU factorization failed (singular or non-finite matrix): {0}")]
    Numeric(String),
}

/// A square sparse matrix's LU factor on one pattern (module doc).
pub struct GeneralFactor {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: Option<Lu<usize, f64>>,
    factorizations: usize,
}

impl GeneralFactor {
    /// The symbolic analysis of the `n × n` pattern (column pointers, sorted row
    /// indices of each column).
    pub fn new(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
    ) -> Result<Self, GeneralFactorError> {
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = SymbolicLu::try_new(pattern.as_ref())
            .map_err(|e| GeneralFactorError::Symbolic(format!("{e:?}")))?;
        Ok(GeneralFactor {
            pattern,
            symbolic,
            numeric: None,
            factorizations: 0,
        })
    }

    pub fn dim(&self) -> usize {
        self.pattern.nrows()
    }

    /// Numeric factorizations so far.
    pub fn factorizations(&self) -> usize {
        self.factorizations
    }

    /// Factors the matrix with these values (one per pattern entry, column-major).
    pub fn factor(&mut self, values: &[f64]) -> Result<(), GeneralFactorError> {
        self.numeric = None;
        if values.len() != self.pattern.row_idx().len() {
            return Err(GeneralFactorError::Pattern(format!(
                "{} values for {} entries",
                values.len(),
                self.pattern.row_idx().len()
            )));
        }
        if !values.iter().all(|v| v.is_finite()) {
            return Err(GeneralFactorError::Numeric("non-finite entry".into()));
        }
        let mat = SparseColMatRef::new(self.pattern.as_ref(), values);
        let lu = Lu::try_new_with_symbolic(self.symbolic.clone(), mat)
            .map_err(|e| GeneralFactorError::Numeric(format!("{e:?}")))?;
        self.factorizations += 1;
        self.numeric = Some(lu);
        Ok(())
    }

    /// `A⁻¹` applied in place to the `k` columns of `rhs` (column-major, n × k).
    /// Panics before a successful [`Self::factor`].
    pub fn solve_in_place(&self, rhs: &mut [f64], k: usize) {
        let lu = self
            .numeric
            .as_ref()
            .expect("solve before a successful factorization");
        let n = self.dim();
        assert_eq!(rhs.len(), n * k);
        lu.solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, k));
    }
}
