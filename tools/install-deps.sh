#!/usr/bin/env bash
# Installs the Debian 12 packages batchtex builds with, if any is missing. Run as root.
set -euo pipefail
packages=(g++ cmake make libxsimd-dev libopenimageio-dev openimageio-tools libopenexr-dev
          libimath-dev libtbb-dev doctest-dev libbenchmark-dev nlohmann-json3-dev gnuplot-nox pkgconf)
# tools/fuzz.sh (the fuzz stage of tools/test.sh): clang-14 with libFuzzer and its sanitizers.
packages+=(clang libclang-rt-14-dev)
# The format check of the test suite (cmake/check_format.cmake).
packages+=(clang-format)
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
