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

N trailers (:attr:`VehicleParams.trailers`): the state is ``(x, y, yaw, hitch_1, ..., hitch_N)``, the
pose of the *last* trailer's axle and each hitch angle, hitch_i = yaw of the unit ahead - yaw of
trailer i. Front to back, unit i-1 moving at ``v_{i-1}`` and turning at ``w_{i-1}`` (the tractor:
``v``, ``v t``) drags trailer i, hitched ``M_i`` behind its axle, with length ``L_i``::

    w_i = (v_{i-1} sin(hitch_i) - M_i w_{i-1} cos(hitch_i)) / L_i
    v_i = v_{i-1} cos(hitch_i) + M_i w_{i-1} sin(hitch_i)
    hitch_i_dot = w_{i-1} - w_i

and the last trailer's axle moves at ``v_N`` along its yaw. N = 1 is the system above, computed
with the same operations in the same order (bit for bit).
"""

from __future__ import annotations

import math
from typing import Callable

import casadi as ca
import numpy as np

from tt_common.vehicle import VehicleParams

NX = 4
"""State size of the one-trailer vehicle (``VehicleParams.state_size`` in general)."""
NU = 2


def _rates(state, control, vehicle: VehicleParams, sin, cos, tan):
    yaw = state[2]      # the rates do not depend on the position
    v, steer = control[0], control[1]
    t = tan(steer) / vehicle.tractor_wheelbase
    # front to back, the speed and yaw rate of the unit ahead per unit of v: (1, t) for the tractor
    # (``ahead`` None: a factor of exactly 1, left out so that N = 1 is today's expression)
    ahead, turn, w_ahead = None, t, v * t
    hitch_dots = []
    for i, trailer in enumerate(vehicle.trailers):
        hitch, L, M = state[3 + i], trailer.length, trailer.hitch_offset
        lateral = sin(hitch) if ahead is None else ahead * sin(hitch)
        along = cos(hitch) if ahead is None else ahead * cos(hitch)
        w = v * (lateral - M * turn * cos(hitch)) / L
        hitch_dots.append(w_ahead - w)
        ahead, turn, w_ahead = along + M * turn * sin(hitch), (lateral - M * turn * cos(hitch)) / L, w
    v_last = v * ahead
    return (v_last * cos(yaw), v_last * sin(yaw), w_ahead, *hitch_dots)


def rates_numpy(state: np.ndarray, control: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """Time derivative of the state, shape ``(3 + N,)``."""
    return np.array(_rates(state, control, vehicle, math.sin, math.cos, math.tan))


def rates_arrays(state, control, vehicle: VehicleParams) -> list[np.ndarray]:
    """Time derivatives of many states at once: ``state`` a sequence of 3 + N arrays (one per state
    component), ``control`` ``(v, steer)`` arrays of the same shape; returns 3 + N arrays."""
    return list(_rates(state, control, vehicle, np.sin, np.cos, np.tan))


def rates_casadi(vehicle: VehicleParams) -> ca.Function:
    """CasADi function ``f(x[3 + N], u[2]) -> x_dot[3 + N]``."""
    x = ca.SX.sym("x", vehicle.state_size)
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
    x = ca.SX.sym("x", f.size1_in(0))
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
        return np.asarray(F(state, control)).reshape(-1)

    return step


# -- steady state, closed-form geometry ---------------------------------------------------

def steady_hitch(curvature: float, vehicle: VehicleParams) -> float:
    """Hitch angle [rad] that keeps the trailer on a circle of signed curvature [1/m].

    Curvature is that of the trailer axle path, positive turning left with respect to
    the vehicle's heading. From ``kappa2 = sin(b) / (L2 cos(b) + M)``::

        b = atan(kappa L2) + asin(kappa M / sqrt(1 + kappa^2 L2^2))
    """
    return _steady_hitch(curvature, vehicle.trailer_length, vehicle.hitch_offset)


def _steady_hitch(k: float, L2: float, M: float) -> float:
    """:func:`steady_hitch` of a trailer of length ``L2`` hitched ``M`` behind the axle ahead."""
    return math.atan(k * L2) + math.asin(max(-1.0, min(1.0, k * M / math.sqrt(1.0 + (k * L2) ** 2))))


def steady_curvature(hitch: float, vehicle: VehicleParams) -> float:
    """Curvature [1/m] of the trailer axle path at a constant hitch angle: ``sin(b) / (L2 cos(b) + M)``
    (the inverse of :func:`steady_hitch`)."""
    return math.sin(hitch) / (vehicle.trailer_length * math.cos(hitch) + vehicle.hitch_offset)


def steady_steer(hitch: float, vehicle: VehicleParams) -> float:
    """Steering angle [rad] that holds a given hitch angle constant: ``tan(d) = L1 sin(b) / (L2 + M cos(b))``."""
    L1, L2, M = vehicle.tractor_wheelbase, vehicle.trailer_length, vehicle.hitch_offset
    return math.atan(L1 * math.sin(hitch) / (L2 + M * math.cos(hitch)))


def steady_chain(curvature: float, vehicle: VehicleParams) -> tuple[np.ndarray, float, float]:
    """The steady turn of the whole chain with the last trailer's axle on a circle of signed
    ``curvature`` [1/m]: ``(hitches (N,), steering [rad], speed of the last axle per unit tractor
    speed)``. Back to front, each trailer's hitch is :func:`steady_hitch`'s for its own length and
    offset, and the unit ahead's axle turns on a circle of radius ``sqrt(R^2 + L^2 - M^2)``."""
    k = curvature
    hitches, ratio = [], 1.0
    for trailer in reversed(vehicle.trailers):
        L, M = trailer.length, trailer.hitch_offset
        hitches.append(_steady_hitch(k, L, M))
        shrink = math.sqrt(max(1e-12, 1.0 + k * k * (L * L - M * M)))
        k, ratio = k / shrink, ratio / shrink
    return np.array(hitches[::-1]), math.atan(vehicle.tractor_wheelbase * k), ratio


