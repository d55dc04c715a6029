"""The torture generator of issue 32: files written by another tool (the `mcap` package's
writer, valid CRCs) with every numeric field of every channel made hostile, and chunk-level
damage (chunks dropped, repeated, swapped, the file cut at every chunk boundary).

The promise checked, for `inspect`, `analyze`, `state` and the Python package: every output
is an error (a clear message, never a panic), or bit for bit the output of the intact part,
and never a number the reader did not check. "The intact part" is the original's output:
for a hostile value the reader does not use (a publish time, say) the output is the
original's, byte for byte; `state` before a cut or a damaged chunk is the original's state.
"""

from __future__ import annotations

import json
import struct
import warnings

import numpy as np
import pytest

import vibrobox
from conftest import cli, messages, rewrite

F64 = {
    "nan": float("nan"),
    "inf": float("inf"),
    "-inf": float("-inf"),
    "0": 0.0,
    "-1": -1.0,
    "huge": 1e300,
    "1ulp": None,  # the original value's next double
}
U64 = {"0": 0, "1": 1, "+1": None, "2^63": 2**63, "max": 2**64 - 1}


def put_f64(off, name):
    def edit(d):
        v = F64[name]
        if v is None:
            v = np.nextafter(struct.unpack_from("<d", d, off)[0], np.inf)
        return d[:off] + struct.pack("<d", v) + d[off + 8 :]

    return edit


def put_uint(off, width, name):
    fmt = {1: "<B", 2: "<H", 4: "<I", 8: "<Q"}[width]

    def edit(d):
        v = U64[name]
        if v is None:
            v = struct.unpack_from(fmt, d, off)[0] + 1
        return d[:off] + struct.pack(fmt, v % (1 << (8 * width))) + d[off + width :]

    return edit


def snapshot_fields(n):
    """(field, offset, kind) of a /snapshots message of n disks (schemas/snapshots.md)."""
    out = [
        ("version", 0, 2),
        ("sample", 2, 8),
        ("final", 10, 1),
        ("time", 11, "f"),
        ("collisions_before", 19, 8),
        ("piston_y", 27, "f"),
        ("piston_v", 35, "f"),
        ("phase", 43, "f"),
    ]
    at = 51
    for name in ("x", "y", "vx", "vy"):
        out.append((f"{name}.len", at, 8))
        out.append((f"{name}[0]", at + 8, "f"))
        out.append((f"{name}[-1]", at + 8 + 8 * (n - 1), "f"))
        at += 8 + 8 * n
    return out


def collision_fields(d):
    """(field, offset, kind) of a /collisions message (schemas/collisions.md): the header, and
    one byte of each byte-plane vector (the second collision's)."""
    out = [
        ("version", 0, 2),
        ("first_index", 2, 8),
        ("count", 10, 4),
        ("first_time", 14, "f"),
        ("time_width", 22, 1),
        ("id_width", 23, 1),
    ]
    count = struct.unpack_from("<I", d, 10)[0]
    at = 24
    for name in ("time", "kind", "i", "j"):
        n = struct.unpack_from("<Q", d, at)[0]
        out.append((f"{name}.len", at, 8))
        if n > 1:
            out.append((f"{name}[1]", at + 8 + 1, 1))
        if name == "time" and n > count:
            out.append(("time[plane 1]", at + 8 + count + 1, 1))
        at += 8 + n
    return out


def edits_of(fields):
    for name, off, kind in fields:
        if kind == "f":
            for v in F64:
                yield f"{name}={v}", put_f64(off, v)
        else:
            for v in U64:
                yield f"{name}={v}", put_uint(off, kind, v)


def json_edit(key, value):
    def edit(d):
        o = json.loads(d)
        if key in o and o[key] == value:
            return d  # the same value (0 for 0.0): nothing to test
        o[key] = value
        return json.dumps(o, allow_nan=True).encode()

    return edit


