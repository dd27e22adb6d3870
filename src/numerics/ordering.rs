//! Fill-reducing orderings of a sparse symmetric matrix for its LDLᵀ factorization.
//!
//! The fill of `P A Pᵀ = L D Lᵀ` and the work of the factorization depend on the
//! elimination order P alone. Two orderings are offered:
//!
//! - *Nested dissection* ([`nested_dissection`]): METIS's `NodeND` (multilevel
//!   vertex separators, George's nested dissection with minimum-degree ordering of
//!   the small leaves). On a 2-manifold net of n vertices the separators have
//!   O(√n) vertices, so nnz(L) = O(n log n) and the work O(n^{3/2}) (George 1973;
//!   Lipton, Rose and Tarjan 1979), against the larger constants of minimum degree
//!   on the same graphs.
//! - *Approximate minimum degree* (AMD, faer's built-in): cheaper to compute, and on
//!   small matrices as good or better; [`Ordering::Automatic`] keeps it there.
//!
//! Both act on a *quotient graph*: the unknowns come in consecutive groups (the
//! three coordinates of a control point, or the one or three coordinates of a
//! vertex in a reduced space), every group is one graph node, weighted by its size,
//! and two nodes are adjacent when some stored entry couples their groups. The
//! order of the nodes is expanded to the unknowns group by group. Ordering the
//! quotient graph instead of the scalar one is what METIS's own compression of
//! identical adjacency lists would do for the control-point Hessian (its 3 × 3
//! blocks are dense), with a graph nine times smaller to build and partition.
//!
//! METIS runs with a fixed seed, so the ordering — and everything computed from it —
//! depends on the pattern alone: never on the machine's thread count or the run.
//! Its random-number state is one process-wide static of GKlib's (not thread-local),
//! which every `NodeND` call reseeds and draws from; two calls on two threads would
//! race on it and each draw the other's numbers. The calls are therefore serialized
//! ([`METIS_RANDOM_STATE`]).
//!
//! The module knows nothing of meshes: it takes the upper-triangular CSC pattern
//! that [`super::linear::SymmetricFactor`] takes, and the group boundaries.

/// Held for every METIS call: GKlib's random-number state is a process-wide static.
static METIS_RANDOM_STATE: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Which fill-reducing ordering a symbolic analysis uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ordering {
    /// Approximate minimum degree on the scalar pattern (faer).
    Amd,
    /// METIS `NodeND` on the quotient graph of the groups.
    NestedDissection,
    /// Nested dissection from [`AUTOMATIC_MIN_UNKNOWNS`] unknowns on, AMD below.
    Automatic,
}

impl Ordering {
    /// The ordering [`Ordering::Automatic`] stands for at `n` unknowns.
    pub fn resolve(self, n: usize) -> Ordering {
        match self {
            Ordering::Automatic if n >= AUTOMATIC_MIN_UNKNOWNS => Ordering::NestedDissection,
            Ordering::Automatic => Ordering::Amd,
            other => other,
        }
    }

    /// The name used in reports ("amd", "nested-dissection").
    pub fn name(self) -> &'static str {
        match self {
            Ordering::Amd => "amd",
            Ordering::NestedDissection => "nested-dissection",
            Ordering::Automatic => "automatic",
        }
    }
}

/// Below this many unknowns [`Ordering::Automatic`] uses AMD: there its factor is as
/// small as nested dissection's, or smaller, and it is computed faster (measured on
/// the control-point Hessians of icosphere levels 2-6 by `cargo bench --bench
/// linear`; validation/PERFORMANCE.md).
pub const AUTOMATIC_MIN_UNKNOWNS: usize = 6_000;

/// Why an ordering could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OrderingError {
    #[error("groups of unknowns: {0}")]
    Groups(&'static str),
    #[error("the quotient graph has {0} nodes or edges, more than METIS's 32-bit indices hold")]
    TooLarge(usize),
    #[error("METIS_NodeND returned status {0}")]
    Metis(i32),
}

/// A permutation of 0..n: `forward[k]` is the old index of the unknown eliminated
/// k-th, `inverse[forward[k]] = k`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Permutation {
    pub forward: Vec<usize>,
    pub inverse: Vec<usize>,
}

impl Permutation {
    /// Whether `forward` and `inverse` are mutually inverse permutations of 0..n.
    pub fn is_valid(&self) -> bool {
        let n = self.forward.len();
        self.inverse.len() == n
            && self
                .forward
                .iter()
                .enumerate()
                .all(|(k, &old)| old < n && self.inverse[old] == k)
    }
}

/// The quotient graph of a symmetric pattern in METIS's CSR form: the neighbours of
/// node g are `adjacency[offsets[g]..offsets[g + 1]]` (no self loops, each edge in
/// both directions), its weight the size of its group.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct QuotientGraph {
    pub offsets: Vec<i32>,
    pub adjacency: Vec<i32>,
    pub weights: Vec<i32>,
}

