std_msgs/Header header
float64 height_m  # lift above its resting height
bool in_contact  # touched by any hand geom
bool held  # off the table and touched by the hand
