#!/bin/sh
# Compares the particle engine of a git revision (build A) with the working tree's (build B)
# in one program that runs them in alternating chunks from the same state
# (tests/bench/engine_ab.cpp): on a shared machine, the only comparison of two builds whose
# ratio holds still to a few per cent.
#
#   scripts/engine_ab.sh REV                      the standard systems below
#   scripts/engine_ab.sh REV D N phi alpha [chunk chunks]
#
# Standard systems: 2D N = 10^4 and 10^6 at phi = 0.245, elastic; the hcs_fig1 gas (2D,
# N = 20000, phi = 0.245, alpha = 0.975) from its start; 3D N = 32000 at phi = 0.45.
# Needs g++ and git; builds in a temporary directory and leaves nothing behind.
set -eu
if [ $# -lt 1 ]; then
    echo "usage: scripts/engine_ab.sh REV [D N phi alpha [chunk chunks]]" >&2
    exit 2
fi
rev=$1
shift
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/a"
git -C "$root" archive "$rev" particle include | tar -x -C "$work/a"
flags="-O3 -march=native -DNDEBUG -std=c++20"
# build TREE NAMESPACE: the tree's engine and generator and the runner, namespace granflow
# renamed so that the two builds do not collide.
build() {
    for src in "$root/tests/bench/engine_ab_runner.cpp" "$1/particle/engine.cpp" \
        "$1/particle/initial_state.cpp"; do
        g++ $flags -I"$1/particle" -I"$1/include" -Dgranflow="granflow_$2" \
            -DENGINE_AB_BUILD="$2" -c "$src" -o "$work/$2_$(basename "$src" .cpp).o"
    done
}
echo "engine_ab: building $rev (A) and the working tree (B)" >&2
build "$work/a" build_a
build "$root" build_b
g++ $flags -I"$root/include" "$root/tests/bench/engine_ab.cpp" "$work"/build_*.o \
    -o "$work/engine_ab"
if [ $# -gt 0 ]; then
    "$work/engine_ab" "$@"
else
    "$work/engine_ab" 2 10000 0.245 1.0 20 16
    "$work/engine_ab" 2 20000 0.245 0.975 20 16
    "$work/engine_ab" 3 32000 0.45 1.0 10 16
    "$work/engine_ab" 2 1000000 0.245 1.0 0.5 16
fi
