# One fluorometer sample at the vehicle.
# header.stamp: sample time; header.frame_id: the sensor frame (default base_link).
std_msgs/Header header
# Dye/chemical concentration, in the simulator's units (molecules per m^3 of the Farrell
# filament model); a vehicle's reading in the unit of behaviors.threshold (or raw, calibrated by
# the nodes: README "On a real vehicle"). Must be finite; a reading slightly below 0 (noise
# around a subtracted dark offset) is valid and compared with the threshold as it is.
float64 concentration
# Measurement noise variance, in concentration units squared; 0 when unknown or noise-free.
float64 variance
