"""Planned transients: the way onto a path from a start off its steady state.

The preview reference puts the vehicle on the path with the steady hitch from the first stage.
From a start off that steady state (the hitch straight on a curve, a lateral offset, a heading
error) no trajectory can follow it, and the receding horizon sees only part of the way back.
This module plans the whole transient instead, in two solves of one min-max problem:

1. ``min_u max_k dist(S2_k, path)`` over ``steps`` stages from the start, at constant speed
   ``direction * speed`` (for a vehicle that does not change direction, speed only re-times the
   same geometric paths), steering, steering-rate and hitch limits. Its optimum ``e*`` is the
   smallest max path error any controller can reach from that start (``tt-bound`` prints it).
2. ``min_u sum_k dist(S2_k, path)^2`` with every ``dist <= (1 + slack) e* + 1 mm``: of the
   trajectories within the bound, the one that settles on the path soonest (the min-max optimum
   alone is degenerate: after its peak it may wander anywhere within ``e*``).

The distance is closed-form on an arc (``| |S2 - c| - R |``); on any other path it is
``|S2_k - p(sigma_k)|`` with a free arc length ``sigma_k`` per stage on a cubic B-spline ``p``
through the path's points (at the optimum ``p(sigma_k)`` is the nearest path point).

:func:`join` then makes the path the planner tracks: the planned transient, carrying its hitch
and steering, followed by the rest of the given path from where the transient ends on it.
"""

from __future__ import annotations

import dataclasses
import math
import time

import casadi as ca
import numpy as np

from nmpc_planner.model import discretize, rates_casadi, steady_chain, steady_hitch, wrap_angle
from nmpc_planner.path import ReferencePath, hitch_and_steer, polyline_lengths, speed_ratio
from tt_common.vehicle import VehicleParams


OFF_STEADY = (0.05, 0.05, 0.05)
"""A start farther than this from the steady state at its nearest path point (distance [m], yaw and
hitch errors [rad]) gets a planned transient (:func:`steady_offset`)."""


BLEND = 10.0
"""A transient that ends ``d`` off the path rejoins the path ``BLEND * d`` farther along it."""
TERMINAL_WEIGHT = 100.0
"""Weight of the end state's distance from the path's steady state in the second solve."""


class TransientError(RuntimeError):
    """The transient OCP found no solution."""


@dataclasses.dataclass
class Transient:
    """A planned transient: ``states`` (K+1, 3 + N) and ``steer`` (K,) at the planner's ``dt``."""

    error: float
    """``e*``: the smallest max path error over the planned stages [m]."""
    states: np.ndarray
    steer: np.ndarray
    settled_error: float
    """The max path error of ``states`` (within ``(1 + slack) e* + 1 mm``) [m]."""
    dt: float
    speed: float
    """|tractor speed| [m/s]."""
    settled: bool
    """It ends in the path's steady state (within :data:`OFF_STEADY`). One that does not (a path too
    short for the vehicle to settle on within the bound) is not joined onto the path."""
    presteer: bool = False
    """Its first steering is to be set at a standstill (planned with ``steer0=None``)."""
    solve_time_s: float = 0.0
    """Wall time of both solves [s]."""

    @property
    def travelled(self) -> float:
        return float(polyline_lengths(self.states)[-1])


@dataclasses.dataclass(frozen=True)
class Limits:
    """What the transient may use: the planner's ``dt``, the speed driven, the steering and
    steering-rate limits and the hitch limit (one for every hitch, or one per hitch front to back)."""

    dt: float
    speed: float
    steering_max: float
    steer_rate_max: float
    hitch_max: float | tuple[float, ...]

    def hitch_bounds(self, n: int) -> np.ndarray:
        """(n,) the limit on each of ``n`` hitches [rad]."""
        return np.broadcast_to(np.asarray(self.hitch_max, float), (n,)).copy()


def steady_hitches(path: ReferencePath, vehicle: VehicleParams, direction: int,
                   hitch_max: float | None = None) -> np.ndarray:
    """(K,) hitch along ``path`` [rad], (K, N) with N trailers (:func:`nmpc_planner.path.hitch_and_steer`)."""
    return hitch_and_steer(path, vehicle, direction, hitch_max)[0]


def steady_offset(path: ReferencePath, vehicle: VehicleParams, direction: int, state: np.ndarray,
                  hint: int | None = None) -> tuple[float, float, float]:
    """How far ``state`` is from the path's steady state at its nearest point:
    ``(distance [m], |yaw error| [rad], |hitch error| [rad])``, the largest of the hitches' errors with
    N trailers."""
    i = path.nearest(state[:2], hint)
    distance = float(np.hypot(*(path.points[i] - state[:2])))
    yaw = path.heading[i] + (0.0 if direction > 0 else math.pi)
    hitch = path.hitch[i] if path.hitch is not None else _steady(direction * float(path.curvature[i]), vehicle)
    return distance, abs(float(wrap_angle(state[2] - yaw))), float(np.max(np.abs(state[3:] - hitch)))


