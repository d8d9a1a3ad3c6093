"""Trial logs: one MCAP file per trial (writer), read back in bulk (reader), crash recovery.

- :class:`~graspctl.recording.writer.TrialRecorder` / :class:`~graspctl.recording.writer.
  NullRecorder`: what the trial loop feeds;
- :func:`~graspctl.recording.reader.open_log`: metadata, attachments, events, numpy series;
- :func:`~graspctl.recording.recover.recover`: a truncated log -> a valid one.

Topics and schemas: :mod:`graspctl.recording.schemas`.
"""

from graspctl.recording.reader import GraspctlLog, open_log
from graspctl.recording.writer import NullRecorder, TrialRecorder

__all__ = ["GraspctlLog", "NullRecorder", "TrialRecorder", "open_log"]
