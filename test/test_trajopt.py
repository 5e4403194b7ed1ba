"""The whole-mission trajectory optimisation that refines the coarse route."""

import numpy as np
import pytest

from conftest import SCENARIOS
from nmpc_planner.feasibility import rectangle_circle_clearance
from nmpc_planner.model import make_plant, steady_curvature
from nmpc_planner.path import PathTracker, ReferencePath, polyline_lengths
from nmpc_planner.route import mission_route
from evaluation.scenario import load_scenario
import dataclasses

from nmpc_planner.ocp import SETTINGS_CHOICES
from nmpc_planner.trajopt import ROUTE_SOLVERS, RouteRefiner, StagewiseMission, stages_for


def _route(sc):
    s = sc.settings
    return mission_route(sc.start, sc.goal.state, sc.direction_sign(), sc.obstacles, s.route_clearance,
                         1.03 / steady_curvature(s.hitch_max, sc.vehicle), bounds=(s.x_range, s.y_range))


_SOLVED = {}


def _solve(name: str, solver: str):
    if (name, solver) not in _SOLVED:
        sc = load_scenario(SCENARIOS / f"{name}.yaml")
        route = _route(sc)
        opt = ROUTE_SOLVERS[solver](sc.settings, sc.vehicle, stages_for(route), len(sc.obstacles))
        traj = opt.solve(sc.start, sc.goal.state[:3], sc.direction_sign(), route, sc.obstacles)
        assert traj is not None
        _SOLVED[name, solver] = sc, opt, traj
    return _SOLVED[name, solver]


@pytest.fixture(scope="module", params=[("forward_obstacles", "ipopt"), ("backward_obstacles", "ipopt"),
                                        ("forward_obstacles", "fatrop"), ("backward_obstacles", "fatrop")],
                ids=lambda p: "-".join(p))
def solved(request):
    return _solve(*request.param)


