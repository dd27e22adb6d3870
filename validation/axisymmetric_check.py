#!/usr/bin/env python3
"""Independent check of the axisymmetric Helfrich reference (REFERENCE_TABLE in
src/validation/axisymmetric.rs): the prolate equilibria of a pure-fluid vesicle
computed from the Euler-Lagrange *shape equations* as a boundary-value problem,
sharing no code or discretisation with the Rust reference (which minimises the
energy over a sine series of the tangent angle, a Ritz method).

Usage:  python3 validation/axisymmetric_check.py [--vbar 0.8 0.9 0.6]
(needs numpy and scipy; about a minute per v̄ on one core).

Model and conventions (those of the reference and of PHYSICS.md)
----------------------------------------------------------------
Bending rigidity B = 1, zero spontaneous curvature,

    E = (B/2) ∮ (2H)² dA,   2H = c1 + c2,   Ē = E/(8πB)     (sphere: Ē = 1)
    F = E + γ (A − A0) − P (V − V0)          (P = inner − outer pressure)
    R = sqrt(A/4π),  v̄ = V/(4πR³/3),  γ̄ = γR²/B,  P̄ = PR³/B.

We fix A = 4π (R = 1), so γ̄ = γ and P̄ = P.

Shape equations
---------------
After Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991), in the
Hamiltonian form of Jülicher & Seifert, Phys. Rev. E 49, 4728 (1994), derived here
again for the sign convention above.  The meridian is (r(s), z(s)), arclength s
from the bottom pole, tangent angle ψ: r' = cos ψ, z' = sin ψ.  The principal
curvatures are ψ' and sin ψ / r, dA = 2πr ds, dV = πr² sin ψ ds, so with a
multiplier function η enforcing r' = cos ψ the Lagrangian density is

    𝓛 = π r (ψ' + sin ψ / r)² + 2πγ r − πP r² sin ψ + η (r' − cos ψ).

With u = ψ' and ν = η/(2π) the Euler-Lagrange equations of ψ and r are

    ψ' = u
    u' = −u cos ψ / r + sin ψ cos ψ / r² − (P/2) r cos ψ + ν sin ψ / r
    ν' = (u² − sin² ψ / r²)/2 + γ − P r sin ψ
    r' = cos ψ

and, the total length being free, the conserved Hamiltonian must vanish:

    𝓗/(2π) = (r u² − sin² ψ / r)/2 + ν cos ψ − γ r + (P/2) r² sin ψ = 0.

At the pole (r = 0, ψ = 0) 𝓗 = 2πν, so 𝓗 = 0 ⇔ ν(0) = 0.  With a = ψ'(0) the
regular solution starts as (from the equations above, to the orders used)

    ψ = a s + b s³,   u = a + 3b s²,   r = s − a² s³/6,   b = (aγ − P/2)/8,
    ν = γ s + (2ab − aP) s³/3,
    A = π s² − π a² s⁴/12,   V = π a s⁴/4,   E = π (2a² s² + (4ab − a⁴/6) s⁴),

(A, V, E accumulated from the pole), so we integrate from s = ε (ε ≪ 1, truncation
errors O(ε⁴) in u and O(ε⁵)-O(ε⁶) elsewhere) with these values as boundary data
and a as an unknown parameter.  Up-down symmetry (prolate branch):
ψ(L−s) = π − ψ(s), so the half meridian s ∈ [0, ℓ] (ℓ = L/2) suffices, with
ψ(ℓ) = π/2 and ν(ℓ) = 0 (ν must be odd about the equator for u' to be odd).
Area, volume and energy are carried as ODEs, A' = 2πr, V' = πr² sin ψ,
E' = π r (u + sin ψ / r)² (half-surface values).  Unknown parameters: ℓ, γ, P, a.
Boundary conditions (11 = 7 ODEs + 4 parameters):

    s = ε:  ψ, u, r, ν, A, V, E = the series above
    s = ℓ:  ψ = π/2, ν = 0, A = 2π, V = (2π/3) v̄.

Solved with scipy.integrate.solve_bvp (4th-order Lobatto IIIA collocation with
residual control) in t = (s − ε)/(ℓ − ε) ∈ [0, 1].  No energy minimisation is
done, and none of the relations below is imposed, so they are checks:

  * scale invariance of E (E(λX) = E(X)): at equilibrium d/dλ F(λX)|λ=1 = 0 gives
    2γA − 3PV = 0, i.e.  2γ̄ = P̄ v̄;
  * the sensitivity dE/dV = P at fixed A, i.e.  dĒ/dv̄ = P̄/6 (central
    differences in v̄ at h = 2e-3 and 1e-3, Richardson-combined);
  * 𝓗 = 0 along the whole solution.

Self-convergence: the solve is repeated at a sequence of tolerances and two
pole offsets ε; the printed values show the converged digits.

Comparing a finite-element state (--compare RUN.h5[:STATE] ..., needs h5py): the
stored limit-surface points (`surface_points`, with their `H`) are scaled to R = 1
(R from the state's `fluid_area`), and the centre and axis are fitted by least
squares to the exact meridian (mirrored to the full one); printed are the normal
deviation of the limit surface from the exact shape (RMS, max, and the max within
one coarse edge of the 12 valence-5 vertices against elsewhere) and the error of
H R against the exact −(ψ' + sin ψ / r)/2 at the nearest meridian point.
"""

import argparse
import sys

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import least_squares
from scipy.spatial import cKDTree
from scipy.optimize import brentq


def pole_series(s, a, gam, pres):
    """(ψ, u, ν, r, A, V, E) of the regular solution at distance s from the pole."""
    b = (a * gam - 0.5 * pres) / 8.0
    return np.array(
        [
            a * s + b * s**3,
            a + 3.0 * b * s**2,
            gam * s + (2.0 * a * b - a * pres) * s**3 / 3.0,
            s - a**2 * s**3 / 6.0,
            np.pi * s**2 - np.pi * a**2 * s**4 / 12.0,
            np.pi * a * s**4 / 4.0,
            np.pi * (2.0 * a**2 * s**2 + (4.0 * a * b - a**4 / 6.0) * s**4),
        ]
    )


def make_rhs(eps):
    def rhs(t, y, p):
        """d/dt of y = (ψ, u, ν, r, A, V, E), p = (ℓ, γ, P, a), s = ε + (ℓ−ε)t."""
        ell, gam, pres, _ = p
        psi, u, nu, r, _, _, _ = y
        sp, cp = np.sin(psi), np.cos(psi)
        du = -u * cp / r + sp * cp / r**2 - 0.5 * pres * r * cp + nu * sp / r
        dnu = 0.5 * (u**2 - (sp / r) ** 2) + gam - pres * r * sp
        return (ell - eps) * np.vstack(
            [u, du, dnu, cp, 2.0 * np.pi * r, np.pi * r**2 * sp, np.pi * r * (u + sp / r) ** 2]
        )

    return rhs


def make_bc(eps, vbar):
    def bc(ya, yb, p):
        start = ya - pole_series(eps, p[3], p[1], p[2])
        end = [yb[0] - np.pi / 2, yb[2], yb[4] - 2.0 * np.pi, yb[5] - 2.0 * np.pi / 3.0 * vbar]
        return np.concatenate([start, end])

    return bc


def spheroid_guess(vbar, t, eps):
    """Prolate spheroid with area 4π and reduced volume v̄ on the half meridian,
    sampled at t, as an initial guess (u by finite differences)."""

    def vbar_of(k):  # k = polar / equatorial semi-axis > 1, equatorial semi-axis 1
        e = np.sqrt(1.0 - 1.0 / k**2)
        area = 2.0 * np.pi * (1.0 + k * np.arcsin(e) / e)
        return np.sqrt(36.0 * np.pi) * (4.0 * np.pi / 3.0 * k) / area**1.5, area

    k = brentq(lambda k: vbar_of(k)[0] - vbar, 1.0 + 1e-9, 50.0)
    a = np.sqrt(4.0 * np.pi / vbar_of(k)[1])
    th = np.linspace(0.0, np.pi / 2, 20001)
    r, z = a * np.sin(th), -k * a * np.cos(th)
    ds = np.hypot(a * np.cos(th), k * a * np.sin(th))
    s = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] + ds[:-1]) * np.diff(th))])
    ell = s[-1]
    psi = np.arctan2(k * a * np.sin(th), a * np.cos(th))
    ss = eps + (ell - eps) * t
    y = np.zeros((7, t.size))
    y[0] = np.interp(ss, s, psi)
    y[3] = np.interp(ss, s, r)
    y[1] = np.gradient(y[0], ss)
    y[4] = np.pi * y[3] ** 2  # rough
    return y, ell, y[1][0]


class Guess:
    def __init__(self, x, y, p):
        self.x, self.y, self.p = x, y, p


def solve(vbar, tol, eps, guess=None):
    if guess is None:
        t = np.linspace(0.0, 1.0, 401)
        y0, ell, a0 = spheroid_guess(vbar, t, eps)
        # Generic multipliers to start from (not taken from the reference).
        guess = Guess(t, y0, np.array([ell, -4.0, -10.0, a0]))
    sol = solve_bvp(
        make_rhs(eps),
        make_bc(eps, vbar),
        guess.x,
        guess.y,
        p=guess.p,
        tol=tol,
        bc_tol=tol,
        max_nodes=400000,
    )
    if not sol.success:
        raise RuntimeError(f"v̄={vbar} tol={tol} ε={eps}: {sol.message}")
    return sol


