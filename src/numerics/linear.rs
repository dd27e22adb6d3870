//! Sparse symmetric factorization with inertia, on faer's LDLᵀ.
//!
//! A symmetric matrix's upper triangle on a fixed CSC pattern — the control-point
//! Hessian of `vesicle::assembly`, or the Hessian reduced to normal displacements of
//! `vesicle::stability` — is analysed once (fill-reducing ordering of
//! [`super::ordering`], elimination tree, supernodes) and factored numerically at
//! every Newton step without pivoting: `A = L D Lᵀ` with D
//! diagonal. Unpivoted LDLᵀ exists for the indefinite but non-singular matrices met
//! here (a stable equilibrium under negative tension is indefinite on the full space,
//! and tangential regularization removes the fluid's near-zero modes); a zero or
//! non-finite pivot is reported, never silently used. By Sylvester's law of inertia
//! the signs of D are the signs of A's eigenvalues, so the factorization counts the
//! negative eigenvalues for free ([`Inertia`]). The bordered (KKT) rows are not put
//! into this matrix — its zero block would break unpivoted LDLᵀ — but eliminated by
//! extra solves (see `vesicle::solve::kkt`).
//!
//! The symbolic analysis is shared by every copy of a factor ([`Clone`] gives a new
//! numeric workspace on the same analysis), and each factor counts its numeric
//! factorizations and their time ([`LinearSolverStats`]).
//!
//! # Threads and reproducibility
//! A supernodal nested-dissection analysis is factored by [`super::supernodal`]: independent subtrees
//! of the elimination tree in parallel on the rayon pool, sequential dense kernels,
//! every sum in an order fixed by the analysis, so L's bits do not depend on the
//! thread count. Any other analysis (AMD: small matrices) and
//! [`Kernel::Faer`] use faer's own kernel (`Par::rayon` with the pool's thread
//! count, read when the factor is made); the solves are faer's, sequential. The ordering (fixed-seed
//! METIS, or AMD) depends on the pattern alone. tests/linear.rs factors one matrix
//! in pools of 1 and 2 threads and compares the bits (validation/PERFORMANCE.md
//! states what holds).

use super::ordering::{self, Ordering, OrderingError};
use super::supernodal::{self, Plan, Scratch};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use std::sync::Arc;
use std::time::Instant;

/// The numeric LDLᵀ kernel of a supernodal nested-dissection analysis (any other is
/// factored by faer).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// [`super::supernodal`]: left-looking, independent subtrees in parallel; the bits
    /// of L do not depend on the thread count.
    SubtreeParallel,
    /// faer's `factorize_numeric_ldlt`: the supernodes one after another, threads
    /// only inside each one's dense work. The reference the tests and the
    /// benchmark compare with.
    Faer,
}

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
    #[error("fill-reducing ordering failed: {0}")]
    Ordering(#[from] OrderingError),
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

/// The linear algebra of a factor (or of several, summed with `+`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct LinearSolverStats {
    /// The fill-reducing ordering ("amd" or "nested-dissection"; "mixed" in a sum of
    /// factors ordered differently).
    pub ordering: &'static str,
    /// Stored entries of L (of every factor summed).
    pub factor_nnz: usize,
    /// Numeric LDLᵀ factorizations.
    pub factorizations: usize,
    /// Wall time of the symbolic analyses (ordering included).
    pub symbolic_s: f64,
    /// Wall time of the numeric factorizations.
    pub factorization_s: f64,
}

impl LinearSolverStats {
    /// The work done since `before` (same factors: nnz and ordering are kept).
    pub fn since(self, before: LinearSolverStats) -> LinearSolverStats {
        LinearSolverStats {
            factorizations: self.factorizations - before.factorizations,
            symbolic_s: self.symbolic_s - before.symbolic_s,
            factorization_s: self.factorization_s - before.factorization_s,
            ..self
        }
    }
}

/// The totals of two sets of factors.
impl std::ops::Add for LinearSolverStats {
    type Output = LinearSolverStats;

