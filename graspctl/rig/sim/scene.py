"""The simulated scene: the MJCF of hand, arm, table and object, and the placement it is built for.

Frames and kinematics (Shadow facts; docs/sensors.md):

- **Palm frame** as in Shadow's URDF: ``x`` across the palm towards the first finger and thumb,
  ``y`` out of the back of the hand (the palm faces ``-y``), ``z`` from the wrist towards the
  fingertips. Knuckles (J4) at FF (33, 0, 95) mm, MF (11, 0, 99), RF (-11, 0, 95), LF (-33, 0,
  86.6) (Shadow E-series hand; the little finger's metacarpal joint LFJ5 is not modelled: held at
  0). J4 abducts about ``y``; J3, J2, J1 flex about ``x`` (positive flexes towards the palm).
  Proximal 45 mm, middle 25 mm, distal 26 mm; capsules of 9.5 mm radius (the BioTac SP tip is a
  little wider than the Shadow phalanges).
- **Thumb**: base at (34, -8.6, 29) mm, tilted 45 deg about ``y`` (Shadow E-series). THJ5
  rotates the thumb about its base axis, THJ4 swings it out of the palm plane (the paper's pre-grasp
  "thumb bent at the base to 70 deg"), THJ3 is a small flex at the hub, THJ2 a flex of the middle
  phalanx about the hub's ``-y``, THJ1 the distal flex. Proximal 38 mm, middle 32 mm, distal
  ~27 mm.
- **J1/J2 coupling**. The Shadow hand drives J0 = J1 + J2 with one tendon; its driver takes a J0
  target and the hand splits it (J2 first up to 90 deg, then J1: J1 <= J2). Here each of J2 and
  J1 has its own position servo, and :class:`~graspctl.rig.sim.rig.SimHand` feeds them the J0
  split of whatever J1/J2 targets arrive (as Shadow's J0 controller would): robust, and it keeps
  J1 <= J2 by construction.
- **Servos**: position servos, full torque at a 15 deg lead (so the controller's
  ``max_lead_deg`` maps onto the servo's torque range), torque capped at ``servo_torque_nm``
  times a per-joint factor (the Shadow motor hand's strain-gauge torque control is of the order of
  1-2.4 Nm; uncapped servos gave 75 N fingertip forces in the probe, docs/sensors.md).
- **Arm**: a Cartesian lift (three slide joints with stiff servos; the UR-10 is position-controlled
  and far stiffer than the contacts). The lift uses an integrated-velocity servo whose reference
  saturates at the target height; its velocity ramps at ``sim.arm_acceleration_mps2`` (set per
  10 ms in :mod:`graspctl.rig.sim.engine`, as a UR's movel accelerates and decelerates). The hand is
  gravity-compensated (the UR-10 carries it; the Shadow servos hold their own fingers).

World placement (why side-on, fingers horizontal): the palm stands vertical facing the object
(world ``+x``), the fingers point sideways (world ``-y``), the first finger on top and the thumb
on top by the wrist. Flexing J3 then sweeps each proximal phalanx horizontally onto the object,
J2/J1 wrap the middle and distal phalanges around its far side, and the thumb closes from the wrist
side: a power grasp whose normal forces are horizontal, so friction carries the weight in the lift.
Fingers pointing up would curl over the top of a tall object; a hand above pointing down cannot
reach round a 20 cm bottle and leaves boxes to two fingertip contacts. Side-on is also how the
paper's pictures approach the objects.

What a trial's scene is (:class:`Placement`: where the hand stands, the object's pose, mass and
friction) and its MJCF (:func:`build_mjcf`). Where the arm puts the hand, the placement rules,
is in :mod:`graspctl.rig.sim.placement` (side-on) and :mod:`graspctl.rig.sim.approach` (palm
down); the object's own geometry (each shape kind's geoms, its footprint, an off-centre mass)
is in :mod:`graspctl.rig.sim.shapes`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from graspctl.control.params import Approach
from graspctl.frames import FINGERS, joint_name
from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.rig.sim.shapes import object_geoms

# ------------------------------------------------------------------------ Shadow kinematics ---

KNUCKLE_POS_M: dict[str, tuple[float, float, float]] = {
    # Shadow E-series hand, palm frame (the LF metacarpal's J5 held at 0).
    "ff": (0.033, 0.0, 0.095),
    "mf": (0.011, 0.0, 0.099),
    "rf": (-0.011, 0.0, 0.095),
    "lf": (-0.033, 0.0, 0.0866),
}
J4_AXIS: dict[str, tuple[float, float, float]] = {
    "ff": (0.0, -1.0, 0.0),
    "mf": (0.0, -1.0, 0.0),
    "rf": (0.0, 1.0, 0.0),
    "lf": (0.0, 1.0, 0.0),
}
PROXIMAL_M = 0.045
MIDDLE_M = 0.025
DISTAL_M = 0.026
LINK_RADIUS_M = 0.0095
TH_BASE_POS_M = (0.034, -0.00858, 0.029)
TH_BASE_QUAT = (0.92388, 0.0, 0.382683, 0.0)  # 45 deg about palm y
TH_PROXIMAL_M = 0.038
TH_MIDDLE_M = 0.032
TH_RADIUS_M = 0.0100

FSR_PAD_HALF_M = (0.0075, 0.001, 0.012)
"""Half extents (across, thickness, along) of the FSR pad on a proximal phalanx: a ~15 x 24 mm
Interlink 400-series pad under its rubber cover, on the palm side only (a real pad feels nothing
on the back or the sides of the finger)."""
FSR_PAD_PROUD_M = 0.0008
"""How far the pad stands proud of the phalanx's surface, so palm-side contacts load it."""

