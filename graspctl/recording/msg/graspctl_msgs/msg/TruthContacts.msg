# Simulator ground truth per fingertip (distal) and per FSR pad; never seen by the
# controller.
std_msgs/Header header
string[] finger
float64[] normal_force_n
float64[] tangential_force_n
float64[] slip_speed_mps
string[] fsr_finger
float64[] fsr_force_n
