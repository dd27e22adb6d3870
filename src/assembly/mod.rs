//! Global assembly of energies, their gradients and the Hessian of a weighted sum
//! of them, into the fixed pattern of [`pattern::HessianPattern`].
//!
//! An [`Integrand`] is an energy density placed on the mesh: which elements it covers
//! and, per element and quadrature point, its density of the jet (with per-point
//! data such as a reference metric). For a list of integrands F_t the assembler
//! returns every value F_t, every gradient ∇F_t and the Hessian of Σ_t c_t F_t (the
//! Lagrangian of a constrained problem, with multipliers in c_t), in one pass over
//! the elements:
//!
//! ```text
//! j_q = Σ_I N_I(ξ_q) x_I,      F_t = Σ_e Σ_q w_q f_t(j_q),
//! ∇_I F_t = Σ_q w_q Σ_k N_{I,k} ∂f_t/∂j_k,
//! ∇²_IJ Σ c_t F_t = Σ_q Σ_{k,l} N_{I,k} N_{J,l} (Σ_t c_t w_q ∂²f_t/∂j_k∂j_l),
//! ```
//! where k, l run over the jet slots (x, a1, a2, a11, a12, a22) and N_{I,k} is the
//! matching basis jet entry. The density Hessians are summed per quadrature point
//! before the (costly) contraction with the basis, which is done once per point; a
//! term with c_t = 0 is not in that sum and is evaluated to first order only.
//!
//! # The element kernel
//! The contraction dominates the cost (about 6,000 multiply-adds per point of a
//! regular element), so it is shaped for SIMD rather than written block by block:
//! - Per component pair r ≤ c (six of them; r > c follows from the symmetry of the
//!   density Hessian, K^{cr} = (K^{rc})ᵀ) it is two small matrix products,
//!   `T^{rc} = H^{rc} N` and `K^{rc} += Nᵀ T^{rc}`, where H^{rc}_{kl} = H_{3k+r,3l+c}
//!   is 6 × 6 and N the 6 × n basis jet of the n control points. Only the upper part
//!   of K^{rr} is formed.
//! - Control points sit in lanes of 4 (padded with zero basis functions), and the
//!   kernel is instantiated per number of lane blocks (`KERNELS`), so every inner
//!   loop has a fixed trip count and stays in vector registers.
//! - Slot blocks of H that no term couples are skipped: the terms' slot squares
//!   leave x–a_αβ zero (the volume alone sees x).
//! - Multiply-adds are fused where the target has FMA (`.cargo/config.toml` builds
//!   for the native CPU); that changes round-off only, never the thread
//!   independence below.
//!
//! This needs about 4/5 of the multiplications of forming each 3×3 block K_ab
//! (a ≤ b) slot by slot; most of the gain is from vectorization. The tests
//! compare it with a direct, entry-by-entry contraction (`tests/assembly.rs`).
//!
//! # Parallel scatter and determinism
//! Elements are grouped into compact chunks of 128 neighbouring elements
//! ([`coloring::chunks`]), and chunks are coloured so that no two chunks of a colour
//! share a control point ([`coloring::color_chunks`]). Colours run one after the
//! other; the chunks of a colour run in parallel with rayon, each chunk's elements
//! in a fixed order by one task, writing without locks into entries no other task
//! of the colour touches. Every entry therefore receives its contributions in an
//! order fixed by the mesh alone, and results are bit-identical for any number of
//! threads (tested for 1 and 2). Chunks rather than single elements are coloured
//! for locality: consecutive elements of a chunk share most control points, so the
//! Hessian columns they add into stay in cache, whereas the elements of one
//! element colour are spread over the whole mesh. The global numbering is not
//! changed.
//!
//! # Several quadrature rules
//! An integrand may be integrated with its own rule ([`Integrand::quadrature`]): the
//! assembly is given one [`LoopSurface`] per rule, all on the same control net, and
//! element e runs through the points of each rule in turn, with the terms of that
//! rule only. The pattern, scatter map and colouring depend on the control net alone,
//! so the terms of all rules add into one workspace in the same single pass (used for
//! the reduced integration of the membrane, [`crate::model`]).
//!
//! Workspaces are allocated once ([`Assembler::workspace`]); an assembly allocates
//! only rayon's per-split scratch and one pointer per term.

pub mod coloring;
pub mod pattern;

pub use pattern::{HessianPattern, ScatterMap};

