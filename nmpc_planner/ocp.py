"""Nonlinear MPC optimal control problem of the tractor-trailer, built once with CasADi.

The problem solved at every step (Moradi & Mehrandezh, Eq. 5-15, extended)::

    min   sum_{k<N} |x_k - r_k|^2_Q + |u_k - ur_k|^2_R + |u_k - u_{k-1}|^2_Rd
          + |x_N - r_N|^2_P + w1 * sum(s) + w2 * sum(s^2)
    s.t.  x_0 = x0,  x_{k+1} = F(x_k, u_k)               (Euler or RK4 over dt)
          |v_k| <= speed_max, |steer_k| <= steering_max   (hard input bounds)
          |u_k - u_{k-1}| <= rate_max * dt                (hard input-rate bounds)
          |hitch_k| <= hitch_max + s_k                    (soft state constraint)
          x_range, y_range box on the trailer axle        (soft)
          |c_i(x_k) - o_j(k dt)| >= r_i + r_j + margin - s_k^o  (obstacles, all body circles)
          terminal: none | equality x_N = r_N | region |pos_N - r_N| <= tol

``x0``, the previous input, the reference trajectory ``r`` (4 x N+1), the input
reference ``ur`` (2 x N) and up to ``max_obstacles`` circles with their velocities are parameters
of the NLP, so the solver is built once and warm-started from the shifted previous solution. A
moving obstacle is constrained at stage k where it will be at ``k dt`` at its current velocity
(``o_j(t) = o_j + t v_j``); a static one has ``v_j = 0``.

Direct multiple shooting (states and inputs are variables, ordered stage by stage so
that structure-exploiting solvers such as fatrop detect the OCP structure) and direct
single shooting (inputs only; states by forward simulation) are both available.
The previous input is lifted into the stage so that input-rate limits only couple
neighbouring stages through the dynamics.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from typing import Any

import casadi as ca
import numpy as np

from tt_common.errors import ConfigError
from tt_common.movers import COLUMNS as OBSTACLE_COLUMNS, as_rows, is_moving, predict
from nmpc_planner.model import NU, NX, discretize, rates_casadi  # noqa: F401  (NX: the one-trailer state, for acados)
from tt_common.vehicle import VehicleParams

SOLVERS = ("ipopt", "fatrop", "sqp", "sqp_rti", "rti", "acados")
SHOOTINGS = ("multiple", "single")
INTEGRATORS = ("rk4", "euler")
TERMINALS = ("none", "equality", "region")

FAR_AWAY = 1.0e4  # where unused obstacle slots are parked [m]


def circle_list(vehicle: VehicleParams, n_tractor: int, n_trailer: int) -> list[tuple[str, float, float]]:
    """``(body, offset, radius)`` of each covering circle (see :meth:`VehicleParams.unit_circles`): body
    ``tractor``, ``trailer`` (the first trailer) or ``trailer<i>`` (trailer i >= 2)."""
    return [(name, float(o), radius) for name, (offsets, radius) in zip(_unit_names(vehicle),
                                                                       vehicle.unit_circles(n_tractor, n_trailer))
            for o in offsets]


def _unit_names(vehicle: VehicleParams) -> list[str]:
    """The body names of the covering circles, the tractor first (index = :meth:`VehicleParams.axle_poses`')."""
    return ["tractor", "trailer"] + [f"trailer{i}" for i in range(2, vehicle.n_trailers + 1)]


def body_circle_centres(x, vehicle: VehicleParams, circles, lib=ca) -> list[tuple[Any, Any, float]]:
    """Centres ``(cx, cy, radius)`` of the covering ``circles`` for state ``x``: symbolic with ``lib``
    casadi, or with numpy for states as rows ``x (3 + N, n)`` (one centre per column)."""
    poses = vehicle.axle_poses(x, lib)
    unit = {name: i for i, name in enumerate(_unit_names(vehicle))}
    out = []
    for body, offset, radius in circles:
        px, py, yaw = poses[unit[body]]
        out.append((px + offset * lib.cos(yaw), py + offset * lib.sin(yaw), radius))
    return out


def obstacle_clearances(x, vehicle: VehicleParams, circles, obstacles, margin: float) -> list:
    """Clearance [m] of each covering circle (outer loop) from each obstacle column ``(x, y, radius)``
    of ``obstacles`` (3, K) (inner loop), less ``margin``: >= 0 where the margin holds. Symbolic
    or numeric, like ``x``."""
    rows = []
    for cx, cy, radius in body_circle_centres(x, vehicle, circles):
        for j in range(obstacles.shape[1]):
            dist = ca.sqrt((cx - obstacles[0, j]) ** 2 + (cy - obstacles[1, j]) ** 2 + 1e-9)
            rows.append(dist - (radius + obstacles[2, j] + margin))
    return rows


OCP_RANGES: dict[str, tuple[float, float]] = {
    "dt": (0.01, 2.0), "horizon": (2, 1000), "horizon_time": (0.0, 3600.0), "horizon_distance": (0.0, 10000.0),
    "control_period": (0.0, 2.0), "integrator_substeps": (1, 100), "weight_position": (0.0, 1e6),
    "weight_yaw": (0.0, 1e6), "weight_hitch": (0.0, 1e6), "weight_speed": (0.0, 1e6),
    "weight_steer": (0.0, 1e6), "weight_speed_rate": (0.0, 1e6), "weight_steer_rate": (0.0, 1e6),
    "terminal_weight_scale": (0.001, 1e6), "speed_max": (0.01, 20.0), "steering_max": (0.01, 1.5),
    "hitch_max": (0.05, 1.5), "hitch_margin": (0.0, 0.7), "accel_max": (0.01, 10.0),
    "steer_rate_max": (0.01, 10.0), "x_range": (-1e6, 1e6), "y_range": (-1e6, 1e6), "max_obstacles": (0, 64), "stage_obstacles": (0, 64),
    "safety_margin": (0.0, 5.0), "moving_prediction": (0.0, 600.0), "tractor_circles": (1, 10),
    "trailer_circles": (1, 10), "slack_weight": (0.0, 1e9), "terminal_tolerance": (0.001, 10.0),
}
OCP_CHOICES: dict[str, tuple[str, ...]] = {"shooting": SHOOTINGS, "integrator": INTEGRATORS, "terminal_constraint": TERMINALS}
TRACKING_RANGES: dict[str, tuple[float, float]] = {
    "lookahead_distance": (1.01, 50.0), "path_limit_margin": (0.0, 1.0), "path_error_max": (0.0, 100.0),
    "transient_horizon": (1.0, 600.0), "stall_time": (1.0, 3600.0),
}
TRACKING_CHOICES: dict[str, tuple[str, ...]] = {"mode": ("preview", "lookahead")}
ROUTE_RANGES: dict[str, tuple[float, float]] = {
    "route_clearance": (0.05, 20.0), "route_lead_in": (0.0, 1000.0), "search_time": (0.05, 600.0),
    "search_resolution": (0.05, 10.0), "search_headings": (8, 720), "search_hitch_step": (0.01, 0.5),
    "search_cusp_cost": (0.0, 1000.0), "search_reverse_cost": (1.0, 10.0),
}
ROUTE_CHOICES: dict[str, tuple[str, ...]] = {"route_solver": ("ipopt", "fatrop")}
BACKEND_RANGES: dict[str, tuple[float, float]] = {
    "max_iter": (1, 10000), "max_cpu_time": (0.001, 120.0), "rti_max_qps": (1, 100), "rti_qp_max_iter": (0, 1000),
    "rti_tolerance": (1e-9, 10.0),
}
BACKEND_CHOICES: dict[str, tuple[str, ...]] = {"solver": SOLVERS, "rti_qp": ("auto", "qrqp", "hpipm", "qpoases", "daqp")}
"""The allowed range [low, high] of every numeric setting and the allowed values of every text setting,
per concern (units as in the settings classes)."""

SETTINGS_RANGES: dict[str, tuple[float, float]] = {**OCP_RANGES, **TRACKING_RANGES, **ROUTE_RANGES, **BACKEND_RANGES}
"""The allowed range of every numeric setting; used by :meth:`NmpcSettings.validate` and by the planner
node's parameter descriptors alike."""
SETTINGS_CHOICES: dict[str, tuple[str, ...]] = {**OCP_CHOICES, **TRACKING_CHOICES, **ROUTE_CHOICES, **BACKEND_CHOICES}
"""The allowed values of every text setting."""


def check_fields(obj, cls: type, ranges: dict, choices: dict) -> None:
    """Check the fields of the dataclass ``cls`` on ``obj`` (an instance of it or of a class that
    includes it): each of its type, within ``ranges`` and one of ``choices``; raise
    :class:`ConfigError` naming the first bad field."""
    for field in dataclasses.fields(cls):
        name = field.name
        value = getattr(obj, name)
        kind = type(field.default) if not isinstance(field.default, tuple) else tuple
        if kind is bool:
            if not isinstance(value, bool):
                raise ConfigError(f"planner.{name}: must be true or false, got {value!r}")
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"planner.{name}: must be an integer, got {value!r}")
        elif kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"planner.{name}: must be a finite number, got {value!r}")
        elif kind is tuple and not field.default:      # a list of numbers (one per extra trailer)
            if not isinstance(value, tuple) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                   or not math.isfinite(v) for v in value):
                raise ConfigError(f"planner.{name}: must be a list of finite numbers, got {value!r}")
        elif kind is tuple:
            if (not isinstance(value, (list, tuple)) or len(value) != 2
                    or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                           for v in value) or value[0] >= value[1]):
                raise ConfigError(f"limits.{name}: must be [min, max] with min < max, got {value!r}")
        if name in choices and value not in choices[name]:
            raise ConfigError(f"planner.{name}: must be one of {', '.join(choices[name])}, got {value!r}")
        if name in ranges:
            lo, hi = ranges[name]
            values = value if kind is tuple else (value,)
            if any(not lo <= v <= hi for v in values):
                where = "limits" if kind is tuple else "planner"
                raise ConfigError(f"{where}.{name}: must be within [{lo:g}, {hi:g}], got {value!r}")


