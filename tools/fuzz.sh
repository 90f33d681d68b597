#!/usr/bin/env bash
# Fuzz the entry points with cargo-fuzz (libFuzzer): the scene-file reader, the
# `aerial depth` line reader, the integrators on arbitrary models and rays, and the
# scattering shaders (single scattering, physical sky) with arbitrary lights.
#
#   tools/fuzz.sh [RUNS] [TARGET...]     RUNS default 1000000; targets default all four
#
# Needs `cargo install cargo-fuzz`; on the stable toolchain it runs with RUSTC_BOOTSTRAP=1.
# The working corpus grows in fuzz/corpus/TARGET (not committed), starting from the
# committed seeds in fuzz/seeds/TARGET; crashes land in fuzz/artifacts/TARGET.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
runs=${1:-1000000}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scene_parser depth_line integrators scattering)
export RUSTC_BOOTSTRAP=1
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$PWD/target}
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t"
    cp -n seeds/"$t"/* "corpus/$t/" 2>/dev/null || true
    echo "== $t: $runs runs"
    cargo fuzz run -O "$t" "corpus/$t" -- -runs="$runs" -max_len=4096 -timeout=20 \
        -print_final_stats=1 2>&1 | tee "fuzz-$t.log" | grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|==|SUMMARY|Done)" || true
    if grep -q "SUMMARY\|deadly signal\|panicked" "fuzz-$t.log"; then
        echo "$t: CRASH, see fuzz/fuzz-$t.log and fuzz/artifacts/$t" >&2
        exit 1
    fi
done
