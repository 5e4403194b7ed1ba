"""Kinematic tractor-trailer model (general one-trailer, optional off-axle hitch).

State ``x = (x, y, yaw, hitch)``: trailer axle midpoint S2 [m], trailer yaw [rad, ENU,
counter-clockwise from +x] and hitch angle = tractor yaw - trailer yaw [rad].
Control ``u = (v, steer)``: signed speed of the tractor rear-axle midpoint S1 [m/s,
negative = reverse] and front steering angle [rad].

With ``t = tan(steer) / L1`` the tractor yaw rate is ``w1 = v t``. The hitch point H
sits ``M`` behind S1, so its velocity is ``v e1 - M w1 n1``; the trailer axle cannot
slip sideways, which gives (kinematics of the general one-trailer system)::

    yaw_dot   = v (sin(hitch) - M t cos(hitch)) / L2
    v2        = v (cos(hitch) + M t sin(hitch))          (speed of S2)
    x_dot     = v2 cos(yaw)
    y_dot     = v2 sin(yaw)
    hitch_dot = v t - yaw_dot

Difference from the paper (Moradi & Mehrandezh, Eq. 3): the paper writes
``theta1_dot = v (sin(theta1) + tan(phi)) / L2``. Physically the steering term is
divided by the tractor wheelbase L1 (it is the tractor's yaw rate), and the
``sin(hitch)`` term enters with a minus sign (the trailer swings towards the tractor
when driving forward, which makes the hitch stable forward and unstable in reverse).
With the paper's convention ``yaw = theta2 - pi/2`` and ``hitch = theta1`` its
position equations are the same as ours for M = 0.
"""

from __future__ import annotations

import math
from typing import Callable

import casadi as ca
import numpy as np

from tt_common.vehicle import VehicleParams

NX = 4
NU = 2


def _rates(state, control, vehicle: VehicleParams, sin, cos, tan):
    yaw, hitch = state[2], state[3]      # the rates do not depend on the position
    v, steer = control[0], control[1]
    L1, L2, M = vehicle.tractor_wheelbase, vehicle.trailer_length, vehicle.hitch_offset
    t = tan(steer) / L1
    yaw_dot = v * (sin(hitch) - M * t * cos(hitch)) / L2
    v2 = v * (cos(hitch) + M * t * sin(hitch))
    return (v2 * cos(yaw), v2 * sin(yaw), yaw_dot, v * t - yaw_dot)


def rates_numpy(state: np.ndarray, control: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """Time derivative of the state, shape ``(4,)``."""
    return np.array(_rates(state, control, vehicle, math.sin, math.cos, math.tan))


def rates_casadi(vehicle: VehicleParams) -> ca.Function:
    """CasADi function ``f(x[4], u[2]) -> x_dot[4]``."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    return ca.Function("f", [x, u], [ca.vertcat(*_rates(x, u, vehicle, ca.sin, ca.cos, ca.tan))],
                       ["x", "u"], ["x_dot"])


def rk4_step(f: ca.Function, x, u, h):
    """One classical Runge-Kutta step of ``x_dot = f(x, u)`` over ``h`` (symbolic or numeric)."""
    k1 = f(x, u)
    k2 = f(x + h / 2 * k1, u)
    k3 = f(x + h / 2 * k2, u)
    k4 = f(x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def discretize(f: ca.Function, dt: float, method: str = "rk4", substeps: int = 1) -> ca.Function:
    """Discrete model ``F(x, u) -> x_next`` over ``dt`` [s], zero-order hold on ``u``.

    ``method`` is ``euler`` (the paper's discretisation) or ``rk4``.
    """
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    h = dt / substeps
    xn = x
    for _ in range(substeps):
        if method == "euler":
            xn = xn + h * f(xn, u)
        elif method == "rk4":
            xn = rk4_step(f, xn, u, h)
        else:
            raise ValueError(f"integrator: unknown method {method!r} (euler, rk4)")
    return ca.Function("F", [x, u], [xn], ["x", "u"], ["x_next"])


def make_plant(vehicle: VehicleParams, dt: float, substeps: int = 20) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Finely integrated plant for the headless closed loop: RK4 with ``substeps`` per ``dt``."""
    F = discretize(rates_casadi(vehicle), dt, "rk4", substeps)

    def step(state: np.ndarray, control: np.ndarray) -> np.ndarray:
        return np.asarray(F(state, control)).reshape(NX)

    return step


# -- steady state, closed-form geometry ---------------------------------------------------

def steady_hitch(curvature: float, vehicle: VehicleParams) -> float:
    """Hitch angle [rad] that keeps the trailer on a circle of signed curvature [1/m].

    Curvature is that of the trailer axle path, positive turning left with respect to
    the vehicle's heading. From ``kappa2 = sin(b) / (L2 cos(b) + M)``::

        b = atan(kappa L2) + asin(kappa M / sqrt(1 + kappa^2 L2^2))
    """
    L2, M = vehicle.trailer_length, vehicle.hitch_offset
    k = curvature
    return math.atan(k * L2) + math.asin(max(-1.0, min(1.0, k * M / math.sqrt(1.0 + (k * L2) ** 2))))


def steady_curvature(hitch: float, vehicle: VehicleParams) -> float:
    """Curvature [1/m] of the trailer axle path at a constant hitch angle: ``sin(b) / (L2 cos(b) + M)``
    (the inverse of :func:`steady_hitch`)."""
    return math.sin(hitch) / (vehicle.trailer_length * math.cos(hitch) + vehicle.hitch_offset)


def steady_steer(hitch: float, vehicle: VehicleParams) -> float:
    """Steering angle [rad] that holds a given hitch angle constant: ``tan(d) = L1 sin(b) / (L2 + M cos(b))``."""
    L1, L2, M = vehicle.tractor_wheelbase, vehicle.trailer_length, vehicle.hitch_offset
    return math.atan(L1 * math.sin(hitch) / (L2 + M * math.cos(hitch)))


def hitch_rate_per_metre(hitch, steer: float, vehicle: VehicleParams, direction: int) -> np.ndarray:
    """How fast the hitch turns per metre the trailer axle travels [rad/m], at ``hitch`` (array) with
    the wheels at ``steer``, driving in ``direction`` (+1 forward, -1 reverse)."""
    hitch = np.asarray(hitch, dtype=float)
    x_dot, y_dot, _, hitch_dot = _rates((0.0, 0.0, 0.0, hitch), (float(direction), steer), vehicle,
                                        np.sin, np.cos, np.tan)
    return hitch_dot / np.hypot(x_dot, y_dot)


# -- points on the vehicle ---------------------------------------------------------------

def hitch_point(state: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """Kingpin H = S2 + L2 e2 [m], shape ``(2,)``."""
    x, y, yaw = state[0], state[1], state[2]
    return np.array([x + vehicle.trailer_length * math.cos(yaw), y + vehicle.trailer_length * math.sin(yaw)])


def tractor_axle(state: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """Tractor rear-axle midpoint S1 [m], shape ``(2,)``."""
    h = hitch_point(state, vehicle)
    yaw1 = state[2] + state[3]
    return h + vehicle.hitch_offset * np.array([math.cos(yaw1), math.sin(yaw1)])


# -- the paper's pose convention ---------------------------------------------------------

def from_paper_pose(x: float, y: float, theta1: float, theta2: float) -> np.ndarray:
    """Paper pose ``[x, y, theta1 (hitch), theta2 (trailer orientation from the y axis)]`` -> our state."""
    return np.array([x, y, theta2 - math.pi / 2.0, theta1])


def wrap_angle(angle):
    """Wrap to (-pi, pi]."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi
