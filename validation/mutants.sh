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
#   bash validation/mutants.sh --recheck [FILE...]  # missed mutants again, on HEAD
#   python3 validation/mutants_summary.py           # the results table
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

# file | cargo test arguments selecting the fast tests of that file | the mutants taken
#
# The mutants taken: "all", a regular expression on the mutant's name (its function),
# or "sample K/N" (every N-th mutant in source order, starting at the K-th: for the
# long bodies of repetitive arithmetic, whose mutants are alike). "shard K/N: TAKEN"
# takes the K-th of N round-robin parts of TAKEN ("all" or a regular expression); a
# file whose mutants' tests are slow is listed once per part, each part saved in its
# own folder (<file>.shard-K-of-N), so that each finishes within a session. The plan is
# restricted to the core the pass is for (energy densities, subdivision rules, the
# inertia counts, the KKT/Newton step, continuation detection and location, the run
# file's writer) so that it finishes in hours, not days, on 2 cores; what it leaves
# out is listed in validation/MUTANTS.md.
PLAN=(
  "src/subdivision/rules.rs|--test basis|all"
  "src/energy/area.rs|--test energy_density --test element_autodiff|all"
  "src/energy/volume.rs|--test energy_density --test element_autodiff|all"
  "src/energy/membrane.rs|--test energy_density --test element_autodiff|all"
  "src/energy/bending.rs|--test energy_density --test element_autodiff|sample 0/3"
  "src/numerics/continuation/detect.rs|--test continuation|all"
  "src/stability/mod.rs|--test stability|shard 0/3: ::(count_negative|count_below|factor_at|factor_near|zero|residual)( |$)"
  "src/stability/mod.rs|--test stability|shard 1/3: ::(count_negative|count_below|factor_at|factor_near|zero|residual)( |$)"
  "src/stability/mod.rs|--test stability|shard 2/3: ::(count_negative|count_below|factor_at|factor_near|zero|residual)( |$)"
  "src/solve/kkt.rs|--test newton --test radial|shard 0/2: (::step|::factor)( |$)"
  "src/solve/kkt.rs|--test newton --test radial|shard 1/2: (::step|::factor)( |$)"
  "src/numerics/two_by_two.rs|--test two_by_two|all"
  "src/io/run_file.rs|--test hdf5|(RunWriter::|append_row|write_state_core|write_header|StateScalars::of|xdmf_row)"
  "src/subdivision/patch.rs|--test basis|( evaluate|is_regular|control_points)( |$)"
)

# The folder of a plan entry's outcome: FILE with / as _, and a shard's suffix.
outcome_dir() {
  local file=$1 taken=$2 dir=${1//\//_}
  if [[ $taken =~ ^shard\ ([0-9]+)/([0-9]+):\  ]]; then
    dir=$dir.shard-${BASH_REMATCH[1]}-of-${BASH_REMATCH[2]}
  fi
  echo "$dir"
}

if [[ "${1:-}" == "--list" ]]; then
  for entry in "${PLAN[@]}"; do
    IFS='|' read -r file _ taken <<<"$entry"
    dir=$OUT/$(outcome_dir "$file" "$taken")
    if [[ -f $dir/outcomes.json ]]; then state=done; else state=pending; fi
    printf '%-8s %-40s %s\n' "$state" "$file" "$taken"
  done
  exit 0
fi

# The system libraries the build and the tests link or call (HDF5 first of all): on a
# machine without them every mutant fails to build and counts as unviable.
bash .ci/setup
if ! cargo mutants --version 2>/dev/null | grep -q "$MUTANTS_VERSION"; then
  cargo install cargo-mutants --locked --version "$MUTANTS_VERSION"
fi

# Two build jobs: with one, rustc's codegen units are compiled one after another
# (cargo's jobserver grants no second token), and a mutant's library build is most of
# its cost.
export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-2} RAYON_NUM_THREADS=1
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

