"""simulate() and analyze() equal the command line's JSON; errors are typed; Ctrl-C finishes
the file; the GIL is released while Rust works."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

import vibrobox
from conftest import BIN, cli, cli_json

TIMING = ("wall_seconds", "collisions_per_second")


def comparable(report: dict) -> dict:
    r = {k: v for k, v in report.items() if k not in TIMING}
    if r.get("recording"):
        r["recording"] = {k: v for k, v in r["recording"].items() if k != "path"}
    return r


def test_simulate_equals_simulate_json_and_writes_the_same_bytes(tmp_path):
    a, b = tmp_path / "py.mcap", tmp_path / "cli.mcap"
    mine = vibrobox.simulate(set={"particles.layers": 1, "drive.velocity": 1.5}, cycles=12, seed=4, out=a)
    theirs = json.loads(
        cli("simulate", "--set", "particles.layers=1", "--set", "drive.velocity=1.5",
            "--cycles", "12", "--seed", "4", "--json", "--out", b).stdout
    )
    ra, rb = vibrobox.open(a).run, vibrobox.open(b).run
    assert ra["git_revision"] == rb["git_revision"], (
        "the package and the command line were built from other revisions: rebuild both (python/test.sh)"
    )
    assert comparable(mine) == comparable(theirs)
    assert mine["stopped"] is False and mine["seed"] == 4
    assert a.read_bytes() == b.read_bytes(), "same scene and seed: the same bytes"


def test_keyframe_every_is_the_clis_and_is_recorded(tmp_path):
    """``keyframe_every`` is ``--keyframe-every``: the same bytes as the command line's, /run
    records the spacing (and no collision rule), closer keyframes give more snapshots, and 0
    is refused with the CLI's range."""
    a, b = tmp_path / "py.mcap", tmp_path / "cli.mcap"
    vibrobox.simulate(set={"particles.layers": 1}, cycles=12, seed=4, out=a, keyframe_every=5000)
    cli("simulate", "--set", "particles.layers=1", "--cycles", "12", "--seed", "4",
        "--keyframe-every", "5000", "-q", "--out", b)
    assert a.read_bytes() == b.read_bytes()
    run = vibrobox.open(a).run
    assert run["keyframe_work"] == 5000 and run["keyframe_collisions"] == 0
    c = tmp_path / "default.mcap"
    vibrobox.simulate(set={"particles.layers": 1}, cycles=12, seed=4, out=c)
    assert vibrobox.open(a).check()["replay"]["snapshots"] > vibrobox.open(c).check()["replay"]["snapshots"]
    with pytest.raises(ValueError, match="keyframe_every"):
        vibrobox.simulate(set={"particles.layers": 1}, cycles=2, out=tmp_path / "x.mcap", keyframe_every=0)


