"""Frames and instants equal `vibrobox state --at` bit for bit; the list semantics of gsd."""

from __future__ import annotations

import os
import re
import time

import numpy as np
import pytest

import vibrobox
from conftest import cli_json


def state_cli(path, t):
    s = cli_json("state", path, "--at", repr(t), "--json")
    pos = np.column_stack([s["x"], s["y"]])
    vel = np.column_stack([s["vx"], s["vy"]])
    return pos, vel, s["from_snapshot"]


def assert_bits(a: np.ndarray, b: np.ndarray, what: str):
    assert a.dtype == np.float64 and b.dtype == np.float64
    assert a.shape == b.shape, what
    same = a.view(np.uint64) == b.view(np.uint64)
    assert same.all(), f"{what}: {np.count_nonzero(~same)} values differ, first at {np.argwhere(~same)[0]}"


def test_the_recording_describes_itself(small):
    rec = vibrobox.open(small)
    assert rec.n == 100 and rec.diameter == 0.002 and rec.mass == 3e-5
    assert rec.box.width == 0.2 and rec.box.lid == pytest.approx(0.017) and not rec.box.periodic_y
    assert rec.box.y_low == -0.025  # the piston's lowest position
    assert rec.drive_speed == pytest.approx(2.0, rel=1e-12)
    assert rec.complete and rec.duration == pytest.approx(2.0, rel=1e-12)
    # 40 cycles at 200 samples a cycle: samples 0 .. 8000 at k·Δt (the last at t = 2 s).
    assert len(rec) == 8001
    dt = rec.sample_interval
    assert dt == pytest.approx(1 / 4000)
    t = rec.sample_times
    assert t[0] == 0.0 and t[-1] == 8000 * dt
    assert rec.run["seed"] == 7 and rec.seed == 7
    assert rec.scene["particles"]["count"] == 100
    assert rec.run["format_version"] == 2


@pytest.mark.parametrize("k", [0, 1, 1999, 4000, 5321, 8000])
def test_a_frame_equals_state_at_its_sample_time(small, k):
    rec = vibrobox.open(small)
    f = rec[k]
    assert f.sample == k and f.t == k * rec.sample_interval
    pos, vel, _ = state_cli(small, f.t)
    assert_bits(f.position, pos, f"positions at sample {k}")
    assert_bits(f.velocity, vel, f"velocities at sample {k}")
    assert f.position.shape == (100, 2) and not f.position.flags.writeable
    # The drive's state at t: phase in [0, 1), the piston between −A and 0.
    assert 0.0 <= f.phase < 1.0
    assert -0.025 <= f.piston_position <= 0.0
    assert f.phase == pytest.approx((f.t * rec.frequency) % 1.0, abs=1e-9)


