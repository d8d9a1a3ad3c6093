# Controller state given as a plain mapping (synthetic logs, tools), as JSON.
std_msgs/Header header
string phase  # the state's phase (also in state_json), for plots
string state_json  # a JSON object in ControllerState.to_dict() form
