"""The QoS profiles of the stack, defined once (see the QoS column of the topic table)."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Transient local: late subscribers get the last message (paths, mission state, counters)."""
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
SCAN_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
"""Sensor-data QoS that keeps only the newest scan: a slow match skips scans, never lags."""

QOS = {"sensor": qos_profile_sensor_data, "reliable": RELIABLE, "latched": LATCHED}
