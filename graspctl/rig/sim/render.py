"""Offscreen PNG frames of the simulated scene (MuJoCo's renderer, no window).

MuJoCo needs an OpenGL platform for offscreen rendering. ``MUJOCO_GL`` picks it; when it is not
set, this module tries EGL (GPU or Mesa's EGL: ``libegl1`` / ``libegl-mesa0`` on Debian/Ubuntu)
and then OSMesa (pure software: ``libosmesa6``). It must be chosen before ``mujoco`` creates a
context, so :func:`render_png` probes in a child process once when no backend is set. The physics
never needs any of this.
"""

from __future__ import annotations

import contextlib
import os
import struct
import subprocess
import sys
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from graspctl.errors import GraspctlError, ProfileError, RigError

_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 8, 8)\n"
    "d = mujoco.MjData(m); r.update_scene(d); r.render()\n"
)
_chosen: str | None = None


def _install(backend: str) -> None:
    """Make mujoco.Renderer use ``backend``'s GL context even if mujoco is already imported.

    ``mujoco`` reads ``MUJOCO_GL`` once, at import; without it Linux gets GLFW, which needs an X
    display. Swapping the context class before a Renderer is made is enough.
    """
    import importlib

    from mujoco.rendering.classic import gl_context

    mod = importlib.import_module(f"mujoco.{backend}")
    gl_context.GLContext = mod.GLContext  # type: ignore[attr-defined, unused-ignore]


def choose_gl_backend() -> str:
    """Use ``MUJOCO_GL`` if set, else the first of egl, osmesa that renders; RigError if none."""
    global _chosen
    if _chosen is not None:
        return _chosen
    if os.environ.get("MUJOCO_GL"):
        _chosen = os.environ["MUJOCO_GL"]
        return _chosen
    for backend in ("egl", "osmesa"):
        env = dict(os.environ, MUJOCO_GL=backend)
        env.pop("PYOPENGL_PLATFORM", None)
        try:
            ok = (
                subprocess.run(
                    [sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=60
                ).returncode
                == 0
            )
        except (OSError, subprocess.TimeoutExpired):
            ok = False
        if ok:
            try:
                _install(backend)
            except (ImportError, OSError, AttributeError):
                continue
            _chosen = backend
            return backend
    raise RigError(
        "offscreen rendering needs EGL or OSMesa and neither works here; install one "
        "(Debian/Ubuntu: apt-get install libegl1 libegl-mesa0, or libosmesa6) or set MUJOCO_GL"
    )


def write_png(path: Path, rgb: npt.NDArray[np.uint8]) -> Path:
    """Write an (h, w, 3) uint8 image as PNG (zlib only, no imaging library needed)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        body = tag + data
        return (
            struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)
        )

    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(png)
    except OSError as e:
        raise GraspctlError(f"{path}: cannot write the frame: {e.strerror or e}") from None
    return path


class SceneRenderer:
    """One offscreen renderer for a model, reused across frames."""

    def __init__(self, model: Any, width: int = 640, height: int = 480) -> None:
        choose_gl_backend()
        import mujoco

        try:
            self._r = mujoco.Renderer(model, height, width)
        except Exception as e:  # GL context failures come as various exception types
            raise RigError(f"cannot open an offscreen renderer: {e}") from None

    def rgb(self, data: Any, camera: str = "side") -> npt.NDArray[np.uint8]:
        self._r.update_scene(data, camera=camera)
        return np.asarray(self._r.render(), dtype=np.uint8)

    def close(self) -> None:
        self._r.close()


def render_png(
    model: Any, data: Any, path: Path, camera: str = "side", width: int = 640, height: int = 480
) -> Path:
    """Render the scene as it is now from ``camera`` into ``path``."""
    r = SceneRenderer(model, width, height)
    try:
        return write_png(path, r.rgb(data, camera))
    finally:
        r.close()


def check_cameras(model: Any, cameras: Sequence[str]) -> None:
    """Each of ``cameras`` is one of ``model``'s, else one line naming the option and those it
    has (a usage error: exit 2, not a rig fault)."""
    names = {model.camera(i).name for i in range(model.ncam)}
    bad = [c for c in cameras if c not in names]
    if bad:
        raise ProfileError(
            "--camera", None, f"unknown camera {bad[0]!r}; use: {', '.join(sorted(names))}"
        )


class FrameGrabber:
    """Render PNGs at given simulated times of *any* trial that drives ``rig.clock``.

    It wraps the rig's ``clock.wait_until`` so that the physics stops exactly at each requested
    time and the scene is rendered there; the trial loop (scripted, or the real controller's)
    does not know. Use as a context manager; :attr:`written` lists the files.
    """

    def __init__(
        self,
        rig: Any,
        times_s: list[float],
        out_dir: Path,
        cameras: list[str],
        prefix: str,
        width: int = 640,
        height: int = 480,
    ) -> None:
        self._rig = rig
        self._times = sorted(int(round(t * 1e9)) for t in times_s)
        self._out = Path(out_dir)
        self._cams = cameras
        self._prefix = prefix
        self._wh = (width, height)
        self.written: list[Path] = []
        self._r: SceneRenderer | None = None
        self._orig: Any = None

    def __enter__(self) -> FrameGrabber:
        m, _ = self._rig.physics
        self._r = SceneRenderer(m, *self._wh)
        clock = self._rig.clock
        self._orig = clock.wait_until
        clock.wait_until = self._wait  # type: ignore[method-assign, unused-ignore]
        self._grab_due()
        return self

    def _grab_due(self, every: bool = False) -> None:
        now = self._rig.clock.now_ns()
        while self._times and (every or self._times[0] <= now):
            t = self._times.pop(0)
            _, d = self._rig.physics
            assert self._r is not None
            for cam in self._cams:
                p = self._out / f"{self._prefix}_{cam}_t{t / 1e9:06.2f}.png"
                self.written.append(write_png(p, self._r.rgb(d, cam)))

    def _wait(self, t_ns: int) -> None:
        while self._times and self._times[0] <= t_ns:
            self._orig(self._times[0])
            self._grab_due()
        self._orig(t_ns)

    def finish(self) -> list[float]:
        """Render every time still asked for (the trial ended before it) in the state it ended
        in, as the log renderer draws a time past a log's end; those times (s) are returned."""
        now = self._rig.clock.now_ns()
        late = [t / 1e9 for t in self._times if t > now]
        self._grab_due(every=True)
        return late

    def __exit__(self, *exc: object) -> None:
        if self._orig is not None:
            self._rig.clock.wait_until = self._orig  # type: ignore[method-assign, unused-ignore]
            with contextlib.suppress(AttributeError):
                del self._rig.clock.wait_until
        if self._r is not None:
            self._r.close()
