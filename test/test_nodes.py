"""rclpy integration tests: the real nodes as processes on an isolated domain."""

import copy
import json
import math
import signal
import subprocess
import sys

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from ackermann_msgs.msg import AckermannDriveStamped
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, PointCloud2
from std_msgs.msg import String, UInt32

from conftest import ROOT
from rostest import BIN, Probe, domain_id, env_for, node_args, start, stop
from tt_common.ros.qos import LATCHED
from tt_common.ros.conversions import pose_stamped, seconds_of, stamp_of, yaw_from_quat
from tt_common.topics import BY_NAME

SHORT = ROOT / "test" / "data" / "short_path.yaml"


def _stamps(msgs):
    return np.array([seconds_of(m.header.stamp) for m in msgs])


def _drive_sim(probe, dom, tmp_path, sim_time: float, until: float = math.inf, go=None, **overrides) -> int:
    """Play the planner: 1 m/s straight on every control tick (k * 0.2 s) before ``until`` (0 m/s
    while ``go()`` is false); run sim_bridge on SHORT for ``sim_time`` sim seconds. Returns its exit
    code; closes ``probe``."""
    cmd_pub = probe.node.create_publisher(AckermannDriveStamped, "/ctrl_raw", 10)

    def on_clock(msg):
        t = seconds_of(msg.clock)
        if t < until - 1e-6 and abs(t / 0.2 - round(t / 0.2)) < 1e-6:
            cmd = AckermannDriveStamped()
            cmd.header.stamp = msg.clock
            cmd.drive.speed, cmd.drive.steering_angle = (1.0 if go is None or go() else 0.0), 0.0
            cmd_pub.publish(cmd)
    probe.node.create_subscription(Clock, "/clock", on_clock, 100)
    proc = start("sim_bridge", dom, *node_args("sim_bridge", SHORT, tmp_path, max_sim_time=float(sim_time),
                                               **overrides), log=tmp_path / "sim.log")
    try:
        assert probe.spin_until(lambda: proc.poll() is not None, 90.0), \
            f"sim_bridge did not finish {sim_time} s of sim time"
        probe.spin_for(0.5)
    finally:
        code = stop(proc)
        probe.close()
    return code


def test_sim_bridge_publishes_the_documented_topics(tmp_path):
    dom = domain_id()
    probe = Probe(dom)
    got = {k: [] for k in ("points", "imu", "joints", "gt", "tractor", "collisions")}
    n = probe.node
    n.create_subscription(PointCloud2, "/points_raw", got["points"].append, qos_profile_sensor_data)
    n.create_subscription(Imu, "/imu_raw", got["imu"].append, qos_profile_sensor_data)
    n.create_subscription(JointState, "/joint_states", got["joints"].append, 100)
    n.create_subscription(PoseStamped, "/ground_truth/pose", got["gt"].append, 100)
    n.create_subscription(PoseStamped, "/ground_truth/tractor_pose", got["tractor"].append, 100)
    n.create_subscription(UInt32, "/sim/collisions", got["collisions"].append, LATCHED)
    code = _drive_sim(probe, dom, tmp_path, 4.0)
    assert code == 0, (tmp_path / "sim.log").read_text()
    cloud = got["points"][-1]
    assert cloud.header.frame_id == "velodyne" == BY_NAME["/points_raw"].frame
    assert [f.name for f in cloud.fields] == ["x", "y", "z", "intensity", "ring"]
    assert cloud.width > 5000 and cloud.point_step == 20
    assert got["gt"][-1].header.frame_id == "map" and got["imu"][-1].header.frame_id == "imu_link"
    assert "hitch_joint" in got["joints"][-1].name
    for key, rate in (("points", 10.0), ("imu", 100.0), ("joints", 20.0), ("gt", 20.0)):
        dt = np.diff(_stamps(got[key]))
        assert np.median(dt) == pytest.approx(1.0 / rate, rel=0.01), key
    assert got["collisions"] and got["collisions"][-1].data == 0
    # it drove: ~1 m/s for ~4 s, along +x
    last = got["gt"][-1].pose.position
    assert 2.5 < last.x < 4.5 and abs(last.y) < 0.1



