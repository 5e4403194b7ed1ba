"""The public Python API: a planner in a user's own simulation loop, and the steering-only mode."""

import re

import numpy as np
import pytest

from conftest import ROOT
from nmpc_planner import Goal, LocalPlanner, Mission, NmpcSettings, ReferencePath, VehicleParams
from nmpc_planner.model import make_plant


def test_the_readme_example_drives_the_planner_to_its_goal():
    # the README's example, run as written (its own loop and stand-in simulator)
    readme = (ROOT / "README.md").read_text()
    code = re.search(r"<!-- api-example -->\s*```python\n(.*?)```", readme, re.S).group(1)
    assert len(code.strip().splitlines()) <= 17, code
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    goal, state = scope["goal"], scope["state"]
    assert scope["reached"], state
    assert np.hypot(state[0] - goal.x, state[1] - goal.y) <= goal.tolerance


def _reversing_off_the_path(speed_known: bool, steps: int = 100):
    """Reverse along y = 0 towards -x at a constant 0.5 m/s that the simulator imposes, starting 0.8 m
    beside the path: with ``speed_known`` the planner is told the speed (steering-only mode)."""
    vehicle = VehicleParams.load()
    settings = NmpcSettings(solver="rti", horizon=40, speed_max=0.5, hitch_max=0.7)
    path = ReferencePath.from_waypoints(np.array([[0.0, 0.0], [-30.0, 0.0]]))
    start = np.array([0.0, 0.8, 0.0, 0.0])
    planner = LocalPlanner(vehicle, settings, Mission(Goal(-30.0, 0.0, 0.0), "backward", path), start)
    plant = make_plant(vehicle, settings.dt)
    state, planned, hitch, lateral = start, [], [], []
    for _ in range(steps):
        out = planner.step(state, speed=-0.5) if speed_known else planner.step(state)
        planned.append(out.result.u[:, 0].copy())
        state = plant(state, np.array([-0.5, out.u[1]]))       # the simulator drives at its own speed
        planner.after_move(state)
        hitch.append(abs(state[3]))
        lateral.append(abs(state[1]))
    return np.array(planned), np.array(hitch), np.array(lateral), out


def test_steering_only_mode_plans_with_the_callers_speed_and_keeps_the_hitch():
    planned, hitch, lateral, out = _reversing_off_the_path(speed_known=True)
    assert np.allclose(planned, -0.5)                 # every planned speed is the one the caller drives
    assert np.allclose(out.u[0], -0.5) and out.mode == "track"
    assert hitch.max() <= 0.7 + 1e-3                  # the hitch stays within its limit
    assert lateral[-1] < 0.1                          # and the trailer is back on the path, 10 m on


def test_without_the_speed_the_planner_plans_a_speed_of_its_own():
    # the same run with the speed withheld: the NMPC plans speeds that the simulator never drives
    planned, _, _, _ = _reversing_off_the_path(speed_known=False, steps=10)
    assert np.abs(planned + 0.5).max() > 0.05


def test_steering_only_mode_asks_for_the_speed_it_needs_to_recover_a_jackknife():
    vehicle = VehicleParams.load()
    settings = NmpcSettings(solver="rti", horizon=40, speed_max=0.5, hitch_max=0.7)
    start = np.array([0.0, 0.0, 0.0, 1.05])                     # folded beyond the limit, reversing
    planner = LocalPlanner(vehicle, settings, Mission(Goal(-15.0, 0.0, 0.0), "backward"), start)
    out = planner.step(start, speed=-0.3)
    assert out.mode == "needs_speed" and out.requested_speed is not None and out.requested_speed > 0
    assert out.u[0] == out.requested_speed                      # the steering was planned for that speed
    normal = planner.step(np.array([0.0, 0.0, 0.0, 0.0]), speed=-0.3)   # folded back in: its speed again
    assert normal.requested_speed is None and normal.u[0] == -0.3


@pytest.mark.parametrize("length", [1e-6, 0.05, 1.0, 1e5])
def test_a_path_of_any_length_is_resampled_with_finite_curvature(length):
    # the curvature is smoothed over about 0.5 m, at most over the path's own points
    from nmpc_planner.path import point_count
    path = ReferencePath.from_waypoints(np.array([[0.0, 0.0], [length, 0.0], [length, length]]))
    assert len(path.s) == point_count(2 * length) and path.length == pytest.approx(2 * length)
    assert np.all(np.isfinite(path.curvature)) and np.all(np.isfinite(path.heading))
    assert path.heading[0] == pytest.approx(0.0) and path.heading[-1] == pytest.approx(np.pi / 2)


def test_a_long_path_keeps_its_points_close_enough_to_hold_a_corner():
    # two 2.5 km legs at a right angle: at 2000 points (2.5 m apart) the reference would cut the corner by
    # up to 0.9 m; points at most 0.1 m apart cut it by at most 0.1 / (2 sqrt 2) m
    from nmpc_planner.path import MAX_SPACING, polyline_distance
    path = ReferencePath.from_waypoints(np.array([[0.0, 0.0], [2500.0, 0.0], [2500.0, 2500.0]]))
    assert np.max(np.diff(path.s)) <= MAX_SPACING + 1e-9
    assert polyline_distance(np.array([[2500.0, 0.0]]), path.points)[0] <= MAX_SPACING / (2 * np.sqrt(2)) + 1e-9
    arc = ReferencePath.arc((0.0, 0.0), 1000.0, 0.0, 2.0)        # 2 km of a circle
    assert np.max(np.diff(arc.s)) <= MAX_SPACING + 1e-9
    short = ReferencePath.from_waypoints(np.array([[0.0, 0.0], [150.0, 0.0]]))   # short paths keep 2000 points
    assert len(short.s) == 2000
