"""Table of the deflated composites against the fluid (validation/deflation.sh).

Reads RUNS/fluid-3.h5 and RUNS/composite-T.h5 (their /branch tables) and prints
Markdown: per target v̄, the fluid's Ē and each composite's excess ΔĒ = Ē − Ē_fluid,
both by cubic Hermite interpolation between the traced states that bracket v̄
(dĒ/dv̄ = P̄/6, the first crossing of v̄ along the trace from v̄ = 0.95), the largest
n_neg of the bracketing states, the stabilization energy left (relative to Ē), and
⟨|K|⟩R² of the solid at the states nearest v̄ = 0.8 and 0.6 (`vesicle analyze`).
Usage: python3 validation/deflation.py RUNS
"""
import glob
import json
import os
import subprocess
import sys

import h5py

TARGETS = [0.95, 0.9, 0.85, 0.8, 0.75, 0.7, 0.65, 0.6]
VESICLE = os.environ.get("VESICLE", "target/release/vesicle")


def branch(path):
    with h5py.File(path, "r") as f:
        b = f["branch"]
        return {k: b[k][()] for k in ("vbar", "energy", "pressure", "n_neg",
                                      "stabilization_energy")}


def at(b, v):
    """(Ē, n_neg, k) at the first crossing of v along the branch, or None."""
    vb = b["vbar"]
    for k in range(len(vb) - 1):
        if abs(vb[k] - v) < 1e-9:
            return b["energy"][k], b["n_neg"][k], k
        lo, hi = sorted((vb[k], vb[k + 1]))
        if lo <= v <= hi and hi > lo:
            h = vb[k + 1] - vb[k]
            s = (v - vb[k]) / h
            e0, e1 = b["energy"][k], b["energy"][k + 1]
            d0, d1 = b["pressure"][k] / 6 * h, b["pressure"][k + 1] / 6 * h
            e = ((2 * s**3 - 3 * s**2 + 1) * e0 + (s**3 - 2 * s**2 + s) * d0
                 + (-2 * s**3 + 3 * s**2) * e1 + (s**3 - s**2) * d1)
            near = k if s < 0.5 else k + 1
            return e, max(b["n_neg"][k], b["n_neg"][k + 1]), near
    for k in range(len(vb)):
        if abs(vb[k] - v) < 1e-9:
            return b["energy"][k], b["n_neg"][k], k
    return None


def mean_abs_k(path, state):
    out = subprocess.run([VESICLE, "analyze", path, "--state", str(state), "--json"],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])["mean_abs_k_r2"]


def main(runs):
    fluid = branch(os.path.join(runs, "fluid-3.h5"))
    composites = sorted(glob.glob(os.path.join(runs, "composite-*.h5")),
                        key=lambda p: -float(p.split("composite-")[1][:-3]))
    names = [p.split("composite-")[1][:-3] for p in composites]
    data = [branch(p) for p in composites]
    print("| v̄ | Ē fluid | " + " | ".join(f"ΔĒ, t̄ = {n} (n_neg)" for n in names) + " |")
    print("|---|---|" + "---|" * len(names))
    for v in TARGETS:
        f = at(fluid, v)
        cells = []
        for b in data:
            c = at(b, v)
            cells.append("—" if c is None or f is None else f"{c[0] - f[0]:+.5f} ({c[1]})")
        print(f"| {v:.2f} | {'—' if f is None else f'{f[0]:.6f}'} | " + " | ".join(cells) + " |")
    print()
    print("| t̄ | v̄ reached | steps | largest stabilization energy / Ē | ⟨\\|K\\|⟩R² at v̄ = 0.8 | at v̄ = 0.6 |")
    print("|---|---|---|---|---|---|")
    for n, p, b in zip(names, composites, data):
        rel = max(s / e for s, e in zip(b["stabilization_energy"], b["energy"]))
        ks = []
        for v in (0.8, 0.6):
            c = at(b, v)
            ks.append("—" if c is None else f"{mean_abs_k(p, c[2]):.4f} (state {c[2]}, v̄ = {b['vbar'][c[2]]:.4f})")
        print(f"| {n} | {min(b['vbar']):.4f} | {len(b['vbar']) - 1} | {rel:.1e} | {ks[0]} | {ks[1]} |")


if __name__ == "__main__":
    main(sys.argv[1])