impl QuotientGraph {
    pub fn n_nodes(&self) -> usize {
        self.weights.len()
    }

    /// Builds the graph of the groups `groups[g]..groups[g + 1]` (strictly
    /// increasing from 0 to n) of the `n × n` upper-CSC pattern (`col_ptr`,
    /// `row_idx`).
    pub fn new(
        col_ptr: &[usize],
        row_idx: &[usize],
        groups: &[usize],
    ) -> Result<Self, OrderingError> {
        let n = col_ptr.len().saturating_sub(1);
        check_groups(n, groups)?;
        let ng = groups.len() - 1;
        let to_i32 = |x: usize| i32::try_from(x).map_err(|_| OrderingError::TooLarge(x));
        let mut group_of = vec![0u32; n];
        for g in 0..ng {
            group_of[groups[g]..groups[g + 1]].fill(g as u32);
        }
        // Upper neighbours (h < g) of each group, deduplicated with a marker.
        let mut mark = vec![u32::MAX; ng];
        let mut upper_start = Vec::with_capacity(ng + 1);
        let mut upper: Vec<u32> = Vec::new();
        let mut degree = vec![0usize; ng];
        for g in 0..ng {
            upper_start.push(upper.len());
            for j in groups[g]..groups[g + 1] {
                for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                    let h = group_of[i];
                    if h as usize != g && mark[h as usize] != g as u32 {
                        mark[h as usize] = g as u32;
                        upper.push(h);
                        degree[g] += 1;
                        degree[h as usize] += 1;
                    }
                }
            }
        }
        upper_start.push(upper.len());
        let mut offsets = Vec::with_capacity(ng + 1);
        let mut total = 0usize;
        for &d in &degree {
            offsets.push(to_i32(total)?);
            total += d;
        }
        offsets.push(to_i32(total)?);
        let mut fill: Vec<usize> = offsets[..ng].iter().map(|&o| o as usize).collect();
        let mut adjacency = vec![0i32; total];
        for g in 0..ng {
            for &h in &upper[upper_start[g]..upper_start[g + 1]] {
                adjacency[fill[g]] = h as i32;
                fill[g] += 1;
                adjacency[fill[h as usize]] = g as i32;
                fill[h as usize] += 1;
            }
        }
        let weights = (0..ng)
            .map(|g| to_i32(groups[g + 1] - groups[g]))
            .collect::<Result<_, _>>()?;
        Ok(QuotientGraph {
            offsets,
            adjacency,
            weights,
        })
    }

    /// METIS `NodeND` (fixed seed): the nodes in elimination order.
    ///
    /// Holds [`METIS_RANDOM_STATE`] for the call (module doc).
    pub fn nested_dissection(&self) -> Result<Vec<usize>, OrderingError> {
        let ng = self.n_nodes();
        if ng <= 2 || self.adjacency.is_empty() {
            return Ok((0..ng).collect());
        }
        let mut nvtxs = i32::try_from(ng).map_err(|_| OrderingError::TooLarge(ng))?;
        let mut options: [metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize] =
            [0; metis_sys::METIS_NOPTIONS as usize];
        let mut xadj = self.offsets.clone();
        let mut adjncy = self.adjacency.clone();
        let mut vwgt = self.weights.clone();
        let mut perm: Vec<metis_sys::idx_t> = vec![0; ng];
        let mut iperm: Vec<metis_sys::idx_t> = vec![0; ng];
        // A panic elsewhere while holding the lock leaves METIS's state as valid as
        // any call leaves it (each call reseeds), so a poisoned lock is still usable.
        let _random_state = METIS_RANDOM_STATE
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // SAFETY: every array has the length METIS reads (nvtxs + 1 offsets, the
        // adjacency they index, nvtxs weights and outputs, METIS_NOPTIONS options),
        // all indices are in range by construction, METIS keeps no pointer, and the
        // lock above makes this the only call touching GKlib's static state.
        let status = unsafe {
            metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
            options[metis_sys::moptions_et_METIS_OPTION_SEED as usize] = 1;
            metis_sys::METIS_NodeND(
                &mut nvtxs,
                xadj.as_mut_ptr(),
                adjncy.as_mut_ptr(),
                vwgt.as_mut_ptr(),
                options.as_mut_ptr(),
                perm.as_mut_ptr(),
                iperm.as_mut_ptr(),
            )
        };
        if status != metis_sys::rstatus_et_METIS_OK {
            return Err(OrderingError::Metis(status));
        }
        Ok(perm.into_iter().map(|p| p as usize).collect())
    }
}