def chain_curvature(hitch_limits, vehicle: VehicleParams) -> float:
    """The tightest steady turn [1/m] of the last trailer's axle at which every hitch of the chain stays
    within its limit of ``hitch_limits`` (front to back; found by bisection on :func:`steady_chain`).
    For one trailer it is :func:`steady_curvature` at that limit, in closed form."""
    if vehicle.n_trailers == 1:
        return steady_curvature(hitch_limits[0], vehicle)
    lo, hi = 0.0, 1.0 / min(t.length for t in vehicle.trailers)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        hitches = steady_chain(mid, vehicle)[0]
        if np.all(np.abs(hitches) <= np.asarray(hitch_limits)):
            lo = mid
        else:
            hi = mid
    return lo


def hitch_rate_per_metre(hitch, steer: float, vehicle: VehicleParams, direction: int) -> np.ndarray:
    """How fast the hitch turns per metre the (last) trailer axle travels [rad/m], at ``hitch`` (array)
    with the wheels at ``steer``, driving in ``direction`` (+1 forward, -1 reverse). With N trailers
    ``hitch`` is (..., N), the chain's hitches, and so is the result: every hitch's rate."""
    hitch = np.asarray(hitch, dtype=float)
    if vehicle.n_trailers == 1:
        x_dot, y_dot, _, hitch_dot = _rates((0.0, 0.0, 0.0, hitch), (float(direction), steer), vehicle,
                                            np.sin, np.cos, np.tan)
        return hitch_dot / np.hypot(x_dot, y_dot)
    rates = _rates((0.0, 0.0, 0.0, *np.moveaxis(hitch, -1, 0)), (float(direction), steer), vehicle,
                   np.sin, np.cos, np.tan)
    return np.stack(rates[3:], axis=-1) / np.hypot(rates[0], rates[1])[..., None]


# -- points on the vehicle ---------------------------------------------------------------

def hitch_point(state: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """Kingpin H of the first trailer (on the tractor) = S + L e of that trailer [m], shape ``(2,)``."""
    x, y, yaw = vehicle.axle_poses(state)[1]
    length = vehicle.trailer_length
    return np.array([x + length * math.cos(yaw), y + length * math.sin(yaw)])


def tractor_axle(state: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """Tractor rear-axle midpoint S1 [m], shape ``(2,)``."""
    return np.array(vehicle.axle_poses(state)[0][:2])


# -- the paper's pose convention ---------------------------------------------------------

def from_paper_pose(x: float, y: float, theta1: float, theta2: float) -> np.ndarray:
    """Paper pose ``[x, y, theta1 (hitch), theta2 (trailer orientation from the y axis)]`` -> our state."""
    return np.array([x, y, theta2 - math.pi / 2.0, theta1])


def wrap_angle(angle):
    """Wrap to (-pi, pi]."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi
