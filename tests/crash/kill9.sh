#!/usr/bin/env bash
# kill -9 at random moments: runs `driveby acquire --source sim:route --realtime --record DIR`,
# kills it with SIGKILL after a random time, recovers every file it left with `driveby recover`,
# and measures each run with measure.py (frames the daemon's health reported durable but not
# recovered: must be 0; seconds of frames lost before the kill: at most [record]
# flush_interval_s plus a chunk's write; see measure.py for the two ways it is counted).
# Prints one JSON line per run and a summary.
# Not part of tests/run.sh: 100 runs take minutes.
#
# usage: tests/crash/kill9.sh [RUNS=100] [MAX_KILL_S=20] [PARALLEL=4]
# env:   DRIVEBY (the binary; default target/debug/driveby, built if missing), FLUSH_S (1.0),
#        SEED (for the kill moments), KEEP=1 keeps the scratch folder.
set -euo pipefail

runs=${1:-100}
max_kill_s=${2:-20}
parallel=${3:-4}
flush_s=${FLUSH_S:-1.0}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
driveby=${DRIVEBY:-$root/target/debug/driveby}
if [[ ! -x $driveby ]]; then
    (cd "$root" && cargo build -q -p driveby)
fi
python3 -c "import mcap" 2>/dev/null || {
    echo "kill9.sh needs the python mcap package: python3 -m pip install -r tests/requirements.txt" >&2
    exit 2
}

work=$(mktemp -d "${TMPDIR:-/tmp}/driveby-kill9.XXXXXX")
[[ ${KEEP:-0} == 1 ]] || trap 'rm -rf "$work"' EXIT
# A copy, so that a rebuild during the runs cannot swap the binary under them.
cp "$driveby" "$work/driveby"
driveby=$work/driveby
fw=$root/firmware-config
cat >"$work/acquire.toml" <<EOF
dbc = "$fw/driveby.dbc"
trailer = "$fw/trailer.toml"
iceoryx2 = "$fw/iceoryx2.toml"
[source]
kind = "sim"
scenario = "route"
realtime = true
[record]
enabled = true
dir = "$work/unused"
rotate_size_mib = 512
rotate_interval_s = 3600
chunk_size_kib = 1024
flush_interval_s = $flush_s
compression = "zstd"
[health]
interval_s = 0.1
node_silent_after_s = 2.0
EOF

# Kill moments, uniform in [0, max_kill_s), reproducible with SEED.
python3 -c "
import random, sys
r = random.Random(int(sys.argv[1]))
for i in range($runs): print(i, round(r.uniform(0, $max_kill_s), 3))
" "${SEED:-1}" >"$work/plan"

one() {
    local i=$1 after=$2 dir="$work/run$1"
    mkdir -p "$dir/rec" "$dir/out"
    local start
    start=$(date +%s%N)
    "$driveby" acquire --config "$work/acquire.toml" --bridges "$fw/bridges.toml" \
        --realtime --no-ipc --record "$dir/rec" --log-format json >"$dir/out" 2>"$dir/log.jsonl" &
    local pid=$!
    sleep "$after"
    local kill_ns
    kill_ns=$(date +%s%N)
    kill -9 "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
    local recovered=() bad=0 files=0
    for f in "$dir"/rec/*.mcap; do
        [[ -e $f ]] || continue
        files=$((files + 1))
        local out="$dir/out/$(basename "$f")"
        if "$driveby" recover "$f" "$out" >>"$dir/recover.log" 2>&1; then
            recovered+=("$out")
        else
            bad=$((bad + 1))
        fi
    done
    local m
    m=$(python3 "$here/measure.py" "$dir/log.jsonl" "$kill_ns" "$start" "${recovered[@]}")
    echo "{\"run\": $i, \"kill_at_s\": $after, \"files\": $files, \"unrecoverable\": $bad, \"m\": $m}"
    if ((bad > 0)); then
        # Kept for a look, beside the scratch folder (which goes at the end).
        cp -r "$dir" "${TMPDIR:-/tmp}/driveby-kill9-unrecoverable-run$i-$$"
        echo "unrecoverable file kept in ${TMPDIR:-/tmp}/driveby-kill9-unrecoverable-run$i-$$" >&2
    fi
    [[ ${KEEP:-0} == 1 ]] || rm -rf "$dir"
}
export -f one
export work driveby here fw

xargs -P "$parallel" -L 1 bash -c 'one "$0" "$1"' <"$work/plan" | tee "$work/results"

python3 - "$work/results" "$runs" "$flush_s" <<'EOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
loss = [r["m"]["loss_s"] for r in rows if r["m"]["loss_s"] is not None]
early = [r for r in rows if r["m"]["recovered_frames"] == 0]
wall = [r["m"]["loss_wall_s"] for r in rows if r["m"]["loss_wall_s"] is not None]
before_data = sum(1 for r in rows if r["m"]["loss_s"] is None)
missing = sum(r["m"]["durable_missing"] for r in rows)
bad = sum(r["unrecoverable"] for r in rows)
no_file = sum(1 for r in rows if r["files"] == 0)
print(json.dumps({
    "runs": len(rows),
    "flush_interval_s": float(sys.argv[3]),
    "files_unrecoverable": bad,
    "runs_without_a_file": no_file,
    "runs_recovering_no_frame": len(early),
    "runs_killed_before_a_health_line": before_data,
    "runs_losing_more_than_the_flush_interval": sum(1 for x in loss if x > float(sys.argv[3])),
    "frames_durable_but_missing": missing,
    "loss_mean_s": round(sum(loss) / len(loss), 3) if loss else None,
    "loss_max_s": round(max(loss), 3) if loss else None,
    "loss_wall_mean_s": round(sum(wall) / len(wall), 3) if wall else None,
    "loss_wall_max_s": round(max(wall), 3) if wall else None,
}))
EOF
