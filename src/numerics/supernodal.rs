//! Numeric supernodal LDLᵀ, parallel over independent subtrees of the elimination
//! tree, on faer's symbolic analysis and in faer's storage of L (so that faer's
//! solves read it). Used for nested-dissection orders, whose trees split into
//! independent subtrees (`super::linear` chooses).
//!
//! With the fill-reducing order P, `B = P A Pᵀ = L D Lᵀ` is computed left-looking
//! supernode by supernode: a supernode s (columns `s₀..s₁` of L, all with the row
//! pattern `s₀..s₁ ∪ R_s`) gathers B's entries in its columns, subtracts the update
//! `L_d,rows D_d L_d,colsᵀ` of every earlier supernode d whose pattern meets
//! `s₀..s₁`, factors its dense diagonal block `L_ss D_s L_ssᵀ` and solves for the
//! rows below, `L_Rs = B̃_Rs L_ss⁻ᵀ D_s⁻¹`. Unpivoted, as faer's own kernel.
//!
//! A supernode reads only its descendants in the supernodal elimination tree, so
//! disjoint subtrees are independent. A *top* set is taken greedily (the supernode
//! of largest subtree work first, its children then candidates, until every
//! remaining subtree holds at most 1/16 of the estimated flops); the remaining
//! subtrees are divided into [`LISTS`] lists (largest first to the least loaded),
//! and the lists run in parallel, each one's supernodes in ascending order. Then the
//! top supernodes, in ascending order, each with its columns cut into [`LISTS`]
//! fixed chunks that receive their part of every update in parallel (the update
//! products are split by columns, so no flop is repeated); its dense diagonal block
//! is then factored on one thread, and the solve for its rows below is split into
//! [`LISTS`] fixed chunks of rows that run in parallel. On a net's
//! nested-dissection order the top is the first separators, which receive most of
//! the flops of a left-looking factorization.
//!
//! faer's own supernodal kernel visits the supernodes one after another and splits
//! only the dense work inside each one among threads; the two kernels' times, on
//! one and two threads, are compared by `cargo bench --bench linear`
//! (validation/PERFORMANCE.md), their results by tests/linear.rs.
//!
//! # Reproducibility
//! Every dense kernel here runs sequentially, and the lists, the top set, the column
//! and row chunks and the order of every update are fixed by the symbolic analysis alone:
//! only which thread runs a list or a chunk depends on the pool. So the bits of L do
//! not depend on the thread count (tests/linear.rs compares every pivot and a
//! solve, one thread against two).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::{self as dense_ldlt, LdltError, LdltRegularization};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::triangular_solve::solve_unit_lower_triangular_in_place;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

const NONE: usize = usize::MAX;

/// What a numeric factorization needs beyond faer's symbolic structure: where B's
/// entries land in L, which supernodes update which, and the work of each.
pub struct Plan {
    n: usize,
    /// Supernode s holds the columns `begin[s]..begin[s + 1]`.
    begin: Vec<usize>,
    /// `updaters[updater_ptr[s]..updater_ptr[s + 1]]`: the supernodes d < s whose row
    /// pattern meets the columns of s, ascending.
    updater_ptr: Vec<usize>,
    updaters: Vec<usize>,
    /// The entries of A (indices into the upper-CSC values) that land in supernode s
    /// (`entry_ptr[s]..entry_ptr[s + 1]`), with their offsets in s's block of L.
    entry_ptr: Vec<usize>,
    entry_source: Vec<usize>,
    entry_offset: Vec<usize>,
    parent: Vec<usize>,
    /// Estimated flops of factoring supernode s (its updates received included).
    work: Vec<f64>,
    /// The widest supernode, for the dense factorization's scratch.
    max_columns: usize,
    /// Rows of supernode s below its own columns.
    pattern_len: Vec<usize>,
    schedule: Schedule,
}