@dataclasses.dataclass
class OcpSettings:
    """The optimal control problem: its grid and horizon, model discretisation, cost weights,
    limits, obstacle constraints and terminal condition (what every backend solves)."""

    dt: float = 0.2
    """Sampling time of the OCP's grid [s]."""
    horizon: int = 60
    """Prediction horizon N [steps of dt]; ``horizon_time`` or ``horizon_distance`` set it instead."""
    horizon_time: float = 0.0
    """The horizon as a duration [s]: when > 0, N = ceil(horizon_time / dt) and ``horizon`` is not used."""
    horizon_distance: float = 0.0
    """The horizon as the travel at ``speed_max`` [m]: when > 0, N = ceil(horizon_distance / (speed_max
    dt)) and ``horizon`` is not used. Several trailer lengths keep a reversing trailer's swing in view."""
    control_period: float = 0.0
    """Period of the control steps [s], at most ``dt``; 0 = ``dt``. Shorter: ``step()`` is called at
    this rate (the planner node's control rate) while the OCP keeps its grid of ``dt``; the first
    stage's rate limits are those of one control period and the warm start shifts by it."""
    shooting: str = "multiple"
    """Transcription: ``multiple`` (default) or ``single`` shooting."""
    integrator: str = "rk4"
    """Discretisation of the model over one ``dt``: ``rk4`` or ``euler`` (the paper's)."""
    integrator_substeps: int = 1
    """Integrator steps per ``dt``."""
    weight_position: float = 10.0
    """Q on x and y of the trailer axle [1/m^2]."""
    weight_yaw: float = 1.0
    """Q on trailer yaw [1/rad^2]."""
    weight_hitch: float = 0.5
    """Q on the hitch angle [1/rad^2]."""
    weight_speed: float = 1.0
    """R on speed error [s^2/m^2]."""
    weight_steer: float = 1.0
    """R on steering error [1/rad^2]."""
    weight_speed_rate: float = 10.0
    """Rd on the speed change per step [s^2/m^2]."""
    weight_steer_rate: float = 10.0
    """Rd on the steering change per step [1/rad^2]."""
    terminal_weight_scale: float = 10.0
    """P = terminal_weight_scale * Q."""
    speed_max: float = 0.2
    """Hard bound on |v| [m/s]."""
    steering_max: float = 0.5
    """Hard bound on |steer| [rad]."""
    hitch_max: float = 0.7
    """Bound on |hitch| [rad] (soft when ``soft_constraints``)."""
    hitch_margin: float = 0.0
    """The OCP keeps |hitch| within ``hitch_max - hitch_margin`` [rad]: room for model error on a
    real (or PyBullet) vehicle, so the true hitch stays within ``hitch_max``."""
    extra_hitch_max: tuple[float, ...] = ()
    """Bound on |hitch| [rad] of each trailer behind the first, front to back (``vehicle.extra_*``);
    empty: ``hitch_max`` for every hitch."""
    accel_max: float = 0.5
    """Hard bound on |dv/dt| [m/s^2]."""
    steer_rate_max: float = 0.6
    """Hard bound on |d steer/dt| [rad/s]."""
    x_range: tuple[float, float] = (-1.0e3, 1.0e3)
    """Box on the trailer axle x [m]."""
    y_range: tuple[float, float] = (-1.0e3, 1.0e3)
    """Box on the trailer axle y [m]."""
    max_obstacles: int = 8
    """Obstacle slots in the NLP; the nearest ones are used."""
    stage_obstacles: int = 0
    """Slots each stage is constrained against: the ones nearest the body circles at that stage of
    the previous plan (of the cold start's roll-out when there is none); 0 = all ``max_obstacles``.
    Fewer rows make each QP iteration cheaper."""
    safety_margin: float = 0.3
    """Extra clearance between body circles and obstacles [m]."""
    # over a whole 8 s horizon a cart coming at walking pace would sweep through the vehicle whatever it
    # did; the reference waits behind it instead (nmpc_planner.planner.yield_stops)
    moving_prediction: float = 3.0
    """A moving obstacle is constrained over this much of the horizon, at its current velocity, and
    left out beyond [s]; static obstacles over the whole horizon."""
    tractor_circles: int = 2
    """Covering circles of the tractor body."""
    trailer_circles: int = 3
    """Covering circles of the trailer body."""
    soft_constraints: bool = True
    """Slack on the hitch, box and obstacle constraints (exact L1 penalty)."""
    slack_weight: float = 1.0e4
    """Linear penalty on slack [1/unit]; the quadratic one is ``slack_weight``."""
    terminal_constraint: str = "none"
    """``none``, ``equality`` (x_N = r_N) or ``region`` (|pos_N - r_N| <= terminal_tolerance)."""
    terminal_tolerance: float = 0.1
    """Radius of the terminal region [m]."""

    @property
    def steps(self) -> int:
        """N, the OCP's stages: from ``horizon_distance``, ``horizon_time`` or ``horizon``."""
        if self.horizon_distance > 0.0:
            return max(2, math.ceil(self.horizon_distance / (self.speed_max * self.dt) - 1e-9))
        if self.horizon_time > 0.0:
            return max(2, math.ceil(self.horizon_time / self.dt - 1e-9))
        return self.horizon

    @property
    def period(self) -> float:
        """The control period [s]: ``control_period``, or ``dt`` when it is 0."""
        return self.control_period if self.control_period > 0.0 else self.dt

    def validate(self) -> "OcpSettings":
        """Check this concern's fields against :data:`OCP_RANGES` and :data:`OCP_CHOICES` and the
        rules that tie them together; raise :class:`ConfigError` naming the first bad field."""
        check_fields(self, OcpSettings, OCP_RANGES, OCP_CHOICES)
        if not self.hitch_margin < 0.5 * self.hitch_max:
            raise ConfigError(f"planner.hitch_margin: must be below hitch_max / 2 = {0.5 * self.hitch_max:g}, "
                              f"got {self.hitch_margin!r}")
        if self.horizon_time > 0.0 and self.horizon_distance > 0.0:
            raise ConfigError(f"planner.horizon_time and planner.horizon_distance: set one of them, got "
                              f"{self.horizon_time!r} s and {self.horizon_distance!r} m")
        if not 2 <= self.steps <= OCP_RANGES["horizon"][1]:
            given = (f"horizon_distance {self.horizon_distance:g} m" if self.horizon_distance > 0.0
                     else f"horizon_time {self.horizon_time:g} s")
            raise ConfigError(f"planner.{given.split()[0]}: {given} at dt {self.dt:g} s is {self.steps} steps, "
                              f"more than {OCP_RANGES['horizon'][1]:g}")
        if self.stage_obstacles > self.max_obstacles:
            raise ConfigError(f"planner.stage_obstacles: must be at most max_obstacles = {self.max_obstacles} "
                              f"(0 = all), got {self.stage_obstacles!r}")
        if self.control_period > self.dt + 1e-12:
            raise ConfigError(f"planner.control_period: must be at most dt = {self.dt:g} s (0 = dt), "
                              f"got {self.control_period!r}")
        return self


