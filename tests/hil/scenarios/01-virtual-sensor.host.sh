#!/usr/bin/env bash
# Host part of 01-virtual-sensor: live report vs `driveby analyze` (same simulated crossing, and
# the daemon's own recording of what it received over vcan).
set -euo pipefail
"$DRIVEBY" analyze "$OUT/offline.mcap" --json > "$OUT/offline.jsonl"
"$DRIVEBY" analyze "$OUT"/daemon/*.mcap --json > "$OUT/recorded.jsonl"
python3 - "$OUT" <<'PY'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1])
live = [json.loads(l) for l in (out / "process.log").read_text().splitlines()
        if '"message":"crossing"' in l]
offline = [json.loads(l) for l in (out / "offline.jsonl").read_text().splitlines() if l.strip()]
recorded = [json.loads(l) for l in (out / "recorded.jsonl").read_text().splitlines() if l.strip()]
assert len(live) == 1 and live[0]["complete"], f"live reports: {live}"
assert len(offline) == 1 and offline[0]["complete"], f"offline: {offline}"
assert len(recorded) == 1 and recorded[0]["complete"], f"recorded: {recorded}"
l, o, r = live[0], offline[0], recorded[0]
def rel(a, b): return abs(a - b) / abs(b)
# Over vcan every time comes from kernel receive timestamps (accelerometer samples through the
# node clock model, GNSS fixes as received), offline from the simulator's exact clock. In the
# software-emulated VM the crossing window lands a few ms differently, which moves the
# single-crossing indicators by up to about 20 % (measured: 16 %); the stated tolerance is 25 %
# and one frequency bin. The exact equality of the live and offline paths is checked below.
for key in ("peak_psd", "band_power"):
    assert rel(l[key], o[key]) < 0.25, f"{key}: live {l[key]} vs analyze {o[key]}"
df = 1000.0 / 2048
assert abs(l["peak_freq_hz"] - o["peak_freq_hz"]) < df, (l["peak_freq_hz"], o["peak_freq_hz"])
window = lambda r: (r["t_exit_ns"] - r["t_enter_ns"]) / 1e6
print(f"check: live over vcan vs analyze of the simulated crossing: peak_psd {rel(l['peak_psd'], o['peak_psd']):.1%}, "
      f"band_power {rel(l['band_power'], o['band_power']):.1%}, peak_freq {abs(l['peak_freq_hz'] - o['peak_freq_hz']):.3f} Hz, "
      f"crossing {window(l):.1f} vs {window(o):.1f} ms (tolerance 25 %, one bin)")
# The daemon's recording holds what the processor received, to float32: the processor gets each
# sample as the f64 the DBC's scaling gives, the recording stores it as float32 (protobuf), whose
# relative rounding (6e-8) is far below the node's 16-bit quantum. So the indicators agree to
# 1e-6, not bit for bit; anything beyond that is a different window or different samples.
for key in ("peak_psd", "band_power", "peak_freq_hz"):
    assert rel(l[key], r[key]) < 1e-6, f"{key}: live {l[key]} vs recording {r[key]}"
worst = max(rel(l[k], r[k]) for k in ("peak_psd", "band_power", "peak_freq_hz"))
print(f"check: live report equals analyze of the daemon's own recording to float32 ({worst:.1e}, tolerance 1e-6)")
PY
