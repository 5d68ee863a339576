#!/usr/bin/env bash
# Newcomer command 1: install what is missing, build, run the main job (cases/demo.toml: a
# coupled particle + continuum run) and make its plots.
#   scripts/demo.sh [SCENE] [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
scene="${1:-$root/cases/demo.toml}"
out="${2:-$root/out/$(basename "${scene%.toml}")}"
"$root/scripts/install-deps.sh"
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j"$(nproc)" --target granflow
"$root/build/granflow" run "$scene" --out "$out"
if [ -f "$out/particles/particles.h5" ]; then
    /usr/bin/python3 "$root/scripts/plot_particles.py" "$out/particles"
    echo "demo: report in $out/compare/report.md, plots in $out/compare and $out/particles"
elif [ -f "$out/particles.h5" ]; then
    /usr/bin/python3 "$root/scripts/plot_particles.py" "$out"
    echo "demo: outputs and plots in $out"
else
    echo "demo: outputs in $out"
fi
