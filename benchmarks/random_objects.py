"""Random object profiles for the quality benchmark (``bench_quality.py --set random``).

Every named object set is a fixed handful, and the controller is judged on objects nobody has
seen. So this draws a new set per run, from an object seed printed with the results: every
shape kind of ``graspctl/object_shape.py`` (standing and lying, a mug's handle), with sizes of
things a hand picks up (30-200 mm), masses from a density of 150-1100 kg/m^3 (30-700 g),
friction 0.35-0.9, and one in four soft. ``large`` draws only objects too big to wrap side-on
(80-130 mm deep: big boxes, balls, tubs), the class the ``tips`` grip is for.

Each profile's name says its kind (``r<seed>_<k>_<kind>``), so the benchmark can report by
class. The ranges are this file's choice, written down here; they are not fitted to any
result. Nothing in graspctl reads these files: they are objects like any user's profile.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from pathlib import Path

Draw = Callable[[random.Random], tuple[str, float]]
"""A kind's draw: (the profile's ``shape:`` flow mapping, the solid's volume in m^3)."""


def _cylinder(r: random.Random) -> tuple[str, float]:
    rad, h = r.uniform(0.012, 0.05), r.uniform(0.03, 0.2)
    return f"{{kind: cylinder, radius_m: {rad:.4f}, height_m: {h:.4f}}}", math.pi * rad**2 * h


def _cylinder_lying(r: random.Random) -> tuple[str, float]:
    rad, h = r.uniform(0.012, 0.045), r.uniform(0.08, 0.2)
    shape = f"{{kind: cylinder, radius_m: {rad:.4f}, height_m: {h:.4f}, orientation: lying}}"
    return shape, math.pi * rad**2 * h


def _capsule_volume(rad: float, length: float) -> float:
    return math.pi * rad**2 * (length - 2 * rad) + 4 / 3 * math.pi * rad**3


def _capsule(r: random.Random) -> tuple[str, float]:
    rad = r.uniform(0.015, 0.04)
    length = r.uniform(2 * rad + 0.03, 0.2)
    shape = f"{{kind: capsule, radius_m: {rad:.4f}, length_m: {length:.4f}}}"
    return shape, _capsule_volume(rad, length)


def _capsule_lying(r: random.Random) -> tuple[str, float]:
    rad = r.uniform(0.012, 0.04)
    length = r.uniform(max(0.08, 2 * rad + 0.02), 0.2)
    shape = f"{{kind: capsule, radius_m: {rad:.4f}, length_m: {length:.4f}, orientation: lying}}"
    return shape, _capsule_volume(rad, length)


def _sphere(r: random.Random) -> tuple[str, float]:
    rad = r.uniform(0.025, 0.065)
    return f"{{kind: sphere, radius_m: {rad:.4f}}}", 4 / 3 * math.pi * rad**3


def _box(r: random.Random) -> tuple[str, float]:
    x, y, z = r.uniform(0.02, 0.11), r.uniform(0.03, 0.12), r.uniform(0.03, 0.2)
    return f"{{kind: box, size_m: [{x:.4f}, {y:.4f}, {z:.4f}]}}", x * y * z


def _rounded_box(r: random.Random) -> tuple[str, float]:
    x, y, z = r.uniform(0.03, 0.1), r.uniform(0.03, 0.09), r.uniform(0.03, 0.18)
    c = r.uniform(0.004, min(x, y) / 2.5)
    shape = f"{{kind: rounded_box, size_m: [{x:.4f}, {y:.4f}, {z:.4f}], corner_radius_m: {c:.4f}}}"
    return shape, x * y * z


def _ellipsoid(r: random.Random) -> tuple[str, float]:
    x, y, z = r.uniform(0.04, 0.1), r.uniform(0.04, 0.09), r.uniform(0.05, 0.19)
    return f"{{kind: ellipsoid, size_m: [{x:.4f}, {y:.4f}, {z:.4f}]}}", math.pi / 6 * x * y * z


