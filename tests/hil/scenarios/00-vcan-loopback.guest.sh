# The harness itself: vcan0 carries classic and extended frames from cansend to candump.
set -e
. scenarios/lib.sh
start_candump "$OUT/dump.log"
cansend vcan0 123#DEADBEEF
cansend vcan0 18FEF100#FFFF3C1EFFFFFFFF
stop_candump "$OUT/dump.log"
grep -q " vcan0 123#DEADBEEF$" "$OUT/dump.log"
grep -q " vcan0 18FEF100#FFFF3C1EFFFFFFFF$" "$OUT/dump.log"
[ "$(wc -l < "$OUT/dump.log")" -eq 2 ]
echo "check: vcan0 delivers a classic and a 29-bit frame from cansend to candump, and nothing else"