use crate::energy::{DensityDerivs, Order};
use crate::geometry::{Jet, JET_LEN};
use crate::subdivision::LoopSurface;
use nalgebra::Vector3;
use rayon::prelude::*;
use std::ops::Range;

/// An energy density placed on (part of) the mesh.
pub trait Integrand: Sync {
    /// Whether element e contributes.
    fn covers(&self, e: usize) -> bool;
    /// The jet slots the density depends on.
    fn slots(&self) -> Range<usize>;
    /// The rule the density is integrated with: an index into the surfaces given to
    /// [`Assembler::assemble_on`]; 0, the default, is the main rule.
    fn quadrature(&self) -> usize {
        0
    }
    /// Adds `scale · f` (and derivatives up to `order`) at element e, point q of its
    /// rule.
    fn accumulate(
        &self,
        e: usize,
        q: usize,
        jet: &Jet,
        order: Order,
        scale: f64,
        out: &mut DensityDerivs,
    );
}

/// Results of one assembly, allocated once by [`Assembler::workspace`].
#[derive(Clone, Debug)]
pub struct Assembly {
    /// F_t for each integrand.
    pub values: Vec<f64>,
    /// ∇F_t for each integrand (length 3 × vertices), if the order asked for it.
    pub gradients: Vec<Vec<f64>>,
    /// Upper-triangle CSC values of ∇²(Σ c_t F_t), if the order asked for it.
    pub hessian: Vec<f64>,
    element_values: Vec<f64>,
}

/// Precomputed pattern, scatter map and colouring of a mesh.
#[derive(Clone, Debug)]
pub struct Assembler {
    pattern: HessianPattern,
    scatter: ScatterMap,
    /// Compact groups of elements, each assembled in order by one task.
    chunks: Vec<Vec<u32>>,
    /// Chunk indices by colour: the chunks of a colour share no control point.
    colors: Vec<Vec<u32>>,
    max_control: usize,
}

/// Elements per chunk (see [`coloring::chunks`]): large enough that consecutive
/// elements reuse each other's Hessian columns, small enough that the columns of a
/// chunk fit in L2 and every colour still has many chunks to share among threads.
const CHUNK_ELEMENTS: usize = 128;

/// Width of the lane blocks of the element kernel. Control points are padded to a
/// multiple of it (with zero basis functions), so the inner loops of the contraction
/// run over fixed-width arrays that the compiler keeps in SIMD registers.
const LANES: usize = 4;
type Lane = [f64; LANES];
const ZERO: Lane = [0.0; LANES];

/// Largest number of lane blocks per element the kernel is instantiated for:
/// 32 control points, i.e. vertices of valence up to 26.
const MAX_LANE_BLOCKS: usize = 8;

/// Number of jet slots.
const SLOTS: usize = JET_LEN / 3;

/// Component pairs (r, c), r ≤ c, of the 3×3 blocks: the element Hessian is formed
/// as one control-point matrix K^{rc} per pair (see [`contract`]); those of r > c are
/// their transposes.
const COMPONENT_PAIRS: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// Index in [`COMPONENT_PAIRS`] of (r, c), r ≤ c.
#[inline(always)]
fn component_pair(r: usize, c: usize) -> usize {
    debug_assert!(r <= c);
    [[0, 1, 2], [1, 3, 4], [2, 4, 5]][r][c]
}

/// What every element of one assembly reads.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    /// One surface per quadrature rule, all on the same control net.
    surfaces: &'a [&'a LoopSurface],
    x: &'a [Vector3<f64>],
    terms: &'a [&'a dyn Integrand],
    coefs: &'a [f64],
    order: Order,
}

/// Where elements write: the workspace, shared by the tasks of one colour.
struct Outputs {
    gradients: Vec<Disjoint>,
    hessian: Disjoint,
    element_values: Disjoint,
}

/// Per-thread scratch of the element kernel, sized for the largest element; an
/// element with nb lane blocks uses the leading parts.
struct Scratch {
    term: DensityDerivs,
    combined: DensityDerivs,
    /// The element's control points, gathered once for all its quadrature points.
    x: Vec<Vector3<f64>>,
    /// `gradient[(3t + r) nb + j]`: component r of term t's element gradient at
    /// control points 4j..4j+4.
    gradient: Vec<Lane>,
    /// `blocks[(p n + a) nb + j]`: row a of K^{rc}, p = (r, c), at columns 4j..4j+4;
    /// for r = c only the lanes holding the columns b ≥ a are formed.
    blocks: Vec<Lane>,
    values: Vec<f64>,
}

