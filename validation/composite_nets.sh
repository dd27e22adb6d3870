#!/usr/bin/env bash
# Solves of the composite Φ = 0.15, β = 1, ν = 1/3, t̄ = 1e-2 at v̄ = 0.95 (the stable roll,
# minimizing from each net's own flat cap) on composite nets:
#   bash validation/composite_nets.sh convergence   # N = 48, 96, 192, 384, seed 1
#   bash validation/composite_nets.sh pinning       # N = 48: seeds 2, 3 and seed 1 turned by 30°
# Each solve leaves validation/runs/composite-nets/<name>.{ply,h5,json,analyze.json} and its
# wall time; `python3 validation/composite_nets.py solves` tabulates them.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=target/release/vesicle
OUT=validation/runs/composite-nets
mkdir -p "$OUT"
export RAYON_NUM_THREADS=1

solve() { # name N seed rotation_deg
  local name=$1 n=$2 seed=$3 rot=$4
  [ -s "$OUT/$name.json" ] && return 0
  $BIN mesh composite --solid-fraction 0.15 --rim-vertices "$n" --seed "$seed" --rotation-deg "$rot" \
    -o "$OUT/$name.ply" --force --json > "$OUT/$name.net.json"
  local start=$(date +%s.%N)
  $BIN solve --mesh "$OUT/$name.ply" --solid-fraction 0.15 --tbar 1e-2 --beta 1 --nu 0.3333333333333333 \
    --vbar 0.95 --max-iterations 3000 -o "$OUT/$name.h5" --force --json > "$OUT/$name.json.tmp"
  local end=$(date +%s.%N)
  echo "{\"wall_s\": $(echo "$end - $start" | bc)}" > "$OUT/$name.wall.json"
  $BIN analyze "$OUT/$name.h5" --json > "$OUT/$name.analyze.json" || true
  mv "$OUT/$name.json.tmp" "$OUT/$name.json"
}

case "${1:-}" in
  convergence) for n in 48 96 192 384; do solve "n$n-s1" "$n" 1 0; done ;;
  pinning) solve n48-s2 48 2 0; solve n48-s3 48 3 0; solve n48-s1-r30 48 1 30 ;;
  *) echo "usage: $0 convergence|pinning" >&2; exit 2 ;;
esac
