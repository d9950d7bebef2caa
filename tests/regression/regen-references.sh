#!/usr/bin/env bash
# Re-renders the reference images of image_regression_test.cpp. Run after an intended change
# to the look (make regen-references), then look at the images before committing them.
set -euo pipefail
frameless=${1:-build/bin/frameless}
root=$(cd "$(dirname "$0")/../.." && pwd)
out=$root/tests/regression/references
mkdir -p "$out"
# name, width, height: small, so the test stays fast.
"$frameless" render -o "$out/default.png" --width 160 --height 120 --threads 2
for spec in "materials 160 90" "hemispheres 128 96" "gem 128 96"; do
  set -- $spec
  "$frameless" render "$root/scenes/$1.json" -o "$out/$1.png" --width "$2" --height "$3" --threads 2
done
