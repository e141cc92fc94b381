# A foreign sender: candump captures what `driveby simulate --can` sends, then can-utils'
# canplayer plays that capture onto vcan0 for the daemon. The host part checks the daemon's
# /can/frames against the log frame for frame, and decodes the capture with python cantools.
set -e
. scenarios/lib.sh

# replay_counted N: the daemon's last health line counts N frames besides the probes (unknown
# ids, the only ones in this scenario).
replay_counted() {
    last=$(grep '"message":"health"' "$OUT/daemon.log" | tail -1)
    frames=$(echo "$last" | sed -n 's/.*"frames":\([0-9]*\),.*/\1/p')
    unknown=$(echo "$last" | sed -n 's/.*"unknown_ids":\([0-9]*\),.*/\1/p')
    [ -n "$frames" ] && [ -n "$unknown" ] && [ $((frames - unknown)) -eq "$1" ]
}
start_candump "$OUT/capture.log"
driveby simulate --can vcan0 --realtime --approach-m 20 --seed 5 > "$OUT/simulate.log"
stop_candump "$OUT/capture.log"
captured_all "$OUT/simulate.log" "$OUT/capture.log"
echo "check: candump captured all $(wc -l < "$OUT/capture.log") frames sent by driveby simulate --can"
start_daemon daemon --no-ipc
open_recording daemon
canplayer -I "$OUT/capture.log"
# SIGTERM only once the daemon has taken every frame canplayer sent, and the probes before
# them (its health line, every 10 s, counts them): a fixed pause lost the tail on a loaded
# machine (1 233 of 1 428 frames).
sent=$(wc -l < "$OUT/capture.log")
wait_until "a health line counting the $sent frames of the replay besides the probes" 300 \
    replay_counted "$sent"
stop "$DAEMON_PID"
echo "check: the daemon recorded canplayer's replay and exited 0 on SIGTERM"
