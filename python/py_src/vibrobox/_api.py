"""Running and analysing: ``vibrobox.simulate``, ``vibrobox.analyze``, ``vibrobox.scene``."""

from __future__ import annotations

import json
import os
import warnings
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _vibrobox
from ._errors import VibroboxWarning
from ._recording import PathLike, Recording

SceneLike = Union[None, str, "os.PathLike[str]", Mapping[str, Any]]


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    raise TypeError(f"set: a value must be a number, a bool or a string, not {type(v).__name__}")


def _sets(set: Union[None, Mapping[str, Any], Sequence[str]]) -> list:
    if set is None:
        return []
    if isinstance(set, Mapping):
        return [f"{k}={_toml_value(v)}" for k, v in set.items()]
    return [str(s) for s in set]


def _scene_args(scene: SceneLike) -> Tuple[Optional[str], Optional[str]]:
    """(path, TOML text) for the native layer."""
    if scene is None:
        return None, None
    if isinstance(scene, Mapping):
        return None, _vibrobox.scene_toml_from_json(json.dumps(scene))
    return os.fspath(scene), None


def scene(
    scene: SceneLike = None,
    set: Union[None, Mapping[str, Any], Sequence[str]] = None,
    *,
    cycles: Optional[float] = None,
    time: Optional[float] = None,
    skip_cycles: Optional[float] = None,
    seed: Optional[int] = None,
) -> Dict[str, Any]:
    """The resolved scene, as ``vibrobox scene`` writes it (every default filled in), as a dict.

    ``scene`` is None (the built-in paper scene), a path to a scene file (TOML) or a dict of
    the file's tables (``{"drive": {"velocity": 2.5}, ...}``); ``set`` overrides keys as
    ``--set`` does (``{"drive.velocity": 2.5}`` or ``["drive.velocity=2.5"]``). Raises
    :class:`vibrobox.SceneError` (a ``ValueError``) naming the key and its valid range.
    """
    path, text = _scene_args(scene)
    js, _note, _toml = _vibrobox.resolve_scene(path, text, _sets(set), cycles, time, skip_cycles, seed)
    return json.loads(js)


