"""validation/THIN.md from the thin-solid runs of `bash validation/traces.sh thin`
(run files in validation/runs, compare summaries in validation/traces): the branches
of the composite Φ = 0.15, β = 1, t̄ = T on icosphere levels 4 and 5, their stability
changes and special points as the trace located them, and the energy crossing of the
edge-fold branch A with the polygonal-fold branch E at each level.

    python3 validation/summarize_thin.py 1e-3 > validation/THIN.md

Every number is read from a run file or a `vesicle compare --json` summary; nothing is
typed in. A trace that stopped early (a failed step) keeps the states it finished, and
its table row says where it stopped.
"""
import json
import os
import sys

import h5py
import numpy as np

T = sys.argv[1] if len(sys.argv) > 1 else "1e-3"
RUNS = os.environ.get("RUNS", "validation/runs")
OUT = "validation/traces"
KIND = {0: "fold", 1: "branch point", 2: "crossing"}

BRANCHES = [
    ("A", "A", "edge-fold branch from v̄ = 0.95, traced up"),
    ("E-down", "E", "polygonal fold (escape from A past its branch point), traced down"),
    ("E-up", "E", "the same, traced up"),
    ("E2-down", "E", "E again from v̄ = 0.9723 with a fresh anchor, round its fold (ds_min 1e-9)"),
    ("B-down", "B", "the minimizer's state from the flat cap at v̄ = 0.98, traced down"),
]


def run(name):
    path = f"{RUNS}/{name}.h5"
    return h5py.File(path, "r", locking=False) if os.path.exists(path) else None


def summary(name):
    path = f"{OUT}/{name}.json"
    try:
        with open(path) as f:
            return json.loads(f.read().strip().splitlines()[-1])
    except (OSError, ValueError, IndexError):
        return None


def ended(name):
    """How a trace ended: its summary's stop reason, the error its log ends with, or
    that it was stopped without either (killed by hand)."""
    s = summary(name)
    if s:
        return s["stop"]
    try:
        with open(f"{OUT}/{name}.log") as f:
            last = f.read().strip().splitlines()[-1]
    except (OSError, IndexError):
        return "unknown"
    if last.startswith("error:"):
        reason = last.split("last rejection: ")[-1] if "last rejection" in last else last[7:]
        return "failed: " + reason[:80]
    return "stopped by hand (no summary)"


def special_points(f):
    if f is None or "special_points" not in f:
        return []
    g = f["special_points"]
    n = int(f.attrs.get("n_special_points", len(g["vbar"])))
    rows = []
    for i in range(n):
        rows.append({c: g[c][i] for c in ("kind", "vbar", "energy", "tension", "n_neg_before", "n_neg_after", "vbar_error")})
    return rows


print(f"# Thin solid: Φ = 0.15, β = 1, ν = 1/3, t̄ = {T} on icosphere levels 4 and 5\n")
print(
    "Made by `bash validation/traces.sh thin` (the commands are that script's `thin` block; "
    "run files in validation/runs, not committed; JSON summaries and logs in validation/traces), "
    "summarized by `python3 validation/summarize_thin.py "
    f"{T} > validation/THIN.md`. One thread per run, several runs side by side on the shared "
    "2-core machine: wall times are loaded.\n"
)
print(
    "Levels 4 and 5 are reached by refinement (`solve --init RUN.h5 --refine 1`): the level-3 "
    "flat-cap vesicle and its equilibrium are Loop-subdivided, so the solid's rim and reference "
    "are those labelled on icosphere level 3 at every level (module doc of `vesicle::model::vesicle`). "
    "A level-4 composite at this t̄ does not converge from its own flat cap.\n"
)

print("## Starts\n")
print("| run | level | vertices | v̄ | Ē | γ̄ | n_neg | Newton iterations |")
print("|---|---|---|---|---|---|---|---|")
for name in [f"comp3-{T}-A-start", f"comp4r-{T}-start", f"comp5r-{T}-start", f"comp3-{T}-hi-start", f"comp4r-{T}-B-start", f"comp4r-{T}-E-start", f"comp5r-{T}-E-start"]:
    f = run(name)
    if f is None or f.attrs["n_states"] == 0:
        continue
    b = f["branch"]
    print(
        f"| {name} | {f.attrs.get('mesh_level', '?')} | {f['mesh/reference_points'].shape[0]} | {b['vbar'][0]:.5f} | {b['energy'][0]:.7f} | "
        f"{b['tension'][0]:.3f} | {int(b['n_neg'][0])} | {int(b['iterations'][0])} |"
    )

print("\n## Branches and their special points\n")
print(
    "n_neg is the number of negative eigenvalues of the constrained, mass-weighted Hessian "
    "(physical: fluid tangential and rigid motions removed). Special points are located by the "
    "trace (folds on dv̄/ds, branch points on a change of n_neg) to the stated v̄ tolerance.\n"
)
print("| level | branch | what | states | v̄ range | γ̄ range | n_neg seen | ended | special points (v̄, γ̄, n_neg) |")
print("|---|---|---|---|---|---|---|---|---|")


