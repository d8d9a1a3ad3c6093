"""Object geometry for the simulator: each shape kind as MuJoCo primitives, its footprint on the
table, and the inertial of an off-centre mass.

The object body's frame has its origin on the table top under the object's axis, z up. A shape is
described in its own frame (:class:`~graspctl.object_shape.ObjectShape`); a lying cylinder or
capsule is that shape turned a quarter turn about the body's y, so its axis lies along the body's
x. Geoms are named ``obj0``, ``obj1``, ... and carry the shares of the trial's mass a uniform
object of that shape would have; a ``com_offset_m`` adds an explicit ``<inertial>`` (the uniform
inertia about the shifted centre of mass).

The placement rules that use these extents (what the arm sees of the object) are in
:mod:`graspctl.rig.sim.placement` and :mod:`graspctl.rig.sim.approach`.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from graspctl.object_shape import ObjectShape

LYING_QUAT = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)
"""A quarter turn about the body's y: the shape's z (its axis) onto the body's x."""
FOOT_FRACTION = 0.45
"""A rounded end standing on the table (an ellipsoid's, a standing capsule's) sits on a flat foot
of this fraction of its radius: a soft end squashes into such a patch, and without one the object
would balance on a point and roll away before the hand arrives."""
FOOT_MASS_SHARE = 0.05
MUG_WALL_M = 0.005
"""Wall of a ceramic mug (5 mm): the handle's share of the mass is its volume over the wall's and
its own, both ceramic (a 12 mm bar handle on an 80 mm mug: ~9 %, about 30 g of a 330 g mug)."""


def _f(v: object) -> str:
    if isinstance(v, (tuple, list, np.ndarray)):
        return " ".join(f"{float(x):.6g}" for x in v)
    return f"{float(v):.6g}"  # type: ignore[arg-type]


def shape_to_body(shape: ObjectShape, v: tuple[float, float, float]) -> np.ndarray:
    """A vector in the shape's own frame, in the object body's frame."""
    x, y, z = v
    if shape.orientation == "lying":
        return np.array([z, y, -x])  # LYING_QUAT: x -> -z, z -> x
    return np.array([x, y, z])


def footprint_support_m(shape: ObjectShape, ux: float, uy: float) -> float:
    """How far the object's footprint reaches from its vertical axis in the horizontal direction
    ``(ux, uy)`` (a unit vector in the body frame): the support function of its outline seen from
    above. Towards the palm this is the object's near half-width."""
    k = shape.kind
    r = shape.radius_m or 0.0
    ax, ay = abs(ux), abs(uy)
    if k in ("sphere", "stemmed_glass") or (k in ("cylinder", "capsule") and not _lying(shape)):
        return r
    if k == "cylinder":  # lying: a rectangle, its length along x
        assert shape.height_m is not None
        return 0.5 * shape.height_m * ax + r * ay
    if k == "capsule":  # lying: a stadium, its length along x
        assert shape.length_m is not None
        return (0.5 * shape.length_m - r) * ax + r
    if k == "mug":
        # Body circle and the handle's bar (a stadium along +x at y = 0).
        assert shape.handle_width_m is not None and shape.handle_radius_m is not None
        hr = shape.handle_radius_m
        bar = max((r - hr) * ux, (r + shape.handle_width_m - hr) * ux) + hr
        return max(r, bar)
    assert shape.size_m is not None
    hx, hy = shape.size_m[0] / 2, shape.size_m[1] / 2
    if k == "ellipsoid":
        # Support function of an ellipse with semi-axes hx, hy.
        return math.hypot(hx * ax, hy * ay)
    if k == "rounded_box":
        assert shape.corner_radius_m is not None
        rc = shape.corner_radius_m
        return (hx - rc) * ax + (hy - rc) * ay + rc
    return hx * ax + hy * ay  # box: its corner furthest that way


def footprint_size_m(shape: ObjectShape) -> tuple[float, float]:
    """The footprint's full extents along the body's x and y (the mug's without its handle)."""
    return (2 * footprint_support_m(shape, 1.0, 0.0), 2 * footprint_support_m(shape, 0.0, 1.0))


def _lying(shape: ObjectShape) -> bool:
    return shape.orientation == "lying"


# ------------------------------------------------------------------------------------ MJCF ---