/// A pointer that rayon tasks may share because the colouring makes their writes disjoint.
#[derive(Clone, Copy)]
struct Disjoint(*mut f64);
// SAFETY: the pointer is only dereferenced through `Disjoint::add` (and the element
// values' per-element store), whose callers write disjoint indices per colour.
unsafe impl Send for Disjoint {}
unsafe impl Sync for Disjoint {}

impl Disjoint {
    /// # Safety
    /// No other task may access index `i` concurrently (guaranteed by the colouring).
    #[inline(always)]
    unsafe fn add(self, i: usize, v: f64) {
        *self.0.add(i) += v;
    }
}

/// The element kernel (compute and scatter) for elements of `NB` lane blocks.
///
/// # Safety
/// As [`Assembler::scatter_element`]: no other task touches this element's entries.
type Kernel = unsafe fn(&Assembler, &Inputs, usize, &mut Scratch, &Outputs);

/// [`Assembler::kernel`] for 1..=MAX_LANE_BLOCKS lane blocks: a monomorphic kernel
/// per size, so that every lane loop has a compile-time trip count.
const KERNELS: [Kernel; MAX_LANE_BLOCKS] = [
    Assembler::kernel::<1>,
    Assembler::kernel::<2>,
    Assembler::kernel::<3>,
    Assembler::kernel::<4>,
    Assembler::kernel::<5>,
    Assembler::kernel::<6>,
    Assembler::kernel::<7>,
    Assembler::kernel::<8>,
];

impl Assembler {
    /// # Panics
    /// If an element has more than 32 control points (a vertex of valence > 26).
    pub fn new(surface: &LoopSurface) -> Self {
        let pattern = HessianPattern::new(surface);
        let scatter = ScatterMap::new(surface, &pattern);
        let chunks = coloring::chunks(surface, CHUNK_ELEMENTS);
        let colors = coloring::color_chunks(surface, &chunks);
        let max_control = (0..surface.n_elements())
            .map(|e| surface.control_points(e).len())
            .max()
            .unwrap_or(0);
        assert!(
            max_control <= LANES * MAX_LANE_BLOCKS,
            "elements with {max_control} control points (at most {} supported)",
            LANES * MAX_LANE_BLOCKS
        );
        Assembler {
            pattern,
            scatter,
            chunks,
            colors,
            max_control,
        }
    }

    pub fn pattern(&self) -> &HessianPattern {
        &self.pattern
    }

    /// Number of colours, i.e. of parallel passes (over chunks of elements).
    pub fn n_colors(&self) -> usize {
        self.colors.len()
    }

    /// Buffers for assembling `n_terms` integrands over `n_elements` elements.
    pub fn workspace(&self, n_terms: usize, n_elements: usize) -> Assembly {
        Assembly {
            values: vec![0.0; n_terms],
            gradients: vec![vec![0.0; self.pattern.n_dofs()]; n_terms],
            hessian: vec![0.0; self.pattern.nnz()],
            element_values: vec![0.0; n_terms * n_elements],
        }
    }

    fn scratch(&self, n_terms: usize) -> Scratch {
        let n = self.max_control;
        let nb = n.div_ceil(LANES);
        Scratch {
            term: DensityDerivs::zero(),
            combined: DensityDerivs::zero(),
            x: Vec::with_capacity(n),
            gradient: vec![ZERO; 3 * n_terms * nb],
            blocks: vec![ZERO; COMPONENT_PAIRS.len() * n * nb],
            values: vec![0.0; n_terms],
        }
    }

    /// Values, gradients (order ≥ Gradient) and the Hessian of
    /// Σ_t `hessian_coefficients[t]` F_t (order = Hessian) of the integrands at
    /// control points `x`.
    pub fn assemble(
        &self,
        surface: &LoopSurface,
        x: &[Vector3<f64>],
        terms: &[&dyn Integrand],
        hessian_coefficients: &[f64],
        order: Order,
        out: &mut Assembly,
    ) {
        self.assemble_on(&[surface], x, terms, hessian_coefficients, order, out)
    }

