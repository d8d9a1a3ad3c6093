"""The reference real rig: Shadow hand + BioTac SP over ROS 1, FSR pads on the Arduino, UR arm.

The factory's ``shadow`` backend (see :mod:`graspctl.rig.factory`). rospy and ur_rtde are
imported only inside :func:`build_rig` / :func:`build_tactile` callers' ``connect()``.
"""
