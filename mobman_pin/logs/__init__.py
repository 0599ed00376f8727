"""Runs as ROS 2 bags: :func:`write_bag` (MCAP or sqlite3 rosbag2), ``Result.from_bag`` (a bag
read back), the topic layout :class:`Topics` (docs/logs.md). Needs the ``logs`` extra (rosbags)."""

from mobman_pin.logs.topics import EPOCH_NS, Topics
from mobman_pin.logs.writer import write_bag

__all__ = ["write_bag", "Topics", "EPOCH_NS"]
