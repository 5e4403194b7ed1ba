"""The launch files under the real launch / launch_ros (Jazzy sources in ../shared/vendor), run from a
colcon build of the package (after sourcing its local_setup.bash), with the arguments the README gives.

``scripts/setup_launch.sh`` installs launch and launch_ros into ``build/launch/site`` and generates
composition_interfaces into the venv (both cached). Where ../shared/vendor is not there (a bare
clone), the tests skip and say why. The simulated-stack runs but the navigator's (1-5 min each on 2
cores, a full stack beside the suite's others) are in ``make test-slow``; the vehicle stacks' and the
navigator's in ``make test``.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from conftest import ROOT
from rostest import PACKAGE, Probe, colcon_build, domain_id, sourced_env

VENDOR = ROOT.parent / "shared" / "vendor"
LAUNCH_SITE = ROOT / "build" / "launch" / "site"
pytestmark = pytest.mark.skipif(not (VENDOR / "ros2-launch_ros").is_dir(),
                                reason=f"no launch / launch_ros sources in {VENDOR}: the real-launch tests need them")

RUNNER = """
import sys
from launch import LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from ament_index_python.packages import get_package_share_directory
path = f"{get_package_share_directory('tractor_trailer_nmpc')}/launch/{sys.argv[1]}"
service = LaunchService(argv=sys.argv[2:])
service.include_launch_description(IncludeLaunchDescription(
    PythonLaunchDescriptionSource(path), launch_arguments=[a.split(':=', 1) for a in sys.argv[2:]]))
sys.exit(service.run())
"""
"""``ros2 launch tractor_trailer_nmpc FILE ARG:=VALUE ...`` without ros2cli: the same LaunchService."""


@pytest.fixture(scope="module")
def install(tmp_path_factory) -> Path:
    res = subprocess.run([str(ROOT / "scripts" / "setup_launch.sh")], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return colcon_build(tmp_path_factory.mktemp("ws"))


def launch(install: Path, domain: int, log: Path, file: str, *arguments: str) -> subprocess.Popen:
    env = sourced_env(install, domain, LAUNCH_SITE)
    return subprocess.Popen([sys.executable, "-c", RUNNER, file, *arguments], env=env, stdout=open(log, "w"),
                            stderr=subprocess.STDOUT, start_new_session=True)


def interrupt(proc: subprocess.Popen, log: Path) -> str:
    """Ctrl-C as a terminal sends it, SIGINT to the launch's whole process group (launch then leaves its
    nodes to the signal they got themselves, and escalates to SIGTERM after 5 s for one that did not
    end): its exit status must be 0; the log returned."""
    os.killpg(proc.pid, signal.SIGINT)
    try:
        code = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise AssertionError("the launch did not end within 60 s of SIGINT:\n" + log.read_text()[-3000:])
    text = log.read_text()
    assert code == 0, text[-3000:]
    return text


def ended_cleanly(text: str, nodes: tuple[str, ...]) -> None:
    """Every node of ``nodes`` ended with exit status 0 after the Ctrl-C and no node printed a traceback.
    (Under load a node may take longer than launch's 5 s and get its SIGTERM, which it also ends on
    with 0: seen for one to three nodes in one of three runs of these tests beside each other.)"""
    assert "Traceback" not in text, text[-3000:]
    for node in nodes:
        assert f"[INFO] [{node}-" in text and any(
            line.startswith(f"[INFO] [{node}-") and "process has finished cleanly" in line
            for line in text.splitlines()), (node, text[-3000:])


class GroundTruth:
    """The simulator's trailer axle pose and the planner's mission text, from a probe node."""

    def __init__(self, domain: int, namespace: str = ""):
        from geometry_msgs.msg import PoseStamped
        from std_msgs.msg import String

        from tt_common.ros.qos import LATCHED
        self.probe = Probe(domain)
        self.poses: list[tuple[float, float, float]] = []
        """(sim time [s], x, y) of the trailer axle."""
        self.mission = ""
        ns = f"/{namespace}" if namespace else ""
        self.probe.node.create_subscription(PoseStamped, f"{ns}/ground_truth/pose", lambda m: self.poses.append(
            (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.pose.position.x, m.pose.position.y)), 50)
        self.probe.node.create_subscription(String, f"{ns}/nmpc/mission", lambda m: setattr(self, "mission", m.data),
                                            LATCHED)

    def moved(self) -> float:
        if not self.poses:
            return 0.0
        return math.hypot(self.poses[-1][1] - self.poses[0][1], self.poses[-1][2] - self.poses[0][2])

    def top_speed(self, window: float = 2.0) -> float:
        """The trailer axle's fastest mean speed over ``window`` seconds of sim time [m/s]."""
        best = 0.0
        for i, (t0, x0, y0) in enumerate(self.poses):
            j = next((j for j in range(i, len(self.poses)) if self.poses[j][0] >= t0 + window), None)
            if j is None:
                break
            t1, x1, y1 = self.poses[j]
            best = max(best, math.hypot(x1 - x0, y1 - y0) / (t1 - t0))
        return best

    def topics(self) -> list[str]:
        return [name for name, _ in self.probe.node.get_topic_names_and_types()]