def test_polyline_lengths_are_the_arc_length_of_the_x_y_columns():
    states = np.array([[0.0, 0.0, 0.3, 0.1], [3.0, 0.0, -1.0, 0.2], [3.0, 4.0, 2.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    assert np.allclose(polyline_lengths(states), [0.0, 3.0, 7.0, 12.0])        # yaw and hitch ignored
    path = ReferencePath.from_trajectory(states[:3], np.zeros(2))
    assert path.length == pytest.approx(7.0)


def test_trajectory_ends_on_the_goal_pose_within_the_limits(solved):
    sc, opt, traj = solved
    X = traj.states
    np.testing.assert_allclose(X[0], sc.start, atol=1e-9)
    np.testing.assert_allclose(X[-1, :2], sc.goal.state[:2], atol=1e-6)
    assert abs(np.angle(np.exp(1j * (X[-1, 2] - sc.goal.yaw)))) < 1e-6
    assert np.abs(X[:, 3]).max() <= opt.hitch_bounds[0] + 1e-6 < sc.settings.hitch_max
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


@pytest.mark.parametrize("name", ["forward_obstacles", "backward_obstacles"])
def test_the_stagewise_problem_has_the_same_solution_as_the_ipopt_one(name):
    # two statements of one problem: fatrop on the stage-wise one lands where IPOPT does
    _, _, ipopt = _solve(name, "ipopt")
    _, _, fatrop = _solve(name, "fatrop")
    assert fatrop.travel == pytest.approx(ipopt.travel, abs=1e-4)
    assert np.abs(fatrop.states - ipopt.states).max() < 1e-3
    assert np.abs(fatrop.steer - ipopt.steer).max() < 1e-3


def test_every_route_solver_setting_has_a_problem():
    assert set(ROUTE_SOLVERS) == set(SETTINGS_CHOICES["route_solver"])


def test_ipopt_takes_over_a_route_that_fatrop_does_not_solve(monkeypatch):
    sc = load_scenario(SCENARIOS / "forward_obstacles.yaml")
    route = _route(sc)
    monkeypatch.setattr(StagewiseMission, "solve", lambda self, *args: None)
    refiner = RouteRefiner(dataclasses.replace(sc.settings, route_solver="fatrop"), sc.vehicle)
    traj = refiner.refine(sc.start, sc.goal.state[:3], sc.direction_sign(), route, sc.obstacles)
    assert traj is not None and refiner.fallbacks == 1 and refiner.failures == 0
    assert ("ipopt", stages_for(route)) in refiner._cache
    assert refiner.last.startswith(f"ipopt after fatrop: {stages_for(route)} stages, travel {traj.travel:.1f} m")


def test_the_route_bench_re_plans_from_along_the_solved_route_and_summarises_per_group():
    """``tt-bench-route``'s routes and tables (its timings are never asserted)."""
    from evaluation.route_bench import REPLAN_FRACTIONS, main, routes, summary, tables
    items = routes(fields=1)
    groups = [r.group for r in items]
    assert groups.count("paper missions") == 2 and groups.count("random fields") == 2
    assert groups.count("paper re-plans") == 2 * len(REPLAN_FRACTIONS)
    replans = [r for r in items if r.group == "paper re-plans"]
    # each re-plan starts further along towards the goal
    to_goal = [np.hypot(*(r.start[:2] - r.scenario.goal.state[:2])) for r in replans[:len(REPLAN_FRACTIONS)]]
    assert to_goal == sorted(to_goal, reverse=True) and to_goal[-1] > 1.0
    row = {"group": "paper missions", "route": "a", "stages": 60, "difference_m": 2e-5, "fatrop_fallback": False,
           "fatrop_solves": 2}
    rows = [dict(row, ipopt_ms=100.0, fatrop_ms=20.0, ipopt_solved=True, fatrop_solved=True, ipopt_iterations=40,
                 fatrop_iterations=20),
            dict(row, route="b", group="random fields", ipopt_ms=30.0, fatrop_ms=30.0, ipopt_solved=True,
                 fatrop_solved=False, fatrop_fallback=True, difference_m=None, ipopt_iterations=9, fatrop_iterations=None,
                 fatrop_solves=None)]
    by = {g["group"]: g for g in summary(rows)}
    assert by["paper missions"]["ratio"] == pytest.approx(5.0)
    assert by["all routes"]["routes"] == 2 and by["all routes"]["fatrop_solved"] == 1
    assert by["all routes"]["fallbacks"] == 1 and by["all routes"]["difference_m"] == pytest.approx(2e-5)
    assert by["paper missions"]["resolved"] == 1 and by["random fields"]["resolved"] == 0
    text = tables(rows, summary(rows))
    assert "| a | 60 | 100 | 40 | 20 | 20 | 0.02 |" in text and "| b |" not in text   # fields: summary only
    assert main(["--fields", "-1"]) == 2


@pytest.mark.parametrize("rounds, solved", [(StagewiseMission.SCREEN_ROUNDS, True), (1, False)])
def test_a_screened_out_obstacle_that_comes_too_close_is_solved_again(monkeypatch, rounds, solved):
    # one obstacle per stage, chosen on the warm start: the first solution cuts past an obstacle its
    # stages left out; the check catches it and the re-solve (each stage with the obstacle nearest
    # to that solution) lands on IPOPT's solution; with no re-solve allowed, the route is refused
    name = "forward_obstacles"
    sc, _, ipopt = _solve(name, "ipopt")
    route = _route(sc)
    monkeypatch.setattr("nmpc_planner.trajopt.STAGE_OBSTACLES", 1)
    monkeypatch.setattr(StagewiseMission, "SCREEN_ROUNDS", rounds)
    opt = StagewiseMission(sc.settings, sc.vehicle, stages_for(route), len(sc.obstacles))
    assert opt.J == 1
    traj = opt.solve(sc.start, sc.goal.state[:3], sc.direction_sign(), route, sc.obstacles)
    if not solved:
        assert traj is None
        return
    assert traj.solves >= 2 and traj.max_slack < 1e-6
    assert np.min(opt.clearances(traj.states, sc.obstacles)) >= -1e-5
    assert traj.travel == pytest.approx(ipopt.travel, abs=1e-4)
    assert np.abs(traj.states - ipopt.states).max() < 1e-3
