"""Composition root for a trial: profiles -> rig, calibration, controller, recorder -> run.

The CLI (and batch runs, benchmarks, tests) describe a trial with a :class:`TrialSetup`;
:func:`open_trial` builds and connects everything, and closes the rig and the log on the way out
whatever happens. The rig comes from :mod:`graspctl.rig.factory` (or an injected ``rig_factory``,
e.g. the fake rig in tests); what is shown while the trial runs is the caller's business (the CLI
passes its dashboard to :meth:`OpenTrial.run`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import graspctl
from graspctl.calibration.procedure import PadProgress
from graspctl.calibration.store import FsrCalibration, load_fsr_calibration
from graspctl.control.grasp import GraspController
from graspctl.control.params import Approach, Grip
from graspctl.errors import RecordingError
from graspctl.paths import calibration_dir
from graspctl.profiles import ObjectProfile, RigProfile, load_object, load_rig, profile_to_data
from graspctl.recording.api import NullRecorder, Recorder
from graspctl.rig.base import Rig
from graspctl.rig.factory import (
    RigBuilder,
    RigOptions,
    build_rig,
    fsr_calibration_path,
    resolve_approach,
    resolve_grip,
)
from graspctl.trial import Display, TrialResult, VerdictRule, run_trial


@dataclass(frozen=True)
class TrialSetup:
    rig_name: str = "sim"
    object_name: str = "bottle"
    seed: int = 0
    log_path: Path | None = None
    calibration_dir: Path | None = None
    """Folder holding the rig's ``fsr.yaml``; ``None``: the rig's folder in the user data
    directory (:mod:`graspctl.paths`)."""
    realtime: bool = False
    absent: tuple[str, ...] = ()
    """Fingers whose BioTac the simulator reports as disconnected (fault-injection)."""
    max_duration_s: float | None = None
    arm_host: str | None = None
    """Real rig: the UR controller's address (default: the profile's)."""
    fsr_port: str | None = None
    """Real rig: the FSR Arduino's serial port or pyserial URL (default: the profile's)."""
    rig_profile: RigProfile | None = None
    """A rig profile built in code (e.g. a parameter sweep's); replaces loading ``rig_name``."""
    approach: Approach | Literal["auto"] = "auto"
    """``side`` or ``top`` (palm down over the object); ``auto``: the backend's choice by the
    object's size class (the simulator's; a real rig: side)."""
    grip: Grip | Literal["auto"] = "auto"
    """``wrap`` or ``tips`` (the digits in ``hand.tips_tip_stop`` also stop at their fingertip's
    first touch); ``auto``: the backend's choice by the object's size class and the approach
    (the simulator's; a real rig: wrap)."""

    def rig_options(self, approach: Approach = "side") -> RigOptions:
        return RigOptions(
            seed=self.seed,
            absent=self.absent,
            arm_host=self.arm_host,
            fsr_port=self.fsr_port,
            approach=approach,
        )


class OpenTrial:
    """A connected rig with its controller, calibration and recorder, ready to run once."""

    def __init__(
        self,
        setup: TrialSetup,
        rig_profile: RigProfile,
        obj: ObjectProfile,
        rig: Rig,
        calibration: FsrCalibration,
        recorder: Recorder,
        approach: Approach = "side",
        grip: Grip = "wrap",
    ) -> None:
        self.setup = setup
        self.rig_profile = rig_profile
        self.obj = obj
        self.rig = rig
        self.calibration = calibration
        self.recorder = recorder
        self.result: TrialResult | None = None
        self.approach = approach
        """The approach this trial runs with (``setup.approach`` resolved)."""
        self.grip = grip
        """The grip this trial runs with (``setup.grip`` resolved)."""

    @property
    def title(self) -> str:
        return f"{self.rig_profile.name} | {self.obj.name} | seed {self.setup.seed}"

    def max_duration_s(self) -> float:
        if self.setup.max_duration_s is not None:
            return self.setup.max_duration_s
        c = self.rig_profile.control
        lift_s = c.lift.height_m / c.lift.speed_mps
        # Every phase's own timeout, plus margin: the loop's last line of defence.
        return (
            c.settle_s
            + 5.0
            + c.contact.timeout_s
            + c.wrap.timeout_s
            + 2 * lift_s
            + c.hold.duration_s
            + 10.0
        )

    def run(
        self, stop: threading.Event | None = None, display: Display | None = None
    ) -> TrialResult:
        c = self.rig_profile.control
        controller = GraspController(c, self.rig_profile.hand)
        verdict = VerdictRule(min_lift_m=0.5 * c.lift.height_m) if self.rig.truth else None
        self.result = run_trial(
            self.rig,
            controller,
            self.recorder,
            self.calibration,
            tick_hz=c.tick_hz,
            max_duration_s=self.max_duration_s(),
            verdict=verdict,
            realtime=self.setup.realtime,
            stop=stop,
            display=display,
        )
        return self.result


def _has_physics(rig: Rig) -> bool:
    try:
        return getattr(rig, "physics", None) is not None
    except Exception:  # a rig whose physics cannot be had: no /tf, not the trial's concern
        return False


@contextmanager
def open_trial(
    setup: TrialSetup,
    *,
    on_calibration_progress: Callable[[PadProgress], None] | None = None,
    rig_factory: RigBuilder = build_rig,
) -> Iterator[OpenTrial]:
    """Load the profiles, build and connect the rig, open the log; close both on the way out.

    ``on_calibration_progress`` sees the simulated-pad calibration when a first trial has to
    make it (several seconds); ``rig_factory`` replaces the backend factory (tests)."""
    rig_profile = setup.rig_profile or load_rig(setup.rig_name)
    obj = load_object(setup.object_name)
    approach = resolve_approach(rig_profile, obj, setup.approach)
    # the approach's pre-grasp pose is the one the controller commands and the log keeps
    rig_profile = rig_profile.for_approach(approach)
    grip = resolve_grip(rig_profile, obj, approach, setup.grip)
    rig_profile = rig_profile.for_grip(grip)  # the digits' tip stops: the controller's alone
    rig = rig_factory(rig_profile, obj, setup.rig_options(approach))  # no I/O yet
    calib_dir = calibration_dir(rig_profile.name, setup.calibration_dir)
    calib_path = fsr_calibration_path(rig_profile, calib_dir, on_calibration_progress)
    calibration = load_fsr_calibration(calib_path)
    with ExitStack() as stack:
        rig.connect()
        stack.callback(rig.close)
        recorder: Recorder
        if setup.log_path is not None:
            from graspctl.recording import TrialRecorder

            metadata = {
                "software_version": graspctl.__version__,
                "profile": profile_to_data(rig_profile),
                "object_profile": profile_to_data(obj),
                "object": obj.name,
                "seed": setup.seed,
                "calibration_file": str(calib_path),
                "realtime": setup.realtime,
                "grip": grip,
            }
            scene = getattr(rig, "metadata", None)  # the simulator's sampled placement and object
            if callable(scene):
                metadata["scene"] = scene()
            # Realtime: encode on a worker thread, in the loop's sleeps. As fast as possible: a
            # worker only adds GIL hand-offs on this one effective core (1.17x vs 1.13x inline).
            hand = None
            if _has_physics(rig):  # simulated: the log gets /tf and the URDF
                from graspctl.live.hand_model import model_for_trial

                hand = model_for_trial(rig, rig_profile, obj, setup.seed)
            rec = TrialRecorder(
                setup.log_path,
                metadata,
                attachments=[calib_path],
                threaded=setup.realtime,
                hand_model=hand,
            )
            rec.open()
            recorder = rec
        else:
            rec = None
            recorder = NullRecorder()
        trial = OpenTrial(setup, rig_profile, obj, rig, calibration, recorder, approach, grip)
        try:
            yield trial
        finally:
            if rec is not None:
                res = trial.result
                try:
                    rec.close(
                        res.outcome.value if res else "aborted",
                        res.summary() if res else {"reason": "trial did not complete"},
                    )
                except RecordingError:
                    # A trial that already ended on this log's write error has said so; its
                    # footer cannot be written either (`graspctl recover` repairs the file).
                    if res is None or res.outcome.value != "fault":
                        raise