@dataclasses.dataclass
class TrackingSettings:
    """How a mission's reference is made and supervised: path following, the path checks, the
    planned transients and the stall detector."""

    mode: str = "preview"
    """Path following: ``preview`` (reference over the whole horizon) or ``lookahead`` (Algorithm 2)."""
    lookahead_distance: float = 3.0
    """L of Algorithm 2 [m]; the target settles L - 1 m ahead of the trailer (needs L > 1)."""
    path_limit_margin: float = 0.1
    """A path whose steady turn somewhere needs a hitch beyond ``hitch_max - hitch_margin`` or a
    steering beyond ``steering_max`` is refused; by at most this fraction of the limit it is accepted
    with a warning (tracked at the limit, off the path there). The same margin applies to
    ``path_error_max``."""
    path_error_max: float = 0.5
    """A path whose curvature changes faster than the hitch can follow is refused when the transients
    bound there (the least max path error any controller reaches, from the steady state before it)
    exceeds this [m]; 0 = not checked."""
    transient_plan: bool = True
    """Path missions plan the transients that the path's steady state does not hold (a start off it, a
    curvature change ahead) with the smallest possible max path error, and track the plans
    (nmpc_planner.transient); false = the path's steady state from the first stage."""
    transient_horizon: float = 60.0
    """Longest planned transient [s] (never past 80 % of the path left)."""
    stall_time: float = 20.0
    """A mission that gets no closer to its goal (0.2 m) for this long re-plans from where it is; when
    it stalls again without having got closer, it ends with outcome ``stalled`` [s]."""

    def validate(self) -> "TrackingSettings":
        """Check this concern's fields against :data:`TRACKING_RANGES` and :data:`TRACKING_CHOICES` and the
        rules that tie them together; raise :class:`ConfigError` naming the first bad field."""
        check_fields(self, TrackingSettings, TRACKING_RANGES, TRACKING_CHOICES)
        return self