SIM_NODES = ("sim_bridge", "state_publisher", "ndt_localizer", "perception", "nmpc_planner")


@pytest.mark.slow
def test_the_readme_sim_stack_command_drives_the_vehicle(install, tmp_path):
    """``ros2 launch tractor_trailer_nmpc sim_stack.launch.py waypoints_file:=<share>/config/waypoints/
    yard_loop.csv``: the waypoints reach the loader (a launch argument beats its shipped empty
    ``waypoints_file``), the localizer gets the sim's start pose without RViz, the vehicle drives;
    Ctrl-C ends every node cleanly."""
    domain = domain_id()
    share = install / PACKAGE / "share" / PACKAGE
    log = tmp_path / "launch.log"
    truth = GroundTruth(domain)
    proc = launch(install, domain, log, "sim_stack.launch.py",
                  f"waypoints_file:={share / 'config' / 'waypoints' / 'yard_loop.csv'}")
    try:
        # the mission text is read on the probe's next spins: a burst of poses can come first
        assert truth.probe.spin_until(lambda: (truth.moved() > 2.0 and truth.mission.startswith("running"))
                                      or proc.poll() is not None, timeout=300), \
            (truth.mission, log.read_text()[-4000:])
        assert proc.poll() is None, log.read_text()[-4000:]
    finally:
        truth.probe.close()
        text = interrupt(proc, log)
    assert "/global_path: " in text and "waypoints from" in text, text[-3000:]
    assert "start pose sent on /initialpose" in text and "initialised at trailer axle" in text, text[-3000:]
    ended_cleanly(text, SIM_NODES + ("waypoint_loader",))


@pytest.mark.slow
def test_a_namespaced_sim_stack_reaches_a_goal_set_in_an_overrides_file(install, tmp_path):
    """``namespace:=robot1 overrides:=my_site.yaml`` with a goal (and a planner limit the shipped file
    sets) in the overrides file keyed per node: the mission completes, every topic of the stack but the
    global ones (clock, tf, diagnostics, rosout, parameter events) is under /robot1."""
    domain = domain_id()
    overrides = tmp_path / "my_site.yaml"
    overrides.write_text(yaml.safe_dump({"/**/nmpc_planner": {"ros__parameters": {
        "goal": [29.0, -2.0, 0.0], "direction": "forward", "planner": {"speed_max": 0.5}}}}))  # 9 m on from the start
    log = tmp_path / "launch.log"
    truth = GroundTruth(domain, "robot1")
    proc = launch(install, domain, log, "sim_stack.launch.py", "namespace:=robot1", f"overrides:={overrides}")
    try:
        done = truth.probe.spin_until(lambda: truth.mission.startswith(("goal_reached", "failed", "rejected"))
                                      or proc.poll() is not None, timeout=300)
        assert done and truth.mission == "goal_reached", (truth.mission, log.read_text()[-4000:])
        topics = truth.topics()
    finally:
        truth.probe.close()
        text = interrupt(proc, log)
    global_topics = {"/clock", "/tf", "/tf_static", "/diagnostics", "/rosout", "/parameter_events"}
    stray = [t for t in topics if not t.startswith("/robot1/") and t not in global_topics]
    assert not stray, stray
    assert "/robot1/ctrl_raw" in topics and "/robot1/points_raw" in topics
    assert truth.top_speed() > 0.3       # the override's 0.5 m/s, not the shipped file's 0.2
    ended_cleanly(text, SIM_NODES)