LEAD_FOR_FULL_TORQUE_RAD = math.radians(15.0)
"""Servo gain: full torque at this lead (the controller's default ``max_lead_deg``)."""

TORQUE_FACTOR: dict[int, float] = {4: 0.5, 3: 1.0, 2: 0.6, 1: 0.6}
"""Per finger joint, fraction of ``servo_torque_nm`` (abduction and distal joints are weaker)."""
TH_TORQUE_FACTOR: dict[int, float] = {5: 1.0, 4: 1.0, 3: 0.6, 2: 0.8, 1: 0.6}

PALM_FACE_M = 0.012
"""The palm's face below the palm frame's origin (the palm box's half-thickness)."""
TABLE_TOP_Z_M = 0.0

PALM_TO_WORLD = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
"""Columns: palm x, y, z in world. Palm x up, palm normal (-y) towards +x, fingers towards -y."""


def finger_joints(finger: str) -> tuple[str, ...]:
    """Shadow joint names of one digit, base first."""
    if finger == "th":
        return tuple(joint_name("th", i) for i in (5, 4, 3, 2, 1))
    return tuple(joint_name(finger, i) for i in (4, 3, 2, 1))


ALL_JOINTS: tuple[str, ...] = tuple(j for f in FINGERS for j in finger_joints(f))


# ------------------------------------------------------------------------- the scene drawn ---


@dataclass(frozen=True)
class Placement:
    """One trial's randomised scene (drawn from the object profile's ``randomise`` ranges)."""

    seed: int
    offset_xy_m: tuple[float, float]
    """Object offset from its nominal place, world x (towards/away from the palm) and y."""
    yaw_rad: float
    mass_kg: float
    friction: float
    object_xy_m: tuple[float, float]
    palm_pos_m: tuple[float, float, float]
    """World position of the palm-frame origin in the pre-grasp pose."""
    grasp_height_m: float
    palm_tilt_deg: tuple[float, float] = (0.0, 0.0)
    """Pre-grasp wrist tilt (roll about the fingers' axis, pitch about the palm normal) from the
    upright side-on pose (:func:`~graspctl.rig.sim.placement.palm_tilt_deg`)."""
    approach: Approach = "side"
    """``side`` (the paper's) or ``top`` (palm down over the object: graspctl.rig.sim.approach)."""


