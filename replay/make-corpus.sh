#!/usr/bin/env bash
# replay/make-corpus.sh: rebuilds every recording of the replay corpus (replay/*.mcap) from the
# scenarios in replay/scenarios/ (fixed seeds, so the same crossings each time). The stream's
# absolute times come from the wall clock at recording, so the bytes differ between rebuilds
# and the indicators move slightly with the start's sub-sample phase (under 1 %): after a
# rebuild, re-measure with `driveby analyze replay/FILE.mcap --json` and update the expected
# values in manifest.toml (see README "Replay corpus").
#
# Usage: replay/make-corpus.sh            (uses `cargo run -p driveby`, the debug build the tests use)
#        DRIVEBY=path/to/driveby replay/make-corpus.sh
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here/.."
if [[ -n "${DRIVEBY:-}" ]]; then
    driveby=("$DRIVEBY")
else
    driveby=(cargo run -q -p driveby --)
fi

# One crossing of the demo bridge per scenario file.
for scenario in replay/scenarios/d*.toml; do
    name="$(basename "$scenario" .toml)"
    "${driveby[@]}" simulate --scenario "$scenario" --out "replay/$name.mcap" >/dev/null
    echo "replay/$name.mcap"
done

# Truncated: the reference crossing cut to 70 % of its bytes, as a recorder killed mid-file
# leaves it (no summary, no footer, the last chunk torn).
size="$(wc -c < replay/d2-v20-A.mcap)"
head -c "$((size * 70 / 100))" replay/d2-v20-A.mcap > replay/truncated-70.mcap
echo "replay/truncated-70.mcap"

# Off-bridge: the reference scenario driven by the acquisition daemon's built-in simulator over
# a bridge 56 m north of the demo bridge, recorded by the daemon's recorder. Against the demo
# bridge (the default bridges.toml) its GNSS track is outside the deck corridor: no crossing.
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
RUST_LOG=warn "${driveby[@]}" acquire --source sim:replay/scenarios/d2-v20-A.toml \
    --bridges replay/scenarios/beside-bridges.toml --fast --no-ipc --record "$tmp" --log text
files=("$tmp"/*.mcap)
if [[ ${#files[@]} -ne 1 ]]; then
    echo "expected one recording from driveby acquire, got ${#files[@]}" >&2
    exit 1
fi
mv "${files[0]}" replay/off-bridge.mcap
echo "replay/off-bridge.mcap"