@dataclasses.dataclass
class RouteSettings:
    """The route of a point-to-point mission, planned before the vehicle moves."""

    global_route: bool = True
    """Point-to-point missions track a kinematically feasible trajectory to the goal pose, planned
    before the vehicle moves by the manoeuvre search (nmpc_planner.lattice; with ``direction: auto``
    with as many changes of direction as the space needs) and refined (nmpc_planner.maneuver);
    false = the paper's goal-only reference."""
    route_clearance: float = 2.0
    """Clearance of the coarse route from obstacle edges [m]."""
    route_lead_in: float = 0.0
    """The coarse route's last turn ends this far before the goal and a straight leads on to it [m]: room
    for a long chain of trailers to settle before it stops (0: the turn ends on the goal)."""
    route_optimize: bool = True
    """Each segment of the search's route is refined by one whole-mission trajectory optimisation
    that ends on its pose (nmpc_planner.trajopt; a segment it does not converge on is driven as the
    search found it); false = the coarse visibility-graph route as is, no search."""
    search_time: float = 4.0
    """Wall-time budget of the manoeuvre search that starts every point-to-point mission [s]
    (nmpc_planner.lattice): a goal it has not reached by then is refused (``no_route``, with the
    reason)."""
    search_resolution: float = 0.5
    """Cell of the search's position grid [m]; a motion primitive drives the tractor three cells."""
    search_headings: int = 72
    """Heading bins of the search over a full turn."""
    search_hitch_step: float = 0.1
    """Spacing of the search's hitch bins [rad]; a primitive moves the first hitch by up to two."""
    search_cusp_cost: float = 10.0
    """Cost of a change of direction in the search [m of travel]: more, fewer cusps."""
    search_reverse_cost: float = 1.5
    """Reversing travel costs this many times forward travel in the search."""
    route_solver: str = "fatrop"
    """Solver of that optimisation: ``fatrop`` (the problem stated stage-wise for a Riccati interior
    point, each stage with its nearest obstacles, about ten times faster on long routes; IPOPT takes
    over a route that fatrop does not solve) or ``ipopt`` (the problem with the total travel as one
    variable and every obstacle on every stage)."""

    def validate(self) -> "RouteSettings":
        """Check this concern's fields against :data:`ROUTE_RANGES` and :data:`ROUTE_CHOICES` and the
        rules that tie them together; raise :class:`ConfigError` naming the first bad field."""
        check_fields(self, RouteSettings, ROUTE_RANGES, ROUTE_CHOICES)
        return self


