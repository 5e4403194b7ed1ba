"""Two planners in two namespaces on one ROS domain: each hears only its own vehicle."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from ackermann_msgs.msg import AckermannDriveStamped
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from conftest import ROOT
from rostest import Probe, domain_id, node_args, start, stop
from tt_common.ros.conversions import pose_stamped, stamp_of

GOAL = ROOT / "test" / "data" / "short_goal.yaml"


def test_two_planners_in_two_namespaces_do_not_hear_each_other(tmp_path):
    dom = domain_id()
    probe = Probe(dom)
    n = probe.node
    cmds = {ns: [] for ns in ("robot1", "robot2", "")}
    status = {ns: [] for ns in ("robot1", "robot2")}
    for ns in cmds:
        n.create_subscription(AckermannDriveStamped, f"/{ns}/ctrl_raw" if ns else "/ctrl_raw", cmds[ns].append, 100)
    for ns in status:
        n.create_subscription(DiagnosticArray, f"/{ns}/nmpc/status", status[ns].append, 100)
    clock = n.create_publisher(Clock, "/clock", 10)
    pose = n.create_publisher(PoseStamped, "/robot1/ndt_pose", 10)
    joints = n.create_publisher(JointState, "/robot1/joint_states", 10)
    procs = {ns: start("nmpc_planner", dom, *node_args("nmpc_planner", GOAL, tmp_path,
                                                      solver="rti"), "-r", f"__ns:=/{ns}",
                       log=tmp_path / f"{ns}.log") for ns in ("robot1", "robot2")}
    try:
        t = 0.0
        # until robot1 drives and robot2 is up and reporting (on a loaded machine robot2 may still be
        # building its solvers when robot1 is already driving)
        while t < 60.0 and not (any(abs(c.drive.speed) > 0.05 for c in cmds["robot1"]) and status["robot2"]):
            t = round(t + 0.05, 6)                      # robot1's vehicle, standing at the origin
            clock.publish(Clock(clock=stamp_of(t)))
            js = JointState(name=["hitch_joint"], position=[0.0])
            js.header.stamp = stamp_of(t)
            joints.publish(js)
            if abs(t * 10 - round(t * 10)) < 1e-6:
                pose.publish(pose_stamped("map", t, 0.0, 0.0, 0.0))
            probe.spin_for(0.05)
        probe.spin_for(0.5)
    finally:
        codes = {ns: stop(p) for ns, p in procs.items()}
        probe.close()
    logs = {ns: (tmp_path / f"{ns}.log").read_text() for ns in procs}
    assert any(abs(c.drive.speed) > 0.05 for c in cmds["robot1"]), logs["robot1"]   # robot1 drives
    assert cmds["robot2"] == [] and cmds[""] == []      # robot2 heard no pose: it commands nothing; no crosstalk
    waiting = [s.status[0].message for s in status["robot2"]]
    assert waiting and all("ndt_pose" in m for m in waiting), waiting
    assert all(code == 0 for code in codes.values()), logs
