"""An independent checker of the MCAP specification on every kind of file the writer makes
(issue 32): `pymcap-cli doctor` (pymcap-cli 0.34.0, from PyPI) must find 0 errors; its only
warnings are for the custom encodings (the schemas' `vibrobox-layout`, documented in
`schemas/`), and its only notes the profile name and "non-monotonic log time within a chunk",
which `docs/recording.md` explains (a collision batch is logged at its first collision and
written after the /stats records of the cycles it spans)."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import BIN, cli

DOCTOR = shutil.which("pymcap-cli") or str(Path(sys.executable).parent / "pymcap-cli")
WARNINGS = {"SCHEMA_ENCODING_UNKNOWN"}
NOTES = {"NON_MONOTONIC_LOG_TIME", "UNKNOWN_PROFILE"}


def doctor(path):
    r = subprocess.run(
        [DOCTOR, "doctor", str(path), "--format", "jsonl"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    summary = [x for x in lines if x.get("type") == "summary"]
    assert len(summary) == 1, (r.returncode, r.stdout[-2000:], r.stderr[-2000:])
    return summary[0], [x for x in lines if x.get("type") == "finding"]


def interrupted(d: Path) -> Path:
    """A run stopped by SIGINT: the file it finishes."""
    p = d / "interrupted.mcap"
    proc = subprocess.Popen([BIN, "simulate", "--cycles", "100000", "-q", "--out", str(p)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not (p.exists() and p.stat().st_size > 200_000) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 130
    return p


KINDS = {
    "default": ["--cycles", "20"],
    "snapshots only": ["--cycles", "20", "--record", "snapshots"],
    "big box": ["--set", "box.width=2.0", "--set", "particles.layers=2", "--cycles", "4"],
    "periodic": [str(Path(__file__).resolve().parents[2] / "recordings" / "periodic-elastic.toml"),
                 "--time", "1"],
}


@pytest.mark.parametrize("kind", [*KINDS, "interrupted"])
def test_doctor_finds_no_error(kind, tmp_path):
    if kind == "interrupted":
        p = interrupted(tmp_path)
    else:
        p = tmp_path / "r.mcap"
        cli("simulate", *KINDS[kind], "-q", "--out", p)
    summary, findings = doctor(p)
    assert summary["errors"] == 0, [f for f in findings if f["severity"] == "error"]
    assert summary["complete"] is True
    by = {}
    for f in findings:
        by.setdefault(f["severity"], set()).add(f["code"])
    assert by.get("warning", set()) <= WARNINGS, by
    assert by.get("info", set()) <= NOTES, by
    # vibrobox itself reads each as whole.
    assert cli("inspect", p, check=False).returncode == 0