@dataclasses.dataclass
class BackendSettings:
    """The control backend that solves the OCP each step, and its iteration and time budgets."""

    solver: str = "ipopt"
    """NLP solver: ``ipopt`` (the paper's), ``fatrop`` (structure-exploiting interior point), ``sqp``
    (CasADi sqpmethod + qrqp, to convergence), ``sqp_rti`` (sqpmethod stopped after one exact-Hessian
    QP per step) or ``rti`` (Gauss-Newton real-time iteration: one to ``rti_max_qps`` warm-started QPs
    (``rti_qp``) per step, each one call of a single CasADi function; the Hessian is constant in multiple
    shooting and 2 J^T J of the cost's residuals in single shooting, a dense condensed QP) or ``acados``
    (the same OCP generated with acados, one SQP_RTI step with HPIPM per control step; multiple
    shooting; nmpc_planner.acados_backend)."""
    max_iter: int = 200
    """Iteration cap of the NLP solver per step."""
    max_cpu_time: float = 1.0
    """Wall-time budget of one solve [s]; a late solve counts as a failure."""
    rti_max_qps: int = 3
    """``rti``: at most this many QPs (Gauss-Newton steps) per control step."""
    rti_tolerance: float = 0.1
    """``rti``: no further QP once the largest step of the variables is below this."""
    rti_qp: str = "auto"
    """``rti``: QP solver, ``qrqp`` (sparse active set), ``hpipm`` (Riccati interior point), ``qpoases`` or
    ``daqp`` (dense active set) or ``auto`` (single shooting: qpoases; multiple shooting: hpipm, which
    also completes the planned transients that ride the steering and hitch limits, where qrqp can
    declare the QP infeasible)."""
    rti_qp_max_iter: int = 0
    """``rti`` with hpipm: its iteration cap per QP (0: hpipm's own). A long horizon's first QP from rest
    can need more (two trailers, 100 steps: 50)."""
    codegen: bool = False
    """``rti`` with ``rti_qp: qrqp``: generate C for the step function, compile it with the system
    compiler (``cc``) and cache the library under ``$XDG_CACHE_HOME/tractor_trailer_nmpc``; without a
    compiler, or with another QP solver, the CasADi virtual machine is used (logged once)."""

    def validate(self) -> "BackendSettings":
        """Check this concern's fields against :data:`BACKEND_RANGES` and :data:`BACKEND_CHOICES` and the
        rules that tie them together; raise :class:`ConfigError` naming the first bad field."""
        check_fields(self, BackendSettings, BACKEND_RANGES, BACKEND_CHOICES)
        return self


