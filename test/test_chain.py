"""N trailers: the general N-trailer model (N = 1 bit for bit the one-trailer model), checked against
an independent integration of the same vehicle, its steady turn, the settings that describe it, and a
two-trailer mission reversing along a path within every hitch limit."""

import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from evaluation.closed_loop import run_closed_loop
from evaluation.scenario import load_scenario, parse_scenario
from nmpc_planner import model
from nmpc_planner.backend import make_solver
from nmpc_planner.ocp import NmpcSettings, body_circle_centres, circle_list, hitch_limits
from nmpc_planner.planner import LocalPlanner
from nmpc_planner.mission import Goal, Mission
from tt_common.errors import ConfigError
from tt_common.vehicle import VehicleParams

ROOT = Path(__file__).resolve().parents[1]
TWO = VehicleParams(tractor_wheelbase=2.5, trailer_length=5.0, hitch_offset=0.5, extra_trailer_length=(5.0,),
                    extra_hitch_offset=(1.0,))
THREE = VehicleParams(tractor_wheelbase=2.5, trailer_length=5.0, hitch_offset=0.3, extra_trailer_length=(1.0, 5.0),
                      extra_hitch_offset=(0.8, 0.0))


def _one_trailer_rates(state, control, v):
    """The one-trailer model as it was written before the N-trailer model, operation for operation."""
    yaw, hitch = state[2], state[3]
    speed, steer = control[0], control[1]
    L1, L2, M = v.tractor_wheelbase, v.trailer_length, v.hitch_offset
    t = math.tan(steer) / L1
    yaw_dot = speed * (math.sin(hitch) - M * t * math.cos(hitch)) / L2
    v2 = speed * (math.cos(hitch) + M * t * math.sin(hitch))
    return np.array([v2 * math.cos(yaw), v2 * math.sin(yaw), yaw_dot, speed * t - yaw_dot])


def test_one_trailer_is_today_s_model_bit_for_bit():
    rng = np.random.default_rng(0)
    for v in (VehicleParams(), VehicleParams(hitch_offset=0.7, trailer_length=6.3)):
        f = model.rates_casadi(v)
        for _ in range(200):
            x = rng.uniform([-50, -50, -4, -1.4], [50, 50, 4, 1.4])
            u = rng.uniform([-2, -0.6], [2, 0.6])
            old = _one_trailer_rates(x, u, v)
            assert np.array_equal(model.rates_numpy(x, u, v), old)
            assert np.array_equal(np.asarray(f(x, u)).ravel(), old)
            # the points on the vehicle, as they were computed
            h = np.array([x[0] + v.trailer_length * math.cos(x[2]), x[1] + v.trailer_length * math.sin(x[2])])
            s1 = h + v.hitch_offset * np.array([math.cos(x[2] + x[3]), math.sin(x[2] + x[3])])
            assert np.array_equal(model.hitch_point(x, v), h)
            assert np.array_equal(model.tractor_axle(x, v), s1)
    assert VehicleParams().state_size == model.NX == 4


