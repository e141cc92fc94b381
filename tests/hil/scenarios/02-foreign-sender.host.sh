#!/usr/bin/env bash
# Host part of 02-foreign-sender: /can/frames == the candump log; cantools decodes the capture
# with our DBC to the values the daemon decoded.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../../.." && pwd)"
python3 - "$OUT" "$repo/firmware-config/driveby.dbc" <<'PY'
import glob, json, struct, sys, pathlib
import cantools
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
out, dbc = pathlib.Path(sys.argv[1]), sys.argv[2]
factory = DecoderFactory()
def samples(m):
    """A protobuf /trailer/accel message's samples: counts * scale + offset (the DBC's
    arithmetic, so exact), the doubles, or an older recording's float32 values."""
    counts = [c for (c,) in struct.iter_unpack("<h", m.counts_le16)] if m.counts_le16 else list(m.counts)
    if counts:
        return [float(c) * m.scale_mps2 + m.offset_mps2 for c in counts]
    return list(m.exact_mps2) or list(m.samples_mps2)
log = []
for line in (out / "capture.log").read_text().splitlines():
    _, iface, frame = line.split()
    ident, data = frame.split("#")
    log.append((int(ident, 16), len(ident) == 8, data.upper()))
frames, accel = [], {"front": [], "rear": []}
for path in sorted(glob.glob(str(out / "daemon" / "*.mcap"))):
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=["/can/frames", "/trailer/accel"]):
            if channel.message_encoding == "protobuf":
                m = factory.decoder_for(channel.message_encoding, schema)(message.data)
                if channel.topic == "/can/frames":
                    flags = list(m.flags) or [0] * len(m.data)
                    frames.extend((i, bool(fl & 1), d.hex().upper())
                                  for i, fl, d in zip(m.id, flags, m.data))
                else:
                    accel[m.axle].extend(samples(m))
                continue
            m = json.loads(message.data)
            if channel.topic == "/can/frames":
                frames.append((m["id"], m["extended"], m["data_hex"].upper()))
            else:
                accel[m["axle"]].extend(m["samples_mps2"])
# The guest's probe frames (id 0x7FE, lib.sh), sent until the daemon had opened its recording.
probes = [f for f in frames if f[0] == 0x7FE and not f[1]]
frames = [f for f in frames if not (f[0] == 0x7FE and not f[1])]
assert probes and all(f[2] == "00" for f in probes), f"probe frames: {probes}"
assert frames == log, f"/can/frames differs from the log: {len(frames)} vs {len(log)} frames"
print(f"check: the daemon's /can/frames equals the candump log frame for frame ({len(log)} frames)")
db = cantools.database.load_file(dbc)
decoded = {0x110: [], 0x111: []}
for ident, ext, data in log:
    if ident in decoded:
        values = db.decode_message(ident, bytes.fromhex(data))
        decoded[ident].extend(values[k] for k in sorted(values) if k.startswith("Accel"))
for ident, axle in ((0x110, "front"), (0x111, "rear")):
    ours = accel[axle]
    theirs = decoded[ident]
    assert len(ours) == len(theirs), f"{axle}: {len(ours)} samples vs cantools {len(theirs)}"
    differ = sum(1 for a, b in zip(ours, theirs) if a != b)
    assert differ == 0, f"{axle}: {differ} samples differ from cantools'"
print(f"check: cantools decodes the capture with driveby.dbc to the daemon's samples "
      f"({len(decoded[0x110])} + {len(decoded[0x111])} samples, bit for bit)")
PY
