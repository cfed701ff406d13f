#!/usr/bin/env bash
# Builds batchtex and runs its tests in three builds, each a CMake preset (CMakePresets.json):
#   ci    Release with -Werror, tests and benchmarks: the suite (one ctest shard per test
#         file), its ISA-dependent cases again on every lower ISA, the ISA symbol guard and
#         the install test;
#   asan  clang-14 with ASan + UBSan and libFuzzer's coverage: the same suite and per-ISA
#         runs, then a short run of every fuzz target from that same build (tools/fuzz.sh,
#         BATCHTEX_FUZZ_SECONDS each, default 45);
#   tsan  the many-threads tests under ThreadSanitizer.
# BATCHTEX_SKIP_SANITIZERS=1 skips asan and tsan, BATCHTEX_SKIP_FUZZ=1 the fuzz run. Each
# stage's wall time is printed at the end (also when a stage fails).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
jobs=$(nproc)
timings=()
stage_start=$SECONDS
stage_name=""
begin() {
  stage_name=$1
  stage_start=$SECONDS
  echo "== $stage_name"
}
end() { timings+=("$(printf '%-34s %5d s' "$stage_name" $((SECONDS - stage_start)))"); stage_name=""; }
report() {
  local rc=$?
  [ -n "$stage_name" ] && timings+=("$(printf '%-34s %5d s  (failed)' "$stage_name" $((SECONDS - stage_start)))")
  echo "== stage wall times"
  printf '%s\n' "${timings[@]}"
  printf '%-34s %5d s\n' "total" "$SECONDS"
  exit $rc
}
trap report EXIT

begin "install packages"
bash tools/install-deps.sh
end

begin "ci: configure + build"
cmake --preset ci
cmake --build --preset ci -j"$jobs"
end
begin "ci: tests"
ctest --preset ci -j"$jobs"
end

if [ "${BATCHTEX_SKIP_SANITIZERS:-0}" != 1 ]; then
  begin "asan: configure + build"
  cmake --preset asan
  cmake --build --preset asan -j"$jobs"
  end
  begin "asan: tests"
  ctest --preset asan -j"$jobs"
  end
  if [ "${BATCHTEX_SKIP_FUZZ:-0}" != 1 ]; then
    begin "asan: fuzz ${BATCHTEX_FUZZ_SECONDS:-45} s per target"
    bash tools/fuzz.sh "${BATCHTEX_FUZZ_SECONDS:-45}"
    end
  fi
  begin "tsan: configure + build"
  cmake --preset tsan
  cmake --build --preset tsan -j"$jobs"
  end
  begin "tsan: tests"
  ctest --preset tsan
  end
fi