@dataclasses.dataclass
class NmpcSettings(BackendSettings, RouteSettings, TrackingSettings, OcpSettings):
    """Settings of the NMPC, by concern (:class:`OcpSettings`, :class:`TrackingSettings`,
    :class:`RouteSettings`, :class:`BackendSettings`); field names equal the YAML keys of ``planner:``
    (one flat namespace: the ROS parameters ``planner.<field>``)."""

    def validate(self) -> "NmpcSettings":
        """Check every concern, then the rules between concerns; raise :class:`ConfigError` naming
        the first bad field."""
        for concern in SETTINGS_CONCERNS:
            concern.validate(self)
        if self.solver in ("fatrop", "sqp_rti", "acados") and self.shooting != "multiple":
            raise ConfigError(f"planner.solver: {self.solver} needs shooting: multiple")
        if self.solver == "rti" and self.shooting == "single" and self.rti_qp == "hpipm":
            raise ConfigError("planner.rti_qp: hpipm needs shooting: multiple (single shooting has no stage structure)")
        return self


SETTINGS_CONCERNS = (OcpSettings, TrackingSettings, RouteSettings, BackendSettings)
"""The settings classes :class:`NmpcSettings` joins, in the order of its fields."""
STRUCTURAL = ("dt", "horizon", "horizon_time", "horizon_distance", "control_period", "shooting", "solver", "integrator", "integrator_substeps", "max_obstacles", "stage_obstacles",
              "tractor_circles", "trailer_circles", "soft_constraints", "terminal_constraint", "mode", "rti_qp", "rti_qp_max_iter",
              "codegen", "route_solver")
"""Settings that shape the NLP: fixed once a solver is built (read-only ROS parameters)."""


@dataclasses.dataclass
class SolveResult:
    """One NMPC solve."""

    success: bool
    status: str
    u: np.ndarray
    """Planned inputs, shape ``(N, 2)``."""
    x: np.ndarray
    """Predicted states, shape ``(N + 1, 4)``."""
    solve_time_s: float
    iterations: int
    cost: float
    max_slack: float


def hitch_limits(settings: "OcpSettings", vehicle: VehicleParams) -> tuple[float, ...]:
    """The limit on |hitch| [rad] of every trailer, front to back: ``hitch_max``, then
    ``extra_hitch_max`` (or ``hitch_max`` again where that is empty). Raises :class:`ConfigError`
    when ``extra_hitch_max`` does not give one limit per extra trailer."""
    extra = vehicle.n_trailers - 1
    given = settings.extra_hitch_max
    if len(given) not in (0, extra):
        raise ConfigError(f"planner.extra_hitch_max: {len(given)} limit(s) for {extra} extra trailer(s) "
                          f"(vehicle.extra_trailer_length); give {extra} or none")
    lo, hi = OCP_RANGES["hitch_max"]
    for i, limit in enumerate(given):
        if not lo <= limit <= hi:
            raise ConfigError(f"planner.extra_hitch_max[{i}]: must be within [{lo:g}, {hi:g}] rad, got {limit!r}")
    return (settings.hitch_max,) + (tuple(given) or (settings.hitch_max,) * extra)


def hitch_bounds(settings: "OcpSettings", vehicle: VehicleParams) -> tuple[float, ...]:
    """What the OCP keeps each |hitch| within [rad], front to back: its limit (:func:`hitch_limits`) less
    ``hitch_margin``."""
    return tuple(limit - settings.hitch_margin for limit in hitch_limits(settings, vehicle))


def capped_speed(settings: NmpcSettings, cap: float, speed_now: float, k: int) -> float:
    """The largest |speed| of stage ``k`` under a speed cap: the cap, or ``|speed_now|`` less k + 1
    steps of the acceleration limit when that is more (a cap below the speed driven is reached by
    braking at the limit), never above ``speed_max`` [m/s]."""
    return min(settings.speed_max, max(cap, abs(speed_now) - (k + 1) * settings.accel_max * settings.dt))


