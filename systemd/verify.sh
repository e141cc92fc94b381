#!/usr/bin/env bash
# Checks the unit files with `systemd-analyze verify` and prints each service's
# `systemd-analyze security` exposure score. The units name the installed binary
# (/usr/local/bin/driveby); here it is replaced by the one given (default: the release build).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${1:-$here/../target/release/driveby}"
[ -x "$bin" ] || { echo "systemd/verify.sh: no driveby binary at $bin" >&2; exit 1; }
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for unit in "$here"/*.service "$here"/*.target; do
    name="$(basename "$unit")"
    # A template is verified as the instance the target pulls in.
    name="${name/@./@can0.}"
    sed "s|/usr/local/bin/driveby|$bin|g" "$unit" > "$tmp/$name"
done
status=0
for unit in "$tmp"/*; do
    if out="$(systemd-analyze verify --man=no "$unit" 2>&1)" && [ -z "$out" ]; then
        echo "verify: $(basename "$unit") ok"
    else
        # Device units of a CAN interface cannot exist on a build machine.
        real="$(printf '%s\n' "$out" | grep -v 'sys-subsystem-net-devices-' || true)"
        if [ -z "$real" ]; then
            echo "verify: $(basename "$unit") ok (its CAN device is absent here)"
        else
            echo "verify: $(basename "$unit") FAILED"; printf '%s\n' "$real"; status=1
        fi
    fi
done
for unit in "$tmp"/*.service; do
    score="$(systemd-analyze security --offline=true --no-pager "$unit" 2>/dev/null | tail -1)"
    echo "security: $(basename "$unit"): ${score#→ }"
done
exit "$status"
