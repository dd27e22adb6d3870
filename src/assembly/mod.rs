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
//! before the (costly) contraction with the basis, which is done once, on the union
//! of the slots the terms use. Elements are processed colour by colour
//! ([`coloring`]) in parallel with rayon; each writes only its own entries, so the
//! result does not depend on the number of threads. Workspaces are allocated once
//! ([`Assembler::workspace`]); an assembly allocates only rayon's per-split scratch.

pub mod coloring;
pub mod pattern;

pub use pattern::{HessianPattern, ScatterMap};

use crate::energy::{DensityDerivs, Order};
use crate::geometry::Jet;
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
    /// Adds `scale · f` (and derivatives up to `order`) at element e, point q.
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
    colors: Vec<Vec<u32>>,
    max_control: usize,
}

/// Per-thread scratch of the element kernel.
struct Scratch {
    term: DensityDerivs,
    combined: DensityDerivs,
    /// Per term, the element gradient (3 per control point).
    gradient: Vec<Vec<f64>>,
    /// T_I[l] = Σ_k N_{I,k} H_{kl}: per control point, 6 slot blocks of 3×3.
    partial: Vec<[[f64; 9]; 6]>,
    /// Element Hessian blocks for pairs a ≤ b, row-major 3×3.
    blocks: Vec<[f64; 9]>,
    values: Vec<f64>,
}

/// A pointer that rayon tasks may share because the colouring makes their writes disjoint.
#[derive(Clone, Copy)]
struct Disjoint(*mut f64);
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

impl Assembler {
    pub fn new(surface: &LoopSurface) -> Self {
        let pattern = HessianPattern::new(surface);
        let scatter = ScatterMap::new(surface, &pattern);
        let colors = coloring::color_elements(surface);
        let max_control = (0..surface.n_elements())
            .map(|e| surface.control_points(e).len())
            .max()
            .unwrap_or(0);
        Assembler {
            pattern,
            scatter,
            colors,
            max_control,
        }
    }

