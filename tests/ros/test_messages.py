"""The shipped BioTac definitions: md5sums as Shadow's driver publishes them, and a round trip.

No ROS master is needed; only genpy (Debian's python3-genpy, see .ci/install-ros).
"""

from __future__ import annotations

import io
import os

import pytest

if os.environ.get("CI") != "true":
    pytest.importorskip("genpy", reason="ROS 1 Python packages not installed (.ci/install-ros)")


def test_md5sums_match_shadow() -> None:
    from graspctl.rig.shadow.messages import BIOTAC_ALL_MD5, BIOTAC_MD5, biotac_classes

    biotac, biotac_all = biotac_classes()
    assert biotac._md5sum == BIOTAC_MD5 == "5c3a5147c01f3b197dcc35a05634125f"
    assert biotac_all._md5sum == BIOTAC_ALL_MD5 == "0022d8afb0897596a0c41f523836ee37"
    assert biotac_all._type == "sr_robot_msgs/BiotacAll"
    assert biotac_all._has_header


def test_md5_follows_the_definition() -> None:
    """The sum is computed from the text: a changed field gives another sum (so the test above
    is not comparing constants with themselves)."""
    import genmsg
    import genmsg.msg_loader as loader

    from graspctl.rig.shadow.messages import MSG_DIR

    ctx = genmsg.MsgContext.create_default()
    text = (MSG_DIR / "Biotac.msg").read_text().replace("int16 tdc", "int32 tdc")
    spec = loader.load_msg_from_string(ctx, text, "sr_robot_msgs/Biotac")
    ctx.register("sr_robot_msgs/Biotac", spec)
    assert genmsg.compute_md5(ctx, spec) != "5c3a5147c01f3b197dcc35a05634125f"


def test_round_trip_keeps_every_pac_sample() -> None:
    import genpy

    from graspctl.rig.shadow.messages import biotac_classes

    biotac, biotac_all = biotac_classes()
    msg = biotac_all()
    msg.header.stamp = genpy.Time(12, 345)
    for i, t in enumerate(msg.tactiles):
        t.pdc = 2500 + i
        t.pac = list(range(i, i + 22))
        t.electrodes = [3000 + i] * 24
    buf = io.BytesIO()
    msg.serialize(buf)
    back = biotac_all().deserialize(buf.getvalue())
    assert back.header.stamp == genpy.Time(12, 345)
    assert [t.pdc for t in back.tactiles] == [2500, 2501, 2502, 2503, 2504]
    assert list(back.tactiles[3].pac) == list(range(3, 25))
    assert len(back.tactiles[4].electrodes) == 24
