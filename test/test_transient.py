"""Planned transients: the min-max plan, its join onto the path, the triggers, and the closed loop
against the physical bound."""

import dataclasses

import numpy as np
import pytest

from conftest import SCENARIOS
from evaluation.bound import limits_of, min_max_path_error
from evaluation.closed_loop import run_closed_loop
from evaluation.scenario import load_scenario
from nmpc_planner import transient
from nmpc_planner.model import make_plant
from nmpc_planner.planner import LocalPlanner, with_transient


@pytest.fixture(scope="module")
def paper_backward():
    sc = load_scenario(SCENARIOS / "backward_circle_paper_start.yaml")
    limits = limits_of(sc)
    return sc, limits, transient.plan(sc.path, sc.vehicle, limits, sc.start, sc.direction_sign(), 300)


def test_the_plan_is_a_feasible_trajectory_within_its_bound_that_settles(paper_backward):
    sc, limits, plan = paper_backward
    assert plan.settled and plan.presteer
    assert plan.settled_error <= 1.02 * plan.error + 1e-3
    assert np.allclose(plan.states[0], sc.start)
    # the finely integrated plant driven by the plan's inputs follows its states
    plant = make_plant(sc.vehicle, limits.dt)
    x = sc.start.copy()
    for k, steer in enumerate(plan.steer):
        x = plant(x, np.array([-limits.speed, steer]))
        assert np.allclose(x, plan.states[k + 1], atol=1e-4), k
    assert np.max(np.abs(plan.states[:, 3])) <= limits.hitch_max + 1e-6
    assert np.max(np.abs(plan.steer)) <= limits.steering_max + 1e-6
    assert np.max(np.abs(np.diff(plan.steer))) <= limits.steer_rate_max * limits.dt + 1e-6
    # it ends on the circle with the steady hitch
    d, yaw, hitch = transient.steady_offset(sc.path, sc.vehicle, -1, plan.states[-1])
    assert d < 0.05 and yaw < 0.05 and hitch < 0.05


def test_the_joined_path_runs_from_the_start_onto_the_given_path(paper_backward):
    sc, _, plan = paper_backward
    joined = transient.join(sc.path, sc.vehicle, -1, plan, sc.settings.hitch_max)
    assert np.allclose(joined.points[0], sc.start[:2])
    assert np.allclose(joined.points[-1], sc.path.points[-1])
    assert np.max(np.hypot(*np.diff(joined.points, axis=0).T)) < 3 * (joined.s[1] - joined.s[0])
    assert joined.hitch[0] == pytest.approx(0.0, abs=1e-6)          # it carries the plan's hitch ...
    assert joined.hitch[-1] == pytest.approx(sc.goal.hitch, abs=1e-3)   # ... then the steady one


def test_the_bound_over_the_whole_path_is_at_least_that_over_a_prefix():
    sc = load_scenario(SCENARIOS / "transient_backward_circle_r8_cw_hitch.yaml")
    prefix, reached = min_max_path_error(sc, 100)
    whole, _ = min_max_path_error(sc)
    assert not reached
    assert whole >= prefix - 1e-6


def test_a_start_on_the_steady_state_plans_nothing():
    sc = load_scenario(SCENARIOS / "backward_circle.yaml")
    path, plan = with_transient(sc.settings, sc.vehicle, -1, sc.path, sc.start)
    assert path is sc.path and plan is None


def test_a_curvature_change_is_seen_only_within_the_lookahead():
    sc = load_scenario(SCENARIOS / "transient_backward_scurve_offset.yaml")
    path = sc.path
    hitch = transient.steady_hitches(path, sc.vehicle, -1)
    start = path.index_at(0.0)                   # 2 m of straight, then the left bend
    assert transient.change_ahead(path, hitch, start, 3.0)
    assert not transient.change_ahead(path, hitch, start, 1.0)
    assert not transient.change_ahead(path, hitch, start, 3.0, after=3.0)    # asked about already
    mid_arc = path.index_at(5.0)                 # inside the left bend, 6.4 m before the right one
    assert not transient.change_ahead(path, hitch, mid_arc, 5.0)
    assert transient.change_ahead(path, hitch, mid_arc, 8.0)


