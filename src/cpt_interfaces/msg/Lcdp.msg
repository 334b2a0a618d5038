# A last chemical detection point (LCDP, Li et al. Sec. III-B): where contact with the plume
# had been lost for lambda seconds.
# header.stamp = T_last, the time of the last detection; header.frame_id: map (ENU).
std_msgs/Header header
# (x_last, y_last) in m, map frame; z is 0 (2-D problem).
geometry_msgs/Point point
