"""Missions that cannot succeed are refused before anything drives, with a line that names why."""

from __future__ import annotations

import copy
import subprocess
import sys

import numpy as np
import pytest
import yaml

from conftest import ROOT, SCENARIOS
from evaluation.closed_loop import run_closed_loop
from evaluation.scenario import load_scenario, parse_scenario
from nmpc_planner.feasibility import InfeasibleMission
from tt_common.errors import ConfigError

GOAL = yaml.safe_load((ROOT / "test" / "data" / "short_goal.yaml").read_text())
PATH = yaml.safe_load((ROOT / "test" / "data" / "short_path.yaml").read_text())


def refusal(data: dict) -> str:
    with pytest.raises(InfeasibleMission) as err:
        parse_scenario(data)
    return str(err.value)


def with_(data: dict, **changes) -> dict:
    out = copy.deepcopy(data)
    for key, value in changes.items():
        out[key] = value
    return out


@pytest.mark.parametrize("data, words", [
    # the vehicle stands on a post
    (with_(GOAL, obstacles=[{"x": 2.0, "y": 0.0, "radius": 0.5}]), ["start:", "overlaps obstacle 0 at (2.00, 0.00)"]),
    # the goal lies inside a post, or within its safety margin
    (with_(GOAL, obstacles=[{"x": 10.0, "y": 0.5, "radius": 0.8}]), ["goal: (10.00, 0.00) lies inside obstacle 0"]),
    (with_(GOAL, obstacles=[{"x": 10.0, "y": 1.0, "radius": 0.8}]), ["goal:", "plus the 0.3 m safety margin"]),
    # the trailer axle is clear, but the tractor at the goal pose sits on a post
    (with_(GOAL, obstacles=[{"x": 14.5, "y": 0.0, "radius": 0.5}]), ["goal: the vehicle at the goal pose overlaps obstacle 0"]),
    # a path through a post
    (with_(PATH, obstacles=[{"x": 8.0, "y": 0.2, "radius": 0.5}]), ["path: point", "lies inside obstacle 0 at (8.00, 0.20)"]),
    # a path leaving the position box
    (with_(PATH, path={"type": "waypoints", "points": [[0.0, 0.0], [10.0, 0.0], [10.0, 60.0], [10.0, 0.0]]}),
     ["path: point", "outside limits.y_range [-10, 50]"]),
])
def test_infeasible_missions_are_refused_naming_the_obstacle_or_point(data, words):
    text = refusal(data)
    for w in words:
        assert w in text, text
    assert "\n" not in text


def test_shipped_scenarios_are_all_feasible():
    for path in sorted(SCENARIOS.glob("*.yaml")):
        load_scenario(path)              # raises on an infeasible one


def test_headless_refuses_a_goal_inside_an_obstacle_at_once_with_exit_2(tmp_path):
    bad = tmp_path / "goal_in_post.yaml"
    bad.write_text(yaml.safe_dump(with_(GOAL, obstacles=[{"x": 10.0, "y": 0.2, "radius": 1.0}])))
    out = tmp_path / "out"
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); from evaluation.cli import headless_main; "
            f"raise SystemExit(headless_main([{str(bad)!r}, '--out', {str(out)!r}]))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 2, res.stderr
    assert len(lines) == 1 and "goal: (10.00, 0.00) lies inside obstacle 0" in lines[0], res.stderr
    assert "Traceback" not in res.stderr and not out.exists()                  # nothing half-written


def test_a_goal_fenced_in_by_obstacles_ends_at_once_with_no_route():
    # a ring of posts around the goal, no gap the vehicle fits through
    # (16 posts on a 7 m ring around the vehicle at the goal: gaps of 0.95 m, the vehicle needs 1.6 m)
    ring = [{"x": 23.0 + 7.0 * float(np.cos(a)), "y": 7.0 * float(np.sin(a)), "radius": 0.9}
            for a in np.linspace(0.0, 2 * np.pi, 16, endpoint=False)]
    data = with_(GOAL, goal={"x": 20.0, "y": 0.0, "yaw": 0.0, "tolerance": 0.2, "yaw_tolerance": 0.1},
                 obstacles=ring, max_time=600.0)
    metrics, log = run_closed_loop(parse_scenario(data))
    assert metrics["outcome"] == "no_route" and not metrics["success"]
    assert "no route from (" in metrics["no_route"]
    assert metrics["steps"] == 0 and len(log.state) == 1        # it never moved


