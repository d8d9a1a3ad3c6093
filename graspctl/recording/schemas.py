"""What a graspctl log holds: its topics, their ros2msg schemas, and the metadata keys.

Standard ROS 2 types where they fit (``sensor_msgs/msg/JointState``,
``geometry_msgs/msg/PoseStamped``, ``std_msgs/msg/Header``), our own ``graspctl_msgs`` where
they do not: a BioTac frame shaped like Shadow's ``sr_robot_msgs/Biotac`` (pac0, pac1, pdc,
tac, tdc, electrodes) plus every PAC sample of the frame, FSR pads, arm state/command and the
simulator's truth, and the controller's per-tick state. All CDR channels carry the ``ros2msg`` schema text with its dependencies,
so Foxglove plots them and ROS 2 tools (rosbags, ``ros2 bag``, ``mcap_ros2``) decode them: the
header profile is ``ros2`` and every channel is CDR (format 2). Low-rate events, the tare
baseline (written when it changes) and the trial outcome are CDR messages whose free-form part
is a JSON string field (``detail_json`` ...); a recorder fed plain dicts as controller state
(synthetic logs) writes them as ``graspctl_msgs/msg/ControllerStateJson``. Format-1 logs (JSON
channels, log times from 0) keep reading. graspctl's own definitions ship as ``.msg`` files in
``graspctl/recording/msg/graspctl_msgs/msg/`` (a test keeps them equal to :data:`DEFINITIONS`).

Times (docs/log-format.md, "Times"): header stamps are the trial's monotonic nanoseconds, as
the rig and controller stamp them (what analysis uses); the MCAP log/publish times are those
plus the trial's start in wall-clock ns (``trial_start_unix_ns`` in the ``graspctl`` metadata),
so ROS tools and Foxglove show the real date. The reader subtracts it again.

Topics (rates are the simulated rig's defaults):

====================  =================================  =========  ======================
topic                 schema                             rate       from
====================  =================================  =========  ======================
/rh/tactile           sr_robot_msgs/msg/BiotacAll        ~100 Hz    Shadow's message
/rh/tactile/<finger>  graspctl_msgs/msg/Biotac           ~100 Hz    one per finger + PAC timing
/fsr                  graspctl_msgs/msg/Fsr              ~500 Hz    counts + newtons
/joint_states         sensor_msgs/msg/JointState         ~100 Hz
/hand/command         sensor_msgs/msg/JointState         tick       position = target
/arm/command          graspctl_msgs/msg/ArmCommand       tick
/arm/state            graspctl_msgs/msg/ArmState         tick
/controller/state     graspctl_msgs/msg/ControllerState  tick       (or ControllerStateJson)
/controller/events    graspctl_msgs/msg/ControlEvent     on event   kind, finger, detail_json
/controller/baseline  graspctl_msgs/msg/TareBaseline     on change  the tare baseline
/truth/contacts       graspctl_msgs/msg/TruthContacts    ~100 Hz    sim only
/truth/object_pose    geometry_msgs/msg/PoseStamped      ~100 Hz    sim only
/truth/object         graspctl_msgs/msg/TruthObject      ~100 Hz    sim only
/trial/outcome        graspctl_msgs/msg/TrialOutcome     once       written by close()
/robot_description    std_msgs/msg/String                once       sim only: URDF, at t0
/tf                   tf2_msgs/msg/TFMessage             30 Hz      sim only: every link
====================  =================================  =========  ======================

``/robot_description`` and ``/tf`` are written only when the recorder is given the scene's
hand model (:mod:`graspctl.recording.tf`): the URDF generated from the MuJoCo scene, and every
link's pose in its parent from forward kinematics on the recorded joints, arm height and the
object's true pose, computed off the control loop at chunk time.
"""

from __future__ import annotations

from enum import Enum
from functools import cache, lru_cache
from typing import Any

