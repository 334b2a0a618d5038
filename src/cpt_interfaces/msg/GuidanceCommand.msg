# A heading/speed command from one behavior (on /cpt/cmd/<behavior>) or from the arbiter
# (on /cpt/guidance). header.stamp: the control tick the command answers;
# header.frame_id: the frame of the heading (map, REP-103 ENU).
std_msgs/Header header
# Name of the behavior that produced the command (find_plume, maintain_plume, ...).
string behavior
# False: the behavior is inactive this tick and the other fields are ignored.
# Behaviors answer every tick, so inactivity is explicit rather than silence.
bool active
# Commanded heading, rad, ENU yaw in header.frame_id: 0 = +x (east), counter-clockwise positive.
float64 heading
# Commanded speed, m/s (>= 0); through water or over ground as the vehicle model is configured.
float64 speed
