"""Closed-loop missions of the paper's scenarios on the headless plant."""

import dataclasses

import numpy as np
import pytest

from conftest import SCENARIOS
from evaluation.closed_loop import run_closed_loop
from nmpc_planner.feasibility import rectangle_circle_clearance
from nmpc_planner.ocp import body_circle_centres, circle_list
from nmpc_planner.planner import StallDetector, relax_margins
from evaluation.scenario import load_scenario


def test_rectangle_circle_clearance():
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    assert rectangle_circle_clearance(square, np.array([4.0, 1.0]), 1.0) == pytest.approx(1.0)
    assert rectangle_circle_clearance(square, np.array([1.0, 1.0]), 0.5) < 0  # inside
    assert rectangle_circle_clearance(square, np.array([3.0, 3.0]), 0.1) == pytest.approx(np.sqrt(2) - 0.1)


@pytest.mark.parametrize("name", ["forward_circle", "backward_circle"])
def test_circle_following_within_5cm(name):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    m, log = run_closed_loop(sc)
    assert m["success"], m
    assert m["path_max_error_m"] <= 0.05
    assert m["max_abs_hitch_rad"] <= sc.settings.hitch_max
    assert m["final_position_error_m"] <= sc.goal.tolerance
    speeds = np.array(log.control)[:, 0]
    assert (np.all(speeds >= -1e-9) if name.startswith("forward") else np.all(speeds <= 1e-9))


def test_paper_start_error_is_near_the_physical_bound():
    # from hitch 0 no controller beats ~1.0 m (tt-bound); the NMPC still finishes the mission
    sc = load_scenario(SCENARIOS / "forward_circle_paper_start.yaml")
    m, _ = run_closed_loop(sc)
    assert m["success"]
    assert 0.9 < m["path_max_error_m"] < 1.2


@pytest.mark.parametrize("name, solver, shooting", [pytest.param("forward_obstacles", "ipopt", "multiple",
                                                                  marks=pytest.mark.slow),
                                                     ("backward_obstacles", "rti", "multiple"),
                                                     pytest.param("forward_obstacles", "rti", "single",
                                                                  marks=pytest.mark.slow)])
def test_obstacle_missions(name, solver, shooting):
    """The paper's obstacle missions: backward with RTI; forward with its own settings (IPOPT: about
    1,800 solves of 50-100 ms) and in single shooting with its own real-time iteration (a dense QP per
    step), both slow, in `make test-slow`. test_ocp runs forward with RTI and IPOPT's obstacle OCP
    on its own; `make paper` runs both missions with IPOPT, and with single shooting's RTI."""
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    sc.settings.solver = solver
    sc.settings.shooting = shooting
    m, log = run_closed_loop(sc)
    assert m["success"], m
    assert m["collisions"] == 0 and m["min_clearance_m"] > 0.0
    assert m["final_position_error_m"] <= 0.05 and m["final_yaw_error_rad"] <= sc.goal.yaw_tolerance
    assert m["max_abs_hitch_rad"] <= sc.settings.hitch_max + 1e-3
    assert m["route_optimizations"] == 1 and m["route_optimization_failures"] == 0
    xy = log.arrays()["state"][:, :2]   # the trailer axle stays inside the position box
    (x0, x1), (y0, y1) = sc.settings.x_range, sc.settings.y_range
    assert xy[:, 0].min() >= x0 - 0.01 and xy[:, 0].max() <= x1 + 0.01
    assert xy[:, 1].min() >= y0 - 0.01 and xy[:, 1].max() <= y1 + 0.01
    speeds = log.arrays()["control"][:, 0]
    assert (np.all(speeds >= -1e-9) if name.startswith("forward") else np.all(speeds <= 1e-9))


def test_lookahead_mode_runs_algorithm_2():
    sc = load_scenario(SCENARIOS / "forward_circle.yaml")
    sc.settings.mode = "lookahead"
    m, log = run_closed_loop(sc, max_steps=100)
    assert m["steps"] == 100 and m["solver_failures"] == 0
    assert np.array(log.state)[-1, 0] > sc.start[0] + 1.0  # Algorithm 2's target keeps moving


def test_stall_detector_fires_only_without_progress():
    moving = StallDetector(dt=0.2, window=2.0, min_progress=0.2)
    assert not any(moving.update(10.0 - 0.05 * k) for k in range(100))  # 0.5 m per 2 s window
    stuck = StallDetector(dt=0.2, window=2.0, min_progress=0.2)
    fired = [stuck.update(5.0 - 0.001 * k) for k in range(25)]
    assert fired.index(True) == 9 and fired.count(True) == 2  # after one window, then again after the next


