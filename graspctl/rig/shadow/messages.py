"""Shadow's BioTac messages, generated with genpy from the definitions shipped in ``msg/``.

``sr_robot_msgs`` is not packaged for Debian or PyPI, so graspctl ships the two ``.msg`` files of
the Shadow release that current hands run and generates the Python classes at import with genpy
(the generator catkin itself runs). ROS 1 only connects a subscriber to a publisher whose
definition has the same md5sum, so these sums are the contract (asserted in
tests/ros/test_messages.py):

- ``sr_robot_msgs/Biotac``    ``5c3a5147c01f3b197dcc35a05634125f``
- ``sr_robot_msgs/BiotacAll`` ``0022d8afb0897596a0c41f523836ee37``

Older Shadow releases published other definitions (other sums); the backend subscribes with
``rospy.AnyMsg`` first and names the publisher's sum when it differs, instead of a silent
never-connecting subscriber.

If a real ``sr_robot_msgs`` is importable (a lab's catkin workspace) and its sums match, it is
used as is; otherwise the generated classes are registered as ``sr_robot_msgs.msg``, because the
generated BiotacAll refers to ``sr_robot_msgs.msg.Biotac`` by module path.
"""

from __future__ import annotations

import sys
import types
from functools import cache
from pathlib import Path
from typing import Any

MSG_DIR = Path(__file__).resolve().parent / "msg"
BIOTAC_MD5 = "5c3a5147c01f3b197dcc35a05634125f"
BIOTAC_ALL_MD5 = "0022d8afb0897596a0c41f523836ee37"
BIOTAC_ALL_TYPE = "sr_robot_msgs/BiotacAll"
# std_msgs/Header as ROS 1 defines it; Debian's python3-std-msgs ships only the generated classes.
_HEADER_MSG = "uint32 seq\ntime stamp\nstring frame_id\n"


def _generate() -> tuple[type[Any], type[Any]]:
    import genmsg
    import genmsg.msg_loader as loader
    import genpy.generator as generator

    ctx = genmsg.MsgContext.create_default()
    header = loader.load_msg_from_string(ctx, _HEADER_MSG, "std_msgs/Header")
    ctx.register("std_msgs/Header", header)
    specs = []
    for name in ("Biotac", "BiotacAll"):
        full = f"sr_robot_msgs/{name}"
        spec = loader.load_msg_from_file(ctx, str(MSG_DIR / f"{name}.msg"), full)
        ctx.register(full, spec)
        specs.append((name, spec))
    for _, spec in specs:
        loader.load_depends(ctx, spec, {})
    pkg = types.ModuleType("sr_robot_msgs")
    mod = types.ModuleType("sr_robot_msgs.msg")
    pkg.msg = mod  # type: ignore[attr-defined]
    sys.modules.setdefault("sr_robot_msgs", pkg)
    sys.modules["sr_robot_msgs.msg"] = mod
    for name, spec in specs:
        src = "\n".join(generator.msg_generator(ctx, spec, {}))
        exec(compile(src, f"<genpy sr_robot_msgs/{name}>", "exec"), mod.__dict__)
    return mod.Biotac, mod.BiotacAll


@cache
def biotac_classes() -> tuple[type[Any], type[Any]]:
    """``(Biotac, BiotacAll)`` message classes with the sums above (needs genpy: ROS 1 installed)."""
    try:
        from sr_robot_msgs.msg import Biotac, BiotacAll  # a lab's own build

        if Biotac._md5sum == BIOTAC_MD5 and BiotacAll._md5sum == BIOTAC_ALL_MD5:
            return Biotac, BiotacAll
    except ImportError:
        pass
    return _generate()
