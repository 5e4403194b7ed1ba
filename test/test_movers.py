"""Moving obstacles end to end: the script format, the refusals, the tracker's velocity estimate, the
markers that carry it, the simulator's kinematic bodies, the planner that yields to them, headless and
in a short full-stack run."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, SCENARIOS
from evaluation.closed_loop import run_closed_loop
from evaluation.scenario import load_scenario, parse_scenario
from nmpc_planner.feasibility import InfeasibleMission
from nmpc_planner.path import PathTracker, ReferencePath
from nmpc_planner.planner import yield_stops
from perception.clustering import Detection, ObstacleTracker
from tt_common.errors import ConfigError
from tt_common.movers import MovingObstacle, movers_text, parse_movers_text, rows_at
from tt_common.vehicle import VehicleParams

VEH = VehicleParams()
MOVING = ("moving_crossing_backward", "moving_overtaking_forward", "moving_headon_forward")


def test_a_script_moves_at_its_velocity_or_through_its_timed_points():
    cart = MovingObstacle.constant(1.0, 2.0, 0.4, 0.5, -1.0)
    assert np.allclose(cart.position(4.0), [3.0, -2.0]) and np.allclose(cart.velocity_at(4.0), [0.5, -1.0])
    assert cart.final_position() is None
    walker = MovingObstacle.timed(0.0, 0.0, 0.3, [[10.0, 10.0, 0.0], [20.0, 10.0, 0.0], [25.0, 10.0, 5.0]])
    assert np.allclose(walker.position(5.0), [5.0, 0.0]) and np.allclose(walker.velocity_at(5.0), [1.0, 0.0])
    assert np.allclose(walker.position(15.0), [10.0, 0.0]) and np.allclose(walker.velocity_at(15.0), [0.0, 0.0])
    assert np.allclose(walker.position(24.0), [10.0, 4.0]) and np.allclose(walker.velocity_at(24.0), [0.0, 1.0])
    assert np.allclose(walker.position(99.0), [10.0, 5.0]) and np.allclose(walker.velocity_at(99.0), [0.0, 0.0])
    assert np.allclose(rows_at([cart, walker], 5.0), [[3.5, -3.0, 0.4, 0.5, -1.0], [5.0, 0.0, 0.3, 1.0, 0.0]])
    # the simulator node's parameter text reads back to the same scripts
    again = parse_movers_text(movers_text([cart, walker]))
    assert again == (cart, walker)


@pytest.mark.parametrize("entry, needle", [
    ({"x": 0, "y": 0, "radius": 0.4, "velocity": [1, 0], "waypoints": [[1, 1, 0]]}, "give one of them"),
    ({"x": 0, "y": 0, "radius": 0.4, "velocity": [1]}, "obstacles[0].velocity: expected [vx, vy]"),
    ({"x": 0, "y": 0, "radius": 0.4, "velocity": [30, 0]}, "obstacles[0].velocity: must be within +-20"),
    ({"x": 0, "y": 0, "radius": 0.4, "velocity": [15, 15]}, "obstacles[0].velocity: speed must be <= 20"),
    ({"x": 0, "y": 0, "radius": 0.4, "waypoints": [[5, 1, 0], [4, 2, 0]]}, "obstacles[0].waypoints[1].t: times must increase"),
    ({"x": 0, "y": 0, "radius": 0.4, "waypoints": [[0.1, 100, 0]]}, "obstacles[0].waypoints[0]: reaching it needs"),
    ({"x": 0, "y": 0, "radius": 0.4, "waypoints": [[1, 2]]}, "obstacles[0].waypoints[0]: expected [t, x, y]"),
    ({"x": 0, "y": 0, "radius": 0.4, "speed": 1}, "obstacles[0].speed: unknown key"),
])
def test_a_bad_script_is_refused_naming_the_key(entry, needle):
    data = yaml_scenario(obstacles=[entry])
    with pytest.raises(ConfigError) as err:
        parse_scenario(data, source="s.yaml")
    assert needle in str(err.value) and "\n" not in str(err.value)


def yaml_scenario(**extra) -> dict:
    data = {"name": "m", "start": {"x": 0.0, "y": 0.0, "yaw": 0.0}, "goal": {"x": 20.0, "y": 0.0, "yaw": 0.0},
            "path": {"type": "waypoints", "points": [[0.0, 0.0], [20.0, 0.0]]}, "max_time": 60.0,
            "limits": {"x_range": [-10.0, 40.0], "y_range": [-10.0, 10.0]}}
    data.update(extra)
    return data


def test_a_mission_a_mover_makes_impossible_is_refused_before_anything_moves(tmp_path):
    on_start = yaml_scenario(obstacles=[{"x": 3.0, "y": 0.0, "radius": 0.5, "velocity": [0.0, 1.0]}])
    with pytest.raises(InfeasibleMission, match=r"start: .* overlaps moving obstacle 0 .* at t = 0"):
        parse_scenario(on_start)
    parks_on_goal = yaml_scenario(obstacles=[{"x": 20.0, "y": 8.0, "radius": 0.5, "waypoints": [[10.0, 20.0, 0.0]]}])
    with pytest.raises(InfeasibleMission, match=r"goal: moving obstacle 0 .* comes to rest on the goal"):
        parse_scenario(parks_on_goal)
    # from the command line: one line, exit status 2, nothing written
    import yaml
    path = tmp_path / "parks.yaml"
    path.write_text(yaml.safe_dump(parks_on_goal))
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-c", "import sys; from evaluation.cli import headless_main as m; sys.exit(m())",
                          str(path), "--out", str(out), "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "comes to rest on the goal" in res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1 and not out.exists()


def test_the_reference_waits_behind_a_cart_walking_down_the_lane_and_not_for_one_beside_it():
    path = ReferencePath.from_waypoints(np.array([[0.0, 0.0], [60.0, 0.0]]), points=3000)
    tracker = PathTracker(path, VEH, +1, 40, 0.2, 1.0)
    tracker.progress(np.zeros(4))
    ahead = np.array([[12.0, 0.0, 0.4, 0.5, 0.0]])        # 12 m ahead of the trailer axle, walking at 0.5 m/s
    stops = yield_stops(tracker, ahead, VEH, 0.3, 0.2)
    # the leading end (the tractor's front, 6.4 m ahead of the axle) stays margin + 0.5 m short of the
    # cart's edge, which moves on 0.5 m/s * 0.2 s per stage
    lead = VEH.trailer_length + VEH.tractor_wheelbase + VEH.tractor_front_overhang
    first = 12.0 - math.sqrt((0.4 + 0.5 + 0.3) ** 2)          # where the cart starts to cover the path
    assert stops[0] == pytest.approx(first - lead - 0.8, abs=0.03)
    assert np.allclose(np.diff(stops), 0.1, atol=0.03)
    ref, uref = tracker.reference(np.zeros(4), stops)
    assert np.max(ref[:, 0]) <= stops[-1] + 0.03 and np.max(uref[:, 0]) <= 1.0
    beside = np.array([[12.0, 1.8, 0.4, 0.5, 0.0]])        # in the next lane: nothing to wait for
    assert yield_stops(tracker, beside, VEH, 0.3, 0.2) is None


@pytest.mark.parametrize("name", MOVING)
def test_the_planner_keeps_the_margin_to_each_moving_obstacle_headless(name):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    m, log = run_closed_loop(sc)
    assert m["success"], m
    assert m["collisions"] == 0 and m["min_clearance_m"] >= sc.settings.safety_margin - 1e-3
    assert m["max_abs_hitch_rad"] <= sc.settings.hitch_max


@pytest.mark.parametrize("name", ["moving_crossing_backward", "moving_headon_forward"])
def test_without_the_moving_obstacle_the_same_mission_collides(name):
    """The scenarios test something: a planner told nothing of the cart runs into it."""
    m, _ = run_closed_loop(load_scenario(SCENARIOS / f"{name}.yaml"), movers="blind")
    assert m["outcome"] == "collision" and m["collisions"] == 1


def test_the_head_on_vehicle_makes_the_trailer_stop_and_wait_without_backing_away():
    sc = load_scenario(SCENARIOS / "moving_headon_forward.yaml")
    m, log = run_closed_loop(sc)
    speed = np.array(log.control)[:, 0]
    t = np.array(log.t)
    waiting = (t > 22.0) & (t < 42.0)            # the oncoming vehicle stands in the lane (from 17 s)
    assert np.all(np.abs(speed[waiting]) < 0.02)
    assert np.min(speed) >= -1e-6                # it never backs away
    assert m["success"]


def test_the_tracker_estimates_a_cart_velocity_and_leaves_a_jittery_post_static():
    rng = np.random.default_rng(3)
    tracker = ObstacleTracker()
    for k in range(40):
        t = 0.1 * k
        cart = Detection(5.0 + 0.8 * t + rng.normal(0, 0.02), -3.0 + rng.normal(0, 0.02), 0.4, 40)
        post = Detection(10.0 + rng.normal(0, 0.1), 4.0 + rng.normal(0, 0.1), 0.5, 40)
        tracks = tracker.update([cart, post], np.zeros(2), time=t)
    by_x = sorted(tracks, key=lambda tr: tr.x)
    moving, static = by_x[0], by_x[1]
    assert moving.moving and not static.moving
    assert moving.vx == pytest.approx(0.8, abs=0.08) and abs(moving.vy) < 0.08
    assert moving.x == pytest.approx(5.0 + 0.8 * 3.9, abs=0.1)          # no smoothing lag
    assert static.vx == static.vy == 0.0


def test_moving_markers_carry_the_velocity_and_static_readers_skip_them():
    from visualization_msgs.msg import Marker, MarkerArray
    from tt_common.ros.conversions import moving_from_markers, obstacles_from_markers, velocity_arrow
    from tt_common.topics import MOVING_NS, OBSTACLES_NS

    def cylinder(ns, i, x, y, r):
        m = Marker(ns=ns, id=i, type=Marker.CYLINDER, action=Marker.ADD)
        m.header.frame_id = "map"
        m.pose.position.x, m.pose.position.y = x, y
        m.scale.x = m.scale.y = 2 * r
        return m

    post, cart = cylinder(OBSTACLES_NS, 1, 10.0, 4.0, 0.5), cylinder(MOVING_NS, 2, 5.0, -3.0, 0.4)
    msg = MarkerArray(markers=[post, cart, velocity_arrow(cart, 0.8, -0.1)])
    assert np.allclose(obstacles_from_markers(msg), [[10.0, 4.0, 0.5]])
    assert np.allclose(moving_from_markers(msg), [[5.0, -3.0, 0.4, 0.8, -0.1]])
    bad = velocity_arrow(cart, float("nan"), 0.0)
    assert moving_from_markers(MarkerArray(markers=[cart, bad])) is None


@pytest.mark.parametrize("backend", ["analytic", "pybullet"])
def test_the_lidar_sees_a_moving_cart_where_its_script_has_it(backend):
    from sim_bridge.geometry import World
    from sim_bridge.lidar import LidarConfig
    from sim_bridge.world import SimWorld
    cart = MovingObstacle.constant(12.0, -6.0, 0.5, 0.0, 2.0)
    sim = SimWorld(VEH, World("empty"), lidar=LidarConfig(range_noise=0.0), movers=(cart,))
    try:
        sim.reset(np.zeros(4))
        sim.step(3.0)                                  # the cart is at (12, 0) now
        assert np.allclose(sim.mover_circles(), [[12.0, 0.0, 0.5]], atol=1e-9)
        pts = sim.scan(backend)
        origin, rot = sim.lidar_pose()
        xyz = np.column_stack([pts["x"], pts["y"], pts["z"]]).astype(float)
        xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
        world = xyz @ rot.T + origin
        near = np.hypot(world[:, 0] - 12.0, world[:, 1] - 0.0)
        on_cart = (np.abs(near - 0.5) < 0.05) & (world[:, 2] > 0.1)
        assert on_cart.sum() >= 20, backend
    finally:
        sim.close()


def test_the_full_stack_lets_a_perceived_cart_cross_ahead_of_a_reversing_trailer(tmp_path):
    from rostest import BIN, domain_id, env_for
    out = tmp_path / "run"
    res = subprocess.run([str(BIN / "tt-bringup"), str(SCENARIOS / "fullstack_moving_crossing.yaml"), "--out", str(out),
                          "--no-plots", "--wall-timeout", "400", "--domain-id", str(domain_id())],
                         capture_output=True, text=True, timeout=500, env=env_for(0))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    m = json.loads((out / "metrics.json").read_text())
    assert m["success"], m
    assert m["collisions"] == 0 and m["sim_contacts"] == 0
    assert m["min_clearance_m"] >= 0.3                 # to the cart where it truly was, every step
    assert m["moving_tracked"] == 1 and m["moving_velocity_error_m_s"]["median"] < 0.1


def test_the_tracker_flags_a_crossing_cart_and_no_structure_of_the_yard():
    """60 m of the yard's lane loop at 1 m/s, past a container, the fence and a building and round a
    corner: the fitted centres of their corners slide as the viewpoint changes; only the cart crossing
    the lane moves."""
    from perception.pipeline import PerceptionConfig, locate_obstacles, prepare_scan
    from sim_bridge.geometry import load_world
    from sim_bridge.lidar import LidarConfig, xyz
    from sim_bridge.world import SimWorld
    cart = MovingObstacle.constant(24.0, -11.0, 0.4, 0.0, 0.8)
    sim = SimWorld(VEH, load_world("yard"), lidar=LidarConfig(), movers=(cart,))
    config = PerceptionConfig(sensor_height=VEH.lidar_height)
    tracker = ObstacleTracker()
    flagged = {}
    from nmpc_planner.path import read_waypoint_file
    loop = ReferencePath.from_waypoints(read_waypoint_file(ROOT / "config" / "waypoints" / "yard_loop.csv", "loop"))
    try:
        for k in range(600):                          # 60 s at 10 Hz
            t = 0.1 * k
            i = loop.index_at(0.1 * k)
            sim.reset_pose(np.array([*loop.points[i], loop.heading[i], 0.0]))
            sim._physics_steps = int(round(t / sim.physics.physics_dt))
            sim._place_movers()
            origin, rot = sim.lidar_pose()
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = rot, origin
            detections, _ = locate_obstacles(prepare_scan(xyz(sim.scan()), config), pose, config)
            tracker.update(detections, origin[:2], config.max_range, time=t)
            for tr in tracker.tracks:
                if tr.moving and tr.id not in flagged:
                    flagged[tr.id] = (t, cart.position(t), np.array([tr.x, tr.y]))
    finally:
        sim.close()
    # every track ever flagged moving is the cart (a new track each time it comes back into view)
    assert flagged and all(np.hypot(*(truth - seen)) < 0.3 for _, truth, seen in flagged.values()), flagged
    assert min(t for t, _, _ in flagged.values()) < 4.0       # first within 4 s of setting off