def test_a_scene_dict_and_a_scene_file_give_the_same_run(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[particles]\nlayers = 1\n\n[drive]\nvelocity = 2.5\n")
    d = {"particles": {"layers": 1}, "drive": {"velocity": 2.5}}
    r1 = vibrobox.simulate(f, cycles=12, record="none")
    r2 = vibrobox.simulate(d, cycles=12, record="none")
    assert comparable(r1) == comparable(r2)
    assert r1["recording"] is None
    # The resolved scene states the drive by its frequency: V = 4 A f.
    assert vibrobox.scene(d)["drive"]["frequency"] == pytest.approx(2.5 / (4 * 0.025), rel=1e-12)


def test_analyze_equals_analyze_json(dense):
    mine = vibrobox.analyze(dense)
    theirs = cli_json("analyze", dense, "--json")
    assert isinstance(mine["kinetic_vs_phase"], np.ndarray)
    assert isinstance(mine["profiles"][0]["kinetic"], np.ndarray)

    def plain(x):
        if isinstance(x, np.ndarray):
            return [None if math.isnan(v) else float(v) for v in x]
        if isinstance(x, dict):
            return {k: plain(v) for k, v in x.items()}
        if isinstance(x, list):
            return [plain(v) for v in x]
        return x

    assert plain(mine) == theirs
    # Options pass through as on the command line.
    m2 = vibrobox.analyze(dense, phases=[0.25], phase_bins=10, strip=4e-3, skip_cycles=15)
    t2 = cli_json("analyze", dense, "--phases", "0.25", "--phase-bins", "10", "--strip", "0.004",
                  "--skip-cycles", "15", "--json")
    assert plain(m2) == t2
    # On one core or on every core: the same report, bit for bit (issue 30, item 1).
    m1 = vibrobox.analyze(dense, jobs=1)
    m3 = vibrobox.analyze(dense, jobs=3)
    assert plain(m1) == plain(m3) == theirs
    t1 = cli_json("analyze", dense, "--jobs", "1", "--json")
    assert t1 == theirs


def test_bad_scenes_raise_scene_error_with_the_clis_message():
    with pytest.raises(vibrobox.SceneError) as e:
        vibrobox.simulate(set={"drive.velocity": -1.0}, cycles=2, record="none")
    assert isinstance(e.value, ValueError) and isinstance(e.value, vibrobox.VibroboxError)
    r = cli("simulate", "--set", "drive.velocity=-1.0", "--cycles", "2", "--record", "none", check=False)
    assert r.returncode == 2
    assert r.stderr.strip() == f"error: {e.value}"
    assert "drive.velocity" in str(e.value)
    with pytest.raises(vibrobox.SceneError, match="particles.diameter"):
        vibrobox.scene(set={"particles.diameter": 0.0})
    with pytest.raises(vibrobox.SceneError):
        vibrobox.scene({"nonsense": {"key": 1}})


def test_missing_and_damaged_files_raise_recording_error(tmp_path, small):
    missing = tmp_path / "nope.mcap"
    with pytest.raises(vibrobox.RecordingError) as e:
        vibrobox.open(missing)
    assert isinstance(e.value, OSError) and e.value.errno == 2
    assert isinstance(e.value, FileNotFoundError) and isinstance(e.value, vibrobox.RecordingNotFoundError)
    assert str(missing) in str(e.value)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a recording at all" * 10)
    with pytest.raises(vibrobox.RecordingError, match="not a vibrobox recording|damaged|MCAP"):
        vibrobox.open(junk)
    # A file cut in the middle: opened with a warning, its intact part read; an instant
    # after the cut raises with the span lost.
    data = small.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.warns(vibrobox.VibroboxWarning, match="damaged"):
        rec = vibrobox.open(cut)
    assert not rec.complete and 0 < len(rec) < 8001
    f = rec[len(rec) - 1]
    full = vibrobox.open(small)[f.sample]
    assert np.array_equal(f.position, full.position)
    with pytest.raises(vibrobox.RecordingError) as e:
        rec.at(1.99)
    msg = str(e.value)
    theirs = cli("state", cut, "--at", "1.99", "--json", check=False)
    assert theirs.returncode != 0 and theirs.stderr.strip() == f"error: {msg}"
    assert e.value.lost is not None and e.value.lost[0] < 1.99
    assert e.value.offset is not None and 0 < e.value.offset <= len(data) // 2


def test_ctrl_c_stops_a_run_and_the_file_is_complete(tmp_path):
    out = tmp_path / "int.mcap"
    script = textwrap.dedent(
        f"""
        import os, signal, threading, sys
        import vibrobox
        threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            vibrobox.simulate(cycles=5000, out={str(out)!r})
        except KeyboardInterrupt:
            sys.exit(42)
        sys.exit(1)
        """
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert r.returncode == 42, r.stderr
    rep = cli_json("inspect", out, "--json")
    assert rep["ok"] and rep["replay"]["complete"] and rep["replay"]["damage"] is None
    assert rep["replay"]["mismatches"] == []
    assert 0.0 < rep["replay"]["end"] < 250.0


def test_the_gil_is_released_while_the_engine_runs():
    counts = []
    done = threading.Event()

    def count():
        n = 0
        while not done.is_set():
            n += 1
        counts.append(n)

    t = threading.Thread(target=count)
    t.start()
    try:
        r = vibrobox.simulate(cycles=400, record="none")
    finally:
        done.set()
        t.join()
    # A Python loop that held no GIL share would count nothing while the run went on; it counts
    # at millions a second when the run releases the GIL.
    assert r["wall_seconds"] > 0.3
    assert counts[0] > 100_000 * r["wall_seconds"]


def test_the_output_may_not_be_the_scene(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[particles]\nlayers = 1\n")
    with pytest.raises(vibrobox.RecordingError, match="is the scene file the run reads"):
        vibrobox.simulate(f, cycles=12, out=f)
    assert f.read_text() == "[particles]\nlayers = 1\n"


def test_a_run_shorter_than_the_transient_says_so():
    with pytest.warns(vibrobox.VibroboxWarning, match="skipping 2.5 cycles"):
        r = vibrobox.simulate(set={"particles.layers": 1}, cycles=5, record="none")
    assert r["measured_cycles"] == pytest.approx(2.5)


def test_verify_equals_verify_json_and_names_a_cut(small, tmp_path):
    """Issue 30, item 4: ``Recording.verify()`` gives what ``vibrobox verify --json`` prints
    (every message of this build's file equal, as many collisions as ``check`` counts), and a
    copy cut at 60 % is verified as far as it goes and says it is cut."""
    rec = vibrobox.open(small)
    v = rec.verify()
    assert v["verified"] is True and v["difference"] is None
    assert v["collisions"] == rec.check()["replay"]["collisions"]
    assert v == cli_json("verify", small, "--json")
    data = small.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 6 // 10])
    with pytest.warns(vibrobox.VibroboxWarning, match="ends inside a chunk"):
        cut_rec = vibrobox.open(cut)
    w = cut_rec.verify()
    assert w["verified"] is True and w["cut"] is True
    assert 0 < w["collisions"] < v["collisions"]
    assert "no end-of-run snapshot" in w["notes"][0]


def test_continue_run_and_analyze_a_chain(tmp_path):
    """``continue_run`` is ``simulate --continue``: 3 cycles and 3 more read as one run
    (``analyze([a, b])``) give the analysis of one 6-cycle recording exactly (the replay's
    message counts aside); ``start=`` is ``--start`` (the CSV ``state --csv`` prints), checked
    with a ``ValueError`` naming the disks; a finished run without a length, and a file cut
    short, raise ``ValueError`` and ``OSError`` with the reason."""
    s = {"particles.layers": 2}
    a, w = tmp_path / "a.mcap", tmp_path / "w.mcap"
    vibrobox.simulate(set=s, cycles=3, skip_cycles=1, seed=6, out=a)
    vibrobox.simulate(set=s, cycles=6, skip_cycles=1, seed=6, out=w)
    part = vibrobox.continue_run(a, cycles=3)
    b = tmp_path / "a-part2.mcap"
    assert b.exists() and part["recording"]["collisions"] > 1000
    chain, whole = vibrobox.analyze([a, b]), vibrobox.analyze(w)
    for k in ("pressure_lid", "rate_lid", "temperature", "measured_cycles", "samples"):
        assert chain[k] == whole[k], k
    np.testing.assert_array_equal(chain["kinetic_vs_phase"], whole["kinetic_vs_phase"])
    assert vibrobox.open(b).run["continues"]["file"] == "a.mcap"
    assert vibrobox.open(b).verify()["verified"] is True
    with pytest.raises(ValueError, match="cycles"):
        vibrobox.continue_run(a)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(a.read_bytes()[: a.stat().st_size // 2])
    with pytest.raises(OSError, match="no end checkpoint"):
        vibrobox.continue_run(cut, cycles=1)

    csv = tmp_path / "s.csv"
    csv.write_text(cli("state", w, "--at", "0.15", "--csv").stdout)
    r = vibrobox.simulate(set=s, cycles=2, skip_cycles=1, out=tmp_path / "st.mcap", start=csv)
    assert r["recording"]["collisions"] > 0
    assert vibrobox.open(tmp_path / "st.mcap").run["start"]["source"] == str(csv)
    lines = csv.read_text().splitlines()
    lines[2] = "1," + ",".join(lines[1].split(",")[1:3]) + ",0,0"
    csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(vibrobox.SceneError, match="disks 0 and 1 overlap"):
        vibrobox.simulate(set=s, cycles=2, out=tmp_path / "x.mcap", start=csv)
