#!/usr/bin/env bash
# The main job: build batchtex and run the built-in ground-plane report beside OIIO's
# TextureSystem (no files needed).
# Usage: bash tools/run.sh [report options]   (default: -o batchtex-report --compare oiio)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
echo "== run.sh: packages"
bash tools/install-deps.sh
# The command only (preset release): the first build takes a few minutes; make's
# percentages show how far it is.
echo "== run.sh: building the batchtex command in build-release"
cmake --preset release -DBATCHTEX_BUILD_TESTS=OFF -DBATCHTEX_BUILD_BENCH=OFF > /dev/null
status=0
cmake --build --preset release -j"$(nproc)" --target batchtex_cli 2>&1 |
  { grep --line-buffered -E '^\[ *[0-9]+%\]|error|warning' || true; } || status=$?
if [ $status -ne 0 ]; then echo "run.sh: the build failed (exit $status)" >&2; exit $status; fi
if [ $# -eq 0 ]; then set -- -o batchtex-report --compare oiio; fi
echo "== run.sh: batchtex report $*"
exec build-release/tools/batchtex report "$@"
