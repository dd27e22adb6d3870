//! Sparse symmetric factorization with inertia, on faer's LDLᵀ.
//!
//! A symmetric matrix's upper triangle on a fixed CSC pattern (the control-point
//! Hessian of `vesicle::assembly`, or the Hessian reduced to normal displacements of
//! `vesicle::stability`) is analysed once (fill-reducing AMD ordering, elimination tree, supernodes) and
//! factored numerically at every Newton step without pivoting: `A = L D Lᵀ` with D
//! diagonal. Unpivoted LDLᵀ exists for the indefinite but non-singular matrices met
//! here (a stable equilibrium under negative tension is indefinite on the full space,
//! and tangential regularization removes the fluid's near-zero modes); a zero or
//! non-finite pivot is reported, never silently used. By Sylvester's law of inertia
//! the signs of D are the signs of A's eigenvalues, so the factorization counts the
//! negative eigenvalues for free ([`Inertia`]). The bordered (KKT) rows are not put
//! into this matrix — its zero block would break unpivoted LDLᵀ — but eliminated by
//! extra solves (see `vesicle::solve`).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Counts of negative, zero and positive eigenvalues.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Inertia {
    pub negative: usize,
    pub positive: usize,
}

/// Why a factorization failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FactorError {
    #[error("symbolic analysis failed: {0}")]
    Symbolic(String),
    #[error("zero pivot at column {index} of the LDLᵀ factorization (singular Hessian)")]
    ZeroPivot { index: usize },
    #[error("non-finite pivot at column {index} of the LDLᵀ factorization")]
    NonFinitePivot { index: usize },
    #[error("sparse pattern, column {column}: {problem}")]
    Pattern {
        column: usize,
        problem: &'static str,
    },
}

/// The invariants [`SymmetricFactor::with_pattern`] documents.
fn check_upper_pattern(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Result<(), FactorError> {
    let bad = |column, problem| Err(FactorError::Pattern { column, problem });
    if col_ptr.len() != n + 1 || col_ptr[0] != 0 || col_ptr[n] != row_idx.len() {
        return bad(
            0,
            "col_ptr must have n + 1 entries from 0 to the number of rows stored",
        );
    }
    for j in 0..n {
        if col_ptr[j] > col_ptr[j + 1] {
            return bad(j, "col_ptr decreases");
        }
        let rows = &row_idx[col_ptr[j]..col_ptr[j + 1]];
        if rows.windows(2).any(|w| w[0] >= w[1]) {
            return bad(j, "rows are not strictly increasing");
        }
        if rows.last() != Some(&j) {
            return bad(j, "the last row must be the diagonal (upper triangle only)");
        }
    }
    Ok(())
}

/// A symmetric matrix on a fixed pattern, analysed once and factored many times.
pub struct SymmetricFactor {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    factor_buffer: MemBuffer,
    solve_buffer: MemBuffer,
    solve_columns: usize,
    factored: bool,
    par: Par,
}

impl SymmetricFactor {
    /// Symbolic analysis of any `n × n` upper-triangular CSC pattern: column j lists
    /// its rows in `row_idx[col_ptr[j]..col_ptr[j + 1]]`, strictly increasing, none
    /// below the diagonal, the diagonal included. For matrices that are not a
    /// control-point Hessian (the continuation samples); a malformed pattern is an
    /// error, not a panic.
    pub fn with_pattern(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
    ) -> Result<Self, FactorError> {
        check_upper_pattern(n, &col_ptr, &row_idx)?;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| FactorError::Symbolic(format!("{e:?}")))?;
        let par = Par::rayon(rayon::current_num_threads());
        let factor_buffer =
            MemBuffer::new(symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()));
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(SymmetricFactor {
            n,
            col_ptr,
            row_idx,
            factor_buffer,
            solve_buffer: MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, par)),
            solve_columns: 1,
            symbolic,
            l_values,
            factored: false,
            par,
        })
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// Stored entries of the factor L (the fill).
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Numeric LDLᵀ of the matrix with upper-triangle `values`; returns its inertia.
    pub fn factor(&mut self, values: &[f64]) -> Result<Inertia, FactorError> {
        self.factored = false;
        let sym = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        let a = SparseColMatRef::new(sym, values);
        let stack = MemStack::new(&mut self.factor_buffer);
        self.symbolic
            .factorize_numeric_ldlt(
                &mut self.l_values,
                a,
                Side::Upper,
                LdltRegularization::default(),
                self.par,
                stack,
                Default::default(),
            )
            .map_err(|e| match e {
                faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index } => {
                    FactorError::ZeroPivot { index }
                }
            })?;
        let inertia = inertia_of(&self.symbolic, &self.l_values)?;
        self.factored = true;
        Ok(inertia)
    }

    /// Solves A X = B in place for the column-major `n × k` block `rhs`.
    pub fn solve_in_place(&mut self, rhs: &mut [f64], k: usize) {
        assert!(self.factored, "solve before a successful factorization");
        assert_eq!(rhs.len(), self.n * k);
        if k > self.solve_columns {
            self.solve_buffer =
                MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(k, self.par));
            self.solve_columns = k;
        }
        let ldlt = LdltRef::new(&self.symbolic, &self.l_values);
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, k);
        let stack = MemStack::new(&mut self.solve_buffer);
        ldlt.solve_in_place_with_conj(Conj::No, mat, self.par, stack);
    }
}

/// out = A v for the symmetric matrix A whose upper triangle `values` lies on the
/// CSC pattern (`col_ptr`, `row_idx`).
pub fn symmetric_product(
    col_ptr: &[usize],
    row_idx: &[usize],
    values: &[f64],
    v: &[f64],
    out: &mut [f64],
) {
    out.fill(0.0);
    for j in 0..v.len() {
        for p in col_ptr[j]..col_ptr[j + 1] {
            let i = row_idx[p];
            out[i] += values[p] * v[j];
            if i != j {
                out[j] += values[p] * v[i];
            }
        }
    }
}

/// Signs of the pivots D of a numeric LDLᵀ factorization stored in `values`.
fn inertia_of(symbolic: &SymbolicCholesky<usize>, values: &[f64]) -> Result<Inertia, FactorError> {
    let mut inertia = Inertia::default();
    let mut count = |d: f64, index: usize| -> Result<(), FactorError> {
        if !d.is_finite() {
            return Err(FactorError::NonFinitePivot { index });
        }
        if d < 0.0 {
            inertia.negative += 1;
        } else if d > 0.0 {
            inertia.positive += 1;
        } else {
            return Err(FactorError::ZeroPivot { index });
        }
        Ok(())
    };
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            // Each column of L stores its diagonal entry (here D_jj) first.
            let cp = s.col_ptr();
            for j in 0..s.nrows() {
                count(values[cp[j]], j)?;
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let f = faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef::new(s, values);
            for k in 0..s.n_supernodes() {
                let node = f.supernode(k);
                let v = node.val();
                for i in 0..v.ncols() {
                    count(v[(i, i)], node.start() + i)?;
                }
            }
        }
    }
    Ok(inertia)
}
