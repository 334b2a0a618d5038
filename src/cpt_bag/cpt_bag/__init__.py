"""rosbag2-compatible MCAP bags: write, read (also truncated files), record, replay, offline declaration.

The file format is the contract (docs/architecture.md, "Bags"): profile ``ros2``, schema encoding ``ros2msg``,
message encoding ``cdr``, channel metadata ``offered_qos_profiles`` (Jazzy YAML) and
``topic_type_hash``. Writer, reader, schema and QoS code is ROS-free; rclpy is imported only where a
live graph or (de)serialisation is needed.
"""

from .errors import BagError
from .reader import BagMessage, BagReader, Recovery, TopicInfo
from .writer import BagWriter

__all__ = ["BagError", "BagMessage", "BagReader", "BagWriter", "Recovery", "TopicInfo"]