def test_ndt_localizer_follows_the_sim_and_puts_the_scan_on_the_map(tmp_path):
    """The localizer on the sim's scans, given an initial pose 1.5 m and 0.2 rad off as a user's click
    may be: it searches and finds the vehicle, /ndt_pose within 5 cm of the truth at the scan's
    stamp, and, while someone listens, /ndt/points_aligned: the matched scan in map, on the map."""
    from perception.ndt import load_map, to_cloud
    from tt_common.resources import package_share
    from tt_common.ros.conversions import cloud_xyz
    dom = domain_id()
    ndt = start("ndt_localizer", dom, "--params-file", str(ROOT / "config" / "ndt_localizer.yaml"),
                "-p", "initial_pose:=[-1.2, 0.9, 0.2]", "-p", "use_sim_time:=true", log=tmp_path / "ndt.log")
    probe = Probe(dom)
    got = {k: [] for k in ("aligned", "pose", "gt", "diagnostics", "base", "gt_tractor")}
    n = probe.node
    n.create_subscription(DiagnosticArray, "/diagnostics", got["diagnostics"].append, 50)
    n.create_subscription(PoseWithCovarianceStamped, "/ndt_pose_with_covariance", got["base"].append, 100)
    n.create_subscription(PoseStamped, "/ground_truth/tractor_pose", got["gt_tractor"].append, 100)
    n.create_subscription(PointCloud2, "/ndt/points_aligned", got["aligned"].append, 10)
    n.create_subscription(PoseStamped, "/ndt_pose", got["pose"].append, 100)
    n.create_subscription(PoseStamped, "/ground_truth/pose", got["gt"].append, 100)
    try:
        assert probe.spin_until(lambda: n.count_publishers("/ndt/points_aligned") > 0, 30.0)
        # paced at wall-clock time, and standing still until the localizer's first pose: on a
        # loaded machine it can discover the sim's scan topic a second or more into the run, by
        # when a moving vehicle is further from the initial pose than a match may correct
        code = _drive_sim(probe, dom, tmp_path, 6.0, go=lambda: bool(got["pose"]), realtime=True)
    finally:
        stop(ndt)
    assert code == 0, (tmp_path / "sim.log").read_text()
    assert len(got["aligned"]) >= 10 and len(got["pose"]) >= 10, (tmp_path / "ndt.log").read_text()
    assert all(m.header.frame_id == "map" == BY_NAME["/ndt/points_aligned"].frame for m in got["aligned"])
    stamps = _stamps(got["aligned"])
    assert np.allclose(stamps / 0.1, np.round(stamps / 0.1), atol=1e-6)     # scan stamps (10 Hz)
    assert set(stamps) <= set(_stamps(got["pose"]))                          # one per matched scan
    truth = {round(seconds_of(m.header.stamp), 3): m.pose.position for m in got["gt"]}
    errors = [math.hypot(m.pose.position.x - truth[t].x, m.pose.position.y - truth[t].y)
              for m in got["pose"] if (t := round(seconds_of(m.header.stamp), 3)) in truth]
    assert len(errors) >= 5 and max(errors) < 0.05
    # base_link with the configured covariance, where the sim had the tractor's rear axle
    tractor = {round(seconds_of(m.header.stamp), 3): m.pose for m in got["gt_tractor"]}
    base = [(m, tractor[t]) for m in got["base"] if (t := round(seconds_of(m.header.stamp), 3)) in tractor]
    assert len(base) >= 5 and all(m.header.frame_id == "map" for m, _ in base)
    assert {round(seconds_of(m.header.stamp), 3) for m, _ in base} <= {round(t, 3) for t in _stamps(got["pose"])}
    assert max(math.hypot(m.pose.pose.position.x - g.position.x, m.pose.pose.position.y - g.position.y)
               for m, g in base) < 0.05
    assert max(abs(math.remainder(yaw_from_quat(m.pose.pose.orientation) - yaw_from_quat(g.orientation),
                                  2 * math.pi)) for m, g in base) < 0.02
    cov = np.array(base[-1][0].pose.covariance).reshape(6, 6)
    assert np.allclose(cov, np.diag([0.0225] * 3 + [0.000625] * 3))
    assert "initial pose searched" in (tmp_path / "ndt.log").read_text()
    statuses = [st for m in got["diagnostics"] for st in m.status if st.name.endswith("localization")]
    searched = [int({kv.key: kv.value for kv in st.values}["searched"]) for st in statuses]
    assert searched[0] == 17 * 17 * 15 and statuses[0].message.startswith("ok (searched"), statuses[0]
    assert max(m.pose.position.x for m in got["pose"]) > 1.5          # followed it along the lane
    the_map = load_map(package_share("config", "maps", "yard.pcd"))
    aligned = to_cloud(cloud_xyz(got["aligned"][-1]))
    assert len(aligned.points) > 1000
    assert np.median(np.asarray(aligned.compute_point_cloud_distance(the_map))) < 0.15

def test_sim_bridge_brakes_when_the_commands_stop(tmp_path):
    dom = domain_id()
    probe = Probe(dom)
    n = probe.node
    gt = []
    n.create_subscription(PoseStamped, "/ground_truth/pose", gt.append, 100)
    # drive at 1 m/s until t = 2 s, then fall silent
    code = _drive_sim(probe, dom, tmp_path, 5.0, until=2.0, lockstep_timeout=0.05)
    log = (tmp_path / "sim.log").read_text()
    assert code == 0, log
    t = _stamps(gt)
    x = np.array([m.pose.position.x for m in gt])

    def speed(t0: float, t1: float) -> float:
        sel = (t >= t0) & (t <= t1)
        return float((x[sel][-1] - x[sel][0]) / (t[sel][-1] - t[sel][0]))
    assert speed(1.0, 2.0) > 0.7                        # it drove while commanded
    assert abs(speed(4.0, 5.0)) < 0.02                  # and stands still once the commands went stale
    assert "/ctrl_raw stale" in log


class _StandIn:
    """Plays sim_bridge and the localizer for a planner under test: /clock every 0.05 s sim (about
    real time), /joint_states with it, /ndt_pose at 10 Hz of a vehicle standing at the origin."""

    def __init__(self, probe, lockstep: bool = False):
        self.probe = probe
        self.t = 0.0
        self.lockstep = lockstep
        """Like sim_bridge in lockstep: at each control tick (k * 0.2 s), wait for its command."""
        self.answered: set[float] = set()
        probe.node.create_subscription(AckermannDriveStamped, "/ctrl_raw", lambda m: self.answered.add(
            round(seconds_of(m.header.stamp), 2)), 100)
        self.clock_pub = probe.node.create_publisher(Clock, "/clock", 10)
        self.pose_pub = probe.node.create_publisher(PoseStamped, "/ndt_pose", 10)
        self.joint_pub = probe.node.create_publisher(JointState, "/joint_states", 10)

    def advance(self, until: float, pose: str = "fresh") -> None:
        """To sim time ``until``; ``pose``: fresh, nan (bad poses) or none (no pose: it goes stale)."""
        while self.t < until - 1e-9:
            self.t = t = round(self.t + 0.05, 6)
            self.clock_pub.publish(Clock(clock=stamp_of(t)))
            js = JointState(name=["hitch_joint"], position=[0.0])
            js.header.stamp = stamp_of(t)
            self.joint_pub.publish(js)
            if abs(t * 10 - round(t * 10)) < 1e-6:
                if pose == "fresh":
                    self.pose_pub.publish(pose_stamped("map", t, 0.0, 0.0, 0.0))
                elif pose == "nan":
                    self.pose_pub.publish(pose_stamped("map", t, math.nan, 0.0, 0.0))
            self.probe.spin_for(0.05)
            if self.lockstep and abs(t / 0.2 - round(t / 0.2)) < 1e-6:
                self.probe.spin_until(lambda: round(t, 2) in self.answered, 30.0)


def _values(status: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.status[0].values}


