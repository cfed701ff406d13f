#!/usr/bin/env bash
# Builds batchtex (Release, -Werror) with its tests and runs them all through ctest; then
# the whole suite again under AddressSanitizer + UndefinedBehaviorSanitizer (every ISA's
# kernels included); then a short libFuzzer run of every fuzz target (tools/fuzz.sh,
# BATCHTEX_FUZZ_SECONDS each, default 45); then the many-threads test under
# ThreadSanitizer. BATCHTEX_SKIP_SANITIZERS=1 skips the ASan and TSan stages,
# BATCHTEX_SKIP_FUZZ=1 the fuzz stage.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/tools/install-deps.sh"
jobs=$(nproc)

build="$root/build-test"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DBATCHTEX_WERROR=ON
cmake --build "$build" -j"$jobs"
(cd "$build" && ctest --output-on-failure -j"$jobs")

if [ "${BATCHTEX_SKIP_SANITIZERS:-0}" != 1 ]; then
  echo "== the suite again under ASan + UBSan"
  asan="$root/build-asan"
  cmake -S "$root" -B "$asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBATCHTEX_WERROR=ON \
        -DBATCHTEX_SANITIZE=address,undefined -DBATCHTEX_BUILD_BENCH=OFF
  cmake --build "$asan" -j"$jobs"
  # Full unwinding on malloc, so that the suppression can see the leak's OIIO frame.
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:fast_unwind_on_malloc=0
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp"
  # The install test builds a consumer without sanitizers: it ran in the first stage.
  (cd "$asan" && ctest --output-on-failure -j"$jobs" -E batchtex_install_consumer)
fi

if [ "${BATCHTEX_SKIP_FUZZ:-0}" != 1 ]; then
  echo "== fuzz targets, ${BATCHTEX_FUZZ_SECONDS:-45} s each (clang-14, ASan + UBSan)"
  bash "$root/tools/fuzz.sh" "${BATCHTEX_FUZZ_SECONDS:-45}"
fi

if [ "${BATCHTEX_SKIP_SANITIZERS:-0}" != 1 ]; then
  echo "== many threads on one sampler under ThreadSanitizer"
  tsan="$root/build-tsan"
  cmake -S "$root" -B "$tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBATCHTEX_WERROR=ON \
        -DBATCHTEX_SANITIZE=thread -DBATCHTEX_BUILD_BENCH=OFF
  # Only the concurrency tests' binary (and the library): the rest ran under ASan.
  cmake --build "$tsan" -j"$jobs" --target batchtex_tsan_tests
  TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$root/tests/tsan.supp" \
    "$tsan/tests/batchtex_tsan_tests"
fi
