# The virtual sensor: `driveby simulate --can vcan0 --realtime` -> `driveby acquire` on vcan0 ->
# iceoryx2 -> `driveby process`. The host part compares the live report with `driveby analyze`
# on the same simulated crossing and on the daemon's own recording.
set -e
. scenarios/lib.sh
start_processor process
start_daemon daemon
driveby simulate --can vcan0 --realtime --approach-m 40 --seed 3 > "$OUT/simulate.log"
echo "check: simulate --can vcan0 --realtime sent the crossing"
wait_for "$OUT/process.log" '"message":"crossing"' 100
echo "check: the live processor reported the crossing"
stop "$DAEMON_PID"
stop "$PROC_PID"
echo "check: daemon and processor exited 0 on SIGTERM"
# The same crossing offline, for the host to analyse.
driveby simulate --out "$OUT/offline.mcap" --approach-m 40 --seed 3 > /dev/null