def _cartesian_run(v: VehicleParams, start: np.ndarray, controls: np.ndarray, h: float, sub: int = 10) -> np.ndarray:
    """The same vehicle integrated independently: the tractor's pose (x, y, yaw) and every trailer's yaw;
    each hitch point moves with the unit ahead as a rigid body, each trailer axle cannot slip sideways
    (its yaw rate is the hitch velocity across the trailer over its length). Returns the last trailer's
    (x, y, yaw) and the hitch angles after the run, from positions built back from the tractor."""
    poses = v.axle_poses(start)
    q = np.array([poses[0][0], poses[0][1]] + [p[2] for p in poses])     # x0, y0, yaw0 .. yawN

    def rates(q, u):
        speed, steer = u
        yaws = q[2:]
        out = np.zeros_like(q)
        out[0], out[1] = speed * math.cos(yaws[0]), speed * math.sin(yaws[0])
        out[2] = speed * math.tan(steer) / v.tractor_wheelbase
        vel = np.array([out[0], out[1]])                     # velocity of the unit ahead's axle
        for i, t in enumerate(v.trailers):
            ahead, own = yaws[i], yaws[i + 1]
            normal_ahead = np.array([-math.sin(ahead), math.cos(ahead)])
            hitch_vel = vel - t.hitch_offset * out[2 + i] * normal_ahead
            normal = np.array([-math.sin(own), math.cos(own)])
            out[3 + i] = float(hitch_vel @ normal) / t.length
            vel = hitch_vel - t.length * out[3 + i] * normal  # the trailer's axle, along its heading
        return out

    for u in controls:
        for _ in range(sub):
            k1 = rates(q, u)
            k2 = rates(q + h / sub / 2 * k1, u)
            k3 = rates(q + h / sub / 2 * k2, u)
            k4 = rates(q + h / sub * k3, u)
            q = q + h / sub / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    x, y = q[0], q[1]
    yaws = q[2:]
    for i, t in enumerate(v.trailers):
        x -= t.hitch_offset * math.cos(yaws[i]) + t.length * math.cos(yaws[i + 1])
        y -= t.hitch_offset * math.sin(yaws[i]) + t.length * math.sin(yaws[i + 1])
    return np.array([x, y, yaws[-1], *(yaws[:-1] - yaws[1:])])


@pytest.mark.parametrize("vehicle", [TWO, THREE], ids=["two", "three"])
@pytest.mark.parametrize("sign", [1, -1], ids=["forward", "reverse"])
def test_the_n_trailer_model_agrees_with_an_independent_integration(vehicle, sign):
    n = vehicle.n_trailers
    start = np.array([3.0, -2.0, 0.4] + [0.2 * (-1) ** i for i in range(n)])
    steps, h = 100, 0.1
    t = np.arange(steps) * h
    controls = np.column_stack([sign * 1.0 * np.ones(steps), 0.35 * np.sin(0.6 * t)])
    F = model.discretize(model.rates_casadi(vehicle), h, "rk4", 10)
    x = start
    for u in controls:
        x = np.asarray(F(x, u)).ravel()
    other = _cartesian_run(vehicle, start, controls, h)
    assert x.shape == (3 + n,)
    assert np.max(np.abs(x[:2] - other[:2])) < 1e-6
    assert np.max(np.abs(model.wrap_angle(x[2:] - other[2:]))) < 1e-7
    assert np.linalg.norm(x[:2] - start[:2]) > 5.0          # it did go somewhere


@pytest.mark.parametrize("vehicle", [TWO, THREE], ids=["two", "three"])
def test_the_chain_s_steady_turn_holds_every_hitch_on_its_circle(vehicle):
    for curvature in (0.08, -0.05):
        hitches, steer, ratio = model.steady_chain(curvature, vehicle)
        x = np.array([0.0, 0.0, 0.0, *hitches])
        rates = model.rates_numpy(x, np.array([1.0, steer]), vehicle)
        assert np.max(np.abs(rates[3:])) < 1e-12                 # every hitch stays
        assert math.isclose(rates[2] / rates[0], curvature, rel_tol=1e-12)   # the last axle on the circle
        assert math.isclose(rates[0], ratio, rel_tol=1e-12)
    one = VehicleParams(hitch_offset=0.4)
    hitches, steer, _ = model.steady_chain(0.1, one)
    assert math.isclose(hitches[0], model.steady_hitch(0.1, one), rel_tol=1e-14)
    assert math.isclose(steer, model.steady_steer(hitches[0], one), rel_tol=1e-12)


