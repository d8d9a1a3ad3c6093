"""`graspctl grasp --foxglove`: the running trial served live over Foxglove's WebSocket protocol.

:class:`FoxgloveLiveSink` is a trial display (graspctl.trial's ``Display``): the loop calls
``update(output, extra)`` once per tick and the sink publishes, on the log's own topics and
field names (graspctl.live.messages), the BioTac frames per finger and as Shadow's
``/rh/tactile``, FSR forces, joint states and hand commands, the arm's height and command, the
controller's state (phase, slope and slip per finger) and events, the simulator's truth, and
``/tf`` with ``/robot_description`` (graspctl.live.hand_model), so Foxglove's 3D panel shows
the hand close and the object rise. The server is the Foxglove SDK's (``foxglove-sdk``, the
optional extra ``foxglove``), on its own SDK context so nothing else in the process logs there.

Hot path: a channel nobody subscribes to costs one ``has_sinks()`` call; with a client, a tick
costs the JSON encoding of what changed (measured in benchmarks/bench_live.py). ``/tf`` is
computed at most ``tf_hz`` times per second of trial time (forward kinematics on ~24 bodies);
everything else goes out at most once per tick. Message and header times are the trial's
stamps plus the wall clock at its start, so Foxglove shows the real time.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from graspctl.errors import GraspctlError
from graspctl.frames import FINGERS, ArmState, BioTacFrame, FsrForces, JointState, SimTruth
from graspctl.live import messages as M
from graspctl.recording import schemas as S

DEFAULT_ADDRESS = "127.0.0.1:8765"
TOPIC_TF = "/tf"
TOPIC_ROBOT_DESCRIPTION = "/robot_description"
EXTRA_HINT = "install the optional extra: pip install 'graspctl[foxglove]'"

_STRING_SCHEMA = {
    "type": "object",
    "title": "std_msgs/msg/String",
    "properties": {"data": {"type": "string"}},
}


def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (or ``:PORT``, or ``HOST``) -> (host, port); GraspctlError (exit 2) naming the option."""
    host, sep, port_s = text.rpartition(":")
    if not sep:
        host, port_s = text, DEFAULT_ADDRESS.rsplit(":", 1)[1]
    host = host or DEFAULT_ADDRESS.split(":")[0]
    try:
        port = int(port_s)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise GraspctlError(f"--foxglove: {text!r} is not HOST:PORT with a port 0-65535")
    return host, port


def import_foxglove() -> Any:
    try:
        import foxglove
    except ImportError as e:
        raise GraspctlError(f"--foxglove needs the Foxglove SDK ({EXTRA_HINT})") from e
    return foxglove