STATS_KEYS = [
    "cycle",
    "time",
    "pressure_lid",
    "pressure_piston",
    "rate_lid",
    "rate_piston",
    "disk_collisions",
    "kinetic_energy",
    "energy_injected",
    "energy_dissipated",
]
RUN_KEYS = [
    "format_version",
    "seed",
    "count",
    "diameter",
    "mass",
    "width",
    "lid",
    "amplitude",
    "frequency",
    "gravity",
    "sample_interval",
    "snapshot_every",
    "keyframe_work",
    "keyframe_collisions",
    "restitution_numerics",
]
JSON_VALUES = {"nan": float("nan"), "-1": -1, "0": 0, "huge": 1e300, "2^64": 2**64, "str": "x"}


def run_outputs(path, t):
    """What a user sees: exit codes and outputs of analyze --json (wall times dropped), state
    --csv at t and inspect's verdict."""
    out = {}
    a = cli("analyze", path, "--json", check=False)
    if a.returncode == 0:
        j = json.loads(a.stdout)
        j.pop("wall_seconds", None)
        j.pop("file", None)
        a_out = json.dumps(j, sort_keys=True)
    else:
        a_out = None
    out["analyze"] = (a.returncode, a_out, a.stderr)
    s = cli("state", path, "--at", repr(t), "--csv", check=False)
    out["state"] = (s.returncode, s.stdout if s.returncode == 0 else None, s.stderr)
    i = cli("inspect", path, check=False)
    out["inspect"] = (i.returncode, None, i.stderr + i.stdout)
    return out


def assert_error_or_intact(name, got, want):
    for tool, (rc, text, err) in got.items():
        assert 0 <= rc != 101, f"{name}: {tool} exit {rc}: {err}"  # 101 is a panic
        assert "panicked" not in err, f"{name}: {tool}: {err}"
        if rc == 0 and tool != "inspect":
            wrc, wtext, _ = want[tool]
            assert wrc == 0
            if "warning:" in err:
                continue  # damage reported; the intact part is checked by `state` below
            assert text == wtext, f"{name}: {tool} exit 0 with other numbers:\n{err}"
    # Inspect accepts only a file that reads as the original.
    if got["inspect"][0] == 0:
        for tool in ("analyze", "state"):
            assert got[tool][:2] == want[tool][:2], f"{name}: inspect OK but {tool} differs"


@pytest.fixture(scope="module")
def original(small):
    t = 1.3  # after the second keyframe
    return small, t, run_outputs(small, t)


def message_cases(small):
    s, msgs = messages(small)
    n = json.loads(next(m.data for t, m in msgs if t == "/run"))["count"]
    batches = [m.data for t, m in msgs if t == "/collisions"]
    cases = []
    for which in (1, 2):  # keyframes after the first (the first starts the replay)
        for label, e in edits_of(snapshot_fields(n)):
            cases.append((f"snapshot{which}.{label}", "/snapshots", which, e))
    for which in (0, 1):
        for label, e in edits_of(collision_fields(batches[which])):
            cases.append((f"batch{which}.{label}", "/collisions", which, e))
    for key in STATS_KEYS:
        for label, v in JSON_VALUES.items():
            cases.append((f"stats5.{key}={label}", "/stats", 5, json_edit(key, v)))
    for key in RUN_KEYS:
        for label, v in JSON_VALUES.items():
            cases.append((f"run.{key}={label}", "/run", 0, json_edit(key, v)))
    return cases


def test_every_field_of_every_channel_hostile(original, tmp_path):
    small, t, want = original
    assert want["inspect"][0] == 0 and want["analyze"][0] == 0 and want["state"][0] == 0
    cases = message_cases(small)
    assert len(cases) > 300
    accepted, failures, tried = [], [], 0
    for name, topic, which, edit in cases:
        bad = tmp_path / "bad.mcap"
        if not rewrite(small, bad, topic, which, edit):
            continue  # the field held that value already
        tried += 1
        got = run_outputs(bad, t)
        try:
            assert_error_or_intact(name, got, want)
        except AssertionError as e:
            failures.append(str(e).splitlines()[0])
        if got["inspect"][0] == 0:
            accepted.append(name)
    assert not failures, f"{len(failures)} of {tried}:\n" + "\n".join(failures)
    assert tried > 450, tried
    # `inspect` accepts a changed file only where no reader can tell: a /stats value that
    # passes its schema (finite, of the right sign, in order: inspect does not recompute the
    # per-cycle pressures and energies, `analyze` does), and /run's keyframe_work and
    # keyframe_collisions, which only the writer (and `verify`) use.
    unexplained = [
        n
        for n in accepted
        if not (n.startswith("stats5.") and n.split("=")[1] in ("0", "huge", "2^64", "-1"))
        and not n.startswith("run.keyframe_work=")
        and not n.startswith("run.keyframe_collisions=")
    ]
    assert not unexplained, unexplained


