# The tare baseline the controller uses (written when it changes).
std_msgs/Header header
string baseline_json  # HandBaseline.to_dict() as a JSON object
