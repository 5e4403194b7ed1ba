"""The kinematic model against closed-form geometry and physics."""

import math

import numpy as np
import pytest

from nmpc_planner.model import (discretize, from_paper_pose, make_plant, rates_casadi, rates_numpy, steady_curvature,
                                steady_hitch, steady_steer, tractor_axle, wrap_angle)
from tt_common.vehicle import VehicleParams

VEH = VehicleParams()


def drive(state, control, seconds, vehicle=VEH, dt=0.1):
    plant = make_plant(vehicle, dt, substeps=10)
    xs = [np.asarray(state, float)]
    for _ in range(int(round(seconds / dt))):
        xs.append(plant(xs[-1], np.asarray(control, float)))
    return np.array(xs)


@pytest.mark.parametrize("hitch_offset", [0.0, 0.6])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_steady_turn_radius_and_hitch_match_geometry(hitch_offset, direction):
    veh = VehicleParams(hitch_offset=hitch_offset)
    steer = 0.3
    # closed-form steady state: tractor rear axle radius R1 = L1 / tan(steer); hitch radius
    # RH = sqrt(R1^2 + M^2); trailer axle radius R2 = sqrt(RH^2 - L2^2)
    r1 = veh.tractor_wheelbase / math.tan(steer)
    rh = math.hypot(r1, hitch_offset)
    r2 = math.sqrt(rh ** 2 - veh.trailer_length ** 2)
    hitch_ss = steady_hitch(1.0 / r2, veh)
    assert steady_steer(hitch_ss, veh) == pytest.approx(steer, abs=1e-9)
    xs = drive([0, 0, 0, hitch_ss], [direction * 0.5, steer], 60.0, veh)
    # the hitch stays put and the trailer axle runs on a circle of radius R2
    assert np.max(np.abs(xs[:, 3] - hitch_ss)) < 1e-6
    pts = xs[:, :2]
    center = np.array([0.0, r2])  # left of the trailer heading (+x) at the start
    assert np.max(np.abs(np.hypot(*(pts - center).T) - r2)) < 1e-6
    # and the tractor rear axle on a circle of radius R1 about the same centre
    s1 = np.array([tractor_axle(x, veh) for x in xs])
    assert np.max(np.abs(np.hypot(*(s1 - center).T) - r1)) < 1e-6


def test_hitch_is_stable_forward_and_unstable_in_reverse():
    fwd = drive([0, 0, 0, 0.2], [0.5, steady_steer(0.0, VEH)], 40.0)
    rev = drive([0, 0, 0, 0.2], [-0.5, 0.0], 40.0)
    assert abs(fwd[-1, 3]) < 0.01           # straightens out behind the tractor
    assert abs(rev[-1, 3]) > 1.0            # folds up (jackknife) when reversing open loop
    assert np.all(np.diff(np.abs(rev[:, 3])) > 0)


def test_straight_line_speed_of_trailer_axle():
    xs = drive([1.0, 2.0, 0.3, 0.0], [0.4, 0.0], 10.0)
    assert xs[-1, 0] == pytest.approx(1.0 + 4.0 * math.cos(0.3), abs=1e-9)
    assert xs[-1, 1] == pytest.approx(2.0 + 4.0 * math.sin(0.3), abs=1e-9)


def test_casadi_and_numpy_rates_agree():
    f = rates_casadi(VehicleParams(hitch_offset=0.4))
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = rng.uniform(-1, 1, 4)
        u = rng.uniform(-0.5, 0.5, 2)
        assert np.allclose(np.asarray(f(x, u)).ravel(), rates_numpy(x, u, VehicleParams(hitch_offset=0.4)))


def test_rk4_is_fourth_order_and_euler_first_order():
    f = rates_casadi(VEH)
    x0, u = np.array([0.0, 0.0, 0.0, 0.3]), np.array([-0.2, 0.3])
    exact = np.asarray(discretize(f, 2.0, "rk4", 400)(x0, u)).ravel()
    def err(method, n):
        return np.linalg.norm(np.asarray(discretize(f, 2.0, method, n)(x0, u)).ravel() - exact)
    rk_ratio = err("rk4", 2) / err("rk4", 4)
    eu_ratio = err("euler", 20) / err("euler", 40)
    assert 12 < rk_ratio < 20    # ~2^4
    assert 1.8 < eu_ratio < 2.2  # ~2^1


def test_paper_pose_convention():
    # the paper's forward circle: starts at (5, 0) facing +x, ends at (5, 10) facing -x
    start = from_paper_pose(5.0, 0.0, 0.0, 1.5707963)
    end = from_paper_pose(5.0, 10.0, 0.0, -1.5707963)
    assert start[2] == pytest.approx(0.0, abs=1e-6)
    assert abs(wrap_angle(end[2] - math.pi)) < 1e-6
    # the paper's position equations: x_dot = v cos(th1) sin(th2), y_dot = -v cos(th1) cos(th2)
    th1, th2, v = 0.3, 1.1, 0.2
    ours = rates_numpy(from_paper_pose(0, 0, th1, th2), np.array([v, 0.1]), VEH)
    assert ours[0] == pytest.approx(v * math.cos(th1) * math.sin(th2))
    assert ours[1] == pytest.approx(-v * math.cos(th1) * math.cos(th2))


@pytest.mark.parametrize("hitch_offset", [0.0, 0.6])
def test_steady_curvature_inverts_steady_hitch(hitch_offset):
    veh = VehicleParams(hitch_offset=hitch_offset)
    for kappa in (-0.2, -0.05, 0.0, 0.1, 0.2):
        assert steady_curvature(steady_hitch(kappa, veh), veh) == pytest.approx(kappa, abs=1e-12)
