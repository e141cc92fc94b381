#!/usr/bin/env bash
# The whole test suite: formatting, lints, every crate's tests (unit, integration, doc, and the
# cross-checks against python scipy / cantools / jsonschema / mcap), then the vcan
# hardware-in-loop stage. Fails on the first failure. First installs what is missing
# (tests/setup.sh: the Python references in a virtual environment, the HIL stage's Debian
# packages), so it runs as is on a fresh machine.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "prerequisites: tests/setup.sh"
# shellcheck source=setup.sh
source tests/setup.sh

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo test --workspace"
cargo test --workspace

step "hardware-in-loop over vcan: tests/hil/run.sh"
tests/hil/run.sh

step "systemd units: systemd/verify.sh"
systemd/verify.sh "$(cargo metadata --format-version 1 --no-deps | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/release/driveby"

step "all tests passed"