impl Plan {
    /// The plan for the upper-CSC pattern (`col_ptr`, `row_idx`) of A ordered by
    /// `inverse` (`inverse[k]`: the elimination position of unknown k).
    pub fn new(
        symbolic: &SymbolicSupernodalCholesky<usize>,
        col_ptr: &[usize],
        row_idx: &[usize],
        inverse: Option<&[usize]>,
    ) -> Plan {
        let n = symbolic.nrows();
        let ns = symbolic.n_supernodes();
        // Supernode s holds the columns begin[s]..begin[s + 1].
        let begin: Vec<usize> = symbolic
            .supernode_begin()
            .iter()
            .copied()
            .chain([n])
            .collect();
        let mut column_supernode = vec![0; n];
        for s in 0..ns {
            column_supernode[begin[s]..begin[s + 1]].fill(s);
        }
        let pattern = |s: usize| symbolic.supernode(s).pattern();
        let parent = (0..ns)
            .map(|s| pattern(s).first().map_or(NONE, |&r| column_supernode[r]))
            .collect();

        // Which supernodes each d updates: the distinct supernodes of its rows.
        let mut updated_by = vec![Vec::new(); ns];
        let mut work = vec![0.0; ns];
        let mut max_columns = 0;
        for d in 0..ns {
            let dp = pattern(d);
            let d_cols = begin[d + 1] - begin[d];
            max_columns = max_columns.max(d_cols);
            let rows = (d_cols + dp.len()) as f64;
            work[d] += d_cols as f64 * rows * rows;
            let mut k = 0;
            while k < dp.len() {
                let s = column_supernode[dp[k]];
                let mid = dp[k..].partition_point(|&r| r < begin[s + 1]);
                let below = dp.len() - k;
                updated_by[s].push(d);
                work[s] += 2.0 * (below * mid * d_cols) as f64;
                k += mid;
            }
        }
        let mut updater_ptr = Vec::with_capacity(ns + 1);
        updater_ptr.push(0);
        let mut updaters = Vec::new();
        for list in &updated_by {
            updaters.extend_from_slice(list);
            updater_ptr.push(updaters.len());
        }

        // Each stored entry of the upper triangle, mapped to its place in L's lower
        // triangle: column min(p_i, p_j) of supernode s, row max(p_i, p_j).
        let position = |k: usize| inverse.map_or(k, |inv| inv[k]);
        let val_ptr = symbolic.col_ptr_for_val();
        let mut placed: Vec<(usize, usize, usize)> = Vec::with_capacity(row_idx.len());
        for j in 0..n {
            for (p, &i) in row_idx
                .iter()
                .enumerate()
                .take(col_ptr[j + 1])
                .skip(col_ptr[j])
            {
                let (a, b) = (position(i), position(j));
                let (col, row) = (a.min(b), a.max(b));
                let s = column_supernode[col];
                let s_cols = begin[s + 1] - begin[s];
                let sp = pattern(s);
                let local_row = if row < begin[s + 1] {
                    row - begin[s]
                } else {
                    s_cols + sp.partition_point(|&r| r < row)
                };
                let rows = s_cols + sp.len();
                let offset = (col - begin[s]) * rows + local_row;
                debug_assert!(val_ptr[s] + offset < val_ptr[s + 1]);
                placed.push((s, p, offset));
            }
        }
        placed.sort_unstable_by_key(|&(s, p, _)| (s, p));
        let mut entry_ptr = vec![0; ns + 1];
        for &(s, _, _) in &placed {
            entry_ptr[s + 1] += 1;
        }
        for s in 0..ns {
            entry_ptr[s + 1] += entry_ptr[s];
        }
        let pattern_len = (0..ns).map(|s| pattern(s).len()).collect();
        let mut plan = Plan {
            n,
            begin,
            updater_ptr,
            updaters,
            entry_ptr,
            entry_source: placed.iter().map(|e| e.1).collect(),
            entry_offset: placed.iter().map(|e| e.2).collect(),
            parent,
            work,
            max_columns,
            pattern_len,
            schedule: Schedule::default(),
        };
        plan.schedule = plan.schedule();
        plan
    }

    /// The division of the supernodes into [`LISTS`] lists of whole subtrees and the
    /// top set ([`Schedule`]): the same for every thread count.
    fn schedule(&self) -> Schedule {
        let ns = self.parent.len();
        let mut subtree = self.work.clone();
        let mut children = vec![Vec::new(); ns];
        let mut roots = Vec::new();
        for s in 0..ns {
            match self.parent[s] {
                NONE => roots.push(s),
                p => {
                    subtree[p] += subtree[s];
                    children[p].push(s);
                }
            }
        }
        let total: f64 = roots.iter().map(|&r| subtree[r]).sum();
        let small_enough = total / (4 * LISTS) as f64;
        let mut open = roots;
        let mut top = Vec::new();
        while let Some((k, &s)) = open
            .iter()
            .enumerate()
            .max_by(|a, b| subtree[*a.1].total_cmp(&subtree[*b.1]).then(b.1.cmp(a.1)))
        {
            if subtree[s] <= small_enough {
                break;
            }
            open.swap_remove(k);
            top.push(s);
            open.extend_from_slice(&children[s]);
        }
        // Largest subtree first to the least loaded list.
        open.sort_by(|a, b| subtree[*b].total_cmp(&subtree[*a]).then(a.cmp(b)));
        let mut load = [0.0_f64; LISTS];
        let mut lists: Vec<Vec<usize>> = vec![Vec::new(); LISTS];
        for root in open {
            let k = (0..LISTS)
                .min_by(|&a, &b| load[a].total_cmp(&load[b]))
                .unwrap_or(0);
            load[k] += subtree[root];
            let mut stack = vec![root];
            while let Some(s) = stack.pop() {
                lists[k].push(s);
                stack.extend_from_slice(&children[s]);
            }
        }
        for list in &mut lists {
            list.sort_unstable();
        }
        top.sort_unstable();
        Schedule { lists, top }
    }

