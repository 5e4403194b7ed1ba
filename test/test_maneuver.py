"""Point-to-point manoeuvres: a trajectory to every reachable goal pose (the search's route, refined),
cusps under ``direction: auto``, refusals before moving, and missions that stop progressing."""

import math

import numpy as np
import pytest

from evaluation.closed_loop import run_closed_loop
from evaluation.scenario import parse_scenario
from evaluation.fields import field
from nmpc_planner.dubins import dubins_paths
from nmpc_planner.maneuver import plan_maneuver
from nmpc_planner.route import NoRouteError
from nmpc_planner.trajopt import RouteRefiner


def mission(goal, direction="forward", box=(-60.0, 60.0, -60.0, 60.0), obstacles=(), **planner) -> dict:
    return {"name": "p2p", "direction": direction,
            "limits": {"speed_max": 1.0, "steering_max": 0.5, "hitch_max": 0.7,
                       "x_range": list(box[:2]), "y_range": list(box[2:])},
            "planner": {"solver": "rti", **planner}, "start": {"x": 0.0, "y": 0.0, "yaw": 0.0, "hitch": 0.0},
            "goal": {"x": goal[0], "y": goal[1], "yaw": goal[2]},
            "obstacles": [{"x": x, "y": y, "radius": r} for x, y, r in obstacles], "max_time": 300.0}


BAY = ((10.0, 8.0, -math.pi / 2), (-3.0, 40.0, -14.0, 12.0))
"""A bay beside the start, its opening towards the start's lane: reversed into, in a yard with no room
behind the start."""


def test_dubins_paths_end_on_the_goal_for_any_pair_of_poses():
    rng = np.random.default_rng(3)
    for _ in range(200):
        start, goal = rng.uniform(-20, 20, 3), rng.uniform(-20, 20, 3)
        paths = dubins_paths(start, goal, 4.0)
        assert paths, (start, goal)
        for p in paths:
            pts = p.sample(0.05)
            assert np.allclose(pts[-1, :2], goal[:2], atol=1e-6)
            assert abs(math.remainder(pts[-1, 2] - goal[2], 2 * math.pi)) < 1e-6
            step = np.hypot(*np.diff(pts[:, :2], axis=0).T)
            assert np.all(step <= 0.05 + 1e-9)               # continuous, at the spacing asked
            turn = np.abs(np.diff(pts[:, 2])) / np.maximum(step, 1e-12)
            assert np.all(turn[step > 1e-6] <= 1.0 / 4.0 + 1e-5)   # curvature within 1 / radius (chords)
        assert [p.length for p in paths] == sorted(p.length for p in paths)


def test_a_half_turn_in_place_has_a_dubins_path():
    paths = dubins_paths(np.zeros(3), np.array([0.0, 0.0, math.pi]), 5.0)
    assert paths and paths[0].word in ("RLR", "LRL")


def _plan(data):
    sc = parse_scenario(data)
    refiner = RouteRefiner(sc.settings, sc.vehicle)
    return sc, plan_maneuver(refiner, sc.start, sc.goal.state[:3], sc.direction_sign(), sc.cusps, sc.obstacles)


@pytest.mark.parametrize("goal", [(15.0, 8.0, math.pi / 2), (20.0, -6.0, -2.5), (6.0, 0.0, math.pi)])
def test_sideways_and_reversed_headings_get_a_trajectory_to_the_pose(goal):
    sc, m = _plan(mission(goal))
    assert len(m.segments) == 1 and m.segments[0].direction == 1
    end = m.segments[0].trajectory.states[-1]
    assert np.allclose(end[:2], goal[:2], atol=1e-4) and abs(math.remainder(end[2] - goal[2], 2 * math.pi)) < 1e-4
    hitch = m.segments[0].trajectory.states[:, 3]
    assert np.max(np.abs(hitch)) < sc.settings.hitch_max