    pub fn pattern(&self) -> &HessianPattern {
        &self.pattern
    }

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
        Scratch {
            term: DensityDerivs::zero(),
            combined: DensityDerivs::zero(),
            gradient: vec![vec![0.0; 3 * n]; n_terms],
            partial: vec![[[0.0; 9]; 6]; n],
            blocks: vec![[0.0; 9]; n * (n + 1) / 2],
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
        let grads: Vec<Disjoint> = out
            .gradients
            .iter_mut()
            .map(|g| Disjoint(g.as_mut_ptr()))
            .collect();
        let hess = Disjoint(out.hessian.as_mut_ptr());
        let elem_values = Disjoint(out.element_values.as_mut_ptr());
        for class in &self.colors {
            class.par_iter().for_each_init(
                || self.scratch(nt),
                |s, &e| {
                    let e = e as usize;
                    self.element(surface, e, x, terms, hessian_coefficients, order, s);
                    // SAFETY: elements of one colour share no control point, so the
                    // gradient entries and Hessian blocks written here are written by
                    // no other task of this colour; element values are per element.
                    unsafe {
                        self.scatter_element(surface, e, nt, order, s, &grads, hess, elem_values)
                    };
                },
            );
        }
        for t in 0..nt {
            out.values[t] = out.element_values[t..].iter().step_by(nt).sum();
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn element(
        &self,
        surface: &LoopSurface,
        e: usize,
        x: &[Vector3<f64>],
        terms: &[&dyn Integrand],
        coefs: &[f64],
        order: Order,
        s: &mut Scratch,
    ) {
        let n = surface.control_points(e).len();
        s.values.iter_mut().for_each(|v| *v = 0.0);
        if order >= Order::Gradient {
            s.gradient.iter_mut().for_each(|g| g[..3 * n].fill(0.0));
        }
        let want_h = order >= Order::Hessian;
        if want_h {
            s.blocks[..n * (n + 1) / 2]
                .iter_mut()
                .for_each(|b| *b = [0.0; 9]);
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
        let slots = terms
            .iter()
            .enumerate()
            .filter(|(t, _)| active & (1 << t) != 0)
            .map(|(_, term)| term.slots())
            .reduce(|a, b| a.start.min(b.start)..a.end.max(b.end))
            .unwrap_or(0..0);
        for q in 0..surface.n_quadrature_points(e) {
            let jet = surface.jet(e, q, x);
            let phi = surface.basis(e, q);
            let w = surface.weight(e, q);
            if want_h {
                s.combined.clear(Order::Hessian);
            }
            for (t, term) in terms.iter().enumerate() {
                if active & (1 << t) == 0 {
                    continue;
                }
                s.term.clear(order);
                term.accumulate(e, q, &jet, order, w, &mut s.term);
                s.values[t] += s.term.value;
                if order >= Order::Gradient {
                    let ts = term.slots();
                    let g = &mut s.gradient[t];
                    for (i, p) in phi.iter().enumerate() {
                        for k in ts.clone() {
                            for r in 0..3 {
                                g[3 * i + r] += p[k] * s.term.gradient[3 * k + r];
                            }
                        }
                    }
                }
                if want_h && coefs[t] != 0.0 {
                    let ts = term.slots();
                    for row in 3 * ts.start..3 * ts.end {
                        for col in 3 * ts.start..3 * ts.end {
                            s.combined.hessian[row][col] += coefs[t] * s.term.hessian[row][col];
                        }
                    }
                }
            }
            if want_h {
                contract(
                    &s.combined,
                    phi,
                    slots.clone(),
                    &mut s.partial,
                    &mut s.blocks,
                );
            }
        }
    }

    /// # Safety
    /// See [`Disjoint::add`]: the caller processes one colour at a time.
    #[allow(clippy::too_many_arguments)]
    unsafe fn scatter_element(
        &self,
        surface: &LoopSurface,
        e: usize,
        nt: usize,
        order: Order,
        s: &Scratch,
        grads: &[Disjoint],
        hess: Disjoint,
        elem_values: Disjoint,
    ) {
        let ctrl = surface.control_points(e);
        for t in 0..nt {
            *elem_values.0.add(e * nt + t) = s.values[t];
        }
        if order >= Order::Gradient {
            for t in 0..nt {
                for (a, &v) in ctrl.iter().enumerate() {
                    for r in 0..3 {
                        grads[t].add(3 * v as usize + r, s.gradient[t][3 * a + r]);
                    }
                }
            }
        }
        if order >= Order::Hessian {
            let blocks = self.scatter.element(e);
            let mut p = 0;
            for a in 0..ctrl.len() {
                for b in a..ctrl.len() {
                    let (i, j, k) = (ctrl[a], ctrl[b], blocks[p]);
                    let m = &s.blocks[p];
                    for c in 0..3 {
                        for r in 0..3 {
                            if i < j {
                                hess.add(self.pattern.position(k, j, r, c), m[3 * r + c]);
                            } else if i > j {
                                hess.add(self.pattern.position(k, i, r, c), m[3 * c + r]);
                            } else if r <= c {
                                hess.add(self.pattern.position(k, j, r, c), m[3 * r + c]);
                            }
                        }
                    }
                    p += 1;
                }
            }
        }
    }
}

/// Adds Σ_{k,l ∈ slots} N_{a,k} N_{b,l} H_{kl} to the element blocks (a ≤ b).
#[inline]
fn contract(
    h: &DensityDerivs,
    phi: &[[f64; 6]],
    slots: Range<usize>,
    partial: &mut [[[f64; 9]; 6]],
    blocks: &mut [[f64; 9]],
) {
    let n = phi.len();
    for (a, pa) in phi.iter().enumerate() {
        let t = &mut partial[a];
        for l in slots.clone() {
            let mut m = [0.0; 9];
            for k in slots.clone() {
                let nk = pa[k];
                if nk == 0.0 {
                    continue;
                }
                for r in 0..3 {
                    let row = &h.hessian[3 * k + r];
                    for c in 0..3 {
                        m[3 * r + c] += nk * row[3 * l + c];
                    }
                }
            }
            t[l] = m;
        }
    }
    let mut p = 0;
    for a in 0..n {
        for pb in &phi[a..] {
            let blk = &mut blocks[p];
            for l in slots.clone() {
                let nl = pb[l];
                let m = &partial[a][l];
                for i in 0..9 {
                    blk[i] += nl * m[i];
                }
            }
            p += 1;
        }
    }
}
