"""A physical lower bound on the path error of a mission that starts off the path's steady state.

The first solve of :func:`nmpc_planner.transient.plan`: ``min_u max_k dist(S2_k, path)`` from the
scenario's start, with the speed held at ``direction * speed_max`` (for a vehicle that does not
change direction, speed only re-times the same geometric paths), the steering and hitch within their
limits and the steering rate limit from the second stage on (the wheels may be turned at a
standstill first). By default the stages cover the whole path (the tractor driving 95 % of its
length; the trailer axle, slower in turns, less), so curvature changes along the path count too.
The max error over a prefix of the mission bounds the max error over the whole mission from below,
so no controller driving in one direction can beat the number this prints.
"""

from __future__ import annotations

from tt_common.errors import ConfigError
from nmpc_planner import transient
from evaluation.scenario import Scenario

WHOLE_PATH = 0.95
"""The default bound's stages: the tractor drives this fraction of the path left."""


class BoundError(RuntimeError):
    """The bound's OCP found no solution (its result would bound nothing)."""


def limits_of(scenario: Scenario) -> transient.Limits:
    s = scenario.settings
    return transient.Limits(s.dt, s.speed_max, s.steering_max, s.steer_rate_max, s.hitch_max)


def min_max_path_error(scenario: Scenario, steps: int | None = None) -> tuple[float, bool]:
    """Return ``(bound_m, reached_path_end)`` for a scenario with a path; ``steps`` stages (default:
    the whole path, see :data:`WHOLE_PATH`)."""
    if scenario.path is None:
        raise ConfigError(f"{scenario.source}: path: the bound needs a path")
    path, limits = scenario.path, limits_of(scenario)
    if steps is None:
        steps = transient.steps_for(path, limits, path.nearest(scenario.start[:2]), fraction=WHOLE_PATH)
    try:
        plan = transient.plan(path, scenario.vehicle, limits, scenario.start, scenario.direction_sign(), steps,
                              settle=False)
    except transient.TransientError as exc:
        raise BoundError(f"{scenario.source}: {exc}; try fewer --steps") from None
    return plan.error, plan.travelled >= path.length