from graspctl.recording.cdr import PRIMITIVES, Slot, flatten, parse_msg, resolve_type

FORMAT_NAME = "graspctl-log"
FORMAT_VERSION = 2
"""1: JSON channels, log times = trial stamps; 2: all CDR, profile ros2, wall-clock log times."""
METADATA_NAME = "graspctl"
"""Name of the MCAP Metadata record written at open(); its ``graspctl_format`` key marks a
graspctl log. The other keys are the trial's metadata, each value JSON-encoded."""
OUTCOME_METADATA_NAME = "graspctl.outcome"
PROFILE = "ros2"  # MCAP header profile (rosbags refuses any other)
START_KEY = "trial_start_unix_ns"
"""``graspctl`` metadata key: the trial's start (stamp 0) in wall-clock ns; log time = stamp +
this. Absent in format-1 logs (offset 0)."""

TOPIC_TACTILE = "/rh/tactile"
TOPIC_BIOTAC_PREFIX = "/rh/tactile/"
TOPIC_FSR = "/fsr"
TOPIC_JOINTS = "/joint_states"
TOPIC_HAND_COMMAND = "/hand/command"
TOPIC_ARM_COMMAND = "/arm/command"
TOPIC_ARM_STATE = "/arm/state"
TOPIC_CONTROLLER_STATE = "/controller/state"
TOPIC_EVENTS = "/controller/events"
TOPIC_BASELINE = "/controller/baseline"
TOPIC_TRUTH_CONTACTS = "/truth/contacts"
TOPIC_TRUTH_POSE = "/truth/object_pose"
TOPIC_TRUTH_OBJECT = "/truth/object"
TOPIC_OUTCOME = "/trial/outcome"
TOPIC_TF = "/tf"
TOPIC_ROBOT_DESCRIPTION = "/robot_description"


def biotac_topic(finger: str) -> str:
    return f"{TOPIC_BIOTAC_PREFIX}{finger}"


# ---------------------------------------------------------------------------- frame ids ---
# Shadow's link names (sr_description, prefix rh_): the palm for hand-wide messages, each
# finger's distal link for its BioTac, "world" for the arm and the simulator's truth.

FRAME_WORLD = "world"
FRAME_PALM = "rh_palm"
TACTILE_FINGERS = ("ff", "mf", "rf", "lf", "th")
"""The order of sr_robot_msgs/BiotacAll's ``tactiles[5]`` (Shadow's: FF MF RF LF TH)."""


def finger_frame(finger: str) -> str:
    return f"rh_{finger}distal"


FRAME_OF_TOPIC: dict[str, str] = {
    TOPIC_TACTILE: FRAME_PALM,
    TOPIC_FSR: FRAME_PALM,
    TOPIC_JOINTS: FRAME_PALM,
    TOPIC_HAND_COMMAND: FRAME_PALM,
    TOPIC_CONTROLLER_STATE: FRAME_PALM,
    TOPIC_EVENTS: FRAME_PALM,
    TOPIC_BASELINE: FRAME_PALM,
    TOPIC_OUTCOME: FRAME_PALM,
    TOPIC_ARM_COMMAND: FRAME_WORLD,
    TOPIC_ARM_STATE: FRAME_WORLD,
    TOPIC_TRUTH_CONTACTS: FRAME_WORLD,
    TOPIC_TRUTH_POSE: FRAME_WORLD,
    TOPIC_TRUTH_OBJECT: FRAME_WORLD,
}
"""header.frame_id per topic (the per-finger BioTac topics use :func:`finger_frame`)."""


# ------------------------------------------------------------------ message definitions ---

