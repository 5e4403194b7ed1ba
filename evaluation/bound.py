"""A physical lower bound on the path error of a mission that starts off the path's steady state.

The first solve of :func:`nmpc_planner.transient.plan`: ``min_u max_k dist(S2_k, path)`` from the
scenario's start, with the speed held at ``direction * speed_max`` (for a vehicle that does not
change direction, speed only re-times the same geometric paths), the steering and hitch within their
limits and the steering rate limit from the second stage on (the wheels may be turned at a
standstill first). By default the stages cover the whole path (the trailer axle, at the pace of the
path's steady turns, driving :data:`WHOLE_PATH` of the path left), so curvature changes along the
path count too. The max error over a prefix of the mission bounds the max error over the whole
mission from below, so no controller driving in one direction can beat the number this prints; a
bound whose stages stopped short of the path's end is said to be partial (:attr:`Bound.whole`), and
is not the path's bound.
"""

from __future__ import annotations

import dataclasses

from tt_common.errors import ConfigError
import numpy as np

from nmpc_planner import transient
from nmpc_planner.ocp import hitch_limits
from nmpc_planner.path import ReferencePath, hitch_and_steer, speed_ratio
from evaluation.scenario import Scenario

WHOLE_PATH = 0.93
"""The default bound's stages: the trailer axle, at the steady turns' pace, drives this fraction of
the path left (at a constant speed the stages must not run past the path's end, where the distance
to the path grows again)."""
SHORTER = 0.95
"""The fallback's stages: the tractor drives this fraction of the path left (the trailer axle less)."""
COVERS_PATH = 0.85
"""A bound whose stages reached this fraction of the path from the start is the path's bound (a
start off the path and the transients make the trailer axle lag the steady pace a little); one that
stopped shorter (``--steps``) is partial."""


class BoundError(RuntimeError):
    """The bound's OCP found no solution (its result would bound nothing)."""


def limits_of(scenario: Scenario) -> transient.Limits:
    """The scenario's limits; with N trailers, one hitch limit per hitch (``planner.extra_hitch_max``)."""
    s = scenario.settings
    limits = hitch_limits(s, scenario.vehicle)
    return transient.Limits(s.dt, s.speed_max, s.steering_max, s.steer_rate_max,
                            s.hitch_max if len(limits) == 1 else limits)


@dataclasses.dataclass(frozen=True)
class Bound:
    """The least max path error over the part of the path the bound's stages covered."""

    error_m: float
    covered_m: float
    """Arc length of the path the trailer axle covered in the bound's stages [m]."""
    length_m: float
    """The path's length [m]."""

    start_m: float = 0.0
    """Arc length of the path point nearest the start [m]."""

    @property
    def whole(self) -> bool:
        """The bound covers the whole path (a partial one bounds the whole path's error from below
        too, but is not the path's bound)."""
        return self.covered_m >= self.start_m + COVERS_PATH * (self.length_m - self.start_m) - 1e-6

    def label(self) -> str:
        """What the stages covered: ``path to X m of Y m (P %)``, ``partial: ...`` when not the path's bound."""
        share = (self.covered_m - self.start_m) / max(self.length_m - self.start_m, 1e-9)
        text = f"path to {self.covered_m:.2f} m of {self.length_m:.2f} m ({100 * share:.0f} %)"
        return text if self.whole else f"partial: {text}"

    def __iter__(self):     # bound, reached = min_max_path_error(...)
        return iter((self.error_m, self.whole))


def min_max_path_error(scenario: Scenario, steps: int | None = None) -> Bound:
    """The bound of a scenario with a path; ``steps`` stages (default: the whole path, see
    :data:`WHOLE_PATH`)."""
    if scenario.path is None:
        raise ConfigError(f"{scenario.source}: path: the bound needs a path")
    path, limits = scenario.path, limits_of(scenario)
    start_index = path.nearest(scenario.start[:2])
    # by default the stages at the steady pace, else (an OCP that does not converge over the whole
    # path, seen on the figure eights) the tractor driving SHORTER of the path; the label says which
    tries = [steps] if steps is not None else [whole_path_steps(path, scenario, start_index),
                                               transient.steps_for(path, limits, start_index, fraction=SHORTER)]
    for i, count in enumerate(tries):
        try:
            plan = transient.plan(path, scenario.vehicle, limits, scenario.start, scenario.direction_sign(), count,
                                  settle=False)
            break
        except transient.TransientError as exc:
            if i == len(tries) - 1:
                raise BoundError(f"{scenario.source}: {exc}; try fewer --steps") from None
    return Bound(float(plan.error), covered(path, plan.states, start_index), path.length, float(path.s[start_index]))


def whole_path_steps(path: ReferencePath, scenario: Scenario, start_index: int) -> int:
    """Stages in which the trailer axle, at the steady turns' pace (slower than the tractor in a
    turn), drives :data:`WHOLE_PATH` of the path from ``start_index``."""
    s = scenario.settings
    hitch, steer = hitch_and_steer(path, scenario.vehicle, scenario.direction_sign(), s.hitch_max)
    pace = np.maximum(speed_ratio(hitch, steer, scenario.vehicle), 1e-3)[start_index:]
    ds = np.diff(path.s[start_index:])
    seconds = np.cumsum(ds / (s.speed_max * 0.5 * (pace[1:] + pace[:-1])))
    left = path.s[-1] - path.s[start_index]
    if not len(seconds):
        return 1
    target = float(np.interp(WHOLE_PATH * left, path.s[start_index + 1:] - path.s[start_index], seconds))
    return max(1, int(round(target / s.dt)))


def covered(path: ReferencePath, states: np.ndarray, start_index: int) -> float:
    """Arc length of the path the trailer axle of ``states`` reached, followed from ``start_index``
    (a path that passes close to itself, a figure eight, is not jumped across) [m]."""
    index = start_index
    for x, y in np.asarray(states)[:, :2]:
        index = path.nearest(np.array([x, y]), index)
    return float(path.s[index])
