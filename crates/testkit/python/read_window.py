"""Checks a raw-window excerpt with the python `mcap` package, independently of the Rust
reader and writer (driveby_testkit::fleet::windows runs it): argv = excerpt, original
recording, window start ns, window end ns.
Prints one JSON object: the excerpt's topics and counts, the axles of its decoded
/trailer/accel messages (mcap-protobuf-support, from the FileDescriptorSet in the file), its
log-time range, its report (parsed with `json`), whether every recorded message of the kept
topics within the window in the original is in the excerpt byte for byte and nothing else,
and the schema names of its channels."""

import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

KEPT = {"/trailer/accel", "/vehicle/speed", "/gnss/fix"}


def messages(path):
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            yield schema, channel, message


def main(excerpt, original, start, end):
    start, end = int(start), int(end)
    factory = DecoderFactory()
    counts, schemas, axles, report = {}, {}, set(), None
    got, t_min, t_max = [], None, None
    for schema, channel, message in messages(excerpt):
        topic = channel.topic
        counts[topic] = counts.get(topic, 0) + 1
        schemas[topic] = schema.name if schema else None
        t = message.log_time
        t_min = t if t_min is None else min(t_min, t)
        t_max = t if t_max is None else max(t_max, t)
        if topic == "/crossing/report":
            report = json.loads(message.data)
            continue
        if topic == "/trailer/accel":
            axles.add(factory.decoder_for(channel.message_encoding, schema)(message.data).axle)
        got.append((topic, t, bytes(message.data)))
    want = [
        (c.topic, m.log_time, bytes(m.data))
        for _, c, m in messages(original)
        if c.topic in KEPT and start <= m.log_time <= end
    ]
    outside = sum(
        1 for _, c, m in messages(original)
        if c.topic in KEPT and not start <= m.log_time <= end
    )
    print(json.dumps({
        "counts": counts,
        "schemas": schemas,
        "axles": sorted(axles),
        "t_min": t_min,
        "t_max": t_max,
        "report": report,
        "same_messages": sorted(got) == sorted(want),
        "window_messages": len(want),
        "outside_messages": outside,
    }))


if __name__ == "__main__":
    main(*sys.argv[1:5])