    fn updaters_of(&self, s: usize) -> &[usize] {
        &self.updaters[self.updater_ptr[s]..self.updater_ptr[s + 1]]
    }
}

/// How many lists of subtrees the supernodes below the top are divided into, and
/// column chunks each top supernode: fixed, so that the arithmetic (and the bits of
/// L) is the same for every thread count; four keeps two threads balanced.
pub const LISTS: usize = 4;

/// The supernodes in [`LISTS`] lists of whole subtrees (each factored in ascending
/// order by one thread) and the top set, factored afterwards in ascending order,
/// column chunks in parallel (module doc).
#[derive(Default)]
struct Schedule {
    lists: Vec<Vec<usize>>,
    top: Vec<usize>,
}

/// One list's buffers.
pub struct Scratch {
    local_row: Vec<usize>,
    update: Vec<f64>,
    scaled: Vec<f64>,
    /// The places in the target block of an updater's rows.
    local: Vec<usize>,
    dense: MemBuffer,
}

impl Scratch {
    /// The buffers of each of the [`LISTS`] lists.
    pub fn for_lists(plan: &Plan) -> Vec<Scratch> {
        (0..LISTS)
            .map(|_| Scratch {
                local_row: vec![0; plan.n],
                update: Vec::new(),
                scaled: Vec::new(),
                local: Vec::new(),
                dense: MemBuffer::new(dense_ldlt::cholesky_in_place_scratch::<f64>(
                    plan.max_columns,
                    Par::Seq,
                    Default::default(),
                )),
            })
            .collect()
    }
}

/// L's values, written by one thread per supernode and read by its ancestors only
/// after that thread has finished it.
struct SharedValues<'a> {
    ptr: *mut f64,
    len: usize,
    /// Supernode s's block is `val_ptr[s]..val_ptr[s + 1]`.
    val_ptr: &'a [usize],
}

// SAFETY: the schedule gives every supernode's block of L to exactly one thread, and
// a block is read (by an ancestor's update) only after its writer has finished: a
// subtree's supernodes are factored in ascending order by one thread, and the top
// only after every subtree (the rayon join orders the writes before the reads).
unsafe impl Sync for SharedValues<'_> {}

impl SharedValues<'_> {
    /// Supernode s's block. SAFETY: no other reference to it may be live (see the
    /// Sync impl).
    #[allow(clippy::mut_from_ref)]
    unsafe fn block_mut(&self, s: usize) -> &mut [f64] {
        let (a, b) = (self.val_ptr[s], self.val_ptr[s + 1]);
        assert!(a <= b && b <= self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(a), b - a)
    }
    /// Supernode s's block. SAFETY: it must not be written while the slice is live.
    unsafe fn block(&self, s: usize) -> &[f64] {
        let (a, b) = (self.val_ptr[s], self.val_ptr[s + 1]);
        assert!(a <= b && b <= self.len);
        std::slice::from_raw_parts(self.ptr.add(a), b - a)
    }
}