def test_auto_plans_a_cusp_into_a_bay_beside_the_start():
    goal, box = BAY
    sc, m = _plan(mission(goal, "auto", box))
    directions = [s.direction for s in m.segments]
    assert directions[0] == 1 and directions[-1] == -1 and len(directions) >= 2   # pull forward past it, reverse in
    for seg in m.segments:
        states = seg.trajectory.states
        assert np.max(np.abs(states[:, 3])) < sc.settings.hitch_max
        assert np.all((states[:, 0] >= box[0] - 1e-6) & (states[:, 0] <= box[1] + 1e-6))
        assert np.all((states[:, 1] >= box[2] - 1e-6) & (states[:, 1] <= box[3] + 1e-6))
    for a, b in zip(m.segments, m.segments[1:]):
        assert np.allclose(a.trajectory.states[-1, :3], a.goal, atol=1e-4)
        assert np.allclose(b.trajectory.states[0], a.trajectory.states[-1])     # one continuous plan
    end = m.segments[-1].trajectory.states[-1]
    assert np.allclose(end[:2], goal[:2], atol=0.5) and abs(math.remainder(end[2] - goal[2], 2 * math.pi)) < 0.15


def test_a_single_direction_refuses_the_bay_naming_the_box():
    goal, box = BAY
    with pytest.raises(NoRouteError, match=r"forward inside the position box"):
        _plan(mission(goal, "forward", box))


@pytest.mark.parametrize("direction", ["forward", "backward"])
def test_a_sideways_goal_without_obstacles_is_reached_with_its_heading(direction):
    yaw = 0.0 if direction == "forward" else math.pi
    data = mission((15.0, 8.0, yaw + math.pi / 2), direction)
    data["start"]["yaw"] = yaw
    if direction == "backward":
        data["goal"].update(x=-15.0)                     # behind the trailer: where it reverses to
    sc = parse_scenario(data)
    m, log = run_closed_loop(sc)
    assert m["success"] and m["outcome"] == "goal", m
    assert m["final_yaw_error_rad"] <= sc.goal.yaw_tolerance and m["final_position_error_m"] <= sc.goal.tolerance
    assert m["segments"] == 1 and m["max_abs_hitch_rad"] <= sc.settings.hitch_max + 1e-3
    speeds = log.arrays()["control"][:, 0]
    assert np.all(speeds >= -1e-9) if direction == "forward" else np.all(speeds <= 1e-9)


def test_a_cusp_mission_under_auto_stops_at_the_cusp_and_reverses_into_the_bay():
    goal, box = BAY
    sc = parse_scenario(mission(goal, "auto", box))
    m, log = run_closed_loop(sc)
    assert m["success"], m
    directions = m["segment_directions"]
    assert directions[0] == "forward" and directions[-1] == "backward" and m["segment_at_end"] == m["segments"]
    assert m["max_abs_hitch_rad"] <= sc.settings.hitch_max + 1e-3 and m["collisions"] == 0
    _one_direction_per_segment(log, directions)


def _one_direction_per_segment(log, directions):
    """Each segment drives in its own direction only, and the vehicle stops at every cusp."""
    segment = np.array(log.segment)
    speeds = log.arrays()["control"][:, 0]
    for k, name in enumerate(directions):
        sel = speeds[segment == k]
        assert len(sel) and (np.all(sel >= -0.05) if name == "forward" else np.all(sel <= 0.05)), (k, name)  # settling at a stop
        if k:
            switch = int(np.argmax(segment == k))
            assert abs(speeds[switch - 1]) < 0.05                                # stopped at the cusp


def test_a_mission_that_cannot_progress_ends_stalled_long_before_max_time():
    """The paper's goal-only reference (no planned trajectory) arrives beside a sideways goal with the
    heading wrong and stands there: the stall re-plan does not help, the second stall ends it."""
    sc = parse_scenario(mission((15.0, 8.0, math.pi / 2), global_route=False, stall_time=5.0))
    m, _ = run_closed_loop(sc)
    assert m["outcome"] == "stalled" and "no progress for 5 s" in m["stalled"], m
    assert m["sim_time_s"] < 0.3 * sc.max_time and m["replans"] == 1


def test_an_unreachable_heading_is_refused_before_moving():
    """A goal 4 m ahead facing sideways, in a 12 m wide lane: no room to turn onto that heading."""
    sc = parse_scenario(mission((4.0, 0.0, math.pi / 2), "forward", (-5.0, 12.0, -6.0, 6.0)))
    m, log = run_closed_loop(sc)
    assert m["outcome"] == "no_route" and "no manoeuvre exists to the goal" in m["no_route"]
    assert m["steps"] == 0 and len(log.state) == 1


