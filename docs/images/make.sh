#!/usr/bin/env bash
# Makes the README's and docs/app.md's image sequences with `vclay render` (EGL, no display):
# the twist and press example scenes at four points of their runs. Run from the repository root
# after a build: docs/images/make.sh [path/to/vclay]
set -euo pipefail
vclay=${1:-./build/release/vclay}
out=docs/images
for n in 0 33 66 100; do
  "$vclay" render scenes/twist.json --steps "$n" --size 360 240 -o "$out/twist-$n.png"
done
for n in 0 27 53 80; do
  "$vclay" render scenes/press.json --steps "$n" --size 360 240 -o "$out/press-$n.png"
done