DEFINITIONS: dict[str, str] = {
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/msg/String": "string data\n",
    "geometry_msgs/msg/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Transform": "Vector3 translation\nQuaternion rotation\n",
    "geometry_msgs/msg/TransformStamped": (
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
    ),
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "geometry_msgs/msg/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Quaternion": "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    "geometry_msgs/msg/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/msg/PoseStamped": "std_msgs/Header header\nPose pose\n",
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\n"
        "string[] name\n"
        "float64[] position\n"
        "float64[] velocity\n"
        "float64[] effort\n"
    ),
    "graspctl_msgs/msg/Biotac": (
        "# One BioTac SP frame of one finger, shaped like sr_robot_msgs/Biotac.\n"
        "# Raw counts as the sensor reports them (SynTouch manual: 12-bit).\n"
        "std_msgs/Header header  # stamp: the frame; frame_id: finger (ff mf rf lf th)\n"
        "int16 pac0  # pac[0] (as sr_robot_msgs/Biotac), 0 if the frame has no PAC sample\n"
        "int16 pac1  # pac[1]\n"
        "int16 pdc  # -9784 on Shadow means sensor absent\n"
        "int16 tac\n"
        "int16 tdc\n"
        "int16[] electrodes  # 24 impedance electrodes\n"
        "builtin_interfaces/Time pac_start  # stamp of pac[0]\n"
        "float64 pac_rate_hz  # pac[i] taken at pac_start + round(i * 1e9 / pac_rate_hz) ns\n"
        "int16[] pac  # every PAC sample since this finger's previous frame\n"
    ),
    "graspctl_msgs/msg/Fsr": (
        "# FSR pads at the finger bases, one reading each, same instant.\n"
        "std_msgs/Header header\n"
        "string[] finger\n"
        "uint16[] counts  # 10-bit ADC counts\n"
        "float32[] force_n  # through the calibration in use; empty when uncalibrated\n"
    ),
    "graspctl_msgs/msg/ArmCommand": (
        "std_msgs/Header header\n"
        "string mode  # hold, move, stop\n"
        "float64 target_height_m  # relative to the trial start\n"
        "float64 speed_mps\n"
    ),
    "graspctl_msgs/msg/ArmState": (
        "std_msgs/Header header\nfloat64 height_m  # above the trial start\nfloat64 velocity_mps\n"
    ),
    "graspctl_msgs/msg/TruthContacts": (
        "# Simulator ground truth per fingertip (distal) and per FSR pad; never seen by the\n"
        "# controller.\n"
        "std_msgs/Header header\n"
        "string[] finger\n"
        "float64[] normal_force_n\n"
        "float64[] tangential_force_n\n"
        "float64[] slip_speed_mps\n"
        "string[] fsr_finger\n"
        "float64[] fsr_force_n\n"
    ),
    "graspctl_msgs/msg/ControllerState": (
        "# The grasp controller's state at one tick (graspctl.control.grasp.ControllerState; its\n"
        "# tare baseline is on /controller/baseline, its joint targets on /hand/command). Per-finger\n"
        "# arrays are indexed like `finger`; NaN (float) or -1 (stamps) where it has no value.\n"
        "std_msgs/Header header  # stamp: the control tick\n"
        "string phase  # pregrasp tare contact wrap lift hold done\n"
        "string outcome  # empty until the trial has one\n"
        "string reason  # why the trial ended as it did; empty until then\n"
        "float64 arm_target_m\n"
        "int64 phase_started_ns\n"
        "int64 lift_started_ns  # -1 before the lift\n"
        "string[] finger\n"
        "string[] status  # FingerStatus value: idle moving fsr_contact ... tip_contact absent\n"
        "float64[] s  # contact signal S in [0, 1]\n"
        "float64[] fsr_force_n\n"
        "float64[] slope  # slope of the last closed slip window; NaN before one\n"
        "bool[] slip  # a slip event for this finger at this tick\n"
        "int64[] contact_time_ns  # FSR contact; -1 before\n"
        "int64[] tip_contact_time_ns  # -1 before\n"
        "float64[] contact_target_rad\n"
        "float64[] j0_target_rad\n"
        "float64[] j0_measured_rad\n"
        "float64[] pdc_above_baseline  # NaN before the tare\n"
        "bool[] at_force_ceiling\n"
        "uint32[] n_slips\n"
        "uint32[] n_tightens\n"
        "uint32 attempt  # 1 for the first grasp, +1 per re-grasp (absent from older logs)\n"
    ),
    "sr_robot_msgs/msg/Biotac": (
        "# One BioTac frame, Shadow's field layout (sr_robot_msgs/Biotac).\n"
        "int16 pac0\n"
        "int16 pac1\n"
        "int16[] pac\n"
        "int16 pdc\n"
        "int16 tac\n"
        "int16 tdc\n"
        "int16[] electrodes\n"
    ),
    "sr_robot_msgs/msg/BiotacAll": (
        "# Shadow's all-fingers tactile message (sr_robot_msgs/BiotacAll) on /rh/tactile.\n"
        "# tactiles in the order ff mf rf lf th; a finger without a frame at this instant\n"
        "# (absent sensor) has empty pac and electrodes and zeros elsewhere.\n"
        "std_msgs/Header header\n"
        "Biotac[5] tactiles\n"
    ),
    "graspctl_msgs/msg/ControlEvent": (
        "# One grasp-controller event (phase change, contact, slip, tighten, outcome ...).\n"
        "std_msgs/Header header  # stamp: the control tick of the event\n"
        "string kind\n"
        "string finger  # empty when the event is not about one finger\n"
        "string detail_json  # the event's free-form detail, a JSON object\n"
    ),
    "graspctl_msgs/msg/TareBaseline": (
        "# The tare baseline the controller uses (written when it changes).\n"
        "std_msgs/Header header\n"
        "string baseline_json  # HandBaseline.to_dict() as a JSON object\n"
    ),
    "graspctl_msgs/msg/TrialOutcome": (
        "# How the trial ended (one message, written when the log is closed).\n"
        "std_msgs/Header header\n"
        "string outcome  # success, drop, ..., aborted, unknown\n"
        "string summary_json  # the trial summary, a JSON object\n"
    ),
    "graspctl_msgs/msg/ControllerStateJson": (
        "# Controller state given as a plain mapping (synthetic logs, tools), as JSON.\n"
        "std_msgs/Header header\n"
        "string phase  # the state's phase (also in state_json), for plots\n"
        "string state_json  # a JSON object in ControllerState.to_dict() form\n"
    ),
    "graspctl_msgs/msg/TruthObject": (
        "std_msgs/Header header\n"
        "float64 height_m  # lift above its resting height\n"
        "bool in_contact  # touched by any hand geom\n"
        "bool held  # off the table and touched by the hand\n"
    ),
}

