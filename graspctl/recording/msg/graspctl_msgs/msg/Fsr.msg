# FSR pads at the finger bases, one reading each, same instant.
std_msgs/Header header
string[] finger
uint16[] counts  # 10-bit ADC counts
float32[] force_n  # through the calibration in use; empty when uncalibrated
