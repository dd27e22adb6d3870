#!/usr/bin/env bash
# Issue 6 traces: the fluid prolate and oblate branches on icosphere level 4, their
# stability along the way, the oblate's branch point, and the prolate/oblate energy
# crossing; the results go to validation/traces/ (JSON summaries, logs, figures).
# Run files go to $RUNS (default validation/runs, not committed: ~0.4 MB per state).
#
#   bash validation/traces.sh fluid      # the two level-4 fluid traces + compare + plot
#   bash validation/traces.sh speed      # the prolate trace on level 5 (20 steps)
#   LEVEL=3 TBAR=1e-2 bash validation/traces.sh composite   # Φ = 0.15 (see below)
#   TBAR=1e-3 bash validation/traces.sh thin   # thin solid on levels 4-5 -> validation/THIN.md
#   bash validation/traces.sh tbar       # ln t̄ from 1e-2 to 1e-3 at v̄ = 0.95, level 3 (THIN.md)
#
# Each trace uses one thread (RAYON_NUM_THREADS=1) so that two can run side by side
# on 2 cores; wall times per step are in the summaries (step_s).
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${RUNS:-validation/runs}
OUT=validation/traces
mkdir -p "$RUNS" "$OUT"
cargo build --release -q
V=target/release/vesicle
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}

trace() { # name, args...
  local name=$1; shift
  "$V" trace "$@" --out "$RUNS/$name.h5" --force --json \
    2> "$OUT/$name.log" | tail -1 > "$OUT/$name.json" || true
}

case "${1:-fluid}" in
fluid)
  trace prolate-4 --mesh meshes/icosphere-4.off --init prolate --vbar 0.97 --vbar-end 0.6 --ds-max 0.03 &
  trace oblate-4 --mesh meshes/icosphere-4.off --init oblate --stationary --vbar 0.97 --vbar-end 0.55 --ds-max 0.03 &
  wait
  "$V" compare "$RUNS/prolate-4.h5" "$RUNS/oblate-4.h5" --json | tail -1 > "$OUT/crossing-4.json"
  "$V" plot "$RUNS/prolate-4.h5" "$RUNS/oblate-4.h5" --y energy -o "$OUT/fluid-energy-4.png" --force
  ;;