def test_a_narrow_gap_the_vehicle_fits_through_is_a_route():
    # two posts 2.6 m apart across the lane: narrower than twice the route clearance, wider than
    # the vehicle (1 m) with its margins; the mission goes through it
    posts = [{"x": 6.0, "y": 1.3 + 0.5, "radius": 0.5}, {"x": 6.0, "y": -1.3 - 0.5, "radius": 0.5}]
    data = with_(GOAL, goal={"x": 14.0, "y": 0.0, "yaw": 0.0, "tolerance": 0.2, "yaw_tolerance": 0.1},
                 obstacles=posts)
    metrics, _ = run_closed_loop(parse_scenario(data))
    assert metrics["outcome"] != "no_route", metrics
    assert metrics["collisions"] == 0


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d["planner"].update(horizon=100000), "planner.horizon"),
    (lambda d: d["obstacles"].append({"x": 1e308, "y": 0.0, "radius": 1.0}), "obstacles[1].x"),
    (lambda d: d["obstacles"].append({"x": 30.0, "y": 0.0, "radius": 1e4}), "obstacles[1].radius"),
    (lambda d: d["goal"].update(x=-3e5), "goal.x"),
    (lambda d: d.update(max_time=1e9), "max_time"),
    (lambda d: d.update(obstacles=[{"x": 40.0, "y": 40.0, "radius": 0.1}] * 1001), "obstacles"),
    (lambda d: d.update(plant={"substeps": 10 ** 6}), "plant.substeps"),
])
def test_out_of_range_numbers_are_refused_naming_the_key(mutate, key):
    data = copy.deepcopy(GOAL)
    mutate(data)
    with pytest.raises(ConfigError) as err:
        parse_scenario(data)
    assert key in str(err.value), str(err.value)


def test_an_obstacle_far_outside_the_box_changes_nothing():
    data = copy.deepcopy(GOAL)
    far = copy.deepcopy(GOAL)
    far["obstacles"].append({"x": 9.0e4, "y": -9.0e4, "radius": 5.0})
    base, _ = run_closed_loop(parse_scenario(data), max_steps=40)
    with_far, _ = run_closed_loop(parse_scenario(far), max_steps=40)
    for key in ("outcome", "steps", "final_position_error_m", "max_abs_hitch_rad", "min_clearance_m"):
        assert with_far[key] == pytest.approx(base[key]), key


def _arc_mission(radius: float, direction: str = "forward") -> dict:
    """short_path.yaml on a quarter circle of ``radius`` from the start (hitch_max 0.7, margin 0.03)."""
    return with_(PATH, obstacles=[], direction=direction,
                 path={"type": "arc", "center": [0.0, radius], "radius": radius, "start_angle": -1.5707963267948966,
                       "end_angle": 0.0},
                 goal={"x": radius, "y": radius, "yaw": 1.5707963267948966, "hitch": 0.0, "tolerance": 0.2,
                       "yaw_tolerance": 0.1})


@pytest.mark.parametrize("direction", ["forward", "backward"])
def test_a_circle_tighter_than_the_hitch_limit_is_refused_naming_the_arc_length_and_the_values(direction):
    """R 4 m: the steady hitch atan(L2 / R) = 0.785 rad, beyond 0.67 (hitch_max 0.7 - hitch_margin 0.03)
    by more than the 10 % margin."""
    text = refusal(_arc_mission(4.0, direction))
    assert "path: at 0.00 m of 6.28 m (curvature +0.250 1/m, radius 4.00 m)" in text, text
    assert "needs a hitch of 0.785 rad, planner.hitch_max - planner.hitch_margin allows 0.670 rad" in text, text


def test_a_circle_within_the_margin_is_accepted_with_a_warning_and_one_inside_without():
    near = parse_scenario(_arc_mission(5.0))          # 0.675 rad: above 0.670, within 10 %
    assert len(near.warnings) == 1 and "needs a hitch of 0.675 rad" in near.warnings[0], near.warnings
    assert "within planner.path_limit_margin (0.1)" in near.warnings[0]
    assert parse_scenario(_arc_mission(5.5)).warnings == ()      # 0.629 rad
    strict = with_(_arc_mission(5.0), planner={**PATH["planner"], "path_limit_margin": 0.0})
    assert "needs a hitch of 0.675 rad" in refusal(strict)


def test_a_path_turning_beyond_the_steering_limit_is_refused_naming_the_steering():
    """With steering_max 0.22 rad the R 5.5 m circle (steady steering 0.272 rad) asks too much of the
    steering, though its hitch (0.629 rad) is within its limit."""
    data = with_(_arc_mission(5.5), limits={**PATH["limits"], "steering_max": 0.22})
    text = refusal(data)
    assert "needs a steering of 0.272 rad, planner.steering_max allows 0.220 rad" in text, text


