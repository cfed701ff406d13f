#!/usr/bin/env bash
# Short fuzz run: builds the libFuzzer targets (preset "asan": clang-14, ASan + UBSan, the
# same build the sanitizer stage of tools/test.sh tests) and runs each for SECONDS (default
# 45) from a scratch copy of its checked-in seed corpus plus its regression inputs, as many
# targets at once as there are cores. A crash, a leak, a broken invariant, a unit slower
# than 10 s or more than 2 GB resident fails the run; the input is saved under
# build-asan/fuzz/artifacts/.
# The seed is fixed (BATCHTEX_FUZZ_SEED, default 1), so a run repeats the same inputs in the
# same order, and each target stops after a fixed number of executions (about what the Zen 5
# VM runs in 45 s) or at SECONDS, whichever comes first: a slower machine runs a prefix of
# the inputs and a faster one no more than they, so a CI run cannot fail on a finding that an
# earlier run of the same commit did not see. BATCHTEX_FUZZ_RUNS=0 lifts the cap and
# BATCHTEX_FUZZ_SEED=0 lets libFuzzer pick a seed, for exploring (docs/robustness.md).
#   tools/fuzz.sh [SECONDS]        BATCHTEX_SKIP_FUZZ=1 skips it.
# Longer runs: docs/robustness.md.
set -euo pipefail
if [ "${BATCHTEX_SKIP_FUZZ:-0}" = 1 ]; then
  echo "fuzz: skipped (BATCHTEX_SKIP_FUZZ=1)"
  exit 0
fi
seconds=${1:-45}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
build="$root/build-asan"
targets=(sample image scene env)
if [ ! -f "$build/CMakeCache.txt" ]; then cmake --preset asan >/dev/null; fi
cmake --build "$build" -j"$(nproc)" --target "${targets[@]/#/batchtex_fuzz_}"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:fast_unwind_on_malloc=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp"
work="$build/fuzz"
declare -A cap=([sample]=1600 [image]=2000 [scene]=55000 [env]=14500)
run_target() {
  local target=$1 corpus="$work/corpus/$1" artifacts="$work/artifacts/$1"
  local runs=${BATCHTEX_FUZZ_RUNS:-${cap[$target]}}
  [ "$runs" = 0 ] && runs=-1  # libFuzzer: no limit
  mkdir -p "$corpus" "$artifacts"
  cp -n "$root/tests/fuzz/corpus/$target/"* "$corpus/" 2>/dev/null || true
  [ -d "$root/tests/fuzz/regressions/$target" ] && cp -n "$root/tests/fuzz/regressions/$target/"* "$corpus/" 2>/dev/null || true
  (cd "$work" && "$build/tests/fuzz/batchtex_fuzz_$target" -max_total_time="$seconds" -runs="$runs" -seed="${BATCHTEX_FUZZ_SEED:-1}" -timeout=10 \
     -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus") \
    >"$work/fuzz-$target.log" 2>&1
}
mkdir -p "$work"
echo "fuzz: ${targets[*]}, ${seconds} s each at most, $(nproc) at a time, seed ${BATCHTEX_FUZZ_SEED:-1}, runs capped at ${BATCHTEX_FUZZ_RUNS:-sample ${cap[sample]}, image ${cap[image]}, scene ${cap[scene]}, env ${cap[env]}}"
# Success is judged from each log's final "Done N runs" line below.
running=0
for target in "${targets[@]}"; do
  run_target "$target" &
  running=$((running + 1))
  if [ "$running" -ge "$(nproc)" ]; then wait -n || true; running=$((running - 1)); fi
done
wait || true
total=0
rc=0
for target in "${targets[@]}"; do
  log="$work/fuzz-$target.log"
  runs=$(sed -n 's/^Done \([0-9]*\) runs.*/\1/p' "$log" | tail -1)
  if [ -z "$runs" ]; then
    tail -60 "$log"
    echo "fuzz $target FAILED: the input is in $work/artifacts/$target; add it to tests/fuzz/regressions/$target once fixed"
    rc=1
  else
    echo "fuzz $target: $runs executions, corpus $(ls "$work/corpus/$target" | wc -l) inputs"
    total=$((total + runs))
  fi
done
echo "fuzz: $total executions in total"
exit $rc