def test_every_unit_has_its_body_circles_and_they_cover_its_rectangle():
    x = np.array([0.0, 0.0, 0.3, 0.2, -0.4, 0.1])
    circles = circle_list(THREE, 2, 3)
    assert [c[0] for c in circles].count("trailer3") == 3 and len(circles) == 2 + 3 * 3
    rects = THREE.rectangles(x)
    assert len(rects) == 4
    centres = body_circle_centres(x, THREE, circles, lib=np)
    unit_of = {"tractor": 0, "trailer": 1, "trailer2": 2, "trailer3": 3}
    rng = np.random.default_rng(1)
    for unit, corners in enumerate(rects):
        own = [c for (body, _, _), c in zip(circles, centres) if unit_of[body] == unit]
        a, b = rng.uniform(0, 1, (2, 500))     # points inside the rectangle
        pts = corners[0] + a[:, None] * (corners[1] - corners[0]) + b[:, None] * (corners[3] - corners[0])
        covered = np.zeros(len(pts), bool)
        for cx, cy, r in own:
            covered |= np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) <= r + 1e-9
        assert covered.all(), unit
    # the last trailer's axle is the state's position, on its rectangle's centre line
    last = rects[-1]
    mid_rear = (last[0] + last[3]) / 2
    heading = (last[1] - last[0]) / np.linalg.norm(last[1] - last[0])
    assert np.allclose(mid_rear + THREE.trailers[-1].rear_overhang * heading, x[:2])


def test_bad_trailer_lists_are_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"vehicle.extra_hitch_offset: 2 entries for 1 extra trailer"):
        VehicleParams(extra_trailer_length=(5.0,), extra_hitch_offset=(1.0, 1.0))
    with pytest.raises(ConfigError, match=r"vehicle.extra_trailer_length\[0\]"):
        VehicleParams(extra_trailer_length=(-5.0,))
    with pytest.raises(ConfigError, match=r"vehicle.extra_trailer_length: expected a list of numbers"):
        VehicleParams.from_mapping({"extra_trailer_length": 5.0})
    with pytest.raises(ConfigError, match=r"planner.extra_hitch_max: 2 limit\(s\) for 1 extra trailer"):
        hitch_limits(NmpcSettings(extra_hitch_max=(0.6, 0.6)), TWO)
    assert hitch_limits(NmpcSettings(hitch_max=0.8, extra_hitch_max=(0.6,)), TWO) == (0.8, 0.6)
    assert hitch_limits(NmpcSettings(hitch_max=0.8), THREE) == (0.8, 0.8, 0.8)
    scenario = {"name": "s", "vehicle_params": "two_trailers", "start": {"x": 0, "y": 0, "yaw": 0, "hitch": 0.2},
                "goal": {"x": 9, "y": 0, "yaw": 0}, "planner": {"route_optimize": False}, "max_time": 10}
    with pytest.raises(ConfigError, match=r"start.hitch: the vehicle has 2 trailers: give a list of 2 angles"):
        parse_scenario(scenario, base_dir=ROOT)
    scenario["start"]["hitch"] = [0.1, 0.2, 0.3]
    with pytest.raises(ConfigError, match=r"start.hitch: 3 angle\(s\) for 2 trailer\(s\)"):
        parse_scenario(scenario, base_dir=ROOT)


def test_acados_is_refused_for_two_trailers():
    with pytest.raises(ConfigError, match="planner.solver: acados drives one trailer"):
        make_solver(NmpcSettings(solver="acados", horizon=10), TWO)


def test_two_trailers_reverse_along_the_circle_within_every_hitch_limit():
    """The paper's backward circle scaled to the two-trailer vehicle: reversing, each hitch an unstable
    mode, the last trailer's axle stays on the path and every hitch within its limit to the goal."""
    scenario = load_scenario(ROOT / "config/scenarios/two_trailers_backward_circle.yaml")
    metrics, log = run_closed_loop(scenario)
    assert metrics["success"] and metrics["outcome"] == "goal", metrics
    assert metrics["trailers"] == 2 and metrics["solver_failures"] == 0
    assert metrics["path_max_error_m"] < 0.05
    assert all(h <= limit for h, limit in zip(metrics["max_abs_hitch_per_trailer_rad"], metrics["hitch_limits_rad"]))
    states = np.array(log.state)
    assert states.shape[1] == 5 and np.all(np.diff(states[:, 0])[:20] < 0)    # reversing: the trailer leads