def chunks(data):
    """(start, end) of every chunk record of an MCAP file, in file order."""
    out, o = [], 8
    while o < len(data) - 8:
        op, n = data[o], struct.unpack_from("<Q", data, o + 1)[0]
        if op == 0x06:
            out.append((o, o + 9 + n))
        if op == 0x02:
            break
        o += 9 + n
    return out


def chunk_cases(data):
    c = chunks(data)
    cases = []
    for k, (a, b) in enumerate(c):
        cases.append((f"drop {k}", data[:a] + data[b:]))
        cases.append((f"repeat {k}", data[:b] + data[a:b] + data[b:]))
        cases.append((f"cut at chunk {k}", data[:a]))
        cases.append((f"cut inside chunk {k}", data[: (a + b) // 2]))
        if k + 1 < len(c):
            (c2, e2) = c[k + 1]
            # Swapped in place: the summary's offsets still hold, so the index says it.
            cases.append((f"swap {k} {k + 1}", data[:a] + data[c2:e2] + data[b:c2] + data[a:b] + data[e2:]))
    return cases


def state_or_error(path, t):
    r = cli("state", path, "--at", repr(t), "--csv", check=False)
    assert 0 <= r.returncode != 101 and "panicked" not in r.stderr, r.stderr
    return r.stdout if r.returncode == 0 else None


def test_chunk_level_damage(small, tmp_path):
    data = small.read_bytes()
    c = chunks(data)
    assert len(c) >= 5
    # Instants in every chunk's span, for `state`.
    _s, msgs = messages(small)
    snaps = sorted(m.log_time * 1e-9 for t, m in msgs if t == "/snapshots")
    probes = [0.5 * (a + b) for a, b in zip(snaps, snaps[1:])]
    truth = {t: state_or_error(small, t) for t in probes}
    for name, bytes_ in chunk_cases(data):
        p = tmp_path / "x.mcap"
        p.write_bytes(bytes_)
        ins = cli("inspect", p, check=False)
        assert 0 <= ins.returncode != 101 and "panicked" not in ins.stderr, (name, ins.stderr)
        # Damaged, out of order, or incomplete (a cut at a boundary): never OK.
        assert ins.returncode != 0, (name, ins.stdout)
        a = cli("analyze", p, check=False)
        assert 0 <= a.returncode != 101 and "panicked" not in a.stderr, (name, a.stderr)
        if a.returncode == 0:
            assert "warning:" in a.stderr, (name, "analyze exit 0 without a word")
        for t in probes:
            got = state_or_error(p, t)
            assert got is None or got == truth[t], (name, t)


def test_frames_of_hostile_files_are_refused_or_intact(original, tmp_path):
    """The package's frames: every frame yielded is the original's, bit for bit, and a file
    that cannot be read raises RecordingError (an OSError) or warns."""
    small, _t, _want = original
    ref = vibrobox.open(small)
    want = [f.position.copy() for f in ref[::500]]
    cases = message_cases(small)[::7]  # a spread over every channel and value
    for name, topic, which, edit in cases:
        bad = tmp_path / "bad.mcap"
        rewrite(small, bad, topic, which, edit)
        got = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", vibrobox.VibroboxWarning)
            try:
                for f in vibrobox.open(bad)[::500]:
                    got.append(f.position.copy())
            except (vibrobox.RecordingError, ValueError) as e:
                assert str(e), name
        assert len(got) <= len(want), name
        for k, (a, b) in enumerate(zip(got, want)):
            assert np.array_equal(a, b), (name, k)
        assert not any(np.isnan(a).any() for a in got), name