def simulate(
    scene: SceneLike = None,
    set: Union[None, Mapping[str, Any], Sequence[str]] = None,
    *,
    cycles: Optional[float] = None,
    time: Optional[float] = None,
    skip_cycles: Optional[float] = None,
    seed: Optional[int] = None,
    out: Optional[PathLike] = None,
    record: str = "all",
    snapshot_every: int = 0,
    per_cycle: bool = False,
    keyframe_every: Optional[int] = None,
    start: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """Run a scene and return what ``vibrobox simulate --json`` prints, as a dict.

    The arguments are the command line's: ``scene`` and ``set`` as for :func:`scene`;
    ``cycles`` or ``time`` the run's length (a run shorter than the scene's transient then
    skips half of it, as the CLI does); ``record`` is ``"all"`` (every collision),
    ``"snapshots"`` or ``"none"``; ``out`` the recording's path (default:
    ``recordings/<kind>-N<count>-<hash>-seed<seed>.mcap``, as the CLI's); ``keyframe_every``
    is ``--keyframe-every``: a keyframe after that many units of work (collisions plus N per
    sample) instead of the default rule (2^18 units, and 128·N collisions for N > 2048).
    ``start`` is ``--start``: the run starts from a given configuration, a CSV file with the
    columns ``vibrobox state --csv`` prints, or ``"RUN.mcap@T"`` (every disk of a recording at
    T s); it is checked first, and a bad one raises :class:`vibrobox.SceneError` naming the
    disk and the rule (a file that cannot be read, :class:`vibrobox.RecordingError`).

    A run shorter than the scene's transient skips half of it and says so with a
    :class:`vibrobox.VibroboxWarning`, as the CLI notes it. The GIL is released while the
    engine runs. Python's signal handlers are polled at samples and every 2^16 collisions, at
    most every 50 ms of wall time, so Ctrl-C stops the run within about that: the recording is
    finished as the command line finishes it (complete, every event up to the stop), then
    ``KeyboardInterrupt`` is raised.
    """
    if record not in ("all", "snapshots", "none"):
        raise ValueError(f'record: expected "all", "snapshots" or "none", found {record!r}')
    path, text = _scene_args(scene)
    js, note = _vibrobox.simulate(
        path,
        text,
        _sets(set),
        cycles,
        time,
        skip_cycles,
        seed,
        None if out is None else os.fspath(out),
        record,
        int(snapshot_every),
        bool(per_cycle),
        None if keyframe_every is None else int(keyframe_every),
        None if start is None else os.fspath(start),
    )
    if note:
        warnings.warn(note, VibroboxWarning, stacklevel=2)
    return json.loads(js)


def continue_run(
    recording: Union[PathLike, Recording],
    *,
    cycles: Optional[float] = None,
    time: Optional[float] = None,
    out: Optional[PathLike] = None,
    record: bool = True,
) -> Dict[str, Any]:
    """Continue a recorded run from its end checkpoint: ``vibrobox simulate --continue FILE``.

    ``cycles`` (or ``time``, in seconds) is how much longer than the recorded scene to run; a
    run stopped early with Ctrl-C first finishes, and ``cycles=0`` only finishes it. The
    continuation is recorded with the file's settings to ``out`` (default
    ``FILE-part2.mcap`` beside it); its events are those one longer run would have had, bit
    for bit, and ``vibrobox.analyze([FILE, out])`` reads the two as one run. Returns what
    ``simulate --json`` prints for the continuation's part. A file that cannot be continued
    (killed before its end, or written before checkpoints) raises
    :class:`vibrobox.RecordingError` (an ``OSError``) with the reason.
    """
    path = recording.path if isinstance(recording, Recording) else os.fspath(recording)
    js = _vibrobox.continue_run(
        path,
        None if cycles is None else float(cycles),
        None if time is None else float(time),
        None if out is None else os.fspath(out),
        bool(record),
    )
    return json.loads(js)


#: Keys of a profile whose values become numpy arrays.
_PROFILE_ARRAYS = (
    "y",
    "density",
    "density_err",
    "kinetic",
    "kinetic_err",
    "hydrodynamic",
    "hydrodynamic_err",
    "thermal",
    "thermal_err",
)


#: Keys of the report whose values become numpy arrays.
_REPORT_ARRAYS = ("phase", "kinetic_vs_phase", "kinetic_vs_phase_err", "kinetic_vs_phase_over_v")


def _arrays(d: Dict[str, Any], keys: Sequence[str]) -> Dict[str, Any]:
    for k in keys:
        if k in d and isinstance(d[k], list):
            d[k] = np.array([np.nan if x is None else x for x in d[k]], dtype=np.float64)
    return d


def analyze(
    recording: Union[PathLike, Recording, Sequence[Union[PathLike, Recording]]],
    *,
    skip_cycles: Optional[float] = None,
    phases: Sequence[float] = (0.0, 0.3, 2.0 / 3.0),
    strip: float = 2e-3,
    phase_bins: int = 50,
    jobs: int = 0,
) -> Dict[str, Any]:
    """The paper's quantities recomputed from a recording: ``vibrobox analyze --json`` as a
    dict whose profiles and phase curves are numpy arrays.

    Keys include the wall measurements (``pressure_lid``, ``rate_lid``, ... with their
    ``*_err``), ``phase`` with ``kinetic_vs_phase`` (J, averaged over cycles) and its error,
    and ``profiles``: one dict per phase with ``y`` (strip centres, m) and ``density``,
    ``kinetic``, ``hydrodynamic``, ``thermal`` per strip with their errors; ``impacts``: the
    impact-speed histograms after the transient (``edges`` in m/s, ten bins a decade, and the
    counts ``lid``, ``piston``, ``disk``, one bin below the first edge and one above the
    last; ``None`` for a snapshots-only file). Damage in the file
    is reported with a :class:`vibrobox.VibroboxWarning` and the intact part analysed.

    A list of recordings is a run and its continuations in order (:func:`continue_run`),
    analysed as one run: the report equals that of one recording of the whole run.

    ``jobs`` is the number of cores to analyse on (0: all). A recording is then cut at its
    keyframes and the parts analysed side by side; the report is the one sequential pass
    gives, bit for bit, at any ``jobs``.
    """

    def one(r: Union[PathLike, Recording]) -> str:
        return r.path if isinstance(r, Recording) else os.fspath(r)

    if isinstance(recording, (list, tuple)):
        paths = [one(r) for r in recording]
    else:
        paths = [one(recording)]
    path = paths[-1]
    js = _vibrobox.analyze(paths, skip_cycles, [float(p) for p in phases], float(strip), int(phase_bins), int(jobs))
    r = json.loads(js)
    replay = r.get("replay") or {}
    damage = replay.get("damage")
    if damage:
        warnings.warn(f"{damage}; analysed the intact part", VibroboxWarning, stacklevel=2)
    elif not replay.get("complete", True):
        warnings.warn(
            f"{path}: the recording ends without its final snapshot (cut short); analysed the "
            f"{r.get('measured_cycles', 0):.2f} cycles it holds",
            VibroboxWarning,
            stacklevel=2,
        )
    _arrays(r, _REPORT_ARRAYS)
    impacts = r.get("impacts")
    if impacts:
        impacts["edges"] = np.array(impacts["edges"], dtype=np.float64)
        for k in ("lid", "piston", "disk"):
            impacts[k] = np.array(impacts[k], dtype=np.int64)
    for p in r.get("profiles", []):
        _arrays(p, _PROFILE_ARRAYS)
    return r
