#!/usr/bin/env bash
# The mutation pass over the physics and numerics core (validation/MUTANTS.md):
# cargo-mutants, one source file at a time, each with the fast tests that exercise
# that file. Resumable: a file whose outcome is saved in
# validation/data/mutants/<file>/ (cargo-mutants' outcomes.json and its lists of
# caught / missed / unviable / timed-out mutants) is skipped; delete that folder to
# redo it. Not part of CI: it takes hours on 2 cores.
#
#   bash validation/mutants.sh              # every planned file not yet done
#   bash validation/mutants.sh --list       # the plan, and which files are done
#   bash validation/mutants.sh src/energy/area.rs   # only the files named
#
# The first mutant in a fresh target folder also builds every dependency under
# cargo-mutants' flags: with the build timeout at 1800 s that build timed out on the
# shared 2-core machine (at nice 19), and the mutant counted as a timeout; the default
# is 3600 s (MUTANTS_BUILD_TIMEOUT), and a timed-out mutant is rerun by deleting its
# file's folder in validation/data/mutants/.
#
# Only integration tests are selected: the library's own unit tests would need a second
# build of the whole library (in test mode) per mutant.
#
# Builds use the release profile without LTO and with 16 codegen units (environment
# overrides, Cargo.toml is untouched): the shipped profile (thin LTO, 1 codegen unit)
# spends minutes per test binary on LTO, which is what a mutant rebuild repeats.
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"

MUTANTS_VERSION=27.1.0
OUT=validation/data/mutants

# file | cargo test arguments selecting the fast tests of that file
PLAN=(
  "src/subdivision/rules.rs|--test basis"
  "src/energy/area.rs|--test energy_density --test element_autodiff"
  "src/energy/volume.rs|--test energy_density --test element_autodiff"
  "src/energy/bending.rs|--test energy_density --test element_autodiff"
  "src/energy/membrane.rs|--test energy_density --test element_autodiff"
  "src/numerics/continuation/detect.rs|--test continuation"
  "src/subdivision/box_spline.rs|--test basis --test geometry"
  "src/subdivision/patch.rs|--test basis"
  "src/subdivision/refine.rs|--test basis"
  "src/energy/mod.rs|--test energy_density --test element_autodiff"
  "src/stability/mod.rs|--test stability"
  "src/solve/kkt.rs|--test newton"
  "src/io/run_file.rs|--test hdf5"
)

if [[ "${1:-}" == "--list" ]]; then
  for entry in "${PLAN[@]}"; do
    file=${entry%%|*}
    dir=$OUT/${file//\//_}
    if [[ -f $dir/outcomes.json ]]; then echo "done     $file"; else echo "pending  $file"; fi
  done
  exit 0
fi

if ! cargo mutants --version 2>/dev/null | grep -q "$MUTANTS_VERSION"; then
  cargo install cargo-mutants --locked --version "$MUTANTS_VERSION"
fi

export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1} RAYON_NUM_THREADS=1
export CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16
export CARGO_PROFILE_RELEASE_INCREMENTAL=true CARGO_PROFILE_RELEASE_DEBUG=0
# Shared by the per-file runs, so that the dependencies are built once.
export CARGO_TARGET_DIR=${MUTANTS_TARGET_DIR:-$PWD/target/mutants}

# The mutants are applied in place to a copy of the committed sources at a fixed path
# (cargo-mutants restores each file after its mutant): the fixed path keeps the
# library's incremental build across mutants and across the per-file runs.
tree=${MUTANTS_TREE:-$CARGO_TARGET_DIR/tree}
commit=$(git rev-parse HEAD)
if [[ ! -f $tree/.commit || $(cat "$tree/.commit") != "$commit" ]]; then
  rm -rf "$tree"
  mkdir -p "$tree"
  git archive "$commit" | tar -x -C "$tree"
  echo "$commit" >"$tree/.commit"
fi
root=$PWD

for entry in "${PLAN[@]}"; do
  file=${entry%%|*}
  tests=${entry#*|}
  if [[ $# -gt 0 && ! " $* " == *" $file "* ]]; then continue; fi
  dir=$root/$OUT/${file//\//_}
  if [[ -f $dir/outcomes.json ]]; then
    echo "skip $file (done: $dir)"
    continue
  fi
  # `--test NAME` as cargo arguments, so that the build compiles only those tests.
  cargo_args=()
  for word in $tests; do
    [[ $word == --test ]] && continue
    cargo_args+=("--cargo-arg=--test=$word")
  done
  echo "== $file: $tests ($(date -u +%H:%M))"
  # Exit codes 2 (missed mutants) and 3 (timeouts) are results, not failures.
  (cd "$tree" && nice -n 10 cargo mutants --in-place --file "$file" --output "$tree" \
    --cargo-arg=--release "${cargo_args[@]}" --baseline=skip \
    --timeout "${MUTANTS_TIMEOUT:-300}" --build-timeout "${MUTANTS_BUILD_TIMEOUT:-3600}" --no-shuffle) ||
    { rc=$?; [[ $rc == 2 || $rc == 3 ]] || exit $rc; }
  mkdir -p "$dir"
  cp "$tree"/mutants.out/{caught,missed,unviable,timeout}.txt "$dir"/ 2>/dev/null || true
  cp "$tree"/mutants.out/outcomes.json "$dir"/
  echo "$commit" >"$dir/commit"
done