    /// As [`Assembler::assemble`], each term integrated on the surface of its rule,
    /// `surfaces[term.quadrature()]` (module doc). Every surface must be tabulated on
    /// the control net this assembler was built for.
    pub fn assemble_on(
        &self,
        surfaces: &[&LoopSurface],
        x: &[Vector3<f64>],
        terms: &[&dyn Integrand],
        hessian_coefficients: &[f64],
        order: Order,
        out: &mut Assembly,
    ) {
        let surface = surfaces[0];
        assert!(
            surfaces[1..].iter().all(|s| s.same_control_net(surface)),
            "the quadrature surfaces of one assembly must share the control net"
        );
        assert!(
            terms.iter().all(|t| t.quadrature() < surfaces.len()),
            "an integrand asks for a quadrature rule that the assembly was not given"
        );
        let nt = terms.len();
        assert_eq!(hessian_coefficients.len(), nt);
        assert!(nt <= 64, "at most 64 integrands per assembly");
        assert_eq!(
            out.values.len(),
            nt,
            "workspace made for another number of terms"
        );
        assert_eq!(x.len(), surface.n_vertices());
        if order >= Order::Gradient {
            out.gradients.iter_mut().for_each(|g| g.fill(0.0));
        }
        if order >= Order::Hessian {
            out.hessian.fill(0.0);
        }
        let inputs = Inputs {
            surfaces,
            x,
            terms,
            coefs: hessian_coefficients,
            order,
        };
        let outputs = Outputs {
            gradients: out
                .gradients
                .iter_mut()
                .map(|g| Disjoint(g.as_mut_ptr()))
                .collect(),
            hessian: Disjoint(out.hessian.as_mut_ptr()),
            element_values: Disjoint(out.element_values.as_mut_ptr()),
        };
        for class in &self.colors {
            class.par_iter().for_each_init(
                || self.scratch(nt),
                |s, &chunk| {
                    for &e in &self.chunks[chunk as usize] {
                        let e = e as usize;
                        let nb = surface.control_points(e).len().div_ceil(LANES);
                        // SAFETY: chunks of one colour share no control point, so the
                        // gradient entries and Hessian blocks this element writes are
                        // written by no other task of this colour; element values are
                        // per element. Colours are separated by the join of par_iter.
                        unsafe { KERNELS[nb - 1](self, &inputs, e, s, &outputs) };
                    }
                },
            );
        }
        for t in 0..nt {
            out.values[t] = out.element_values[t..].iter().step_by(nt).sum();
        }
    }

    /// Element e (with `NB` lane blocks): its integrals into the scratch, then into
    /// the workspace.
    ///
    /// # Safety
    /// See [`Assembler::scatter_element`].
    unsafe fn kernel<const NB: usize>(
        &self,
        inputs: &Inputs,
        e: usize,
        s: &mut Scratch,
        out: &Outputs,
    ) {
        self.element::<NB>(inputs, e, s);
        self.scatter_element::<NB>(inputs, e, s, out);
    }

    fn element<const NB: usize>(&self, inputs: &Inputs, e: usize, s: &mut Scratch) {
        let Inputs {
            surfaces,
            x,
            terms,
            coefs,
            order,
        } = *inputs;
        let ctrl = surfaces[0].control_points(e);
        let n = ctrl.len();
        debug_assert_eq!(n.div_ceil(LANES), NB);
        let gradient = &mut s.gradient[..3 * terms.len() * NB];
        let blocks = &mut s.blocks[..COMPONENT_PAIRS.len() * n * NB];
        s.values.fill(0.0);
        if order >= Order::Gradient {
            gradient.fill(ZERO);
        }
        let want_h = order >= Order::Hessian;
        if want_h {
            blocks.fill(ZERO);
        }
        // Bit t set: term t covers this element (at most 64 terms, checked in assemble).
        let active: u64 = terms
            .iter()
            .enumerate()
            .filter(|(_, t)| t.covers(e))
            .fold(0, |m, (t, _)| m | (1 << t));
        if active == 0 {
            return;
        }
        s.x.clear();
        s.x.extend(ctrl.iter().map(|&i| x[i as usize]));
        for (rule, surface) in surfaces.iter().enumerate() {
            let of_rule: u64 = terms
                .iter()
                .enumerate()
                .filter(|(t, term)| active & (1 << t) != 0 && term.quadrature() == rule)
                .fold(0, |m, (t, _)| m | (1 << t));
            if of_rule != 0 {
                Self::element_rule::<NB>(surface, terms, coefs, order, of_rule, e, s);
            }
        }
    }