def test_the_wheels_are_turned_at_a_standstill_before_a_planned_start(paper_backward):
    sc, limits, plan = paper_backward
    planner = LocalPlanner(sc.vehicle, dataclasses.replace(sc.settings, solver="rti"), sc.mission, sc.start)
    target = planner.presteer
    assert target == pytest.approx(plan.steer[0], abs=1e-3)
    state, modes = sc.start.copy(), []
    for _ in range(int(np.ceil(abs(target) / (limits.steer_rate_max * limits.dt))) + 1):
        out = planner.step(state)
        modes.append(out.mode)
        if out.mode == "presteer":
            assert out.u[0] == 0.0
    assert modes[-1] == "track" and set(modes[:-1]) == {"presteer"}
    assert planner.u_prev[1] != 0.0


def test_a_planned_transient_brings_the_reversing_paper_start_within_ten_percent_of_the_bound():
    sc = load_scenario(SCENARIOS / "backward_circle_paper_start.yaml")
    bound, _ = min_max_path_error(sc)
    planned, _ = run_closed_loop(sc)
    unplanned, _ = run_closed_loop(dataclasses.replace(
        sc, settings=dataclasses.replace(sc.settings, transient_plan=False)))
    assert planned["success"] and planned["transients_planned"] == 1
    assert planned["path_max_error_m"] <= 1.10 * bound
    assert unplanned["transients_planned"] == 0
    assert unplanned["path_max_error_m"] > 1.10 * bound      # the plan is what gets it there


def test_a_curvature_change_ahead_is_planned_from_the_driving_state_on_the_route_thread():
    sc = load_scenario(SCENARIOS / "transient_backward_scurve_offset.yaml")
    path = sc.path
    i = path.index_at(8.5)                        # on the left bend, 2.9 m before the right one
    hitch = transient.steady_hitches(path, sc.vehicle, -1)[i]
    state = np.array([*path.points[i], path.heading[i] + np.pi, hitch])
    settings = dataclasses.replace(sc.settings, solver="rti")
    planner = LocalPlanner(sc.vehicle, settings, sc.mission, state)
    assert planner.transients == [] and planner.presteer is None      # on the steady state: nothing
    planner.defer_routes = True
    out = planner.step(state)
    planner.after_move(state)
    assert len(planner.deferred) == 1
    job = planner.deferred.pop()
    assert job.steer0 == pytest.approx(out.u[1])
    planner.install(job, job.run())
    plan = planner.transients[-1]
    assert plan.settled and not plan.presteer and planner.presteer is None
    assert abs(plan.steer[0] - out.u[1]) <= settings.steer_rate_max * settings.dt + 1e-6
    assert planner.tracker.path is not sc.path
    planner.after_move(state)                     # the same stretch is not asked about again
    assert planner.deferred == []


def test_a_gentle_curvature_change_is_left_to_the_reference_after_the_coarse_bound_alone():
    """The yard loop's corner: the bound on stages four times longer is a few millimetres, so no fine
    plan is made and the path is tracked as given."""
    from nmpc_planner.path import hitch_and_steer
    from nmpc_planner.planner import PRECHECK_COARSEN, PRECHECK_MARGIN, TRANSIENT_MIN_ERROR
    sc = load_scenario(SCENARIOS / "fullstack_forward_loop.yaml")
    path, s = sc.path, sc.settings
    hitch, steer = hitch_and_steer(path, sc.vehicle, +1, s.hitch_max)
    corner = int(np.argmax(np.abs(hitch - hitch[0]) > transient.OFF_STEADY[2]))
    i = path.index_at(path.s[corner] - 6.0)
    start = np.array([*path.points[i], path.heading[i], hitch[i]])
    tracked, plan = with_transient(s, sc.vehicle, +1, path, start, steer0=float(steer[i]), index=i)
    assert tracked is path and not plan.settled                 # the bound alone, not a settling plan
    assert plan.dt == pytest.approx(PRECHECK_COARSEN * s.dt)
    assert 0.0 < plan.error < PRECHECK_MARGIN * TRANSIENT_MIN_ERROR
