#!/usr/bin/env bash
# Runs every cargo-fuzz target for SECONDS each (default 60) on the nightly toolchain, from a
# working copy of its seed corpus (fuzz/corpus/TARGET, left as committed), and prints per target
# the executions, coverage and crashes. A crash input lands in fuzz/artifacts/TARGET/: fix the
# bug, then copy the input to fuzz/regressions/TARGET/, which `cargo test` replays on stable.
# With --json FILE it also writes the figures there, the input of the guide's fuzzing table
# (`tabletop docs tables`, generator `fuzz-summary`).
#
#   scripts/fuzz.sh [--json FILE] [SECONDS] [TARGET…]
set -euo pipefail
json=""
if [ "${1:-}" = "--json" ]; then
    json="$(realpath -m "$2")"
    shift 2
fi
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
rows=()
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
    regressions=0
    if [ -d "regressions/$target" ]; then
        regressions=$(find "regressions/$target" -type f | wc -l)
    fi
    printf '%-12s %12s %8s %8s %8s\n' "$target" "${execs:-0}" "${cov:-0}" "${ft:-0}" "$crashes"
    rows+=("$(printf '{"target": "%s", "executions": %s, "coverage": %s, "features": %s, "crashes": %s, "regressions": %s}' \
        "$target" "${execs:-0}" "${cov:-0}" "${ft:-0}" "$crashes" "$regressions")")
done
if [ -n "$json" ]; then
    # Written beside, then renamed: a killed run leaves the old figures whole.
    {
        printf '{\n  "seconds": %s,\n  "toolchain": "%s",\n  "targets": [\n' "$seconds" "$(rustc +nightly --version)"
        for i in "${!rows[@]}"; do
            sep=","; [ "$i" -eq $((${#rows[@]} - 1)) ] && sep=""
            printf '    %s%s\n' "${rows[$i]}" "$sep"
        done
        printf '  ]\n}\n'
    } >"$json.tmp"
    mv "$json.tmp" "$json"
fi