def palm_to_world(tilt_deg: tuple[float, float]) -> np.ndarray:
    """Palm-to-world rotation: the upright side-on pose, rolled about palm z then pitched about
    palm y (both in the palm's own frame)."""
    a, b = (math.radians(t) for t in tilt_deg)
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rotation: np.ndarray = PALM_TO_WORLD @ rz @ ry
    return rotation


def pregrasp_targets_rad(rig: RigProfile) -> dict[str, float]:
    """Pre-grasp pose: fingers extended (0), thumb pre-shaped from the profile's pregrasp_deg."""
    out = dict.fromkeys(ALL_JOINTS, 0.0)
    for fj in rig.hand.fingers.values():
        for j, v in fj.pregrasp_deg.items():
            out[j] = math.radians(v)
    if "th" in rig.hand.fingers:
        base = rig.hand.fingers["th"]
        if joint_name("th", 4) not in base.pregrasp_deg:
            out[joint_name("th", 4)] = math.radians(rig.control.pregrasp_thumb_base_deg)
    return out


# ----------------------------------------------------------------------------------- MJCF ---


def _f(v: object) -> str:
    if isinstance(v, (tuple, list, np.ndarray)):
        return " ".join(f"{float(x):.6g}" for x in v)
    return f"{float(v):.6g}"  # type: ignore[arg-type]


