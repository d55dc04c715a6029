"""Benchmark of the Python package (timings live here, never in the tests).

    .venv/bin/python python/bench.py [--cycles 6400] [--keep DIR]

Records the paper's scene (n = 5, V = 2 m/s) for --cycles cycles with the `vibrobox` command
line (once; reused from --keep), then measures, best of three each:

- iterating every frame from Python (on every core, and with ``jobs=1``) against the Rust
  replay of the same span (one Source from the start, every sample synchronised, no frame
  built): the issue's goal is ≤ ×1.1; and against the same keyframe segments replayed in Rust
  on as many threads, without copying or handing over a frame (what the copy costs);
- ``rec.at(t)`` at 20 instants spread over the run: the goal is ≤ 50 ms each;
- ``rec.collisions()`` of the whole run, raw (what the file stores) and rebuilt (impact speed
  and restitution recomputed): collisions a second into numpy, the goal 30 M/s.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import vibrobox
from vibrobox import _vibrobox


def best(f, n=3):
    out = None
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=float, default=6400)
    ap.add_argument("--keep", default=None, help="folder to keep (and reuse) the recording in")
    ap.add_argument("--bin", default=os.environ.get("VIBROBOX_BIN", "target/release/vibrobox"))
    a = ap.parse_args()
    d = Path(a.keep or tempfile.mkdtemp())
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"paper-{a.cycles:g}.mcap"
    if not path.exists():
        t = time.perf_counter()
        subprocess.run([a.bin, "simulate", "--cycles", str(a.cycles), "-q", "--out", str(path)],
                       check=True, stdout=subprocess.DEVNULL)
        print(f"recorded {path} in {time.perf_counter() - t:.1f} s")
    rec = vibrobox.open(path)
    print(f"{rec}; {path.stat().st_size / 1e6:.1f} MB")

    t_rust, (nc, ns) = best(lambda: _vibrobox.replay_only(str(path)))
    jobs = os.cpu_count() or 1
    every = list(rec.samples)
    t_rust_par, _ = best(lambda: rec._native.replay_segments(every, jobs))

    def iterate(j):
        r = vibrobox.open(path, jobs=j)

        def run():
            k = 0
            for f in r:
                k += 1
            return k
        return run

    t_py1, nf = best(iterate(1))
    t_py, _ = best(iterate(None))
    print(f"frames: {nf} frames, {nc} collisions; Rust replay {t_rust:.3f} s (one Source, "
          f"decoding on a second thread), the same segments on {jobs} threads "
          f"{t_rust_par:.3f} s")
    print(f"  Python, every core ({jobs}): {t_py:.3f} s = ×{t_py / t_rust:.3f} the Rust replay "
          f"(goal ≤ ×1.1), ×{t_py / t_rust_par:.3f} the Rust replay on {jobs} threads")
    print(f"  Python, jobs=1: {t_py1:.3f} s = ×{t_py1 / t_rust:.3f} the Rust replay")

    ts = np.linspace(0.0, rec.duration * 0.999, 20)
    worst = 0.0
    for t in ts:
        dt, _ = best(lambda: rec.at(float(t)), n=2)
        worst = max(worst, dt)
    print(f"at(t): slowest of 20 instants {1e3 * worst:.1f} ms (goal ≤ 50 ms)")

    t_raw, c = best(lambda: rec.collisions(rebuild=False))
    n = len(c["time"])
    t_reb, _ = best(lambda: rec.collisions(rebuild=True), n=1)
    print(f"collisions: {n} in {t_raw:.3f} s raw = {n / t_raw / 1e6:.1f} M/s (goal ≥ 30); "
          f"rebuilt {t_reb:.3f} s = {n / t_reb / 1e6:.1f} M/s")


if __name__ == "__main__":
    sys.exit(main())
