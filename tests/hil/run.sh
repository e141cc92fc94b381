#!/usr/bin/env bash
# The hardware-in-loop stage: every scenario under tests/hil/scenarios/ runs against a real vcan
# interface, natively where this kernel has vcan (root, vcan module), otherwise inside a small
# Linux VM under qemu (vm.sh). A scenario that cannot run is a failure, never a skip.
#
# A scenario NAME has a guest part, scenarios/NAME.guest.sh, run with vcan0 up and the working
# directory at the share (driveby at ./bin/driveby, firmware-config at ./firmware-config, its
# output directory in $OUT), and an optional host part, scenarios/NAME.host.sh, run afterwards
# on the host with the same $OUT (python checks with cantools / mcap live there). Each part
# prints "check: ..." lines for what it verified and exits non-zero on failure.
#
# Ends with the line "N passed, N failed".
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
# shellcheck source=vm.sh
source "$here/vm.sh"

work="${HIL_WORK_DIR:-$repo/target/hil}"
share="$work/share"
rm -rf "$share"
mkdir -p "$share/bin" "$share/out" "$share/scenarios"

echo "==> building driveby (release)"
cargo build --release -p driveby --quiet --manifest-path "$repo/Cargo.toml"
target_dir="$(cargo metadata --format-version 1 --no-deps --manifest-path "$repo/Cargo.toml" \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')"
cp "$target_dir/release/driveby" "$share/bin/driveby"
cp -r "$repo/firmware-config" "$share/firmware-config"
cp -r "$repo/replay" "$share/replay" 2>/dev/null || true
cp "$here"/scenarios/*.guest.sh "$here"/scenarios/lib.sh "$share/scenarios/"
scenarios=()
for f in "$here"/scenarios/*.guest.sh; do
    scenarios+=("$(basename "$f" .guest.sh)")
done

# The guest side: every scenario in turn, each with its own output directory and status.
cat > "$share/guest.sh" <<'GUEST'
cd "$(dirname "$0")"
export PATH="$PWD/bin:$PATH"
for s in scenarios/*.guest.sh; do
    name="$(basename "$s" .guest.sh)"
    export OUT="$PWD/out/$name"
    mkdir -p "$OUT"
    echo "--- $name"
    if sh "$s" > "$OUT/guest.log" 2>&1; then echo 0 > "$OUT/guest-status"; else echo $? > "$OUT/guest-status"; fi
    cat "$OUT/guest.log"
done
GUEST

if hil_native_vcan; then
    echo "==> native vcan"
    # Made here only if missing, and then removed again, so a second run starts as the first.
    if ip link add dev vcan0 type vcan 2>/dev/null; then
        trap 'ip link delete vcan0 2>/dev/null || true' EXIT
    fi
    ip link set vcan0 up
    (cd "$share" && sh ./guest.sh) > "$share/guest.log" 2>&1 || true
else
    echo "==> no vcan on this kernel: booting the HIL VM (qemu, software emulation)"
    hil_build_initramfs "$work" "$share/bin/driveby"
    hil_vm_run "$work" "$share" "${HIL_VM_TIMEOUT_S:-900}" || true
fi

export DRIVEBY="$share/bin/driveby"
passed=0
failed=0
for name in "${scenarios[@]}"; do
    out="$share/out/$name"
    export OUT="$out"
    status="missing"
    [ -f "$out/guest-status" ] && status="$(cat "$out/guest-status")"
    host_status=0
    if [ "$status" = 0 ] && [ -x "$here/scenarios/$name.host.sh" ]; then
        "$here/scenarios/$name.host.sh" > "$out/host.log" 2>&1 || host_status=$?
    fi
    if [ "$status" = 0 ] && [ "$host_status" = 0 ]; then
        passed=$((passed + 1))
        echo "PASS $name"
    else
        failed=$((failed + 1))
        echo "FAIL $name (guest: $status, host: $host_status)"
        [ -f "$out/guest.log" ] && sed 's/^/    guest| /' "$out/guest.log" | tail -30
        [ -f "$out/host.log" ] && sed 's/^/    host | /' "$out/host.log" | tail -30
    fi
    cat "$out"/guest.log "$out"/host.log 2>/dev/null | grep '^check:' | sed 's/^/    /' || true
done
echo "$passed passed, $failed failed"
[ "$failed" = 0 ] && [ "$passed" -gt 0 ]
