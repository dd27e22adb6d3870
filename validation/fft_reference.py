#!/usr/bin/env python3
"""The far-from-threshold (tension-field) reference for the wrinkle zone of the solid:
an axisymmetric flat elastic disc under the vesicle's Laplace pressure and pulled at
its rim by the fluid's tension, at finite slope, with the hoop stress relaxed to zero
wherever the disc would be compressed in the hoop direction.  It shares nothing with
the finite-element solver; it is what the measured L/W of an inflated composite is
compared with (validation/FFT_REFERENCE.md).

Usage:
    python3 validation/fft_reference.py            # the tables and the figure
    python3 validation/fft_reference.py --check    # the self-checks only (about 2 min)
    python3 validation/fft_reference.py --lookup 0.15 0.3 0.36   # L/W from the tables

(numpy only; matplotlib for the figure.)  Writes validation/data/fft-reference.csv
(phi, nu, strain_tension, L_over_W_reference, L_over_W_small_slope_law),
validation/data/fft-onset-reference.csv (phi, nu, W_over_R, onset_reference) and
validation/figures/fft-reference.png.

Model
-----
Units: the vesicle's radius R = sqrt(A/4π) and the fluid's tension γ are 1.  The solid
is a disc of reference radius W = 2√Φ R (its reference area πW² is Φ·4πR²) with 2D
Young's modulus Y = γ/(γ̃Φ) (the strain-reduced tension γ̃ = γ/(YΦ)) and Poisson
ratio ν, St Venant–Kirchhoff as in the solver: with stretches λ_s (meridional) and λ_θ
(hoop), Green strains E = (λ² − 1)/2 and C = Y/(1 − ν²), the second Piola–Kirchhoff
stresses are S_s = C(E_s + νE_θ), S_θ = C(E_θ + νE_s).  Its loads are the inner
pressure P = 2γ/R (the Laplace pressure of the fluid sphere around it; `--pressure`
changes PR/γ) and the meridional tension γ at the rim (the fluid pulls along the
common tangent plane).  Bending is left out: the far-from-threshold limit t̄ → 0.

The surface of revolution is parametrized by the reference radius ρ ∈ [0, W]:
current radius r(ρ), tangent angle φ(ρ) (from the axis's normal plane), meridional
stretch λ_s = ds/dρ, hoop stretch λ_θ = r/ρ.  The Cauchy tensions (force per current
length) are T_s = λ_s S_s/λ_θ and T_θ = λ_θ S_θ/λ_s, and the meridional force per
radian N = r T_s = ρ λ_s S_s.  Equilibrium of a membrane of revolution under
pressure (along the meridian and along the normal; s the current arc length):

    dr/ds = cos φ,    d(r T_s)/ds = T_θ cos φ,    T_s dφ/ds + T_θ sin φ / r = P,

that is, in ρ,

    dr/dρ = λ_s cos φ,   dN/dρ = λ_θ S_θ cos φ,   dφ/dρ = λ_s (P − T_θ sin φ / r)/T_s.

Tension field.  Where the geometric hoop strain would give S_θ < 0 (E_θ < −νE_s),
the sheet wrinkles and the compressive hoop stress collapses: S_θ = 0, the material is
in uniaxial tension, S_s = Y E_s, and r/ρ is the hoop stretch of the coarse-grained
(wrinkle-averaged) surface, shorter than the material's own √(1 − 2νE_s); the
difference is the length the wrinkles take up.  This is the relaxed constitutive law
of tension-field theory; written pointwise, one set of ODEs covers the taut core and
the wrinkled annulus, with the zone's inner end ℓ = W − L where S_θ of the unrelaxed
law reaches zero.  The right-hand side is continuous there (S_θ → 0 from both sides).

Start and shooting.  At the pole the stress is isotropic, S_s = S_θ = S₀, so
λ_s = λ_θ = λ₀ = √(1 + 2S₀/(C(1 + ν))), and the cap is spherical to first order with
curvature P/(2S₀): r = λ₀ρ, φ = λ₀ρP/(2S₀), N = λ₀ρS₀ (errors O(ρ³), started at
ρ = 1e-9 W).  S₀ solves T_s(W) = N/r at ρ = W equal to γ: a bracket in log S₀
narrowed by 8 trials per round.  Of the roots, the largest is taken: the one that a
rising tension connects to the flat disc (below it, discs bent past a hemisphere can
reach γ again; a disc that curls up counts as too low).  Fixed-step RK4; the step's
effect on L/W is measured and reported (`--check`).

Onset γ̃_c(Φ, ν): the largest γ̃ at which the disc is taut everywhere, i.e. where
S_θ(W) = 0 on the unrelaxed (Hookean everywhere) solution; bracketed in log γ̃ by 8
trials per round, then interpolated linearly between the bracket's ends.

Small slope.  For W ≪ R every quantity in the core depends on its own radius ℓ, its rim
tension γW/ℓ (the annulus carries N = const, so T_s = γW/r) and P only through
Yℓ⁵P²/(γ³W³) (the Föppl–von Kármán scaling of the unwrinkled disc), so the core sits
at its own onset: (ℓ/W)⁵ = γ̃/γ̃_c exactly, i.e. L/W = 1 − (γ̃/γ̃_c)^{1/5}, the law the
paper quotes, with γ̃_c the small-slope onset.  `--check` verifies both statements on
a disc of W/R = 0.02 and reports γ̃_c(Φ → 0, ν) against the paper's 0.4.

What this reference leaves out, by design: bending (t̄ → 0), the fluid's own bending
near the rim (a boundary layer of width √(B_f/γ) = R/√γ̄), and the fluid's closure
(the rest of the vesicle is taken to be the sphere of radius R whose Laplace pressure
loads the disc; the measured states report their own P̄/γ̄, see the page).
"""