def test_an_instant_equals_state_at_including_collision_and_keyframe_times(small):
    rec = vibrobox.open(small)
    c = rec.collisions(0.9, 1.0)
    instants = [float(c["time"][0]), float(c["time"][len(c["time"]) // 2]), 0.123456789, 1.999]
    # A keyframe's own time (the snapshot a later state is rebuilt from).
    late = rec.at(1.9)
    assert late.from_snapshot > 0.0, "the recording should have a keyframe after the first"
    instants.append(late.from_snapshot)
    for t in instants:
        f = rec.at(t)
        pos, vel, frm = state_cli(small, t)
        assert_bits(f.position, pos, f"positions at t = {t!r}")
        assert_bits(f.velocity, vel, f"velocities at t = {t!r}")
        assert f.from_snapshot == frm and f.sample is None


def test_iteration_and_slices_replay_the_same_frames(small):
    rec = vibrobox.open(small)
    view = rec[100:4100:1000]
    assert len(view) == 4 and [f.sample for f in view] == [100, 1100, 2100, 3100]
    for f in view:
        g = rec[f.sample]
        assert_bits(f.position, g.position, "slice against index")
        assert_bits(f.velocity, g.velocity, "slice against index")
    # Views slice again, and restart on each iteration.
    sub = view[1:]
    assert [f.sample for f in sub] == [1100, 2100, 3100]
    assert [f.sample for f in sub] == [1100, 2100, 3100]
    assert sub[-1].sample == 3100
    # Every frame, once, in order.
    ts = [f.t for f in rec]
    assert len(ts) == len(rec) and np.array_equal(ts, rec.sample_times)
    assert rec[-1].sample == len(rec) - 1


def test_bad_indices_are_python_errors(small):
    rec = vibrobox.open(small)
    with pytest.raises(IndexError):
        rec[len(rec)]
    with pytest.raises(IndexError):
        rec[-len(rec) - 1]
    with pytest.raises(TypeError):
        rec[1.5]
    with pytest.raises(ValueError, match="forward"):
        rec[::-1]
    with pytest.raises(ValueError, match="t: expected a time"):
        rec.at(-1.0)
    with pytest.raises(vibrobox.RecordingError, match="past the end"):
        rec.at(5.0)


def test_kinetic_energy_of_frames_matches_the_per_cycle_records(small):
    """`/stats`' kinetic energy is the mean over a cycle's samples of ½ m Σ v²: the frames of
    cycle c (samples 200c … 200c + 199) give the same mean to round-off (1e-12 relative)."""
    rec = vibrobox.open(small)
    st = rec.stats(as_frame=False)
    for c in (5, 20, 39):
        frames = rec[200 * c : 200 * c + 200]
        ke = np.mean([f.kinetic_energy() for f in frames])
        assert ke == pytest.approx(st["kinetic_energy"][c], rel=1e-12)


def test_sparse_strides_restart_at_keyframes_and_give_the_same_frames(small):
    """rec[::4000] skips whole keyframe spans (the iteration restarts at the keyframe before
    each frame instead of replaying on): the frames equal those indexed one by one."""
    rec = vibrobox.open(small)
    frames = list(rec[::4000])
    assert [f.sample for f in frames] == [0, 4000, 8000]
    assert frames[2].from_snapshot > frames[1].t, "a keyframe lies between the last two frames"
    for f in frames:
        g = rec[f.sample]
        assert_bits(f.position, g.position, f"sample {f.sample}")
        assert_bits(f.velocity, g.velocity, f"sample {f.sample}")


def test_a_snapshots_only_recording_gives_its_stored_samples(tmp_path):
    p = tmp_path / "snap.mcap"
    from conftest import cli

    cli("simulate", "--set", "particles.layers=1", "--cycles", "12", "--record", "snapshots",
        "--snapshot-every", "10", "-q", "--out", p)
    rec = vibrobox.open(p)
    assert rec.snapshots_only and rec.samples.step == 10
    # 12 cycles × 20 samples: samples 0 … 240 (the last at the run's end, t = 0.6 s), every
    # 10th stored.
    assert len(rec) == 25 and rec.samples[-1] == 240
    for k in (0, 7, 24):
        f = rec[k]
        assert f.sample == 10 * k
        pos, vel, _ = state_cli(p, f.t)
        assert_bits(f.position, pos, f"stored sample {f.sample}")
        assert_bits(f.velocity, vel, f"stored sample {f.sample}")
    with pytest.raises(ValueError, match="snapshots only"):
        rec.at(0.1)
    with pytest.raises(ValueError, match="snapshots only"):
        rec.collisions()


PERIODIC = [
    "box.kind=periodic", "box.gap=", "box.area_fraction=0.3", "drive.amplitude=",
    "drive.velocity=", "run.cycles=", "run.time=0.05", "run.skip_cycles=", "particles.layers=",
    "particles.count=200", "run.samples_per_cycle=", "run.sample_interval=0.001",
]


def test_a_periodic_box(tmp_path):
    p = tmp_path / "periodic.mcap"
    r = vibrobox.simulate(set=PERIODIC, out=p)
    assert r["particles"] == 200
    rec = vibrobox.open(p)
    assert rec.box.periodic_y and rec.box.y_low == 0.0 and rec.frequency is None
    assert rec.drive_speed is None
    assert len(rec) == 51  # samples at 0, 1, …, 50 ms
    f = rec[25]
    assert f.phase is None and f.piston_position is None
    pos, vel, _ = state_cli(p, f.t)
    assert_bits(f.position, pos, "periodic frame")
    assert np.all((f.position[:, 1] >= 0) & (f.position[:, 1] < rec.box.height))
    # A periodic box is periodic in y for HOOMD and freud alike: no padding.
    assert rec.box.hoomd_box[1] == rec.box.height
    assert rec.box.freud().periodic_y


@pytest.fixture(scope="module")
def spans(tmp_path_factory):
    """The paper's scene (N = 500) at 200 samples a cycle for 12 cycles: a sample is about
    520 units of work (500 disks, ~20 collisions), so the 2^18-unit keyframe rule stores a
    keyframe every ~500 samples: 2401 samples in five or six keyframe spans."""
    from conftest import cli

    p = tmp_path_factory.mktemp("spans") / "spans.mcap"
    cli("simulate", "--set", "run.samples_per_cycle=200", "--cycles", "12", "--seed", "5",
        "-q", "--out", p)
    return p


def test_frames_on_several_threads_are_those_of_one_replay(spans):
    """Iteration replays keyframe spans side by side (`jobs` threads, every core by default),
    each from its own keyframe, and hands the frames out in order: the same frames, bit for
    bit, as one replay through every keyframe (jobs=1), dense and sparse."""
    one = vibrobox.open(spans, jobs=1)
    ref = list(one)
    assert len(ref) == 2401
    # Five keyframes after the first, at least (else there is nothing to split).
    assert len({f.from_snapshot for f in ref}) >= 5
    for jobs in (2, 3, None):
        many = vibrobox.open(spans, jobs=jobs)
        it = iter(many)
        got = [next(it)]
        # The workers are running (one a thread, `vbx-frames-<rank>`: Linux keeps 15 bytes).
        # A thread names itself when it first runs, so a worker not yet scheduled still reads
        # as its parent's name: the names are read again for up to 10 s (a worker that has
        # run ahead waits for the reader, so it is still there).
        # (Every core: as many as Rust's available_parallelism, which a CPU quota may make
        # fewer than os.cpu_count(); one at least.)
        want = {f"vbx-frames-{w}" for w in range(jobs or 1)}
        deadline = time.monotonic() + 10.0
        while True:
            names = set()
            for t in os.listdir("/proc/self/task"):
                try:
                    with open(f"/proc/self/task/{t}/comm") as comm:
                        names.add(comm.read().strip())
                except FileNotFoundError:  # a thread that ended meanwhile
                    pass
            if want <= names or time.monotonic() > deadline:
                break
            time.sleep(0.01)
        assert want <= names, (want, names)
        got += list(it)
        assert [f.sample for f in got] == list(range(2401)), jobs
        for f, g in zip(ref, got):
            assert_bits(g.position, f.position, f"jobs={jobs}, sample {f.sample}")
            assert_bits(g.velocity, f.velocity, f"jobs={jobs}, sample {f.sample}")
            assert (g.t, g.phase, g.from_snapshot) == (f.t, f.phase, f.from_snapshot)
        sparse = list(many[5::333])
        assert [f.sample for f in sparse] == list(range(5, 2401, 333))
        for g in sparse:
            assert_bits(g.position, ref[g.sample].position, f"jobs={jobs}, sparse {g.sample}")


def test_a_damaged_span_ends_the_frames_as_one_replay_would(spans, tmp_path):
    """A byte flipped inside a chunk in the middle of the file: with several threads the later
    spans read fine, but the frames stop where one replay stops, with the same error."""
    data = bytearray(spans.read_bytes())
    bad = tmp_path / "flipped.mcap"
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))

    def frames(jobs):
        got, err = [], None
        try:
            for f in vibrobox.open(bad, jobs=jobs):
                got.append(f)
        except vibrobox.RecordingError as e:
            err = str(e)
        return got, err

    ref, ref_err = frames(1)
    assert ref_err is not None and 0 < len(ref) < 2401, (len(ref), ref_err)
    for jobs in (2, 3):
        got, err = frames(jobs)
        # The same damage, offset and span lost; the messages read before it are counted from
        # where the reading began (a span's keyframe here).
        count = re.compile(r"\(\d+ messages read intact before it\)")
        assert count.sub("", err) == count.sub("", ref_err), jobs
        assert [f.sample for f in got] == [f.sample for f in ref], jobs
        for f, g in zip(ref, got):
            assert_bits(g.position, f.position, f"jobs={jobs}, sample {f.sample}")


def test_an_iteration_dropped_early_stops_its_threads(spans):
    """Breaking out of a loop frees the replay threads (they wait at most for their next
    frame), and `jobs` is checked."""
    import time

    def threads():
        return len(os.listdir("/proc/self/task"))

    before = threads()
    rec = vibrobox.open(spans, jobs=3)
    for _ in range(3):
        it = iter(rec)
        for _k, _f in zip(range(10), it):
            pass
        del it
    deadline = time.monotonic() + 5.0
    while threads() > before and time.monotonic() < deadline:
        time.sleep(0.01)
    assert threads() <= before, (before, threads())
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="jobs must be a positive integer"):
            vibrobox.open(spans, jobs=bad)


def test_the_recorded_scene_keeps_its_keys(small):
    """Issue 31, item 2: the recording's scene is stored in the keys it was written with
    (`particles.layers=1`, `run.samples_per_cycle=200` given as sets), and `rec.scene` gives
    every value explicit."""
    import tomllib

    rec = vibrobox.open(small)
    t = tomllib.loads(rec.scene_toml)
    assert t["particles"]["layers"] == 1 and "count" not in t["particles"]
    assert t["run"]["samples_per_cycle"] == 200 and "sample_interval" not in t["run"]
    assert "particles.count = 100" in rec.scene_toml
    assert rec.scene["particles"]["count"] == 100
