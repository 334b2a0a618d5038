# One fluorometer sample at the vehicle.
# header.stamp: sample time; header.frame_id: the sensor frame (default base_link).
std_msgs/Header header
# Dye/chemical concentration, in the simulator's units (molecules per m^3 of the Farrell
# filament model); real sensors publish their calibrated unit. Must be finite and >= 0.
float64 concentration
# Measurement noise variance, in concentration units squared; 0 when unknown or noise-free.
float64 variance