def test_the_optimised_route_of_two_trailers_ends_on_the_goal_pose_with_every_hitch_within_its_bound():
    """The whole-mission trajectory for N trailers: from rest, reversing past an obstacle to a goal pose
    turned 0.6 rad, it ends on the goal, every hitch stays within its route bound, its steering
    replayed open loop on the model lands where it says, and the body circles clear the obstacle."""
    from nmpc_planner.maneuver import coarse_route
    from nmpc_planner.trajopt import RouteRefiner, route_hitch_bounds
    settings = NmpcSettings(hitch_max=0.8, extra_hitch_max=(0.7,), transient_plan=False,
                            x_range=(-70.0, 10.0), y_range=(-30.0, 30.0)).validate()
    start, goal = np.zeros(5), np.array([-45.0, 12.0, 0.6])
    obstacles = np.array([[-22.0, 2.0, 3.0]])
    route = coarse_route(settings, TWO, start, goal, -1, obstacles)
    for solver in ("fatrop", "ipopt"):
        refiner = RouteRefiner(dataclasses.replace(settings, route_solver=solver), TWO)
        traj = refiner.refine(start, goal, -1, route, obstacles, fallback=False)
        assert traj is not None, refiner.last
        X = traj.states
        assert X.shape[1] == 5 and np.allclose(X[0], start) and np.allclose(X[-1, :3], goal, atol=1e-5)
        bounds = route_hitch_bounds(settings, TWO)
        assert bounds == pytest.approx((0.97 * 0.8, 0.97 * 0.7))
        assert np.all(np.abs(X[:, 3:]) <= np.array(bounds) + 1e-6)
        assert np.abs(X[:, 4]).max() > 0.5 * bounds[1]          # the turn loads the second hitch
        x = start.copy()
        f = model.rates_casadi(TWO)
        h = traj.travel / len(traj.steer)
        for d in traj.steer:
            x = np.asarray(model.rk4_step(f, x, np.array([-1.0, d]), h)).ravel()
        assert np.allclose(x, X[-1], atol=1e-4)
        assert traj.max_slack < 1e-3
        centres = body_circle_centres(X.T, TWO, circle_list(TWO, 3, 3), np)
        gap = min(float(np.min(np.hypot(cx - obstacles[0, 0], cy - obstacles[0, 1]) - r - obstacles[0, 2]))
                  for cx, cy, r in centres)
        assert gap >= settings.safety_margin - 1e-3


def test_a_two_trailer_chain_folded_at_its_rear_hitch_is_pulled_straight_before_it_reverses():
    """A reversing start with hitch 2 folded to 1.0 rad: pulled back only within its limit, the chain
    cannot reverse (hitch 2 keeps growing until hitch 1 has changed sign) and no trajectory to the goal
    exists; the recovery pulls it nearly straight, then the optimised route takes it to the goal."""
    from nmpc_planner.planner import RECOVERY_EXIT_CHAIN
    scenario = load_scenario(ROOT / "config/scenarios/two_trailers_jackknife_hitch2.yaml")
    assert scenario.settings.route_optimize and scenario.start[4] == 1.0
    metrics, log = run_closed_loop(scenario)
    assert metrics["outcome"] == "goal" and metrics["recoveries"] == 1, metrics
    assert metrics["route_optimizations"] >= 1 and metrics["route_optimization_failures"] == 0
    assert metrics["max_abs_hitch_after_start_rad"] <= 0.8
    states, controls = np.array(log.state), np.array(log.control)
    first_reverse = int(np.argmax(controls[:, 0] < -1e-3))
    assert first_reverse > 0 and np.all(np.abs(states[first_reverse, 3:]) < RECOVERY_EXIT_CHAIN * 0.8 + 0.02)