import argparse
import csv
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
START = 1e-9  # the first ρ/W of the integration (series below it)
NEWTON_ITERATIONS = 8
SMALL_SLOPE_NUS = (0.0, 0.25, 1.0 / 3.0, 0.5)
STEPS = 1000  # RK4 steps across the disc (their effect: `--check`)


def strain_for(target, stress_of, slope):
    """E_s with λ_s S_s(E_s) = target, λ_s = √(1 + 2E_s), S_s linear in E_s with the
    given slope: Newton from the small-strain guess (quadratic; 8 steps reach
    round-off at the strains met here, below 10 %)."""
    e = target / slope
    for _ in range(NEWTON_ITERATIONS):
        lam = np.sqrt(np.maximum(1.0 + 2.0 * e, 1e-300))
        s = stress_of(e)
        e = e - (lam * s - target) / (s / lam + lam * slope)
    return e


def stresses(rho, lam_theta, n, c, nu, young, relaxed):
    """E_s, S_θ and the unrelaxed (taut) S_θ at (ρ, λ_θ, N): taut, S_s = C(E_s + νE_θ);
    wrinkled (relaxed law, where the taut S_θ < 0), S_s = Y E_s and S_θ = 0."""
    e_theta = 0.5 * (lam_theta * lam_theta - 1.0)
    target = n / rho
    e_taut = strain_for(target, lambda e: c * (e + nu * e_theta), c)
    s_theta_taut = c * (e_theta + nu * e_taut)
    if not relaxed:
        return e_taut, s_theta_taut, s_theta_taut
    e_wrinkled = strain_for(target, lambda e: young * e, young)
    taut = s_theta_taut >= 0.0
    return (np.where(taut, e_taut, e_wrinkled), np.where(taut, s_theta_taut, 0.0),
            s_theta_taut)


def rhs(rho, y, p, c, nu, young, relaxed):
    """d(r, φ, N)/dρ (module doc) and the unrelaxed S_θ."""
    r, phi, n = y
    lam_theta = r / rho
    e_s, s_theta, s_theta_taut = stresses(rho, lam_theta, n, c, nu, young, relaxed)
    lam_s = np.sqrt(np.maximum(1.0 + 2.0 * e_s, 1e-300))
    t_s = n / r
    t_theta = lam_theta * s_theta / lam_s
    dr = lam_s * np.cos(phi)
    dphi = lam_s * (p - t_theta * np.sin(phi) / r) / t_s
    dn = lam_theta * s_theta * np.cos(phi)
    return np.array([dr, dphi, dn]), s_theta_taut


