# The source identification zone SIZ_T (Li et al. Eqs. 1-3) over the N_dec most recent LCDPs.
# header.stamp: time of the newest LCDP; header.frame_id: map (ENU).
std_msgs/Header header
# The LCDPs in the zone, oldest first (time order, as Eq. 1 requires), m, map frame.
geometry_msgs/Point[] lcdps
# Bounding box of the LCDPs (Eq. 1): x_last^(min), x_last^(max), y_last^(min), y_last^(max), m.
float64 x_min
float64 x_max
float64 y_min
float64 y_max
# Box diagonal (Eq. 3), m; compared with eps_t.
float64 diameter
# Declaration threshold eps_T in use, m.
float64 eps_t
# True once the zone has declared a source (diameter <= eps_T with N_dec LCDPs).
bool declared
# The declared source (Eq. 2 mean, or the configured method's estimate), m, map frame;
# meaningful only when declared is true.
geometry_msgs/Point source