def test_headless_warns_of_a_path_near_the_limit_and_runs(tmp_path):
    scenario = tmp_path / "near.yaml"
    scenario.write_text(yaml.safe_dump(with_(_arc_mission(5.0), max_time=0.4)))
    out = tmp_path / "out"
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); from evaluation.cli import headless_main; "
            f"raise SystemExit(headless_main([{str(scenario)!r}, '--out', {str(out)!r}, '--quiet', '--no-plots']))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    lines = [line for line in res.stderr.splitlines() if "warning" in line]
    assert len(lines) == 1 and lines[0].startswith("tt-headless: warning: path: at "), res.stderr
    assert (out / "metrics.json").is_file(), res.stderr


def _s_curve(radius: float = 6.0, straight: float = 8.0) -> list[list[float]]:
    """A straight, a quarter circle to the left, then at once one to the right: at the switch the
    steady hitch swings from +0.59 to -0.59 rad (R 6 m) within a trailer length."""
    pts = [[x, 0.0] for x in np.arange(0.0, straight, 0.1)]
    for a in np.arange(0.0, np.pi / 2, 0.1 / radius):
        pts.append([straight + radius * np.sin(a), radius - radius * np.cos(a)])
    x1, y1 = pts[-1]
    for a in np.arange(0.0, np.pi / 2, 0.1 / radius):
        pts.append([x1 + radius - radius * np.cos(a), y1 + radius * np.sin(a)])
    return [[round(float(x), 4), round(float(y), 4)] for x, y in pts]


def _s_mission(direction: str = "forward", **planner) -> dict:
    pts = _s_curve()
    return with_(PATH, obstacles=[], direction=direction, path={"type": "waypoints", "points": pts},
                 planner={**PATH["planner"], **planner},
                 goal={"x": pts[-1][0], "y": pts[-1][1], "yaw": 1.5707963267948966, "hitch": 0.0, "tolerance": 0.2,
                       "yaw_tolerance": 0.1})


@pytest.mark.parametrize("direction", ["forward", "backward"])
def test_a_curvature_change_faster_than_the_hitch_is_refused_by_its_bound_naming_the_arc_length(direction):
    """The S-curve's switch asks the hitch to turn faster than full steering turns it; the transients
    bound there (solved) decides: refused beyond planner.path_error_max by more than the margin,
    accepted with a warning within it, silently below it. The straight lane has no such change."""
    from nmpc_planner.feasibility import curvature_changes, path_change_limits

    def check(**planner):
        sc = parse_scenario(_s_mission(direction, **planner))
        return path_change_limits(sc.vehicle, sc.settings, sc.path, sc.direction_sign())

    sc = parse_scenario(_s_mission(direction))
    (a, b, ratio), = curvature_changes(sc.vehicle, sc.settings, sc.path, sc.direction_sign())
    assert a < 8.0 + 3.0 * np.pi < b and b - a < 10.0 and ratio > 1.0      # around the switch, at 17.42 m
    with pytest.raises(InfeasibleMission) as err:
        check(path_error_max=0.001)
    text = str(err.value)
    assert text.startswith(f"path: the curvature change at {a:.2f}-{b:.2f} m of ") and "times as fast" in text, text
    bound = float(text.split("the transients bound there is ")[1].split(" m")[0])
    assert 0.01 < bound < 0.5 and "planner.path_error_max allows 0.001 m" in text, text
    with pytest.raises(InfeasibleMission):
        check(path_error_max=round(bound / 1.2, 3))
    near = check(path_error_max=round(bound / 1.05, 4))
    assert len(near) == 1 and "within planner.path_limit_margin (0.1)" in near[0], near
    assert check(path_error_max=round(bound * 1.02, 4)) == []
    assert check(path_error_max=0.0) == []                       # not checked
    lane = parse_scenario(PATH)
    assert curvature_changes(lane.vehicle, lane.settings, lane.path, 1) == []


def test_headless_refuses_a_path_whose_curvature_change_needs_more_than_path_error_max(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump(_s_mission(path_error_max=0.01)))
    out = tmp_path / "out"
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); from evaluation.cli import headless_main; "
            f"raise SystemExit(headless_main([{str(scenario)!r}, '--out', {str(out)!r}, '--quiet', '--no-plots']))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith(f"tt-headless: error: {scenario}: path: the curvature change at ") and \
        "planner.path_error_max allows 0.010 m" in lines[0], lines
    assert not out.exists()
