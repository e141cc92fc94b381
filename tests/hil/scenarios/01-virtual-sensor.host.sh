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
# What each check below proves:
# - live vs `driveby analyze` of the daemon's own recording (the last check: the same window's
#   sample count exactly, the values to 1e-12): the live processor computes what offline analysis
#   computes from the samples it received.
# - the clock checks: over vcan every time comes from kernel receive timestamps (accelerometer
#   samples through the node clock model, GNSS fixes as received), offline from the simulator's
#   exact clock. The sample rate the analysis used (the clock model's) is the simulator's 1 kHz
#   to 1e-4 (a rate bias of 1e-4 moves f1 by 0.6 mHz), the axle lag (by travelled distance,
#   from the speed samples' times) is the same to a tenth of a sample, and the deck takes the
#   same time, to 5 ms and as many samples (GNSS receive jitter in the emulated VM; measured:
#   0.2-1.7 ms). These do not depend on where the window lands; a clock model that stretched
#   the samples' time or dropped samples fails them.
# - the shipped damping indicator (the report's `damping`, what baselines and the alarm
#   compare), live against the simulated crossing, in units of its own expected fall for a
#   2 -> 3 % damping rise (the alarm statistic's unit, the smallest change the system claims to
#   measure): within a third of that unit (measured: 0.07-0.09). The real effect is larger than the
#   tolerance: in replay/, 2 -> 5 % moves the indicator by 1.4 units (0.39 in ln), which puts
#   2 -> 3 % at about 0.6 for a peak falling as a power of the damping.
# - peak_psd and band_power: the window lands a few ms differently over vcan (GNSS receive
#   times), which moves these single-crossing, whole-window values by up to about 20 %
#   (measured: 2-16 %); they are held to 25 % and one frequency bin as a gross check only, not
#   as a damping measurement.
lr = json.loads(l["report"])
fs = abs(lr["fs_hz"] / o["fs_hz"] - 1)
assert fs < 1e-4, f"sample rate: live {lr['fs_hz']} Hz vs simulated {o['fs_hz']} Hz"
dlag = abs(lr["lag_s"] - o["lag_s"]) * o["fs_hz"]
assert dlag < 0.1, f"axle lag: live {lr['lag_s']} s vs simulated {o['lag_s']} s"
assert abs(lr["samples"] - o["samples"]) <= 5, f"samples: live {lr['samples']} vs {o['samples']}"
window = lambda r: (r["t_exit_ns"] - r["t_enter_ns"]) / 1e6
dwin = abs(window(lr) - window(o))
assert dwin < 5.0, f"time on the deck: live {window(lr):.2f} ms vs simulated {window(o):.2f} ms"
print(f"check: the clock model over vcan: sample rate {fs:.1e} from 1 kHz (tolerance 1e-4), axle lag "
      f"{dlag:.3f} samples apart (0.1), {lr['samples']} vs {o['samples']} samples (5), "
      f"deck {window(lr):.2f} vs {window(o):.2f} ms (5 ms)")
ld, od = lr["damping"], o["damping"]
assert ld and od, f"no damping indicator: live {ld}, simulated {od}"
steps = abs(ld["value"] - od["value"]) / od["expected_fall"]
assert steps < 1 / 3, (f"shipped damping indicator: live {ld['value']} vs simulated {od['value']}: "
                       f"{steps:.2f} of a 2 -> 3 % step")
print(f"check: the shipped damping indicator over vcan is the simulated crossing's to {steps:.3f} of "
      f"the expected fall for 2 -> 3 % damping (tolerance 1/3)")
for key in ("peak_psd", "band_power"):
    assert rel(l[key], o[key]) < 0.25, f"{key}: live {l[key]} vs analyze {o[key]}"
df = 1000.0 / 2048
assert abs(l["peak_freq_hz"] - o["peak_freq_hz"]) < df, (l["peak_freq_hz"], o["peak_freq_hz"])
print(f"check: live over vcan vs analyze of the simulated crossing (window placement, gross): "
      f"peak_psd {rel(l['peak_psd'], o['peak_psd']):.1%}, band_power {rel(l['band_power'], o['band_power']):.1%}, "
      f"peak_freq {abs(l['peak_freq_hz'] - o['peak_freq_hz']):.3f} Hz (tolerance 25 %, one bin)")
# The daemon's recording holds exactly what the processor received: the samples as the nodes'
# counts and the DBC's scale, which the reader turns into the very f64s the live processor got,
# so the window's sample count is equal exactly. The live processor sees the
# three services in the order its drains and its reorder stage give them, the offline one in the
# recording's order; the speed track behind the axle lag and the deck times can then differ in
# the last bits (seen: one ulp of peak_psd and of the interpolated peak frequency, 3.6e-15
# relative on expected_fall), so the values are compared to 1e-12 relative: a single different
# sample would move them by far more.
assert lr["samples"] == r["samples"], f"samples: live {lr['samples']} vs recording {r['samples']}"
worst = 0.0
def close(what, a, b):
    global worst
    d = abs(a - b) / max(abs(a), abs(b), 1e-300)
    worst = max(worst, d)
    assert d < 1e-12, f"{what}: live {a!r} vs recording {b!r}"
for key in ("peak_psd", "band_power", "peak_freq_hz"):
    close(key, l[key], r[key])
dl, dr = lr["damping"], r["damping"]
assert dl.keys() == dr.keys(), f"damping: live {dl} vs recording {dr}"
for key in dl:
    if isinstance(dl[key], float) or isinstance(dr[key], float):
        close(f"damping.{key}", dl[key], dr[key])
    else:
        assert dl[key] == dr[key], f"damping.{key}: live {dl[key]!r} vs recording {dr[key]!r}"
print("check: live report equals analyze of the daemon's own recording: the window's samples exactly, "
      f"peak_psd, band_power, peak_freq_hz and the damping indicator to {worst:.1e} relative (tolerance 1e-12)")
PY
