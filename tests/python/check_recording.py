"""An independent reader of vibrobox recordings, written from schemas/*.md alone.

Reads a recording with the Python `mcap` package (1.6.0), decodes the binary channels with
`struct` from the layouts in schemas/ (collision layouts 1 and 2), counts each kind of
collision, rebuilds every disk at one instant from the last snapshot before it and the
collisions after that snapshot (recomputing, for layout 2, each impact speed and restitution
from the rebuilt states and the scene's law), and prints a JSON report.
Usage: check_recording.py FILE.mcap T
"""

import json
import math
import struct
import sys
import tomllib

from mcap.reader import make_reader

WALL = 4294967295


def vec(buf, off, code, size):
    (n,) = struct.unpack_from("<Q", buf, off)
    off += 8
    if n * size > len(buf) - off:
        raise ValueError("column longer than the message")
    return list(struct.unpack_from("<%d%s" % (n, code), buf, off)), off + n * size


def planes(buf, n, width):
    """Values stored as byte planes: byte b of value k at buf[b*n + k]."""
    if len(buf) != n * width:
        raise ValueError("plane column of the wrong length")
    out = [0] * n
    for b in range(width):
        plane = buf[b * n:(b + 1) * n]
        for k in range(n):
            out[k] |= plane[k] << (8 * b)
    return out


def decode_collisions(b):
    (version,) = struct.unpack_from("<H", b, 0)
    if version == 2:
        return decode_collisions_v2(b)
    version, first = struct.unpack_from("<HQ", b, 0)
    off = 10
    cols = {}
    for name, code, size in [("time", "d", 8), ("kind", "B", 1), ("i", "I", 4), ("j", "I", 4),
                             ("impact_speed", "d", 8), ("restitution", "d", 8)]:
        cols[name], off = vec(b, off, code, size)
    assert off == len(b), "trailing bytes"
    return version, first, cols


def decode_collisions_v2(b):
    head = "<HQIQBB"
    version, first, count, first_time, tw, iw = struct.unpack_from(head, b, 0)
    off = struct.calcsize(head)
    raw = {}
    for name in ["time", "kind", "i", "j"]:
        (n,) = struct.unpack_from("<Q", b, off)
        off += 8
        raw[name] = b[off:off + n]
        off += n
    assert off == len(b), "trailing bytes"
    kind = list(raw["kind"])
    bits, times = first_time, []
    for d in planes(raw["time"], count, tw):
        bits = (bits + d) % (1 << 64)
        times.append(struct.unpack("<d", struct.pack("<Q", bits))[0])
    ids = planes(raw["i"], count, iw)
    pairs = sum(1 for k in kind if k & 0x7F == 0)
    partners = iter(planes(raw["j"], pairs, iw))
    j = [next(partners) if k & 0x7F == 0 else WALL for k in kind]
    cols = {"time": times, "kind": kind, "i": ids, "j": j,
            "impact_speed": [None] * count, "restitution": [None] * count}
    return version, first, cols


def _split(x):
    c = 134217729.0 * x
    hi = c - (c - x)
    return hi, x - hi


def _two_product(a, b):
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _root_table():
    """The fifth root's table of schemas/collisions.md: (hi, lo) of (2^r c_b)^(1/5)."""
    table = []
    for r in range(5):
        for b in range(128):
            a = (1.0 + (b + 0.5) / 128.0) * float(1 << r)
            y = 2.0
            for _ in range(64):
                y2 = y * y
                y = (4.0 * y + a / (y2 * y2)) / 5.0
            p, e = y, 0.0
            for _ in range(4):
                ph, pl = _two_product(p, y)
                p, e = ph, pl + e * y
            y2 = y * y
            table.append((y, ((a - p) - e) / (5.0 * (y2 * y2))))
    return table


ROOT_TABLE = _root_table()
SERIES = (0.2, -0.08, 0.048, -0.0336, 0.025536, -0.0204288)


