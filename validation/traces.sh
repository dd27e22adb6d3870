#!/usr/bin/env bash
# Issue 6 traces: the fluid prolate and oblate branches on icosphere level 4, their
# stability along the way, the oblate's branch point, and the prolate/oblate energy
# crossing; the results go to validation/traces/ (JSON summaries, logs, figures).
# Run files go to $RUNS (default validation/runs, not committed: ~0.4 MB per state).
#
#   bash validation/traces.sh fluid      # the two level-4 fluid traces + compare + plot
#   bash validation/traces.sh speed      # the prolate trace on level 5 (20 steps)
#   LEVEL=3 bash validation/traces.sh composite   # Φ = 0.15, t̄ = 1e-3 (see below)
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
    2> "$OUT/$name.log" | tail -1 > "$OUT/$name.json"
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
  # Φ = 0.15, β = 1, ν = 1/3, t̄ = 1e-3 on icosphere $LEVEL: from the flat cap at
  # v̄ = 0.95, the minimizer's state (it escapes the axisymmetric saddle along its
  # unstable modes) and the axisymmetric state (stationary), both traced up to
  # v̄ = 0.995 (through v̄*, where P̄ = 0); the axisymmetric branch's branch points
  # are left along their null vectors, and the branches' energies compared.
  L=${LEVEL:-3}
  P="--solid-fraction 0.15 --tbar 1e-3 --beta 1"
  for start in roll:"" axi:--stationary; do
    name=${start%%:*}; flag=${start#*:}
    "$V" solve --mesh meshes/icosphere-$L.off $P --init flat-cap --vbar 0.95 $flag \
      -o "$RUNS/comp$L-$name-start.h5" --force --json 2> "$OUT/comp$L-$name-start.log" \
      | tail -1 > "$OUT/comp$L-$name-start.json" &
  done
  wait
  trace comp$L-roll --from "$RUNS/comp$L-roll-start.h5" --vbar-end 0.995 --ds-max 0.1 --steps 400 --fixed-anchor &
  trace comp$L-axi --from "$RUNS/comp$L-axi-start.h5" --vbar-end 0.995 --ds-max 0.1 --steps 400 --fixed-anchor &
  wait
  n=$(python3 -c "import json; print(len(json.load(open('$OUT/comp$L-axi.json'))['branch_points']))")
  for k in $(seq 0 $((n - 1))); do
    trace comp$L-switched-$k --from "$RUNS/comp$L-axi.h5" --branch-point $k --ds 0.02 \
      --ds-max 0.03 --vbar-end 0.995 --steps 80 || true
    "$V" compare "$RUNS/comp$L-roll.h5" "$RUNS/comp$L-switched-$k.h5" --json \
      | tail -1 > "$OUT/comp$L-roll-vs-switched-$k.json" || true
  done
  "$V" compare "$RUNS/comp$L-roll.h5" "$RUNS/comp$L-axi.h5" --json | tail -1 > "$OUT/comp$L-roll-vs-axi.json" || true
  "$V" plot "$RUNS"/comp$L-roll.h5 "$RUNS"/comp$L-axi.h5 "$RUNS"/comp$L-switched-*.h5 \
    --x tension --y energy -o "$OUT/comp$L-energy-tension.png" --force
  ;;
speed)
  trace prolate-5 --mesh meshes/icosphere-5.off --init prolate --vbar 0.97 --vbar-end 0.6 --steps 20
  ;;
*) echo "usage: $0 fluid|speed" >&2; exit 2 ;;
esac
