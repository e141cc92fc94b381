#!/usr/bin/env bash
# Long fuzzing run of one target with libFuzzer (cargo-fuzz, nightly Rust):
#
#   fuzz/run.sh TARGET [RUNS [SECONDS]]  e.g. fuzz/run.sh mcap_read 1000000 (SECONDS: stop
#                                         earlier, after that much time)
#   fuzz/run.sh list                 the targets
#
# Setup once: `cargo install cargo-fuzz --locked` and a nightly toolchain (`rustup toolchain
# install nightly`). Targets: `fuzz/run.sh list`; their bodies are fuzz/src/lib.rs (the
# stable smoke test crates/driveby/tests/fuzz_smoke.rs runs the same functions). Seeds come from the repository's
# own material (replay/*.mcap, firmware-config/*.toml, candump logs, fuzz/seeds/ made by
# fuzz/make-seeds.py); new interesting inputs go to fuzz/corpus/TARGET, crashes to
# fuzz/artifacts/TARGET/ (replay one with `cargo +nightly fuzz run TARGET FILE`).
#
# FUZZ_PREBUILT=1 fuzz/run.sh ... runs the binaries of the last `cargo +nightly fuzz build`
# without rebuilding (cargo fuzz run rebuilds whenever a source changed).
# FUZZ_MAX_LEN=N caps an input at N bytes (longer seeds are cut to their first N bytes): the MCAP
# targets run about 30 times faster on 8 KiB inputs than on whole recordings, which is what makes
# a million inputs an afternoon's run rather than a night's.
#
# One fuzzing process (one core): the machines are 2-core and shared. A malloc or RSS above
# 2 GiB counts as a crash, so memory bombs are found, not suffered. The last lines printed are
# libFuzzer's final stats (stat::number_of_executed_units is the inputs run).
set -euo pipefail
cd "$(dirname "$0")/.."

targets="can_decode candump mcap_read analyze_feed recover mcap_source config crossing_report statistic_usable web_cookie web_forms dbc_load sample_messages fleet_envelopes"
target=${1:?usage: fuzz/run.sh TARGET [RUNS [SECONDS]] (fuzz/run.sh list for the targets)}
runs=${2:-1000000}
seconds=${3:-0}
case $target in
list) echo "$targets"; exit 0 ;;
can_decode) seeds=(fuzz/seeds/can_decode) ;;
dbc_load) seeds=(firmware-config crates/wire/tests/data) ;;
candump) seeds=(fuzz/seeds/candump crates/acquire/tests/data) ;;
config) seeds=(firmware-config fuzz/seeds/config) ;;
crossing_report | statistic_usable) seeds=(fuzz/seeds/crossing_report) ;;
mcap_read | analyze_feed | recover | mcap_source) seeds=(replay fuzz/seeds/mcap) ;;
web_cookie) seeds=(fuzz/seeds/web_cookie) ;;
web_forms) seeds=(fuzz/seeds/web_forms) ;;
sample_messages) seeds=(fuzz/seeds/sample_messages) ;;
fleet_envelopes) seeds=(fuzz/seeds/fleet_envelopes) ;;
*) echo "unknown target $target; one of: $targets" >&2; exit 2 ;;
esac

mkdir -p "fuzz/corpus/$target" "fuzz/artifacts/$target"
flags=(-runs="$runs" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10
    -artifact_prefix="fuzz/artifacts/$target/" -print_final_stats=1)
if [ -n "${FUZZ_MAX_LEN:-}" ]; then flags+=(-max_len="$FUZZ_MAX_LEN"); fi
if [ "${FUZZ_PREBUILT:-0}" = 1 ]; then
    # The binary `cargo +nightly fuzz build` made, as it is: no rebuild while the tree changes.
    exec "fuzz/target/x86_64-unknown-linux-gnu/release/$target" "fuzz/corpus/$target" "${seeds[@]}" "${flags[@]}"
fi
exec cargo +nightly fuzz run "$target" "fuzz/corpus/$target" "${seeds[@]}" -- "${flags[@]}"
