//! The fixed sparsity pattern of the global Hessian and each element's scatter map.
//!
//! Unknowns are the control points, three per vertex: dof `3v + c`. Two vertices are
//! coupled when some element has both among its control points. The Hessian is
//! stored as the upper triangle in compressed sparse columns (CSC, rows sorted),
//! the layout faer's sparse Cholesky/LDLᵀ takes. Block column J (vertices) holds
//! the block rows I_0 < … < I_m = J; its scalar column 3J + c lists rows
//! 3I_k + r for k < m, then the diagonal rows 3J + r, r ≤ c. So entry
//! (3I_k + r, 3J + c) sits at `col_ptr[3J + c] + 3k + r` for every k including the
//! diagonal: one u32 per element pair (the block's index k in its column) is
//! the whole scatter map. Built once per mesh; no hashing or sorting per step.

use crate::numerics::linear::{FactorError, SymmetricFactor};
use crate::numerics::ordering::{self, Ordering};
use crate::subdivision::LoopSurface;

/// Upper-triangular CSC pattern of the control-point Hessian.
#[derive(Clone, Debug)]
pub struct HessianPattern {
    n_dofs: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Block rows of each block column: `block_rows[block_start[J]..block_start[J+1]]`.
    block_start: Vec<usize>,
    block_rows: Vec<u32>,
}

impl HessianPattern {
    /// The symbolic LDLᵀ analysis of this pattern, ready for numeric factorizations
    /// of any values on it: the automatic fill-reducing ordering on the vertex graph
    /// (the three coordinates of a control point are one node).
    pub fn symmetric_factor(&self) -> Result<SymmetricFactor, FactorError> {
        SymmetricFactor::with_ordering(
            self.n_dofs(),
            self.col_ptr.clone(),
            self.row_idx.clone(),
            &ordering::uniform_groups(self.n_dofs(), 3),
            Ordering::Automatic,
        )
    }

    /// The pattern of all control-point couplings of `surface`'s elements.
    pub fn new(surface: &LoopSurface) -> Self {
        let nv = surface.n_vertices();
        let mut cols: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for e in 0..surface.n_elements() {
            let ctrl = surface.control_points(e);
            for &i in ctrl {
                for &j in ctrl {
                    if i <= j {
                        cols[j as usize].push(i);
                    }
                }
            }
        }
        let mut block_start = Vec::with_capacity(nv + 1);
        let mut block_rows = Vec::new();
        for c in &mut cols {
            c.sort_unstable();
            c.dedup();
            block_start.push(block_rows.len());
            block_rows.extend_from_slice(c);
        }
        block_start.push(block_rows.len());
        let mut col_ptr = Vec::with_capacity(3 * nv + 1);
        let mut row_idx = Vec::new();
        for j in 0..nv {
            let rows = &block_rows[block_start[j]..block_start[j + 1]];
            let (off, diag) = rows.split_at(rows.len() - 1);
            debug_assert_eq!(diag[0] as usize, j);
            for c in 0..3 {
                col_ptr.push(row_idx.len());
                for &i in off {
                    row_idx.extend((0..3).map(|r| 3 * i as usize + r));
                }
                row_idx.extend((0..=c).map(|r| 3 * j + r));
            }
        }
        col_ptr.push(row_idx.len());
        HessianPattern {
            n_dofs: 3 * nv,
            col_ptr,
            row_idx,
            block_start,
            block_rows,
        }
    }

    pub fn n_dofs(&self) -> usize {
        self.n_dofs
    }

    /// Stored (upper-triangle) nonzeros.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// The block rows I ≤ j of block column `j`, ascending (the last one is j); the
    /// position of I in this list is its block index k.
    pub fn block_rows(&self, j: usize) -> &[u32] {
        &self.block_rows[self.block_start[j]..self.block_start[j + 1]]
    }

    /// Index k of block row `i` within block column `j` (`i ≤ j`).
    pub fn block_index(&self, i: u32, j: u32) -> u32 {
        let rows = &self.block_rows[self.block_start[j as usize]..self.block_start[j as usize + 1]];
        rows.binary_search(&i).expect("pair coupled by an element") as u32
    }

    /// Position in the value array of entry (3i + r, 3j + c), for `i ≤ j` with the
    /// block index `k` of (i, j), and `r ≤ c` when `i == j`.
    #[inline(always)]
    pub fn position(&self, k: u32, j: u32, r: usize, c: usize) -> usize {
        self.col_ptr[3 * j as usize + c] + 3 * k as usize + r
    }
}

/// Per element, the block index of every control-point pair (a ≤ b in local order).
#[derive(Clone, Debug)]
pub struct ScatterMap {
    start: Vec<usize>,
    block: Vec<u32>,
}

impl ScatterMap {
    pub fn new(surface: &LoopSurface, pattern: &HessianPattern) -> Self {
        let mut start = Vec::with_capacity(surface.n_elements() + 1);
        let mut block = Vec::new();
        for e in 0..surface.n_elements() {
            start.push(block.len());
            let ctrl = surface.control_points(e);
            for a in 0..ctrl.len() {
                for b in a..ctrl.len() {
                    let (i, j) = (ctrl[a].min(ctrl[b]), ctrl[a].max(ctrl[b]));
                    block.push(pattern.block_index(i, j));
                }
            }
        }
        start.push(block.len());
        ScatterMap { start, block }
    }

    /// Block indices of element e's pairs, in the order (0,0), (0,1), …, (0,n−1), (1,1), …
    #[inline(always)]
    pub fn element(&self, e: usize) -> &[u32] {
        &self.block[self.start[e]..self.start[e + 1]]
    }
}
