"""vibrobox: event-driven simulation of vibrated granular gases, from Python.

Open a recording made by ``vibrobox simulate`` (or :func:`simulate`) and read it as numpy::

    import vibrobox
    rec = vibrobox.open("run.mcap")
    len(rec), rec.n, rec.box            # frames, disks, the box
    f = rec[100]                        # a frame: f.t, f.phase, f.position (N, 2), f.velocity
    for f in rec[::20]: ...             # lazy slices replay forward once
    s = rec.at(1.2345)                  # the exact state at any instant
    rec.stats(as_frame=True)            # per-cycle records as a pandas DataFrame
    rec.collisions(0.0, 1.0)            # time, kind, i, j, impact_speed, restitution, guarded
    rec.to_gsd("run.gsd", every=10)     # for OVITO, freud, MDAnalysis

    vibrobox.simulate(set={"drive.velocity": 2.5}, cycles=50, out="v25.mcap")
    vibrobox.analyze("v25.mcap")        # what `vibrobox analyze --json` prints

Every number comes from the Rust library, which rebuilds each state exactly as the engine
computed it: frames equal ``vibrobox state --at t`` bit for bit. See ``docs/python.md``.
"""

from ._errors import (
    AnalysisError,
    RecordingError,
    RecordingNotFoundError,
    SceneError,
    SimulationError,
    VibroboxError,
    VibroboxWarning,
)
from ._recording import KIND_DISK, KIND_LID, KIND_PISTON, WALL, Box, Frame, FrameView, Recording, open
from ._api import analyze, continue_run, scene, simulate
from . import _vibrobox

__version__ = _vibrobox.library_version()

__all__ = [
    "open",
    "Recording",
    "Frame",
    "FrameView",
    "Box",
    "simulate",
    "continue_run",
    "analyze",
    "scene",
    "VibroboxError",
    "SceneError",
    "RecordingError",
    "RecordingNotFoundError",
    "AnalysisError",
    "SimulationError",
    "VibroboxWarning",
    "KIND_DISK",
    "KIND_LID",
    "KIND_PISTON",
    "WALL",
]
