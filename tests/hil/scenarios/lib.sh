# Shell helpers for the guest parts of the HIL scenarios (busybox sh).

# wait_for FILE PATTERN [TENTHS]: waits until FILE contains PATTERN (default 30 s).
wait_for() {
    i=0
    while ! grep -q "$2" "$1" 2>/dev/null; do
        i=$((i + 1))
        if [ "$i" -gt "${3:-300}" ]; then
            echo "timed out waiting for '$2' in $1"
            tail -5 "$1" 2>/dev/null
            return 1
        fi
        sleep 0.1
    done
}

# start_processor NAME: the live processor, logging JSON to $OUT/NAME.log. Its database lives
# in /tmp: SQLite's WAL needs shared memory maps, which the VM's 9p share does not offer.
start_processor() {
    rm -f "/tmp/hil-$1.sqlite"*
    driveby process --config firmware-config/process.toml --db "/tmp/hil-$1.sqlite" \
        --log-format json > "$OUT/$1.log" 2>&1 &
    PROC_PID=$!
    wait_for "$OUT/$1.log" "driveby process ready"
}

# start_daemon NAME [ARGS]: the acquisition daemon on vcan0, recording to $OUT/NAME/.
start_daemon() {
    name="$1"; shift
    driveby acquire --source can:vcan0 --record "$OUT/$name" --log json "$@" \
        > "$OUT/$name.log" 2>&1 &
    DAEMON_PID=$!
    wait_for "$OUT/$name.log" '"acquiring"'
}

# stop PID: SIGTERM and wait; fails unless it exits 0.
stop() {
    kill -TERM "$1"
    wait "$1"
}
