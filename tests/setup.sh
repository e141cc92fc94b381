#!/usr/bin/env bash
# What the test suite needs beyond the Rust toolchain, installed only where it is missing:
#
# - the Python references of tests/requirements.txt (scipy, cantools, jsonschema, mcap,
#   python-can at the pinned versions). If python3 already has them, it is used as is; otherwise
#   a virtual environment is made (default target/test-venv, or $DRIVEBY_TEST_VENV) and the
#   requirements are installed into it with pip;
# - the Debian packages of the vcan hardware-in-loop stage and the systemd check (a kernel to
#   boot under qemu, a busybox initramfs, can-utils, systemd-analyze), with apt-get as root (or
#   through sudo);
# - chromium and chromium-driver (Debian) and playwright-core (npm, tests/web/package.json) in
#   target/web-node for the dashboard's browser test.
#
# Sourced (tests/run.sh does this), it leaves the chosen interpreter first on PATH as python3
# and in DRIVEBY_PYTHON, so every test and script that runs python3 gets the references.
# Run on its own, it installs and prints the two lines that do the same in a shell.
# Exits (or returns) non-zero, naming what is missing, when something cannot be installed.

_driveby_setup() {
    local repo
    repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
    local requirements="$repo/tests/requirements.txt"
    local venv="${DRIVEBY_TEST_VENV:-$repo/target/test-venv}"
    local sudo=""
    if [ "$(id -u)" != 0 ]; then sudo="sudo"; fi

    # Debian packages: the HIL VM (a Debian kernel under qemu with a busybox initramfs),
    # can-utils for the vcan scenarios, kmod, systemd-analyze; python3-venv where python3 is
    # Debian's own and cannot make a virtual environment without it.
    local wanted=(qemu-system-x86 linux-image-amd64 busybox-static cpio can-utils kmod systemd nats-server postgresql chromium chromium-driver)
    if ! python3 -c 'import ensurepip' 2>/dev/null; then wanted+=(python3-venv); fi
    # node and npm for the dashboard's browser test, from Debian where none is installed.
    if ! command -v npm >/dev/null; then wanted+=(nodejs npm); fi
    local missing=() p
    if ! command -v dpkg-query >/dev/null; then
        echo "==> not a Debian system: install by hand the equivalents of ${wanted[*]}"
        wanted=()
    fi
    for p in "${wanted[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
            missing+=("$p")
    done
    if [ "${#missing[@]}" -gt 0 ]; then
        echo "==> installing Debian packages: ${missing[*]}"
        if [ -n "$sudo" ] && ! command -v sudo >/dev/null; then
            echo "tests/setup.sh: missing Debian packages ${missing[*]}; as root run:" >&2
            echo "    apt-get install --no-install-recommends ${missing[*]}" >&2
            return 1
        fi
        DEBIAN_FRONTEND=noninteractive $sudo apt-get update -qq || return 1
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
            "${missing[@]}" >/dev/null || return 1
    fi

    # The Python references: the first interpreter that has every pinned package wins.
    local check='
import sys
from importlib.metadata import version, PackageNotFoundError
bad = []
for line in open(sys.argv[1]):
    line = line.split("#")[0].strip()
    if not line:
        continue
    name, _, pinned = line.partition("==")
    try:
        found = version(name)
    except PackageNotFoundError:
        found = None
    if found != pinned:
        bad.append(name + " " + (found or "missing") + " (want " + pinned + ")")
if bad:
    print("; ".join(bad))
    sys.exit(1)
'
    local python="" why
    if why=$(python3 -c "$check" "$requirements" 2>&1); then
        python="$(command -v python3)"
    elif [ -x "$venv/bin/python3" ] && "$venv/bin/python3" -c "$check" "$requirements" >/dev/null 2>&1; then
        python="$venv/bin/python3"
    else
        echo "==> python3 lacks the test references ($why): making $venv"
        python3 -m venv "$venv" || return 1
        "$venv/bin/python3" -m pip install --quiet --disable-pip-version-check \
            -r "$requirements" || return 1
        why=$("$venv/bin/python3" -c "$check" "$requirements" 2>&1) || {
            echo "tests/setup.sh: $venv still lacks: $why" >&2
            return 1
        }
        python="$venv/bin/python3"
    fi
    # The dashboard's browser test: playwright-core at the version pinned in
    # tests/web/package.json, in target/web-node (it drives Debian's chromium, never a
    # browser build of its own).
    local web="$repo/target/web-node" pinned found
    pinned=$(sed -n 's/.*"playwright-core": *"\([^"]*\)".*/\1/p' "$repo/tests/web/package.json")
    found=$(node -p "require('$web/node_modules/playwright-core/package.json').version" 2>/dev/null || true)
    if [ "$found" != "$pinned" ]; then
        echo "==> installing playwright-core $pinned into $web"
        mkdir -p "$web" && cp "$repo/tests/web/package.json" "$web/package.json" || return 1
        npm install --prefix "$web" --no-audit --no-fund --silent >/dev/null || return 1
    fi
    export DRIVEBY_WEB_NODE_MODULES="$web/node_modules"

    echo "==> Python references: $python"
    if [ "$python" != "$(command -v python3)" ]; then
        PATH="$(dirname "$python"):$PATH"
    fi
    export PATH
    export DRIVEBY_PYTHON="$python"
}

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
    set -euo pipefail
    _driveby_setup
    echo "to use them in this shell:"
    echo "    export PATH=\"$(dirname "$DRIVEBY_PYTHON"):\$PATH\" DRIVEBY_PYTHON=\"$DRIVEBY_PYTHON\""
else
    _driveby_setup
fi
