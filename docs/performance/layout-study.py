"""Bytes per collision of candidate /collisions layouts, measured on a real recording.

Reads a format-2 recording (the Python `mcap` package), decodes its collision batches (the
layout of schemas/collisions.md), re-encodes the same collisions in each candidate layout, and
compresses each batch-sized piece with zstd at the given levels, as the writer's chunks would.
Usage: layout-study.py FILE.mcap  (the venv of tests/python/requirements.txt has both packages)
"""

import struct
import sys

import zstandard
from mcap.reader import make_reader

sys.path.insert(0, "tests/python")
from check_recording import decode_collisions  # noqa: E402


def planes(values, width):
    n = len(values)
    out = bytearray(n * width)
    for b in range(width):
        for k, v in enumerate(values):
            out[b * n + k] = (v >> (8 * b)) & 0xFF
    return bytes(out)


def fixed(values, width):
    return b"".join(v.to_bytes(width, "little") for v in values)


def varint(values):
    out = bytearray()
    for v in values:
        while v >= 0x80:
            out.append((v & 0x7F) | 0x80)
            v >>= 7
        out.append(v)
    return bytes(out)


def width_of(m):
    return max(1, (m.bit_length() + 7) // 8)


def layouts(c, n_disks):
    t = c["time"]
    bits = [struct.unpack("<Q", struct.pack("<d", x))[0] for x in t]
    deltas = [0] + [bits[k] - bits[k - 1] for k in range(1, len(bits))]
    xor = [0] + [bits[k] ^ bits[k - 1] for k in range(1, len(bits))]
    iw = width_of(n_disks - 1)
    pairs = [j for k, j in zip(c["kind"], c["j"]) if k & 0x7F == 0]
    kind = bytes(c["kind"])
    ids = planes(c["i"], iw) + planes(pairs, iw)
    tw = width_of(max(deltas))
    xw = width_of(max(xor))
    return {
        "v2: time deltas and ids in byte planes (chosen)": planes(deltas, tw) + kind + ids,
        "time deltas as varints, ids in planes": varint(deltas) + kind + ids,
        "time XOR in byte planes, ids in planes": planes(xor, xw) + kind + ids,
        "time deltas and ids fixed-width, no planes": fixed(deltas, tw) + kind
        + fixed(c["i"], iw) + fixed(pairs, iw),
        "raw f64 times, u32 ids (v1 without w and r)": b"".join(struct.pack("<d", x) for x in t)
        + kind + fixed(c["i"], 4) + fixed(c["j"], 4),
    }


def main():
    path = sys.argv[1]
    levels = [1, 3, 9]
    sizes, count, n_disks = {}, 0, None
    with open(path, "rb") as f:
        import json
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/run":
                n_disks = json.loads(message.data)["count"]
            if channel.topic != "/collisions":
                continue
            _, _, c = decode_collisions(message.data)
            count += len(c["time"])
            for name, data in layouts(c, n_disks).items():
                row = sizes.setdefault(name, [0] * (len(levels) + 1))
                row[0] += len(data)
                for k, level in enumerate(levels):
                    row[k + 1] += len(zstandard.ZstdCompressor(level=level).compress(data))
    print("| layout | raw | " + " | ".join("zstd %d" % lv for lv in levels) + " |")
    print("|---|---|" + "---|" * len(levels))
    for name, row in sizes.items():
        print("| %s | " % name + " | ".join("%.2f" % (x / count) for x in row) + " |")
    print("\n%d collisions, %d disks; bytes per collision" % (count, n_disks))


if __name__ == "__main__":
    main()
