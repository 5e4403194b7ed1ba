"""The ``state_publisher`` node: the URDF and ``joint_states`` -> ``/tf``, ``/tf_static``.

What ``robot_state_publisher`` does, in Python (the C++ package is not on PyPI): reads the URDF
(``urdf_file``; empty, the default: generated from its ``vehicle.*`` parameters, the same file the
simulator loads, with one link and hitch joint per trailer), publishes it latched on
``robot_description`` (RViz's RobotModel reads it), the fixed joints once on ``/tf_static``
(``velodyne``, ``imu_link``) and, for every ``joint_states`` message, the moving joints named in
it on ``/tf`` at the message's stamp (hitch -> ``trailer_link``, steering, wheels). A message
with unequal name and position lengths, or a non-finite position, is rejected whole.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from tt_common.frames import RobotTree
from tt_common.ros.conversions import seconds_of, transform_msg
from tt_common.ros.diagnostics import OK, WARN, Diagnostics
from tt_common.ros.node import LeanNode, ParamError, declare, run_node
from tt_common.ros.params import declare_vehicle
from tt_common.urdf_gen import vehicle_urdf
from tt_common.ros.qos import LATCHED


class StatePublisher(LeanNode):
    def __init__(self, args: Sequence[str] | None = None, context=None):
        super().__init__("state_publisher", context=context)
        d = lambda *a, **k: declare(self, *a, **k, read_only=True)  # noqa: E731
        urdf_file = d("urdf_file", "", "the vehicle's URDF; empty = generated from the vehicle.* parameters")
        self.prefix = d("frame_prefix", "", "prepended to every link name (several vehicles in one tree)")
        vehicle = declare_vehicle(self)
        source = urdf_file or f"the URDF of vehicle.* ({vehicle.n_trailers} trailer(s))"
        if urdf_file:
            try:
                text = Path(urdf_file).read_text()
            except OSError as exc:
                raise ParamError(f"parameter 'urdf_file': cannot read {urdf_file!r}: {exc.strerror}") from None
        else:
            text = vehicle_urdf(vehicle)
        try:
            self.tree = RobotTree(text)
        except ValueError as exc:
            raise ParamError(f"parameter 'urdf_file': {exc}") from None
        self.moving = {j.name: j for j in self.tree.moving_joints()}
        self.pub_tf = self.create_publisher(TFMessage, "/tf", 100)
        self.pub_static = self.create_publisher(TFMessage, "/tf_static", LATCHED)
        self.pub_description = self.create_publisher(String, "robot_description", LATCHED)
        self.pub_description.publish(String(data=text))
        static = TFMessage()
        now = self.get_clock().now().to_msg()
        for j in self.tree.fixed_joints():
            tf = transform_msg(now, self.prefix + j.parent, self.prefix + j.child, j.transform())
            static.transforms.append(tf)
        self.pub_static.publish(static)
        self.create_subscription(JointState, "joint_states", self._on_joints, 50)
        self.diagnostics = Diagnostics(self, "frames", "urdf")
        self.published = self.rejected = 0
        self.get_logger().info(f"{source}: {len(self.tree.links)} links, {len(static.transforms)} fixed joints on "
                               f"/tf_static, {len(self.moving)} moving joints from joint_states")

    def _on_joints(self, msg: JointState) -> None:
        t = seconds_of(msg.header.stamp)
        if len(msg.name) != len(msg.position) or not all(math.isfinite(p) for p in msg.position):
            self.rejected += 1
            self.get_logger().warn("joint_states rejected: names and positions differ in length, or a position is "
                                   "not finite", throttle_duration_sec=5.0)
            self.diagnostics.update(t, WARN, "joint_states rejected", {"published": self.published,
                                                                       "rejected": self.rejected})
            return
        out = TFMessage()
        for name, position in zip(msg.name, msg.position):
            j = self.moving.get(name)
            if j is not None:
                tf = transform_msg(msg.header.stamp, self.prefix + j.parent, self.prefix + j.child, j.transform(position))
                out.transforms.append(tf)
        if out.transforms:
            self.pub_tf.publish(out)
            self.published += 1
        self.diagnostics.update(t, OK, "publishing", {"published": self.published, "rejected": self.rejected,
                                                      "joints": len(out.transforms)})


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("state_publisher", lambda args: StatePublisher(args), argv)


if __name__ == "__main__":
    raise SystemExit(main())
