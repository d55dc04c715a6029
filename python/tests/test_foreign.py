"""Files written by another tool (the `mcap` package's writer), valid CRCs, hostile contents
(issue 32, rows 1 and 3): every number of a snapshot is checked against the run before it is
used, so `inspect`, `state`, `analyze` and the Python package refuse such a file, naming the
snapshot, instead of looping or printing NaN."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from mcap.reader import make_reader

import vibrobox
from conftest import cli
from conftest import rewrite as rewrite_messages

# Byte offsets in a /snapshots message (schemas/snapshots.md): version u16, sample u64,
# is_final u8, time f64, collisions_before u64, piston y, v and phase f64, then x (a u64
# length, then the values).
SAMPLE, TIME, X0 = 2, 11, 59


def rewrite(src, dst, topic, which, offset, raw8):
    """Copy `src` to `dst` with the mcap package's writer, replacing 8 bytes at `offset` of
    the `which`-th message of `topic` (0-based)."""
    rewrite_messages(src, dst, topic, which, lambda d: d[:offset] + raw8 + d[offset + 8 :])


CASES = [
    ("sample 2^63", SAMPLE, struct.pack("<Q", 2**63), "a sample numbered so"),
    ("sample 0 late", SAMPLE, struct.pack("<Q", 0), "a sample numbered so"),
    ("time NaN", TIME, struct.pack("<d", float("nan")), "falls at"),
    ("time negative", TIME, struct.pack("<d", -1.0), "falls at"),
    ("x NaN", X0, struct.pack("<d", float("nan")), "is not a disk in the box"),
    ("x huge", X0, struct.pack("<d", 1e300), "is not a disk in the box"),
    ("x -inf", X0, struct.pack("<d", float("-inf")), "is not a disk in the box"),
]


def second_snapshot_time(path):
    with open(path, "rb") as f:
        snaps = [m.data for _s, _c, m in make_reader(f).iter_messages(topics=["/snapshots"])]
    return struct.unpack_from("<d", snaps[1], TIME)[0]


@pytest.mark.parametrize("name,offset,raw,expect", CASES, ids=[c[0] for c in CASES])
def test_a_hostile_snapshot_is_refused_everywhere(small, tmp_path, name, offset, raw, expect):
    bad = tmp_path / "bad.mcap"
    # The second snapshot: a keyframe after the first (the first starts the replay).
    rewrite(small, bad, "/snapshots", 1, offset, raw)
    t2 = second_snapshot_time(small)
    assert t2 > 0.0
    for args in (["inspect", bad], ["analyze", bad], ["state", bad, "--at", repr(t2), "--csv"]):
        r = cli(*args, check=False)
        assert r.returncode != 0 and expect in r.stderr, (args[0], r.stderr)
        assert "NaN" not in r.stdout
    rec = vibrobox.open(bad)
    with pytest.raises(vibrobox.RecordingError, match=expect):
        for _ in rec:
            pass


def test_the_untouched_copy_reads_as_the_original(small, tmp_path):
    """The rewrite itself changes nothing the reader checks: a copy with no byte replaced
    (offset past every message) inspects OK and gives the same frames."""
    copy = tmp_path / "copy.mcap"
    rewrite(small, copy, "/nothing", 0, 0, b"")
    r = cli("inspect", copy, check=False)
    assert r.returncode == 0, r.stderr
    a, b = vibrobox.open(small), vibrobox.open(copy)
    assert len(a) == len(b)
    assert (a[5000].position == b[5000].position).all()


# /collisions: version u16, first_index u64, count u32, then first_time (the first
# collision's time, as its f64 bit pattern; schemas/collisions.md).
FIRST_TIME = 14

BATCH_CASES = [
    ("time NaN", struct.pack("<Q", 0x7FF8000000000000), "not a time"),
    ("time +inf", struct.pack("<d", float("inf")), "not a time"),
    ("time negative", struct.pack("<d", -0.5), "out of order"),
    ("time backwards", struct.pack("<d", 0.1), "out of order"),
    ("time past the end", struct.pack("<d", 1e300), "after the run's end"),
]


@pytest.mark.parametrize("name,raw,expect", BATCH_CASES, ids=[c[0] for c in BATCH_CASES])
def test_a_hostile_collision_time_is_refused(small, tmp_path, name, raw, expect):
    """Issue 32, row 3 (collisions): the issue's reproducer puts NaN in the second batch's
    first time; `state` printed NaN for every disk and `analyze` `pressure_lid NaN`, exit 0
    (and +inf made `analyze` emit samples forever). Every time is checked before use."""
    bad = tmp_path / "bad.mcap"
    rewrite(small, bad, "/collisions", 1, FIRST_TIME, raw)
    for args in (["inspect", bad], ["analyze", bad], ["state", bad, "--at", "1.0", "--csv"]):
        r = cli(*args, check=False)
        assert r.returncode != 0 and expect in r.stderr, (args[0], r.stderr)
        assert "NaN" not in r.stdout


def test_a_keyframe_one_ulp_off_stops_analyze_and_state(small, tmp_path):
    """Issue 32, row 3 (keyframes): one disk's x one ulp off in a keyframe. `inspect` lists it
    as a mismatch; `analyze`, `state` past it and the package's frames stop with an error
    naming the snapshot (before: they went on from the keyframe, exit 0)."""
    bad = tmp_path / "ulp.mcap"
    with open(small, "rb") as f:
        snaps = [m.data for _s, _c, m in make_reader(f).iter_messages(topics=["/snapshots"])]
    x0 = struct.unpack_from("<d", snaps[1], X0)[0]
    rewrite(small, bad, "/snapshots", 1, X0, struct.pack("<d", float(np.nextafter(x0, 1.0))))
    t2 = second_snapshot_time(small)
    # `inspect` goes on from the keyframe, whose error then grows by chaos until a later
    # collision finds its disks apart: it names the keyframe either way.
    r = cli("inspect", bad, check=False)
    assert r.returncode != 0, r.stdout
    assert "MISMATCH" in r.stdout or "disagreed with the rebuild" in r.stderr, r.stderr
    sample = struct.unpack_from("<Q", snaps[1], SAMPLE)[0]
    for args in (["analyze", bad], ["state", bad, "--at", repr(t2 + 0.01), "--csv"]):
        r = cli(*args, check=False)
        assert r.returncode != 0, (args[0], r.stdout)
        assert f"snapshot {sample} at t = " in r.stderr and "disagrees with the rebuild" in r.stderr
    with pytest.raises(vibrobox.RecordingError, match="disagrees with the rebuild"):
        for _ in vibrobox.open(bad):
            pass