def obstacle_slots(x0: np.ndarray, obstacles: np.ndarray, slots: int, horizon_s: float,
                   moving_prediction: float) -> np.ndarray:
    """The OCP's obstacle slots, ``(slots, 6)`` rows ``x, y, radius, vx, vy, constrained until [s]``: the
    ``slots`` obstacles that come nearest the trailer axle at ``x0`` within ``horizon_s`` seconds (a
    moving one constrained over ``moving_prediction`` seconds), unused slots parked far away."""
    obs = np.zeros((slots, OBSTACLE_COLUMNS + 1))
    obs[:, 0:2] = FAR_AWAY
    obs[:, 5] = math.inf
    obstacles = as_rows(obstacles)
    if slots and len(obstacles):
        d = np.full(len(obstacles), np.inf)
        for t in np.linspace(0.0, horizon_s, 5 if np.any(obstacles[:, 3:]) else 1):
            c = predict(obstacles, t)
            d = np.minimum(d, np.hypot(c[:, 0] - x0[0], c[:, 1] - x0[1]) - c[:, 2])
        keep = obstacles[np.argsort(d)[:slots]]
        obs[: len(keep), :OBSTACLE_COLUMNS] = keep
        moving = is_moving(keep, speed=0.0)
        obs[: len(keep), 5] = np.where(moving, moving_prediction, math.inf)
    return obs


def stage_positions(slots: np.ndarray, states: np.ndarray | None, per_stage: int, dt: float,
                    vehicle: VehicleParams, circles) -> np.ndarray:
    """Each stage's obstacle rows ``(n, 3, K)`` ``x, y, radius`` from the :func:`obstacle_slots`
    ``slots`` (M, 6): where each slot is at stage k's time ``k dt`` (a moving one at its velocity, parked
    far away after its time). ``per_stage`` K < M keeps at stage k the K slots nearest the body circles
    of ``states[k]``, in slot order; otherwise every slot. ``states`` (n, 4): one row per stage (only
    their count is read when every slot is kept)."""
    n = len(states)
    t = np.arange(n)[:, None] * dt
    gone = np.where(t > slots[None, :, 5], FAR_AWAY, 0.0)
    pos = np.stack([slots[None, :, 0] + t * slots[None, :, 3] + gone, slots[None, :, 1] + t * slots[None, :, 4],
                    np.broadcast_to(slots[None, :, 2], t.shape[:1] + slots.shape[:1])], axis=1)
    if not 0 < per_stage < len(slots):
        return pos
    clearance = np.full((n, len(slots)), np.inf)
    for cx, cy, radius in body_circle_centres(np.asarray(states, float).T, vehicle, circles, lib=np):
        d = np.hypot(cx[:, None] - pos[:, 0, :], cy[:, None] - pos[:, 1, :]) - radius - pos[:, 2, :]
        clearance = np.minimum(clearance, d)
    pick = np.sort(np.argsort(clearance, axis=1, kind="stable")[:, :per_stage], axis=1)
    return np.take_along_axis(pos, pick[:, None, :], axis=2)


def shifted_plan(rows: np.ndarray, fraction: float) -> np.ndarray:
    """A plan's stage rows ``(n, k)`` moved ahead by ``fraction`` of a stage (one control period over
    ``dt``), linearly interpolated, the last row repeated."""
    return rows + fraction * (np.vstack([rows[1:], rows[-1:]]) - rows)


