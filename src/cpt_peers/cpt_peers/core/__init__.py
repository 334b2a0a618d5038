"""ROS-free cores of the peer strategies (numpy/scipy only; never imports rclpy).

Each is a layer of the registry (``cpt_mission.layers``): ``INPUTS`` (the tick's Sensing),
``OUTPUTS`` and ``step(Sensing) -> Command``. Surge-cast and surge-spiral emit LCDPs for the
Declare-Source layer; infotaxis and the particle filter declare by their own rule and go home.
"""