def test_jackknife_recovery_pulls_forward_then_completes_the_reversing_mission():
    sc = load_scenario(SCENARIOS / "backward_jackknife_start.yaml")
    assert abs(sc.start[3]) > sc.settings.hitch_max + 0.3
    metrics, log = run_closed_loop(sc)
    assert metrics["success"] and metrics["recoveries"] == 1
    assert metrics["max_abs_hitch_after_start_rad"] <= sc.settings.hitch_max + 1e-3
    speeds = log.arrays()["control"][:, 0]
    assert speeds[:5].min() > 0.0 and speeds[-20:].max() <= 0.0   # forward first, reversing at the end


def test_start_inside_an_obstacle_margin_reaches_the_goal():
    """(The solve budget is raised: on a machine busy with another test run IPOPT's nine-circle solves
    can take longer than the scenario's 1 s, and a late solve counts as a failed one.)"""
    sc = load_scenario(SCENARIOS / "backward_margin_start.yaml")
    sc.settings = dataclasses.replace(sc.settings, max_cpu_time=30.0)
    metrics, _ = run_closed_loop(sc, max_steps=400)
    assert metrics["success"] and metrics["collisions"] == 0
    assert metrics["max_abs_hitch_rad"] <= sc.settings.hitch_max + 1e-3


def test_relax_margins_only_where_the_vehicle_already_is_inside():
    sc = load_scenario(SCENARIOS / "backward_margin_start.yaml")
    solver_circles = circle_list(sc.vehicle, sc.settings.tractor_circles, sc.settings.trailer_circles)
    obstacles = np.array([[1.0, 1.1, 0.4], [-10.0, 5.0, 1.0]])
    margin = sc.settings.safety_margin
    out = relax_margins(sc.start, obstacles, solver_circles, sc.vehicle, margin)
    assert out[1, 2] == 1.0                                       # far: untouched
    assert obstacles[0, 2] - margin <= out[0, 2] < obstacles[0, 2]  # near: shrunk, never by more than the margin
    centres = np.array([[float(a), float(b), r] for a, b, r in body_circle_centres(sc.start, sc.vehicle, solver_circles)])
    d = np.hypot(centres[:, 0] - 1.0, centres[:, 1] - 1.1) - centres[:, 2] - out[0, 2]
    assert d.min() >= margin - 1e-9                               # the relaxed margin holds at the start