def fifth_root(x):
    """x^(1/5), "portable-1" (schemas/collisions.md): IEEE arithmetic only."""
    if x == 0.0:
        return 0.0
    bits = struct.unpack("<Q", struct.pack("<d", x))[0]
    shift = 0
    if bits >> 52 == 0:
        bits = struct.unpack("<Q", struct.pack("<d", x * 2.0 ** 100))[0]
        shift = -20
    e = (bits >> 52) - 1023
    q, r = divmod(e, 5)
    b = (bits >> 45) & 127
    m = struct.unpack("<d", struct.pack("<Q", (bits & ((1 << 52) - 1)) | (1023 << 52)))[0]
    c = 1.0 + (b + 0.5) / 128.0
    eps = (m - c) * (1.0 / c)
    s = SERIES
    e2 = eps * eps
    series = eps * ((s[0] + eps * s[1]) + e2 * ((s[2] + eps * s[3]) + e2 * (s[4] + eps * s[5])))
    hi, lo = ROOT_TABLE[r * 128 + b]
    scale = struct.unpack("<d", struct.pack("<Q", (q + shift + 1023) << 52))[0]
    return (hi + (lo + hi * series)) * scale


def restitution_law(scene, numerics):
    """r(w) from the scene's [restitution] table, evaluated with the /run's numerics
    (schemas/collisions.md): "portable-1", or "platform-pow" (the C library's pow, files
    before 2026-12-24, which name none)."""
    r = scene["restitution"]
    if r["law"] == "elastic":
        return lambda w: 1.0
    if r["law"] == "constant":
        return lambda w: r["r"]
    r0, v0 = r["r0"], r["v0"]
    if numerics == "platform-pow":
        def law(w):
            x = w / v0
            return 1.0 - (1.0 - r0) * math.pow(x, 0.2) if x <= 1.0 else r0 * math.pow(x, -0.25)
        return law
    if numerics != "portable-1":
        raise ValueError("unknown restitution numerics %r" % numerics)

    def law(w):
        x = w / v0
        return 1.0 - (1.0 - r0) * fifth_root(x) if x <= 1.0 else r0 / math.sqrt(math.sqrt(x))
    return law


def decode_snapshot(b):
    version, sample, final, time, before, py, pv, phase = struct.unpack_from("<HQBdQddd", b, 0)
    off = struct.calcsize("<HQBdQddd")
    cols = {}
    for name in ["x", "y", "vx", "vy"]:
        cols[name], off = vec(b, off, "d", 8)
    assert off == len(b), "trailing bytes"
    return {"version": version, "sample": sample, "final": final, "time": time,
            "collisions_before": before, **cols}


def rem_euclid(x, l):
    r = math.fmod(x, l)
    return r + l if r < 0 else r


def wrap(x, l):
    if 0.0 <= x < l:
        return x
    r = rem_euclid(x, l)
    return 0.0 if r >= l else r


def min_image(d, l):
    half = 0.5 * l
    if d > half:
        d = d - l
        return d - l * round(d / l) if d > half else d
    if d < -half:
        d = d + l
        return d - l * round(d / l) if d < -half else d
    return d


