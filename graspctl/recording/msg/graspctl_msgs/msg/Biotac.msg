# One BioTac SP frame of one finger, shaped like sr_robot_msgs/Biotac.
# Raw counts as the sensor reports them (SynTouch manual: 12-bit).
std_msgs/Header header  # stamp: the frame; frame_id: finger (ff mf rf lf th)
int16 pac0  # pac[0] (as sr_robot_msgs/Biotac), 0 if the frame has no PAC sample
int16 pac1  # pac[1]
int16 pdc  # -9784 on Shadow means sensor absent
int16 tac
int16 tdc
int16[] electrodes  # 24 impedance electrodes
builtin_interfaces/Time pac_start  # stamp of pac[0]
float64 pac_rate_hz  # pac[i] taken at pac_start + round(i * 1e9 / pac_rate_hz) ns
int16[] pac  # every PAC sample since this finger's previous frame
