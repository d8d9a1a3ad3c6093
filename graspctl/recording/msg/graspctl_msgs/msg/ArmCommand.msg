std_msgs/Header header
string mode  # hold, move, stop
float64 target_height_m  # relative to the trial start
float64 speed_mps
