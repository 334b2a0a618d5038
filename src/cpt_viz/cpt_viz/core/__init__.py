"""ROS-free cores of the visualisation: the scene of a mission and the replica of the simulated plume."""
