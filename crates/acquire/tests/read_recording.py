"""Reads a driveby MCAP recording with the python `mcap` package, independently of the Rust
reader, and prints per-topic message counts, schema encodings and a check that every message
is JSON whose log_time equals its t_ns. Used by tests/recording.rs."""

import json
import sys

from mcap.reader import make_reader


def main(path):
    counts = {}
    encodings = {}
    bad = 0
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            encodings[channel.topic] = [channel.message_encoding, schema.encoding if schema else None]
            body = json.loads(message.data)
            if body.get("t_ns") != message.log_time:
                bad += 1
        summary = reader.get_summary()
        chunks = len(summary.chunk_indexes) if summary else 0
    print(json.dumps({"counts": counts, "encodings": encodings, "bad_log_time": bad, "chunks": chunks}))


if __name__ == "__main__":
    main(sys.argv[1])
