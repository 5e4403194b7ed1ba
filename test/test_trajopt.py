"""The whole-mission trajectory optimisation that refines the coarse route."""

import numpy as np
import pytest

from conftest import SCENARIOS
from nmpc_planner.feasibility import rectangle_circle_clearance
from nmpc_planner.model import make_plant, steady_curvature
from nmpc_planner.path import PathTracker, ReferencePath
from nmpc_planner.route import mission_route
from evaluation.scenario import load_scenario
from nmpc_planner.trajopt import MissionOptimizer, stages_for


@pytest.fixture(scope="module", params=["forward_obstacles", "backward_obstacles"])
def solved(request):
    sc = load_scenario(SCENARIOS / f"{request.param}.yaml")
    s = sc.settings
    route = mission_route(sc.start, sc.goal.state, sc.direction_sign(), sc.obstacles, s.route_clearance,
                          1.03 / steady_curvature(s.hitch_max, sc.vehicle), bounds=(s.x_range, s.y_range))
    opt = MissionOptimizer(s, sc.vehicle, stages_for(route), len(sc.obstacles))
    traj = opt.solve(sc.start, sc.goal.state[:3], sc.direction_sign(), route, sc.obstacles)
    assert traj is not None
    return sc, opt, traj


def test_trajectory_ends_on_the_goal_pose_within_the_limits(solved):
    sc, opt, traj = solved
    X = traj.states
    np.testing.assert_allclose(X[0], sc.start, atol=1e-9)
    np.testing.assert_allclose(X[-1, :2], sc.goal.state[:2], atol=1e-6)
    assert abs(np.angle(np.exp(1j * (X[-1, 2] - sc.goal.yaw)))) < 1e-6
    assert np.abs(X[:, 3]).max() <= opt.hitch_bound + 1e-6 < sc.settings.hitch_max
    assert np.abs(traj.steer).max() <= opt.steer_bound + 1e-6
    (x0, x1), (y0, y1) = sc.settings.x_range, sc.settings.y_range
    assert x0 - 1e-6 <= X[:, 0].min() and X[:, 0].max() <= x1 + 1e-6
    assert y0 - 1e-6 <= X[:, 1].min() and X[:, 1].max() <= y1 + 1e-6
    assert traj.max_slack < 1e-6
    # the true rectangles clear every obstacle along the trajectory
    for state in X:
        for rect in sc.vehicle.rectangles(state):
            for ox, oy, r in sc.obstacles:
                assert rectangle_circle_clearance(rect, np.array([ox, oy]), r) > sc.settings.safety_margin


def test_trajectory_is_what_the_plant_does_with_its_steering(solved):
    # each stage, integrated finely on the plant from its planned state with its steering, lands
    # on the next planned state (stage by stage: reversing is open-loop unstable, a whole replay
    # would diverge whatever the plan)
    sc, opt, traj = solved
    plant = make_plant(sc.vehicle, traj.travel / opt.M, substeps=10)   # unit speed: time = travel
    worst = max(float(np.max(np.abs(plant(x, np.array([float(sc.direction_sign()), d])) - x_next)))
                for x, d, x_next in zip(traj.states[:-1], traj.steer, traj.states[1:]))
    assert worst < 1e-4


def test_tracker_uses_the_trajectory_hitch_and_steering(solved):
    sc, _, traj = solved
    path = ReferencePath.from_trajectory(traj.states, traj.steer)
    assert len(path.s) >= 2000 and path.hitch is not None
    tracker = PathTracker(path, sc.vehicle, sc.direction_sign(), sc.settings.horizon, sc.settings.dt,
                          sc.settings.speed_max)
    ref, uref = tracker.reference(traj.states[0])
    assert ref[0, 3] == pytest.approx(traj.states[0, 3], abs=1e-6)
    end = path.index_at(path.length)
    assert path.hitch[end] == pytest.approx(traj.states[-1, 3], abs=1e-6)
    assert np.abs(uref[:, 1]).max() <= np.abs(traj.steer).max() + 1e-9
