#!/usr/bin/env bash
# Newcomer command 1: install what is missing, build, run the default scene and plot it.
#   scripts/demo.sh [SCENE] [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
scene="${1:-$root/cases/default.toml}"
out="${2:-$root/out/$(basename "${scene%.toml}")}"
"$root/scripts/install-deps.sh"
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j"$(nproc)" --target granflow
"$root/build/granflow" run "$scene" --out "$out"
/usr/bin/python3 "$root/scripts/plot_particles.py" "$out"
echo "demo: outputs and plots in $out"
