"""The interface packages the stack speaks beyond common_interfaces: tf2_msgs, ackermann_msgs and
nav2_msgs (with geographic_msgs, which it needs).

On this machine they are generated into the venv from interfaces/ (scripts/build_interfaces.sh);
on a ROS install they come from the distribution. Either way their type hashes must be Jazzy's,
or no other ROS 2 node (RViz, Foxglove, a bag player) would match them.
"""

from __future__ import annotations

import importlib
import re
import uuid
from pathlib import Path

import rclpy
import pytest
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


VENDOR = ROOT.parent / "shared" / "vendor"


def _upstream(package: str) -> Path:
    """Upstream Jazzy's definitions of ``package`` (../shared/vendor) where they are here, else the copy
    in interfaces/ (then the hashes are still computed twice, by rosidl and by rosbags)."""
    upstream = VENDOR / package / package
    return upstream if upstream.is_dir() else ROOT / "interfaces" / package


@pytest.mark.parametrize("package", ["geographic_msgs", "nav2_msgs"])
def test_the_interfaces_copy_is_upstream_jazzy(package):
    upstream = VENDOR / package / package
    if not upstream.is_dir():
        pytest.skip(f"no upstream {package} in {VENDOR}")
    ours = ROOT / "interfaces" / package
    files = sorted(p.relative_to(upstream) for p in upstream.rglob("*") if p.suffix in (".msg", ".srv", ".action"))
    assert files and files == sorted(p.relative_to(ours) for p in ours.rglob("*")
                                     if p.suffix in (".msg", ".srv", ".action"))
    for rel in files:
        assert (ours / rel).read_bytes() == (upstream / rel).read_bytes(), rel


@pytest.mark.parametrize("package", ["geographic_msgs", "nav2_msgs"])
def test_generated_types_carry_the_jazzy_hashes_of_upstream_definitions(package):
    """Every message, and every action's goal, result, feedback and feedback message, as the middleware
    announces it (rosidl's hash of the generated type), equals rosbags' hash of upstream's text."""
    src = _upstream(package)
    store = get_typestore(Stores.ROS2_JAZZY)
    defs, classes = {}, {}
    if package == "nav2_msgs":          # its messages use geographic_msgs
        for path in sorted((_upstream("geographic_msgs") / "msg").glob("*.msg")):
            defs.update(get_types_from_msg(path.read_text(), f"geographic_msgs/msg/{path.stem}"))
    for path in sorted((src / "msg").glob("*.msg")):
        name = f"{package}/msg/{path.stem}"
        defs.update(get_types_from_msg(path.read_text(), name))
        classes[name] = getattr(importlib.import_module(f"{package}.msg"), path.stem)
    for path in sorted((src / "action").glob("*.action")) if (src / "action").is_dir() else []:
        action = getattr(importlib.import_module(f"{package}.action"), path.stem)
        base = f"{package}/action/{path.stem}"
        # a bare type name in an action is the package's message (rosbags would look in action/)
        text = re.sub(r"^([A-Z]\w*)(\W)", rf"{package}/msg/\1\2", path.read_text(), flags=re.M)
        for part, text in zip(("Goal", "Result", "Feedback"), text.split("\n---")):
            defs.update(get_types_from_msg(text, f"{base}_{part}"))
            classes[f"{base}_{part}"] = getattr(action, part)
        defs.update(get_types_from_msg(f"unique_identifier_msgs/UUID goal_id\n{base}_Feedback feedback",
                                       f"{base}_FeedbackMessage"))
        classes[f"{base}_FeedbackMessage"] = action.Impl.FeedbackMessage
    store.register(defs)
    got = _runtime_hashes(classes)
    assert len(got) == len(classes) > 10
    for name, value in got.items():
        assert value == store.hash_rihs01(name), name
