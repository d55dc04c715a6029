"""stats() equals /stats as an independent reader (the `mcap` package) reads it; collisions()
agree with inspect's counts and with the restitution law."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader

import vibrobox
from conftest import cli_json


def stats_by_mcap(path):
    rows = []
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(topics=["/stats"]):
            rows.append(json.loads(message.data))
    return rows


def test_stats_equal_the_stats_channel(small):
    rec = vibrobox.open(small)
    df = rec.stats(as_frame=True)
    assert isinstance(df, pd.DataFrame)
    rows = stats_by_mcap(small)
    assert len(df) == len(rows) == 40
    for key in rows[0]:
        want = np.array([r[key] for r in rows], dtype=float)
        got = df[key].to_numpy(dtype=float)
        assert np.array_equal(got, want), key
    assert df["cycle"].dtype == np.int64 and list(df["cycle"]) == list(range(40))
    d = rec.stats()
    assert isinstance(d, dict) and isinstance(d["pressure_lid"], np.ndarray)
    assert list(d)[:3] == ["cycle", "time", "pressure_lid"]  # the order of schemas/stats.md


def test_collisions_count_and_kinds_equal_inspect(small):
    rec = vibrobox.open(small)
    c = rec.collisions()
    kinds = cli_json("inspect", small, "--json")["kinds"]
    n = len(c["time"])
    assert n == sum(kinds[k] for k in ("disk_disk", "disk_lid", "disk_piston"))
    assert np.count_nonzero(c["kind"] == vibrobox.KIND_DISK) == kinds["disk_disk"]
    assert np.count_nonzero(c["kind"] == vibrobox.KIND_LID) == kinds["disk_lid"]
    assert np.count_nonzero(c["kind"] == vibrobox.KIND_PISTON) == kinds["disk_piston"]
    assert np.count_nonzero(c["guarded"]) == kinds["guarded"]
    assert np.array_equal(c["index"], np.arange(n, dtype=np.uint64))
    assert np.all(np.diff(c["time"]) >= 0.0)
    walls = c["kind"] != vibrobox.KIND_DISK
    assert np.all(c["j"][walls] == vibrobox.WALL) and np.all(c["j"][~walls] < 100)


def test_restitution_follows_the_papers_law(small):
    """McNamara & Falcon's eq. (2) (`physics-reference.md`): r(v) = 1 − (1 − r0)(v/v0)^(1/5)
    for v ≤ v0 and r0 (v/v0)^(−1/4) above, with r0 = 0.95 and v0 = 0.3 m/s, evaluated here in
    numpy from the rebuilt impact speeds: equal to 4 ulps (the platforms' pow may differ by
    one); impacts the collapse guard made elastic have r = 1."""
    rec = vibrobox.open(small)
    c = rec.collisions()
    v, r = c["impact_speed"], c["restitution"]
    x = v / 0.3
    with np.errstate(divide="ignore"):
        law = np.where(x <= 1.0, 1.0 - 0.05 * x**0.2, 0.95 * x**-0.25)
    g = c["guarded"]
    assert np.all(v >= 0.0)
    assert np.all(r[g] == 1.0)
    assert np.allclose(r[~g], law[~g], rtol=4 * np.finfo(float).eps, atol=0.0)
    # Both branches are exercised.
    assert np.any(x[~g] < 1.0) and np.any(x[~g] > 1.0)


def test_the_raw_columns_equal_the_rebuilt_ones_and_windows_cut_exactly(small):
    rec = vibrobox.open(small)
    full = rec.collisions()
    raw = rec.collisions(rebuild=False)
    for k in ("index", "time", "kind", "i", "j", "guarded"):
        assert np.array_equal(full[k], raw[k]), k
    assert "impact_speed" not in raw
    t0, t1 = 0.7, 1.3
    w = rec.collisions(t0, t1)
    sel = (full["time"] >= t0) & (full["time"] < t1)
    for k in full:
        assert np.array_equal(w[k], full[k][sel]), k
    wr = rec.collisions(t0, t1, rebuild=False)
    assert np.array_equal(wr["index"], full["index"][sel])
    # The window starts after a keyframe: both paths seek rather than read from the start.
    assert rec.at(t0).from_snapshot > 0.0
    # Batches cover the window once, in order, in both paths.
    for rebuild in (True, False):
        parts = list(rec.iter_collisions(t0, t1, batch=1000, rebuild=rebuild))
        assert len(parts) > 1
        assert np.array_equal(np.concatenate([p["time"] for p in parts]), w["time"])
    # Window edges are t0 ≤ time < t1, exactly at collision times.
    ta, tb = float(full["time"][100]), float(full["time"][200])
    e = rec.collisions(ta, tb)
    assert e["index"][0] == full["index"][100] and e["index"][-1] == full["index"][199]
    er = rec.collisions(ta, tb, rebuild=False)
    assert np.array_equal(er["index"], e["index"])
    df = rec.collisions(t0, t1, as_frame=True)
    assert len(df) == len(w["time"])


def test_check_equals_inspect(small):
    rec = vibrobox.open(small)
    mine = rec.check()
    theirs = cli_json("inspect", small, "--json")
    assert mine["ok"] and theirs["ok"]
    assert mine["replay"] == theirs["replay"]
    assert mine["kinds"] == theirs["kinds"]


def test_a_cut_file_gives_the_intact_part_with_a_warning(small, tmp_path):
    full = vibrobox.open(small)
    c_full = full.collisions()
    s_full = full.stats()
    cut = tmp_path / "cut.mcap"
    data = small.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.warns(vibrobox.VibroboxWarning):
        rec = vibrobox.open(cut)
    for rebuild in (True, False):
        with pytest.warns(vibrobox.VibroboxWarning, match="damaged"):
            c = rec.collisions(rebuild=rebuild)
        n = len(c["time"])
        assert 0 < n < len(c_full["time"])
        assert np.array_equal(c["time"], c_full["time"][:n])
    with pytest.warns(vibrobox.VibroboxWarning, match="damaged"):
        s = rec.stats()
    m = len(s["cycle"])
    assert 0 < m < 40 and np.array_equal(s["pressure_lid"], s_full["pressure_lid"][:m])
