# A last chemical detection point (LCDP, Li et al. Sec. III-B): where contact with the plume
# had been lost for lambda seconds.
# header.stamp = T_last, the time of the last detection; header.frame_id: map (ENU).
std_msgs/Header header
# (x_last, y_last) in m, map frame; z is 0 (2-D problem).
geometry_msgs/Point point
# Low-pass filtered measured water velocity at T_last, m/s, map frame (z = 0); NaN if unknown.
# Up-flow-aware declarators (joe2005, refined) use it.
geometry_msgs/Vector3 flow
# When Maintain-Plume emitted the LCDP: the control tick at which contact had been lost for
# lambda s (T_last + lambda, rounded up to a tick). Declare-Source uses it as the declaration time.
builtin_interfaces/Time emitted
# T_first: the first detection of this contact episode (T_last - T_first is how long the vehicle
# stayed in the plume; the refined declarator uses it). 0 = unknown.
builtin_interfaces/Time first_detection
