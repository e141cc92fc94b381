#!/usr/bin/env python3
"""Cross-check of the driveby-wire CAN codec against python-cantools (run by tests/cantools.rs).

Reads one JSON request on stdin:
  {"dbc": PATH, "seed": INT, "random_per_message": N,
   "cases": [{"message": NAME, "values": {SIGNAL: PHYSICAL}, "ours_hex": HEX}]}
and writes one JSON answer on stdout:
  {"messages": [{"name", "frame_id", "extended", "fd", "length", "j1939"}],
   "cases": [{"message", "cantools_hex", "decoded_ours": {SIGNAL: PHYSICAL}, "raw_ours": {SIGNAL: INT}}],
   "generated": [{"message", "data_hex", "raw": {SIGNAL: INT}, "physical": {SIGNAL: PHYSICAL}}]}

"cases" are frames our codec encoded: cantools encodes the same values and decodes our bytes.
"generated" are frames cantools encoded from seeded random raw values across each signal's
range: the Rust side decodes them and encodes them again. J1939 messages are padded with ones.
Exits 2 with a message on stderr when cantools is missing: the test must fail, not skip.
"""

import json
import math
import random
import sys

try:
    import cantools
except ImportError as exc:  # pragma: no cover - the failure path is the point
    sys.stderr.write(
        f"python cantools is not installed ({exc}); install it with `pip install cantools`\n"
    )
    sys.exit(2)


def raw_range(sig):
    """Raw integer range allowed by the bit width and, when given, the DBC [min|max]."""
    if sig.is_signed:
        lo, hi = -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    else:
        lo, hi = 0, (1 << sig.length) - 1
    if sig.minimum is not None and sig.maximum is not None and sig.minimum < sig.maximum:
        a = (sig.minimum - sig.offset) / sig.scale
        b = (sig.maximum - sig.offset) / sig.scale
        a, b = min(a, b), max(a, b)
        lo = max(lo, math.ceil(a - 1e-9))
        hi = min(hi, math.floor(b + 1e-9))
    return lo, hi


def padding_for(msg):
    return msg.protocol == "j1939"


def main():
    req = json.load(sys.stdin)
    db = cantools.database.load_file(req["dbc"], strict=True)
    out = {"messages": [], "cases": [], "generated": []}
    for msg in db.messages:
        out["messages"].append({
            "name": msg.name,
            "frame_id": msg.frame_id,
            "extended": msg.is_extended_frame,
            "fd": msg.is_fd,
            "length": msg.length,
            "j1939": msg.protocol == "j1939",
        })
    for case in req.get("cases", []):
        msg = db.get_message_by_name(case["message"])
        data = msg.encode(case["values"], scaling=True, padding=padding_for(msg),
                          strict=case.get("strict", True))
        ours = bytes.fromhex(case["ours_hex"])
        decoded = msg.decode(ours, decode_choices=False, scaling=True)
        raw = msg.decode(ours, decode_choices=False, scaling=False)
        out["cases"].append({
            "message": msg.name,
            "cantools_hex": data.hex(),
            "decoded_ours": {k: float(v) for k, v in decoded.items()},
            "raw_ours": {k: int(v) for k, v in raw.items()},
        })
    rng = random.Random(req.get("seed", 1))
    for msg in db.messages:
        for i in range(req.get("random_per_message", 0)):
            raw = {}
            for sig in msg.signals:
                lo, hi = raw_range(sig)
                # First two frames hit the range ends, the rest are uniform.
                raw[sig.name] = lo if i == 0 else hi if i == 1 else rng.randint(lo, hi)
            data = msg.encode(raw, scaling=False, padding=padding_for(msg), strict=False)
            physical = msg.decode(data, decode_choices=False, scaling=True)
            out["generated"].append({
                "message": msg.name,
                "data_hex": data.hex(),
                "raw": raw,
                "physical": {k: float(v) for k, v in physical.items()},
            })
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