/// Factors A (upper-CSC `values` on the plan's pattern) into `l_values` in faer's
/// supernodal storage, on the current rayon pool. On a zero pivot, the smallest such
/// column (in elimination order) reached.
pub fn factor(
    symbolic: &SymbolicSupernodalCholesky<usize>,
    plan: &Plan,
    scratch: &mut [Scratch],
    values: &[f64],
    l_values: &mut [f64],
) -> Result<(), usize> {
    assert_eq!(l_values.len(), symbolic.len_val());
    assert_eq!(scratch.len(), LISTS);
    let schedule = &plan.schedule;
    let shared = SharedValues {
        ptr: l_values.as_mut_ptr(),
        len: l_values.len(),
        val_ptr: symbolic.col_ptr_for_val(),
    };
    let shared = &shared;
    let outcomes: Vec<Result<(), usize>> = schedule
        .lists
        .par_iter()
        .zip(scratch.par_iter_mut())
        .map(|(list, scr)| {
            list.iter().try_for_each(|&s| {
                let mut block = gather(plan, s, values, shared);
                let updaters = plan.updaters_of(s);
                receive(symbolic, plan, s, updaters, shared, block.rb_mut(), 0, scr);
                factor_diagonal(plan, s, block, scr, 1)
            })
        })
        .collect();
    if let Some(first) = outcomes.iter().filter_map(|r| r.err()).min() {
        return Err(first);
    }
    // A top supernode's columns in LISTS fixed chunks: each chunk receives every
    // update (in the same order as unchunked) in its own columns, so the chunks run in
    // parallel and every entry's sum is the same for any thread count.
    for &s in &schedule.top {
        let block = gather(plan, s, values, shared);
        let cols = block.ncols();
        let mut chunks = Vec::with_capacity(LISTS);
        let mut rest = block;
        let mut first = 0;
        for k in 0..LISTS {
            let width = (cols - first) / (LISTS - k);
            let (chunk, tail) = rest.split_at_col_mut(width);
            chunks.push((first, chunk));
            rest = tail;
            first += width;
        }
        chunks
            .into_par_iter()
            .zip(scratch.par_iter_mut())
            .for_each(|((first, chunk), scr)| {
                receive(
                    symbolic,
                    plan,
                    s,
                    plan.updaters_of(s),
                    shared,
                    chunk,
                    first,
                    scr,
                );
            });
        // SAFETY: the chunks above are done; s is this thread's alone.
        let block = gather_again(plan, s, shared);
        factor_diagonal(plan, s, block, &mut scratch[0], LISTS)?;
    }
    Ok(())
}

/// Supernode s's block of L (rows: its columns, then its pattern), set to B's entries.
fn gather<'a>(plan: &Plan, s: usize, values: &[f64], shared: &'a SharedValues) -> MatMut<'a, f64> {
    let cols = plan.begin[s + 1] - plan.begin[s];
    let rows = cols + plan.pattern_len[s];
    // SAFETY: supernode s is written by one thread alone (Schedule).
    let block = unsafe { shared.block_mut(s) };
    block.fill(0.0);
    for e in plan.entry_ptr[s]..plan.entry_ptr[s + 1] {
        block[plan.entry_offset[e]] = values[plan.entry_source[e]];
    }
    MatMut::from_column_major_slice_mut(block, rows, cols)
}

/// Supernode s's block as it is.
fn gather_again<'a>(plan: &Plan, s: usize, shared: &'a SharedValues) -> MatMut<'a, f64> {
    let cols = plan.begin[s + 1] - plan.begin[s];
    let rows = cols + plan.pattern_len[s];
    // SAFETY: supernode s is written by one thread alone (Schedule).
    let block = unsafe { shared.block_mut(s) };
    MatMut::from_column_major_slice_mut(block, rows, cols)
}