BIOTAC = "graspctl_msgs/msg/Biotac"
FSR = "graspctl_msgs/msg/Fsr"
JOINT_STATE = "sensor_msgs/msg/JointState"
ARM_COMMAND = "graspctl_msgs/msg/ArmCommand"
ARM_STATE = "graspctl_msgs/msg/ArmState"
TRUTH_CONTACTS = "graspctl_msgs/msg/TruthContacts"
TRUTH_OBJECT = "graspctl_msgs/msg/TruthObject"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
CONTROLLER_STATE = "graspctl_msgs/msg/ControllerState"
BIOTAC_ALL = "sr_robot_msgs/msg/BiotacAll"
CONTROL_EVENT = "graspctl_msgs/msg/ControlEvent"
TARE_BASELINE = "graspctl_msgs/msg/TareBaseline"
TRIAL_OUTCOME = "graspctl_msgs/msg/TrialOutcome"
CONTROLLER_STATE_JSON = "graspctl_msgs/msg/ControllerStateJson"
STRING = "std_msgs/msg/String"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"

DOC_TOPICS: dict[str, tuple[str, tuple[str, ...]]] = {
    TOPIC_EVENTS: (CONTROL_EVENT, ("kind", "finger", "detail")),
    TOPIC_BASELINE: (TARE_BASELINE, ("baseline",)),
    TOPIC_OUTCOME: (TRIAL_OUTCOME, ("outcome", "summary")),
    TOPIC_CONTROLLER_STATE: (CONTROLLER_STATE_JSON, ("phase", "")),
}
"""The low-rate "document" topics: their CDR type and which keys of the reader's dict form
(format 1's JSON object) each string field after the header holds; a name that was an object
is stored as JSON text ("detail" -> detail_json); "" is the whole object."""
DOC_TYPES = frozenset(t for t, _k in DOC_TOPICS.values())
JSON_KEYS = frozenset({"detail", "baseline", "summary", ""})
"""Keys of :data:`DOC_TOPICS` stored as JSON text."""