def test_the_vehicle_stack_starts_and_says_what_it_waits_for(install, tmp_path):
    """``vehicle_stack.launch.py vehicle_params:=<the road semi-trailer preset>`` without a vehicle: every
    node starts and warns about the input it misses (the lidar, the initial pose, the hitch angle),
    nothing is commanded; the planner builds the preset's OCP (its planner.* over the package's
    defaults: 40 stages of 0.4 s at a 0.08 s control period, no short-horizon warning); Ctrl-C ends
    them cleanly."""
    domain = domain_id()
    log = tmp_path / "launch.log"
    preset = install / PACKAGE / "share" / PACKAGE / "config" / "vehicles" / "semi_trailer.yaml"
    assert preset.is_file(), preset
    proc = launch(install, domain, log, "vehicle_stack.launch.py", f"vehicle_params:={preset}")
    waiting = ("ndt_localizer", "perception", "nmpc_planner")

    def warned() -> dict[str, list[str]]:
        lines = [line for line in log.read_text().splitlines() if "[WARN]" in line and "no message on" in line]
        return {n: [line for line in lines if line.startswith(f"[{n}-")] for n in waiting}

    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None and not all(warned().values()):
            time.sleep(0.5)
        assert proc.poll() is None, log.read_text()[-4000:]
        found = warned()
    finally:
        text = interrupt(proc, log)
    assert all(found.values()), (found, text[-3000:])
    assert any("/points_raw" in w for w in found["perception"]), found
    assert any("/initialpose" in w or "/points_raw" in w for w in found["ndt_localizer"]), found
    assert any("/joint_states" in w or "/ndt_pose" in w for w in found["nmpc_planner"]), found
    built = [line for line in text.splitlines() if line.startswith("[nmpc_planner-") and "NLP built" in line]
    assert built and "N=40 stages of 0.4 s, control period 0.08 s" in built[0], built or text[-3000:]
    assert "less than the vehicle's length" not in text
    ended_cleanly(text, ("state_publisher",) + waiting)


def test_the_vehicle_stack_takes_a_two_trailer_preset_whole(install, tmp_path):
    """``vehicle_stack.launch.py vehicle_params:=<the two-trailer preset>``: state_publisher and the
    localizer generate the URDF of the preset's vehicle (one link and hitch joint per trailer) and the
    planner builds the preset's OCP (100 stages, rti), with no urdf_file given; Ctrl-C ends them cleanly."""
    domain = domain_id()
    log = tmp_path / "launch.log"
    preset = install / PACKAGE / "share" / PACKAGE / "config" / "vehicles" / "two_trailers.yaml"
    proc = launch(install, domain, log, "vehicle_stack.launch.py", f"vehicle_params:={preset}")
    deadline = time.monotonic() + 120

    def started() -> bool:
        text = log.read_text()
        return "NLP built" in text and "[state_publisher-" in text and "15 links" in text

    try:
        while time.monotonic() < deadline and proc.poll() is None and not started():
            time.sleep(0.5)
        assert proc.poll() is None, log.read_text()[-4000:]
    finally:
        text = interrupt(proc, log)
    described = [line for line in text.splitlines() if line.startswith("[state_publisher-") and "links" in line]
    assert described and "the URDF of vehicle.* (2 trailer(s)): 15 links" in described[0], described or text[-3000:]
    assert "12 moving joints from joint_states" in described[0]
    built = [line for line in text.splitlines() if line.startswith("[nmpc_planner-") and "NLP built" in line]
    assert built and "N=100 stages of 0.2 s" in built[0], built or text[-3000:]
    ended_cleanly(text, ("state_publisher", "ndt_localizer", "perception", "nmpc_planner"))


@pytest.mark.slow
def test_the_sim_stack_drives_the_two_trailer_preset_to_a_goal(install, tmp_path):
    """``sim_stack.launch.py vehicle_params:=<the two-trailer preset> overrides:=goal.yaml``: the simulator
    builds the preset's vehicle (the shipped start, the chain straight), RViz's robot model gets its URDF
    with hitch_joint_2, and the planner drives the last trailer's axle 12 m down the lane to the goal."""
    from std_msgs.msg import String
    from tt_common.ros.qos import LATCHED
    domain = domain_id()
    preset = install / PACKAGE / "share" / PACKAGE / "config" / "vehicles" / "two_trailers.yaml"
    overrides = tmp_path / "goal.yaml"
    overrides.write_text(yaml.safe_dump({"/**/nmpc_planner": {"ros__parameters": {
        "goal": [32.243, -2.0, 0.0], "direction": "forward"}}}))
    log = tmp_path / "launch.log"
    truth = GroundTruth(domain)
    description = []
    truth.probe.node.create_subscription(String, "/robot_description", lambda m: description.append(m.data), LATCHED)
    proc = launch(install, domain, log, "sim_stack.launch.py", f"vehicle_params:={preset}", f"overrides:={overrides}")
    try:
        done = truth.probe.spin_until(lambda: truth.mission.startswith(("goal_reached", "failed", "rejected"))
                                      or proc.poll() is not None, timeout=400)
        assert done and truth.mission == "goal_reached", (truth.mission, log.read_text()[-4000:])
        truth.probe.spin_for(0.5)
    finally:
        truth.probe.close()
        text = interrupt(proc, log)
    assert description and "hitch_joint_2" in description[0] and "trailer_link_2" in description[0]
    _, gx, gy = truth.poses[-1]
    assert math.hypot(gx - 32.243, gy + 2.0) < 0.35, truth.poses[-1]
    ended_cleanly(text, SIM_NODES)


