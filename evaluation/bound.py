"""A physical lower bound on the path error of a mission that starts off the path's steady state.

Solve ``min_u max_k dist(S2_k, path)`` over the first ``steps`` stages: for an arc
``| |S2_k - c| - R |`` in closed form; for any other path (waypoints, S-curves, loops)
``|S2_k - p(sigma_k)|`` with a free arc-length variable ``sigma_k`` per stage on the path
``p`` (a spline through its points; at the optimum ``p(sigma_k)`` is the nearest path point,
the distance the path error metrics measure). The speed is held at ``direction * speed_max``
(for a vehicle that does not change direction, speed only re-times the same geometric
paths), the steering and hitch within their limits and the steering rate limit. The max
error over a prefix of the mission bounds the max error over the whole mission from below,
so no controller driving in one direction can beat the number this prints.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tt_common.errors import ConfigError
from nmpc_planner.model import discretize, rates_casadi
from evaluation.scenario import Scenario


class BoundError(RuntimeError):
    """The bound's OCP found no solution (its result would bound nothing)."""


def min_max_path_error(scenario: Scenario, steps: int = 300) -> tuple[float, bool]:
    """Return ``(bound_m, reached_path_end)`` for a scenario with a path."""
    if scenario.path is None:
        raise ConfigError(f"{scenario.source}: path: the bound needs a path")
    path = scenario.path
    s = scenario.settings
    F = discretize(rates_casadi(scenario.vehicle), s.dt, "rk4", 4)
    v = scenario.direction_sign() * s.speed_max
    opti = ca.Opti()
    X = opti.variable(4, steps + 1)
    steer = opti.variable(1, steps)
    e = opti.variable()
    opti.subject_to(X[:, 0] == scenario.start)
    for k in range(steps):
        opti.subject_to(X[:, k + 1] == F(X[:, k], ca.vertcat(v, steer[k])))
        opti.subject_to(opti.bounded(-s.steering_max, steer[k], s.steering_max))
        if k:
            opti.subject_to(opti.bounded(-s.steer_rate_max * s.dt, steer[k] - steer[k - 1], s.steer_rate_max * s.dt))
    if path.circle is not None:
        cx, cy, radius = path.circle
        for k in range(steps + 1):
            d = ca.sqrt((X[0, k] - cx) ** 2 + (X[1, k] - cy) ** 2) - radius
            opti.subject_to(opti.bounded(-e, d, e))
        opti.set_initial(X, np.tile(scenario.start.reshape(4, 1), (1, steps + 1)))
    else:
        # the path as a cubic B-spline of arc length through its dense points (the polyline the
        # metrics use has kinks at every point, on which IPOPT cycles; the two differ by the
        # sagitta of a segment, 0.04 mm on the paper's circle as 400 waypoints)
        px = ca.interpolant("path_x", "bspline", [path.s], path.points[:, 0])
        py = ca.interpolant("path_y", "bspline", [path.s], path.points[:, 1])
        sigma = opti.variable(1, steps + 1)
        opti.subject_to(opti.bounded(0.0, sigma, path.length))
        opti.subject_to(e >= 0)
        for k in range(steps + 1):
            opti.subject_to((X[0, k] - px(sigma[k])) ** 2 + (X[1, k] - py(sigma[k])) ** 2 <= e ** 2)
        # initial guess: on the path from the start's nearest point on, at full speed
        s0 = float(path.s[path.nearest(scenario.start[:2])])
        guess = np.minimum(path.length, s0 + abs(v) * s.dt * np.arange(steps + 1))
        idx = np.minimum(np.searchsorted(path.s, guess), len(path.s) - 1)
        yaw = np.unwrap(path.heading[idx] + (0.0 if v > 0 else np.pi))
        opti.set_initial(sigma, guess.reshape(1, -1))
        opti.set_initial(X, np.vstack([path.points[idx, 0], path.points[idx, 1], yaw, np.zeros(steps + 1)]))
    for k in range(steps + 1):
        opti.subject_to(opti.bounded(-s.hitch_max, X[3, k], s.hitch_max))
    opti.minimize(e)
    opti.set_initial(e, 1.0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 3000})
    try:
        sol = opti.solve()
    except RuntimeError:
        raise BoundError(f"{scenario.source}: the bound OCP did not converge "
                         f"({opti.stats().get('return_status', 'unknown')}); try fewer --steps") from None
    xs = np.asarray(sol.value(X)).T
    travelled = float(np.sum(np.hypot(*np.diff(xs[:, :2], axis=0).T)))
    return float(sol.value(e)), travelled >= scenario.path.length
