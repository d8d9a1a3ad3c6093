"""Trial logs: one MCAP file per trial, read back in bulk, crash recovery.

Rooms (docs/log-format.md describes the bytes):

- :mod:`~graspctl.recording.api`: the :class:`Recorder` protocol the trial loop feeds and
  :class:`NullRecorder` (no mcap, zstandard or numpy import);
- :mod:`~graspctl.recording.writer`: :class:`TrialRecorder` (buffering, chunk timing, worker
  thread) over :mod:`~graspctl.recording.encoders` (batch CDR/JSON encoders, pure) and
  :mod:`~graspctl.recording.container` (the MCAP records, chunk index, CRCs, scanning);
- :mod:`~graspctl.recording.reader`: :func:`open_log`, :class:`GraspctlLog` and its typed
  series (:mod:`~graspctl.recording.series`);
- :mod:`~graspctl.recording.recover`: a truncated or damaged log -> a valid one;
- :mod:`~graspctl.recording.schemas` (topics and message definitions),
  :mod:`~graspctl.recording.cdr` (the codec), :mod:`~graspctl.recording.synth` (synthetic trials).

The names below load their module on first use, so ``from graspctl.recording import
NullRecorder`` stays as light as :mod:`~graspctl.recording.api`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from graspctl.recording.api import NullRecorder, Recorder

if TYPE_CHECKING:
    from graspctl.recording.reader import GraspctlLog, open_log
    from graspctl.recording.writer import TrialRecorder

__all__ = ["GraspctlLog", "NullRecorder", "Recorder", "TrialRecorder", "open_log"]

_LAZY = {
    "GraspctlLog": "graspctl.recording.reader",
    "open_log": "graspctl.recording.reader",
    "TrialRecorder": "graspctl.recording.writer",
}


def __getattr__(name: str) -> Any:
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'graspctl.recording' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(mod), name)
