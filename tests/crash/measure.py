"""One kill -9 run of tests/crash/kill9.sh, measured: reads the daemon's JSON log (the last
"recorder health" line before the kill: frames durable, and the data time beside the log's
wall time) and the recovered files (with the python `mcap` package, independently of the Rust
reader), and prints one JSON line: frames recovered, frames reported durable but missing, and
the loss window in seconds between the last recovered frame and the kill, two ways:

- loss_s: up to the data time of the last health line before the kill, plus one health
  interval. Frames up to there existed, so this is what was lost (to within the interval).
- loss_wall_s: up to the kill's wall time, mapped to data time through the last health line.
  It also counts stretches in which the source produced nothing (the simulator computing its
  next crossing), so it is an upper bound.

usage: measure.py LOG KILL_WALL_NS START_WALL_NS RECOVERED.mcap..."""

import json
import sys
from datetime import datetime

from mcap.reader import make_reader


def wall_ns(stamp):
    # tracing's RFC 3339 timestamp with microseconds, e.g. 2026-12-15T19:55:14.331886Z
    return int(datetime.fromisoformat(stamp.replace("Z", "+00:00")).timestamp() * 1e6) * 1000


def health_lines(log):
    """The first and the last "recorder health" line: (wall ns, fields)."""
    first, last = None, None
    with open(log, encoding="utf-8", errors="replace") as f:
        for line in f:
            try:
                v = json.loads(line)
            except json.JSONDecodeError:
                continue  # the line the kill cut
            fields = v.get("fields", v)
            if fields.get("message") == "recorder health" and "t_ns" in fields:
                last = (wall_ns(v["timestamp"]), fields)
                first = first or last
    return first, last


def frames_in(channel, schema, message, factory):
    """Frames one /can/frames message holds: a protobuf batch holds many, an old JSON one."""
    if channel.message_encoding == "protobuf":
        return len(factory.decoder_for(channel.message_encoding, schema)(message.data).id)
    return 1


def frames(paths):
    from mcap_protobuf.decoder import DecoderFactory

    factory = DecoderFactory()
    n, last_t = 0, None
    for p in paths:
        with open(p, "rb") as f:
            for schema, channel, message in make_reader(f).iter_messages():
                if channel.topic == "/can/frames":
                    n += frames_in(channel, schema, message, factory)
                    last_t = message.log_time if last_t is None else max(last_t, message.log_time)
    return n, last_t


def main(log, kill_ns, start_ns, recovered, health_interval_s=0.1):
    kill_ns, start_ns = int(kill_ns), int(start_ns)
    first, last = health_lines(log)
    n, last_t = frames(recovered)
    durable = last[1]["frames_durable"] if last else 0
    interval_ns = int(health_interval_s * 1e9)
    if last:
        # Data time runs at wall rate under --realtime; the health line pins their offset.
        data_at_kill = kill_ns - (last[0] - last[1]["t_ns"])
        data_known = last[1]["t_ns"] + interval_ns
        # Nothing recovered: everything since the stream began is lost. The first health
        # line comes one interval of data time after the first frame.
        since = last_t if last_t is not None else first[1]["t_ns"] - interval_ns
        loss_s = max(0, min(data_known, data_at_kill) - since) / 1e9
        loss_wall_s = (data_at_kill - since) / 1e9
    else:
        # Killed within the first health interval of data, or before any data at all.
        loss_s = loss_wall_s = None
    print(json.dumps({
        "kill_after_s": (kill_ns - start_ns) / 1e9,
        "recovered_frames": n,
        "reported_durable": durable,
        "durable_missing": max(0, durable - n),
        "loss_s": loss_s,
        "loss_wall_s": loss_wall_s,
    }))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:])
