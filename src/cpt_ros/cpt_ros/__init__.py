"""The cpt node kit, shared by every cpt package.

ROS-free modules (importable without rclpy, used by the cores and the in-process runner):
``fields`` (parameter bounds and units as dataclass field metadata) and ``wire`` (how values cross
the wire). The other modules wrap rclpy: parameters, QoS, topic names, codecs, diagnostics, the
lockstep gate and ``run_node``.
"""