class Rebuild:
    """Disks at their local times, moved with the flight law of schemas/collisions.md."""

    def __init__(self, run, snap):
        self.L = run["width"]
        self.H = run["periodic_height"]
        self.g = run["gravity"]
        self.A = run["amplitude"]
        self.f = run["frequency"]
        self.law = restitution_law(tomllib.loads(run["scene_toml"]),
                                   run.get("restitution_numerics", "platform-pow"))
        n = len(snap["x"])
        self.x, self.y = list(snap["x"]), list(snap["y"])
        self.vx, self.vy = list(snap["vx"]), list(snap["vy"])
        self.t = [snap["time"]] * n

    def synchronise(self, t):
        for i in range(len(self.x)):
            self.advance(i, t)

    def advance(self, i, t):
        dt = t - self.t[i]
        x = self.x[i] + self.vx[i] * dt
        if self.g == 0.0:
            y = self.y[i] + self.vy[i] * dt
        else:
            y = self.y[i] + self.vy[i] * dt - 0.5 * self.g * dt * dt
            self.vy[i] = self.vy[i] - self.g * dt
        self.x[i] = wrap(x, self.L)
        self.y[i] = wrap(y, self.H) if self.H is not None else y
        self.t[i] = t

    def piston_velocity(self, t):
        m = math.floor(2.0 * self.f * t + 0.5)
        centre = m * (0.5 / self.f)
        a = 16.0 * self.A * self.f * self.f
        if m % 2 != 0:
            a = -a
        return a * (t - centre)

    def apply(self, t, kind, i, j, w, r):
        k = kind & 0x7F
        if k == 0:
            self.advance(i, t)
            self.advance(j, t)
            dx = min_image(self.x[i] - self.x[j], self.L)
            dy = self.y[i] - self.y[j]
            if self.H is not None:
                dy = min_image(dy, self.H)
            norm = math.sqrt(dx * dx + dy * dy)
            nx, ny = dx / norm, dy / norm
            # Layout 2: the engine's gn = (v_i - v_j).n, and r = law(-gn) (1 if guarded).
            gn = -w if w is not None else (self.vx[i] - self.vx[j]) * nx + (self.vy[i] - self.vy[j]) * ny
            r = r if r is not None else (1.0 if kind & 0x80 else self.law(-gn))
            delta = 0.5 * (1.0 + r) * gn
            self.vx[i], self.vy[i] = self.vx[i] - nx * delta, self.vy[i] - ny * delta
            self.vx[j], self.vy[j] = self.vx[j] + nx * delta, self.vy[j] + ny * delta
        elif k == 1:
            self.advance(i, t)
            w = w if w is not None else self.vy[i]
            r = r if r is not None else (1.0 if kind & 0x80 else self.law(w))
            self.vy[i] = -r * w
        elif k == 2:
            self.advance(i, t)
            vw = self.piston_velocity(t)
            w = w if w is not None else vw - self.vy[i]
            r = r if r is not None else (1.0 if kind & 0x80 else self.law(w))
            self.vy[i] = vw + r * w
        else:
            raise ValueError("unknown kind %d" % k)


def main():
    path, at = sys.argv[1], float(sys.argv[2])
    kinds = {"disk_disk": 0, "disk_lid": 0, "disk_piston": 0, "guarded": 0}
    run = None
    snapshots = 0
    rebuild = None
    started_from = None
    done = False
    channels = {}
    next_k, dt = 0, None
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            channels[channel.topic] = channels.get(channel.topic, 0) + 1
            if channel.topic == "/run":
                run = json.loads(message.data)
                dt = run["sample_interval"]
                assert schema.encoding == "jsonschema"
            elif channel.topic == "/snapshots":
                assert channel.message_encoding == "bincode-legacy"
                snap = decode_snapshot(message.data)
                snapshots += 1
                if snap["time"] <= at and not done:
                    rebuild = Rebuild(run, snap)
                    started_from = snap["time"]
                    next_k = snap["sample"] + 1
                elif snap["time"] > at:
                    done = True
            elif channel.topic == "/collisions":
                _, first, c = decode_collisions(message.data)
                for k in range(len(c["time"])):
                    kind = c["kind"][k]
                    kinds[["disk_disk", "disk_lid", "disk_piston"][kind & 0x7F]] += 1
                    kinds["guarded"] += 1 if kind & 0x80 else 0
                    if rebuild is not None and not done and c["time"][k] <= at:
                        # The engine synchronised every disk at each sample instant k*dt.
                        while next_k * dt <= c["time"][k]:
                            rebuild.synchronise(next_k * dt)
                            next_k += 1
                        rebuild.apply(c["time"][k], kind, c["i"][k], c["j"][k],
                                      c["impact_speed"][k], c["restitution"][k])
                    elif c["time"][k] > at:
                        done = True
    while next_k * dt <= at:
        rebuild.synchronise(next_k * dt)
        next_k += 1
    state = {"x": [], "y": [], "vx": [], "vy": []}
    for i in range(len(rebuild.x)):
        rebuild.advance(i, at)
        state["x"].append(rebuild.x[i])
        state["y"].append(rebuild.y[i])
        state["vx"].append(rebuild.vx[i])
        state["vy"].append(rebuild.vy[i])
    report = {
        "channels": channels,
        "schemas": sorted(s.name for s in summary.schemas.values()) if summary else [],
        "message_count": summary.statistics.message_count if summary and summary.statistics else None,
        "kinds": kinds,
        "snapshots": snapshots,
        "from_snapshot": started_from,
        "time": at,
        "state": state,
    }
    json.dump(report, sys.stdout)


if __name__ == "__main__":
    main()
