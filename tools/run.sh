#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the main job: with a display, the sculpting
# application on the default piece (a ball of clay on a base); without one (or when vclay was
# built without the application), the CLI on the default scene, saving the result.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
cmake --preset release
cmake --build --preset release
if [ -n "${DISPLAY:-}" ] && ./build/release/vclay sculpt --help >/dev/null 2>&1; then
  exec ./build/release/vclay sculpt "$@"
fi
mkdir -p out
./build/release/vclay run scenes/twist.json --stats out/twist.jsonl --save out/twist.vdb
