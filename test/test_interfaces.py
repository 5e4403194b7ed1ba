"""The interface packages the stack speaks beyond common_interfaces: tf2_msgs and ackermann_msgs.

On this machine they are generated into the venv from interfaces/ (scripts/build_interfaces.sh);
on a ROS install they come from the distribution. Either way their type hashes must be Jazzy's,
or no other ROS 2 node (RViz, Foxglove, a bag player) would match them.
"""

from __future__ import annotations

import uuid

import rclpy
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from conftest import ROOT

# Published golden hashes of ackermann_msgs 2.0.2 under Jazzy (rosbags' typestore does not carry
# this package, so it is checked against these literals and against rosbags' own hash of the text).
ACKERMANN_JAZZY = {
    "ackermann_msgs/msg/AckermannDrive":
        "RIHS01_acf287a224a947dd1b0b87d6d76cdb73f497b0237b8fc73be2173b2ebbb82c99",
    "ackermann_msgs/msg/AckermannDriveStamped":
        "RIHS01_48ca7612a08d3bb72744fd98b71b7cf2ea24c6ad50fa4e1aa0bbad963c90d8cf",
}


def _runtime_hashes(types: dict) -> dict[str, str]:
    """The type hash each message type carries on the wire, as the middleware reports it."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=0)
    try:
        node = rclpy.create_node(f"hash_probe_{uuid.uuid4().hex[:8]}", context=context)
        out = {}
        for i, (name, cls) in enumerate(types.items()):
            topic = f"/hash_probe_{uuid.uuid4().hex[:8]}_{i}"
            node.create_publisher(cls, topic, 1)
            (info,) = node.get_publishers_info_by_topic(topic)
            assert info.topic_type == name
            out[name] = str(info.topic_type_hash)
        node.destroy_node()
        return out
    finally:
        rclpy.shutdown(context=context)


def test_tf2_msgs_match_the_jazzy_typestore():
    from tf2_msgs.msg import TF2Error, TFMessage
    store = get_typestore(Stores.ROS2_JAZZY)
    got = _runtime_hashes({"tf2_msgs/msg/TFMessage": TFMessage, "tf2_msgs/msg/TF2Error": TF2Error})
    for name, value in got.items():
        assert value == store.hash_rihs01(name), name


def test_ackermann_msgs_match_the_published_jazzy_hashes():
    from ackermann_msgs.msg import AckermannDrive, AckermannDriveStamped
    got = _runtime_hashes({"ackermann_msgs/msg/AckermannDrive": AckermannDrive,
                           "ackermann_msgs/msg/AckermannDriveStamped": AckermannDriveStamped})
    assert got == ACKERMANN_JAZZY
    # rosbags hashes the shipped definitions the same way (the recorder registers them from this text)
    store = get_typestore(Stores.ROS2_JAZZY)
    msg_dir = ROOT / "interfaces" / "ackermann_msgs" / "msg"
    types = {}
    for name in ACKERMANN_JAZZY:
        types.update(get_types_from_msg((msg_dir / f"{name.rsplit('/', 1)[1]}.msg").read_text(), name))
    store.register(types)
    for name, value in ACKERMANN_JAZZY.items():
        assert store.hash_rihs01(name) == value, name
