#!/bin/sh
# scripts/engine_ab.sh end to end: HEAD's particle engine against the working tree's, a small
# inelastic 2D gas. Checks that the harness builds both, times both and finds their
# trajectories equal (in a clean checkout they are the same code; in a working tree whose
# engine change alters a single bit of the trajectory, this fails, as it should). Skips (77)
# outside a git checkout.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
git -C "$root" rev-parse --verify -q HEAD > /dev/null || exit 77
out=$("$root/scripts/engine_ab.sh" HEAD 2 3000 0.245 0.9 2 4)
echo "$out"
echo "$out" | grep -q "^D=2 N=3000 phi=0.245 alpha=0.900: A [0-9.]* ns/collision, B [0-9.]* .*B/A median [0-9.]*, range [0-9.]*-[0-9.]*; same trajectory: yes$"