/// `groups` must run strictly increasing from 0 to n.
fn check_groups(n: usize, groups: &[usize]) -> Result<(), OrderingError> {
    if groups.first() != Some(&0) || groups.last() != Some(&n) {
        return Err(OrderingError::Groups("must start at 0 and end at n"));
    }
    if groups.windows(2).any(|w| w[0] >= w[1]) {
        return Err(OrderingError::Groups("must be strictly increasing"));
    }
    Ok(())
}

/// Nested-dissection ordering of the unknowns of the upper-CSC pattern (`col_ptr`,
/// `row_idx`) whose groups are `groups` (module doc).
pub fn nested_dissection(
    col_ptr: &[usize],
    row_idx: &[usize],
    groups: &[usize],
) -> Result<Permutation, OrderingError> {
    let graph = QuotientGraph::new(col_ptr, row_idx, groups)?;
    let order = graph.nested_dissection()?;
    Ok(expand(&order, groups))
}

/// The node order expanded to the unknowns, group by group.
fn expand(order: &[usize], groups: &[usize]) -> Permutation {
    let n = *groups.last().unwrap_or(&0);
    let mut forward = Vec::with_capacity(n);
    for &g in order {
        forward.extend(groups[g]..groups[g + 1]);
    }
    let mut inverse = vec![0; n];
    for (k, &old) in forward.iter().enumerate() {
        inverse[old] = k;
    }
    Permutation { forward, inverse }
}

/// Groups of `size` consecutive unknowns (the last may be smaller): `[0, size, 2
/// size, …, n]`.
pub fn uniform_groups(n: usize, size: usize) -> Vec<usize> {
    let size = size.max(1);
    let mut g: Vec<usize> = (0..n).step_by(size).collect();
    g.push(n);
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Upper CSC of the 5-point Laplacian pattern on an m × m grid, `b` unknowns per
    /// grid point (dense blocks).
    fn grid(m: usize, b: usize) -> (Vec<usize>, Vec<usize>) {
        let node = |x: usize, y: usize| x + m * y;
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        for y in 0..m {
            for x in 0..m {
                let g = node(x, y);
                let mut nb = Vec::new();
                if y > 0 {
                    nb.push(node(x, y - 1));
                }
                if x > 0 {
                    nb.push(node(x - 1, y));
                }
                for c in 0..b {
                    for &h in &nb {
                        row_idx.extend((0..b).map(|r| b * h + r));
                    }
                    row_idx.extend((0..=c).map(|r| b * g + r));
                    col_ptr.push(row_idx.len());
                }
            }
        }
        (col_ptr, row_idx)
    }

    #[test]
    fn quotient_graph_of_blocks_is_the_grid() {
        let (cp, ri) = grid(4, 3);
        let g = QuotientGraph::new(&cp, &ri, &uniform_groups(48, 3)).unwrap();
        assert_eq!(g.n_nodes(), 16);
        // 2 m (m − 1) edges, both directions.
        assert_eq!(g.adjacency.len(), 2 * 24);
        assert!(g.weights.iter().all(|&w| w == 3));
        // Corner (0, 0) touches (1, 0) and (0, 1) only.
        let mut n0: Vec<i32> = g.adjacency[g.offsets[0] as usize..g.offsets[1] as usize].to_vec();
        n0.sort();
        assert_eq!(n0, vec![1, 4]);
    }

    #[test]
    fn nested_dissection_is_a_permutation_and_reproducible() {
        let (cp, ri) = grid(30, 3);
        let groups = uniform_groups(2700, 3);
        let p = nested_dissection(&cp, &ri, &groups).unwrap();
        assert!(p.is_valid());
        assert_eq!(p.forward.len(), 2700);
        // Each group stays contiguous and in its own order.
        for k in (0..2700).step_by(3) {
            assert_eq!(p.forward[k] % 3, 0);
            assert_eq!(p.forward[k + 1], p.forward[k] + 1);
            assert_eq!(p.forward[k + 2], p.forward[k] + 2);
        }
        assert_eq!(p, nested_dissection(&cp, &ri, &groups).unwrap());
        assert_ne!(p.forward, (0..2700).collect::<Vec<_>>());
    }

    #[test]
    fn bad_groups_are_errors() {
        let (cp, ri) = grid(3, 1);
        assert!(QuotientGraph::new(&cp, &ri, &[0, 4, 4, 9]).is_err());
        assert!(QuotientGraph::new(&cp, &ri, &[0, 4, 8]).is_err());
        assert!(QuotientGraph::new(&cp, &ri, &[1, 9]).is_err());
    }

    #[test]
    fn validity_check_catches_broken_permutations() {
        let good = Permutation {
            forward: vec![2, 0, 1],
            inverse: vec![1, 2, 0],
        };
        assert!(good.is_valid());
        let bad = Permutation {
            forward: vec![2, 0, 0],
            inverse: vec![1, 2, 0],
        };
        assert!(!bad.is_valid());
    }
}
