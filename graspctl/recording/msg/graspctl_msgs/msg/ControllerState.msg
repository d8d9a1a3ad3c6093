# The grasp controller's state at one tick (graspctl.control.grasp.ControllerState; its
# tare baseline is on /controller/baseline, its joint targets on /hand/command). Per-finger
# arrays are indexed like `finger`; NaN (float) or -1 (stamps) where it has no value.
std_msgs/Header header  # stamp: the control tick
string phase  # pregrasp tare contact wrap lift hold done
string outcome  # empty until the trial has one
string reason  # why the trial ended as it did; empty until then
float64 arm_target_m
int64 phase_started_ns
int64 lift_started_ns  # -1 before the lift
string[] finger
string[] status  # FingerStatus value: idle moving fsr_contact ... tip_contact absent
float64[] s  # contact signal S in [0, 1]
float64[] fsr_force_n
float64[] slope  # slope of the last closed slip window; NaN before one
bool[] slip  # a slip event for this finger at this tick
int64[] contact_time_ns  # FSR contact; -1 before
int64[] tip_contact_time_ns  # -1 before
float64[] contact_target_rad
float64[] j0_target_rad
float64[] j0_measured_rad
float64[] pdc_above_baseline  # NaN before the tare
bool[] at_force_ceiling
uint32[] n_slips
uint32[] n_tightens
uint32 attempt  # 1 for the first grasp, +1 per re-grasp (absent from older logs)
