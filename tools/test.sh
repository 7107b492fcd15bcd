#!/usr/bin/env bash
# Installs the dependencies, builds the release and the ASan+UBSan presets, and runs the
# whole test suite under both (with the soak's two-minute form); then the application's
# threads under ThreadSanitizer (preset tsan: one test program); then builds the libFuzzer
# targets (clang) and fuzzes each for a fixed number of inputs from a fixed seed
# (reproducible; fuzz/CMakeLists.txt).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
for preset in release asan tsan; do
  cmake --preset "$preset"
  cmake --build --preset "$preset"
  ctest --preset "$preset" -j2
done
cmake --preset fuzz
cmake --build --preset fuzz
ctest --preset fuzz -j2
