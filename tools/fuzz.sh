#!/usr/bin/env bash
# Short fuzz run: builds the libFuzzer targets (clang-14, ASan + UBSan, preset "fuzz") and
# runs each for SECONDS (default 45) from a scratch copy of its checked-in seed corpus plus
# its regression inputs. A crash, a leak, a broken invariant, a unit slower than 10 s or
# more than 2 GB resident fails the run; the input is saved under build-fuzz/artifacts/.
#   tools/fuzz.sh [SECONDS]        BATCHTEX_SKIP_FUZZ=1 skips it.
# Longer runs: the README's "Fuzzing" section.
set -euo pipefail
if [ "${BATCHTEX_SKIP_FUZZ:-0}" = 1 ]; then
  echo "fuzz: skipped (BATCHTEX_SKIP_FUZZ=1)"
  exit 0
fi
seconds=${1:-45}
root=$(cd "$(dirname "$0")/.." && pwd)
build="$root/build-fuzz"
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake --preset fuzz -S "$root" "${launcher[@]}" >/dev/null
cmake --build "$build" -j"$(nproc)" --target batchtex_fuzz_sample batchtex_fuzz_image batchtex_fuzz_scene batchtex_fuzz_env

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:fast_unwind_on_malloc=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp"
total=0
for target in sample image scene env; do
  corpus="$build/corpus/$target"
  artifacts="$build/artifacts/$target"
  mkdir -p "$corpus" "$artifacts"
  cp -n "$root/tests/fuzz/corpus/$target/"* "$corpus/" 2>/dev/null || true
  [ -d "$root/tests/fuzz/regressions/$target" ] && cp -n "$root/tests/fuzz/regressions/$target/"* "$corpus/" 2>/dev/null || true
  log="$build/fuzz-$target.log"
  echo "== fuzz $target: ${seconds}s"
  set +e
  (cd "$build" && ./tests/fuzz/batchtex_fuzz_$target -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
     -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus") >"$log" 2>&1
  rc=$?
  set -e
  runs=$(sed -n 's/^Done \([0-9]*\) runs.*/\1/p' "$log" | tail -1)
  echo "fuzz $target: ${runs:-0} executions, corpus $(ls "$corpus" | wc -l) inputs, exit $rc"
  if [ $rc -ne 0 ]; then
    tail -60 "$log"
    echo "fuzz $target FAILED: the input is in $artifacts; add it to tests/fuzz/regressions/$target once fixed"
    exit 1
  fi
  total=$((total + ${runs:-0}))
done
echo "fuzz: $total executions in total"
