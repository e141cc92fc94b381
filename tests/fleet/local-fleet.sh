#!/usr/bin/env bash
# A whole fleet on this machine, for a try: three clustered nats-servers with JetStream, a
# throwaway PostgreSQL, one ingest worker, and three trailers whose results stores are filled
# by `driveby analyze` from the replay corpus and sent by `driveby uplink`. Prints
# `driveby fleet status` once every report has arrived, then stops everything it started.
#
# Usage: tests/fleet/local-fleet.sh [DRIVEBY_BINARY]   (default: target/release/driveby)
# Needs nats-server and PostgreSQL (Debian: apt-get install nats-server postgresql).
# Set KEEP=1 to leave the folder (configs, logs, databases) behind. Set WEB=1 to keep the fleet
# running with the dashboard (`driveby fleet web`) on http://127.0.0.1:${WEB_PORT:-8080}/ for an
# engineer account whose password it prints, until Ctrl-C. Set SIM=K for K simulated trailers
# instead (`driveby fleet simulate`: SIM_BRIDGES bridges, 5 by default, for SIM_DAYS days, 14,
# the first bridge damped 2 % -> 3 % half way; each crossing also recorded as the daemon records
# it, so that the uplinks send its raw window as well).
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
bin="${1:-$repo/target/release/driveby}"
[ -x "$bin" ] || { echo "local-fleet.sh: no driveby binary at $bin (cargo build --release -p driveby)" >&2; exit 1; }
command -v nats-server >/dev/null || { echo "local-fleet.sh: nats-server is not installed" >&2; exit 1; }
pgbin="$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)"
[ -x "$pgbin/initdb" ] || { echo "local-fleet.sh: PostgreSQL (initdb) is not installed" >&2; exit 1; }

dir="$(mktemp -d /tmp/driveby-local-fleet.XXXXXX)"
chmod 0755 "$dir"
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
    as_pg "$pgbin/pg_ctl" -D "$dir/pg" -m fast -w stop >/dev/null 2>&1 || true
    if [ "${KEEP:-0}" = 1 ]; then echo "left in $dir"; else rm -rf "$dir"; fi
}
trap cleanup EXIT

# PostgreSQL refuses to run as root: as root, run it as nobody.
as_pg() {
    if [ "$(id -u)" = 0 ]; then
        su -s /bin/bash nobody -c "$(printf '%q ' "$@")"
    else
        "$@"
    fi
}
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

fleet=demo-fleet
if [ -n "${SIM:-}" ]; then
    "$bin" fleet simulate --trailers "$SIM" --bridges "${SIM_BRIDGES:-5}" --days "${SIM_DAYS:-14}" \
        --damaged 1 --recordings --out "$dir/sim" > "$dir/sim.txt" 2> "$dir/sim.log"
    head -1 "$dir/sim.txt" | sed 's/^/==> simulated: /'
    mapfile -t trailers < <(cd "$dir/sim" && ls -d sim-trailer-*)
else
    trailers=(trailer-01 trailer-02 trailer-03)
fi

# NATS: the fleet's account from its roster (`driveby fleet hub-config`), as a real hub's:
# each trailer may publish only under its own subjects and write only its own window bucket.
# The roster holds bcrypt hashes of the passwords, made here with Python's crypt.
hash() { python3 -W ignore -c 'import crypt,sys; print(crypt.crypt(sys.argv[1], crypt.mksalt(crypt.METHOD_BLOWFISH, rounds=16)))' "$1"; }
echo "ingest-secret" > "$dir/ingest.password"
{
    echo "fleet = \"$fleet\""
    echo "account = \"FLEET\""
    printf '[[ingest]]\nuser = "ingest"\npassword_hash = "%s"\n' "$(hash ingest-secret)"
    for t in "${trailers[@]}"; do
        echo "$t-secret" > "$dir/$t.password"
        printf '[[trailer]]\nname = "%s"\npassword_hash = "%s"\n' "$t" "$(hash "$t-secret")"
    done
} > "$dir/roster.toml"
"$bin" fleet hub-config --roster "$dir/roster.toml" > "$dir/account.conf"
client=() routes=()
for i in 0 1 2; do client+=("$(port)"); routes+=("$(port)"); done
route_list="nats-route://127.0.0.1:${routes[0]}, nats-route://127.0.0.1:${routes[1]}, nats-route://127.0.0.1:${routes[2]}"
for i in 0 1 2; do
    cat > "$dir/nats-$i.conf" <<CONF
server_name: n$i
listen: 127.0.0.1:${client[$i]}
jetstream { store_dir: "$dir/js-$i" }
cluster { name: local-fleet, listen: 127.0.0.1:${routes[$i]}, routes: [$route_list] }
accounts {
  include "account.conf"
}
CONF
    nats-server -c "$dir/nats-$i.conf" > "$dir/nats-$i.log" 2>&1 &
    pids+=($!)
done
servers="\"nats://127.0.0.1:${client[0]}\", \"nats://127.0.0.1:${client[1]}\", \"nats://127.0.0.1:${client[2]}\""