class FoxgloveLiveSink:
    """Serves one trial live. ``start()`` opens the server, ``update()`` per tick, ``close()``.

    ``hand_model`` (a :class:`~graspctl.live.hand_model.HandModel`, or None for no /tf) places
    the links; ``wall_ns`` is the wall clock (injectable for tests).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8765,
        *,
        hand_model: Any | None = None,
        name: str = "graspctl",
        tf_hz: float = 50.0,
        wall_ns: Callable[[], int] = time.time_ns,
    ) -> None:
        self.host, self.port = host, port
        self._hand = hand_model
        self._name = name
        self._tf_period_ns = round(1e9 / tf_hz) if tf_hz > 0 else 0
        self._next_tf_ns = -(2**62)
        self._wall_ns = wall_ns
        self._offset_ns: int | None = None
        self._server: Any = None
        self._ctx: Any = None
        self._baseline: Any = None
        self._ch: dict[str, Any] = {}
        self._fg: Any = None
        self._fgm: Any = None
        self.ticks = 0
        self.messages = 0

    # ---------------------------------------------------------------------- lifecycle ---

    def start(self) -> FoxgloveLiveSink:
        fg = import_foxglove()
        self._fg = fg
        import foxglove.channels
        import foxglove.messages

        self._fgm = foxglove.messages
        ctx = self._ctx = fg.Context()  # kept: a dropped context closes its channels
        try:
            self._server = fg.start_server(
                name=self._name, host=self.host, port=self.port, context=ctx
            )
        except Exception as e:  # the SDK raises its own error types for a busy/bad address
            raise GraspctlError(
                f"--foxglove: cannot serve on {self.host}:{self.port} ({e}); pick another HOST:PORT"
            ) from e
        self.port = int(self._server.port)
        self._make_channels(fg, ctx)
        if self._hand is not None:
            # Published once; the SDK does not replay it to later clients, so update() repeats
            # it for a newcomer (see _publish_description).
            self._urdf = self._hand.urdf()
        return self

    def _make_channels(self, fg: Any, ctx: Any) -> None:
        def json_channel(topic: str, type_name: str) -> Any:
            schema = M.json_schema(type_name) if type_name in S.DEFINITIONS else None
            return fg.Channel(topic, schema=schema, message_encoding="json", context=ctx)

        ch = self._ch
        ch["tactile"] = json_channel(getattr(S, "TOPIC_TACTILE", "/rh/tactile"),
                                     "sr_robot_msgs/msg/BiotacAll")  # fmt: skip
        for f in FINGERS:
            ch[f] = json_channel(S.biotac_topic(f), S.BIOTAC)
        ch["fsr"] = json_channel(S.TOPIC_FSR, S.FSR)
        ch["joints"] = json_channel(S.TOPIC_JOINTS, S.JOINT_STATE)
        ch["hand_cmd"] = json_channel(S.TOPIC_HAND_COMMAND, S.JOINT_STATE)
        ch["arm"] = json_channel(S.TOPIC_ARM_STATE, S.ARM_STATE)
        ch["arm_cmd"] = json_channel(S.TOPIC_ARM_COMMAND, S.ARM_COMMAND)
        ch["state"] = json_channel(S.TOPIC_CONTROLLER_STATE, S.CONTROLLER_STATE)
        ch["events"] = json_channel(S.TOPIC_EVENTS, "graspctl_msgs/msg/ControlEvent")
        ch["truth_object"] = json_channel(S.TOPIC_TRUTH_OBJECT, S.TRUTH_OBJECT)
        ch["truth_pose"] = json_channel(S.TOPIC_TRUTH_POSE, S.POSE_STAMPED)
        ch["truth_contacts"] = json_channel(S.TOPIC_TRUTH_CONTACTS, S.TRUTH_CONTACTS)
        ch["baseline"] = json_channel(S.TOPIC_BASELINE, "graspctl_msgs/msg/TareBaseline")
        if self._hand is not None:
            ch["tf"] = fg.channels.FrameTransformsChannel(TOPIC_TF, context=ctx)
            ch["urdf"] = fg.Channel(
                TOPIC_ROBOT_DESCRIPTION, schema=_STRING_SCHEMA, message_encoding="json",
                context=ctx,
            )  # fmt: skip
        self._next_urdf_ns = -(2**62)

    @property
    def topics(self) -> list[str]:
        return sorted(c.topic() for c in self._ch.values())

    def close(self) -> None:
        if self._server is not None:
            self._server.stop()
            self._server = None
        for c in self._ch.values():
            c.close()
        self._ch.clear()

    def __enter__(self) -> FoxgloveLiveSink:
        return self.start() if self._server is None else self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------------ per tick ---

    def update(self, output: Any, extra: Mapping[str, Any]) -> None:
        """Publish one tick (graspctl.trial's Display protocol)."""
        ch = self._ch
        if not ch:
            return
        state = output.state
        now = state.stamp_ns
        if self._offset_ns is None:
            self._offset_ns = self._wall_ns() - now
        ns = now + self._offset_ns
        self.ticks += 1
        n = 0
        frames: list[BioTacFrame] = list(extra.get("biotac") or ())
        if frames:
            for f in frames:
                c = ch.get(f.finger)
                if c is not None and c.has_sinks():
                    c.log(M.biotac(f, f.stamp_ns + self._offset_ns), log_time=ns)
                    n += 1
            if ch["tactile"].has_sinks():
                ch["tactile"].log(M.tactile_all(M.latest_by_finger(frames), ns), log_time=ns)
                n += 1
        forces: FsrForces | None = extra.get("fsr")
        if forces is not None and ch["fsr"].has_sinks():
            ch["fsr"].log(M.fsr(forces, forces.stamp_ns + self._offset_ns), log_time=ns)
            n += 1
        joints: JointState | None = extra.get("joints")
        if joints is not None and ch["joints"].has_sinks():
            ch["joints"].log(M.joint_state(joints, joints.stamp_ns + self._offset_ns), log_time=ns)
            n += 1
        if output.hand is not None and ch["hand_cmd"].has_sinks():
            ch["hand_cmd"].log(M.joint_state(output.hand, ns), log_time=ns)
            n += 1
        arm: ArmState | None = extra.get("arm")
        if arm is not None and ch["arm"].has_sinks():
            ch["arm"].log(M.arm_state(arm, arm.stamp_ns + self._offset_ns), log_time=ns)
            n += 1
        if output.arm is not None and ch["arm_cmd"].has_sinks():
            ch["arm_cmd"].log(M.arm_command(output.arm, ns), log_time=ns)
            n += 1
        if ch["state"].has_sinks():
            ch["state"].log(M.controller_state(state, ns), log_time=ns)
            n += 1
        if state.baseline is not None and state.baseline is not self._baseline:
            self._baseline = state.baseline  # written when it changes, as in the log
            ch["baseline"].log(M.baseline(state.baseline, ns), log_time=ns)
            n += 1
        for ev in output.events:
            ch["events"].log(M.event(ev, ev.stamp_ns + self._offset_ns), log_time=ns)
            n += 1
        truth: SimTruth | None = extra.get("truth")
        if truth is not None:
            tns = truth.stamp_ns + self._offset_ns
            if ch["truth_object"].has_sinks():
                ch["truth_object"].log(M.truth_object(truth, tns), log_time=ns)
                n += 1
            if ch["truth_contacts"].has_sinks():
                ch["truth_contacts"].log(M.truth_contacts(truth, tns), log_time=ns)
                n += 1
            if ch["truth_pose"].has_sinks():
                ch["truth_pose"].log(M.truth_pose(truth, tns), log_time=ns)
                n += 1
        if self._hand is not None:
            n += self._publish_hand(now, ns, joints, arm, truth)
        self.messages += n

    def _publish_hand(
        self,
        now: int,
        ns: int,
        joints: JointState | None,
        arm: ArmState | None,
        truth: SimTruth | None,
    ) -> int:
        n = 0
        urdf = self._ch["urdf"]
        # The description never changes, but a client that connects mid-trial must get it:
        # once a second is cheap (12 kB) and needs no per-client bookkeeping.
        if now >= self._next_urdf_ns and urdf.has_sinks():
            urdf.log({"data": self._urdf}, log_time=ns)
            self._next_urdf_ns = now + 1_000_000_000
            n += 1
        tf = self._ch["tf"]
        hand = self._hand
        if hand is not None and now >= self._next_tf_ns and tf.has_sinks():
            self._next_tf_ns = now + self._tf_period_ns
            fgm = self._fgm
            stamp = fgm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)
            V, Q, T = fgm.Vector3, fgm.Quaternion, fgm.FrameTransform
            transforms = [
                T(
                    timestamp=stamp,
                    parent_frame_id=lt.parent,
                    child_frame_id=lt.child,
                    translation=V(x=lt.translation[0], y=lt.translation[1], z=lt.translation[2]),
                    rotation=Q(
                        x=lt.rotation_xyzw[0],
                        y=lt.rotation_xyzw[1],
                        z=lt.rotation_xyzw[2],
                        w=lt.rotation_xyzw[3],
                    ),
                )
                for lt in hand.transforms(joints, arm, truth)
            ]
            tf.log(fgm.FrameTransforms(transforms=transforms), log_time=ns)
            n += 1
        return n


class FanOutDisplay:
    """Several trial displays as one (the dashboard and the live sink): each gets every tick."""

    def __init__(self, *displays: Any) -> None:
        self.displays = [d for d in displays if d is not None]

    def update(self, output: Any, extra: Mapping[str, Any]) -> None:
        for d in self.displays:
            d.update(output, extra)


def start_for_trial(trial: Any, address: str) -> FoxgloveLiveSink:
    """The live sink of an open trial (graspctl.session.OpenTrial), serving on ``address``.

    The hand model comes from the simulator's scene, or from the profiles on a real rig; a
    model that cannot be built (no MuJoCo) leaves /tf out rather than the trial."""
    host, port = parse_address(address)
    import_foxglove()  # the one-line error before any model is built
    hand = None
    try:
        from graspctl.live.hand_model import model_for_trial

        hand = model_for_trial(trial.rig, trial.rig_profile, trial.obj, trial.setup.seed)
    except ImportError:
        hand = None
    return FoxgloveLiveSink(host, port, hand_model=hand, name=f"graspctl: {trial.title}").start()