def branch_row(level, label, what, name):
    """One row of the branches table, or nothing for a run with fewer than 2 states."""
    f = run(name)
    if f is None or f.attrs["n_states"] < 2:
        return
    b = f["branch"]
    v, g, n = b["vbar"][:], b["tension"][:], b["n_neg"][:].astype(int)
    points = "; ".join(
        f"{KIND.get(int(p['kind']), '?')} {p['vbar']:.6f}, {p['tension']:.2f}, {int(p['n_neg_before'])}→{int(p['n_neg_after'])}"
        for p in special_points(f)[:6]
    )
    print(
        f"| {level} | {label} | {what} | {len(v)} | {v.min():.5f}..{v.max():.5f} | {g.min():.2f}..{g.max():.2f} | "
        f"{sorted(set(n.tolist()))} | {ended(name)} | {points or '—'} |"
    )


for level in (4, 5):
    for suffix, label, what in BRANCHES:
        branch_row(level, label, what, f"comp{level}r-{T}-{suffix}")
branch_row(5, "A, t̄ = 3e-4", "edge-fold branch of the thinner solid (from validation/runs/chain5-3e-4.h5)", "comp5r-3e-4-A")

print("\n## Zero pressure\n")
print("v̄* where P̄ = 0 along a branch (linear interpolation between the bracketing states), with Ē and γ̄ there.\n")
print("| level | branch | v̄* | Ē | γ̄ |")
print("|---|---|---|---|---|")
for level in (4, 5):
    for suffix, label, _ in BRANCHES:
        f = run(f"comp{level}r-{T}-{suffix}")
        if f is None or f.attrs["n_states"] < 2:
            continue
        b = f["branch"]
        v, p, e, g = (b[c][:] for c in ("vbar", "pressure", "energy", "tension"))
        for i in np.nonzero(np.sign(p[:-1]) != np.sign(p[1:]))[0]:
            w = p[i] / (p[i] - p[i + 1])
            lerp = lambda x: x[i] + w * (x[i + 1] - x[i])
            print(f"| {level} | {label} ({suffix}) | {lerp(v):.5f} | {lerp(e):.7f} | {lerp(g):.3f} |")

print("\n## Energy crossings (first-order transitions)\n")
print(
    "From `vesicle compare A.h5 B.h5 --json` (Hermite interpolation with dĒ/dv̄ = P̄/6; "
    "`vbar_uncertainty` is the distance to the chord root, a conservative bound).\n"
)
print("| level | branches | v̄ | ± | Ē | γ̄ (first) | γ̄ (second) | lower below → above |")
print("|---|---|---|---|---|---|---|---|")
for level in (4, 5):
    for other in ("E-down", "B-down"):
        s = summary(f"comp{level}r-{T}-A-vs-{other}")
        if not s:
            continue
        if not s["crossings"]:
            c = s.get("closest") or {}
            print(f"| {level} | A, {other} | none in {s.get('overlap')} | | | | | {s.get('lower')} lower (closest ΔĒ {c.get('energy_difference', float('nan')):.2e}) |")
        for c in s["crossings"]:
            print(
                f"| {level} | A, {other} | {c['vbar']:.6f} | {c['vbar_uncertainty']:.1e} | {c['energy']:.7f} | "
                f"{c['tension_a']:.2f} | {c['tension_b']:.2f} | {c['lower_below']} → {c['lower_above']} |"
            )

print("\n## How fine a mesh the thin solid needs\n")
print(
    "The same composite at v̄ = 0.95 solved on level 3 from the flat cap and refined to levels 4 and 5 "
    "(`TOL=1e-8 bash validation/tbar_chain.sh 3e-4 1e-4`; t̄ = 1e-3 is the A start of this page). "
    "ΔĒ is the change from the next coarser level: at a resolved t̄ it falls fast with the level.\n"
)
print("| t̄ | level | vertices | Ē | ΔĒ | γ̄ | n_neg | Newton iterations |")
print("|---|---|---|---|---|---|---|---|")
for t, names in [(T, [f"comp3-{T}-A-start", f"comp4r-{T}-start", f"comp5r-{T}-start"])] + [
    (t, [f"chain{L}-{t}" for L in (3, 4, 5)]) for t in ("3e-4", "1e-4")
]:
    previous = None
    for name in names:
        f = run(name)
        if f is None or f.attrs["n_states"] == 0:
            print(f"| {t} | {name} | | not converged (log: validation/traces/{name}.log) | | | | |")
            previous = None
            continue
        b = f["branch"]
        e = b["energy"][0]
        d = f"{e - previous:+.2e}" if previous is not None else ""
        print(
            f"| {t} | {f.attrs.get('mesh_level', '?')} | {f['mesh/reference_points'].shape[0]} | {e:.7f} | {d} | "
            f"{b['tension'][0]:.3f} | {int(b['n_neg'][0])} | {int(b['iterations'][0])} |"
        )
        previous = e