composite)
  # Φ = 0.15, β = 1, ν = 1/3, t̄ = $TBAR on icosphere $LEVEL: from the flat cap at
  # v̄ = 0.95, the minimizer's state (it escapes the axisymmetric saddle along its
  # unstable modes) and the axisymmetric saddle (no escape), both traced up to
  # v̄ = 0.995 (through v̄*, where P̄ = 0); the axisymmetric branch's branch points
  # are left along their null vectors, and the branches' energies compared.
  L=${LEVEL:-3}
  T=${TBAR:-1e-2}
  P="--solid-fraction 0.15 --tbar $T --beta 1"
  for start in roll:"" axi:"--escapes 0"; do
    name=${start%%:*}; flag=${start#*:}
    "$V" solve --mesh meshes/icosphere-$L.off $P --init flat-cap --vbar 0.95 $flag \
      -o "$RUNS/comp$L-$T-$name-start.h5" --force --json 2> "$OUT/comp$L-$T-$name-start.log" \
      | tail -1 > "$OUT/comp$L-$T-$name-start.json" &
  done
  wait
  trace comp$L-$T-roll --from "$RUNS/comp$L-$T-roll-start.h5" --vbar-end 0.995 --ds-max 0.3 --steps 300 --fixed-anchor &
  trace comp$L-$T-axi --from "$RUNS/comp$L-$T-axi-start.h5" --vbar-end 0.995 --ds-max 0.3 --steps 300 --fixed-anchor &
  wait
  n=$(python3 -c "import json; print(len(json.load(open('$OUT/comp$L-$T-axi.json'))['branch_points']))")
  # Both sides of every branch point (names: switched-plus/-minus, with the point's
  # index after "switched" from the second point on).
  for k in $(seq 0 $((n - 1))); do
    tag=$([ "$k" = 0 ] && echo "" || echo "$k")
    for side in + -; do
      s=$([ "$side" = + ] && echo plus || echo minus)
      trace comp$L-$T-switched$tag-$s --from "$RUNS/comp$L-$T-axi.h5" --branch-point $k \
        --direction $side --ds 0.02 --ds-max 0.3 --vbar-end 0.995 --steps 150 --fixed-anchor &
    done
    wait
    for s in plus minus; do
      "$V" compare "$RUNS/comp$L-$T-roll.h5" "$RUNS/comp$L-$T-switched$tag-$s.h5" --json \
        | tail -1 > "$OUT/comp$L-$T-roll-vs-switched$tag-$s.json" || true
    done
  done
  "$V" compare "$RUNS/comp$L-$T-roll.h5" "$RUNS/comp$L-$T-axi.h5" --json | tail -1 > "$OUT/comp$L-$T-roll-vs-axi.json" || true
  for x in tension vbar; do
    "$V" plot "$RUNS"/comp$L-$T-roll.h5 "$RUNS"/comp$L-$T-axi.h5 "$RUNS"/comp$L-$T-switched*.h5 \
      --x $x --y energy -o "$OUT/comp$L-$T-energy-$x.png" --force
  done
  python3 validation/summarize_traces.py "$RUNS"/comp$L-$T-*.h5 > "$OUT/comp$L-$T-summary.txt"
  ;;
thin)
  # Φ = 0.15, β = 1, ν = 1/3, t̄ = $TBAR on icosphere levels 4 and 5, reached by refinement
  # (--refine 1: the level-3 flat-cap vesicle and its equilibrium Loop-subdivided; a
  # level-4 start from its own flat cap does not converge at t̄ = 1e-3). Tolerances sit
  # above the residual floor of the stiff membrane (~1.1e-10 at level 4, ~1e-9 at 5).
  #   A: the minimizer's state at v̄ = 0.95 (two edge folds), traced up;
  #   E: the minimizer's escape from A just past A's branch point (its state nearest
  #      v̄ = 0.9762 with n_neg ≥ 1), traced down and up; E2: E from v̄ = 0.9723 with a
  #      fresh anchor, round E's fold (the turn there needs ds ~ 1e-6);
  #   B: the minimizer's state from the flat cap at v̄ = 0.98, traced down (level 4).
  # Direct switching at A's branch point fails (closing notes of issue 6); the escape
  # reaches the stable branch beyond it instead.
  T=${TBAR:-1e-3}
  P="--solid-fraction 0.15 --tbar $T --beta 1"
  solve() { # name, args...
    local name=$1; shift
    "$V" solve "$@" -o "$RUNS/$name.h5" --force --json 2> "$OUT/$name.log" | tail -1 > "$OUT/$name.json"
  }
  up="--vbar-end 0.99 --ds-max 0.3 --steps 150 --fixed-anchor --eigenvalues 4"
  down="--vbar-end 0.95 --ds-max 0.3 --steps 150 --fixed-anchor --eigenvalues 4"
  solve comp3-$T-A-start --mesh meshes/icosphere-3.off $P --init flat-cap --vbar 0.95 &
  solve comp3-$T-hi-start --mesh meshes/icosphere-3.off $P --init flat-cap --vbar 0.98 --tolerance 1e-9 &
  wait
  solve comp4r-$T-start --init "$RUNS/comp3-$T-A-start.h5" --refine 1 --vbar 0.95 --tolerance 1e-9 &
  solve comp4r-$T-B-start --init "$RUNS/comp3-$T-hi-start.h5" --refine 1 --vbar 0.98 --tolerance 1e-9 &
  wait
  solve comp5r-$T-start --init "$RUNS/comp4r-$T-start.h5" --refine 1 --vbar 0.95 --tolerance 1e-9 &
  trace comp4r-$T-A --from "$RUNS/comp4r-$T-start.h5" --tolerance 1e-9 $up &
  wait
  trace comp5r-$T-A --from "$RUNS/comp5r-$T-start.h5" --tolerance 1e-8 $up &
  trace comp4r-$T-B-down --from "$RUNS/comp4r-$T-B-start.h5" --tolerance 1e-9 $down &
  K=$(python3 -c "
import h5py, numpy as np
b = h5py.File('$RUNS/comp4r-$T-A.h5', 'r', locking=False)['branch']
v, n = b['vbar'][:], b['n_neg'][:]
print(int(np.argmin(np.where(n >= 1, abs(v - 0.9762), np.inf))))")
  solve comp4r-$T-E-start --init "$RUNS/comp4r-$T-A.h5:$K" --vbar 0.9762 --tolerance 1e-9
  solve comp5r-$T-E-start --init "$RUNS/comp4r-$T-E-start.h5" --refine 1 --vbar 0.9762 --tolerance 1e-8 &
  trace comp4r-$T-E-down --from "$RUNS/comp4r-$T-E-start.h5" --tolerance 1e-9 $down &
  trace comp4r-$T-E-up --from "$RUNS/comp4r-$T-E-start.h5" --tolerance 1e-9 $up &
  wait
  trace comp5r-$T-E-down --from "$RUNS/comp5r-$T-E-start.h5" --tolerance 1e-8 $down &
  trace comp5r-$T-E-up --from "$RUNS/comp5r-$T-E-start.h5" --tolerance 1e-8 $up &
  solve comp4r-$T-E2-start --init "$RUNS/comp4r-$T-E-down.h5:20" --vbar 0.9723 --stationary --tolerance 1e-9
  trace comp4r-$T-E2-down --from "$RUNS/comp4r-$T-E2-start.h5" --tolerance 1e-9 --vbar-end 0.95 \
    --ds-max 0.1 --ds-min 1e-9 --steps 110 --fixed-anchor --eigenvalues 4
  wait
  # The thinnest t̄ resolved at level 5 (TOL=1e-8 bash validation/tbar_chain.sh 3e-4 1e-4
  # first): its edge-fold branch up to its first stability change.
  if [ -f "$RUNS/chain5-3e-4.h5" ]; then
    trace comp5r-3e-4-A --from "$RUNS/chain5-3e-4.h5" --tolerance 2e-8 --vbar-end 0.99 \
      --ds-max 0.3 --steps 120 --fixed-anchor
  fi
  for L in 4 5; do
    for b in E-down B-down; do
      if [ -f "$RUNS/comp${L}r-$T-$b.h5" ]; then
        "$V" compare "$RUNS/comp${L}r-$T-A.h5" "$RUNS/comp${L}r-$T-$b.h5" --json \
          | tail -1 > "$OUT/comp${L}r-$T-A-vs-$b.json" || true
      fi
    done
    runs=()
    for b in A E-down E-up E2-down B-down; do
      if [ -f "$RUNS/comp${L}r-$T-$b.h5" ]; then runs+=("$RUNS/comp${L}r-$T-$b.h5"); fi
    done
    "$V" plot "${runs[@]}" --relative-to "$RUNS/comp${L}r-$T-A.h5" \
      -o validation/figures/thin$L-$T-energy.png --force
  done
  # The two states at the level-5 crossing: the stored states of A and E nearest it.
  python3 - "$RUNS" "$T" <<'PY' | while read -r run k name; do
import json, sys, h5py, numpy as np
runs, t = sys.argv[1], sys.argv[2]
c = json.load(open(f"validation/traces/comp5r-{t}-A-vs-E-down.json"))["crossings"][0]["vbar"]
for b, name in (("A", "A"), ("E-down", "E")):
    v = h5py.File(f"{runs}/comp5r-{t}-{b}.h5", "r", locking=False)["branch"]["vbar"][:]
    print(f"{runs}/comp5r-{t}-{b}.h5", int(np.argmin(abs(v - c))), name)
PY
    "$V" render "$run" --state "$k" --color H --views z,iso -o validation/figures/thin5-$T-$name-crossing.png --force
  done
  python3 validation/summarize_thin.py "$T" > validation/THIN.md
  ;;
tbar)
  # Continuation in ln t̄ at fixed v̄ = 0.95 (Φ = 0.15, β = 1) on level 3 from a solved
  # start at t̄ = 1e-2 down to 1e-3, at three corrector tolerances; the section
  # "Continuation in t̄ at fixed v̄" of validation/THIN.md (validation/summarize_param.py).
  "$V" solve --mesh meshes/icosphere-3.off --solid-fraction 0.15 --tbar 1e-2 --vbar 0.95 \
    -o "$RUNS/tbar3-start.h5" --force --json 2> "$OUT/tbar3-start.log" | tail -1 > "$OUT/tbar3-start.json"
  for tol in 1e-10 1e-9 1e-8; do
    trace tbar3-$tol --from "$RUNS/tbar3-start.h5" --parameter tbar --log --end 1e-3 \
      --fixed-anchor --ds 0.5 --ds-max 1 --tolerance $tol
  done
  python3 validation/summarize_param.py
  ;;
speed)
  trace prolate-5 --mesh meshes/icosphere-5.off --init prolate --vbar 0.97 --vbar-end 0.6 --steps 20
  ;;
*) echo "usage: $0 fluid|speed|composite|thin|tbar" >&2; exit 2 ;;
esac