# One cargo-mutants run on FILE with the tests TESTS and the selection arguments that
# follow, its outcome saved in DIR.
mutate() {
  local file=$1 tests=$2 dir=$3
  shift 3
  # `--test NAME` as cargo arguments, so that the build compiles only those tests.
  local cargo_args=() word
  for word in $tests; do
    [[ $word == --test ]] && continue
    cargo_args+=("--cargo-arg=--test=$word")
  done
  # Exit codes 2 (missed mutants) and 3 (timeouts) are results, not failures.
  (cd "$tree" && nice -n 10 cargo mutants --in-place --file "$file" --output "$tree" \
    --cargo-arg=--release "${cargo_args[@]}" "$@" --baseline=skip \
    --timeout "${MUTANTS_TIMEOUT:-300}" --build-timeout "${MUTANTS_BUILD_TIMEOUT:-3600}" --no-shuffle \
    ${filters[@]+-- -- "${filters[@]}"}) ||
    { rc=$?; [[ $rc == 2 || $rc == 3 ]] || exit $rc; }
  # A run in which no mutant built at all is a broken build (a missing library, a
  # failing dependency), not a result: it is not saved, so that the file stays pending.
  local out=$tree/mutants.out built
  built=$(cat "$out"/{caught,missed,timeout}.txt 2>/dev/null | wc -l)
  if [[ $built == 0 && -s $out/unviable.txt ]]; then
    echo "$file: no mutant built (see $out/log/); nothing saved" >&2
    exit 1
  fi
  mkdir -p "$dir"
  cp "$tree"/mutants.out/{caught,missed,unviable,timeout}.txt "$dir"/ 2>/dev/null || true
  cp "$tree"/mutants.out/outcomes.json "$dir"/
  echo "$commit" >"$dir/commit"
  if [[ ${#filters[@]} -gt 0 ]]; then echo "${filters[*]}" >"$dir/test-filter"; fi
}
filters=()

# `--recheck`: the mutants of every done file still missed or timed out (by its first
# run, or by its last recheck if it had one), run again on the committed sources of
# now (after the tests that kill them were added), saved in <file>/recheck/, then
# <file>/recheck-2/, and so on. The names carry line numbers, so this holds only while
# the mutated file itself is unchanged; a name that no longer matches is reported.
#
# MUTANTS_RECHECK_TESTS="name ..." restricts a recheck round to the tests whose names
# contain one of the words (the tests added to kill the missed mutants; saved in the
# round's test-filter file): a mutant they catch is caught by the file's whole
# selection, and one they miss was missed by the rest of it already, as long as those
# other tests are unchanged since the first run. It saves their run time, not the
# build's. (cargo-mutants passes what follows its `--` to `cargo test`, so the names
# follow a second `--`, for the test binaries.)
if [[ "${1:-}" == "--recheck" ]]; then
  shift
  read -r -a filters <<<"${MUTANTS_RECHECK_TESTS:-}"
  for entry in "${PLAN[@]}"; do
    IFS='|' read -r file tests taken <<<"$entry"
    if [[ $# -gt 0 && ! " $* " == *" $file "* ]]; then continue; fi
    dir=$root/$OUT/$(outcome_dir "$file" "$taken")
    [[ -f $dir/outcomes.json ]] || continue
    last=$dir round=recheck n=1
    while [[ -f $dir/$round/outcomes.json ]]; do
      last=$dir/$round
      n=$((n + 1))
      round=recheck-$n
    done
    names=$(cat "$last"/missed.txt "$last"/timeout.txt 2>/dev/null || true)
    [[ -n $names ]] || continue
    # Each name as a literal: regex::escape's metacharacters, backslashed.
    pattern=$(printf '%s\n' "$names" | sed -e 's/[][\\.+*?(){}|^$#&~-]/\\&/g' | paste -sd'|')
    wanted=$(printf '%s\n' "$names" | wc -l)
    found=$(cd "$tree" && cargo mutants --list --file "$file" --re "^($pattern)\$" | wc -l)
    if [[ $found != "$wanted" ]]; then
      echo "recheck $file: $found of its $wanted mutants still exist (the file changed?)" >&2
      exit 1
    fi
    echo "== $round $file: $wanted mutants ($(date -u +%H:%M))"
    mutate "$file" "$tests" "$dir/$round" --re "^($pattern)\$"
  done
  exit 0
fi

for entry in "${PLAN[@]}"; do
  IFS='|' read -r file tests taken <<<"$entry"
  if [[ $# -gt 0 && ! " $* " == *" $file "* ]]; then continue; fi
  dir=$root/$OUT/$(outcome_dir "$file" "$taken")
  if [[ -f $dir/outcomes.json ]]; then
    echo "skip $file (done: $dir)"
    continue
  fi
  selection=()
  part=$taken
  if [[ $taken =~ ^shard\ ([0-9]+/[0-9]+):\ (.*)$ ]]; then
    selection=(--shard "${BASH_REMATCH[1]}" --sharding round-robin)
    part=${BASH_REMATCH[2]}
  fi
  case $part in
    all) ;;
    "sample "*)
      selection=(--shard "${taken#sample }" --sharding round-robin)
      ;;
    *) selection+=(--re "$part") ;;
  esac
  echo "== $file: $tests, mutants: $taken ($(date -u +%H:%M))"
  mutate "$file" "$tests" "$dir" "${selection[@]}"
  echo "$taken" >"$dir/taken"
done
