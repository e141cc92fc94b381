# The harness itself: vcan0 carries classic and extended frames from cansend to candump.
set -e
candump -L vcan0 > "$OUT/dump.log" &
dump=$!
sleep 0.3
cansend vcan0 123#DEADBEEF
cansend vcan0 18FEF100#FFFF3C1EFFFFFFFF
sleep 0.3
kill "$dump"
grep -q " vcan0 123#DEADBEEF$" "$OUT/dump.log"
grep -q " vcan0 18FEF100#FFFF3C1EFFFFFFFF$" "$OUT/dump.log"
echo "check: vcan0 delivers a classic and a 29-bit frame from cansend to candump"