def _mug(r: random.Random) -> tuple[str, float]:
    rad, h = r.uniform(0.025, 0.045), r.uniform(0.05, 0.11)
    hw, hh, hr = (
        r.uniform(0.015, 0.035),
        r.uniform(0.03, min(0.08, 0.8 * h)),
        r.uniform(0.003, 0.007),
    )
    shape = (
        f"{{kind: mug, radius_m: {rad:.4f}, height_m: {h:.4f}, handle_width_m: {hw:.4f}, "
        f"handle_height_m: {hh:.4f}, handle_radius_m: {hr:.4f}}}"
    )
    return shape, 0.3 * math.pi * rad**2 * h  # a hollow body: about a third of the solid


def _large_box(r: random.Random) -> tuple[str, float]:
    x, y, z = r.uniform(0.08, 0.12), r.uniform(0.085, 0.13), r.uniform(0.07, 0.2)
    return f"{{kind: box, size_m: [{x:.4f}, {y:.4f}, {z:.4f}]}}", x * y * z


def _large_sphere(r: random.Random) -> tuple[str, float]:
    rad = r.uniform(0.043, 0.065)
    return f"{{kind: sphere, radius_m: {rad:.4f}}}", 4 / 3 * math.pi * rad**3


def _large_cylinder(r: random.Random) -> tuple[str, float]:
    rad, h = r.uniform(0.043, 0.06), r.uniform(0.07, 0.2)
    return f"{{kind: cylinder, radius_m: {rad:.4f}, height_m: {h:.4f}}}", math.pi * rad**2 * h


KINDS: dict[str, Draw] = {
    "cylinder": _cylinder,
    "cylinder_lying": _cylinder_lying,
    "capsule": _capsule,
    "capsule_lying": _capsule_lying,
    "sphere": _sphere,
    "box": _box,
    "rounded_box": _rounded_box,
    "ellipsoid": _ellipsoid,
    "mug": _mug,
}
LARGE_KINDS: dict[str, Draw] = {
    "box": _large_box,
    "sphere": _large_sphere,
    "cylinder": _large_cylinder,
}


def write_random_objects(
    folder: Path, object_seed: int, count: int, large: bool = False
) -> list[Path]:
    """``count`` random object profiles in ``folder``, the same for the same ``object_seed``."""
    rng = random.Random(object_seed)
    kinds = LARGE_KINDS if large else KINDS
    names = sorted(kinds)
    folder.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    for k in range(count):
        kind = names[k % len(names)] if k < len(names) else rng.choice(names)
        shape, volume = kinds[kind](rng)
        soft = kind != "mug" and rng.random() < 0.25
        mass = min(max(volume * rng.uniform(150, 1100), 0.03), 0.7)
        friction = rng.uniform(0.35, 0.9)
        stiffness = f"{rng.uniform(800, 6000):.0f}.0" if soft else "null"
        name = f"r{object_seed}_{k:02d}_{'large_' if large else ''}{kind}"
        path = folder / f"{name}.yaml"
        path.write_text(
            "schema_version: 1\n"
            f"name: {name}\n"
            f"label: random {kind} (benchmarks/random_objects.py, object seed {object_seed})\n"
            f"shape: {shape}\n"
            f"mass_kg: {mass:.3f}\n"
            f"friction: {friction:.2f}\n"
            f"material: {'soft' if soft else 'hard'}\n"
            f"compliance: {{stiffness_n_per_m: {stiffness}}}\n"
            f"randomise: {{mass_kg: [{0.85 * mass:.3f}, {1.15 * mass:.3f}], friction: "
            f"[{max(0.2, friction - 0.1):.2f}, {friction + 0.1:.2f}], offset_m: 0.02, "
            "yaw_deg: [-180, 180]}\n"
        )
        out.append(path)
    return out


def kind_of(name: str) -> str:
    """The class a generated profile's name records (``r<seed>_<k>_<kind>``)."""
    return name.split("_", 2)[2] if name.startswith("r") and name.count("_") >= 2 else name
