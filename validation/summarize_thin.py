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
for level in (4, 5):
    for suffix, label, what in BRANCHES:
        name = f"comp{level}r-{T}-{suffix}"
        f = run(name)
        if f is None or f.attrs["n_states"] < 2:
            continue
        b = f["branch"]
        v, g, n = b["vbar"][:], b["tension"][:], b["n_neg"][:].astype(int)
        s = summary(name)
        ended = s["stop"] if s else "failed step (log)"
        points = "; ".join(
            f"{KIND.get(int(p['kind']), '?')} {p['vbar']:.6f}, {p['tension']:.2f}, {int(p['n_neg_before'])}→{int(p['n_neg_after'])}"
            for p in special_points(f)[:6]
        )
        print(
            f"| {level} | {label} | {what} | {len(v)} | {v.min():.5f}..{v.max():.5f} | {g.min():.2f}..{g.max():.2f} | "
            f"{sorted(set(n.tolist()))} | {ended} | {points or '—'} |"
        )

f = run("comp5r-3e-4-A")
if f is not None and f.attrs["n_states"] >= 2:
    b = f["branch"]
    v, g, n = b["vbar"][:], b["tension"][:], b["n_neg"][:].astype(int)
    points = "; ".join(
        f"{KIND.get(int(p['kind']), '?')} {p['vbar']:.6f}, {p['tension']:.2f}, {int(p['n_neg_before'])}→{int(p['n_neg_after'])}"
        for p in special_points(f)[:6]
    )
    print(
        f"| 5 | A, t̄ = 3e-4 | edge-fold branch of the thinner solid (from validation/runs/chain5-3e-4.h5) | {len(v)} | "
        f"{v.min():.5f}..{v.max():.5f} | {g.min():.2f}..{g.max():.2f} | {sorted(set(n.tolist()))} | "
        f"{(summary('comp5r-3e-4-A') or {}).get('stop', 'failed step (log)')} | {points or '—'} |"
    )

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
