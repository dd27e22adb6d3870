#!/usr/bin/env bash
# Deflated composites against the fluid: Φ = 0.15, β = 1, ν = 1/3 on the level-3
# icosphere, traced in v̄ from the stable roll at v̄ = 0.95 down to v̄ = 0.6 for
# t̄ = 1e-1, 1e-2, 1e-3 (TBARS; 1e-4 and below with the vertex membrane rule;
# stabilized, with the start's anchor kept along the trace: --fixed-anchor), and
# the fluid prolate branch on the same net from v̄ = 0.95; then the table of the
# composite's excess energy over the fluid, the solid's Gaussian curvature and the stabilization left (validation/deflation.py) and the
# figure of the excess (vesicle plot --relative-to).
#
#   bash validation/deflation.sh            # every run not yet complete, then the table
#   TBARS="1e-2" bash validation/deflation.sh
#
# Resumable: a run whose summary (validation/deflation/NAME.json) exists is not run
# again. Run files go to $RUNS (default validation/runs, not committed). Each trace
# uses one thread, two run side by side on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${RUNS:-validation/runs}
OUT=validation/deflation
TBARS=${TBARS:-"1e-1 1e-2 1e-3"}
STEPS=${STEPS:-1500}
mkdir -p "$RUNS" "$OUT"
cargo build --release -q
V=target/release/vesicle
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}

trace() { # name, args...
  local name=$1; shift
  [ -s "$OUT/$name.json" ] && return 0
  local start=$SECONDS
  if "$V" trace "$@" --out "$RUNS/$name.h5" --force --json \
      2> "$OUT/$name.log" | tail -1 > "$OUT/$name.json.part"; then
    mv "$OUT/$name.json.part" "$OUT/$name.json"
  else
    # A trace that stops early keeps its states; its summary says why.
    tail -1 "$OUT/$name.log" > "$OUT/$name.failed"
    mv "$OUT/$name.json.part" "$OUT/$name.json" 2>/dev/null || true
  fi
  echo "$name: $((SECONDS - start)) s" | tee -a "$OUT/wall.txt"
}

trace fluid-3 --mesh meshes/icosphere-3.off --init prolate --vbar 0.95 --vbar-end 0.6 --ds-max 0.03 &
for t in $TBARS; do
  # Below t̄ = 1e-3 the full membrane rule locks (validation/RESULTS.md,
  # membrane-locking): the thin solids take the vertex rule.
  rule=full
  case $t in 1e-4|1e-5|1e-6) rule=vertex ;; esac
  trace "composite-$t" --mesh meshes/icosphere-3.off --solid-fraction 0.15 --tbar "$t" \
    --membrane-quadrature "$rule" --vbar 0.95 --vbar-end 0.6 --fixed-anchor --steps "$STEPS" &
  # two at a time
  while [ "$(jobs -rp | wc -l)" -ge 2 ]; do sleep 5; done
done
wait
python3 validation/deflation.py "$RUNS" > "$OUT/table.md"
args=()
for t in $TBARS; do [ -s "$RUNS/composite-$t.h5" ] && args+=("$RUNS/composite-$t.h5"); done
"$V" plot "${args[@]}" --relative-to "$RUNS/fluid-3.h5" -o validation/figures/deflation-excess.png --force
