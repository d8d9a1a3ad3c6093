"""Render a recorded simulated trial from its log: the hand, arm and object where the log says.

Kinematic, not a re-simulation: the scene is rebuilt from the log's own rig and object profiles
and seed (the same placement the trial had), then for each requested time the measured joint
angles, the arm's height and the object's true pose (``/truth/object``) are written into the
model's state and forward kinematics run; nothing is integrated. So a log drawn by a later
graspctl shows what was recorded, not what today's physics would do with the same seed.
A log without truth (a real rig's) shows the hand and arm, with the object where it was placed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from graspctl.errors import RecordingError


def _latest(stamps: np.ndarray, t_ns: int) -> int | None:
    """Index of the last sample at or before ``t_ns`` (None before the first)."""
    i = int(np.searchsorted(stamps, t_ns, side="right")) - 1
    return i if i >= 0 else None


def render_log(
    log_path: Path,
    times_s: Sequence[float],
    out_dir: Path,
    cameras: Sequence[str],
    width: int = 640,
    height: int = 480,
) -> list[Path]:
    """Write ``<stem>_t<time>_<camera>.png`` for each time (seconds from the log's start)."""
    import mujoco

    from graspctl.config import from_data
    from graspctl.control.params import Approach
    from graspctl.profiles import ObjectProfile, RigProfile
    from graspctl.recording import open_log
    from graspctl.rig.sim.render import (
        SceneRenderer,
        check_cameras,
        choose_gl_backend,
        write_png,
    )
    from graspctl.rig.sim.rig import SimRig

    with open_log(log_path) as log:
        meta = log.metadata
        if not isinstance(meta.get("profile"), dict) or not isinstance(
            meta.get("object_profile"), dict
        ):
            raise RecordingError(
                f"{log_path}: no rig and object profile in its metadata: not a simulated "
                "graspctl trial, nothing to rebuild the scene from"
            )
        rig_p = from_data(RigProfile, meta["profile"], f"{log_path}: metadata profile")
        obj = from_data(ObjectProfile, meta["object_profile"], f"{log_path}: object_profile")
        if rig_p.backend != "sim":
            raise RecordingError(f"{log_path}: rig {rig_p.name!r} is not simulated")
        seed = int(meta.get("seed", 0))
        scene = meta.get("scene")
        logged = scene.get("approach", "side") if isinstance(scene, dict) else "side"
        if logged not in ("side", "top"):
            raise RecordingError(f"{log_path}: scene.approach {logged!r} is not side or top")
        approach: Approach = "top" if logged == "top" else "side"
        joints = log.joints()
        arm = log.arm()
        truth = log.truth()
        t0 = int(min(joints.stamp_ns[0], arm.stamp_ns[0])) if len(joints.stamp_ns) else 0
    choose_gl_backend()
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with SimRig(rig_p, obj, seed=seed, approach=approach) as rig:
        m, d = rig.physics
        check_cameras(m, cameras)  # before a renderer: MuJoCo's own error is a traceback
        eng: Any = rig._eng()
        obj_body = m.body("object")
        obj_q = int(m.joint("object").qposadr[0])
        renderer = SceneRenderer(m, width, height)
        try:
            for t_s in times_s:
                t_ns = t0 + int(round(t_s * 1e9))
                j = _latest(joints.stamp_ns, t_ns)
                if j is not None:
                    for k, name in enumerate(joints.names):
                        v = joints.position[j, k]
                        if np.isfinite(v) and name in eng.jnt_qadr:
                            d.qpos[eng.jnt_qadr[name]] = v
                a = _latest(arm.stamp_ns, t_ns)
                if a is not None:
                    d.qpos[eng.arm_z_q] = arm.height_m[a]
                if truth is not None and len(truth.object_stamp_ns):
                    o = _latest(truth.object_stamp_ns, t_ns)
                    if o is not None:
                        quat = truth.object_quat[o]
                        rot = np.zeros(9)
                        mujoco.mju_quat2Mat(rot, quat)
                        # The truth's position is the object's centre of mass (framepos of a
                        # body); the free joint holds the body frame's origin.
                        origin = truth.object_pos_m[o] - rot.reshape(3, 3) @ obj_body.ipos
                        d.qpos[obj_q : obj_q + 3] = origin
                        d.qpos[obj_q + 3 : obj_q + 7] = quat
                mujoco.mj_forward(m, d)
                for cam in cameras:
                    path = out_dir / f"{log_path.stem}_t{t_s:06.2f}_{cam}.png"
                    written.append(write_png(path, renderer.rgb(d, cam)))
        finally:
            renderer.close()
    return written
