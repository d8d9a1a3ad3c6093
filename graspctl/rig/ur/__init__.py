"""The UR arm: state over RTDE with the real ``ur_rtde`` library, motion as URScript.

See :mod:`graspctl.rig.ur.arm` (the backend) and :mod:`graspctl.rig.ur.rtde_wire` (the RTDE
protocol: a server for the stand-in and the watchdog's input writer).
"""