def test_a_goal_sent_on_goal_pose_to_the_full_stack_is_reached_with_its_heading(tmp_path):
    """The full stack (tt-bringup --goal-pose): the planner node gets the sideways goal on /goal_pose as
    RViz sends it, plans the trajectory before moving and parks on the pose (NDT-localized)."""
    import json
    import subprocess

    from conftest import SCENARIOS
    from rostest import BIN, domain_id, env_for
    out = tmp_path / "run"
    res = subprocess.run([str(BIN / "tt-bringup"), str(SCENARIOS / "fullstack_goal_sideways.yaml"), "--out", str(out),
                          "--goal-pose", "--no-plots", "--wall-timeout", "400", "--domain-id", str(domain_id())],
                         capture_output=True, text=True, timeout=500, env=env_for(0))
    metrics = json.loads((out / "metrics.json").read_text())
    assert res.returncode == 0 and metrics["success"], (metrics.get("outcome"), res.stdout[-3000:])
    assert "goal sent on /goal_pose" in res.stdout
    import yaml
    params = yaml.safe_load((out / "params" / "nmpc_planner.yaml").read_text())["/**/nmpc_planner"]["ros__parameters"]
    assert "goal" not in params                   # the goal came on the topic, not as a parameter
    assert metrics["final_yaw_error_rad"] <= 0.1 and metrics["segment_directions"] == ["forward"]
    assert metrics["segments_driven"] == ["1/1 forward"] and metrics["collisions"] == 0


LANE = ((0.0, 0.0, math.pi), (-15.0, 15.0, -6.0, 6.0))
"""A turn in a lane: the goal is the start turned half round, the trailer axle kept in a 12 m wide lane
(1.2 times the trailer's tightest turning diameter)."""


def test_a_turn_in_a_lane_is_driven_with_several_cusps_and_stays_in_the_lane():
    goal, box = LANE
    sc = parse_scenario(mission(goal, "auto", box))
    m, log = run_closed_loop(sc)
    assert m["success"] and m["outcome"] == "goal", m
    assert m["cusps"] >= 2 and m["collisions"] == 0 and m["max_abs_hitch_rad"] <= sc.settings.hitch_max + 1e-3
    states = log.arrays()["state"]
    assert np.all((states[:, 1] >= box[2] - 0.05) & (states[:, 1] <= box[3] + 0.05))
    _one_direction_per_segment(log, m["segment_directions"])


def test_a_bay_between_two_posts_is_docked_in_reverse():
    posts = ((7.5, 8.0, 0.5), (12.5, 8.0, 0.5))     # 4 m between them for a 1 m wide trailer
    # IPOPT, the shipped default: rti fails its first QPs reversing out of the cusp here (solver_failure)
    sc = parse_scenario(mission((10.0, 8.0, -math.pi / 2), "auto", (0.0, 20.0, -4.0, 11.0), obstacles=posts,
                                solver="ipopt"))
    m, log = run_closed_loop(sc)
    assert m["success"] and m["collisions"] == 0, m
    assert m["segment_directions"][-1] == "backward" and m["cusps"] >= 1
    _one_direction_per_segment(log, m["segment_directions"])


def test_the_forward_obstacle_field_that_the_local_guesses_refused_is_reached():
    sc = parse_scenario(field(141, "forward"))
    m, _ = run_closed_loop(sc)
    assert m["success"] and m["outcome"] == "goal" and m["collisions"] == 0, m


def test_a_goal_edged_towards_by_stall_replans_ends_stalled_with_its_reason():
    """A turn in a lane whose approach stalls 0.3 m off, each stall's re-plan (with a new cusp) getting a
    little closer: the stall re-plans are counted across the cusps and bounded, and the mission ends
    stalled before its max_time instead of re-planning without end (22 re-plans until max_time before)."""
    from evaluation.tight import tight_case
    from nmpc_planner.planner import STALL_REPLANS_MAX
    sc = parse_scenario(tight_case(43, "lane"))
    m, _ = run_closed_loop(sc)
    assert m["outcome"] == "stalled" and "no progress for" in m["stalled"], m
    assert m["replans"] <= STALL_REPLANS_MAX and m["sim_time_s"] < sc.max_time