def test_a_two_trailer_transient_reverses_onto_the_circle_at_its_bound():
    """Reversing onto the circle with both hitches straight (the steady ones are -0.46 / -0.55 rad): the
    bound (the least max path error of any controller, the whole chain within its limits) is solved for
    two trailers, and the planner, planning that transient and tracking it, stays within 10 % of it."""
    from evaluation.bound import min_max_path_error
    from evaluation.transient_table import within
    scenario = load_scenario(ROOT / "config/scenarios/two_trailers_transient_backward_circle.yaml")
    assert scenario.settings.transient_plan and np.all(scenario.start[3:] == 0.0)
    bound = min_max_path_error(scenario)
    assert bound.whole and 0.2 < bound.error_m < 1.0, bound
    metrics, log = run_closed_loop(scenario)
    assert metrics["outcome"] == "goal" and metrics["transients_planned"] >= 1, metrics
    assert within(metrics["path_max_error_m"], bound.error_m), (metrics["path_max_error_m"], bound.error_m)
    assert all(h <= lim + 1e-3 for h, lim in zip(metrics["max_abs_hitch_per_trailer_rad"], metrics["hitch_limits_rad"]))


def test_an_s_bend_too_sharp_for_two_trailers_is_found_and_its_bound_solved_for_the_chain():
    """An S-bend of two 7 m arcs: across the switch the chain's steady hitches change sign faster than
    the wheels (hitch 1) and the hitch ahead at its limit (hitch 2) turn them; the stretch is found,
    its transients bound is solved for the whole chain, and planner.path_error_max refuses the path
    below that bound and accepts it above. Gentler 12 m arcs ask nothing."""
    from nmpc_planner.feasibility import InfeasibleMission, change_bounds, curvature_changes, path_change_limits
    from nmpc_planner.path import ReferencePath

    def s_bend(radius):
        left, right = np.linspace(-math.pi / 2, 0.0, 60), np.linspace(math.pi, math.pi / 2, 60)
        return ReferencePath.from_waypoints(np.vstack([
            np.column_stack([np.linspace(-20.0, 0.0, 40), np.full(40, -radius)])[:-1],
            np.column_stack([radius * np.cos(left), radius * np.sin(left)])[:-1],
            np.column_stack([2 * radius + radius * np.cos(right), radius * np.sin(right)])[:-1],
            np.column_stack([np.linspace(2 * radius, 2 * radius + 20.0, 40), np.full(40, radius)])]), 3000)

    rates = model.hitch_rate_per_metre(np.array([[0.2, 0.1], [-0.1, 0.3]]), 0.3, TWO, 1)
    for row, hitch in zip(rates, ([0.2, 0.1], [-0.1, 0.3])):
        x_dot = model.rates_numpy(np.array([0.0, 0.0, 0.0, *hitch]), np.array([1.0, 0.3]), TWO)
        assert row == pytest.approx(x_dot[3:] / math.hypot(x_dot[0], x_dot[1]))
    sc = load_scenario(ROOT / "config/scenarios/two_trailers_backward_circle.yaml")
    settings = dataclasses.replace(sc.settings, x_range=(-40.0, 60.0), y_range=(-30.0, 30.0)).validate()
    path = s_bend(7.0)
    (a, b, ratio), = curvature_changes(TWO, settings, path, 1)
    assert a < 20.0 + 3.5 * math.pi < b and ratio > 1.0             # around the switch
    (_, _, _, bound), = change_bounds(TWO, settings, path, 1)
    assert isinstance(bound, float) and 0.05 < bound < 2.0, bound
    with pytest.raises(InfeasibleMission, match="the transients bound there is"):
        path_change_limits(TWO, dataclasses.replace(settings, path_error_max=0.5 * bound), path, 1)
    assert path_change_limits(TWO, dataclasses.replace(settings, path_error_max=1.05 * bound), path, 1) == []
    assert curvature_changes(TWO, settings, s_bend(12.0), 1) == []


