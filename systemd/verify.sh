#!/usr/bin/env bash
# Checks the unit files with `systemd-analyze verify`, that each service's `systemd-analyze
# security` exposure stays at or below its ceiling (MAX_EXPOSURE below), and that every absolute
# path the shipped configs use is created by tmpfiles or a unit and writable by the unit that uses
# it (check_paths.py). The units name the installed binary (/usr/local/bin/driveby); here it is
# replaced by the one given (default: the release build).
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
# Exposure ceilings: the daemon keeps the host's network namespace for its CAN socket; the CAN
# link unit runs as root with CAP_NET_ADMIN to configure the interface.
declare -A MAX_EXPOSURE=(
    [driveby-acquire.service]=1.5
    [driveby-process.service]=1.0
    [driveby-can@can0.service]=1.5
    [driveby-uplink.service]=1.2
)
for unit in "$tmp"/*.service; do
    name="$(basename "$unit")"
    line="$(systemd-analyze security --offline=true --no-pager "$unit" 2>/dev/null | tail -1)"
    score="$(printf '%s\n' "$line" | sed -n 's/.*: \([0-9][0-9.]*\) .*/\1/p')"
    max="${MAX_EXPOSURE[$name]:-}"
    if [ -z "$score" ] || [ -z "$max" ]; then
        echo "security: $name: no score or no ceiling (${line})"; status=1
    elif python3 -c "import sys; sys.exit(0 if float('$score') <= float('$max') else 1)"; then
        echo "security: $name: exposure $score <= $max ok"
    else
        echo "security: $name: exposure $score above its ceiling $max FAILED"; status=1
    fi
done
if python3 "$here/check_paths.py" "$here" "$here/../firmware-config"; then :; else status=1; fi
exit "$status"
