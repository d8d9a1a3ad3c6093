"""Session-wide test settings.

Calibration lives in the user's data directory (graspctl.paths); tests must never read or write
the real one, so the whole run (and every subprocess it starts) gets its own.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

_DATA_DIR = Path(tempfile.mkdtemp(prefix="graspctl-test-data-"))
os.environ["GRASPCTL_DATA_DIR"] = str(_DATA_DIR)
