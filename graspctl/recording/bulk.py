"""The recorder's whole-array feeds (``biotac_arrays``, ``fsr_arrays``, ``arm_arrays``): N
messages of one channel given as columns by a caller that has them so (tools, synthetic
logs), encoded at the next chunk like the per-tick feeds' objects.

A mixin of :class:`~graspctl.recording.writer.TrialRecorder` (split out of writer.py for its
size): it touches only the recorder's pending chunk and its boundary check.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from graspctl.recording import schemas as S
from graspctl.recording.encoders import Pending


class BulkFeeds:
    """The whole-array feeds; the recorder's state they use is declared here."""

    _p: Pending
    _bulk_pending: dict[str, int]
    _bulk_last: int
    _pending: int
    _flush_at: int
    _max_pending: int

    def _boundary(self, stamp_ns: int) -> None:
        raise NotImplementedError  # the recorder's

    def biotac_arrays(
        self,
        finger: str,
        stamp_ns: np.ndarray,
        pdc: np.ndarray,
        tdc: np.ndarray,
        tac: np.ndarray,
        electrodes: np.ndarray,
        pac: np.ndarray,
        pac_start_ns: np.ndarray,
        pac_rate_hz: float | np.ndarray,
    ) -> None:
        """N frames of one finger: electrodes (N, E), pac (N, P) with a fixed P."""
        n = int(np.asarray(stamp_ns).shape[0])
        if n == 0:
            return
        cols = {
            "stamp": np.asarray(stamp_ns, np.int64),
            "pdc": np.asarray(pdc),
            "tdc": np.asarray(tdc),
            "tac": np.asarray(tac),
            "electrodes": np.asarray(electrodes).reshape(n, -1),
            "pac": np.asarray(pac).reshape(n, -1),
            "pac_start": np.asarray(pac_start_ns, np.int64),
            "rate": np.broadcast_to(np.asarray(pac_rate_hz, np.float64), (n,)),
        }
        self._p.bulk.append(("biotac", finger, cols))
        self._bulk_count(S.biotac_topic(finger), n, int(cols["stamp"].max()))

    def fsr_arrays(
        self,
        stamp_ns: np.ndarray,
        fingers: Sequence[str],
        counts: np.ndarray,
        force_n: np.ndarray | None,
    ) -> None:
        """N FSR readings: counts (N, F), force_n (N, F) or None, pads named by ``fingers``."""
        st = np.asarray(stamp_ns, np.int64)
        if st.shape[0] == 0:
            return
        self._p.bulk.append(("fsr", tuple(fingers), (st, np.asarray(counts), force_n)))
        self._bulk_count(S.TOPIC_FSR, st.shape[0], int(st.max()))

    def arm_arrays(
        self, stamp_ns: np.ndarray, height_m: np.ndarray, velocity_mps: np.ndarray
    ) -> None:
        st = np.asarray(stamp_ns, np.int64)
        if st.shape[0] == 0:
            return
        self._p.bulk.append(("arm", None, (st, np.asarray(height_m), np.asarray(velocity_mps))))
        self._bulk_count(S.TOPIC_ARM_STATE, st.shape[0], int(st.max()))

    def _bulk_count(self, topic: str, n: int, last: int) -> None:
        self._bulk_pending[topic] = self._bulk_pending.get(topic, 0) + n
        self._bulk_last = max(self._bulk_last, last)
        self._pending += n
        if last >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(last)