def test_obstacle_jobs_replan_off_thread_only_for_new_obstacles_on_the_route():
    """The planner node's re-plan path: a new obstacle on the route ahead gives a RouteJob, the
    OCP sees the obstacle at once, the old route stays until the job (run on another thread) is
    installed; known obstacles give no job."""
    import threading
    from nmpc_planner.planner import LocalPlanner
    sc = load_scenario(SCENARIOS / "forward_obstacles.yaml")
    sc.settings.route_optimize = False          # the coarse route: quick
    planner = LocalPlanner(sc.vehicle, sc.settings, sc.mission, sc.start)
    state, route = sc.start, planner.route.copy()
    assert planner.obstacle_job(sc.obstacles, state) is None
    p = route[len(route) // 2]
    new = np.vstack([sc.obstacles, [p[0], p[1], 1.0]])
    job = planner.obstacle_job(new, state)
    assert job is not None and job.replan
    assert len(planner.obstacles) == len(new) and np.array_equal(planner.route, route)
    out = []
    worker = threading.Thread(target=lambda: out.append(job.run()))
    worker.start()
    worker.join()
    planner.install(job, out[0])
    assert planner.replans == 1 and planner.route.shape != route.shape or not np.allclose(planner.route, route)
    assert np.min(np.hypot(planner.route[:, 0] - p[0], planner.route[:, 1] - p[1])) > 1.0 + 0.5 * sc.settings.route_clearance
    assert planner.obstacle_job(new, state) is None          # now known: no second re-plan


def test_a_stall_replan_is_left_for_the_route_thread_when_deferred():
    """The planner node sets defer_routes: a stall's re-plan becomes a RouteJob for its route
    thread, and the current route is kept until the job is installed."""
    from nmpc_planner.planner import LocalPlanner
    sc = load_scenario(SCENARIOS / "forward_obstacles.yaml")
    sc.settings.route_optimize = False          # the coarse route: quick
    sc.settings.stall_time = 5.0
    planner = LocalPlanner(sc.vehicle, sc.settings, sc.mission, sc.start)
    planner.defer_routes = True
    tracker, state = planner.tracker, sc.start.copy()
    planner.reference(state)                                        # as a step does: the tracker finds its place
    stalled = [planner.after_move(state)[1] for _ in range(80)]    # standing still: no progress
    assert sum(stalled) == 1 and planner.replans == 1               # re-planned once, at the first stall
    assert planner.stalled.startswith("no progress for 5 s after a re-plan")   # the second ends it
    assert planner.tracker is tracker and len(planner.deferred) == 1
    job = planner.deferred.pop(0)
    assert np.array_equal(job.start, state) and not job.replan     # counted once, by the stall
    planner.install(job, job.run())
    assert planner.tracker is not tracker and planner.replans == sum(stalled)


@pytest.mark.parametrize("dy, dyaw", [(0.11, 0.0), (0.0, 0.105)])
def test_a_reversing_goal_just_beside_the_start_is_reached_reversing(dy, dyaw):
    """11 cm sideways or 0.105 rad off the goal (tolerances 0.1 m / 0.1 rad), reversing: the NMPC
    cannot take that out where it stands; the planned manoeuvre reverses round a loop into the goal,
    never driving forward (``backward`` is one direction)."""
    import dataclasses
    sc = load_scenario(SCENARIOS / "fullstack_backward_obstacles.yaml")
    sc = dataclasses.replace(sc, start=np.array([sc.goal.x, sc.goal.y + dy, sc.goal.yaw + dyaw, 0.0]),
                             obstacles=np.zeros((0, 3)), max_time=150.0)
    metrics, log = run_closed_loop(sc)
    assert metrics["success"] and metrics["segments"] == 1 and metrics["reapproaches"] == 0, metrics
    assert log.arrays()["control"][:, 0].max() <= 1e-9


def test_a_reversing_mission_stalled_just_outside_the_goal_reapproaches():
    """Stalled within 1 m of the goal but outside its tolerance, reversing: the planner pulls forward 1.5
    trailer lengths (a re-approach) and reverses in again, instead of re-planning where it stands."""
    import dataclasses
    from nmpc_planner.planner import LocalPlanner
    sc = load_scenario(SCENARIOS / "fullstack_backward_obstacles.yaml")
    settings = dataclasses.replace(sc.settings, stall_time=2.0)
    state = np.array([sc.goal.x, sc.goal.y + 0.11, sc.goal.yaw, 0.0])
    planner = LocalPlanner(sc.vehicle, settings, dataclasses.replace(sc.mission, obstacles=np.zeros((0, 3))), state)
    moved = [planner.after_move(state)[1] for _ in range(int(2.0 / settings.dt) + 1)]   # standing still
    assert moved.count(True) == 1 and planner.reapproaches == 1 and planner.stalled is None
    out = planner.step(state)
    assert out.mode == "reapproach" and out.u[0] > 0.0                                  # pulling forward


def test_the_goal_counts_as_reached_once_settled_not_at_the_tolerance_edge():
    """Inside the tolerance but still closing in, the mission runs on: stopping at the first tick
    inside left the PyBullet vehicle 19-20 cm from a 20 cm goal, where localization decided success.
    A state asked about twice gets the same answer (the node asks before and after the step)."""
    import dataclasses
    from nmpc_planner.planner import SETTLE_FRACTION, LocalPlanner
    sc = load_scenario(SCENARIOS / "fullstack_backward_obstacles.yaml")
    sc = dataclasses.replace(sc, obstacles=np.zeros((0, 3)))
    planner = LocalPlanner(sc.vehicle, sc.settings, sc.mission, sc.start)
    planner.tracker = None                        # judge the goal alone, not the route's end
    g, tol = sc.goal, sc.goal.tolerance
    at = lambda d: np.array([g.x + d, g.y, g.yaw, 0.0])  # noqa: E731
    assert not planner.goal_status(at(1.5 * tol))[2]                          # outside
    assert not planner.goal_status(at(0.9 * tol))[2]                          # inside, closing in
    assert not planner.goal_status(at(0.9 * tol))[2]                          # the same state again
    assert planner.goal_status(at(0.6 * tol))[2] is False                     # still closing in
    assert planner.goal_status(at(0.6 * tol - 0.001))[2]                      # no longer closing: settled
    planner = LocalPlanner(sc.vehicle, sc.settings, sc.mission, sc.start)
    planner.tracker = None
    planner.goal_status(at(1.5 * tol))
    assert planner.goal_status(at(0.99 * SETTLE_FRACTION * tol))[2]           # near enough at once
