#!/usr/bin/env bash
# The stable roll of the composite Φ = 0.15, β = 1, ν = 1/3, t̄ = 1e-2 at v̄ = 0.95 with
# radial fluid motion (no stabilization) on composite nets of N rim vertices, for its
# convergence over the rim resolution (validation/COMPOSITE_NETS.md). Each net:
#   1. `vesicle mesh composite --rim-vertices N` (seed 1);
#   2. the minimizing solve at t̄ = 1e-1 from the net's own flat cap (at t̄ = 1e-2 the
#      flat cap is too far from the roll for the radial solve on N ≥ 48);
#   3. `vesicle trace --parameter tbar --log --end 1e-2`, whose last step lands on
#      t̄ = 1e-2 and is corrected there at fixed t̄.
# Each finished net leaves validation/data/composite_radial/n<N>.json (the /branch row
# of the trace's last state, the net's, solve's and trace's reports or the trace's
# error, the smallest angles of the control triangles, and the wall and CPU times of
# the steps); a net with that file is skipped, so the script resumes. The run files stay
# in validation/runs/composite-radial/ (not committed).
#   bash validation/composite_radial.sh 24 48 96 192
#   python3 validation/composite_radial.py     # the table with observed orders
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${VESICLE:-target/release/vesicle}
RUNS=validation/runs/composite-radial
DATA=validation/data/composite_radial
mkdir -p "$RUNS" "$DATA"
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
PHYSICS=(--solid-fraction 0.15 --beta 1 --nu 0.3333333333333333 --fluid-motion radial)

one() { # N
  local n=$1 base=$RUNS/n$1
  [ -s "$DATA/n$n.json" ] && { echo "n$n: done"; return 0; }
  "$BIN" --json mesh composite --solid-fraction 0.15 --rim-vertices "$n" --seed 1 \
    -o "$base.ply" --force | tail -n 1 > "$base.net.json"
  /usr/bin/time -f '%e %U' -o "$base.solve.time" "$BIN" --json solve --mesh "$base.ply" \
    "${PHYSICS[@]}" --tbar 1e-1 --vbar 0.95 --init flat-cap --max-iterations 1000 \
    -o "$base-t1.h5" --force 2> "$base.solve.log" | tail -n 1 > "$base.solve.json"
  # A trace that fails (the step collapses) is a result too: its states so far and its
  # error are recorded.
  local traced=0
  /usr/bin/time -f '%e %U' -o "$base.trace.time" "$BIN" --json trace --from "$base-t1.h5" \
    --parameter tbar --log --end 1e-2 --ds 0.1 --ds-max 0.3 \
    -o "$base-trace.h5" --force 2> "$base.trace.log" > "$base.trace.out" || traced=$?
  tail -n 1 "$base.trace.out" > "$base.trace.json"
  python3 - "$n" "$base" "$traced" > "$DATA/n$n.json.tmp" <<'EOF'
import json, sys
import h5py
import numpy as np
n, base, traced = sys.argv[1], sys.argv[2], int(sys.argv[3])

def min_angles(points, faces, solid):
    """Smallest interior angle (degrees) of the fluid's and of the solid's control
    triangles."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    def angle(p, q, r):
        u, v = q - p, r - p
        cos = (u * v).sum(1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
        return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    m = np.minimum(np.minimum(angle(a, b, c), angle(b, c, a)), angle(c, a, b))
    return {"fluid": float(m[~solid].min()), "solid": float(m[solid].min())}
def seconds(step):
    wall, cpu = map(float, open(f"{base}.{step}.time").read().split()[-2:])
    return {"wall_s": wall, "cpu_s": cpu}
load = lambda suffix: json.load(open(f"{base}.{suffix}.json"))
with h5py.File(f"{base}-trace.h5", "r") as run:
    branch = run["branch"]
    last = {name: branch[name][-1].item() for name in branch}
    faces = run["mesh"]["faces"][()]
    solid = run["mesh"]["face_is_solid"][()].astype(bool)
    states = sorted(run["states"])
    angles = {
        "input": min_angles(run["mesh"]["input_points"][()], faces, solid),
        "first_state": min_angles(run["states"][states[0]]["control_points"][()], faces, solid),
        "last_state": min_angles(run["states"][states[-1]]["control_points"][()], faces, solid),
    }
errors = [l for l in open(f"{base}.trace.log") if l.startswith("error:")]
print(json.dumps({
    "rim_vertices": int(n),
    "net": load("net"),
    "solve": {k: v for k, v in load("solve").items() if not isinstance(v, list)},
    "trace": {k: v for k, v in load("trace").items() if not isinstance(v, list)}
    if traced == 0 else {"exit_code": traced, "error": errors[-1].strip() if errors else None},
    "last_state": last,
    "min_control_angle_deg": angles,
    "time": {"solve": seconds("solve"), "trace": seconds("trace")},
    "threads": 1,
}, indent=1))
EOF
  mv "$DATA/n$n.json.tmp" "$DATA/n$n.json"
  echo "n$n: solve $(cat "$base.solve.time") s, trace $(cat "$base.trace.time") s (wall, CPU)"
}

[ $# -gt 0 ] || { echo "usage: $0 N [N ...]   (rim vertices, e.g. 24 48 96 192)" >&2; exit 2; }
for n in "$@"; do one "$n"; done
