"""The exceptions vibrobox raises. Each carries the command line's message.

``VibroboxError`` is the base of them all; each is also the built-in exception a Python user
would catch for that kind of fault:

- :class:`SceneError` (a ``ValueError``): a scene key out of its range, named with the range;
- :class:`RecordingError` (an ``OSError``): a file that cannot be read, or a damaged one,
  read up to the damage (``offset`` is the byte, ``lost`` the simulated span lost, in s);
  :class:`RecordingNotFoundError` (also a ``FileNotFoundError``) for a missing file;
- :class:`AnalysisError` (a ``ValueError``): an analysis option out of range, or nothing to
  analyse;
- :class:`SimulationError` (a ``RuntimeError``): a run that failed (an inelastic collapse the
  guard did not prevent, say).
"""

from __future__ import annotations

from typing import Optional, Tuple


class VibroboxError(Exception):
    """Base class of every vibrobox exception."""


class SceneError(VibroboxError, ValueError):
    """A scene that does not validate: the message names the key and its valid range."""


class RecordingError(VibroboxError, OSError):
    """A recording that cannot be read as asked (missing, damaged, not a recording).

    Attributes: ``filename`` (the file), ``offset`` (the byte where damage starts, or None)
    and ``lost`` (the simulated span ``(t0, t1)`` whose messages were lost, ``t1`` being
    ``inf`` when nothing after the damage could be read; None when the file does not say).
    """

    filename: Optional[str]
    #: None unless the error is damage (the native layer sets them then).
    offset: Optional[int] = None
    lost: Optional[Tuple[float, float]] = None

    def __str__(self) -> str:  # OSError's own str() would reformat a one-argument message
        return str(self.args[0]) if self.args else ""


class RecordingNotFoundError(RecordingError, FileNotFoundError):
    """A recording that does not exist (also a ``FileNotFoundError``)."""


class AnalysisError(VibroboxError, ValueError):
    """An analysis that cannot be made: an option out of range, or nothing to analyse."""


class SimulationError(VibroboxError, RuntimeError):
    """A run that failed (the message is the command line's)."""


class VibroboxWarning(UserWarning):
    """Something the caller should know, such as damage analysed around."""