def test_the_urdf_has_one_hitch_joint_and_a_pair_of_wheels_per_trailer():
    import xml.etree.ElementTree as ET
    from tt_common.urdf_gen import vehicle_urdf
    robot = ET.fromstring(vehicle_urdf(THREE))
    joints = {j.get("name"): j for j in robot.findall("joint")}
    hitches = [n for n in joints if n.startswith("hitch_joint")]
    assert hitches == list(THREE.hitch_joints) == ["hitch_joint", "hitch_joint_2", "hitch_joint_3"]
    for i, (name, link) in enumerate(zip(THREE.hitch_joints, THREE.trailer_links)):
        assert joints[name].find("child").get("link") == link and joints[name].get("type") == "revolute"
        parent = "base_link" if i == 0 else THREE.trailer_links[i - 1]
        assert joints[name].find("parent").get("link") == parent
        ahead = THREE.trailers[i - 1].length if i else 0.0
        x = float(joints[name].find("origin").get("xyz").split()[0])
        assert x == pytest.approx(-ahead - THREE.trailers[i].hitch_offset)
        wheels = [n for n, j in joints.items() if n.endswith("_wheel_joint") and j.find("parent").get("link") == link]
        assert len(wheels) == 2
    assert len(robot.findall("link")) == 1 + 2 + 4 + 1 + 3 * 3 + 1     # tractor, steering, wheels, imu, trailers, lidar


def test_the_simulated_two_trailer_vehicle_follows_the_model_and_its_lidar_never_sees_itself():
    from nmpc_planner.model import make_plant
    from sim_bridge.geometry import Cylinder, World
    from sim_bridge.lidar import xyz
    from sim_bridge.world import SimWorld
    vehicle = load_scenario(ROOT / "config/scenarios/two_trailers_forward_circle.yaml").vehicle
    sim = SimWorld(vehicle, World("empty", cylinders=(Cylinder(-14.0, 5.0, 1.0, 2.0, "obstacle"),)))
    try:
        x0 = np.array([0.0, 0.0, 0.3, 0.4, -0.3])
        sim.reset_pose(x0)
        assert np.allclose(sim.state(), x0, atol=1e-6)
        sim.reset(x0)
        pts = sim.scan("analytic")
        origin, rot = sim.lidar_pose()
        world_pts = xyz(pts) @ rot.T + origin
        above = world_pts[world_pts[:, 2] > 0.05]
        for rect in vehicle.rectangles(sim.state()):
            lo, hi = rect.min(axis=0) - 0.05, rect.max(axis=0) + 0.05
            assert not np.all((above[:, :2] > lo) & (above[:, :2] < hi), axis=1).any()
        assert (np.hypot(above[:, 0] + 14.0, above[:, 1] - 5.0) < 1.2).sum() > 20     # the obstacle is seen
        # open loop, forward in a turn: the trailer's axle within 3 % of the distance of the model's
        sim.reset(np.zeros(5))
        model, plant = sim.state(), make_plant(vehicle, 0.2)
        for _ in range(150):
            sim.set_command(1.0, 0.3)
            sim.step(0.2)
            model = plant(model, np.array([1.0, 0.3]))
        final = sim.state()
        assert final.shape == (5,) and abs(final[4]) > 0.5            # both hitches turned
        assert np.hypot(*(final[:2] - model[:2])) < 0.03 * 30.0
        assert np.max(np.abs(final[3:] - model[3:])) < 0.06
    finally:
        sim.close()


