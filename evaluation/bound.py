"""A physical lower bound on the path error of a mission that starts off the path's steady state.

For an arc path, solve ``min_u max_k | |S2_k - c| - R |`` over the first ``steps``
stages, with the speed held at ``direction * speed_max`` (for a vehicle that does not
change direction, speed only re-times the same geometric paths), the steering and
hitch within their limits and the steering rate limit. The max error over a prefix of
the mission bounds the max error over the whole mission from below, so no controller
driving in one direction can beat the number this prints.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tt_common.errors import ConfigError
from nmpc_planner.model import discretize, rates_casadi
from evaluation.scenario import Scenario


def min_max_path_error(scenario: Scenario, steps: int = 300) -> tuple[float, bool]:
    """Return ``(bound_m, reached_path_end)`` for an arc scenario."""
    if scenario.path is None or scenario.path.arc is None:
        raise ConfigError(f"{scenario.source}: path: the bound is implemented for arc paths")
    s = scenario.settings
    cx, cy, radius = scenario.path.arc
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
    for k in range(steps + 1):
        d = ca.sqrt((X[0, k] - cx) ** 2 + (X[1, k] - cy) ** 2) - radius
        opti.subject_to(opti.bounded(-e, d, e))
        opti.subject_to(opti.bounded(-s.hitch_max, X[3, k], s.hitch_max))
    opti.minimize(e)
    opti.set_initial(e, 1.0)
    opti.set_initial(X, np.tile(scenario.start.reshape(4, 1), (1, steps + 1)))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 3000})
    sol = opti.solve()
    xs = np.asarray(sol.value(X)).T
    travelled = float(np.sum(np.hypot(*np.diff(xs[:, :2], axis=0).T)))
    return float(sol.value(e)), travelled >= scenario.path.length