def test_planner_brakes_on_a_stale_pose_and_resumes(tmp_path):
    dom = domain_id()
    probe = Probe(dom)
    n = probe.node
    cmds, missions, status = [], [], []
    n.create_subscription(AckermannDriveStamped, "/ctrl_raw", cmds.append, 100)
    n.create_subscription(String, "/nmpc/mission", lambda m: missions.append(m.data), LATCHED)
    n.create_subscription(DiagnosticArray, "/nmpc/status", status.append, 100)
    stand_in = _StandIn(probe)
    path_pub = n.create_publisher(Path, "/global_path", LATCHED)
    goal_pub = n.create_publisher(PoseStamped, "/goal_pose", 10)
    proc = start("nmpc_planner", dom, *node_args("nmpc_planner", SHORT, tmp_path, wait_for_path=False),
                 log=tmp_path / "planner.log")
    advance, pose_pub = stand_in.advance, stand_in.pose_pub

    def window(t0: float, t1: float) -> list[float]:
        return [c.drive.speed for c in cmds if t0 < seconds_of(c.header.stamp) <= t1]

    try:
        assert probe.spin_until(lambda: missions and missions[-1] == "waiting", 60.0), "planner did not start"
        while not window(0.0, 1e9) or max(window(0.0, 1e9)) <= 0.05:   # until it drives
            advance(stand_in.t + 0.5)
            assert stand_in.t < 30.0, "the planner never commanded a speed"
        t1 = stand_in.t
        advance(t1 + 1.0)
        advance(t1 + 1.6, pose="nan")             # NaN poses are rejected, not used
        # bad messages of every other kind are rejected too (and the node lives on)
        pose_pub.publish(pose_stamped("map", t1 - 0.5, 0.0, 0.0, 0.0))              # out of order
        pose_pub.publish(pose_stamped("odom", stand_in.t, 0.0, 0.0, 0.0))           # wrong frame
        empty = Path()
        empty.header.frame_id = "map"
        path_pub.publish(empty)                                                     # empty path
        probe.spin_for(0.3)                       # the latched topic keeps one sample: let it go out
        wrong = Path()
        wrong.header.frame_id = "odom"
        wrong.poses = [pose_stamped("odom", 0.0, float(x), 0.0, 0.0) for x in range(5)]
        path_pub.publish(wrong)                                                     # wrong frame
        goal_pub.publish(pose_stamped("map", stand_in.t, math.inf, 0.0, 0.0))       # inf goal
        probe.spin_for(0.3)
        advance(t1 + 3.0, pose="none")            # no pose at all: stale 0.5 s after the last good one
        advance(t1 + 5.0)
        probe.spin_for(1.0)                       # let the last commands arrive
        alive = proc.poll() is None
        fresh = window(t1 + 0.2, t1 + 1.0)
        stale = window(t1 + 1.0 + 0.5 + 0.25, t1 + 3.0)
        resumed = window(t1 + 4.0, t1 + 5.0)
    finally:
        code = stop(proc)
        probe.close()
    log = (tmp_path / "planner.log").read_text()
    assert alive, log
    trace = [(round(seconds_of(c.header.stamp), 2), round(c.drive.speed, 2)) for c in cmds]
    assert fresh and min(fresh) > 0.05, (t1, trace)
    assert stale and max(abs(v) for v in stale) == 0.0, stale
    assert resumed and max(resumed) > 0.05, resumed
    assert any(m.startswith("stopped: pose stale") for m in missions), missions
    def rejected(key: str) -> int:
        return max(int(_values(s)[f"rejected_{key}"]) for s in status)
    assert rejected("pose") >= 3 and rejected("path") >= 2 and rejected("goal") >= 1, log
    assert all(math.isfinite(c.drive.speed) and abs(c.drive.speed) <= 1.0 for c in cmds)
    assert code == 0, log


class _FarGoal:
    """The planner on short_goal.yaml with a stand-in sim; once it has tracked for a second, a new
    /goal_pose 50 m away: a long route (the 180-stage problem), whose solve outlasts a tick on any
    machine. ``status``: every nmpc/status; ``before``: the index of the first after the goal."""

    def __init__(self, tmp_path, lockstep: bool, **overrides):
        dom = domain_id()
        self.lockstep = lockstep
        self.probe = Probe(dom)
        self.status = []
        self.probe.node.create_subscription(DiagnosticArray, "/nmpc/status",
                                            lambda m: self.status.append(_values(m)), 100)
        goal_pub = self.probe.node.create_publisher(PoseStamped, "/goal_pose", 10)
        self.stand_in = _StandIn(self.probe, lockstep=lockstep)
        self.log = tmp_path / "planner.log"
        self.proc = start("nmpc_planner", dom,
                          *node_args("nmpc_planner", ROOT / "test" / "data" / "short_goal.yaml", tmp_path,
                                     route_lockstep=lockstep, **overrides), log=self.log)
        try:
            while not any(s.get("mode") == "track" for s in self.status):   # the first route, then tracking
                self.stand_in.advance(self.stand_in.t + 0.5)
                assert self.stand_in.t < 60.0, "the planner never started tracking"
            # a second of tracking first: without input lockstep the stand-in can outpace the planner's
            # first ticks (a deadline missed at the start); what follows the goal is what the tests look at
            self.stand_in.advance(self.stand_in.t + 1.0)
            self.probe.spin_for(0.3)
            self.before, self.t_goal = len(self.status), self.stand_in.t
            goal_pub.publish(pose_stamped("map", self.stand_in.t, 40.0, 30.0, 0.0))
        except BaseException:
            self.close()
            raise

    def pending(self) -> bool:
        """The new route's solve has started (a status since the goal says so)."""
        return any(s.get("route_pending") == "yes" for s in self.status[self.before:])

    def installed(self) -> bool:
        """The new route is in place: planned in line (route lockstep: the log says so), or seen pending
        and then no longer."""
        if self.lockstep:
            return "route to the new goal in" in self.log.read_text()
        return self.pending() and self.status[-1].get("route_pending") == "no"

    def close(self) -> int:
        code = stop(self.proc)
        self.probe.close()
        return code