class Disc:
    """Discs of fractions Φ at strain-reduced tensions γ̃ (arrays of one length, one
    case each), integrated together (module doc)."""

    def __init__(self, phi, nu, tension, pressure=2.0, steps=STEPS):
        phi, tension = np.broadcast_arrays(np.asarray(phi, float), np.asarray(tension, float))
        self.phi, self.tension = phi.ravel(), tension.ravel()
        self.w = 2.0 * np.sqrt(self.phi)
        self.nu = nu
        self.p = pressure
        self.young = 1.0 / (self.tension * self.phi)
        self.c = self.young / (1.0 - nu * nu)
        self.steps = steps

    def integrate(self, s0, relaxed, cases):
        """From the pole with pole stresses S₀ for the cases `cases` (indices): the rim
        tension T_s(W), the unrelaxed S_θ at the rim, and the inner end ℓ/W of the
        wrinkled zone (1 where the disc is taut).  A disc that curls up (r ≤ 0, or the
        tangent turned by π) or loses its tension gives T_s(W) = −∞."""
        w, young, c = self.w[cases], self.young[cases], self.c[cases]
        lam0 = np.sqrt(1.0 + 2.0 * s0 / (c * (1.0 + self.nu)))
        rho = START * w
        y = np.array([lam0 * rho, lam0 * rho * self.p / (2.0 * s0), lam0 * rho * s0])
        h = (w - rho) / self.steps
        ell = np.ones_like(s0)
        failed = np.zeros(s0.shape, dtype=bool)
        args = (self.p, c, self.nu, young, relaxed)
        reset = np.array([[1.0], [0.0], [1.0]]) * np.ones_like(y)

        def zone_end(prev_rho, prev_sig, rho, sig, ell):
            # The first sign change of the unrelaxed S_θ, interpolated within the step.
            crossed = (prev_sig >= 0.0) & (sig < 0.0) & (ell == 1.0)
            frac = prev_sig / np.where(crossed, prev_sig - sig, 1.0)
            return np.where(crossed, (prev_rho + frac * (rho - prev_rho)) / w, ell)

        prev = None
        for _ in range(self.steps):
            k1, sig = rhs(rho, y, *args)
            k2, _ = rhs(rho + h / 2, y + h / 2 * k1, *args)
            k3, _ = rhs(rho + h / 2, y + h / 2 * k2, *args)
            k4, _ = rhs(rho + h, y + h * k3, *args)
            if prev is not None:
                ell = zone_end(*prev, rho, sig, ell)
            prev = (rho, sig)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            rho = rho + h
            bad = ~np.isfinite(y).all(axis=0) | (y[0] <= 0.0) | (y[2] <= 0.0)
            bad |= np.abs(y[1]) >= math.pi
            failed |= bad
            y = np.where(bad, reset, y)
        _, sig = rhs(rho, y, *args)
        ell = zone_end(*prev, rho, sig, ell)
        rim_tension = np.where(failed, -np.inf, y[2] / y[0])
        return rim_tension, np.where(failed, np.nan, sig), ell

    def shoot(self, relaxed=True, shots=8, rounds=18):
        """The pole stress S₀ with T_s(W) = γ = 1 for every case, by a bracket in
        log S₀ narrowed by `shots` trials per round (18 rounds of 8: from [1e-4, 1e4]
        to 1e-14 relative, below the integration's error); returns the rim's
        unrelaxed S_θ and ℓ/W at that S₀."""
        n = len(self.phi)
        lo, hi = np.full(n, math.log(1e-4)), np.full(n, math.log(1e4))
        grid = np.linspace(0.0, 1.0, shots)
        cases = np.repeat(np.arange(n), shots)
        rows = np.arange(n)
        for _ in range(rounds):
            trials = lo[:, None] + (hi - lo)[:, None] * grid[None, :]
            t, _, _ = self.integrate(np.exp(trials.ravel()), relaxed, cases)
            above = t.reshape(trials.shape) > 1.0
            # The largest root: the branch that a rising tension connects to the flat
            # disc.  Below it, discs bent past a hemisphere can reach γ again, which
            # is another, curled solution of the same shooting problem.
            last = shots - 1 - np.argmax(~above[:, ::-1], axis=1)
            if not (above[:, -1] & ~above.all(axis=1)).all():
                raise RuntimeError("no bracket for the pole stress")
            lo, hi = trials[rows, last], trials[rows, last + 1]
        _, sig, ell = self.integrate(np.exp(0.5 * (lo + hi)), relaxed, rows)
        return sig, ell

    def wrinkle_length(self):
        """L/W = 1 − ℓ/W for every case (0 where the disc is taut)."""
        return 1.0 - self.shoot()[1]


def onset(phi, nu, pressure=2.0, steps=STEPS, points=8, rounds=7):
    """γ̃_c(Φ, ν) for each Φ: the rim's S_θ = 0 on the unrelaxed solution, bracketed in
    log γ̃ on [1e-2, 10] with `points` trials per round, then interpolated linearly in
    log γ̃ between the last bracket's ends."""
    phi = np.atleast_1d(np.asarray(phi, float))
    lo, hi = np.full(len(phi), math.log(1e-2)), np.full(len(phi), math.log(10.0))
    grid = np.linspace(0.0, 1.0, points)
    rows = np.arange(len(phi))
    for _ in range(rounds):
        trials = lo[:, None] + (hi - lo)[:, None] * grid[None, :]
        disc = Disc(np.repeat(phi, points), nu, np.exp(trials.ravel()), pressure, steps)
        sig = disc.shoot(relaxed=False)[0].reshape(trials.shape)
        # Taut (S_θ(W) > 0) at high tension, compressed below the onset.
        taut = sig > 0.0
        first = np.argmax(taut, axis=1)
        if not (taut.any(axis=1) & (first > 0)).all():
            raise RuntimeError("no bracket for the onset in [1e-2, 10]")
        s_lo, s_hi = sig[rows, first - 1], sig[rows, first]
        lo, hi = trials[rows, first - 1], trials[rows, first]
    return np.exp(lo + (hi - lo) * (-s_lo) / (s_hi - s_lo))


