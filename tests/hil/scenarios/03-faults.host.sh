#!/usr/bin/env bash
# Host part of 03-faults: the faults were counted, the silent node and its broken crossing were
# reported as such, and the daemon's recording holds every frame it accepted.
set -euo pipefail
python3 - "$OUT" <<'PY'
import glob, json, sys, pathlib
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
out = pathlib.Path(sys.argv[1])
factory = DecoderFactory()
def frames_in(schema, channel, message):
    """Frames one /can/frames message holds: a protobuf batch many, an old JSON message one."""
    if channel.message_encoding == "protobuf":
        return len(factory.decoder_for(channel.message_encoding, schema)(message.data).id)
    return 1
daemon = [json.loads(l) for l in (out / "daemon.log").read_text().splitlines() if l.startswith("{")]
def fields(e): return e.get("fields", e)
finished = [fields(e) for e in daemon if fields(e).get("message") == "acquisition finished"]
assert finished, "the daemon did not log its final counters"
fin = finished[-1]
assert fin["unknown_ids"] >= 2, fin
assert fin["bad_lengths"] >= 2, fin
assert fin["counter_gaps"] >= 1, fin
health = [fields(e) for e in daemon if fields(e).get("message") == "health"]
last = health[-1] if health else {}
assert last.get("error_frames", 0) >= 2 and last.get("bus_off", 0) >= 1, f"error frames not counted: {last}"
print(f"check: counted {fin['unknown_ids']} unknown ids, {fin['bad_lengths']} bad lengths, "
      f"{fin['counter_gaps']} counter gaps, {last['error_frames']} error frames, {last['bus_off']} bus-off")
silent = [fields(e) for e in daemon if fields(e).get("message") == "node is silent"]
assert any(s.get("node") == 2 for s in silent), "the silent rear node was not reported"
print("check: the daemon reported the rear node silent")
recorded = 0
for path in sorted(glob.glob(str(out / "daemon" / "*.mcap"))):
    with open(path, "rb") as f:
        recorded += sum(frames_in(*m) for m in make_reader(f).iter_messages(topics=["/can/frames"]))
# Error frames are counted but carry no data for /can/frames.
accepted = fin["frames"] - last["error_frames"]
assert recorded == accepted, f"recording holds {recorded} frames, the daemon accepted {accepted} data frames"
print(f"check: the recording (finished by SIGTERM) holds all {recorded} data frames the daemon accepted")
proc = [json.loads(l) for l in (out / "process.log").read_text().splitlines() if l.startswith("{")]
crossings = [p for p in proc if p.get("message") == "crossing"]
assert crossings and crossings[0]["complete"], "the clean crossing was not reported complete"
broken = [c for c in crossings[1:] if not c["complete"]]
assert broken, f"the silent-node crossing was not reported as incomplete: {[c['outcome'] for c in crossings]}"
print(f"check: the silent-node crossing was reported incomplete ({broken[0]['outcome']}), "
      f"outcomes {[c['outcome'] for c in crossings]}")
PY
