#!/usr/bin/env bash
# Runs every cargo-fuzz target for SECONDS each (default 60) on the nightly toolchain, from a
# working copy of its seed corpus (fuzz/corpus/TARGET, left as committed), and prints per target
# the executions, coverage and crashes. A crash input lands in fuzz/artifacts/TARGET/: fix the
# bug, then copy the input to fuzz/regressions/TARGET/, which `cargo test` replays on stable.
#
#   scripts/fuzz.sh [SECONDS] [TARGET…]
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
seconds="${1:-60}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list)
fi
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/tabletop/fuzz-target}"
work="${TABLETOP_FUZZ_CORPUS:-$HOME/.cache/tabletop/fuzz-corpus}"
cargo +nightly fuzz build
printf '%-12s %12s %8s %8s %8s\n' target executions cov features crashes
for target in "${targets[@]}"; do
    mkdir -p "$work/$target" "artifacts/$target"
    cp -n corpus/"$target"/* "$work/$target"/ 2>/dev/null || true
    log="$work/$target.log"
    # -timeout: an input that takes 10 s is a hang; the limits make a large allocation a crash.
    cargo +nightly fuzz run "$target" "$work/$target" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 \
        -max_len=262144 -print_final_stats=1 >"$log" 2>&1 || true
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo 0)
    ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo 0)
    crashes=$(find "artifacts/$target" -type f | wc -l)
    printf '%-12s %12s %8s %8s %8s\n' "$target" "${execs:-0}" "${cov:-0}" "${ft:-0}" "$crashes"
done