def small_slope_law(tension, onset_tension):
    """The paper's law L/W = 1 − (γ̃/γ̃_c)^{1/5} below γ̃_c, 0 above."""
    return np.where(tension < onset_tension, 1.0 - (tension / onset_tension) ** 0.2, 0.0)


def check():
    """The reference's own checks: step convergence, the small-slope limit."""
    ok = True
    nu = 1.0 / 3.0
    # Small slope: W/R = 0.02, where L/W = 1 − (γ̃/γ̃_c)^{1/5} holds exactly.
    phi = 1e-4
    g_c = float(onset(phi, nu)[0])
    tensions = np.array([1e-3, 1e-2, 0.1, 0.5 * g_c])
    lw = Disc(phi, nu, tensions).wrinkle_length()
    err = np.max(np.abs(lw - small_slope_law(tensions, g_c)))
    print(f"small slope (W/R = 0.02, ν = 1/3): onset γ̃_c = {g_c:.5f}; "
          f"max |L/W − (1 − (γ̃/γ̃_c)^(1/5))| = {err:.2e} at γ̃ = {tensions}")
    # Measured 4.4e-6 (the steps' error); asserted at 7x.
    ok &= err < 3e-5
    # Steps, at Φ = 0.15 (the finite-slope case furthest from that limit).
    tensions = np.array([1e-3, 1e-2, 0.1])
    runs = {st: Disc(0.15, nu, tensions, steps=st).wrinkle_length() for st in (500, 1000, 2000)}
    d1 = np.max(np.abs(runs[500] - runs[1000]))
    d2 = np.max(np.abs(runs[1000] - runs[2000]))
    print(f"Φ = 0.15, L/W at 500/1000/2000 RK4 steps: largest changes {d1:.1e}, {d2:.1e}")
    # Measured 9.8e-7; asserted at 10x.
    ok &= d2 < 1e-5
    # The unrelaxed solution has no kink: its rim hoop stress converges at RK4's order.
    sig = [Disc(0.15, nu, [1e-2], steps=st).shoot(relaxed=False)[0][0]
           for st in (250, 500, 1000, 2000)]
    changes = np.abs(np.diff(sig))
    print("Φ = 0.15, γ̃ = 1e-2, unrelaxed rim S_θ/γ at 250/500/1000/2000 steps: changes "
          + ", ".join(f"{d:.1e}" for d in changes))
    ok &= bool((changes[1:] < changes[:-1] / 8).all())
    print("checks passed" if ok else "CHECKS FAILED")
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="self-checks only")
    ap.add_argument("--nu", type=float, default=1.0 / 3.0, help="Poisson ratio (default 1/3)")
    ap.add_argument("--pressure", type=float, default=2.0, help="PR/γ (default 2)")
    ap.add_argument("--phi", type=float, nargs="+", default=[0.01, 0.03, 0.08, 0.15])
    ap.add_argument("--lookup", type=float, nargs="+", metavar=("PHI", "GAMMA"),
                    help="L/W at the tensions GAMMA… for a Φ of the committed table "
                    "(interpolated in log γ̃), without computing")
    args = ap.parse_args()
    if args.lookup is not None:
        if len(args.lookup) < 2:
            sys.exit("--lookup: give Φ and at least one γ̃")
        sys.exit(lookup(args.lookup[0], args.lookup[1:], args.nu))
    if not 0.0 <= args.nu < 1.0:
        sys.exit(f"--nu: {args.nu} is outside [0, 1)")
    if args.pressure <= 0.0:
        sys.exit(f"--pressure: {args.pressure} must be positive")
    for phi in args.phi:
        if not 0.0 < phi < 0.25:
            sys.exit(f"--phi: {phi} is outside (0, 0.25)")
    if args.check:
        sys.exit(0 if check() else 1)
    raise SystemExit(write_tables(args))