print("\n## Speed\n")
print("| run | level | accepted steps | rejected | median s/step | median Newton its/step |")
print("|---|---|---|---|---|---|")
for level in (4, 5):
    for suffix, _, _ in BRANCHES:
        s = summary(f"comp{level}r-{T}-{suffix}")
        if not s or not s.get("step_s"):
            continue
        print(
            f"| {suffix} | {level} | {s['accepted_steps']} | {s['rejected_steps']} | {np.median(s['step_s']):.1f} | "
            f"{np.median(s['newton_iterations']):.0f} |"
        )

print("\n## Figures\n")
for level in (4, 5):
    print(f"- `validation/figures/thin{level}-{T}-energy.png`: Ē − Ē_A(v̄) of every branch at level {level} (`vesicle plot --relative-to`), dashed where unstable.")
print(f"- `validation/figures/thin5-{T}-A-crossing.png`, `thin5-{T}-E-crossing.png`: the two states at the level-5 crossing (coloured by H R, solid rim drawn), views z and iso.")


def first_point(name, kind):
    for p in special_points(run(name)):
        if int(p["kind"]) == kind:
            return p
    return None


print("\n## What the tables show\n")
for level in (4, 5):
    bp = first_point(f"comp{level}r-{T}-A", 1)
    fold = first_point(f"comp{level}r-{T}-E-down", 0) or first_point(f"comp{level}r-{T}-E2-down", 0)
    s = summary(f"comp{level}r-{T}-A-vs-E-down")
    cross = s["crossings"][0] if s and s["crossings"] else None
    parts = [f"**Level {level}.**"]
    if bp is not None:
        parts.append(
            f"The edge-fold branch A (two folds on opposite edges of the solid) is stable from v̄ = 0.95 "
            f"up to its branch point at v̄ = {bp['vbar']:.6f} (γ̄ = {bp['tension']:.2f}), where n_neg goes "
            f"{int(bp['n_neg_before'])} → {int(bp['n_neg_after'])}."
        )
    if fold is not None:
        parts.append(
            f"The polygonal-fold branch E (three folds) is stable from its fold at v̄ = {fold['vbar']:.6f} "
            f"(γ̄ = {fold['tension']:.2f}) upwards."
        )
    if cross is not None:
        parts.append(
            f"Their energies cross at v̄ = {cross['vbar']:.6f} (γ̄ = {cross['tension_a']:.2f} on A, "
            f"{cross['tension_b']:.2f} on E): A is lower below, E above, so the transition is "
            f"discontinuous (first order), with both states stable on either side of it."
        )
    if bp is not None and fold is not None:
        parts.append(
            f"Between E's fold and A's branch point, v̄ ∈ [{fold['vbar']:.5f}, {bp['vbar']:.5f}], the two "
            f"coexist (hysteresis): inflating from A, the vesicle stays on A past the crossing until A "
            f"loses stability; deflating from E, it stays on E until E's fold."
        )
    print(" ".join(parts) + "\n")
a4, e2 = run(f"comp4r-{T}-A"), run(f"comp4r-{T}-E2-down")
e2_folds = [p for p in special_points(e2) if int(p["kind"]) == 0]
s5 = summary(f"comp5r-{T}-A-vs-E-down")
if a4 is not None and len(e2_folds) >= 2:
    b = a4["branch"]
    k = int(np.argmax(b["vbar"][:]))
    upper = e2_folds[1]
    print(
        f"The unstable continuations of A past its branch point and of E past its fold meet near the "
        f"same point on level 4: A's trace stops at a sharp turn at v̄ = {b['vbar'][k]:.5f} "
        f"(γ̄ = {b['tension'][k]:.2f}), and E2's unstable branch turns at a fold at "
        f"v̄ = {upper['vbar']:.5f} (γ̄ = {upper['tension']:.2f}), with the energy difference to A "
        f"going to zero there (figure): the two are probably one S-shaped family.\n"
    )
if s5 and s5["crossings"]:
    print(
        f"The paper reports roll → fold near γ̄ ≈ 20 for t̄ ≈ 1.2e-4 as a discontinuous transition "
        f"between competing branches whose energies cross; here the crossing lies at "
        f"γ̄ = {s5['crossings'][0]['tension_a']:.1f} on A for t̄ = {T} (level 5), and the paper's "
        f"thresholds in γ̄ do not depend on t̄ (PHYSICS.md).\n"
    )
print(
    "**Caveat: the rim.** The solid is the set of faces labelled on icosphere level 3, whose boundary "
    "zigzags; the folds of both patterns sit at its corners (pictures), and the energy difference "
    "between the two patterns (~1e-3 of Ē) is of the size of the rim's effect on Ē (the membrane-locking "
    "sequence of `vesicle validate --only stiff-cases`, module doc of src/studies/stiff.rs, "
    "reaches t̄ = 1e-3 on a level-4 vesicle with its own, smoother rim; compare its Ē at v̄ = 0.95 "
    "with the level-4 start above). Which pattern wins, "
    "and at which γ̄, may therefore depend on the rim; a rim labelled on level 5 (start at "
    "t̄ = 1e-2 and lower t̄) is the next check."
)

# The continuation in t̄ (bash validation/traces.sh tbar), if its summaries exist.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from summarize_param import section  # noqa: E402

print()
print(section())