def _goal_mid_mission(tmp_path, lockstep: bool, **overrides):
    """:class:`_FarGoal` until the new route is in place. Returns (the last status before the goal and
    all after it, commanded tick stamps, sim time of the goal, end time, log)."""
    far = _FarGoal(tmp_path, lockstep, **overrides)
    stand_in, status = far.stand_in, far.status
    try:
        while not far.installed():
            stand_in.advance(stand_in.t + 0.2)
            assert stand_in.t < 120.0, "the new route was never installed"
        stand_in.advance(stand_in.t + 0.6)
        far.probe.spin_for(0.5)
    finally:
        code = far.close()
    log = far.log.read_text()
    assert code == 0, log
    return status[far.before - 1:], stand_in.answered, far.t_goal, stand_in.t, log


def test_planner_plans_a_new_goal_route_off_the_control_thread(tmp_path):
    import re

    after, ticks, t_goal, t_end, log = _goal_mid_mission(tmp_path, lockstep=False)
    pending = [s for s in after if s.get("route_pending") == "yes"]
    # while the route solve ran, every tick was still a full solve on the control thread
    assert pending and all(s["mode"] == "track" and s["solver_status"] for s in pending), after
    # (no assertion on missed deadlines here: with the stand-in running free, a busy machine can make a
    # control solve outlast a tick whatever the route thread does; the lockstep test below asserts it)
    # the distance is to the new goal (50 m; the old one was 10 m away). Latency compensation moves the
    # standing stand-in by the commands sent since its pose's stamp, which depends on message timing
    # (up to about 0.1 s at 1 m/s, and more on a loaded machine): hence not a centimetre tolerance
    assert float(after[-1]["distance_to_goal"]) == pytest.approx(math.hypot(40.0, 30.0), abs=0.3)
    assert re.search(r"route to the new goal in ([0-9.]+) s \(off the control thread\)", log), log
    expected = [round(0.2 * k, 2) for k in range(math.ceil(5 * t_goal), int(5 * t_end) - 1)]
    assert set(expected) <= ticks, sorted(set(expected) - ticks)      # a command for every tick


def test_planner_in_route_lockstep_holds_the_tick_for_the_route(tmp_path):
    import re

    # eight obstacle slots in the route problem (one obstacle, the rest far away): a solve of several
    # ticks, so that holding the tick for it shows
    after, ticks, t_goal, t_end, log = _goal_mid_mission(tmp_path, lockstep=True, **{"planner.max_obstacles": 8})
    solve = float(re.search(r"route to the new goal in ([0-9.]+) s \(in line\)", log).group(1))
    assert solve > 0.2, log                                  # longer than a tick in wall time, and yet
    assert not [s for s in after if s.get("route_pending") == "yes"], after   # planned in the tick that took the goal
    assert after[-1]["missed_deadlines"] == after[0]["missed_deadlines"], after[-1]
    expected = [round(0.2 * k, 2) for k in range(math.ceil(5 * t_goal), int(5 * t_end) - 1)]
    assert set(expected) <= ticks, sorted(set(expected) - ticks)


@pytest.mark.parametrize("script, args, key", [
    ("nmpc_planner", ["-p", "planner.horizon:=100000"], "planner.horizon"),
    ("nmpc_planner", ["-p", "direction:=sideways"], "direction"),
    ("nmpc_planner", ["-p", "vehicle.trailer_length:=-4.0"], "vehicle.trailer_length"),
    ("nmpc_planner", ["-p", "goal:=[1.0, 2.0]"], "goal"),
    ("sim_bridge", ["-p", "vehicle.extra_trailer_length:=[5.0, 5.0]", "-p", "start:=[0.0, 0.0, 0.0, 0.1, 0.1, 0.1, 0.1]"],
     "expected finite [x, y, yaw, up to 3 hitches]"),
    ("nmpc_planner", ["-p", "vehicle.extra_trailer_length:=[5.0, -1.0]"], "vehicle.extra_trailer_length[1]"),
    ("nmpc_planner", ["-p", "vehicle.extra_trailer_length:=[5.0]", "-p", "vehicle.extra_hitch_offset:=[1.0, 2.0]"],
     "vehicle.extra_hitch_offset: 2 entries for 1 extra trailer"),
    ("sim_bridge", ["-p", "physics_dt:=1.0"], "physics_dt"),
    ("sim_bridge", ["-p", "obstacles:=[1.0, 2.0]"], "obstacles"),
    ("ndt_localizer", ["-p", "initial_pose:=[1.0, 2.0]"], "initial_pose"),
    ("ndt_localizer", ["-p", "map_file:=/nonexistent/site.pcd"], "map_file"),
    ("ndt_localizer", ["-p", "pose_covariance:=[0.1, 0.1, 0.1, 0.01, 0.01, -0.01]"], "pose_covariance"),
    ("ndt_localizer", ["-p", f"map_file:={ROOT / 'test' / 'data' / 'bad_map.pcd'}"], "not finite"),
])
def test_nodes_reject_bad_parameters_with_one_line_and_status_2(script, args, key):
    res = subprocess.run([str(BIN / script), "--ros-args", *args], env=env_for(domain_id()), capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip() and "build time" not in ln]
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in res.stderr, res.stderr


def test_a_node_refuses_an_unknown_executor_with_one_line_and_status_2():
    env = {**env_for(domain_id()), "TT_EXECUTOR": "multi"}
    res = subprocess.run([str(BIN / "state_publisher")], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip() and "build time" not in ln]
    assert lines == ["state_publisher: error: TT_EXECUTOR: must be events or single, got 'multi'"], res.stderr


def _bringup(out, *args):
    res = subprocess.run([str(BIN / "tt-bringup"), str(SHORT), "--out", str(out), *args, "--wall-timeout", "300",
                          "--domain-id", str(domain_id())], capture_output=True, text=True, timeout=420, env=env_for(0))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return json.loads((out / "metrics.json").read_text())


# what a run measures of the machine, not of the mission (missed_deadlines: solves longer than a tick;
# maneuver_time_s: the wall time of the first planning)
TIMING = {"solve_time_ms", "real_time_factor", "cpu_s_per_sim_s", "diagnostics", "missed_deadlines",
          "maneuver_time_s"}


