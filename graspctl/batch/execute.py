"""One trial of a batch, run in whichever process gets it (this one, a worker, a Ray node).

A :class:`TrialJob` carries everything the trial needs and nothing that cannot be pickled: the
spec, the (possibly overridden) rig profile, and the FSR calibration file's bytes, so a worker on
another machine runs with exactly the calibration this machine would (the simulated pads'
fit made once here, not remade per node). :func:`execute_trial` returns the result line.
"""

from __future__ import annotations

import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from graspctl.batch.plan import TrialSpec
from graspctl.profiles import RigProfile

INTERRUPTED = "interrupted"
"""TrialResult.reason of a trial stopped by Ctrl-C/SIGTERM: not a result, the trial reruns."""


@dataclass(frozen=True)
class TrialJob:
    spec: TrialSpec
    rig_profile: RigProfile
    calibration_yaml: bytes
    """The ``fsr.yaml`` to use (see :func:`calibration_file`)."""
    log_path: Path | None
    """Where the log is written (in the executing process's file system); None: no log."""
    score_slip: bool = True
    """Score the slip detector on the log against the simulator's truth (needs a log)."""


def calibration_file(profile: RigProfile, calibration_dir: Path | None) -> Path:
    """The FSR calibration a trial on ``profile`` would use, made now if missing.

    Done once before a batch starts, so parallel workers do not each run the simulated press.
    """
    from graspctl.paths import calibration_dir as default_dir
    from graspctl.rig.factory import fsr_calibration_path

    return fsr_calibration_path(profile, default_dir(profile.name, calibration_dir))


def slip_metrics(log_path: Path) -> dict[str, Any]:
    """Recall, false alarms and lead time of the trial's recorded slip events, against truth."""
    from graspctl.analysis.analyze import AnalyzeOptions, analyze_log
    from graspctl.errors import GraspctlError

    try:
        a = analyze_log(log_path, AnalyzeOptions(replay=False, score=True))
    except GraspctlError as e:
        return {"error": str(e)}
    if a.score is None:
        return {"error": "the log has no simulator truth to score against"}
    s = a.score
    return {
        "episodes": len(s.episodes),
        "detected": s.detected,
        "detections": s.detections,
        "false_alarms": s.false_alarms,
        "alarms_on_minor_slips": s.alarms_on_minor_slips,
        "stable_holds": s.stable_holds,
        "false_alarms_in_stable_holds": s.false_alarms_in_stable_holds,
        "drop": s.drop_ns is not None,
        "lead_time_s": s.lead_time_s,
    }


def execute_trial(job: TrialJob, stop: threading.Event) -> dict[str, Any]:
    """Run ``job``'s trial to its end (or until ``stop``); its result line (without ``log``)."""
    from graspctl.session import TrialSetup, open_trial

    spec = job.spec
    with tempfile.TemporaryDirectory(prefix="graspctl-cal-") as cal:
        # The calibration as a folder's fsr.yaml: made on the simulated press for this rig and
        # pad seed, so the simulator backend takes it as it is.
        (Path(cal) / "fsr.yaml").write_bytes(job.calibration_yaml)
        setup = TrialSetup(
            rig_name=spec.rig_name,
            rig_profile=job.rig_profile,
            object_name=spec.object_name,
            seed=spec.seed,
            log_path=job.log_path,
            calibration_dir=Path(cal),
            max_duration_s=spec.max_duration_s,
            approach=spec.approach,
            grip=spec.grip,
        )
        with open_trial(setup) as trial:
            res = trial.run(stop=stop)
            approach, grip = trial.approach, trial.grip
    row: dict[str, Any] = {
        "rig": spec.rig_name,
        "object": spec.object_name,
        "seed": spec.seed,
        "approach": approach,
        "approach_option": spec.approach,
        "grip": grip,
        "grip_option": spec.grip,
        "set": dict(spec.setting),
        "max_duration_s": spec.max_duration_s,
    } | res.summary()
    if job.log_path is not None and job.score_slip and res.reason != INTERRUPTED:
        row["slip"] = slip_metrics(job.log_path)
    return row


__all__ = ["INTERRUPTED", "TrialJob", "calibration_file", "execute_trial", "slip_metrics"]
