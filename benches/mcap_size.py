#!/usr/bin/env python3
"""Where the bytes of an ipm MCAP recording go, and what other layouts would take.

Reads FILE (an MCAP written by ``ipm``: one protobuf ``ipm.State`` message per sample on
``.../state``, scenes on ``.../scene``) and prints bytes per state sample:
  - raw doubles: the time and each unit's signals, 8 bytes each (the size target's reference);
  - per part (state messages, scene, events and the rest): their records as the chunks hold them,
    each part's records of a chunk compressed again on their own with zstd at each --levels
    level (the sink compresses a chunk's records together, so the sum differs a little from the
    file), their message indexes (16 bytes per message plus a record header, never
    compressed), and what lies outside the chunks;
  - float32: the state records with every signal as a protobuf ``float`` (the time kept double),
    a lossy layout, compressed the same way;
  - columns: the same values one signal at a time (zstd 19), plain and XORed with the previous
    value and byte-shuffled: what many samples per message could reach.

Usage: python benches/mcap_size.py FILE.mcap [--levels=-3,1,3,19] [--json OUT]
"""

import argparse
import collections
import json
import math
import os
import struct
import sys

import numpy as np
import zstandard
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, MessageIndex
from mcap.stream_reader import StreamReader

OP_CHANNEL, OP_MESSAGE = 0x04, 0x05
# A Message record's header inside a chunk: opcode, length, channel id, sequence, two times.
MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8
# A protobuf field of wire type 1 (64-bit) and 5 (32-bit); field 1 is `time`.
WIRE_64, WIRE_32 = 1, 5
F32_MAX = float(np.finfo(np.float32).max)


def part_of(topic):
    """The part a channel belongs to: the last chunk of its topic."""
    last = topic.rsplit("/", 1)[-1]
    return last if last in ("state", "scene") else "events and rest"


def records(chunk_data):
    """(opcode, record bytes) of each record in an uncompressed chunk."""
    i = 0
    while i < len(chunk_data):
        op = chunk_data[i]
        (n,) = struct.unpack_from("<Q", chunk_data, i + 1)
        yield op, chunk_data[i : i + 9 + n]
        i += 9 + n


def varint(buf, i):
    """The varint at buf[i] and the index after it."""
    value = shift = 0
    while True:
        b = buf[i]
        value |= (b & 0x7F) << shift
        i += 1
        if b < 0x80:
            return value, i
        shift += 7


def put_varint(out, value):
    while value >= 0x80:
        out.append(value & 0x7F | 0x80)
        value >>= 7
    out.append(value)


def as_float32(payload):
    """An ipm.State payload with every double field but the time written as a float (fields
    from 16 on have two-byte tags)."""
    out, i = bytearray(), 0
    while i < len(payload):
        tag, after = varint(payload, i)
        field, wire = tag >> 3, tag & 7
        if wire != WIRE_64:
            out += payload[i:]  # the unit name of a shared channel ends the message
            break
        if field == 1:
            out += payload[i : after + 8]
        else:
            (v,) = struct.unpack_from("<d", payload, after)
            if abs(v) > F32_MAX:
                v = math.copysign(math.inf, v)  # what a float32 field holds beyond its range
            put_varint(out, field << 3 | WIRE_32)
            out += struct.pack("<f", v)
        i = after + 8
    return bytes(out)


def measure(path, levels):
    topic, indexes = {}, collections.Counter()
    packed = {lvl: collections.Counter() for lvl in levels}
    f32 = {lvl: 0 for lvl in levels}
    uncompressed = collections.Counter()
    f32_uncompressed = 0
    chunk_data = 0
    compressors = {lvl: zstandard.ZstdCompressor(level=lvl) for lvl in levels}
    decompress = zstandard.ZstdDecompressor()
    with open(path, "rb") as f:
        for r in StreamReader(f, skip_magic=False, emit_chunks=True).records:
            if isinstance(r, Channel):
                topic[r.id] = r.topic
            elif isinstance(r, MessageIndex):
                indexes[part_of(topic.get(r.channel_id, ""))] += 16 * len(r.records) + 15
            elif isinstance(r, Chunk):
                chunk_data += len(r.data)
                data = decompress.decompress(r.data, max_output_size=r.uncompressed_size) \
                    if r.compression == "zstd" else r.data
                parts, states32 = collections.defaultdict(bytearray), bytearray()
                for op, rec in records(data):
                    if op == OP_CHANNEL:
                        (cid,) = struct.unpack_from("<H", rec, 9)
                        (n,) = struct.unpack_from("<I", rec, 13)
                        topic[cid] = rec[17 : 17 + n].decode()
                    if op != OP_MESSAGE:
                        parts["events and rest"] += rec
                        continue
                    (cid,) = struct.unpack_from("<H", rec, 9)
                    part = part_of(topic.get(cid, ""))
                    parts[part] += rec
                    if part == "state":
                        body = as_float32(rec[MESSAGE_HEADER:])
                        states32 += bytes([OP_MESSAGE]) + struct.pack("<Q", MESSAGE_HEADER - 9 + len(body))
                        states32 += rec[9:MESSAGE_HEADER] + body
                for part, raw in parts.items():
                    uncompressed[part] += len(raw)
                    for lvl, c in compressors.items():
                        packed[lvl][part] += len(c.compress(bytes(raw)))
                f32_uncompressed += len(states32)
                for lvl, c in compressors.items():
                    f32[lvl] += len(c.compress(bytes(states32)))
    return indexes, packed, f32, uncompressed, f32_uncompressed, chunk_data


