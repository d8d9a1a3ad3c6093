std_msgs/Header header
float64 height_m  # above the trial start
float64 velocity_mps