# PostgreSQL.
pgport="$(port)"
mkdir -p "$dir/pg"
[ "$(id -u)" = 0 ] && chown nobody "$dir/pg"
as_pg "$pgbin/initdb" -D "$dir/pg" -A trust -U postgres >/dev/null
as_pg "$pgbin/pg_ctl" -D "$dir/pg" -o "-p $pgport -k $dir/pg -c listen_addresses=127.0.0.1" -l "$dir/pg/log" -w start >/dev/null

cat > "$dir/fleet.toml" <<CONF
servers = [$servers]
postgres = "host=127.0.0.1 port=$pgport user=postgres dbname=postgres"
replicas = 3
[auth]
user = "ingest"
password_file = "$dir/ingest.password"
# A try-out fleet whose crossings all arrive within seconds: each bridge is evaluated on every
# change. A real fleet keeps the default, once a day, which the alarm's 5 % a year assumes.
[statistic]
evaluate_every_s = 0
CONF
"$bin" fleet ingest --config "$dir/fleet.toml" --log-format json > "$dir/ingest.log" 2>&1 &
pids+=($!)

# Trailers: each analyses a part of the replay corpus into its own results store (or has its
# simulated one) and runs its uplink.
files=("$repo"/replay/*.mcap)
expected=0
for k in "${!trailers[@]}"; do
    t="${trailers[$k]}"
    store="$dir/$t.sqlite"
    recordings=""
    if [ -n "${SIM:-}" ]; then
        store="$dir/sim/$t/results.sqlite"
        recordings="recordings = \"$dir/sim/$t/recordings\""
    else
        part=("${files[@]:$((k * 3)):4}")
        "$bin" analyze "${part[@]}" --db "$store" > /dev/null 2>> "$dir/$t.analyze.log" || true
    fi
    n="$(python3 -c 'import sqlite3,sys; print(sqlite3.connect(sys.argv[1]).execute("select count(*) from crossings").fetchone()[0])' "$store")"
    expected=$((expected + n))
    cat > "$dir/$t.uplink.toml" <<CONF
fleet = "$fleet"
trailer = "$t"
store = "$store"
state = "$dir/$t.uplink.sqlite"
servers = [$servers]
poll_interval_s = 0.5
$recordings
[auth]
user = "$t"
password_file = "$dir/$t.password"
CONF
    "$bin" uplink --config "$dir/$t.uplink.toml" --log-format json > "$dir/$t.uplink.log" 2>&1 &
    pids+=($!)
    echo "==> $t: $n crossings stored, uplink running"
done

# Polls the counting function $1 (at most 60 s) until it prints $expected.
reaches_expected() {
    for _ in $(seq 1 600); do
        [ "$("$1")" = "$expected" ] && return 0
        sleep 0.1
    done
    return 1
}
# Stops, saying what arrived, and keeps the folder with its logs.
fail() { echo "local-fleet.sh: $*; logs in $dir" >&2; KEEP=1; exit 1; }

# Wait for every report to reach PostgreSQL.
count() { "$bin" fleet status --config "$dir/fleet.toml" --json 2>/dev/null |
    python3 -c 'import json,sys; print(json.load(sys.stdin)["crossings"])' 2>/dev/null || echo 0; }
arrived=0
reaches_expected count && arrived=1
"$bin" fleet status --config "$dir/fleet.toml"
[ "$arrived" = 1 ] || fail "$(count) of $expected reports arrived"
echo "==> all $expected reports arrived, once each"

# Simulated trailers also send each crossing's raw window (after its report): wait for them.
if [ -n "${SIM:-}" ]; then
    windows() { python3 - "${trailers[@]/#/$dir/}" <<'PY'
import sqlite3, sys
n = 0
for t in sys.argv[1:]:
    try:
        db = sqlite3.connect(f"file:{t}.uplink.sqlite?mode=ro", uri=True)
        n += db.execute("select count(*) from windows where outcome = 'sent'").fetchone()[0]
    except sqlite3.Error:
        pass
print(n)
PY
    }
    reaches_expected windows || fail "$(windows) of $expected raw windows stored"
    echo "==> all $expected raw windows stored in the trailers' buckets"
fi

# The dashboard on this fleet: an engineer account with a fresh password, the server on
# loopback, kept until Ctrl-C (the EXIT trap stops it with the rest).
if [ "${WEB:-0}" = 1 ]; then
    webport="${WEB_PORT:-8080}"
    python3 -c 'import secrets; print(secrets.token_urlsafe(12))' > "$dir/web.password"
    "$bin" fleet web --config "$dir/fleet.toml" --add-user engineer --fleet "$fleet" \
        --role engineer --password-file "$dir/web.password" >> "$dir/web.log" 2>&1
    "$bin" fleet web --config "$dir/fleet.toml" --bridges "$repo/firmware-config/bridges.toml" \
        --listen "127.0.0.1:$webport" >> "$dir/web.log" 2>&1 &
    web=$!
    pids+=("$web")
    for _ in $(seq 1 300); do
        curl -fs -o /dev/null "http://127.0.0.1:$webport/login" && break
        kill -0 "$web" 2>/dev/null || { echo "local-fleet.sh: the dashboard stopped; see $dir/web.log" >&2; KEEP=1; exit 1; }
        sleep 0.1
    done
    echo "==> dashboard: http://127.0.0.1:$webport/  user engineer, password $(cat "$dir/web.password")"
    echo "==> Ctrl-C stops the fleet and the dashboard"
    wait "$web" || true
fi
