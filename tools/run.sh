#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the main job: with no display (the sculpting
# application is not built yet), the CLI on the default scene, saving the result.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
cmake --preset release
cmake --build --preset release
mkdir -p out
./build/release/vclay run scenes/twist.json --stats out/twist.jsonl --save out/twist.vdb