def test_a_two_trailer_full_stack_mission_reverses_past_the_obstacles_it_perceives(tmp_path):
    """The full stack with two trailers (tt-bringup): the simulator's URDF with two hitch joints, joint_states
    with both, NDT on the first trailer's lidar, perception, and the planner reversing the chain 32 m past
    two obstacles it knows only from the lidar, every hitch within its limit."""
    import json
    import subprocess
    from rostest import BIN, domain_id, env_for
    out = tmp_path / "run"
    res = subprocess.run([str(BIN / "tt-bringup"), str(ROOT / "config/scenarios/fullstack_two_trailers_backward_obstacles.yaml"),
                          "--out", str(out), "--no-plots", "--wall-timeout", "500", "--domain-id", str(domain_id())],
                         capture_output=True, text=True, timeout=600, env=env_for(0))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    m = json.loads((out / "metrics.json").read_text())
    assert m["success"] and m["collisions"] == 0 and m["sim_contacts"] == 0, m
    assert m["trailers"] == 2 and m["obstacles_detected"] == m["obstacles_total"] == 2
    assert all(h <= limit for h, limit in zip(m["max_abs_hitch_per_trailer_rad"], m["hitch_limits_rad"]))
    assert max(m["max_abs_hitch_per_trailer_rad"]) > 0.1          # the chain did turn to pass them
    assert m["localization_rmse_m"] < 0.2                         # the first trailer's axle against the truth


def test_route_lead_in_ends_the_coarse_route_on_a_straight():
    """planner.route_lead_in: without the straight the last turn of the coarse route ends on the goal and
    a 14 m chain tracking it cannot settle on it (2-trailer random fields on the coarse route stalled a
    few metres past the goal)."""
    from nmpc_planner.maneuver import coarse_route
    lead = 1.0 + 5.0                              # trailer 2's hitch offset and length
    settings = NmpcSettings(hitch_max=0.8, route_optimize=False, transient_plan=False, route_lead_in=lead)
    goal = np.array([60.0, 20.0, 0.5, 0.0])
    route = coarse_route(settings, TWO, np.zeros(5), goal, 1, np.array([[30.0, 8.0, 3.0]]))
    axis = np.array([math.cos(0.5), math.sin(0.5)])
    tail = route[np.hypot(*(route - goal[:2]).T) <= lead + 1e-6]
    along = (tail - goal[:2]) @ axis
    across = (tail - goal[:2]) @ np.array([-axis[1], axis[0]])
    assert np.allclose(route[-1], goal[:2]) and along.min() == pytest.approx(-lead, abs=0.11)
    assert np.max(np.abs(across)) < 1e-9           # straight along the goal's heading
    plain = dataclasses.replace(settings, route_lead_in=0.0)
    one = coarse_route(plain, VehicleParams(), np.zeros(4), goal, 1, np.array([[30.0, 8.0, 3.0]]))
    assert np.max(np.abs(((one[-20:] - goal[:2]) @ np.array([-axis[1], axis[0]])))) > 1e-3   # none: the arc


def test_hpipm_s_own_iteration_cap_fails_a_long_horizon_s_first_qp_and_rti_qp_max_iter_lifts_it():
    """Two trailers reversing from rest with 100 steps on the coarse route (what a re-plan falls back on):
    hpipm's own cap leaves the first QP unsolved (the mission ends solver_failure at once); the preset's
    rti_qp_max_iter 50 solves it."""
    sc = load_scenario(ROOT / "config/scenarios/two_trailers_backward_obstacles.yaml")
    assert sc.settings.rti_qp_max_iter == 50
    statuses = {}
    for cap in (0, 50):
        settings = dataclasses.replace(sc.settings, horizon_distance=20.0, rti_qp_max_iter=cap,
                                       route_optimize=False).validate()
        _, log = run_closed_loop(dataclasses.replace(sc, settings=settings), max_steps=3)
        statuses[cap] = log.status
    assert all(s.startswith("rti:qp_failed (hpipm") for s in statuses[0]), statuses
    assert all(s == "rti:step (hpipm)" for s in statuses[50]), statuses