CONTROLLER_FINGER_FIELDS: tuple[tuple[str, str], ...] = (
    ("status", "string"),
    ("s", "float"),
    ("fsr_force_n", "float"),
    ("slope", "float"),
    ("slip", "bool"),
    ("contact_time_ns", "stamp"),
    ("tip_contact_time_ns", "stamp"),
    ("contact_target_rad", "float"),
    ("j0_target_rad", "float"),
    ("j0_measured_rad", "float"),
    ("pdc_above_baseline", "float"),
    ("at_force_ceiling", "bool"),
    ("n_slips", "count"),
    ("n_tightens", "count"),
)
"""The per-finger fields of ControllerState (FingerState's fields, in the message's order) and
how each is stored: 'float' NaN for None, 'stamp' -1 for None."""


def _deps(name: str, seen: list[str]) -> None:
    pkg = name.split("/")[0]
    for typ, _n, _a in parse_msg(DEFINITIONS[name]):
        if typ == "string" or typ in PRIMITIVES:
            continue
        full = resolve_type(typ, pkg, DEFINITIONS)
        if full not in seen:
            seen.append(full)
            _deps(full, seen)


@cache
def schema_text(name: str) -> str:
    """The ros2msg schema text: the message, then each dependency after a '=' separator line,
    the format rosbag2 and Foxglove expect."""
    deps: list[str] = []
    _deps(name, deps)
    parts = [DEFINITIONS[name]]
    for d in deps:
        short = d.replace("/msg/", "/")
        parts.append("=" * 80 + f"\nMSG: {short}\n" + DEFINITIONS[d])
    return "\n".join(parts)


@cache
def slots(name: str) -> tuple[Slot, ...]:
    return tuple(flatten(name, DEFINITIONS))


MAX_SCHEMA_TEXT = 64 * 1024


@lru_cache(maxsize=64)
def slots_from_schema(name: str, text: str) -> tuple[Slot, ...]:
    """The slots of ``name`` as a log's own ros2msg schema text defines it (its dependencies
    after '=' separator lines), so a log written with an older (or newer) definition decodes
    with the layout it was written with. ValueError if the text does not parse."""
    if name in DEFINITIONS and text == schema_text(name):
        return slots(name)
    if len(text) > MAX_SCHEMA_TEXT:
        raise ValueError(f"schema {name}: {len(text)} characters (at most {MAX_SCHEMA_TEXT})")
    defs: dict[str, str] = {}
    current = name
    lines: list[str] = []
    for line in text.splitlines():
        if line.startswith("=" * 10):
            defs[current] = "\n".join(lines)
            current, lines = "", []
        elif not current and line.startswith("MSG: "):
            short = line[5:].strip()
            pkg, _, msg = short.partition("/")
            current = f"{pkg}/msg/{msg}" if "/msg/" not in short else short
        else:
            lines.append(line)
    if current:
        defs[current] = "\n".join(lines)
    return tuple(flatten(name, defs))


def enum_text(v: Any) -> str:
    """The text a log writes for a field that may be an enum (a phase, a status, an arm mode):
    its value, else the value's own text."""
    return str(v.value if isinstance(v, Enum) else v)