def object_geoms(shape: ObjectShape, mass: float, common: str) -> str:
    """The object's geoms (``common``: their shared contact and colour attributes), and an
    ``<inertial>`` where the profile moves the centre of mass."""
    geoms = _geoms(shape, mass, common)
    if shape.com_offset_m is None:
        return geoms
    m, ipos, iquat, inertia = _uniform_inertial(geoms)
    pos = np.array(ipos) + shape_to_body(shape, shape.com_offset_m)
    # The uniform body's inertia about the moved centre: the offset models mass settled to one
    # side (liquid, a heavy head), which a rigid body keeps; mass and inertia stay those of the
    # shape, so they satisfy MuJoCo's triangle inequality as before.
    return (
        f'<inertial pos="{_f(pos)}" quat="{_f(iquat)}" mass="{m:.6g}" '
        f'diaginertia="{_f(inertia)}"/>\n{geoms}'
    )


@functools.lru_cache(maxsize=64)
def _uniform_inertial(
    geoms: str,
) -> tuple[float, tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """Mass, centre, principal axes and moments of the body the geoms make (MuJoCo's own sums)."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(
        f'<mujoco><worldbody><body name="o"><freejoint/>{geoms}</body></worldbody></mujoco>'
    )
    b = m.body("o").id
    return (
        float(m.body_mass[b]),
        tuple(float(x) for x in m.body_ipos[b]),
        tuple(float(x) for x in m.body_iquat[b]),
        tuple(float(x) for x in m.body_inertia[b]),
    )


Part = tuple[str, str, float]
"""(geom type, placement attributes (``size`` with ``pos`` or ``fromto``), share of the mass)."""


def _geoms(shape: ObjectShape, mass: float, common: str) -> str:
    parts = _parts(shape)
    return "\n".join(
        f'<geom name="obj{i}" type="{kind}" {where} mass="{mass * share:.5g}" {common}/>'
        for i, (kind, where, share) in enumerate(parts)
    )


def _parts(shape: ObjectShape) -> list[Part]:
    s = shape
    if s.kind == "cylinder":
        assert s.radius_m is not None and s.height_m is not None
        if _lying(s):
            a = s.height_m / 2
            return [("cylinder", f'size="{_f(s.radius_m)}" fromto="{_axis_x(a, s.radius_m)}"', 1)]
        return [
            (
                "cylinder",
                f'size="{_f((s.radius_m, s.height_m / 2))}" pos="0 0 {_f(s.height_m / 2)}"',
                1.0,
            )
        ]
    if s.kind == "sphere":
        assert s.radius_m is not None
        return [("sphere", f'size="{_f(s.radius_m)}" pos="0 0 {_f(s.radius_m)}"', 1.0)]
    if s.kind == "box":
        assert s.size_m is not None
        half = tuple(x / 2 for x in s.size_m)
        return [("box", f'size="{_f(half)}" pos="0 0 {_f(half[2])}"', 1.0)]
    if s.kind == "ellipsoid":
        assert s.size_m is not None
        half = tuple(x / 2 for x in s.size_m)
        return [
            ("ellipsoid", f'size="{_f(half)}" pos="0 0 {_f(half[2])}"', 1.0 - FOOT_MASS_SHARE),
            _foot(min(half[0], half[1]), half[2]),
        ]
    if s.kind == "capsule":
        return _capsule(s)
    if s.kind == "rounded_box":
        return _rounded_box(s)
    if s.kind == "mug":
        return _mug(s)
    return _stemmed_glass(s)


def _axis_x(a: float, z: float) -> str:
    """``fromto`` of a segment along the body's x, half-length ``a``, at height ``z``."""
    return _f((-a, 0.0, z, a, 0.0, z))


def _foot(r: float, rz: float) -> Part:
    """The flat foot under a rounded end of horizontal radius ``r`` and vertical half-axis
    ``rz``: a cylinder as high as where the shell meets the foot's rim."""
    k = FOOT_FRACTION
    foot_r = k * r
    foot_h = rz * (1.0 - math.sqrt(1.0 - k * k))
    return (
        "cylinder",
        f'size="{_f((foot_r, foot_h / 2))}" pos="0 0 {_f(foot_h / 2)}"',
        FOOT_MASS_SHARE,
    )


def _capsule(s: ObjectShape) -> list[Part]:
    assert s.radius_m is not None and s.length_m is not None
    r, a = s.radius_m, s.length_m / 2 - s.radius_m  # a: half the straight part
    if _lying(s):
        # On its side it rests on a line, like a lying cylinder; it rolls as freely.
        return [("capsule", f'size="{_f(r)}" fromto="{_axis_x(a, r)}"', 1.0)]
    half = s.length_m / 2
    return [
        ("capsule", f'size="{_f((r, a))}" pos="0 0 {_f(half)}"', 1.0 - FOOT_MASS_SHARE),
        _foot(r, r),
    ]


def _rounded_box(s: ObjectShape) -> list[Part]:
    """Two crossed boxes and a cylinder at each vertical edge: exactly the rounded prism's
    surface (flat faces, round edges). Shares of the mass by the area each adds to the
    footprint, so the total and the centre are the uniform prism's."""
    assert s.size_m is not None and s.corner_radius_m is not None
    hx, hy, hz = (x / 2 for x in s.size_m)
    rc = s.corner_radius_m
    area = 4 * hx * hy - (4 - math.pi) * rc * rc
    parts: list[Part] = [
        ("box", f'size="{_f((hx - rc, hy, hz))}" pos="0 0 {_f(hz)}"', 4 * (hx - rc) * hy / area),
        ("box", f'size="{_f((hx, hy - rc, hz))}" pos="0 0 {_f(hz)}"', 4 * rc * (hy - rc) / area),
    ]
    for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        pos = (sx * (hx - rc), sy * (hy - rc), hz)
        parts.append(
            ("cylinder", f'size="{_f((rc, hz))}" pos="{_f(pos)}"', 0.25 * math.pi * rc * rc / area)
        )
    return parts


def _mug(s: ObjectShape) -> list[Part]:
    """A cylinder body and a handle of three capsules (two arms from the wall, one upright bar)
    on the body's +x side, centred on its mid-height; the capsules' round ends give the handle's
    outer edge at ``radius + handle_width`` and its outer height ``handle_height``."""
    assert s.radius_m is not None and s.height_m is not None
    assert s.handle_width_m and s.handle_height_m and s.handle_radius_m
    r, h, hr = s.radius_m, s.height_m, s.handle_radius_m
    x_in, x_out = r - hr, r + s.handle_width_m - hr
    z_top, z_bot = h / 2 + s.handle_height_m / 2 - hr, h / 2 - s.handle_height_m / 2 + hr
    arm, bar = x_out - x_in, z_top - z_bot
    handle_vol = math.pi * hr * hr * (2 * arm + bar)
    wall_vol = (2 * math.pi * r * h + math.pi * r * r) * MUG_WALL_M
    handle = handle_vol / (handle_vol + wall_vol)
    length = 2 * arm + bar
    return [
        ("cylinder", f'size="{_f((r, h / 2))}" pos="0 0 {_f(h / 2)}"', 1.0 - handle),
        ("capsule", f'size="{_f(hr)}" fromto="{_f((x_in, 0, z_top, x_out, 0, z_top))}"',
         handle * arm / length),
        ("capsule", f'size="{_f(hr)}" fromto="{_f((x_in, 0, z_bot, x_out, 0, z_bot))}"',
         handle * arm / length),
        ("capsule", f'size="{_f(hr)}" fromto="{_f((x_out, 0, z_bot, x_out, 0, z_top))}"',
         handle * bar / length),
    ]  # fmt: skip


def _stemmed_glass(s: ObjectShape) -> list[Part]:
    """Foot disc, stem, bowl (a cylinder with a rounded bottom), as one rigid body."""
    assert s.radius_m and s.height_m and s.stem_radius_m and s.stem_height_m and s.base_radius_m
    foot_h = 0.004
    bowl_z0 = s.stem_height_m
    rows = [
        ("cylinder", (s.base_radius_m, foot_h / 2), (0, 0, foot_h / 2), 0.25),
        ("cylinder", (s.stem_radius_m, s.stem_height_m / 2), (0, 0, s.stem_height_m / 2), 0.15),
        ("cylinder", (s.radius_m, 0.35 * s.height_m), (0, 0, bowl_z0 + 0.65 * s.height_m), 0.45),
        (
            "ellipsoid",
            (s.radius_m, s.radius_m, 0.3 * s.height_m),
            (0, 0, bowl_z0 + 0.3 * s.height_m),
            0.15,
        ),
    ]
    return [(kind, f'size="{_f(size)}" pos="{_f(pos)}"', share) for kind, size, pos, share in rows]
