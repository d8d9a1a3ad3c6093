# One grasp-controller event (phase change, contact, slip, tighten, outcome ...).
std_msgs/Header header  # stamp: the control tick of the event
string kind
string finger  # empty when the event is not about one finger
string detail_json  # the event's free-form detail, a JSON object
