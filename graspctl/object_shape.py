"""An object's shape in its profile (``shape:``): the kinds, their size fields, and the checks.

The simulator builds each kind from MuJoCo primitives (:mod:`graspctl.rig.sim.shapes`); what each
field means is in docs/sensors.md, "Object shapes". Kept apart from :mod:`graspctl.profiles`, which
re-exports it, so that module stays a readable size.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from graspctl.config import Problems, rng

ShapeKind = Literal[
    "cylinder", "sphere", "box", "ellipsoid", "stemmed_glass", "capsule", "rounded_box", "mug"
]
Orientation = Literal["standing", "lying"]

_NEEDS: dict[str, tuple[str, ...]] = {
    "cylinder": ("radius_m", "height_m"),
    "sphere": ("radius_m",),
    "box": ("size_m",),
    "ellipsoid": ("size_m",),
    "stemmed_glass": ("radius_m", "height_m", "stem_radius_m", "stem_height_m", "base_radius_m"),
    "capsule": ("radius_m", "length_m"),
    "rounded_box": ("size_m", "corner_radius_m"),
    "mug": ("radius_m", "height_m", "handle_width_m", "handle_height_m", "handle_radius_m"),
}
_SIZE_FIELDS = tuple(dict.fromkeys(f for need in _NEEDS.values() for f in need))
LYING_KINDS = ("cylinder", "capsule")
"""Kinds that may lie on their side (``orientation: lying``): their axis is then horizontal."""


@dataclass(frozen=True)
class ObjectShape:
    """An object's geometry in its own frame: z up for a standing object and along the axis of a
    cylinder, capsule or mug, origin on the axis. A lying cylinder or capsule is this shape turned
    so its axis lies along the object body's x (docs/sensors.md, "Object shapes")."""

    kind: ShapeKind
    radius_m: float | None = field(default=None, metadata=rng(0.001, 0.5))
    height_m: float | None = field(default=None, metadata=rng(0.001, 1.0))
    size_m: tuple[float, float, float] | None = field(default=None, metadata=rng(0.001, 1.0))
    """Full extents (box, rounded_box) or full axis lengths (ellipsoid), x y z."""
    stem_radius_m: float | None = field(default=None, metadata=rng(0.001, 0.1))
    stem_height_m: float | None = field(default=None, metadata=rng(0.001, 0.5))
    base_radius_m: float | None = field(default=None, metadata=rng(0.001, 0.2))
    length_m: float | None = field(default=None, metadata=rng(0.002, 1.0))
    """Capsule: full length, end cap to end cap."""
    corner_radius_m: float | None = field(default=None, metadata=rng(0.0005, 0.1))
    """Rounded box: radius of its four vertical edges."""
    handle_width_m: float | None = field(default=None, metadata=rng(0.002, 0.2))
    """Mug: how far the handle stands out from the body's wall (outer edge)."""
    handle_height_m: float | None = field(default=None, metadata=rng(0.002, 0.5))
    """Mug: the handle's outer vertical extent, centred on the body's mid-height."""
    handle_radius_m: float | None = field(default=None, metadata=rng(0.001, 0.03))
    """Mug: radius of the handle's bar."""
    orientation: Orientation = "standing"
    """``lying``: a cylinder or capsule on its side (a can or a torch on the table)."""
    com_offset_m: tuple[float, float, float] | None = field(default=None, metadata=rng(-0.5, 0.5))
    """Off-centre mass: the centre of mass this far from a uniform object's, x y z in the shape's
    own frame (a half-full bottle lying down: along z, towards its base)."""

    def validate(self) -> Problems:
        need = _NEEDS[self.kind]
        missing = [(n, f"required for kind {self.kind}") for n in need if getattr(self, n) is None]
        unused = [
            (n, f"not used by kind {self.kind}; it takes {', '.join(need)}")
            for n in _SIZE_FIELDS
            if n not in need and getattr(self, n) is not None
        ]
        problems = missing + unused
        if self.orientation == "lying" and self.kind not in LYING_KINDS:
            problems.append(
                ("orientation", f"lying is for kinds {', '.join(LYING_KINDS)}; use standing")
            )
        if problems:
            return problems
        return self._proportions() + self._com_problem()

    def _proportions(self) -> list[tuple[str, str]]:
        """Sizes that MuJoCo could not build or that no object has."""
        out: list[tuple[str, str]] = []
        if self.kind == "capsule":
            assert self.radius_m is not None and self.length_m is not None
            if self.length_m <= 2 * self.radius_m:
                out.append(("length_m", f"{self.length_m} must exceed 2 * radius_m (its caps)"))
        elif self.kind == "rounded_box":
            assert self.size_m is not None and self.corner_radius_m is not None
            half = 0.5 * min(self.size_m[0], self.size_m[1])
            if self.corner_radius_m >= half:
                says = f"must be under {half:g}, half the shorter side of size_m"
                out.append(("corner_radius_m", f"{self.corner_radius_m} {says}"))
        elif self.kind == "mug":
            assert self.height_m is not None and self.handle_radius_m is not None
            assert self.handle_width_m is not None and self.handle_height_m is not None
            bar = 2 * self.handle_radius_m
            if self.handle_height_m > self.height_m:
                out.append(
                    ("handle_height_m", f"{self.handle_height_m} exceeds height_m {self.height_m}")
                )
            for name in ("handle_width_m", "handle_height_m"):
                if getattr(self, name) <= bar:
                    out.append((name, f"{getattr(self, name)} must exceed 2 * handle_radius_m"))
        return out

    def _com_problem(self) -> list[tuple[str, str]]:
        if self.com_offset_m is None:
            return []
        half = self.half_extents_m()
        if all(abs(o) < h for o, h in zip(self.com_offset_m, half, strict=True)):
            return []
        shown = ", ".join(f"{h:.4g}" for h in half)
        return [("com_offset_m", f"must lie inside the object: each axis within +-[{shown}]")]

    def half_extents_m(self) -> tuple[float, float, float]:
        """Half the bounding box in the shape's own frame (a mug's handle side included)."""
        r = self.radius_m or 0.0
        if self.kind in ("box", "ellipsoid", "rounded_box"):
            assert self.size_m is not None
            return (self.size_m[0] / 2, self.size_m[1] / 2, self.size_m[2] / 2)
        if self.kind == "sphere":
            return (r, r, r)
        if self.kind == "capsule":
            assert self.length_m is not None
            return (r, r, self.length_m / 2)
        if self.kind == "stemmed_glass":
            assert self.base_radius_m is not None
            wide = max(r, self.base_radius_m)
            return (wide, wide, self.height_extent_standing_m() / 2)
        assert self.height_m is not None
        if self.kind == "mug":
            assert self.handle_width_m is not None
            return (r + self.handle_width_m, r, self.height_m / 2)
        return (r, r, self.height_m / 2)

    def height_extent_standing_m(self) -> float:
        """The shape's extent along its own z (its height when it stands)."""
        if self.kind == "cylinder" or self.kind == "mug":
            assert self.height_m is not None
            return self.height_m
        if self.kind == "sphere":
            assert self.radius_m is not None
            return 2 * self.radius_m
        if self.kind in ("box", "ellipsoid", "rounded_box"):
            assert self.size_m is not None
            return self.size_m[2]
        if self.kind == "capsule":
            assert self.length_m is not None
            return self.length_m
        assert self.height_m is not None and self.stem_height_m is not None
        return self.height_m + self.stem_height_m

    def height_extent_m(self) -> float:
        """Total height of the object as it stands or lies on the table."""
        if self.orientation == "lying":
            assert self.radius_m is not None
            return 2 * self.radius_m
        return self.height_extent_standing_m()
