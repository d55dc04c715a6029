"""Frames and instants equal `vibrobox state --at` bit for bit; the list semantics of gsd."""

from __future__ import annotations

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
