"""Fixtures: the `vibrobox` command line (the reference every Python result is compared with)
and small recordings made once per session with it (fixed seeds)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _binary() -> str:
    env = os.environ.get("VIBROBOX_BIN")
    if env:
        return env
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    b = Path(target) / "release" / "vibrobox"
    if b.exists():
        return str(b)
    found = shutil.which("vibrobox")
    if found:
        return found
    raise RuntimeError(
        "the vibrobox command line is needed (cargo build --release, or set VIBROBOX_BIN)"
    )


BIN = _binary()


def cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=600)
    if check and r.returncode != 0:
        raise AssertionError(f"vibrobox {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
    return r


def messages(path):
    """The summary and every (topic, message) of an MCAP file, in file order (the `mcap`
    package's reader)."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        return s, [(ch.topic, m) for _s, ch, m in r.iter_messages(log_time_order=False)]


def rewrite(src, dst, topic, which, edit):
    """Copy `src` to `dst` with the `mcap` package's writer (a file another tool wrote: valid
    CRCs, its own chunking), `edit(data) -> data` applied to the `which`-th message (0-based)
    of `topic`; False when the edit changed nothing (the field held that value already)."""
    from mcap.writer import Writer

    s, msgs = messages(src)
    changed = False
    with open(dst, "wb") as g:
        w = Writer(g)
        w.start("vibrobox", "foreign")
        schemas = {k: w.register_schema(v.name, v.encoding, v.data) for k, v in s.schemas.items()}
        chans = {
            k: w.register_channel(v.topic, v.message_encoding, schemas[v.schema_id])
            for k, v in s.channels.items()
        }
        ids = {v.topic: k for k, v in s.channels.items()}
        seen = 0
        for topic_of, m in msgs:
            data = m.data
            if topic_of == topic:
                if seen == which:
                    data = edit(data)
                    changed = data != m.data
                seen += 1
            w.add_message(chans[ids[topic_of]], m.log_time, data, m.publish_time)
        w.finish()
    return changed


def cli_json(*args: str):
    return json.loads(cli(*args).stdout)


@pytest.fixture(scope="session")
def small(tmp_path_factory) -> Path:
    """One layer (N = 100), V = 2 m/s, r(v), 40 cycles at 200 samples a cycle: a sample is
    100 units of work, so the 2^18-unit keyframe rule stores a keyframe about every 26
    cycles' samples, and frames start from keyframes other than the first."""
    d = tmp_path_factory.mktemp("rec")
    p = d / "small.mcap"
    cli(
        "simulate",
        "--set", "particles.layers=1",
        "--set", "run.samples_per_cycle=200",
        "--cycles", "40",
        "--seed", "7",
        "-q",
        "--out", p,
    )
    return p


@pytest.fixture(scope="session")
def dense(tmp_path_factory) -> Path:
    """The paper's scene (n = 5, N = 500), 30 cycles, default samples: several keyframes."""
    d = tmp_path_factory.mktemp("dense")
    p = d / "dense.mcap"
    cli("simulate", "--cycles", "30", "--skip-cycles", "10", "--seed", "3", "-q", "--out", p)
    return p
