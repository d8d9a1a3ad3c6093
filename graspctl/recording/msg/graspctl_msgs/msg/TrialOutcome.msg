# How the trial ended (one message, written when the log is closed).
std_msgs/Header header
string outcome  # success, drop, ..., aborted, unknown
string summary_json  # the trial summary, a JSON object
