#!/bin/bash
# How fine a mesh a thin solid needs: for each t̄ given, the composite Φ = 0.15, β = 1
# at v̄ = 0.95 solved on icosphere level 3 from the flat cap, then refined to levels 4
# and 5 (solve --refine 1 from the coarser equilibrium); the energy change from one
# level to the next is summarized in validation/THIN.md. Run files in validation/runs,
# summaries and logs in validation/traces (chainL-T.*).
#   TOL=1e-8 bash validation/tbar_chain.sh 3e-4 1e-4
# TOL (default 1e-8) must lie above the stiff membrane's residual floor, which grows
# as t̄ falls and the mesh refines (measured ~2e-9 at t̄ = 3e-4, level 4).
cd "$(dirname "$0")/.."
mkdir -p validation/runs validation/traces
cargo build --release -q
V=target/release/vesicle
export RAYON_NUM_THREADS=1
TOL=${TOL:-1e-8}
for T in "$@"; do
  P="--solid-fraction 0.15 --tbar $T --beta 1"
  $V solve --mesh meshes/icosphere-3.off $P --init flat-cap --vbar 0.95 --tolerance $TOL -o validation/runs/chain3-$T.h5 --force --json 2> validation/traces/chain3-$T.log | tail -1 > validation/traces/chain3-$T.json
  $V solve --init validation/runs/chain3-$T.h5 --refine 1 --vbar 0.95 --tolerance $TOL -o validation/runs/chain4-$T.h5 --force --json 2> validation/traces/chain4-$T.log | tail -1 > validation/traces/chain4-$T.json
  $V solve --init validation/runs/chain4-$T.h5 --refine 1 --vbar 0.95 --tolerance $TOL -o validation/runs/chain5-$T.h5 --force --json 2> validation/traces/chain5-$T.log | tail -1 > validation/traces/chain5-$T.json
done