def _steady(curvature: float, vehicle: VehicleParams) -> float | np.ndarray:
    """The steady hitch of ``curvature`` (one trailer), or the chain's (N,) hitches."""
    if vehicle.n_trailers == 1:
        return steady_hitch(curvature, vehicle)
    return steady_chain(curvature, vehicle)[0]


def plan(path: ReferencePath, vehicle: VehicleParams, limits: Limits, start: np.ndarray, direction: int,
         steps: int, steer0: float | None = None, settle: bool = True, slack: float = 0.02,
         start_index: int | None = None) -> Transient:
    """The transient from ``start`` over ``steps`` stages (module docstring); ``settle=False`` stops
    after the first solve (the bound alone). ``start_index``: the path index the search for the
    start's nearest point begins from (default: the whole path).

    ``steer0`` None: the first steering is free, and the wheels are turned to it at a standstill
    before the vehicle moves off (a vehicle that may slow down is not held to the steering rate per
    metre driven, so a bound that did hold it there would not bound every controller). A number: the
    steering now, of a vehicle already driving; the first steering is within one step's rate of it."""
    t0 = time.perf_counter()
    nx, n = vehicle.state_size, vehicle.n_trailers
    start = np.asarray(start, float).reshape(nx)
    F = discretize(rates_casadi(vehicle), limits.dt, "rk4", 4)
    v = (1.0 if direction >= 0 else -1.0) * limits.speed
    opti = ca.Opti()
    X = opti.variable(nx, steps + 1)
    steer = opti.variable(1, steps)
    e = opti.variable()
    opti.subject_to(X[:, 0] == start)
    for k in range(steps):
        opti.subject_to(X[:, k + 1] == F(X[:, k], ca.vertcat(v, steer[k])))
        opti.subject_to(opti.bounded(-limits.steering_max, steer[k], limits.steering_max))
        rate = limits.steer_rate_max * limits.dt
        if k or steer0 is not None:
            opti.subject_to(opti.bounded(-rate, steer[k] - (steer[k - 1] if k else steer0), rate))
    bounds = limits.hitch_bounds(n)
    for k in range(steps + 1):
        for i, bound in enumerate(bounds):
            opti.subject_to(opti.bounded(-bound, X[3 + i, k], bound))
    if path.circle is not None:
        cx, cy, radius = path.circle
        dist = [ca.sqrt((X[0, k] - cx) ** 2 + (X[1, k] - cy) ** 2) - radius for k in range(steps + 1)]
        for d in dist:
            opti.subject_to(opti.bounded(-e, d, e))
        squared = [d ** 2 for d in dist]
        sign = 1.0 if path.curvature[0] > 0 else -1.0
        heading_end = ca.atan2(X[1, -1] - cy, X[0, -1] - cx) + sign * math.pi / 2.0
        hitch_end = _steady(direction * float(path.curvature[0]), vehicle)
        opti.set_initial(X, np.tile(start.reshape(nx, 1), (1, steps + 1)))
    else:
        # a cubic B-spline of arc length through the dense points (the polyline the metrics use has
        # kinks at every point, on which IPOPT cycles; the two differ by the sagitta of a segment)
        px = ca.interpolant("path_x", "bspline", [path.s], path.points[:, 0])
        py = ca.interpolant("path_y", "bspline", [path.s], path.points[:, 1])
        sigma = opti.variable(1, steps + 1)
        opti.subject_to(opti.bounded(0.0, sigma, path.length))
        opti.subject_to(e >= 0)
        squared = [(X[0, k] - px(sigma[k])) ** 2 + (X[1, k] - py(sigma[k])) ** 2 for k in range(steps + 1)]
        for d2 in squared:
            opti.subject_to(d2 <= e ** 2)
        hitches = steady_hitches(path, vehicle, direction).reshape(len(path.s), n)
        heading_end = ca.interpolant("path_heading", "bspline", [path.s], np.unwrap(path.heading))(sigma[-1])
        hitch_end = ca.vertcat(*[ca.interpolant(f"path_hitch{i}", "bspline", [path.s], hitches[:, i])(sigma[-1])
                                 for i in range(n)])
        # initial guess: on the path from the start's nearest point on, at full speed
        s0 = float(path.s[path.nearest(start[:2], start_index)])
        guess = np.minimum(path.length, s0 + abs(v) * limits.dt * np.arange(steps + 1))
        idx = np.minimum(np.searchsorted(path.s, guess), len(path.s) - 1)
        yaw = np.unwrap(path.heading[idx] + (0.0 if v > 0 else np.pi))
        yaw += float(start[2]) - yaw[0] + float(wrap_angle(yaw[0] - start[2]))
        opti.set_initial(sigma, guess.reshape(1, -1))
        opti.set_initial(X, np.vstack([path.points[idx, 0], path.points[idx, 1], yaw, hitches[idx].T]))
    opti.minimize(e)
    opti.set_initial(e, 1.0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 3000})
    try:
        sol = opti.solve()
    except RuntimeError:
        raise TransientError(f"the transient OCP did not converge ({opti.stats().get('return_status', 'unknown')})"
                             ) from None
    bound = float(sol.value(e))
    xs, us = np.asarray(sol.value(X)).T, np.asarray(sol.value(steer)).reshape(-1)
    settled = bound
    if settle:
        cap = (1.0 + slack) * bound + 1e-3
        opti.subject_to(e <= cap)
        opti.set_initial(sol.value_variables())
        rate = ca.sumsqr(steer[1:] - steer[:-1])
        # and it ends in the path's steady state, where the path tracked after it begins
        yaw_end = X[2, -1] - heading_end - (0.0 if direction >= 0 else math.pi)
        hitch_gap = (X[3, -1] - hitch_end) ** 2 if n == 1 else ca.sumsqr(X[3:, -1] - hitch_end)
        terminal = squared[-1] + hitch_gap + 2.0 * (1.0 - ca.cos(yaw_end))
        opti.minimize(ca.sum1(ca.vertcat(*squared)) + rate + TERMINAL_WEIGHT * terminal)
        try:
            sol = opti.solve()
            xs, us = np.asarray(sol.value(X)).T, np.asarray(sol.value(steer)).reshape(-1)
            settled = float(np.max(path.distance_to(xs[:, :2])))
        except RuntimeError:   # the min-max optimum itself is a valid transient
            pass
    end = steady_offset(path, vehicle, direction, xs[-1])
    return Transient(bound, xs, us, settled, limits.dt, limits.speed,
                     all(o <= lim for o, lim in zip(end, OFF_STEADY)), steer0 is None, time.perf_counter() - t0)


