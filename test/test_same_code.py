"""The planner node and the headless loop run the same mission code: the node, fed by a kinematic
plant in lockstep (its pose and hitch at each control tick, the tick's command applied for one
period), drives a mission to the same outcome and the same states as ``run_closed_loop`` on the same
plant."""

from __future__ import annotations


import numpy as np
import pytest
import yaml
from ackermann_msgs.msg import AckermannDriveStamped
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from conftest import ROOT
from rostest import Probe, domain_id, node_args, start, stop
from evaluation.closed_loop import run_closed_loop
from evaluation.scenario import load_scenario
from nmpc_planner.model import make_plant
from nmpc_planner.supervisor import outcome_kind
from tt_common.ros.conversions import pose_stamped, seconds_of, stamp_of
from tt_common.ros.qos import LATCHED

SHORT_GOAL = ROOT / "test" / "data" / "short_goal.yaml"


def _reversing(tmp_path):
    """A goal 7 m behind the start under direction auto, past a post beside the lane."""
    data = yaml.safe_load(SHORT_GOAL.read_text())
    data.update(name="short_reverse", direction="auto",
                goal={"x": -7.0, "y": 0.5, "yaw": 0.0, "hitch": 0.0, "tolerance": 0.2, "yaw_tolerance": 0.1},
                obstacles=[{"x": -4.0, "y": 4.0, "radius": 0.8}])
    path = tmp_path / "short_reverse.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def drive_node(scenario_file, tmp_path) -> tuple[str, np.ndarray]:
    """The node on ``scenario_file`` (its goal, known obstacles), in route and input lockstep, fed by the
    kinematic plant: ``(mission text at the end, trailer-axle states)``."""
    scenario = load_scenario(scenario_file)
    s = scenario.settings
    period = s.period
    plant = make_plant(scenario.vehicle, period, scenario.plant.substeps)
    domain = domain_id()
    probe = Probe(domain)
    n = probe.node
    missions, commands = [], {}
    n.create_subscription(String, "/nmpc/mission", lambda m: missions.append(m.data), LATCHED)
    n.create_subscription(AckermannDriveStamped, "/ctrl_raw", lambda m: commands.setdefault(
        round(seconds_of(m.header.stamp) / period), (m.drive.speed, m.drive.steering_angle)), 100)
    clock = n.create_publisher(Clock, "/clock", 10)
    pose = n.create_publisher(PoseStamped, "/ndt_pose", 10)
    joints = n.create_publisher(JointState, "/joint_states", 10)
    args = node_args("nmpc_planner", scenario_file, tmp_path, known_obstacles=True,
                     route_lockstep=True, input_lockstep=period, latency_compensation=False)
    proc = start("nmpc_planner", domain, *args, "-p", "use_sim_time:=true", log=tmp_path / "planner.log")
    state = scenario.start.astype(float).copy()
    states = [state.copy()]
    try:
        assert probe.spin_until(lambda: missions and missions[-1] == "waiting", 120.0), \
            (tmp_path / "planner.log").read_text()[-2000:]
        for k in range(int(scenario.max_time / period) + 1):
            t = k * period
            answered = lambda: k in commands or (missions and outcome_kind(missions[-1]))  # noqa: E731
            # like the lockstep sim: the first tick's inputs again until the planner answers them (its
            # subscriptions may not have matched this probe's publishers yet)
            for _ in range(300 if k == 0 else 1):
                js = JointState(name=list(scenario.vehicle.hitch_joints), position=[float(h) for h in state[3:]])
                js.header.stamp = stamp_of(t)
                joints.publish(js)
                pose.publish(pose_stamped("map", t, float(state[0]), float(state[1]), float(state[2])))
                clock.publish(Clock(clock=stamp_of(t)))
                if probe.spin_until(answered, 0.2 if k == 0 else 60.0):
                    break
            assert answered(), (tmp_path / "planner.log").read_text()[-2000:]
            if missions and outcome_kind(missions[-1]):
                break
            state = plant(state, np.array(commands[k]))
            states.append(state.copy())
    finally:
        stop(proc)
        probe.close()
    return missions[-1], np.array(states)


@pytest.mark.parametrize("which", ["forward", "reversing"])
def test_the_node_in_lockstep_drives_as_the_headless_loop(which, tmp_path):
    scenario_file = SHORT_GOAL if which == "forward" else _reversing(tmp_path)
    scenario = load_scenario(scenario_file)
    metrics, log = run_closed_loop(scenario)
    text, states = drive_node(scenario_file, tmp_path)
    assert metrics["outcome"] == "goal" and outcome_kind(text) == "goal", (metrics["outcome"], text)
    headless = np.array(log.state)
    assert len(states) == len(headless), (len(states), len(headless))
    gap = np.abs(states[:, :2] - headless[:, :2]).max()
    assert gap < 1e-3, gap
