"""Writes the small seed inputs of the fuzz targets into fuzz/seeds/, from the replay corpus
(read with python's `mcap` package, independently of our reader):

- can_decode/: real frames of replay/d2-v20-A.mcap as id (4 bytes LE), flags, payload;
- candump/: those frames as a `candump -L` log;
- mcap/: the first messages in small uncompressed chunks with their CRCs zeroed, so that
  mutations reach the record parsers instead of stopping at a CRC check.

Run from the repository top: python3 fuzz/make-seeds.py"""

import json
import os
import struct

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

SRC = "replay/d2-v20-A.mcap"
OUT = "fuzz/seeds"


def frames():
    with open(SRC, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=["/can/frames"]):
            yield json.loads(message.data)


def zero_chunk_crcs(buf):
    """Zeroes the uncompressed CRC of every chunk in the data section."""
    b = bytearray(buf)
    p = 8
    while p + 9 <= len(b):
        op, length = b[p], struct.unpack_from("<Q", b, p + 1)[0]
        if op == 0x06:
            struct.pack_into("<I", b, p + 9 + 24, 0)
        if op == 0x0F:
            break
        p += 9 + length
    return bytes(b)


def main():
    fs = list(frames())
    os.makedirs(f"{OUT}/can_decode", exist_ok=True)
    seen = set()
    for m in fs:
        key = (m["id"], m["extended"], m["fd"], len(m["data_hex"]))
        if key in seen:
            continue
        seen.add(key)
        flags = (1 if m["extended"] else 0) | (2 if m["fd"] else 0)
        body = struct.pack("<IB", m["id"], flags) + bytes.fromhex(m["data_hex"])
        with open(f"{OUT}/can_decode/{m['id']:08x}-{len(seen)}.bin", "wb") as f:
            f.write(body)
    os.makedirs(f"{OUT}/candump", exist_ok=True)
    with open(f"{OUT}/candump/replay-frames.log", "w") as f:
        for m in fs[:300]:
            ident = f"{m['id']:08X}" if m["extended"] else f"{m['id']:03X}"
            sep = "##0" if m["fd"] else "#"
            t = m["t_ns"]
            f.write(f"({t // 10**9}.{(t % 10**9) // 1000:06d}) can0 {ident}{sep}{m['data_hex'].upper()}\n")
    os.makedirs(f"{OUT}/mcap", exist_ok=True)
    with open(SRC, "rb") as src, open(f"{OUT}/mcap/uncompressed-nocrc.mcap", "wb") as dst:
        reader = make_reader(src)
        w = Writer(dst, chunk_size=1024, compression=CompressionType.NONE)
        w.start(profile="driveby", library="seed")
        w.add_metadata("driveby.recording", {"source": "seed"})
        schemas, channels = {}, {}
        for n, (schema, channel, message) in enumerate(reader.iter_messages()):
            if n == 60:
                break
            if schema and schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, schemas.get(channel.schema_id, 0)
                )
            w.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        w.finish()
    path = f"{OUT}/mcap/uncompressed-nocrc.mcap"
    with open(path, "rb") as f:
        data = zero_chunk_crcs(f.read())
    with open(path, "wb") as f:
        f.write(data)


if __name__ == "__main__":
    main()