def test_bringup_survives_a_stalled_localizer_and_a_killed_perception_and_the_run_repeats(tmp_path):
    """The localizer's output stalled (every pose of 1.5 s dropped by a relay): the planner notices it
    and holds still meanwhile; perception killed at 6 s and restarted 2 s of sim time later (the
    simulation holds where it is killed and restarted): it still reports the post. Run twice, every
    mission ends the same way, with the same faults handled, its counts within 2 % and its figures within
    1 cm (or 0.01 rad): what a relay drops is announced on lockstep/withheld, and the kill and the
    restart fall between the same two messages. (Most runs repeat to the bit; under load a run has
    differed by up to 7 mm in its final error, the cause not found.)"""
    faults = ("--fault", "stall_localizer:1.5@3", "--fault", "kill_perception:6")
    res = subprocess.run([str(BIN / "tt-bringup"), str(SHORT), "--out", str(tmp_path / "faults"), *faults,
                          "--wall-timeout", "300", "--domain-id", str(domain_id())], capture_output=True, text=True,
                         timeout=420, env=env_for(0))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    for line in ("perception killed at sim 6.1 s", "perception restarted at sim 8.1 s"):
        assert line in res.stdout, res.stdout[-3000:]
    first = json.loads((tmp_path / "faults" / "metrics.json").read_text())
    assert first["success"] and first["collisions"] == 0
    assert first["stale_ticks"] >= 3          # it noticed the stall and held still meanwhile
    assert [f["kind"] for f in first["faults"]] == ["stall_localizer", "kill_perception"]
    assert first["obstacles_detected"] == 1                  # perception reported the post
    second = _bringup(tmp_path / "again", *faults)

    def same(a, b) -> bool:
        if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str):
            return a == b
        if isinstance(a, int) and isinstance(b, int):
            return abs(a - b) <= max(1, 0.02 * abs(a))
        if isinstance(a, (int, float)) and isinstance(b, (int, float)):
            return abs(a - b) <= 0.01
        if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            return all(same(x, y) for x, y in zip(a, b))
        if isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys():
            return all(same(a[k], b[k]) for k in a)
        return a == b
    differ = {k: (v, second.get(k)) for k, v in first.items() if k not in TIMING and not same(v, second.get(k))}
    assert not differ, differ
    print("figures that differ from the first run:",
          sorted(k for k, v in first.items() if k not in TIMING and v != second.get(k)))


def test_bringup_rejects_a_bad_fault_before_writing_anything(tmp_path):
    out = tmp_path / "never"
    res = subprocess.run([str(BIN / "tt-bringup"), str(SHORT), "--out", str(out), "--fault", "drop_pose:2.0"],
                         capture_output=True, text=True, timeout=120, env=env_for(domain_id()))
    assert res.returncode == 2 and "drop_pose" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


@pytest.mark.parametrize("bad, needle", [("sim_bridg:lidar.channels=8", "did you mean 'sim_bridge'"),
                                         ("sim_bridge:lidar.chanels=8", "did you mean 'lidar.channels'"),
                                         ("sim_bridge=8", "NODE:PARAM=VALUE")])
def test_bringup_rejects_a_bad_set_before_writing_anything(tmp_path, bad, needle):
    out = tmp_path / "never"
    res = subprocess.run([str(BIN / "tt-bringup"), str(SHORT), "--out", str(out), "--set", bad],
                         capture_output=True, text=True, timeout=120, env=env_for(domain_id()))
    assert res.returncode == 2 and needle in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not out.exists()


def test_bringup_set_reaches_the_nodes_run_parameters(tmp_path):
    import argparse
    import yaml
    from evaluation.bringup import _write_params, parse_set
    from evaluation.scenario import load_scenario
    args = argparse.Namespace(known_obstacles=False, realtime=False, gui=False, record=False,
                              set=[parse_set("sim_bridge:lidar.resolution_deg=0.4"),
                                   parse_set("nmpc_planner:planner.transient_plan=false"),
                                   parse_set("nmpc_planner:planner.route_solver=fatrop")])
    files = _write_params(tmp_path, load_scenario(SHORT), args)
    sim = yaml.safe_load(files["sim_bridge"][-1].read_text())["/**/sim_bridge"]["ros__parameters"]
    planner = yaml.safe_load(files["nmpc_planner"][-1].read_text())["/**/nmpc_planner"]["ros__parameters"]
    # one spelling of each, nested where the run file nests its section (it held planner.* nested:
    # a flat duplicate lost to it)
    assert sim["lidar"]["resolution_deg"] == 0.4 and "lidar.resolution_deg" not in sim
    assert planner["planner"]["transient_plan"] is False and planner["planner"]["route_solver"] == "fatrop"
    assert not any(k.startswith("planner.") for k in planner)
    # and the node's parameters, read the way rclpy reads the node's parameter files, carry them
    probe = ("import sys, rclpy\nfrom rclpy.node import Node\n"
             "rclpy.init(args=['--ros-args'] + [a for f in sys.argv[1:] for a in ('--params-file', f)])\n"
             "n = Node('nmpc_planner')\n"
             "print(n.declare_parameter('planner.route_solver', 'none').value, "
             "n.declare_parameter('planner.transient_plan', True).value)\n")
    res = subprocess.run([sys.executable, "-c", probe, *map(str, files["nmpc_planner"])], capture_output=True,
                         text=True, timeout=120, env=env_for(domain_id()))
    assert res.stdout.split() == ["fatrop", "False"], res.stderr