def quantities(sol, eps):
    ell, gam, pres, a = sol.p
    t = np.linspace(0.0, 1.0, 100001)
    psi, u, nu, r = sol.sol(t)[:4]
    ham = 0.5 * (r * u**2 - np.sin(psi) ** 2 / r) + nu * np.cos(psi) - gam * r + 0.5 * pres * r**2 * np.sin(psi)
    return {
        "E": 2.0 * sol.y[6, -1] / (8.0 * np.pi),
        "gamma": gam,
        "P": pres,
        "pole_curvature": a,
        "ham_max": np.max(np.abs(ham)),
        "nodes": sol.x.size,
        "ell": ell,
    }


REFERENCE = {  # REFERENCE_TABLE (prolate) of src/validation/axisymmetric.rs, only for the difference
    0.95: (1.0955648794555728, -5.364000016514163, -11.292631613714029),
    0.90: (1.189644032848878, -5.105367638722094, -11.345261419382432),
    0.85: (1.2856759620828027, -5.00388497741191, -11.773847005675082),
    0.80: (1.3874404324438285, -5.111163423213096, -12.777908558032738),
    0.75: (1.5018343940283707, -5.6099415359821565, -14.959844095952418),
    0.70: (1.6432704253494963, -6.7876961256324275, -19.393417501806937),
    0.65: (1.8279298730902753, -8.095439530505702, -24.909044709248313),
    0.60: (2.060293186705205, -9.359801708278361, -31.19933902759454),
}


def continue_to(vbar, eps):
    """Natural continuation in v̄ from 0.9, where the spheroid guess converges."""
    sol = solve(0.9, 1e-6, eps)
    v = 0.9
    while abs(v - vbar) > 1e-12:
        v = max(vbar, v - 0.05) if vbar < v else min(vbar, v + 0.05)
        sol = solve(v, 1e-6, eps, guess=sol)
    return sol


def line(tag, q, vbar):
    return (
        f"{tag:<22} nodes={q['nodes']:6d}  Ē={q['E']:.13f}  γ̄={q['gamma']:.12f}  "
        f"P̄={q['P']:.12f}  max|𝓗|={q['ham_max']:.1e}  2γ̄−P̄v̄={2 * q['gamma'] - q['P'] * vbar:+.1e}"
    )


def exact_meridian(sol, eps, samples=400001):
    """Dense full meridian (r, z), unit normal (outward) and H of a half solution."""
    ell = sol.p[0]
    t = np.linspace(0.0, 1.0, samples)
    psi, u, _, r = sol.sol(t)[:4]
    s = eps + (ell - eps) * t
    sinp = np.sin(psi)
    z = np.concatenate([[0.0], np.cumsum(0.5 * (sinp[1:] + sinp[:-1]) * np.diff(s))])
    z += eps * 0.5 * sol.p[3] * eps  # height gained over [0, ε]: ψ ≈ a s
    z -= z[-1]  # equator at z = 0
    H = -0.5 * (u + sinp / r)
    # outward normal of a meridian run with the tangent (cos ψ, sin ψ): (sin ψ, −cos ψ)
    nr, nz = sinp, -np.cos(psi)
    half = np.stack([r, z, nr, nz, H], axis=1)
    mirror = half[::-1].copy()
    mirror[:, 1] *= -1.0
    mirror[:, 3] *= -1.0
    return np.concatenate([half, mirror[1:]])


