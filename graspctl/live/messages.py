"""Live messages: the log's topics and field names, as JSON, plus JSON schemas made from the
log's own ros2msg definitions (graspctl.recording.schemas, read only).

A live message is a dict with the same field paths as the logged CDR message of its topic
(``header.stamp.sec``, ``tactiles[0].pdc``, ``slope[2]`` ...), so one Foxglove layout plots a
recorded log and a running trial alike. JSON rather than CDR on the wire: the recorder's codec
encodes whole chunks at once (numpy records), and a per-message CDR encoder would be a second
codec to keep in step with it; Foxglove reads both the same way through the schema.

Builders take what the trial loop hands its display (graspctl.trial: the controller output and
``extra``: joints, arm, BioTac frames, FSR forces, truth) and return plain dicts; no I/O.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from functools import cache
from typing import Any

from graspctl.frames import (
    FINGERS,
    ArmCommand,
    ArmState,
    BioTacFrame,
    FsrForces,
    HandCommand,
    JointState,
    SimTruth,
)
from graspctl.recording import schemas as S

_NS = 1_000_000_000
_INT = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "byte", "char"}
_NUM = {"float32", "float64"}


def _palm() -> str:
    return str(getattr(S, "FRAME_PALM", "rh_palm"))


def _world() -> str:
    return str(getattr(S, "FRAME_WORLD", "world"))


def finger_frame(finger: str) -> str:
    fn = getattr(S, "finger_frame", None)
    return str(fn(finger)) if fn is not None else f"rh_{finger}distal"


@cache
def json_schema(type_name: str) -> dict[str, Any]:
    """A JSON schema equivalent to the ros2msg definition ``type_name`` (nested types inline)."""
    from graspctl.recording.cdr import PRIMITIVES, parse_msg, resolve_type

    pkg = type_name.split("/")[0]
    props: dict[str, Any] = {}
    for typ, name, arr in parse_msg(S.DEFINITIONS[type_name]):
        if typ == "string":
            item: dict[str, Any] = {"type": "string"}
        elif typ == "bool":
            item = {"type": "boolean"}
        elif typ in _INT:
            item = {"type": "integer"}
        elif typ in _NUM or typ in PRIMITIVES:
            item = {"type": ["number", "null"]}  # NaN goes out as null (JSON has no NaN)
        else:
            item = json_schema(resolve_type(typ, pkg, S.DEFINITIONS))
        props[name] = item if arr is None else {"type": "array", "items": item}
    return {"type": "object", "title": type_name, "properties": props}


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // _NS, "nanosec": ns % _NS}


def header(ns: int, frame_id: str) -> dict[str, Any]:
    return {"stamp": _stamp(ns), "frame_id": frame_id}


def _num(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def biotac(f: BioTacFrame, ns: int) -> dict[str, Any]:
    """/rh/tactile/<finger> (graspctl_msgs/msg/Biotac; ``pac`` holds the frame's samples)."""
    pac = f.pac.tolist()
    return {
        "header": header(ns, finger_frame(f.finger)),
        "pac0": pac[0] if pac else 0,
        "pac1": pac[1] if len(pac) > 1 else 0,
        "pdc": f.pdc,
        "tac": f.tac,
        "tdc": f.tdc,
        "electrodes": f.electrodes.tolist(),
        "pac_start": _stamp(ns - f.stamp_ns + f.pac_start_ns),
        "pac_rate_hz": f.pac_rate_hz,
        "pac": pac,
    }


def tactile_all(latest: Mapping[str, BioTacFrame], ns: int) -> dict[str, Any]:
    """/rh/tactile (sr_robot_msgs/msg/BiotacAll): each finger's latest frame, Shadow's order."""
    tactiles = []
    for finger in FINGERS:
        f = latest.get(finger)
        if f is None:
            tactiles.append(
                {"pac0": 0, "pac1": 0, "pac": [], "pdc": 0, "tac": 0, "tdc": 0, "electrodes": []}
            )
            continue
        pac = f.pac.tolist()
        tactiles.append(
            {
                "pac0": pac[0] if pac else 0,
                "pac1": pac[1] if len(pac) > 1 else 0,
                "pac": pac,
                "pdc": f.pdc,
                "tac": f.tac,
                "tdc": f.tdc,
                "electrodes": f.electrodes.tolist(),
            }
        )
    return {"header": header(ns, _palm()), "tactiles": tactiles}


def fsr(forces: FsrForces, ns: int) -> dict[str, Any]:
    """/fsr (graspctl_msgs/msg/Fsr). The display sees newtons only: counts go out empty."""
    fingers = [f for f in FINGERS if f in forces.force_n]
    return {
        "header": header(ns, _palm()),
        "finger": fingers,
        "counts": [],
        "force_n": [_num(forces.force_n[f]) for f in fingers],
    }


def joint_state(j: JointState | HandCommand, ns: int) -> dict[str, Any]:
    """/joint_states, /hand/command (sensor_msgs/msg/JointState)."""
    pos = j.position_rad if isinstance(j, JointState) else j.targets_rad
    names = list(pos)
    effort = j.effort_nm if isinstance(j, JointState) else {}
    return {
        "header": header(ns, _palm()),
        "name": names,
        "position": [float(pos[n]) for n in names],
        "velocity": [],
        "effort": [float(effort[n]) for n in names] if effort else [],
    }


def arm_state(a: ArmState, ns: int) -> dict[str, Any]:
    return {"header": header(ns, _world()), "height_m": a.height_m, "velocity_mps": a.velocity_mps}


def arm_command(c: ArmCommand, ns: int) -> dict[str, Any]:
    return {
        "header": header(ns, _world()),
        "mode": str(c.mode.value),
        "target_height_m": c.target_height_m,
        "speed_mps": c.speed_mps,
    }


def controller_state(state: Any, ns: int) -> dict[str, Any]:
    """/controller/state (graspctl_msgs/msg/ControllerState) from a ControllerState."""
    fingers = [f for f in FINGERS if f in state.fingers]
    fs = [state.fingers[f] for f in fingers]

    def stamp(v: int | None) -> int:
        return -1 if v is None else int(v)

    return {
        "header": header(ns, _palm()),
        "phase": state.phase.value,
        "outcome": state.outcome.value if state.outcome else "",
        "reason": state.reason or "",
        "arm_target_m": _num(state.arm_target_m),
        "phase_started_ns": int(state.phase_started_ns),
        "lift_started_ns": stamp(state.lift_started_ns),
        "finger": fingers,
        "status": [str(x.status.value) for x in fs],
        "s": [_num(x.s) for x in fs],
        "fsr_force_n": [_num(x.fsr_force_n) for x in fs],
        "slope": [_num(x.slope) for x in fs],
        "slip": [bool(x.slip) for x in fs],
        "contact_time_ns": [stamp(x.contact_time_ns) for x in fs],
        "tip_contact_time_ns": [stamp(x.tip_contact_time_ns) for x in fs],
        "contact_target_rad": [_num(x.contact_target_rad) for x in fs],
        "j0_target_rad": [_num(x.j0_target_rad) for x in fs],
        "j0_measured_rad": [_num(x.j0_measured_rad) for x in fs],
        "pdc_above_baseline": [_num(x.pdc_above_baseline) for x in fs],
        "at_force_ceiling": [bool(x.at_force_ceiling) for x in fs],
        "n_slips": [int(x.n_slips) for x in fs],
        "n_tightens": [int(x.n_tightens) for x in fs],
        "attempt": int(state.attempt),
    }


def event(ev: Any, ns: int) -> dict[str, Any]:
    """/controller/events (graspctl_msgs/msg/ControlEvent: the detail as a JSON string)."""
    return {
        "header": header(ns, _palm()),
        "kind": ev.kind,
        "finger": ev.finger or "",
        "detail_json": json.dumps(dict(ev.detail), default=str),
    }


def truth_object(t: SimTruth, ns: int) -> dict[str, Any]:
    return {
        "header": header(ns, _world()),
        "height_m": t.object_height_m,
        "in_contact": t.object_in_contact,
        "held": t.object_held,
    }


def truth_contacts(t: SimTruth, ns: int) -> dict[str, Any]:
    """/truth/contacts (graspctl_msgs/msg/TruthContacts)."""
    fingers = [f for f in FINGERS if f in t.normal_force_n]
    pads = [f for f in FINGERS if f in t.fsr_force_n]
    return {
        "header": header(ns, _world()),
        "finger": fingers,
        "normal_force_n": [_num(t.normal_force_n[f]) for f in fingers],
        "tangential_force_n": [_num(t.tangential_force_n.get(f)) for f in fingers],
        "slip_speed_mps": [_num(t.slip_speed_mps.get(f)) for f in fingers],
        "fsr_finger": pads,
        "fsr_force_n": [_num(t.fsr_force_n[f]) for f in pads],
    }


def baseline(b: Any, ns: int) -> dict[str, Any]:
    """/controller/baseline (graspctl_msgs/msg/TareBaseline: HandBaseline.to_dict() as JSON)."""
    return {"header": header(ns, _palm()), "baseline_json": json.dumps(b.to_dict(), default=str)}


def truth_pose(t: SimTruth, ns: int) -> dict[str, Any]:
    w, x, y, z = t.object_quat
    px, py, pz = t.object_pos_m
    return {
        "header": header(ns, _world()),
        "pose": {
            "position": {"x": px, "y": py, "z": pz},
            "orientation": {"x": x, "y": y, "z": z, "w": w},
        },
    }


def latest_by_finger(frames: Sequence[BioTacFrame]) -> dict[str, BioTacFrame]:
    out: dict[str, BioTacFrame] = {}
    for f in frames:
        out[f.finger] = f
    return out
