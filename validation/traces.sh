#!/usr/bin/env bash
# Issue 6 traces: the fluid prolate and oblate branches on icosphere level 4, their
# stability along the way, the oblate's branch point, and the prolate/oblate energy
# crossing; the results go to validation/traces/ (JSON summaries, logs, figures).
# Run files go to $RUNS (default validation/runs, not committed: ~0.4 MB per state).
#
#   bash validation/traces.sh fluid      # the two level-4 fluid traces + compare + plot
#   bash validation/traces.sh speed      # the prolate trace on level 5 (20 steps)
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
  trace prolate-4 --mesh meshes/icosphere-4.off --init prolate --vbar 0.97 --vbar-end 0.6 &
  trace oblate-4 --mesh meshes/icosphere-4.off --init oblate --stationary --vbar 0.97 --vbar-end 0.55 &
  wait
  "$V" compare "$RUNS/prolate-4.h5" "$RUNS/oblate-4.h5" --json | tail -1 > "$OUT/crossing-4.json"
  "$V" plot "$RUNS/prolate-4.h5" "$RUNS/oblate-4.h5" --y energy -o "$OUT/fluid-energy-4.png" --force
  ;;
speed)
  trace prolate-5 --mesh meshes/icosphere-5.off --init prolate --vbar 0.97 --vbar-end 0.6 --steps 20
  ;;
*) echo "usage: $0 fluid|speed" >&2; exit 2 ;;
esac
