"""Independent reference for the candump line parser: python-can's CanutilsLogReader reads the
log named on the command line and this prints one JSON object per frame it understood."""

import json
import sys

import can

out = []
with can.CanutilsLogReader(sys.argv[1]) as reader:
    for m in reader:
        out.append(
            {
                "t_us": round(m.timestamp * 1e6),
                "channel": m.channel,
                "id": m.arbitration_id,
                "extended": m.is_extended_id,
                "fd": m.is_fd,
                "remote": m.is_remote_frame,
                "dlc": m.dlc,
                "data": bytes(m.data or b"").hex(),
            }
        )
print(json.dumps(out))
