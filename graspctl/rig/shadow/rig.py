"""The ``shadow`` rig: hand + BioTac over ROS 1, FSR pads from the Arduino, UR arm over RTDE.

Where the FSR pads come from: ``--fsr-port`` (a serial device or a pyserial URL), else a
stand-in's announced stream (``/graspctl_standin/fsr_url``, a ``socket://`` URL on loopback:
the same fsr_stream bytes a Nano sends), else the profile's ``serial.port``.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable
from typing import Any

from graspctl.errors import GraspctlError
from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.rig.factory import RigOptions
from graspctl.rig.serial._port import HostClock
from graspctl.rig.serial.arduino import ArduinoFsrRig
from graspctl.rig.shadow.hand import (
    STANDIN_PARAM,
    STANDIN_TRUTH_TOPIC,
    ShadowHand,
    ShadowTactile,
    StandinTruth,
)
from graspctl.rig.shadow.ros_link import RosLink
from graspctl.rig.ur.arm import UrArm


class ShadowTactileRig:
    """The BioTacs and the host clock only: what a tare needs (no arm, no Arduino)."""

    def __init__(self, profile: RigProfile, options: RigOptions) -> None:
        self.profile = profile
        self.name = profile.name
        self.clock = HostClock()
        self.link = RosLink(options.ros_master_uri)
        self.tactile = ShadowTactile(self.link, profile.ros, self.clock)
        self._closers: list[Callable[[], None]] = []

    def connect(self) -> None:
        try:
            self.link.connect()
            self._closers.append(self.link.close)
            self.tactile.connect()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        while self._closers:
            with contextlib.suppress(GraspctlError, OSError):
                self._closers.pop()()

    def __enter__(self) -> ShadowTactileRig:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class ShadowRig(ShadowTactileRig):
    """Everything a trial needs on the reference rig (see the module docstring)."""

    def __init__(self, profile: RigProfile, obj: ObjectProfile | None, options: RigOptions) -> None:
        super().__init__(profile, options)
        self.object = obj
        self.options = options
        self.hand = ShadowHand(self.link, profile, self.clock, None)
        self.arm = UrArm(options.arm_host or profile.ur.host, profile.ur, self.clock)
        self.fsr: ArduinoFsrRig | None = None
        self.truth: StandinTruth | None = None
        self.reference = None
        self.scene: dict[str, Any] | None = None

    def connect(self) -> None:
        try:
            super().connect()
            self.hand.stamps = self.tactile.stamps
            self.hand.connect()
            self._closers.append(self.hand.close)
            standin = self.link.get_param(STANDIN_PARAM)
            if isinstance(standin, dict):
                if STANDIN_TRUTH_TOPIC in self.link.published_topics():
                    assert self.tactile.stamps is not None
                    self.truth = StandinTruth(self.link, self.tactile.stamps)
                scene = standin.get("scene")
                self.scene = json.loads(scene) if isinstance(scene, str) else None
            url = self.options.fsr_port
            if url is None and isinstance(standin, dict):
                url = standin.get("fsr_url")
            s = self.profile.serial
            self.fsr = ArduinoFsrRig(
                url or s.port, baud=s.baud, timeout_s=s.timeout_s, clock=self.clock
            )
            self.fsr.connect()
            self._closers.append(self.fsr.close)
            self.arm.connect()
            self._closers.append(self.arm.close)
            # ur_rtde's constructor holds the GIL for about a second, so rospy's receive threads
            # stood still: wait for a fresh BioTac message before the trial's stream watch runs.
            self.tactile.wait_fresh()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        # Arm first (stopl), then the hand holds, then the transports go.
        with contextlib.suppress(GraspctlError, OSError):
            self.arm.stop()
        with contextlib.suppress(GraspctlError, OSError):
            self.hand.make_safe()
        super().close()

    def metadata(self) -> dict[str, Any]:
        """For the log: the stand-in's sampled scene when one serves this rig."""
        out: dict[str, Any] = {"rig": "shadow", "arm_host": self.arm.host}
        out["master_uri"] = self.link.master_uri
        if self.scene is not None:
            out.update(self.scene)
            out["standin"] = True
        return out
