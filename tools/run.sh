#!/usr/bin/env bash
# The main job: build batchtex and run the built-in ground-plane report beside OIIO's
# TextureSystem (no files needed).
# Usage: bash tools/run.sh [report options]   (default: -o batchtex-report --compare oiio)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/tools/install-deps.sh"
build="$root/build-release"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DBATCHTEX_BUILD_TESTS=OFF \
      -DBATCHTEX_BUILD_BENCH=OFF > /dev/null
cmake --build "$build" -j"$(nproc)" --target batchtex_cli > /dev/null
if [ $# -eq 0 ]; then set -- -o batchtex-report --compare oiio; fi
exec "$build/tools/batchtex" report "$@"