/// Subtracts from `target` — the columns `first..first + target.ncols()` of
/// supernode s's block — their part of the updates `L_d,rows D_d L_d,colsᵀ` of the
/// finished supernodes `updaters`, in that order.
#[allow(clippy::too_many_arguments)]
fn receive(
    symbolic: &SymbolicSupernodalCholesky<usize>,
    plan: &Plan,
    s: usize,
    updaters: &[usize],
    shared: &SharedValues,
    mut target: MatMut<'_, f64>,
    first: usize,
    scr: &mut Scratch,
) {
    let begin = &plan.begin;
    let (s0, s1) = (begin[s], begin[s + 1]);
    let s_cols = s1 - s0;
    let (c0, c1) = (s0 + first, s0 + first + target.ncols());
    if c0 == c1 {
        return;
    }
    for (i, &row) in symbolic.supernode(s).pattern().iter().enumerate() {
        scr.local_row[row] = s_cols + i;
    }
    for &d in updaters {
        let d_cols = begin[d + 1] - begin[d];
        let d_pattern = symbolic.supernode(d).pattern();
        let d_rows = d_cols + d_pattern.len();
        // The rows of d in the chunk's columns, c0..c1.
        let start = d_pattern.partition_point(|&r| r < c0);
        let mid = d_pattern[start..].partition_point(|&r| r < c1);
        if mid == 0 {
            continue;
        }
        // SAFETY: d is a descendant of s, finished before s is started (Schedule).
        let ld = unsafe { shared.block(d) };
        let ld = MatRef::from_column_major_slice(ld, d_rows, d_cols);
        let below = d_pattern.len() - start;
        let l_below = ld.subrows(d_cols + start, below);
        if scr.scaled.len() < mid * d_cols {
            scr.scaled.resize(mid * d_cols, 0.0);
        }
        if scr.update.len() < below * mid {
            scr.update.resize(below * mid, 0.0);
        }
        // (L_mid D_d), mid × d_cols.
        let mut scaled =
            MatMut::from_column_major_slice_mut(&mut scr.scaled[..mid * d_cols], mid, d_cols);
        for c in 0..d_cols {
            let pivot = ld[(c, c)];
            for r in 0..mid {
                scaled[(r, c)] = l_below[(r, c)] * pivot;
            }
        }
        // update = L_below (L_mid D_d)ᵀ: of its top mid × mid block, only the lower
        // triangle is needed.
        let mut update =
            MatMut::from_column_major_slice_mut(&mut scr.update[..below * mid], below, mid);
        let (update_top, update_bottom) = update.rb_mut().split_at_row_mut(mid);
        let (l_top, l_bottom) = l_below.split_at_row(mid);
        triangular::matmul(
            update_top,
            BlockStructure::TriangularLower,
            Accum::Replace,
            l_top,
            BlockStructure::Rectangular,
            scaled.rb().transpose(),
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
        matmul(
            update_bottom,
            Accum::Replace,
            l_bottom,
            scaled.rb().transpose(),
            1.0,
            Par::Seq,
        );
        // Each row's place in s's block, found once per updater rather than once per
        // entry; then each column of the update is subtracted through that map, by
        // plain slices (the same subtractions in the same order as entry by entry).
        let rows = &d_pattern[start..];
        scr.local.clear();
        scr.local.extend(rows.iter().map(|&row| {
            if row < s1 {
                row - s0
            } else {
                scr.local_row[row]
            }
        }));
        for (c, &col) in rows[..mid].iter().enumerate() {
            let target_col = target
                .rb_mut()
                .col_mut(col - c0)
                .try_as_col_major_mut()
                .expect("a supernode's block is column-major")
                .as_slice_mut();
            let update_col = &scr.update[c * below + c..(c + 1) * below];
            for (&local, &u) in scr.local[c..].iter().zip(update_col) {
                target_col[local] -= u;
            }
        }
    }
}

/// Factors the updated block of supernode s: `L_ss D_s L_ssᵀ` of its diagonal
/// block, then `L_Rs = B̃_Rs L_ss⁻ᵀ D_s⁻¹`, in faer's storage (D on the diagonal).
/// The rows below are solved in `parts` fixed chunks of rows, in parallel when
/// `parts` > 1: each row's solve is independent of the others, and the chunks
/// depend on the analysis alone, so the bits do not depend on the thread count.
fn factor_diagonal(
    plan: &Plan,
    s: usize,
    block: MatMut<'_, f64>,
    scr: &mut Scratch,
    parts: usize,
) -> Result<(), usize> {
    let s0 = plan.begin[s];
    let s_cols = plan.begin[s + 1] - s0;
    let (mut top, bottom) = block.split_at_row_mut(s_cols);
    dense_ldlt::cholesky_in_place(
        top.rb_mut(),
        LdltRegularization::default(),
        Par::Seq,
        MemStack::new(&mut scr.dense),
        Default::default(),
    )
    .map_err(|e| match e {
        LdltError::ZeroPivot { index } => s0 + index,
    })?;
    for c in 1..s_cols {
        for r in 0..c {
            top[(r, c)] = 0.0;
        }
    }
    let top = top.rb();
    let solve = |mut rows: MatMut<'_, f64>| {
        solve_unit_lower_triangular_in_place(top, rows.rb_mut().transpose_mut(), Par::Seq);
        for c in 0..s_cols {
            let inverse_pivot = top[(c, c)].recip();
            for r in 0..rows.nrows() {
                rows[(r, c)] *= inverse_pivot;
            }
        }
    };
    // One chunk (every supernode of the lists): no chunk vector to allocate.
    if parts == 1 {
        solve(bottom);
        return Ok(());
    }
    let mut chunks = Vec::with_capacity(parts);
    let mut rest = bottom;
    for k in 0..parts {
        let height = rest.nrows() / (parts - k);
        let (chunk, tail) = rest.split_at_row_mut(height);
        chunks.push(chunk);
        rest = tail;
    }
    chunks.into_par_iter().for_each(solve);
    Ok(())
}