def steps_for(path: ReferencePath, limits: Limits, start_index: int, horizon: float = math.inf,
              fraction: float = 0.8) -> int:
    """Stages of a transient from path index ``start_index``: ``horizon`` seconds, but the tractor
    driving no farther than ``fraction`` of the path left (at constant speed the plan must not run
    past the path's end; the trailer axle travels less than the tractor in a turn)."""
    left = float(path.s[-1] - path.s[start_index])
    return int(min(horizon / limits.dt, fraction * left / (limits.speed * limits.dt)))


def join(path: ReferencePath, vehicle: VehicleParams, direction: int, transient: Transient,
         hitch_max: float | None = None) -> ReferencePath:
    """The path to track: the transient's trailer-axle path with its hitch and steering, then the given
    path from the point nearest the transient's end on, with its own (or the steady) hitch and steering."""
    end = path.nearest(transient.states[-1, :2])
    # a transient that ends off the path rejoins it over BLEND times its offset, not at right angles
    offset = float(np.hypot(*(path.points[end] - transient.states[-1, :2])))
    end = max(end + 1, path.index_at(min(path.s[end] + BLEND * offset, path.s[-1] - 1.0)))
    rest = slice(min(end, len(path.s) - 1), len(path.s))
    hitch, steer = (a[rest] for a in hitch_and_steer(path, vehicle, direction, hitch_max))
    tail = np.column_stack([path.points[rest], np.zeros(len(hitch)), hitch])
    states = np.vstack([transient.states, tail])
    steering = np.concatenate([transient.steer, steer])[:len(states) - 1]
    # the transient's own timing, then the steady turn's: trailer-axle travel per tractor metre
    k = len(transient.steer)
    planned = np.hypot(*np.diff(transient.states[:, :2], axis=0).T) / (transient.speed * transient.dt)
    pace = np.concatenate([planned, speed_ratio(hitch, steer, vehicle)[:len(states) - 1 - k]])
    return ReferencePath.from_trajectory(states, steering, points=max(len(path.s), 2000), pace=pace)


def change_ahead(path: ReferencePath, hitch: np.ndarray, index: int, lookahead: float, after: float = 0.0) -> bool:
    """True when the path's hitch changes by more than :data:`OFF_STEADY` between arc length
    ``max(s[index], after)`` and ``s[index] + lookahead``: a curvature change (an S-bend, a corner, the
    crossing of a figure eight) whose transient is worth planning. ``hitch``: per path point (steady),
    (K,) or (K, N): the change of any hitch."""
    here = float(path.s[index])
    if max(here, after) >= here + lookahead:
        return False
    window = hitch[path.index_at(max(here, after)):path.index_at(here + lookahead) + 1]
    return len(window) > 1 and float(np.max(np.ptp(window, axis=0))) > OFF_STEADY[2]
