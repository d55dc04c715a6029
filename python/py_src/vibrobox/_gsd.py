"""GSD output (HOOMD schema) through the ``gsd`` package, for OVITO, freud and MDAnalysis."""

from __future__ import annotations

import os

import numpy as np


def write_gsd(rec, path, every: int = 1) -> int:
    try:
        import gsd.hoomd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_gsd needs the gsd package: pip install gsd") from e
    if int(every) < 1:
        raise ValueError(f"every: expected a whole number ≥ 1, found {every}")
    n = 0
    diameter = np.full(rec.n, rec.diameter, dtype=np.float32)
    mass = np.full(rec.n, rec.mass, dtype=np.float32)
    with gsd.hoomd.open(os.fspath(path), mode="w") as f:
        for frame in rec[:: int(every)]:
            g = gsd.hoomd.Frame()
            g.configuration.step = int(frame.sample if frame.sample is not None else n)
            g.configuration.dimensions = 2
            g.configuration.box = [float(x) for x in rec.box.hoomd_box]
            g.particles.N = rec.n
            g.particles.types = ["disk"]
            g.particles.typeid = np.zeros(rec.n, dtype=np.uint32)
            g.particles.position = frame.centered().astype(np.float32)
            v = np.zeros((rec.n, 3), dtype=np.float32)
            v[:, :2] = frame.velocity
            g.particles.velocity = v
            g.particles.diameter = diameter
            g.particles.mass = mass
            g.log["vibrobox/t"] = np.array([frame.t], dtype=np.float64)
            g.log["vibrobox/periodic_y"] = np.array([rec.box.periodic_y], dtype=np.uint8)
            if frame.phase is not None:
                g.log["vibrobox/phase"] = np.array([frame.phase], dtype=np.float64)
                g.log["vibrobox/piston_position"] = np.array([frame.piston_position], dtype=np.float64)
                g.log["vibrobox/piston_velocity"] = np.array([frame.piston_velocity], dtype=np.float64)
            f.append(g)
            n += 1
    return n