    /// The terms in the bit set `active` (all integrated on `surface`'s rule) at
    /// element e's points of that rule, added into the scratch.
    fn element_rule<const NB: usize>(
        surface: &LoopSurface,
        terms: &[&dyn Integrand],
        coefs: &[f64],
        order: Order,
        active: u64,
        e: usize,
        s: &mut Scratch,
    ) {
        let n = surface.control_points(e).len();
        let gradient = &mut s.gradient[..3 * terms.len() * NB];
        let blocks = &mut s.blocks[..COMPONENT_PAIRS.len() * n * NB];
        let want_h = order >= Order::Hessian;
        // Slot blocks (k, l) of the combined density Hessian that may be nonzero: the
        // union of the squares slots × slots of its terms. `coupled[k]` is the hull
        // of the l coupled to k; x couples only to (x, a1, a2), through the volume,
        // so 6 of the 36 blocks are skipped. A term with c_t = 0 is not in the
        // Hessian and is evaluated only to first order.
        let mut coupled: [Range<usize>; SLOTS] = std::array::from_fn(|_| 0..0);
        let mut hessian_slots = 0..0;
        let mut term_order = [order; 64];
        for (t, term) in terms.iter().enumerate() {
            if active & (1 << t) == 0 || !want_h {
                continue;
            }
            if coefs[t] == 0.0 {
                term_order[t] = Order::Gradient;
                continue;
            }
            let ts = term.slots();
            hessian_slots = hull(&hessian_slots, &ts);
            for k in ts.clone() {
                coupled[k] = hull(&coupled[k], &ts);
            }
        }
        // Padding control points (past n) keep a zero basis.
        let mut basis = [[ZERO; NB]; SLOTS];
        for q in 0..surface.n_quadrature_points(e) {
            let phi = surface.basis(e, q);
            let jet = Jet::from_basis(phi, |i| s.x[i]);
            let w = surface.weight(e, q);
            if order >= Order::Gradient {
                for (a, pa) in phi.iter().enumerate() {
                    for (bk, &p) in basis.iter_mut().zip(pa) {
                        bk[a / LANES][a % LANES] = p;
                    }
                }
            }
            if want_h {
                s.combined
                    .clear_slots(Order::Hessian, hessian_slots.clone());
            }
            for (t, term) in terms.iter().enumerate() {
                if active & (1 << t) == 0 {
                    continue;
                }
                let ts = term.slots();
                s.term.clear_slots(term_order[t], ts.clone());
                term.accumulate(e, q, &jet, term_order[t], w, &mut s.term);
                s.values[t] += s.term.value;
                if order >= Order::Gradient {
                    let g = &mut gradient[3 * t * NB..3 * (t + 1) * NB];
                    for (r, gr) in g.chunks_exact_mut(NB).enumerate() {
                        // In registers over the slots (a store and reload per slot
                        // would chain them through memory); the same sums in the same
                        // order as slot by slot.
                        let mut acc: [Lane; NB] = (&*gr).try_into().expect("NB lanes");
                        for k in ts.clone() {
                            let d = s.term.gradient[3 * k + r];
                            for (aj, nj) in acc.iter_mut().zip(&basis[k]) {
                                for i in 0..LANES {
                                    aj[i] += nj[i] * d;
                                }
                            }
                        }
                        gr.copy_from_slice(&acc);
                    }
                }
                if term_order[t] >= Order::Hessian {
                    for row in 3 * ts.start..3 * ts.end {
                        for col in 3 * ts.start..3 * ts.end {
                            s.combined.hessian[row][col] += coefs[t] * s.term.hessian[row][col];
                        }
                    }
                }
            }
            if want_h && !hessian_slots.is_empty() {
                contract::<NB>(&s.combined, phi, &basis, &coupled, blocks);
            }
        }
    }

