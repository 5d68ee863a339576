#!/usr/bin/env bash
# Bounded libFuzzer runs (clang, AddressSanitizer + UndefinedBehaviorSanitizer) of the scene
# parser and of the field-file reader, in build-fuzz/:
#   scripts/fuzz.sh [--seconds S]   (default 60 per harness)
# Seeds: the shipped scenes. A crash or a sanitizer report fails the run and leaves the input
# that caused it in build-fuzz/ (crash-*, replay it with build-fuzz/tests/fuzz/fuzz_scene FILE).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds=60
if [ "${1:-}" = "--seconds" ]; then seconds="$2"; fi
"$root/scripts/install-deps.sh"
build="$root/build-fuzz"
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_COMPILER=clang \
      -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_CXX_FLAGS="$flags" -DGRANFLOW_FUZZ=ON >/dev/null
cmake --build "$build" -j"$(nproc)" --target fuzz_scene fuzz_field_file >/dev/null
corpus="$build/corpus_scene"
mkdir -p "$corpus" "$build/corpus_field_file"
find "$root/cases" -name '*.toml' -exec cp {} "$corpus/" \;
cd "$build"
export ASAN_OPTIONS=detect_leaks=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
for h in fuzz_scene fuzz_field_file; do
    dir="$build/corpus_${h#fuzz_}"
    echo "fuzz: $h for $seconds s"
    "$build/tests/fuzz/$h" -max_total_time="$seconds" -max_len=8192 -print_final_stats=1 \
        "$dir" 2>"$build/$h.log" || { tail -40 "$build/$h.log"; echo "fuzz: $h FAILED"; exit 1; }
    grep -E "stat::number_of_executed_units|stat::new_units_added" "$build/$h.log" || true
done
echo "fuzz: 2 passed, 0 failed"
