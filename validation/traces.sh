#!/usr/bin/env bash
# Issue 6 traces: the fluid prolate and oblate branches on icosphere level 4, their
# stability along the way, the oblate's branch point, and the prolate/oblate energy
# crossing; the results go to validation/traces/ (JSON summaries, logs, figures).
# Run files go to $RUNS (default validation/runs, not committed: ~0.4 MB per state).
#
#   bash validation/traces.sh fluid      # the two level-4 fluid traces + compare + plot
#   bash validation/traces.sh speed      # the prolate trace on level 5 (20 steps)
#   LEVEL=3 TBAR=1e-2 bash validation/traces.sh composite   # Φ = 0.15 (see below)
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
speed)
  trace prolate-5 --mesh meshes/icosphere-5.off --init prolate --vbar 0.97 --vbar-end 0.6 --steps 20
  ;;
*) echo "usage: $0 fluid|speed" >&2; exit 2 ;;
esac