def test_bringup_stops_every_node_on_sigterm(tmp_path):
    import os
    import signal
    import time

    out = tmp_path / "term"
    proc = subprocess.Popen([str(BIN / "tt-bringup"), str(SHORT), "--out", str(out), "--wall-timeout", "300",
                             "--domain-id", str(domain_id())], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=env_for(0))

    def ours():   # the stack's processes: their command lines name params files under out
        found = []
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                cmdline = open(f"/proc/{pid}/cmdline", "rb").read().decode(errors="replace")
            except OSError:
                continue
            if str(out / "params") in cmdline and int(pid) != proc.pid:
                found.append(int(pid))
        return found
    try:
        deadline = time.monotonic() + 120
        while len(ours()) < 4 and time.monotonic() < deadline:
            time.sleep(0.5)
        assert len(ours()) >= 4, "the nodes did not start"
        time.sleep(3.0)
        proc.send_signal(signal.SIGTERM)
        text, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert ours() == [], text[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["outcome"] == "interrupted" and not metrics["success"]
    assert proc.returncode == 1


def test_every_node_is_a_lean_node_without_default_qos_event_handlers():
    """rclpy's default QoS-event handlers are waitables in every wait: with them, a node with 21
    subscriptions spent 0.67 ms of CPU per message received, without 0.37 ms. The nodes use LeanNode."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import String as Str
    from nmpc_planner.ros.planner_node import NmpcPlannerNode
    from nmpc_planner.ros.waypoint_node import WaypointLoader
    from perception.ros.ndt_node import NdtLocalizer
    from perception.ros.perception_node import Perception
    from evaluation.fault_relay import FaultRelay
    from evaluation.recorder import Recorder
    from tt_common.ros.lifecycle import ManagedNode
    from tt_common.ros.lifecycle_manager import LifecycleManager
    from tt_common.ros.node import LeanEndpoints, LeanNode
    from sim_bridge.ros.sim_node import SimBridge
    for cls in (NmpcPlannerNode, WaypointLoader, NdtLocalizer, Perception, FaultRelay, Recorder, SimBridge,
                LifecycleManager):
        assert issubclass(cls, LeanEndpoints), cls
    for cls in (NmpcPlannerNode, NdtLocalizer, Perception):         # the managed (lifecycle) nodes
        assert issubclass(cls, ManagedNode), cls
    context = Context()
    rclpy.init(context=context, domain_id=domain_id())
    try:
        node = LeanNode("lean", context=context)
        sub = node.create_subscription(Str, "/lean", lambda m: None, 10)
        pub = node.create_publisher(Str, "/lean", 10)
        assert sub.event_handlers == [] and pub.event_handlers == [] and not list(node.waitables)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


_RUN_NODE_SCRIPT = """
import sys, rclpy
from tt_common.ros.node import run_node
def run(node, executor):
    if sys.argv[1] == "shutdown":
        rclpy.shutdown()          # what rclpy's SIGINT handler does, here at a known moment
    raise RuntimeError("Unable to convert call argument '0' to Python object")
sys.exit(run_node("probe", lambda args: object(), ["probe"], run=run))
"""


@pytest.mark.parametrize("when, code", [("shutdown", 0), ("running", 1)])
def test_run_node_exits_cleanly_only_when_the_error_comes_after_shutdown(when, code):
    """Under load, SIGINT can shut the context down while the executor takes a message; rclpy then
    raises from the take (CI saw sim_bridge exit 1 so). That is a clean stop; the same error while
    the context still runs is a real failure and keeps its traceback."""
    import sys
    res = subprocess.run([sys.executable, "-c", _RUN_NODE_SCRIPT, when], env=env_for(domain_id()),
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert res.returncode == code, res.stderr
    assert ("Traceback" in res.stderr) == (code != 0), res.stderr
    if code == 0:
        assert "RuntimeError from rclpy while shutting down, ignored" in res.stderr


def test_the_recorder_stopped_mid_stream_writes_every_message_it_took(tmp_path):
    """Ctrl-C while big scans stream in: the bag closes readable, with exactly the messages its
    metadata counts (Python raises KeyboardInterrupt on the thread the callbacks run on; when the
    bag was written there, an interrupt inside a write left a message in the file but not in the
    count), and the reliable command stream has no gap."""
    from rosbags.rosbag2 import Reader
    from evaluation.recorder import get_message
    from rclpy.serialization import deserialize_message
    from tt_common.ros.conversions import xyz_cloud_msg
    from tt_common.ros.qos import QOS

    dom = domain_id()
    bag = tmp_path / "bag"
    log = tmp_path / "record.log"
    rec = start("tt-record", dom, "-p", f"output:={bag}", "-p", "topics:=[/points_raw, /ctrl_raw]", log=log)
    probe = Probe(dom)
    try:
        scans = probe.node.create_publisher(PointCloud2, "/points_raw", QOS["sensor"])
        # a deep history: a reliable writer keeping the last 10 overwrites what a reader busy with big
        # scans has not acknowledged yet (a gap seen under load, the publisher's, not the recorder's)
        deep = copy.copy(QOS["reliable"])
        deep.depth = 200
        cmds = probe.node.create_publisher(AckermannDriveStamped, "/ctrl_raw", deep)
        assert probe.spin_until(lambda: scans.get_subscription_count() and cmds.get_subscription_count(), 30)
        xyz = np.random.default_rng(0).uniform(-30, 30, (30_000, 3))
        for i in range(150):
            t = 0.01 * (i + 1)
            scans.publish(xyz_cloud_msg(xyz, "velodyne", stamp_of(t)))
            cmd = AckermannDriveStamped()
            cmd.header.stamp = stamp_of(t)
            cmds.publish(cmd)
            probe.spin_for(0.005)
            if i == 120:
                rec.send_signal(2)          # SIGINT while the stream goes on
        assert rec.wait(30) == 0, log.read_text()[-2000:]
    finally:
        stop(rec)
        probe.close()
    text = log.read_text()
    assert "Traceback" not in text, text[-2000:]
    with Reader(bag) as reader:
        read = [(conn.topic, raw) for conn, _, raw in reader.messages()]
        assert len(read) == reader.message_count > 0
        for conn in reader.connections:
            assert conn.msgcount == sum(topic == conn.topic for topic, _ in read), conn.topic
        closed = int(text.split("bag closed: ")[1].split()[0])
        assert closed == reader.message_count
    stamps = [round(seconds_of(deserialize_message(raw, get_message(BY_NAME[topic].type)).header.stamp), 3)
              for topic, raw in read if topic == "/ctrl_raw"]
    assert stamps and all(abs(b - a - 0.01) < 1e-6 for a, b in zip(stamps, stamps[1:])), stamps


def test_a_ctrl_c_inside_a_bag_write_cannot_leave_the_bag_miscounted(tmp_path):
    """Python delivers Ctrl-C as a KeyboardInterrupt on the main thread, between any two bytecodes of
    whatever runs there. Modelled here by a bag storage that raises it on the main thread right after
    writing its 5th message: the recorder writes the bag on its own thread, so every message taken is
    written and counted once (writing in the subscription callback, the bag held one message more
    than its metadata counted)."""
    import threading
    import rclpy
    from rclpy.context import Context
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import Reader
    from evaluation.recorder import Recorder

    bag = tmp_path / "bag"
    context = Context()
    rclpy.init(args=["tt_record", "--ros-args", "-p", f"output:={bag}", "-p", "topics:=[/ctrl_raw]"],
               context=context, domain_id=domain_id())
    try:
        rec = Recorder(context=context)
        storage_write, on_main = rec.writer.storage.write, []

        def write(*args):
            storage_write(*args)
            if threading.current_thread() is threading.main_thread():
                on_main.append(1)
                if len(on_main) == 5:
                    raise KeyboardInterrupt
        rec.writer.storage.write = write
        take = next(iter(rec.subscriptions)).callback
        taken = 0
        try:
            for i in range(20):
                cmd = AckermannDriveStamped()
                cmd.header.stamp = stamp_of(0.2 * i)
                take(serialize_message(cmd))
                taken += 1
        except KeyboardInterrupt:
            pass
        rec.shutdown()
        rec.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    with Reader(bag) as reader:
        assert reader.message_count == len(list(reader.messages())) == taken


def test_planner_rejects_a_goal_inside_an_obstacle_holds_still_and_takes_the_next_goal(tmp_path):
    """A goal parameter inside a known obstacle is refused before the vehicle moves (the reason on
    nmpc/mission, zero commands); a valid goal_pose afterwards starts the mission."""
    dom = domain_id()
    probe = Probe(dom)
    missions, cmds = [], []
    probe.node.create_subscription(String, "/nmpc/mission", lambda m: missions.append(m.data), LATCHED)
    probe.node.create_subscription(AckermannDriveStamped, "/ctrl_raw", cmds.append, 100)
    goal_pub = probe.node.create_publisher(PoseStamped, "/goal_pose", 10)
    stand_in = _StandIn(probe)
    proc = start("nmpc_planner", dom, *node_args("nmpc_planner", ROOT / "test" / "data" / "short_goal.yaml", tmp_path,
                                                 obstacles=[5.0, 3.5, 0.8, 10.0, 0.3, 1.0]),
                 log=tmp_path / "planner.log")
    try:
        while not any(m.startswith("rejected") for m in missions):
            stand_in.advance(stand_in.t + 0.5)
            assert stand_in.t < 60.0, "the goal was never rejected"
        stand_in.advance(stand_in.t + 2.0)            # held still meanwhile
        held = [c.drive.speed for c in cmds]
        goal_pub.publish(pose_stamped("map", stand_in.t, 10.0, -3.0, 0.0))     # a reachable goal
        while not any(abs(c.drive.speed) > 0.05 for c in cmds):
            stand_in.advance(stand_in.t + 0.5)
            assert stand_in.t < 120.0, "the next goal was never taken"
    finally:
        code = stop(proc)
        probe.close()
    log = (tmp_path / "planner.log").read_text()
    rejected = next(m for m in missions if m.startswith("rejected"))
    assert "goal: (10.00, 0.00) lies inside obstacle 1 at (10.00, 0.30)" in rejected, rejected
    assert held and all(v == 0.0 for v in held), held
    assert missions[-1] == "running" and "mission rejected: goal:" in log, missions
    assert code == 0, log


def test_bringup_overrides_come_last_and_a_bad_file_is_refused(tmp_path):
    """``tt-bringup --overrides FILE``: the file follows every node's shipped and run files (so it beats
    them, test_launch.py checks rcl's order); a file that is not a ROS params file exits 2 in one line."""
    import argparse
    from evaluation.bringup import _write_params
    from evaluation.scenario import load_scenario
    mine = tmp_path / "my_site.yaml"
    mine.write_text("/**:\n  ros__parameters:\n    planner: {speed_max: 0.3}\n")
    args = argparse.Namespace(known_obstacles=False, realtime=False, gui=False, record=False, set=[],
                              overrides=mine)
    files = _write_params(tmp_path / "run", load_scenario(SHORT), args)
    assert all(f[-1] == mine and len(f) >= 3 for f in files.values()), files
    bad = tmp_path / "bad.yaml"
    bad.write_text("planner: {speed_max: 0.3}\n")              # no node key, no ros__parameters
    out = tmp_path / "never"
    res = subprocess.run([str(BIN / "tt-bringup"), str(SHORT), "--out", str(out), "--overrides", str(bad)],
                         capture_output=True, text=True, timeout=120, env=env_for(domain_id()))
    assert res.returncode == 2 and "--overrides" in res.stderr and "not a ROS params file" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr and not out.exists()


def test_the_route_thread_runs_a_plan_before_the_background_builds_queued_ahead_of_it():
    """The planner node builds the route optimiser's buckets as background jobs: a plan submitted after
    them runs as soon as the running job ends, and the builds after it."""
    import threading

    from nmpc_planner.route_worker import RouteThread as _RouteThread

    pool, ran, release = _RouteThread(), [], threading.Event()
    first = pool.submit(lambda: (release.wait(30), ran.append("running"))[1])
    builds = [pool.submit(ran.append, f"build {m}", background=True) for m in (60, 120)]
    plan = pool.submit(ran.append, "plan")
    release.set()
    for future in (first, plan, *builds):
        future.result(timeout=30)
    pool.shutdown()
    assert ran == ["running", "plan", "build 60", "build 120"]


def test_the_planner_rejects_a_path_whose_curvature_change_needs_more_than_path_error_max(tmp_path):
    """A global_path whose S-bend the transients bound puts beyond planner.path_error_max: refused on
    the route thread before the vehicle moves (mission ``rejected: path: the curvature change at ...``),
    the vehicle held still, and the node waits for the next path."""
    from test_feasibility import _s_curve

    dom = domain_id()
    probe = Probe(dom)
    missions, cmds = [], []
    probe.node.create_subscription(String, "/nmpc/mission", lambda m: missions.append(m.data), LATCHED)
    probe.node.create_subscription(AckermannDriveStamped, "/ctrl_raw", lambda m: cmds.append(m.drive.speed), 100)
    path_pub = probe.node.create_publisher(Path, "/global_path", LATCHED)
    stand_in = _StandIn(probe)
    log = tmp_path / "planner.log"
    proc = start("nmpc_planner", dom, *node_args("nmpc_planner", SHORT, tmp_path, **{"planner.path_error_max": 0.01}),
                 log=log)
    try:
        assert probe.spin_until(lambda: missions and missions[-1] == "waiting", 60.0), "planner did not start"
        path = Path()
        path.header.frame_id = "map"
        path.poses = [pose_stamped("map", 0.0, x, y, 0.0) for x, y in _s_curve()]
        path_pub.publish(path)
        while not any(m.startswith("rejected") for m in missions):
            stand_in.advance(stand_in.t + 0.2)
            assert stand_in.t < 60.0, (missions, log.read_text()[-2000:])
        stand_in.advance(stand_in.t + 1.0)
        alive = proc.poll() is None
    finally:
        stop(proc)
        probe.close()
    rejected = next(m for m in missions if m.startswith("rejected"))
    assert rejected.startswith("rejected: path: the curvature change at ") and \
        "planner.path_error_max allows 0.010 m" in rejected, rejected
    assert alive and cmds and max(abs(v) for v in cmds) == 0.0, cmds


def test_a_planner_whose_solves_keep_failing_ends_the_mission_and_holds_still(tmp_path):
    """Five failed solves in a row (IPOPT allowed one iteration) end the mission ``failed: solver``
    as tt-headless ends it: every command after it is a stop, and no later solve resumes it."""
    dom = domain_id()
    probe = Probe(dom)
    status, missions = [], []
    probe.node.create_subscription(DiagnosticArray, "/nmpc/status", lambda m: status.append(_values(m)), 100)
    probe.node.create_subscription(String, "/nmpc/mission", lambda m: missions.append(m.data), LATCHED)
    stand_in = _StandIn(probe)
    cmds = []
    probe.node.create_subscription(AckermannDriveStamped, "/ctrl_raw", lambda m: cmds.append(
        (seconds_of(m.header.stamp), m.drive.speed)), 100)
    log = tmp_path / "planner.log"
    proc = start("nmpc_planner", dom, *node_args("nmpc_planner", ROOT / "test" / "data" / "short_goal.yaml", tmp_path,
                                                 **{"planner.solver": "ipopt", "planner.max_iter": 1,
                                                    "planner.global_route": False}), log=log)
    try:
        while "failed: solver" not in missions:
            stand_in.advance(stand_in.t + 0.2)
            assert stand_in.t < 60.0, (missions, log.read_text()[-2000:])
        ended = stand_in.t
        stand_in.advance(stand_in.t + 3.0)
        probe.spin_for(0.5)
    finally:
        stop(proc)
        probe.close()
    assert missions[-1] == "failed: solver", missions
    failures = [int(s["solver_failures"]) for s in status if "solver_failures" in s]
    assert failures[-4:] == [1, 2, 3, 4], failures          # the status of each; the fifth ended the mission
    after = [v for t, v in cmds if t > ended + 0.3]
    assert len(after) >= 10 and all(v == 0.0 for v in after), after


def test_the_planner_stopped_in_the_middle_of_a_route_optimisation_exits_0(tmp_path):
    """SIGINT while a 50 m route is being optimised (in route lockstep, the tick waiting for it): the
    process ends with 0. How long the stop took is printed (measured, not asserted: a busy machine
    stretches it)."""
    import time

    far = _FarGoal(tmp_path, lockstep=True, **{"planner.max_obstacles": 8})
    stand_in = far.stand_in
    try:
        # the tick that takes the goal plans its route in line (about 1.1 s here): the first tick left
        # unanswered for 0.3 s is inside that optimisation (an rti tick is answered in milliseconds)
        stand_in.lockstep = False
        while True:
            stand_in.advance(round(stand_in.t + 0.2, 6))
            tick = round(stand_in.t, 2)
            if not far.probe.spin_until(lambda: tick in stand_in.answered, 0.3):
                break
            assert stand_in.t < far.t_goal + 10.0, "no tick waited for the route"
        sent = time.monotonic()
        far.proc.send_signal(signal.SIGINT)
        code = far.proc.wait(timeout=120)
        took = time.monotonic() - sent
    finally:
        far.close()
    text = far.log.read_text()
    print(f"the planner stopped {took:.2f} s after SIGINT, mid route optimisation")
    assert code == 0, (code, text[-2000:])
    assert "Traceback" not in text, text[-2000:]


@pytest.mark.parametrize("delay", [1.0, 1.5])
def test_the_planner_stopped_while_it_builds_its_route_optimiser_exits_cleanly(tmp_path, delay):
    """SIGINT ``delay`` s after the NLP is built, while the route optimiser's problems are being built in
    the background: the process ends with 0. (Without the route thread's join at shutdown it crashed
    when it exited with that thread inside CasADi: about one stop in four here.)"""
    import signal
    import time

    log = tmp_path / "planner.log"
    dom = domain_id()
    proc = subprocess.Popen([str(BIN / "nmpc_planner"), "--ros-args", "--params-file",
                             str(ROOT / "config" / "vehicle.yaml"), "--params-file",
                             str(ROOT / "config" / "nmpc_planner.yaml")], env=env_for(dom),
                            stdout=open(log, "w"), stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120
        while "NLP built" not in log.read_text() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert "NLP built" in log.read_text(), log.read_text()
        time.sleep(delay)
        assert "route optimiser built" not in log.read_text()       # the background builds still run
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 0, (code, log.read_text()[-2000:])