    fn add(self, other: LinearSolverStats) -> LinearSolverStats {
        let ordering = match (self.ordering, other.ordering) {
            ("", o) | (o, "") => o,
            (a, b) if a == b => a,
            _ => "mixed",
        };
        LinearSolverStats {
            ordering,
            factor_nnz: self.factor_nnz + other.factor_nnz,
            factorizations: self.factorizations + other.factorizations,
            symbolic_s: self.symbolic_s + other.symbolic_s,
            factorization_s: self.factorization_s + other.factorization_s,
        }
    }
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

/// The pattern and its symbolic analysis, shared by the copies of a factor.
struct Analysis {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    /// The subtree-parallel numeric factorization's plan, for a supernodal analysis
    /// ([`super::supernodal`]); a simplicial one is factored by faer.
    plan: Option<Plan>,
    ordering: Ordering,
    symbolic_s: f64,
}

/// A symmetric matrix on a fixed pattern, analysed once and factored many times.
pub struct SymmetricFactor {
    analysis: Arc<Analysis>,
    l_values: Vec<f64>,
    /// faer's scratch (a simplicial analysis, or [`Kernel::Faer`]); empty until used.
    factor_buffer: Option<MemBuffer>,
    /// One [`Scratch`] per list of subtrees (a supernodal analysis).
    scratch: Vec<Scratch>,
    solve_buffer: MemBuffer,
    solve_columns: usize,
    factored: bool,
    par: Par,
    factorizations: usize,
    factorization_s: f64,
    /// Whether this copy did the symbolic analysis (its time is counted once).
    analysed_here: bool,
}

impl SymmetricFactor {
    /// Symbolic analysis of any `n × n` upper-triangular CSC pattern: column j lists
    /// its rows in `row_idx[col_ptr[j]..col_ptr[j + 1]]`, strictly increasing, none
    /// below the diagonal, the diagonal included. For matrices that are not a
    /// control-point Hessian (the continuation samples); AMD ordering. A malformed
    /// pattern is an error, not a panic.
    pub fn with_pattern(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
    ) -> Result<Self, FactorError> {
        Self::with_ordering(n, col_ptr, row_idx, &[0, n], Ordering::Amd)
    }

    /// [`Self::with_pattern`] with the unknowns in the consecutive `groups`
    /// (`groups[g]..groups[g + 1]`, strictly increasing from 0 to n; the nodes of a
    /// nested-dissection ordering, [`super::ordering`]) and the given ordering.
    pub fn with_ordering(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        groups: &[usize],
        ordering: Ordering,
    ) -> Result<Self, FactorError> {
        check_upper_pattern(n, &col_ptr, &row_idx)?;
        let t = Instant::now();
        let ordering = ordering.resolve(n);
        let permutation = match ordering {
            Ordering::NestedDissection => {
                Some(ordering::nested_dissection(&col_ptr, &row_idx, groups)?)
            }
            _ => None,
        };
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let order = match &permutation {
            Some(p) => SymmetricOrdering::Custom(PermRef::new_checked(&p.forward, &p.inverse, n)),
            None => SymmetricOrdering::Amd,
        };
        let symbolic =
            factorize_symbolic_cholesky(sym, Side::Upper, order, CholeskySymbolicParams::default())
                .map_err(|e| FactorError::Symbolic(format!("{e:?}")))?;
        // The subtree-parallel kernel where the tree has independent subtrees worth
        // running in parallel: a nested-dissection order (from 6,000 unknowns in
        // the automatic choice). Below, on AMD's long chains, it gains nothing over
        // faer's kernel (validation/PERFORMANCE.md), which keeps those solves as
        // they were.
        let inverse = symbolic.perm().map(|p| p.arrays().1);
        let plan = match (symbolic.raw(), ordering) {
            (SymbolicCholeskyRaw::Supernodal(s), Ordering::NestedDissection) => {
                Some(Plan::new(s, &col_ptr, &row_idx, inverse))
            }
            _ => None,
        };
        let analysis = Analysis {
            n,
            col_ptr,
            row_idx,
            symbolic,
            plan,
            ordering,
            symbolic_s: t.elapsed().as_secs_f64(),
        };
        let mut factor = Self::on(Arc::new(analysis));
        factor.analysed_here = true;
        Ok(factor)
    }

    /// A numeric workspace on an analysis.
    fn on(analysis: Arc<Analysis>) -> Self {
        let par = Par::rayon(rayon::current_num_threads());
        let symbolic = &analysis.symbolic;
        // faer's scratch is allocated when its kernel is first used.
        let scratch = match &analysis.plan {
            Some(plan) => Scratch::for_lists(plan),
            None => Vec::new(),
        };
        let solve_buffer = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        SymmetricFactor {
            l_values: vec![0.0; symbolic.len_val()],
            factor_buffer: None,
            scratch,
            solve_buffer,
            solve_columns: 1,
            factored: false,
            par,
            factorizations: 0,
            factorization_s: 0.0,
            analysed_here: false,
            analysis,
        }
    }

    pub fn dim(&self) -> usize {
        self.analysis.n
    }

    /// Stored entries of the factor L (the fill).
    pub fn factor_nnz(&self) -> usize {
        self.analysis.symbolic.len_val()
    }

    /// The ordering the analysis used (never [`Ordering::Automatic`]).
    pub fn ordering(&self) -> Ordering {
        self.analysis.ordering
    }

    /// The elimination order: `forward[k]` is the unknown eliminated k-th.
    pub fn permutation(&self) -> Option<ordering::Permutation> {
        self.analysis.symbolic.perm().map(|p| {
            let (forward, inverse) = p.arrays();
            ordering::Permutation {
                forward: forward.to_vec(),
                inverse: inverse.to_vec(),
            }
        })
    }

    /// The pivots D of the last successful factorization, in elimination order.
    pub fn pivots(&self) -> Vec<f64> {
        assert!(self.factored, "pivots before a successful factorization");
        let mut d = Vec::with_capacity(self.dim());
        for_each_pivot(&self.analysis.symbolic, &self.l_values, |v, _| d.push(v));
        d
    }

