"""Summary numbers of the composite traces of validation/traces.sh (run files in
validation/runs): v̄* (γ̄ = 0, by linear interpolation between the bracketing states),
Ē there, the range of v̄ and γ̄, the stability count, and the energy of each branch at
a few v̄ (linear interpolation on the first piece of the branch monotone in v̄).

    python3 validation/summarize_traces.py validation/runs/comp3-1e-2-*.h5
"""
import sys
import h5py
import numpy as np

for path in sys.argv[1:]:
    with h5py.File(path, "r", locking=False) as f:
        b = f["branch"]
        v, e, g, n = (b[c][:] for c in ("vbar", "energy", "tension", "n_neg"))
    line = [f"{path}: {len(v)} states, v̄ {v.min():.5f}..{v.max():.5f}, γ̄ {g.min():.3f}..{g.max():.3f}, n_neg {sorted(set(n.astype(int).tolist()))}"]
    k = np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]
    for i in k:
        s = g[i] / (g[i] - g[i + 1])
        line.append(f"v̄* = {v[i] + s * (v[i + 1] - v[i]):.5f} (Ē = {e[i] + s * (e[i + 1] - e[i]):.6f})")
    for target in (0.95, 0.97, 0.98):
        j = np.nonzero((v[:-1] - target) * (v[1:] - target) <= 0)[0]
        if len(j):
            i = j[0]
            s = (target - v[i]) / (v[i + 1] - v[i])
            line.append(f"Ē({target}) = {e[i] + s * (e[i + 1] - e[i]):.6f}")
    print("; ".join(line))
