# Shell helpers for the guest parts of the HIL scenarios (busybox sh).

# A scenario that fails part-way leaves nothing running into the next one (its own status kept:
# under `set -e` a failing kill of a process already gone would replace it).
trap 'rc=$?; set +e; kill $DAEMON_PID $PROC_PID $DUMP_PID 2>/dev/null; exit $rc' EXIT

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

# wait_until WHAT TENTHS COMMAND...: runs COMMAND every 0.1 s until it succeeds; after TENTHS
# tries fails naming WHAT it waited for.
wait_until() {
    what="$1"; tries="$2"; shift 2
    i=0
    until "$@"; do
        i=$((i + 1))
        if [ "$i" -gt "$tries" ]; then
            echo "timed out waiting for $what"
            return 1
        fi
        sleep 0.1
    done
}

# count_lines FILE PATTERN: how many lines of FILE hold PATTERN (0 for a missing file).
count_lines() {
    n=$(grep -c "$2" "$1" 2>/dev/null) || true
    echo "${n:-0}"
}

# more_lines FILE PATTERN N: more than N lines of FILE hold PATTERN.
more_lines() {
    [ "$(count_lines "$1" "$2")" -gt "$3" ]
}

# The id of the probe frames the helpers below send: none of driveby.dbc's, and not the 7FF
# scenario 03 sends as its unknown id.
PROBE_ID=7FE

# A probe frame with DATA is in FILE.
probe_seen() {
    grep -q " vcan0 $PROBE_ID#$2\$" "$1" 2>/dev/null
}

# start_candump FILE: `candump -L vcan0` into FILE (pid in DUMP_PID), returning once it listens:
# a probe frame sent after it started has reached FILE (candump flushes every frame). Frames
# sent before its socket is bound are lost, so the probe is sent again until one arrives. Its
# socket buffers 8 MiB (a whole crossing): with the default, a loaded VM lost a quarter of a
# crossing's frames while candump waited for the CPU.
start_candump() {
    candump -L -r 8388608 vcan0 > "$1" &
    DUMP_PID=$!
    i=0
    until probe_seen "$1" 00; do
        i=$((i + 1))
        if [ "$i" -gt 300 ]; then
            echo "timed out waiting for candump to log a probe frame ($PROBE_ID#00) in $1"
            return 1
        fi
        cansend vcan0 "$PROBE_ID#00"
        sleep 0.1
    done
}

# stop_candump FILE: a closing probe; vcan delivers in order, so once candump has logged it,
# every frame sent before it is in FILE. Then candump is stopped and the probes removed.
stop_candump() {
    cansend vcan0 "$PROBE_ID#FF"
    wait_until "candump to log the closing probe ($PROBE_ID#FF) in $1" 300 probe_seen "$1" FF
    kill "$DUMP_PID"
    wait "$DUMP_PID" || true
    grep -v " vcan0 $PROBE_ID#" "$1" > "$1.tmp"
    mv "$1.tmp" "$1"
}

# captured_all FILE CAPTURE: the capture holds exactly the frames `driveby simulate --can` said
# (in FILE) it sent.
captured_all() {
    sent=$(sed -n 's/^sent \([0-9]*\) frames on vcan0$/\1/p' "$1")
    got=$(wc -l < "$2")
    if [ -z "$sent" ] || [ "$sent" -ne "$got" ]; then
        echo "candump captured $got frames in $2, driveby simulate sent '${sent:-?}' ($1)"
        return 1
    fi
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

# open_recording NAME: returns once the daemon NAME has opened its recording file, which it
# does at its first frame: probe frames (the harness's id, recorded like any unknown id) until
# it logs so. Creating the file on the VM's 9p share stalls the daemon for longer than its
# socket buffers a replay, so a replay starts only after this.
open_recording() {
    i=0
    until grep -q '"message":"recording to a new file"' "$OUT/$1.log" 2>/dev/null; do
        i=$((i + 1))
        if [ "$i" -gt 300 ]; then
            echo "timed out waiting for the daemon to open its recording ($OUT/$1.log)"
            return 1
        fi
        cansend vcan0 "$PROBE_ID#00"
        sleep 0.1
    done
}

# stop PID: SIGTERM and wait; fails unless it exits 0.
stop() {
    kill -TERM "$1"
    wait "$1"
}