    /// Ordering, fill, numeric factorizations so far and their times.
    pub fn stats(&self) -> LinearSolverStats {
        LinearSolverStats {
            ordering: self.analysis.ordering.name(),
            factor_nnz: self.factor_nnz(),
            factorizations: self.factorizations,
            symbolic_s: if self.analysed_here {
                self.analysis.symbolic_s
            } else {
                0.0
            },
            factorization_s: self.factorization_s,
        }
    }

    /// Numeric LDLᵀ of the matrix with upper-triangle `values`; returns its inertia.
    pub fn factor(&mut self, values: &[f64]) -> Result<Inertia, FactorError> {
        self.factor_with(values, Kernel::SubtreeParallel)
    }

    /// [`Self::factor`] by the given numeric kernel (the same L up to round-off).
    pub fn factor_with(&mut self, values: &[f64], kernel: Kernel) -> Result<Inertia, FactorError> {
        let t = Instant::now();
        let result = self.factor_numeric(values, kernel);
        self.factorizations += 1;
        self.factorization_s += t.elapsed().as_secs_f64();
        result
    }

    fn factor_numeric(&mut self, values: &[f64], kernel: Kernel) -> Result<Inertia, FactorError> {
        self.factored = false;
        let a = &*self.analysis;
        if let (SymbolicCholeskyRaw::Supernodal(s), Some(plan), Kernel::SubtreeParallel) =
            (a.symbolic.raw(), &a.plan, kernel)
        {
            supernodal::factor(s, plan, &mut self.scratch, values, &mut self.l_values)
                .map_err(|index| FactorError::ZeroPivot { index })?;
            let inertia = inertia_of(&a.symbolic, &self.l_values)?;
            self.factored = true;
            return Ok(inertia);
        }
        let par = self.par;
        let buffer = self.factor_buffer.get_or_insert_with(|| {
            MemBuffer::new(
                a.symbolic
                    .factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
            )
        });
        let sym = SymbolicSparseColMatRef::new_checked(a.n, a.n, &a.col_ptr, None, &a.row_idx);
        let matrix = SparseColMatRef::new(sym, values);
        let stack = MemStack::new(buffer);
        a.symbolic
            .factorize_numeric_ldlt(
                &mut self.l_values,
                matrix,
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
        let inertia = inertia_of(&a.symbolic, &self.l_values)?;
        self.factored = true;
        Ok(inertia)
    }

    /// Solves A X = B in place for the column-major `n × k` block `rhs`.
    pub fn solve_in_place(&mut self, rhs: &mut [f64], k: usize) {
        assert!(self.factored, "solve before a successful factorization");
        let n = self.dim();
        assert_eq!(rhs.len(), n * k);
        let symbolic = &self.analysis.symbolic;
        if k > self.solve_columns {
            self.solve_buffer = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(k, Par::Seq));
            self.solve_columns = k;
        }
        let ldlt = LdltRef::new(symbolic, &self.l_values);
        let mat = MatMut::from_column_major_slice_mut(rhs, n, k);
        let stack = MemStack::new(&mut self.solve_buffer);
        // Sequential: faer's parallel solve splits its sums by the thread count at
        // level-6 sizes (a whole solve's bits then differ between 1 and 2 threads), and
        // on two threads it was slower there (validation/PERFORMANCE.md).
        ldlt.solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack);
    }
}

/// A new numeric workspace on the same symbolic analysis (not factored; its counts
/// start at zero).
impl Clone for SymmetricFactor {
    fn clone(&self) -> Self {
        Self::on(Arc::clone(&self.analysis))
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

/// Calls `f(d, index)` for every pivot D of a numeric LDLᵀ stored in `values`, in
/// elimination order.
fn for_each_pivot(
    symbolic: &SymbolicCholesky<usize>,
    values: &[f64],
    mut f: impl FnMut(f64, usize),
) {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            // Each column of L stores its diagonal entry (here D_jj) first.
            let cp = s.col_ptr();
            for j in 0..s.nrows() {
                f(values[cp[j]], j);
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let factor =
                faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef::new(s, values);
            for k in 0..s.n_supernodes() {
                let node = factor.supernode(k);
                let v = node.val();
                for i in 0..v.ncols() {
                    f(v[(i, i)], node.start() + i);
                }
            }
        }
    }
}

/// Signs of the pivots D of a numeric LDLᵀ factorization stored in `values`.
fn inertia_of(symbolic: &SymbolicCholesky<usize>, values: &[f64]) -> Result<Inertia, FactorError> {
    let mut inertia = Inertia::default();
    let mut error = None;
    for_each_pivot(symbolic, values, |d, index| {
        if error.is_some() {
            return;
        }
        if !d.is_finite() {
            error = Some(FactorError::NonFinitePivot { index });
        } else if d < 0.0 {
            inertia.negative += 1;
        } else if d > 0.0 {
            inertia.positive += 1;
        } else {
            error = Some(FactorError::ZeroPivot { index });
        }
    });
    match error {
        Some(e) => Err(e),
        None => Ok(inertia),
    }
}