    /// Adds element e's values, gradients and Hessian blocks from the scratch into
    /// the workspace.
    ///
    /// # Safety
    /// No other task may access element e's entries concurrently: the caller
    /// processes one colour at a time (see [`Disjoint::add`]).
    unsafe fn scatter_element<const NB: usize>(
        &self,
        inputs: &Inputs,
        e: usize,
        s: &Scratch,
        out: &Outputs,
    ) {
        let ctrl = inputs.surfaces[0].control_points(e);
        let (n, nt, stride) = (ctrl.len(), inputs.terms.len(), NB * LANES);
        for t in 0..nt {
            *out.element_values.0.add(e * nt + t) = s.values[t];
        }
        if inputs.order >= Order::Gradient {
            let g = s.gradient[..3 * nt * NB].as_flattened();
            for t in 0..nt {
                for (a, &v) in ctrl.iter().enumerate() {
                    for r in 0..3 {
                        out.gradients[t].add(3 * v as usize + r, g[(3 * t + r) * stride + a]);
                    }
                }
            }
        }
        if inputs.order >= Order::Hessian {
            let k_rc = s.blocks[..COMPONENT_PAIRS.len() * n * NB].as_flattened();
            // Entry (a r, b c) of the element Hessian for a ≤ b: K^{rc}_{ab}, or
            // K^{cr}_{ba} for r > c; K^{rr} is read in its formed part (b ≥ a).
            let entry = |r: usize, c: usize, a: usize, b: usize| {
                let (p, row, col) = if r <= c {
                    (component_pair(r, c), a, b)
                } else {
                    (component_pair(c, r), b, a)
                };
                k_rc[(p * n + row) * stride + col]
            };
            let blocks = self.scatter.element(e);
            let hess = out.hessian;
            let mut p = 0;
            for a in 0..n {
                for b in a..n {
                    let (i, j, k) = (ctrl[a], ctrl[b], blocks[p]);
                    for c in 0..3 {
                        for r in 0..3 {
                            if i < j {
                                hess.add(self.pattern.position(k, j, r, c), entry(r, c, a, b));
                            } else if i > j {
                                hess.add(self.pattern.position(k, i, r, c), entry(c, r, a, b));
                            } else if r <= c {
                                hess.add(self.pattern.position(k, j, r, c), entry(r, c, a, b));
                            }
                        }
                    }
                    p += 1;
                }
            }
        }
    }
}

/// `a b + c`, fused where the target has FMA (one rounding, half the instructions).
#[inline(always)]
fn fma(a: f64, b: f64, c: f64) -> f64 {
    #[cfg(target_feature = "fma")]
    {
        a.mul_add(b, c)
    }
    #[cfg(not(target_feature = "fma"))]
    {
        a * b + c
    }
}

/// The smallest range containing `a` and `b` (an empty range contains nothing).
fn hull(a: &Range<usize>, b: &Range<usize>) -> Range<usize> {
    match (a.is_empty(), b.is_empty()) {
        (true, _) => b.clone(),
        (_, true) => a.clone(),
        _ => a.start.min(b.start)..a.end.max(b.end),
    }
}

/// Adds one quadrature point's Σ_kl N_ak N_bl H_{3k+r, 3l+c} to K^{rc}_{ab} for the
/// six component pairs r ≤ c, as two small matrix products per pair,
/// `T^{rc} = H^{rc} N` (slots × control points) and `K^{rc} += Nᵀ T^{rc}` (the
/// lanes with b ≥ a only, for r = c), with the control points b in SIMD lanes.
/// Forming T for the 6 pairs instead of all 9 component combinations saves a third
/// of the first product; `coupled[k]` bounds the slots l with H_kl ≠ 0.
#[inline(always)]
fn contract<const NB: usize>(
    h: &DensityDerivs,
    phi: &[[f64; 6]],
    basis: &[[Lane; NB]; SLOTS],
    coupled: &[Range<usize>; SLOTS],
    blocks: &mut [Lane],
) {
    let n = phi.len();
    for (p, &(r, c)) in COMPONENT_PAIRS.iter().enumerate() {
        let mut partial = [[ZERO; NB]; SLOTS];
        for (k, tk) in partial.iter_mut().enumerate() {
            let hk = &h.hessian[3 * k + r];
            // A local accumulator stays in registers over l.
            let mut acc = [ZERO; NB];
            for l in coupled[k].clone() {
                let hkl = hk[3 * l + c];
                for (aj, nj) in acc.iter_mut().zip(&basis[l]) {
                    for i in 0..LANES {
                        aj[i] = fma(hkl, nj[i], aj[i]);
                    }
                }
            }
            *tk = acc;
        }
        let k_rc = &mut blocks[p * n * NB..(p + 1) * n * NB];
        for (a, (na, row)) in phi.iter().zip(k_rc.chunks_exact_mut(NB)).enumerate() {
            let first = if r == c { a / LANES } else { 0 };
            for (j, kj) in row.iter_mut().enumerate().skip(first) {
                let mut acc = *kj;
                for (nak, tk) in na.iter().zip(&partial) {
                    for i in 0..LANES {
                        acc[i] = fma(*nak, tk[j][i], acc[i]);
                    }
                }
                *kj = acc;
            }
        }
    }
}