def test_a_basic_navigator_drives_the_launched_stack_forward_then_backward(install, tmp_path):
    """The simulated stack under ``ros2 launch`` (its lifecycle_manager bringing the localizer,
    perception and the planner to active), driven by a client shaped like Nav2's BasicNavigator: wait
    for each node's get_state to say active, goToPose 6 m ahead, then back to 1 m behind the start (the
    planner's ``direction: auto`` reverses), polling isTaskComplete / getFeedback, then followPath
    along the lane 6 m forward; each succeeds on the ground truth."""
    from navigator import Navigator, TaskResult
    from tt_common.ros.conversions import pose_stamped
    domain = domain_id()
    overrides = tmp_path / "speed.yaml"
    overrides.write_text(yaml.safe_dump({"/**/nmpc_planner": {"ros__parameters": {"planner": {"speed_max": 0.5}}}}))
    log = tmp_path / "launch.log"
    truth = GroundTruth(domain)
    proc = launch(install, domain, log, "sim_stack.launch.py", f"overrides:={overrides}")
    nav = Navigator(domain)
    try:
        nav.waitUntilNav2Active(("ndt_localizer", "perception", "nmpc_planner"), timeout=240)
        end = time.monotonic() + 30                 # the manager's line may still be on its way to the log
        while "active: ndt_localizer, perception, nmpc_planner" not in log.read_text() and time.monotonic() < end:
            time.sleep(0.2)
        assert "active: ndt_localizer, perception, nmpc_planner" in log.read_text()
        for x in (26.243, 19.243):                  # the start: (20.243, -2.0), heading 0
            assert nav.goToPose(pose_stamped("map", 0.0, x, -2.0, 0.0)), log.read_text()[-3000:]
            remaining = []
            deadline = time.monotonic() + 300
            while not nav.isTaskComplete() and time.monotonic() < deadline and proc.poll() is None:
                truth.probe.spin_for(0.05)
                feedback = nav.getFeedback()
                if feedback is not None:
                    remaining.append(feedback.distance_remaining)
            assert nav.getResult() == TaskResult.SUCCEEDED, (nav.status, nav.result, log.read_text()[-3000:])
            truth.probe.spin_for(0.5)
            _, gx, gy = truth.poses[-1]
            assert math.hypot(gx - x, gy + 2.0) < 0.2, (x, truth.poses[-1])
            assert remaining and remaining[0] > 3.0 and remaining[-1] < 0.5, remaining[::10]
        assert "backward" in log.read_text()        # the second goal was reached in reverse
        from nav_msgs.msg import Path as PathMsg
        lane = PathMsg()
        lane.header.frame_id = "map"
        lane.poses = [pose_stamped("map", 0.0, 19.243 + 0.5 * k, -2.0, 0.0) for k in range(13)]   # to x 25.243
        assert nav.followPath(lane), log.read_text()[-3000:]
        deadline = time.monotonic() + 300
        while not nav.isTaskComplete() and time.monotonic() < deadline and proc.poll() is None:
            truth.probe.spin_for(0.05)
        assert nav.getResult() == TaskResult.SUCCEEDED, (nav.status, nav.result, log.read_text()[-3000:])
        truth.probe.spin_for(0.5)
        assert math.hypot(truth.poses[-1][1] - 25.243, truth.poses[-1][2] + 2.0) < 0.3, truth.poses[-1]
    finally:
        nav.close()
        truth.probe.close()
        text = interrupt(proc, log)
    ended_cleanly(text, SIM_NODES + ("lifecycle_manager",))
