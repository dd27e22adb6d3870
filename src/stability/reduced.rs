//! The space of shape perturbations that stability is decided on, and the Hessian,
//! mass and constraints restricted to it (see the module doc of [`super`] for why).
//!
//! A perturbation is `u = T q`: on a fluid vertex (control point of no solid element,
//! [`Vesicle::fluid_vertices`]) one coordinate φ_i, the displacement φ_i n_i along
//! the limit-surface normal at the vertex; on a solid vertex three coordinates, the
//! full displacement. T has orthonormal columns per vertex, so `q = Tᵀ u` is the
//! M-orthogonal projection of a full displacement onto the space (M is a multiple of
//! I₃ per vertex).
//!
//! The reduced Hessian `H_T = Tᵀ ∇²L T` keeps the block structure of the
//! control-point Hessian ([`HessianPattern`]) with d_I ∈ {1, 3} rows per block, so
//! its upper-CSC pattern and the scatter of every 3×3 block are fixed per mesh and
//! solid domain: block (I, J), I < J, lands in column o_J + c at rows o_I + r,
//! which sit at `col_ptr[o_J + c] + offset(I, J) + r` with offset(I, J) the number
//! of reduced rows of the block rows above I in that column. The diagonal block is
//! last in its column, rows o_J + r for r ≤ c.

use crate::assembly::HessianPattern;
use crate::model::Vesicle;
use crate::numerics::linear::{FactorError, SymmetricFactor};
use crate::numerics::ordering::Ordering;
use nalgebra::{Matrix3, Vector3};

/// The map T between reduced and full (control-point) coordinates, and the reduced
/// Hessian's upper-CSC pattern.
#[derive(Clone, Debug)]
pub struct ReducedSpace {
    /// Vertex v carries three coordinates (solid) instead of one (normal).
    full: Vec<bool>,
    /// First reduced coordinate of each vertex (and the dimension last).
    offset: Vec<usize>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Per block of the control-point pattern (its order), the reduced rows above it
    /// in its column.
    block_offset: Vec<usize>,
}

impl ReducedSpace {
    pub fn new(vesicle: &Vesicle) -> Self {
        let pattern = vesicle.assembler.pattern();
        let full: Vec<bool> = vesicle.fluid_vertices().iter().map(|f| !f).collect();
        let nv = full.len();
        let dofs = |v: usize| if full[v] { 3 } else { 1 };
        let mut offset = Vec::with_capacity(nv + 1);
        let mut n = 0;
        for v in 0..nv {
            offset.push(n);
            n += dofs(v);
        }
        offset.push(n);
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut block_offset = Vec::new();
        for j in 0..nv {
            let rows = pattern.block_rows(j);
            let mut above = 0;
            for &i in rows {
                block_offset.push(above);
                above += dofs(i as usize);
            }
            let (off, _diagonal) = rows.split_at(rows.len() - 1);
            for c in 0..dofs(j) {
                col_ptr.push(row_idx.len());
                for &i in off {
                    let i = i as usize;
                    row_idx.extend(offset[i]..offset[i] + dofs(i));
                }
                row_idx.extend(offset[j]..=offset[j] + c);
            }
        }
        col_ptr.push(row_idx.len());
        ReducedSpace {
            full,
            offset,
            col_ptr,
            row_idx,
            block_offset,
        }
    }

    /// Number of reduced coordinates.
    pub fn dim(&self) -> usize {
        self.offset[self.full.len()]
    }

    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// First reduced coordinate of each vertex, then the dimension: the groups of
    /// coordinates a fill-reducing ordering keeps together.
    pub fn vertex_offsets(&self) -> &[usize] {
        &self.offset
    }

    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// The symbolic LDLᵀ analysis of the reduced pattern (the automatic ordering on
    /// the vertices, each vertex's coordinates one node).
    pub fn symmetric_factor(&self) -> Result<SymmetricFactor, FactorError> {
        SymmetricFactor::with_ordering(
            self.dim(),
            self.col_ptr.clone(),
            self.row_idx.clone(),
            &self.offset,
            Ordering::Automatic,
        )
    }

    /// The value position of each reduced diagonal entry (last in its column).
    pub fn diagonal_positions(&self) -> Vec<usize> {
        (0..self.dim()).map(|j| self.col_ptr[j + 1] - 1).collect()
    }

    /// Whether vertex v carries all three displacement components.
    pub fn is_full(&self, v: usize) -> bool {
        self.full[v]
    }

    /// The columns of T at vertex v: n_v, or I₃.
    fn basis(&self, v: usize, normals: &[Vector3<f64>]) -> Matrix3<f64> {
        if self.full[v] {
            Matrix3::identity()
        } else {
            let n = normals[v];
            Matrix3::from_columns(&[n, Vector3::zeros(), Vector3::zeros()])
        }
    }

    /// Upper-CSC values of `H_T = Tᵀ H T` from the upper-CSC values of H on the
    /// control-point `pattern`.
    pub fn restrict_hessian(
        &self,
        pattern: &HessianPattern,
        full_values: &[f64],
        normals: &[Vector3<f64>],
        out: &mut [f64],
    ) {
        let mut block = 0;
        for j in 0..self.full.len() {
            let tj = self.basis(j, normals);
            let dj = self.offset[j + 1] - self.offset[j];
            for (k, &i) in pattern.block_rows(j).iter().enumerate() {
                let i = i as usize;
                let di = self.offset[i + 1] - self.offset[i];
                let h = Matrix3::from_fn(|a, b| {
                    let (a, b) = if i == j && a > b { (b, a) } else { (a, b) };
                    full_values[pattern.position(k as u32, j as u32, a, b)]
                });
                let reduced = self.basis(i, normals).transpose() * h * tj;
                let above = self.block_offset[block];
                block += 1;
                for c in 0..dj {
                    let start = self.col_ptr[self.offset[j] + c] + above;
                    let rows = if i == j { c + 1 } else { di };
                    for r in 0..rows {
                        out[start + r] = reduced[(r, c)];
                    }
                }
            }
        }
    }

    /// `q = Tᵀ u` for a full vector u (3 entries per vertex).
    pub fn restrict(&self, normals: &[Vector3<f64>], u: &[f64], q: &mut [f64]) {
        for v in 0..self.full.len() {
            let uv = Vector3::new(u[3 * v], u[3 * v + 1], u[3 * v + 2]);
            let o = self.offset[v];
            if self.full[v] {
                q[o..o + 3].copy_from_slice(uv.as_slice());
            } else {
                q[o] = normals[v].dot(&uv);
            }
        }
    }

    /// `u = T q` as one displacement per vertex.
    pub fn extend(&self, normals: &[Vector3<f64>], q: &[f64]) -> Vec<Vector3<f64>> {
        (0..self.full.len())
            .map(|v| {
                let o = self.offset[v];
                if self.full[v] {
                    Vector3::new(q[o], q[o + 1], q[o + 2])
                } else {
                    q[o] * normals[v]
                }
            })
            .collect()
    }

    /// The diagonal of `M_T = Tᵀ M T` for the lumped mass m_v I₃ per vertex.
    pub fn restrict_mass(&self, areas: &[f64]) -> Vec<f64> {
        let mut mass = vec![0.0; self.dim()];
        for (v, &m) in areas.iter().enumerate() {
            mass[self.offset[v]..self.offset[v + 1]].fill(m);
        }
        mass
    }
}