def columns(path):
    """Per unit and signal, its values in sample order (the state message's double fields, in
    field order); the state samples, their raw doubles, and the file's message count."""
    from mcap_protobuf.decoder import DecoderFactory

    cols = collections.defaultdict(lambda: collections.defaultdict(list))
    samples = doubles = 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None:
            sys.exit(f"{path}: no summary (a file cut short: `ipm record --recover` it first)")
        topics = [c.topic for c in summary.channels.values() if part_of(c.topic) == "state"]
        for _, ch, _, m in reader.iter_decoded_messages(topics=topics):
            fields = [fd for fd in m.DESCRIPTOR.fields if fd.type == fd.TYPE_DOUBLE]
            # Units sharing a channel name theirs in a string field: one column set per unit.
            unit = next((getattr(m, fd.name) for fd in m.DESCRIPTOR.fields if fd.type == fd.TYPE_STRING), "")
            for fd in fields:
                cols[(ch.topic, unit)][fd.name].append(getattr(m, fd.name))
            samples += 1
            doubles += len(fields)
    return cols, samples, doubles, summary.statistics.message_count


def column_bytes(cols):
    z = zstandard.ZstdCompressor(level=19)
    plain = shuffled = 0
    for signals in cols.values():
        for values in signals.values():
            a = np.asarray(values, dtype=np.float64)
            bits = a.view(np.uint64)
            xor = np.concatenate([bits[:1], bits[1:] ^ bits[:-1]])
            plain += len(z.compress(a.tobytes()))
            shuffled += len(z.compress(xor.view(np.uint8).reshape(-1, 8).T.copy().tobytes()))
    return plain, shuffled


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--levels", default="-3,1,3,19", help="zstd levels, comma-separated (--levels=-3,1: a leading minus needs the =)")
    ap.add_argument("--json", help="also write the numbers here")
    args = ap.parse_args()
    try:
        levels = [int(x) for x in args.levels.split(",")]
    except ValueError:
        sys.exit(f"--levels: not a comma-separated list of integers: {args.levels!r}")
    if not os.path.isfile(args.file):
        sys.exit(f"no such file: {args.file}")

    cols, samples, doubles, messages = columns(args.file)
    if samples == 0:
        sys.exit(f"{args.file}: no ipm state messages (channels ending in /state)")
    indexes, packed, f32, uncompressed, f32_uncompressed, chunk_data = measure(args.file, levels)
    plain, shuffled = column_bytes(cols)

    def per(b):
        return b / samples

    raw = per(8 * doubles)
    size = os.path.getsize(args.file)
    # The header, metadata, summary and every record's own header: the same at any level.
    outside = size - chunk_data - sum(indexes.values())
    result = {
        "file": args.file, "bytes": size, "samples": samples, "messages": messages,
        "raw_doubles": raw, "file_per_sample": per(size),
        "uncompressed": {k: per(v) for k, v in uncompressed.items()},
        "indexes": {k: per(v) for k, v in indexes.items()},
        "levels": {str(lvl): {k: per(v) for k, v in packed[lvl].items()} for lvl in levels},
        "state_float32": {str(lvl): per(v) for lvl, v in f32.items()},
        "state_float32_uncompressed": per(f32_uncompressed),
        "outside_chunks": per(outside),
        "columns": {"zstd19": per(plain), "xor_shuffle_zstd19": per(shuffled)},
    }
    print(f"{args.file}: {size} bytes, {samples} state samples, {messages} messages")
    print(f"raw doubles {raw:.1f} B/sample; the file {per(size):.1f} ({per(size) / raw:.2f}x)")
    print(f"{'bytes per sample':28s}" + "".join(f"{'zstd ' + str(lvl):>10s}" for lvl in levels))
    for part in sorted(uncompressed):
        row = "".join(f"{per(packed[lvl][part]):10.1f}" for lvl in levels)
        print(f"  {part + f' ({per(uncompressed[part]):.1f} raw)':26s}{row}   index {per(indexes[part]):.1f}")
    print(f"  {'outside the chunks':26s}{per(outside):10.1f}   (header, metadata, summary, record headers)")
    print(f"  {'state, signals as float32':26s}" + "".join(f"{per(f32[lvl]):10.1f}" for lvl in levels))

    def total(lvl):
        return per(sum(packed[lvl].values()) + sum(indexes.values()) + outside)

    print(f"  {'the whole file':26s}" + "".join(f"{total(lvl):10.1f}" for lvl in levels)
          + "   (" + ", ".join(f"{total(lvl) / raw:.2f}x" for lvl in levels) + ")")
    print(f"columns of the state values, zstd 19: {per(plain):.1f} ({per(plain) / raw:.2f}x); "
          f"XORed and byte-shuffled: {per(shuffled):.1f} ({per(shuffled) / raw:.2f}x)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