def _quat_z(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def _mat_to_quat(m: np.ndarray) -> tuple[float, float, float, float]:
    q = np.zeros(4)
    import mujoco

    mujoco.mju_mat2Quat(q, np.ascontiguousarray(m, dtype=np.float64).reshape(9))
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _object_solref(obj: ObjectProfile) -> tuple[str, str]:
    """Contact softness. Rigid: MuJoCo's default. Compliant: a longer time constant.

    MuJoCo's soft contact has a time constant, not a stiffness; 0.02 s (the default) behaves
    like a few 10^4 N/m on these masses, so ``tc = 0.02 s * sqrt(2e4 / k)`` maps the profile's
    ``stiffness_n_per_m`` onto it (800 N/m -> 0.1 s: the soft toy squashes by several mm).
    """
    c = obj.compliance
    if c.stiffness_n_per_m is None:
        return "0.02 1", "0.9 0.95 0.001 0.5 2"
    tc = 0.02 * math.sqrt(2.0e4 / c.stiffness_n_per_m)
    return f"{tc:.4g} {c.damping_ratio:.3g}", "0.8 0.95 0.004 0.5 2"


def _object_geoms(obj: ObjectProfile, mass: float, mu: float) -> str:
    s = obj.shape
    solref, solimp = _object_solref(obj)
    alpha = 0.35 if s.kind == "stemmed_glass" else 1.0  # glass: drawn see-through
    rgba = f"0.85 0.45 0.2 {alpha}" if obj.material == "hard" else f"0.9 0.75 0.3 {alpha}"
    common = (
        f'friction="{mu:.4g} 0.004 0.0001" solref="{solref}" solimp="{solimp}" condim="4" '
        f'contype="1" conaffinity="3" rgba="{rgba}"'
    )
    return object_geoms(s, mass, common)


def _finger_xml(rig: RigProfile, f: str) -> str:
    kx, ky, kz = KNUCKLE_POS_M[f]
    lim = rig.hand.joint_limits

    def rng(j: int) -> str:
        jl = lim[joint_name(f, j)]
        return f"{math.radians(jl.lower_deg):.6g} {math.radians(jl.upper_deg):.6g}"

    r = LINK_RADIUS_M
    F = f.upper()
    return f"""
      <body name="{f}_knuckle" pos="{_f((kx, ky, kz))}">
        <joint name="rh_{F}J4" axis="{_f(J4_AXIS[f])}" range="{rng(4)}"/>
        <inertial pos="0 0 0" mass="0.008" diaginertia="3e-7 3e-7 3e-7"/>
        <geom class="visual" type="sphere" size="0.0105" rgba="0.7 0.7 0.72 1"/>
        <body name="{f}_proximal">
          <joint name="rh_{F}J3" axis="1 0 0" range="{rng(3)}"/>
          <geom name="{f}_proximal" class="link" type="capsule" size="{r}"
                fromto="0 0 0.004 0 0 {PROXIMAL_M - 0.004}" rgba="0.25 0.25 0.27 1"/>
          <geom name="{f}_fsr" class="link" type="box" size="{_f(FSR_PAD_HALF_M)}"
                pos="0 {-(r + FSR_PAD_PROUD_M - FSR_PAD_HALF_M[1]):.5f} {PROXIMAL_M / 2}"
                rgba="0.1 0.5 0.9 1"/>
          <body name="{f}_middle" pos="0 0 {PROXIMAL_M}">
            <joint name="rh_{F}J2" axis="1 0 0" range="{rng(2)}"/>
            <geom name="{f}_middle" class="link" type="capsule" size="{r}"
                  fromto="0 0 0.003 0 0 {MIDDLE_M - 0.003}" rgba="0.25 0.25 0.27 1"/>
            <body name="{f}_distal" pos="0 0 {MIDDLE_M}">
              <joint name="rh_{F}J1" axis="1 0 0" range="{rng(1)}"/>
              <geom name="{f}_biotac" class="skin" type="capsule" size="{r}"
                    fromto="0 0 0.004 0 0 {DISTAL_M - r + 0.0015:.4f}"/>
              <site name="{f}_tip" pos="0 0 {DISTAL_M}" size="0.002"/>
            </body>
          </body>
        </body>
      </body>"""


def _thumb_xml(rig: RigProfile) -> str:
    lim = rig.hand.joint_limits

    def rng(j: int) -> str:
        jl = lim[joint_name("th", j)]
        return f"{math.radians(jl.lower_deg):.6g} {math.radians(jl.upper_deg):.6g}"

    r = TH_RADIUS_M
    return f"""
      <body name="th_base" pos="{_f(TH_BASE_POS_M)}" quat="{_f(TH_BASE_QUAT)}">
        <joint name="rh_THJ5" axis="0 0 -1" range="{rng(5)}"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="2e-7 2e-7 2e-7"/>
        <geom class="visual" type="sphere" size="0.013" rgba="0.7 0.7 0.72 1"/>
        <body name="th_proximal">
          <joint name="rh_THJ4" axis="1 0 0" range="{rng(4)}"/>
          <geom name="th_proximal" class="link" type="capsule" size="{r + 0.001}"
                fromto="0 0 0.008 0 0 {TH_PROXIMAL_M - 0.006}" rgba="0.25 0.25 0.27 1"/>
          <geom name="th_fsr" class="link" type="box"
                size="{_f((FSR_PAD_HALF_M[1], FSR_PAD_HALF_M[0], FSR_PAD_HALF_M[2]))}"
                pos="{-(r + 0.001 + FSR_PAD_PROUD_M - FSR_PAD_HALF_M[1]):.5f} 0 {TH_PROXIMAL_M / 2}"
                rgba="0.1 0.5 0.9 1"/>
          <body name="th_hub" pos="0 0 {TH_PROXIMAL_M}">
            <joint name="rh_THJ3" axis="1 0 0" range="{rng(3)}"/>
            <inertial pos="0 0 0" mass="0.005" diaginertia="1e-6 1e-6 3e-7"/>
            <body name="th_middle">
              <joint name="rh_THJ2" axis="0 -1 0" range="{rng(2)}"/>
              <geom name="th_middle" class="link" type="capsule" size="{r}"
                    fromto="0 0 0.003 0 0 {TH_MIDDLE_M - 0.003}" rgba="0.25 0.25 0.27 1"/>
              <body name="th_distal" pos="0 0 {TH_MIDDLE_M}" quat="0.707107 0 0 -0.707107">
                <joint name="rh_THJ1" axis="1 0 0" range="{rng(1)}"/>
                <geom name="th_biotac" class="skin" type="capsule" size="{LINK_RADIUS_M}"
                      fromto="0 0 0.004 0 0 {DISTAL_M - LINK_RADIUS_M + 0.0015:.4f}"/>
                <site name="th_tip" pos="0 0 {DISTAL_M}" size="0.002"/>
              </body>
            </body>
          </body>
        </body>
      </body>"""


def _actuators_xml(rig: RigProfile) -> str:
    tq = rig.sim.servo_torque_nm
    kp = tq / LEAD_FOR_FULL_TORQUE_RAD
    lines = []
    for f in FINGERS:
        factors = TH_TORQUE_FACTOR if f == "th" else TORQUE_FACTOR
        for j in finger_joints(f):
            idx = int(j[-1])
            t = tq * factors[idx]
            # Weaker joints keep the same lead-to-torque shape: kp scales with the cap.
            lines.append(
                f'<position name="{j}" joint="{j}" kp="{kp * factors[idx]:.5g}" '
                f'forcerange="{-t:.4g} {t:.4g}" forcelimited="true"/>'
            )
    # Arm: x/y hold, z lift by an integrated-velocity servo (reference clamps at actrange).
    # kp 40 kN/m: a held 0.5 kg object sags the lift ~0.1 mm, as stiff as a UR-10's position
    # loop needs to be for the controller's 1 mm arrival tolerance (4 kN/m sagged > 1 mm).
    lines.append('<position name="arm_x" joint="arm_x" kp="40000" forcerange="-300 300"/>')
    lines.append('<position name="arm_y" joint="arm_y" kp="40000" forcerange="-300 300"/>')
    lines.append(
        '<intvelocity name="arm_z" joint="arm_z" kp="40000" actrange="-0.5 0.5" '
        'forcerange="-300 300" ctrlrange="-0.5 0.5"/>'
    )
    return "\n    ".join(lines)


def _sensors_xml() -> str:
    lines = []
    for f in FINGERS:
        # Fingertip: the two strongest contacts with anything (the BioTac feels the table too).
        lines.append(
            f'<contact name="{f}_tipc" geom1="{f}_biotac" num="2" reduce="maxforce" '
            f'data="found force pos normal tangent linvel"/>'
        )
    for f in FINGERS:
        # FSR pad on the proximal phalanx: the net force on it.
        lines.append(
            f'<contact name="{f}_fsrc" geom1="{f}_fsr" num="1" reduce="netforce" data="force"/>'
        )
    for f in FINGERS:
        # Net contact force on the fingertip, world frame: its tangential part shears the skin.
        lines.append(
            f'<contact name="{f}_tipn" geom1="{f}_biotac" num="1" reduce="netforce" data="force"/>'
        )
    # Object: centre of mass (its height is what a lift moves; the body origin of a rolling sphere
    # would rise without any lift) and the body frame's orientation.
    lines.append('<framepos name="obj_pos" objtype="body" objname="object"/>')
    lines.append('<framequat name="obj_quat" objtype="xbody" objname="object"/>')
    lines.append('<contact name="obj_hand" subtree1="arm" body2="object" num="1" data="found"/>')
    lines.append('<contact name="obj_table" geom1="table" body2="object" num="1" data="found"/>')
    return "\n    ".join(lines)


CAMERAS: dict[str, str] = {
    "side": 'pos="0.12 -0.6 0.27" xyaxes="1 0.2 0 -0.05 0.25 1" fovy="48"',
    "front": 'pos="0.45 -0.12 0.25" xyaxes="0.2 1 0 -0.35 0.07 1" fovy="45"',
    "top": 'pos="0.0 -0.05 0.55" xyaxes="1 0 0 0 1 0" fovy="45"',
}
"""The scene's cameras, name -> MJCF attributes: what ``graspctl render --camera`` takes (the CLI
checks a name against these before any scene is built)."""
_CAMERA_LINES = "\n    ".join(f'<camera name="{n}" {a}/>' for n, a in CAMERAS.items())


def build_mjcf(rig: RigProfile, obj: ObjectProfile, placement: Placement) -> str:
    """The whole scene as MJCF text."""
    sim = rig.sim
    palm_quat = _mat_to_quat(palm_to_world(placement.palm_tilt_deg))
    ox, oy = placement.object_xy_m
    hand = "".join(_finger_xml(rig, f) for f in FINGERS if f != "th") + _thumb_xml(rig)
    # Every hand body is gravity-compensated (the arm and the finger servos carry it).
    hand = hand.replace("<body ", '<body gravcomp="1" ')
    return f"""<mujoco model="graspctl_sim_{obj.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{sim.timestep_s:.6g}" cone="elliptic" impratio="{sim.impratio:.6g}"
          noslip_iterations="{sim.noslip_iterations:d}" integrator="implicitfast"
          ls_iterations="20"/>
  <visual>
    <global offwidth="960" offheight="720"/>
    <quality shadowsize="2048"/>
  </visual>
  <default>
    <joint damping="0.04" armature="0.0002" frictionloss="0.002"/>
    <default class="link">
      <geom contype="2" conaffinity="1" condim="4" friction="0.3 0.004 0.0001" density="1100"/>
    </default>
    <default class="skin">
      <geom contype="2" conaffinity="1" condim="4" friction="0.3 0.004 0.0001" density="1100"
            rgba="0.95 0.78 0.6 1"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" density="0"/>
    </default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.42 0.36 0.3" rgb2="0.46 0.4 0.33"/>
    <material name="table" texture="grid" texrepeat="6 6"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.8" rgb2="0.1 0.1 0.15"
             width="64" height="64"/>
  </asset>
  <worldbody>
    <light pos="0.3 -0.3 1.0" dir="-0.3 0.3 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light pos="-0.4 0.2 0.8" dir="0.4 -0.2 -1" diffuse="0.35 0.35 0.35" castshadow="false"/>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.75" rgba="0.3 0.3 0.32 1"
          contype="1" conaffinity="3"/>
    <geom name="table" type="box" size="0.35 0.35 0.02" pos="0.05 0 {TABLE_TOP_Z_M - 0.02}"
          material="table" contype="1" conaffinity="3" condim="6" friction="0.3 0.004 0.002"/>
    {_CAMERA_LINES}
    <body name="arm" pos="{_f(placement.palm_pos_m)}" gravcomp="1">
      <joint name="arm_x" type="slide" axis="1 0 0" damping="500" range="-0.2 0.2"/>
      <joint name="arm_y" type="slide" axis="0 1 0" damping="500" range="-0.2 0.2"/>
      <joint name="arm_z" type="slide" axis="0 0 1" damping="500" range="-0.3 0.5"/>
      <inertial pos="0 0 0" mass="1.5" diaginertia="0.01 0.01 0.01"/>
      <body name="palm" quat="{_f(palm_quat)}" gravcomp="1">
        <geom name="palm" class="link" type="box" size="0.042 0.012 0.046" pos="0 0 0.043"
              rgba="0.2 0.2 0.22 1"/>
        <geom class="visual" type="capsule" size="0.03" fromto="0 0.002 -0.005 0 0.002 -0.16"
              rgba="0.55 0.55 0.58 1"/>
        <geom class="visual" type="cylinder" size="0.045 0.02" pos="0 0.002 -0.18"
              rgba="0.3 0.45 0.65 1"/>
        {hand}
      </body>
    </body>
    <body name="object" pos="{_f((ox, oy, TABLE_TOP_Z_M))}" quat="{_f(_quat_z(placement.yaw_rad))}">
      <freejoint name="object"/>
      {_object_geoms(obj, placement.mass_kg, placement.friction)}
    </body>
  </worldbody>
  <actuator>
    {_actuators_xml(rig)}
  </actuator>
  <sensor>
    {_sensors_xml()}
  </sensor>
</mujoco>
"""