class ControlBackend(abc.ABC):
    """The interface of a control backend: built once from the vehicle and the OCP's settings, then one
    :meth:`solve` per control step. The planner knows only this; :func:`nmpc_planner.backend.make_solver`
    chooses the class by ``planner.solver`` (and ``shooting`` for ``rti``)."""

    name = ""
    """The backend as ``planner.solver`` names it."""
    qp_solver = ""
    """The QP solver inside the backend (``hpipm``, ``qrqp``, ...); empty for the NLP solvers."""

    def __init__(self, settings: NmpcSettings, vehicle: VehicleParams):
        self.settings = settings.validate()
        self.vehicle = vehicle
        s = self.settings
        self.N = s.steps
        """Stages of the OCP."""
        self.M = s.max_obstacles
        """Obstacle slots of the OCP."""
        self.K = s.stage_obstacles if 0 < s.stage_obstacles < self.M else self.M
        """Obstacle slots each stage is constrained against (``stage_obstacles``, or all)."""
        self.circles = circle_list(vehicle, s.tractor_circles, s.trailer_circles)
        """The covering circles ``(body, offset, radius)`` used in the obstacle constraints."""
        self.nx = vehicle.state_size
        """Length of the state, 3 + N trailers."""
        self.hitch_bounds = hitch_bounds(s, vehicle)
        """What the OCP keeps each |hitch| within [rad], front to back."""
        self._F = discretize(rates_casadi(vehicle), s.dt, s.integrator, s.integrator_substeps)
        self._predicted: np.ndarray | None = None
        self.speed_cap: float | None = None
        """A speed limit below ``speed_max`` [m/s] (a ``speed_limit`` message), or None: the planned
        speeds keep within it, reached at the acceleration limit from a faster start."""

    @abc.abstractmethod
    def solve(self, x0: np.ndarray, u_prev: np.ndarray, ref: np.ndarray, uref: np.ndarray,
              obstacles: np.ndarray = np.zeros((0, 3)), fixed_speed: float | None = None,
              no_retreat: int = 0) -> SolveResult:
        """One solve from the state ``x0`` after the input ``u_prev``, tracking ``ref`` (N+1, 4) and
        ``uref`` (N, 2) clear of ``obstacles`` (K, 3) rows ``x, y, radius`` or (K, 5) with ``vx, vy``;
        ``fixed_speed``: plan the steering for this speed, ``no_retreat``: never drive against this
        direction (see :meth:`speed_bounds`). Warm-started from the previous solve's plan."""

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget the warm start (e.g. after a mode change or a jump in the pose)."""

    def cold_start(self, x0: np.ndarray, u_prev: np.ndarray, uref: np.ndarray, obstacles: np.ndarray,
                   speeds: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The plan a solve without a warm start begins from, and the states (N+1, 4) it rolls out to
        from ``x0``: with ``obstacles`` the inputs (N, 2) of the reference when it has any (a path's or
        a planned trajectory's feedforward), so that the first solve starts on the side of an obstacle
        the reference passes, not on the side a straight roll-out through it would be pushed to;
        otherwise (and under a goal-only reference) ``u_prev`` held. Within the input bounds and the
        :meth:`speed_bounds` ``speeds``."""
        s = self.settings
        uref = np.asarray(uref, float)
        follow = len(obstacles) > 0 and np.any(uref)
        inputs = uref.copy() if follow else np.tile(np.asarray(u_prev, float), (self.N, 1))
        inputs = np.clip(inputs, [-s.speed_max, -s.steering_max], [s.speed_max, s.steering_max])
        if speeds is not None:
            inputs[:, 0] = np.clip(inputs[:, 0], speeds[0], speeds[1])
        states = [np.asarray(x0, float)]
        for k in range(self.N):
            states.append(np.asarray(self._F(states[-1], inputs[k])).ravel())
        return np.array(states), inputs

    def obstacle_rows(self, x0: np.ndarray, u_prev: np.ndarray, uref: np.ndarray, obstacles: np.ndarray,
                      speeds: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """The obstacle rows ``(N+1, 3, K)`` of each stage (:func:`stage_positions`), chosen along the
        previous plan shifted one control period (:meth:`remember_plan`), or the :meth:`cold_start`."""
        s = self.settings
        slots = obstacle_slots(x0, obstacles, self.M, self.N * s.dt, s.moving_prediction)
        states = np.zeros((self.N + 1, self.vehicle.state_size))   # only their count is read with every slot kept
        if self.K < self.M:
            states = (self._predicted if self._predicted is not None
                      else self.cold_start(x0, u_prev, uref, obstacles, speeds)[0])
        return stage_positions(slots, states, self.K, s.dt, self.vehicle, self.circles)

    def remember_plan(self, states: np.ndarray | None) -> None:
        """The planned states ``(N+1, 4)`` of a successful solve (None: forget), kept shifted by one
        control period for the next step's :meth:`obstacle_rows`."""
        if states is None or self.K == self.M:
            self._predicted = None
            return
        self._predicted = shifted_plan(states, self.settings.period / self.settings.dt)

    @property
    def speed_allowed(self) -> float:
        """The largest planned speed [m/s]: ``speed_max``, or the :attr:`speed_cap` below it."""
        cap, top = self.speed_cap, self.settings.speed_max
        return top if cap is None else min(cap, top)

    def speed_bounds(self, fixed_speed: float | None, no_retreat: int,
                     speed_now: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Lower and upper bounds (N,) of the planned speeds, or None when they are the plain
        +-``speed_max``. ``fixed_speed`` [m/s] pins every stage to it (clipped to +-speed_max and the
        :attr:`speed_cap`), so only the steering is optimised. ``no_retreat`` +1 (-1): no planned speed
        below (above) zero, i.e. never against the mission's direction. A :attr:`speed_cap` bounds stage
        k's speed by the larger of the cap and ``|speed_now|`` less k + 1 steps of the acceleration
        limit (a cap below the speed driven is reached by braking at the limit, not by an infeasible
        problem)."""
        cap, s = self.speed_cap, self.settings
        if fixed_speed is None and not no_retreat and cap is None:
            return None
        lo, hi = np.full(self.N, -s.speed_max), np.full(self.N, s.speed_max)
        if fixed_speed is not None:
            v = float(np.clip(fixed_speed, -self.speed_allowed, self.speed_allowed))
            lo[:] = hi[:] = v
            return lo, hi
        if cap is not None:
            limit = np.array([capped_speed(s, cap, speed_now, k) for k in range(self.N)])
            lo, hi = np.maximum(lo, -limit), np.minimum(hi, limit)
        if no_retreat > 0:
            lo[:] = 0.0
        elif no_retreat < 0:
            hi[:] = 0.0
        return lo, hi
