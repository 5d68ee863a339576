#!/usr/bin/env bash
# Bounded libFuzzer runs (clang, AddressSanitizer + UndefinedBehaviorSanitizer) of the scene
# parser and of the field-file reader, in build-fuzz/:
#   scripts/fuzz.sh [--runs N] [--seed S]   (default 40000 inputs per harness, seed 1)
# Starts from the shipped scenes (a fresh corpus each time) with a fixed seed, so that a run
# is repeatable: the test suite's run is the same run here and in CI. Explore further with
# other seeds and more runs. A crash or a sanitizer report fails the run and leaves the input
# that caused it in build-fuzz/ (crash-*, replay it with build-fuzz/tests/fuzz/fuzz_scene FILE).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
runs=40000
seed=1
while [ $# -gt 0 ]; do
    case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    *) echo "fuzz.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
"$root/scripts/install-deps.sh"
build="$root/build-fuzz"
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_COMPILER=clang \
      -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_CXX_FLAGS="$flags" -DGRANFLOW_FUZZ=ON >/dev/null
cmake --build "$build" -j"$(nproc)" --target fuzz_scene fuzz_field_file >/dev/null
corpus="$build/corpus_scene"
rm -rf "$corpus" "$build/corpus_field_file"
mkdir -p "$corpus" "$build/corpus_field_file"
find "$root/cases" -name '*.toml' -exec cp {} "$corpus/" \;
cd "$build"
export ASAN_OPTIONS=detect_leaks=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
for h in fuzz_scene fuzz_field_file; do
    dir="$build/corpus_${h#fuzz_}"
    n=$runs
    [ "$h" = fuzz_field_file ] && n=$((runs / 20)) # each input writes and reads an HDF5 file
    echo "fuzz: $h, $n inputs, seed $seed"
    "$build/tests/fuzz/$h" -runs="$n" -seed="$seed" -max_len=8192 -print_final_stats=1 \
        "$dir" 2>"$build/$h.log" || { tail -40 "$build/$h.log"; echo "fuzz: $h FAILED"; exit 1; }
    grep -E "stat::number_of_executed_units|stat::new_units_added" "$build/$h.log" || true
done
echo "fuzz: 2 passed, 0 failed"
