# Faults: wrong lengths, unknown ids, a burst far above the real rate with jumping counters, a
# node that falls silent mid-crossing, and SIGTERM to the daemon mid-recording. Nothing may
# crash; the host part checks the counts and that the recording holds every accepted frame.
set -e
. scenarios/lib.sh
start_processor process
# Health twice a second (the deployed 10 s would miss a short silence).
sed 's/^interval_s = .*/interval_s = 0.5/' firmware-config/acquire.toml > firmware-config/acquire-hil.toml
start_daemon daemon --config firmware-config/acquire-hil.toml
# A clean crossing first, captured for the silent-node replay below.
start_candump "$OUT/capture.log"
driveby simulate --can vcan0 --realtime --approach-m 40 --seed 7 > "$OUT/simulate.log"
stop_candump "$OUT/capture.log"
captured_all "$OUT/simulate.log" "$OUT/capture.log"
wait_for "$OUT/process.log" '"message":"crossing"' 100
echo "check: a clean crossing over vcan was reported"
cansend vcan0 110#0102
cansend vcan0 111#00000000
cansend vcan0 7FF#DEADBEEF
cansend vcan0 123#00
# Error frames (CAN_ERR_FLAG in the id): controller problems, then bus-off. Sent before the
# burst, whose overflow of the socket's receive queue may drop whatever follows it; the burst
# starts once a health line has counted both (the daemon reads its socket in order, so the
# wrong lengths and unknown ids before them are read too).
cansend vcan0 20000004#0004000000000000
cansend vcan0 20000040#0000000000000000
wait_for "$OUT/daemon.log" '"message":"health".*"error_frames":2,"bus_off":1,' 100
cangen vcan0 -I 110 -L 8 -g 0 -n 3000
kill -0 "$DAEMON_PID" && kill -0 "$PROC_PID"
echo "check: daemon and processor survive wrong lengths, unknown ids, error frames and a 3000-frame burst"
# The rear node falls silent a fifth of the way into the next run, before the bridge, for
# about 3.4 s: well past the daemon's 2 s silence threshold and several health reports.
fifth=$(($(wc -l < "$OUT/capture.log") / 5))
awk -v fifth="$fifth" 'NR <= fifth || $3 !~ /^111#/' "$OUT/capture.log" > "$OUT/silent.log"
canplayer -I "$OUT/silent.log"
wait_for "$OUT/daemon.log" '"message":"node is silent","node":2,' 100
kill -0 "$DAEMON_PID" && kill -0 "$PROC_PID"
echo "check: daemon and processor survive a node falling silent mid-crossing"
# SIGTERM to the daemon in the middle of a replay, once it has taken the replay's first frames:
# the replay starts the front node's counter from where the capture began, behind where the
# last replay left it, which the daemon logs at once as a discontinuity.
jump='"message":"sample counter discontinuity","node":1,'
before=$(count_lines "$OUT/daemon.log" "$jump")
# Three times over, so a slow guest still finds it playing when the daemon is stopped.
canplayer -l 3 -I "$OUT/capture.log" &
player=$!
wait_until "the daemon to log the replay's counter discontinuity (more than $before)" 100 \
    more_lines "$OUT/daemon.log" "$jump" "$before"
kill -0 "$player" || { echo "the replay ended before the daemon's SIGTERM"; exit 1; }
stop "$DAEMON_PID"
kill "$player" 2>/dev/null || true
wait "$player" || true
echo "check: the daemon exited 0 on SIGTERM mid-recording"
# The processor ends what was in flight once its input has been silent (5 s), then re-attaches.
wait_for "$OUT/process.log" '"message":"re-attached to the acquisition services"' 300
echo "check: the processor noticed the daemon gone and re-attached"
stop "$PROC_PID"
echo "check: the processor exited 0 on SIGTERM"
