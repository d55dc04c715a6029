"""Recordings as Python objects: lazy frames (numpy), tables, exact states at any instant.

The shape follows ``gsd.hoomd.open``: a recording is a list-like of frames (``len``,
``rec[k]``, slices, iteration), every frame holding numpy arrays. The list semantics live
here; every number comes from the Rust library (``vibrobox._vibrobox``), which rebuilds each
sample exactly as the engine emitted it.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass
from typing import Any, Dict, Iterator, Optional, Tuple, Union

import numpy as np

from . import _vibrobox
from ._errors import VibroboxWarning

PathLike = Union[str, "os.PathLike[str]"]

#: Collision kinds (the ``kind`` column of :meth:`Recording.collisions`).
KIND_DISK, KIND_LID, KIND_PISTON = 0, 1, 2
#: The partner id ``j`` of a wall collision.
WALL = 0xFFFFFFFF

_STATS_ORDER = (
    "cycle",
    "time",
    "pressure_lid",
    "pressure_piston",
    "rate_lid",
    "rate_piston",
    "disk_collisions",
    "kinetic_energy",
    "energy_injected",
    "energy_dissipated",
)


@dataclass(frozen=True)
class Box:
    """The simulation box, in the recording's coordinates (metres).

    ``x`` runs over ``[0, width)`` and is periodic. For a vibrated box, ``y`` is measured from
    the piston's highest position: the piston moves in ``[-amplitude, 0]`` and the lid is at
    ``y = lid``, so disks live in ``[y_low, y_high] = [-amplitude, lid]``. For a periodic box
    ``y`` runs over ``[0, height)``, periodic too.
    """

    width: float
    y_low: float
    y_high: float
    periodic_y: bool
    lid: Optional[float] = None
    amplitude: Optional[float] = None

    @property
    def height(self) -> float:
        """Extent in y (m): ``lid + amplitude`` for a vibrated box, the period for a periodic one."""
        return self.y_high - self.y_low

    @property
    def hoomd_box(self) -> np.ndarray:
        """``[Lx, Ly, Lz, xy, xz, yz]`` with ``Lz = 0``: a 2-D box as HOOMD, GSD and freud take it.

        Such a box is centred on the origin (use :meth:`Frame.centered` for positions in it) and
        periodic in every direction, as HOOMD boxes are. A vibrated box is not periodic in y, so
        its ``Ly`` is twice the span from the piston's lowest position to the lid: a disk at the
        lid is then as far from the image of one at the piston as the span itself, and no
        analysis with a cut-off below :attr:`height` sees through the walls.
        """
        ly = self.height if self.periodic_y else 2.0 * self.height
        return np.array([self.width, ly, 0.0, 0.0, 0.0, 0.0])

    @property
    def center(self) -> np.ndarray:
        """The box's centre in the recording's coordinates (subtract it to centre positions)."""
        return np.array([0.5 * self.width, 0.5 * (self.y_low + self.y_high)])

    def freud(self) -> Any:
        """A ``freud.box.Box`` (2-D; periodic in x, and in y only for a periodic box)."""
        import freud  # optional

        b = freud.box.Box(Lx=self.width, Ly=self.height, is2D=True)
        b.periodic_y = self.periodic_y
        return b


class Frame:
    """Every disk at one instant, bit for bit the numbers of ``vibrobox state --at t``.

    Attributes: ``t`` (s); ``sample``, the sample index (``t = sample · Δt``), or None for an
    arbitrary instant (:meth:`Recording.at`); ``position`` and ``velocity``, read-only
    ``(N, 2)`` float64 arrays (m, m/s), positions wrapped into the box; ``phase``, the drive's
    phase in ``[0, 1)`` (0: the piston at its lowest), ``piston_position`` and
    ``piston_velocity``, its state (all three None for a periodic box); ``box``; ``diameter``
    and ``mass``; ``from_snapshot``, the time of the stored snapshot the state was rebuilt from.
    """

    __slots__ = (
        "t",
        "sample",
        "position",
        "velocity",
        "box",
        "phase",
        "piston_position",
        "piston_velocity",
        "from_snapshot",
        "diameter",
        "mass",
    )

    t: float
    sample: Optional[int]
    position: np.ndarray
    velocity: np.ndarray
    box: Box
    phase: Optional[float]
    piston_position: Optional[float]
    piston_velocity: Optional[float]
    from_snapshot: float
    diameter: float
    mass: float

    def __init__(
        self,
        t: float,
        sample: Optional[int],
        position: np.ndarray,
        velocity: np.ndarray,
        box: Box,
        phase: Optional[float] = None,
        piston_position: Optional[float] = None,
        piston_velocity: Optional[float] = None,
        from_snapshot: float = float("nan"),
        diameter: float = float("nan"),
        mass: float = float("nan"),
    ):
        self.t = t
        self.sample = sample
        self.position = position
        self.velocity = velocity
        self.box = box
        self.phase = phase
        self.piston_position = piston_position
        self.piston_velocity = piston_velocity
        self.from_snapshot = from_snapshot
        self.diameter = diameter
        self.mass = mass

    def __repr__(self) -> str:
        where = f"sample {self.sample}, " if self.sample is not None else ""
        phase = f", phase {self.phase:.4f}" if self.phase is not None else ""
        return f"<vibrobox.Frame {where}t = {self.t!r} s{phase}, N = {self.n}>"

    @property
    def n(self) -> int:
        return int(self.position.shape[0])

    def centered(self) -> np.ndarray:
        """Positions as ``(N, 3)`` float64 in the centred box :attr:`Box.hoomd_box` (z = 0)."""
        p = np.zeros((self.n, 3))
        p[:, :2] = self.position - self.box.center
        return p

    @property
    def system(self) -> Tuple[Any, np.ndarray]:
        """``(box, points)`` as freud's analyses take a system: ``rdf.compute(frame.system)``.

        The box is :meth:`Box.freud` (2-D, periodic in x, and in y only for a periodic box:
        through a periodic y a disk at the lid would touch one at the piston's lowest point),
        the points :meth:`centered`. Needs freud.
        """
        return (self.box.freud(), self.centered())

    def kinetic_energy(self) -> float:
        """Total kinetic energy ½ m Σ|v|² (J)."""
        return 0.5 * self.mass * float(np.sum(self.velocity * self.velocity))


class FrameView:
    """A lazy slice of a recording's frames. Iterating replays forward once, from the keyframe
    before the first frame; slicing again gives another view. Only non-negative steps."""

    def __init__(self, rec: "Recording", positions: range):
        self._rec = rec
        self._pos = positions

    def __len__(self) -> int:
        return len(self._pos)

    def __getitem__(self, key: Union[int, slice]) -> Union[Frame, "FrameView"]:
        if isinstance(key, slice):
            sub = self._pos[key]
            if sub.step < 0:
                raise ValueError("frames are replayed forward: a slice step must be positive")
            return FrameView(self._rec, sub)
        return self._rec[self._pos[_index(key, len(self._pos))]]

    def __iter__(self) -> Iterator[Frame]:
        return self._rec._iter_positions(self._pos)

    def __repr__(self) -> str:
        return f"<vibrobox frames {self._pos.start}:{self._pos.stop}:{self._pos.step} of {self._rec.path}>"


def _index(key: Any, n: int) -> int:
    if not isinstance(key, (int, np.integer)) or isinstance(key, bool):
        raise TypeError(f"frame indices must be integers or slices, not {type(key).__name__}")
    k = int(key)
    if k < 0:
        k += n
    if not 0 <= k < n:
        raise IndexError(f"frame index {int(key)} out of range for a recording of {n} frames")
    return k


class Recording:
    """A vibrobox recording (``.mcap``), opened with :func:`vibrobox.open`.

    A list-like of frames: ``len(rec)`` samples (every sample the run emitted for a full
    recording; the stored snapshots for ``--record snapshots``), ``rec[k]``, ``rec[a:b:c]``
    (lazy), iteration; :meth:`at` any instant; :meth:`stats` and :meth:`collisions` tables.
    Use it as a context manager or not: it holds no open file between calls.
    """

    def __init__(self, path: PathLike, *, jobs: Optional[int] = None, _stacklevel: int = 2):
        self.path = os.fspath(path)
        if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
            raise ValueError(f"jobs must be a positive integer or None (every core), not {jobs!r}")
        #: Threads that replay frames, a keyframe span each at a time (None: every core).
        #: The frames are the same, bit for bit, for any value.
        self.jobs: Optional[int] = jobs
        self._native = _vibrobox.Recording(self.path)
        #: Provenance: the ``/run`` message (program version, git revision, seed, format...).
        self.run: Dict[str, Any] = json.loads(self._native.run_json)
        #: The resolved scene, every value explicit in canonical form (count, lid_height,
        #: frequency, time), as a dict (the scene file's tables).
        self.scene: Dict[str, Any] = json.loads(self._native.scene_json)
        #: The recorded scene as TOML in the keys it was written with (layers, velocity, gap,
        #: cycles): written to a file, it runs under ``set=`` exactly as the original did.
        self.scene_toml: str = str(self.run.get("scene_toml", ""))
        r = self.run
        self.n: int = int(r["count"])
        self.diameter: float = float(r["diameter"])
        self.mass: float = float(r["mass"])
        self.sample_interval: float = float(r["sample_interval"])
        self.seed: int = int(r["seed"])
        if r.get("lid") is not None:
            a = float(r["amplitude"])
            self.box = Box(float(r["width"]), -a, float(r["lid"]), False, float(r["lid"]), a)
            self.frequency: Optional[float] = float(r["frequency"])
        else:
            self.box = Box(float(r["width"]), 0.0, float(r["periodic_height"]), True)
            self.frequency = None
        #: True when the final snapshot is there; False for a file cut short.
        self.complete: bool = self._native.complete
        #: The last instant the recording covers (s).
        self.duration: float = self._native.end
        self.snapshots_only: bool = self._native.snapshots_only
        step = max(1, int(r.get("snapshot_every", 1))) if self.snapshots_only else 1
        #: Sample index of each frame (``rec[k]`` is sample ``samples[k]``).
        self.samples = range(0, int(self._native.samples), step)
        if self._native.damage is not None:
            warnings.warn(
                f"{self._native.damage}; the frames are those of the intact part",
                VibroboxWarning,
                stacklevel=_stacklevel,
            )

    # -- context manager (nothing to close: every call opens the file itself) ---------------
    def __enter__(self) -> "Recording":
        return self

    def __exit__(self, *exc: Any) -> None:
        return None

    def close(self) -> None:
        """Nothing to release (present for symmetry with gsd's files)."""

    # -- frames -------------------------------------------------------------------------------
    @property
    def sample_times(self) -> np.ndarray:
        """The instant of every frame (s): ``sample · Δt``, as the engine computed it."""
        return np.array(self.samples, dtype=np.float64) * self.sample_interval

    @property
    def drive_speed(self) -> Optional[float]:
        """The drive's top speed V = 4 A f (m/s), or None for a periodic box."""
        if self.frequency is None or self.box.amplitude is None:
            return None
        return 4.0 * self.box.amplitude * self.frequency

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, key: Union[int, slice]) -> Union[Frame, FrameView]:
        if isinstance(key, slice):
            pos = range(len(self))[key]
            if pos.step < 0:
                raise ValueError("frames are replayed forward: a slice step must be positive")
            return FrameView(self, pos)
        k = _index(key, len(self))
        return next(self._iter_positions(range(k, k + 1)))

    def __iter__(self) -> Iterator[Frame]:
        return self._iter_positions(range(len(self)))

    def _iter_positions(self, pos: range) -> Iterator[Frame]:
        if len(pos) == 0:
            return iter(())
        indices = [self.samples[p] for p in pos]
        return (self._frame(d) for d in self._native.frames(indices, self.jobs))

    def _frame(self, r: Tuple[Any, ...]) -> Frame:
        sample, t, pos, vel, py, pv, phase, frm = r
        pos.flags.writeable = False
        vel.flags.writeable = False
        return Frame(t, sample, pos, vel, self.box, phase, py, pv, frm, self.diameter, self.mass)

    def at(self, t: float) -> Frame:
        """The exact state at any instant ``t`` (s) the recording covers: from the keyframe
        before ``t``, the collisions after it, then ballistic flight to ``t``. A recording of
        snapshots alone cannot say (``ValueError``): use ``rec[k]`` for its stored samples."""
        return self._frame(self._native.at(float(t)))

    # -- tables -------------------------------------------------------------------------------
    def stats(self, as_frame: bool = False) -> Any:
        """The per-cycle records (``/stats``: one a drive cycle) as a dict of numpy columns,
        or with ``as_frame=True`` a pandas DataFrame (pandas is optional: only this needs it).

        Integer columns (``cycle``, ``disk_collisions``) are int64. A damaged file gives the
        records before the damage, with a :class:`VibroboxWarning`.
        """
        cols, damage = self._native.stats()
        if damage is not None:
            warnings.warn(f"{damage}; the records before it", VibroboxWarning, stacklevel=2)
        # The columns in the order of schemas/stats.md (the native layer's map is sorted).
        order = [k for k in _STATS_ORDER if k in cols] + sorted(k for k in cols if k not in _STATS_ORDER)
        out: Dict[str, np.ndarray] = {}
        for k, v in ((k, cols[k]) for k in order):
            out[k] = v.astype(np.int64) if k in ("cycle", "disk_collisions") else v
        if as_frame:
            import pandas as pd

            return pd.DataFrame(out)
        return out

    def iter_collisions(
        self,
        t0: Optional[float] = None,
        t1: Optional[float] = None,
        *,
        batch: int = 1 << 20,
        rebuild: bool = True,
    ) -> Iterator[Dict[str, np.ndarray]]:
        """The collisions with ``t0 ≤ time < t1`` in batches of about ``batch``: dicts of numpy
        columns ``index, time, kind, i, j, guarded`` and, with ``rebuild`` (the default),
        ``impact_speed`` and ``restitution``, recomputed exactly by the replay. Without
        ``rebuild`` only what the file stores is decoded (several times faster).

        ``kind`` is 0 disk–disk, 1 lid, 2 piston; ``j`` is ``WALL`` for a wall. A damaged file
        gives the collisions before the damage, then a :class:`VibroboxWarning`.
        """
        a = 0.0 if t0 is None else float(t0)
        b = math.inf if t1 is None else float(t1)
        native = self._native.collisions(a, b, int(batch), bool(rebuild))
        yield from native
        if native.damage is not None:
            warnings.warn(
                f"{native.damage}; the collisions before it", VibroboxWarning, stacklevel=2
            )

    def collisions(
        self,
        t0: Optional[float] = None,
        t1: Optional[float] = None,
        *,
        rebuild: bool = True,
        as_frame: bool = False,
    ) -> Any:
        """Every collision with ``t0 ≤ time < t1`` as one dict of numpy columns (see
        :meth:`iter_collisions`; use that for files too large for memory), or a pandas
        DataFrame with ``as_frame``."""
        # One native batch: the columns are built once, with no concatenation here.
        parts = list(self.iter_collisions(t0, t1, rebuild=rebuild, batch=1 << 62))
        names = ["index", "time", "kind", "i", "j", "guarded"]
        if rebuild:
            names += ["impact_speed", "restitution"]
        dtypes = {
            "index": np.uint64,
            "time": np.float64,
            "kind": np.uint8,
            "i": np.uint32,
            "j": np.uint32,
            "guarded": np.bool_,
            "impact_speed": np.float64,
            "restitution": np.float64,
        }
        if len(parts) == 1:
            out = {k: parts[0][k] for k in names}
        elif parts:
            out = {k: np.concatenate([p[k] for p in parts]) for k in names}
        else:
            out = {k: np.empty(0, dtype=dtypes[k]) for k in names}
        if as_frame:
            import pandas as pd

            return pd.DataFrame(out)
        return out

    # -- checks and analysis ------------------------------------------------------------------
    def check(self) -> Dict[str, Any]:
        """What ``vibrobox inspect`` checks: every collision rebuilt, every stored snapshot
        compared bit for bit (split at the keyframes over every core for a complete format-2
        file, one replay otherwise). Returns the counts (``replay``) and collisions by kind
        (``kinds``), as ``inspect --json`` names them; ``ok`` is True when the file is complete,
        undamaged and every snapshot matched."""
        r = json.loads(self._native.check())
        r["kinds"] = r.pop("tally")
        rep = r["replay"]
        r["ok"] = bool(rep["complete"] and rep["damage"] is None and not rep["mismatches"])
        return r

    def verify(self) -> Dict[str, Any]:
        """What ``vibrobox verify`` proves: the recorded scene and seed are run again with
        this build (recorded with the file's own settings to a temporary file, then removed)
        and every collision, snapshot and ``/stats`` record is compared in order, f64 bit for
        bit. Returns ``verify --json``'s keys: ``verified`` (True when every message is
        equal), ``difference`` (the first: ``message``, ``collision``, ``time``, ``what``),
        ``collisions``, ``snapshots``, ``stats``, ``end``, ``stopped_early`` (a Ctrl-C'd run,
        run again to the same event), ``cut`` (no end-of-run snapshot: compared as far as it
        goes), ``notes``, ``run_notes``, ``file_program`` and ``this_program``. Costs one
        simulation of the run; Ctrl-C stops it (KeyboardInterrupt)."""
        return json.loads(self._native.verify())

    def analyze(self, **options: Any) -> Dict[str, Any]:
        """:func:`vibrobox.analyze` of this recording."""
        from ._api import analyze

        return analyze(self, **options)

    def to_gsd(self, path: PathLike, every: int = 1) -> int:
        """Write every ``every``-th frame to a GSD file (HOOMD schema, 2-D) that OVITO, freud
        and MDAnalysis read. Returns the number of frames written. Needs the ``gsd`` package.

        Positions are centred in the box :attr:`Box.hoomd_box` (GSD stores float32); each
        frame's log holds the exact time, phase and piston state
        (``log/vibrobox/t``, ``.../phase``, ``.../piston_position``, ``.../piston_velocity``).
        """
        from ._gsd import write_gsd

        return write_gsd(self, path, every)

    def __repr__(self) -> str:
        kind = "vibrated" if not self.box.periodic_y else "periodic"
        return (
            f"<vibrobox.Recording {self.path!r}: {kind} box, N = {self.n}, "
            f"{len(self)} frames over {self.duration:.6g} s{'' if self.complete else ', cut short'}>"
        )


def open(path: PathLike, *, jobs: Optional[int] = None) -> Recording:  # noqa: A001 - gsd.hoomd.open
    """Open a recording. ``jobs`` is the number of threads that replay frames when they are
    iterated (None: every core; the frames are the same for any value). Raises :class:`vibrobox.RecordingError` (an ``OSError``) for a file
    that is missing (:class:`vibrobox.RecordingNotFoundError`, also a ``FileNotFoundError``)
    or not a recording. A file cut short opens with a warning and gives the frames of its
    intact part; damage inside a file is found when a read reaches it (or by
    :meth:`Recording.check`)."""
    return Recording(path, jobs=jobs, _stacklevel=3)