def compare_run(spec, sol, eps, vbar):
    import h5py

    path, _, state = spec.partition(":")
    with h5py.File(path, "r") as f:
        names = sorted(f["states"].keys())
        g = f["states"][names[int(state)] if state else names[-1]]
        pts = g["surface_points"][:]
        hfe = g["H"][:]
        radius = np.sqrt(g.attrs["fluid_area"] / (4.0 * np.pi))
        faces = f["mesh/faces"][:]
        ctrl = g["limit_points"][:]
        v_run = g.attrs["vbar"]
    pts = pts / radius
    hfe = hfe * radius
    mer = exact_meridian(sol, eps)
    tree = cKDTree(mer[:, :2])

    def frame(q):
        c, th, ph = q[:3], q[3], q[4]
        axis = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        d = pts - c
        zc = d @ axis
        rc = np.linalg.norm(d - np.outer(zc, axis), axis=1)
        return rc, zc

    def dist(q):
        rc, zc = frame(q)
        _, k = tree.query(np.stack([rc, zc], 1))
        m = mer[k]
        return (rc - m[:, 0]) * m[:, 2] + (zc - m[:, 1]) * m[:, 3], k

    c0 = pts.mean(0)
    w, vecs = np.linalg.eigh(np.cov((pts - c0).T))
    a0 = vecs[:, -1] * np.sign(vecs[2, -1] or 1.0)
    q0 = np.concatenate([c0, [np.arccos(np.clip(a0[2], -1, 1)), np.arctan2(a0[1], a0[0])]])
    fit = least_squares(lambda q: dist(q)[0], q0, x_scale=1e-3, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    d, k = dist(fit.x)
    dh = hfe - mer[k, 4]
    # Points within one coarse edge of a valence-5 vertex (the first 12 limit points of
    # an icosphere net are not guaranteed: find the valence-5 control vertices).
    val = np.bincount(faces.ravel(), minlength=ctrl.shape[0])
    ev = ctrl[val == 5] / radius
    edge = np.median(np.linalg.norm(ctrl[faces[:, 0]] - ctrl[faces[:, 1]], axis=1)) / radius
    near = cKDTree(ev).query(pts)[0] < edge
    print(
        f"{spec}: v̄ = {v_run:.6f} (check run at {vbar}); normal deviation RMS {np.sqrt(np.mean(d**2)):.2e}, "
        f"max {np.abs(d).max():.2e} (near valence-5 {np.abs(d[near]).max():.2e}, elsewhere "
        f"{np.abs(d[~near]).max():.2e});  H R error RMS {np.sqrt(np.mean(dh**2)):.2e}, max "
        f"{np.abs(dh).max():.2e} (near valence-5 {np.abs(dh[near]).max():.2e}, elsewhere "
        f"{np.abs(dh[~near]).max():.2e})"
    )


def main():
    ap = argparse.ArgumentParser(description="Prolate Helfrich equilibria from the shape equations")
    ap.add_argument("--vbar", type=float, nargs="+", default=[0.8, 0.9, 0.6])
    ap.add_argument("--tols", type=float, nargs="+", default=[1e-6, 1e-8, 1e-9])
    ap.add_argument("--eps", type=float, nargs="+", default=[1e-3, 3e-4])
    ap.add_argument("--compare", nargs="*", default=[], metavar="RUN.h5[:STATE]",
                    help="finite-element states to compare with the exact shape (first v̄ only)")
    args = ap.parse_args()
    for vbar in args.vbar:
        print(f"=== prolate, v̄ = {vbar} ===")
        best = None
        for eps in args.eps:
            base = continue_to(vbar, eps)
            for tol in args.tols:
                try:
                    sol = solve(vbar, tol, eps, guess=base)
                except RuntimeError as err:  # e.g. the node budget at v̄ = 0.6, tol 1e-10
                    print(f"ε={eps:.0e} tol={tol:.0e}: {err}")
                    continue
                done_tol = tol
                q = quantities(sol, eps)
                print(line(f"ε={eps:.0e} tol={tol:.0e}", q, vbar))
                sys.stdout.flush()
                if best is None:
                    best_sol, best_eps = sol, eps
                best = q
                base = sol
        # dĒ/dv̄ against P̄/6: central differences at h and h/2 (error C h², measured
        # to scale so), combined by Richardson to O(h⁴).
        tol, g = done_tol, Guess(base.x, base.y, base.p)

        def central(h):
            ep = quantities(solve(vbar + h, tol, eps, guess=g), eps)["E"]
            em = quantities(solve(vbar - h, tol, eps, guess=g), eps)["E"]
            return (ep - em) / (2 * h)

        d1, d2 = central(2e-3), central(1e-3)
        dedv = (4 * d2 - d1) / 3
        print(
            f"dĒ/dv̄: central h=2e-3 {d1:.10f}, h=1e-3 {d2:.10f}, Richardson {dedv:.10f};  "
            f"P̄/6 = {best['P'] / 6:.10f};  Richardson − P̄/6 = {dedv - best['P'] / 6:+.1e}"
        )
        key = min(REFERENCE, key=lambda k: abs(k - vbar))
        if abs(key - vbar) < 1e-12:
            e0, g0, p0 = REFERENCE[key]
            print(
                f"vs REFERENCE_TABLE: ΔĒ = {best['E'] - e0:+.2e} ({(best['E'] - e0) / e0:+.1e} rel), "
                f"Δγ̄ = {best['gamma'] - g0:+.2e} ({(best['gamma'] - g0) / abs(g0):+.1e} rel), "
                f"ΔP̄ = {best['P'] - p0:+.2e} ({(best['P'] - p0) / abs(p0):+.1e} rel)"
            )
        if args.compare and vbar == args.vbar[0]:
            for spec in args.compare:
                compare_run(spec, base, eps, vbar)
        sys.stdout.flush()


if __name__ == "__main__":
    main()