def lookup(phi, tensions, nu):
    """Prints L/W of the committed tables at (Φ, γ̃) for each γ̃, linear in log γ̃
    between the table's tensions and 0 at and above the onset."""
    data = os.path.join(HERE, "data")
    with open(os.path.join(data, "fft-reference.csv")) as f:
        rows = [r for r in csv.DictReader(f)
                if float(r["phi"]) == phi and abs(float(r["nu"]) - nu) < 1e-9]
    with open(os.path.join(data, "fft-onset-reference.csv")) as f:
        onsets = [float(r["onset_reference"]) for r in csv.DictReader(f)
                  if float(r["phi"]) == phi and abs(float(r["nu"]) - nu) < 1e-9]
    if not rows or not onsets:
        return f"--lookup: Φ = {phi}, ν = {nu:.4g} is not in the tables (run without --lookup)"
    g = np.array([float(r["strain_tension"]) for r in rows] + [onsets[0]])
    lw = np.array([float(r["L_over_W_reference"]) for r in rows] + [0.0])
    for t in tensions:
        if not g[0] <= t:
            return f"--lookup: γ̃ = {t} is below the table's {g[0]}"
        print(f"Φ = {phi}, γ̃ = {t}: L/W = {np.interp(math.log(t), np.log(g), lw):.4f}")
    return 0


def write_tables(args):
    data = os.path.join(HERE, "data")
    os.makedirs(data, exist_ok=True)
    rows, onsets = [], []
    phis = [1e-4] + list(args.phi)
    onset_tensions = onset(phis, args.nu, args.pressure)
    for phi, g_c in zip(phis, onset_tensions):
        onsets.append((phi, args.nu, 2.0 * math.sqrt(phi), g_c))
        print(f"Φ = {phi}, ν = {args.nu:.4g}: onset γ̃_c = {g_c:.6f}", flush=True)
    # The small-slope onset at other Poisson ratios (ν is not given in the paper).
    for nu in SMALL_SLOPE_NUS:
        if abs(nu - args.nu) > 1e-12:
            g_c = float(onset(1e-4, nu, args.pressure)[0])
            onsets.append((1e-4, nu, 0.02, g_c))
            print(f"Φ = 0.0001, ν = {nu:.4g}: onset γ̃_c = {g_c:.6f}", flush=True)
    # All fractions at once: 24 tensions per fraction from 1e-3 up to its onset.
    grid = np.array([np.geomspace(1e-3, g_c, 25)[:-1] for g_c in onset_tensions])
    phi_of = np.repeat(phis, grid.shape[1])
    lw = Disc(phi_of, args.nu, grid.ravel(), args.pressure).wrinkle_length()
    law = small_slope_law(grid.ravel(), 0.4)
    rows = [(p, args.nu, g, l, s) for p, g, l, s in zip(phi_of, grid.ravel(), lw, law)]
    for phi in phis:
        d = np.array([l - s for p, _, _, l, s in rows if p == phi])
        print(f"Φ = {phi}: reference − small-slope law (γ̃_c = 0.4) over γ̃ in [1e-3, onset]: "
              f"RMS {np.sqrt(np.mean(d * d)):.4f}, largest {d[np.argmax(np.abs(d))]:+.4f}")
    write_csv(os.path.join(data, "fft-reference.csv"),
              ["phi", "nu", "strain_tension", "L_over_W_reference", "L_over_W_small_slope_law"],
              rows)
    write_csv(os.path.join(data, "fft-onset-reference.csv"),
              ["phi", "nu", "W_over_R", "onset_reference"], onsets)
    plot(rows, onsets)
    return 0


def write_csv(path, header, rows):
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in rows:
            w.writerow([f"{v:.10g}" for v in row])
    os.replace(tmp, path)
    print(f"wrote {os.path.relpath(path)}")


def plot(rows, onsets):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no figure", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for phi, _, w_over_r, g_c in onsets:
        pts = [(g, l) for p, _, g, l, _ in rows if p == phi]
        g, l = np.array(pts).T
        g = np.append(g, g_c)
        l = np.append(l, 0.0)
        ax.semilogx(g, l, label=f"Φ = {phi:g} (W/R = {w_over_r:.2f})")
    g = np.geomspace(1e-3, 0.4, 200)
    ax.semilogx(g, small_slope_law(g, 0.4), "k--", label="1 − (γ̃/0.4)^{1/5}")
    ax.set_xlabel("γ̃ = γ/(YΦ)")
    ax.set_ylabel("L/W")
    ax.legend(fontsize=8)
    ax.set_title("Tension-field reference, ν = 1/3, PR/γ = 2")
    path = os.path.join(HERE, "figures", "fft-reference.png")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {os.path.relpath(path)}")


if __name__ == "__main__":
    main()
