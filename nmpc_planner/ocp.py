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

import dataclasses
import math
import threading
import time
from typing import Any

import casadi as ca
import numpy as np

from tt_common.errors import ConfigError
from tt_common.movers import COLUMNS as OBSTACLE_COLUMNS, as_rows, is_moving, predict
from nmpc_planner.model import NU, NX, discretize, rates_casadi
from tt_common.vehicle import VehicleParams

SOLVERS = ("ipopt", "fatrop", "sqp", "sqp_rti", "rti", "acados")
SHOOTINGS = ("multiple", "single")
INTEGRATORS = ("rk4", "euler")
TERMINALS = ("none", "equality", "region")

FAR_AWAY = 1.0e4  # where unused obstacle slots are parked [m]
RTI_QP_INFEASIBILITY = 0.02  # a QP step violating its linearised constraints by more has failed [m, rad];
# seen: failed QPs 0.19-7.3, steps of a not quite converged hpipm 1e-4-5e-3 (usable, the next QP corrects)
QRQP_MAX_ITER = 1000  # rti: active-set changes of one qrqp QP (a warm one takes 1-20, a cold one a few hundred)


def circle_list(vehicle: VehicleParams, n_tractor: int, n_trailer: int) -> list[tuple[str, float, float]]:
    """``(body, offset, radius)`` of each covering circle (see :meth:`VehicleParams.body_circles`)."""
    t_off, r_off, t_r, r_r = vehicle.body_circles(n_tractor, n_trailer)
    return [("tractor", float(o), t_r) for o in t_off] + [("trailer", float(o), r_r) for o in r_off]


def body_circle_centres(x, vehicle: VehicleParams, circles) -> list[tuple[Any, Any, float]]:
    """Symbolic centres ``(cx, cy, radius)`` of the covering ``circles`` for state ``x``."""
    yaw, yaw1 = x[2], x[2] + x[3]
    hx = x[0] + vehicle.trailer_length * ca.cos(yaw)
    hy = x[1] + vehicle.trailer_length * ca.sin(yaw)
    s1x = hx + vehicle.hitch_offset * ca.cos(yaw1)
    s1y = hy + vehicle.hitch_offset * ca.sin(yaw1)
    out = []
    for body, offset, radius in circles:
        if body == "tractor":
            out.append((s1x + offset * ca.cos(yaw1), s1y + offset * ca.sin(yaw1), radius))
        else:
            out.append((x[0] + offset * ca.cos(yaw), x[1] + offset * ca.sin(yaw), radius))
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


def bind_buffer(fn: ca.Function) -> tuple[list[np.ndarray], list[np.ndarray], Any, Any]:
    """``(inputs, outputs, evaluate, buffer)``: arrays for the nonzeros of each of ``fn``'s inputs and
    outputs, bound to its buffer: fill the inputs, call ``evaluate()``, read the outputs
    (``buffer.ret()``: the evaluation's return code). Keep ``buffer`` as long as ``evaluate``: it
    holds the memory that ``evaluate`` runs in (dropping it crashed the interpreter)."""
    inputs = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
    outputs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
    buffer, evaluate = fn.buffer()
    for i, a in enumerate(inputs):
        buffer.set_arg(i, memoryview(a))
    for i, o in enumerate(outputs):
        buffer.set_res(i, memoryview(o))
    return inputs, outputs, evaluate, buffer


class BufferedFunction:
    """A CasADi Function with dense inputs and outputs called through its buffer (:func:`bind_buffer`):
    the arguments are copied into preallocated arrays and the results come out of others, with none
    of the DM conversions of a plain call (0.3-0.4 ms less per ``rti`` step call at N = 60:
    ``tt-bench-step``). One call at a time (a lock); the results are copies. A Function with a sparse
    input or output is called the plain way."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        dense = all(fn.sparsity_in(i).is_dense() for i in range(fn.n_in())) and \
            all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out()))
        self._eval = None
        if dense:
            self._args, self._outs, self._eval, self._buffer = bind_buffer(fn)
        self._lock = threading.Lock()

    def __call__(self, *args) -> list[np.ndarray]:
        if self._eval is None:
            return [np.asarray(v).ravel() for v in self.fn.call([ca.DM(np.ravel(a)) for a in args])]
        with self._lock:
            for dst, src in zip(self._args, args):
                dst[:] = np.ravel(src)
            self._eval()
            if self._buffer.ret():      # a failed evaluation: no results (NaN) rather than the last call's
                return [np.full_like(o, np.nan) for o in self._outs]
            return [o.copy() for o in self._outs]


@dataclasses.dataclass
class NmpcSettings:
    """Settings of the NMPC; field names equal the YAML keys of ``planner:``."""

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
    solver: str = "ipopt"
    """NLP solver: ``ipopt`` (the paper's), ``fatrop`` (structure-exploiting interior point), ``sqp``
    (CasADi sqpmethod + qrqp, to convergence), ``sqp_rti`` (sqpmethod stopped after one exact-Hessian
    QP per step) or ``rti`` (Gauss-Newton real-time iteration: one to ``rti_max_qps`` warm-started QPs
    (``rti_qp``) per step, each one call of a single CasADi function; the Hessian is constant in multiple
    shooting and 2 J^T J of the cost's residuals in single shooting, a dense condensed QP) or ``acados``
    (the same OCP generated with acados, one SQP_RTI step with HPIPM per control step; multiple
    shooting; nmpc_planner.acados_backend)."""
    integrator: str = "rk4"
    """Discretisation of the model over one ``dt``: ``rk4`` or ``euler`` (the paper's)."""
    integrator_substeps: int = 1
    """Integrator steps per ``dt``."""
    mode: str = "preview"
    """Path following: ``preview`` (reference over the whole horizon) or ``lookahead`` (Algorithm 2)."""
    lookahead_distance: float = 3.0
    """L of Algorithm 2 [m]; the target settles L - 1 m ahead of the trailer (needs L > 1)."""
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
    path_limit_margin: float = 0.1
    """A path whose steady turn somewhere needs a hitch beyond ``hitch_max - hitch_margin`` or a
    steering beyond ``steering_max`` is refused; by at most this fraction of the limit it is accepted
    with a warning (tracked at the limit, off the path there). The same margin applies to
    ``path_error_max``."""
    path_error_max: float = 0.5
    """A path whose curvature changes faster than the hitch can follow is refused when the transients
    bound there (the least max path error any controller reaches, from the steady state before it)
    exceeds this [m]; 0 = not checked."""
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
    global_route: bool = True
    """Point-to-point missions track a kinematically feasible trajectory to the goal pose, planned
    before the vehicle moves (nmpc_planner.maneuver; with ``direction: auto`` possibly with a change
    of direction); false = the paper's goal-only reference."""
    route_clearance: float = 2.0
    """Clearance of the coarse route from obstacle edges [m]."""
    route_optimize: bool = True
    """The coarse route is refined by one whole-mission trajectory optimisation into a feasible
    path that ends on the goal pose (nmpc_planner.trajopt); false = the coarse route as is."""
    route_solver: str = "fatrop"
    """Solver of that optimisation: ``fatrop`` (the problem stated stage-wise for a Riccati interior
    point, each stage with its nearest obstacles, about ten times faster on long routes; IPOPT takes
    over a route that fatrop does not solve) or ``ipopt`` (the problem with the total travel as one
    variable and every obstacle on every stage)."""
    transient_plan: bool = True
    """Path missions plan the transients that the path's steady state does not hold (a start off it, a
    curvature change ahead) with the smallest possible max path error, and track the plans
    (nmpc_planner.transient); false = the path's steady state from the first stage."""
    transient_horizon: float = 60.0
    """Longest planned transient [s] (never past 80 % of the path left)."""
    stall_time: float = 20.0
    """A mission that gets no closer to its goal (0.2 m) for this long re-plans from where it is; when
    it stalls again without having got closer, it ends with outcome ``stalled`` [s]."""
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
    codegen: bool = False
    """``rti`` with ``rti_qp: qrqp``: generate C for the step function, compile it with the system
    compiler (``cc``) and cache the library under ``$XDG_CACHE_HOME/tractor_trailer_nmpc``; without a
    compiler, or with another QP solver, the CasADi virtual machine is used (logged once)."""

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

    def validate(self) -> "NmpcSettings":
        """Check every field against :data:`SETTINGS_RANGES` and :data:`SETTINGS_CHOICES` and the rules
        that tie fields together; raise :class:`ConfigError` naming the first bad field."""
        defaults = NmpcSettings.__dataclass_fields__
        for name, field in defaults.items():
            value = getattr(self, name)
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
            elif kind is tuple:
                if (not isinstance(value, (list, tuple)) or len(value) != 2
                        or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                               for v in value) or value[0] >= value[1]):
                    raise ConfigError(f"limits.{name}: must be [min, max] with min < max, got {value!r}")
            if name in SETTINGS_CHOICES and value not in SETTINGS_CHOICES[name]:
                raise ConfigError(f"planner.{name}: must be one of {', '.join(SETTINGS_CHOICES[name])}, got {value!r}")
            if name in SETTINGS_RANGES:
                lo, hi = SETTINGS_RANGES[name]
                values = value if kind is tuple else (value,)
                if any(not lo <= v <= hi for v in values):
                    where = "limits" if kind is tuple else "planner"
                    raise ConfigError(f"{where}.{name}: must be within [{lo:g}, {hi:g}], got {value!r}")
        if not self.hitch_margin < 0.5 * self.hitch_max:
            raise ConfigError(f"planner.hitch_margin: must be below hitch_max / 2 = {0.5 * self.hitch_max:g}, "
                              f"got {self.hitch_margin!r}")
        if self.horizon_time > 0.0 and self.horizon_distance > 0.0:
            raise ConfigError(f"planner.horizon_time and planner.horizon_distance: set one of them, got "
                              f"{self.horizon_time!r} s and {self.horizon_distance!r} m")
        if not 2 <= self.steps <= SETTINGS_RANGES["horizon"][1]:
            given = (f"horizon_distance {self.horizon_distance:g} m" if self.horizon_distance > 0.0
                     else f"horizon_time {self.horizon_time:g} s")
            raise ConfigError(f"planner.{given.split()[0]}: {given} at dt {self.dt:g} s is {self.steps} steps, "
                              f"more than {SETTINGS_RANGES['horizon'][1]:g}")
        if self.control_period > self.dt + 1e-12:
            raise ConfigError(f"planner.control_period: must be at most dt = {self.dt:g} s (0 = dt), "
                              f"got {self.control_period!r}")
        if self.solver in ("fatrop", "sqp_rti", "acados") and self.shooting != "multiple":
            raise ConfigError(f"planner.solver: {self.solver} needs shooting: multiple")
        if self.solver == "rti" and self.shooting == "single" and self.rti_qp == "hpipm":
            raise ConfigError("planner.rti_qp: hpipm needs shooting: multiple (single shooting has no stage structure)")
        return self


SETTINGS_RANGES: dict[str, tuple[float, float]] = {
    "dt": (0.01, 2.0), "horizon": (2, 1000), "horizon_time": (0.0, 3600.0), "horizon_distance": (0.0, 10000.0),
    "control_period": (0.0, 2.0), "integrator_substeps": (1, 100),
    "lookahead_distance": (1.01, 50.0),
    "weight_position": (0.0, 1e6), "weight_yaw": (0.0, 1e6), "weight_hitch": (0.0, 1e6),
    "weight_speed": (0.0, 1e6), "weight_steer": (0.0, 1e6), "weight_speed_rate": (0.0, 1e6),
    "weight_steer_rate": (0.0, 1e6), "terminal_weight_scale": (1e-3, 1e6),
    "speed_max": (0.01, 20.0), "steering_max": (0.01, 1.5), "hitch_max": (0.05, 1.5), "hitch_margin": (0.0, 0.7), "path_limit_margin": (0.0, 1.0),
    "path_error_max": (0.0, 100.0),
    "accel_max": (0.01, 10.0), "steer_rate_max": (0.01, 10.0),
    "x_range": (-1e6, 1e6), "y_range": (-1e6, 1e6),
    "max_obstacles": (0, 64), "safety_margin": (0.0, 5.0), "moving_prediction": (0.0, 600.0), "tractor_circles": (1, 10), "trailer_circles": (1, 10),
    "slack_weight": (0.0, 1e9), "terminal_tolerance": (0.001, 10.0), "route_clearance": (0.05, 20.0),
    "transient_horizon": (1.0, 600.0), "stall_time": (1.0, 3600.0),
    "max_iter": (1, 10000), "max_cpu_time": (0.001, 120.0), "rti_max_qps": (1, 100), "rti_tolerance": (1e-9, 10.0),
}
"""The allowed range [low, high] of every numeric setting (units as in :class:`NmpcSettings`); used by
:meth:`NmpcSettings.validate` and by the planner node's parameter descriptors alike."""
SETTINGS_CHOICES: dict[str, tuple[str, ...]] = {
    "shooting": SHOOTINGS, "solver": SOLVERS, "integrator": INTEGRATORS, "terminal_constraint": TERMINALS,
    "mode": ("preview", "lookahead"), "rti_qp": ("auto", "qrqp", "hpipm", "qpoases", "daqp"),
    "route_solver": ("ipopt", "fatrop"),
}
"""The allowed values of every text setting."""
STRUCTURAL = ("dt", "horizon", "horizon_time", "horizon_distance", "control_period", "shooting", "solver", "integrator", "integrator_substeps", "max_obstacles",
              "tractor_circles", "trailer_circles", "soft_constraints", "terminal_constraint", "mode", "rti_qp",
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


class NmpcSolver:
    """The NLP built once; :meth:`solve` updates parameters and warm-starts."""

    def __init__(self, settings: NmpcSettings, vehicle: VehicleParams):
        self.settings = settings.validate()
        self.vehicle = vehicle
        s = self.settings
        self.N = s.steps
        self.M = s.max_obstacles
        self._F = discretize(rates_casadi(vehicle), s.dt, s.integrator, s.integrator_substeps)
        self._circles = circle_list(vehicle, s.tractor_circles, s.trailer_circles)
        self._rti: BufferedFunction | None = None
        self.qp_solver = ""
        """The QP solver ``rti`` uses (``qrqp`` or ``hpipm``); empty for the other backends."""
        if s.solver == "rti":
            self.qp_solver = s.rti_qp if s.rti_qp != "auto" else (
                "qpoases" if s.shooting == "single" else "hpipm")
        self.codegen_note = ""
        """How the ``rti`` step function runs when ``codegen`` is set: compiled, or why not."""
        self._build()
        self._warm: dict[str, np.ndarray] | None = None
        self.speed_cap: float | None = None
        """A speed limit below ``speed_max`` [m/s] (a ``speed_limit`` message), or None: the planned
        speeds keep within it, reached at the acceleration limit from a faster start."""

    # -- symbolic pieces ------------------------------------------------------------------
    @property
    def circles(self) -> list[tuple[str, float, float]]:
        """The covering circles ``(body, offset, radius)`` used in the obstacle constraints."""
        return self._circles

    def _build(self) -> None:
        s, N, M = self.settings, self.N, self.M
        soft = s.soft_constraints
        terminal_in_last_stage = self.qp_solver == "hpipm"
        n_slack = 2 if soft else 0  # [state-constraint slack, obstacle slack] per stage

        # parameters
        p_x0 = ca.SX.sym("x0", NX)
        p_uprev = ca.SX.sym("u_prev", NU)
        p_ref = ca.SX.sym("ref", NX, N + 1)
        p_uref = ca.SX.sym("uref", NU, N)
        p_obs = ca.SX.sym("obs", OBSTACLE_COLUMNS + 1, M)     # x, y, radius, vx, vy, constrained until [s]
        params = ca.vertcat(p_x0, p_uprev, ca.vec(p_ref), ca.vec(p_uref), ca.vec(p_obs))
        self._n_params = params.shape[0]

        Q = ca.diag(ca.DM([s.weight_position, s.weight_position, s.weight_yaw, s.weight_hitch]))
        R = ca.diag(ca.DM([s.weight_speed, s.weight_steer]))
        Rd = ca.diag(ca.DM([s.weight_speed_rate, s.weight_steer_rate]))
        P = s.terminal_weight_scale * Q
        du_max = ca.DM([s.accel_max * s.dt, s.steer_rate_max * s.dt])
        # the first stage's input follows the last applied one by one control period, not by dt
        du_first = ca.DM([s.accel_max * s.period, s.steer_rate_max * s.period])

        w, lbw, ubw = [], [], []
        g, lbg, ubg = [], [], []
        self._idx: dict[str, list[tuple[int, int]]] = {"x": [], "u": [], "s": []}
        offset = 0

        def add_var(sym, lb, ub, kind):
            nonlocal offset
            w.append(sym)
            lbw.extend(lb)
            ubw.extend(ub)
            self._idx[kind].append((offset, offset + sym.shape[0]))
            offset += sym.shape[0]

        inf = float("inf")
        cost = 0
        # the cost again as least squares plus a linear slack term, cost = |resid|^2 + lin_cost (single
        # shooting's real-time iteration takes its Gauss-Newton Hessian from the residuals)
        resid: list = []
        lin_cost = 0
        sq = lambda m: ca.sqrt(ca.diag(m))   # noqa: E731  the weights are diagonal
        sw = math.sqrt(s.slack_weight)
        multiple = s.shooting == "multiple"
        x_k = None
        # multiple shooting: the stage state is z_k = (x_k, u_{k-1}) so that the rate limit
        # u_k - u_{k-1} is a function of stage k only
        if multiple:
            z0 = ca.SX.sym("Z0", NX + NU)
            add_var(z0, [-inf] * (NX + NU), [inf] * (NX + NU), "x")
            x_k, u_prev = z0[:NX], z0[NX:]
        else:
            x_k, u_prev = p_x0, p_uprev
        init_constraint = multiple
        for k in range(N):
            u_k = ca.SX.sym(f"U{k}", NU)
            add_var(u_k, [-s.speed_max, -s.steering_max], [s.speed_max, s.steering_max], "u")
            s_k = s_N = None
            if soft:
                s_k = ca.SX.sym(f"S{k}", n_slack)
                add_var(s_k, [0.0] * n_slack, [inf] * n_slack, "s")
                if k == N - 1 and terminal_in_last_stage:   # x_N's slack, a control of the last stage
                    s_N = ca.SX.sym("SN", n_slack)
                    add_var(s_N, [0.0] * n_slack, [inf] * n_slack, "s")
                    cost += s.slack_weight * (ca.sum1(s_N) + ca.sumsqr(s_N))
                    resid.append(sw * s_N)
                    lin_cost += s.slack_weight * ca.sum1(s_N)
            x_next = self._F(x_k, u_k)
            e = x_k - p_ref[:, k]
            eu = u_k - p_uref[:, k]
            du = u_k - u_prev
            cost += ca.mtimes([e.T, Q, e]) + ca.mtimes([eu.T, R, eu]) + ca.mtimes([du.T, Rd, du])
            resid += [sq(Q) * e, sq(R) * eu, sq(Rd) * du]
            if soft:
                cost += s.slack_weight * (ca.sum1(s_k) + ca.sumsqr(s_k))
                resid.append(sw * s_k)
                lin_cost += s.slack_weight * ca.sum1(s_k)
            x_cur, u_cur_prev = x_k, u_prev
            if multiple:
                # dynamics gap first, then the path constraints of stage k (fatrop's structure detection)
                z_k = ca.SX.sym(f"Z{k + 1}", NX + NU)
                add_var(z_k, [-inf] * (NX + NU), [inf] * (NX + NU), "x")
                g.append(z_k - ca.vertcat(x_next, u_k))   # fatrop wants x_{k+1} - F(x_k, u_k)
                lbg.extend([0.0] * (NX + NU))
                ubg.extend([0.0] * (NX + NU))
                x_k, u_prev = z_k[:NX], z_k[NX:]
            else:
                x_k, u_prev = x_next, u_k
            if init_constraint:
                g.append(z0 - ca.vertcat(p_x0, p_uprev))
                lbg.extend([0.0] * (NX + NU))
                ubg.extend([0.0] * (NX + NU))
                init_constraint = False
            # input-rate limit of stage k
            g.append(u_k - u_cur_prev)
            du_k = du_first if k == 0 else du_max
            lbg.extend([-float(v) for v in np.asarray(du_k).ravel()])
            ubg.extend([float(v) for v in np.asarray(du_k).ravel()])
            # state constraints on x_k for k >= 1 (x_0 is given)
            if k >= 1:
                self._state_constraints(x_cur, s_k, p_obs, k * s.dt, g, lbg, ubg)
            if k == N - 1 and terminal_in_last_stage:
                # x_N's constraints, stated on F(x_{N-1}, u_{N-1}) (= x_N by the dynamics) so that they
                # and their slack belong to the last stage, as hpipm's stage structure needs
                self._state_constraints(x_next, s_N, p_obs, N * s.dt, g, lbg, ubg)
        # terminal stage
        if not terminal_in_last_stage:
            # x_N's slack after x_N (fatrop detects this; qrqp is markedly more reliable with it)
            if soft:
                s_N = ca.SX.sym("SN", n_slack)
                add_var(s_N, [0.0] * n_slack, [inf] * n_slack, "s")
                cost += s.slack_weight * (ca.sum1(s_N) + ca.sumsqr(s_N))
                resid.append(sw * s_N)
                lin_cost += s.slack_weight * ca.sum1(s_N)
            self._state_constraints(x_k, s_N, p_obs, N * s.dt, g, lbg, ubg)
        e_N = x_k - p_ref[:, N]
        cost += ca.mtimes([e_N.T, P, e_N])
        resid.append(sq(P) * e_N)
        self._resid, self._lin_cost, self._cost, self._params = ca.vertcat(*resid), lin_cost, cost, params
        if s.terminal_constraint == "equality":
            g.append(e_N)
            lbg.extend([0.0] * NX)
            ubg.extend([0.0] * NX)
        elif s.terminal_constraint == "region":
            g.append(ca.sumsqr(e_N[:2]))
            lbg.append(-inf)
            ubg.append(s.terminal_tolerance ** 2)

        self._w = ca.vertcat(*w)
        self._yaw_idx = np.array([a + 2 for a, _ in self._idx["x"]], dtype=int)   # yaw of each stage state
        self._gather_indices()
        self._lbw = np.array(lbw, dtype=float)
        self._ubw = np.array(ubw, dtype=float)
        self._lbg = np.array(lbg, dtype=float)
        self._ubg = np.array(ubg, dtype=float)
        self._n_w = self._w.shape[0]
        nlp = {"x": self._w, "p": params, "f": cost, "g": ca.vertcat(*g)}
        # predicted state trajectory as a function of the variables (needed for single shooting)
        self._traj = ca.Function("traj", [self._w, params], [self._state_trajectory(p_x0)])
        self._solver = self._make_solver(nlp)

    def _state_trajectory(self, p_x0: ca.SX) -> ca.SX:
        if self.settings.shooting == "multiple":
            return ca.horzcat(*[self._w[a:a + NX] for a, b in self._idx["x"]])
        xs = [p_x0]
        for a, b in self._idx["u"]:
            xs.append(self._F(xs[-1], self._w[a:b]))
        return ca.horzcat(*xs)

    def _state_constraints(self, x, slack, p_obs, t: float, g, lbg, ubg) -> None:
        """The hitch, box and obstacle rows of the state ``x`` at ``t`` seconds into the horizon."""
        s = self.settings
        inf = float("inf")
        s_state = slack[0] if slack is not None else 0
        s_obs = slack[1] if slack is not None else 0
        # hitch and position box, as h(x) + slack >= 0 so each is a single-sided row
        hitch_bound = s.hitch_max - s.hitch_margin
        for expr in (hitch_bound - x[3], hitch_bound + x[3],
                     x[0] - s.x_range[0], s.x_range[1] - x[0],
                     x[1] - s.y_range[0], s.y_range[1] - x[1]):
            g.append(expr + s_state)
            lbg.append(0.0)
            ubg.append(inf)
        if self.M == 0:
            return
        if t:     # where each obstacle will be at t, at its current velocity; far away after its time
            gone = ca.if_else(t > p_obs[5, :], FAR_AWAY, 0.0)
            p_obs = ca.vertcat(p_obs[0, :] + t * p_obs[3, :] + gone, p_obs[1, :] + t * p_obs[4, :], p_obs[2, :])
        for clearance in obstacle_clearances(x, self.vehicle, self._circles, p_obs, s.safety_margin):
            g.append(clearance + s_obs)
            lbg.append(0.0)
            ubg.append(inf)

    def _make_solver(self, nlp: dict) -> ca.Function:
        s = self.settings
        common = {"expand": True, "print_time": False, "error_on_fail": False}
        if s.solver == "rti":
            self._rti = BufferedFunction(self._make_rti(nlp))
            return self._rti.fn
        if s.solver == "ipopt":
            opts = dict(common)
            opts["ipopt"] = {
                "print_level": 0, "sb": "yes", "max_iter": s.max_iter, "max_cpu_time": s.max_cpu_time,
                "tol": 1e-6, "acceptable_tol": 1e-4, "acceptable_iter": 5,
                "warm_start_init_point": "yes", "mu_strategy": "adaptive",
                "linear_solver": "mumps",
            }
            return ca.nlpsol("nmpc", "ipopt", nlp, opts)
        if s.solver == "fatrop":
            opts = dict(common)
            opts["structure_detection"] = "auto"
            opts["equality"] = [bool(lo == hi) for lo, hi in zip(self._lbg, self._ubg)]
            opts["fatrop"] = {"print_level": 0, "max_iter": s.max_iter, "tol": 1e-6}
            return ca.nlpsol("nmpc", "fatrop", nlp, opts)
        # sqp: CasADi sqpmethod with the qrqp active-set QP solver
        opts = dict(common)
        opts.update({"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
                     "max_iter": 1 if s.solver == "sqp_rti" else s.max_iter, "print_header": False,
                     "print_iteration": False,
                     "print_status": False, "tol_pr": 1e-6, "tol_du": 1e-4, "hessian_approximation": "exact",
                     "convexify_strategy": "regularize", "convexify_margin": 1e-6})
        return ca.nlpsol("nmpc", "sqpmethod", nlp, opts)

    def _make_rti(self, nlp: dict) -> ca.Function:
        """One Gauss-Newton real-time iteration as a single CasADi function

            (w, p, lam_x, lam_g) -> (w + dw, lam_x+, lam_g+, f(w), infeasibility, max |dw|)

        With multiple shooting the cost is quadratic in the variables, so its Hessian is constant:
        the Gauss-Newton Hessian (the constraints' curvature is left out, which keeps the QP convex).
        The constraints are linearised at ``w``; the QP is warm-started from the previous multipliers;
        ``infeasibility`` is the largest violation of the linearised constraints by ``dw`` (a failed QP
        shows there)."""
        w, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        n = w.shape[0]
        if self.settings.shooting == "multiple":
            hess = ca.hessian(f, w)[0]
            if ca.depends_on(hess, ca.vertcat(w, p)):
                raise ConfigError("planner.solver: rti needs a cost quadratic in the variables (multiple shooting)")
            H = ca.DM(ca.evalf(hess)) + 1e-8 * ca.DM.eye(n)    # the tiny diagonal keeps zero weights solvable
            lin = ca.Function("rti_lin", [w, p], [ca.gradient(f, w), g, ca.jacobian(g, w), f])
        else:
            # single shooting: the states are functions of the inputs, the cost is not quadratic in the
            # variables; Gauss-Newton Hessian 2 J^T J of the residuals (cost = |resid|^2 + lin_cost)
            lin = ca.Function("rti_lin", [w, p], [ca.gradient(f, w), g, ca.jacobian(g, w), f,
                                                  ca.jacobian(self._resid, w)])
            H = None
        W, P = ca.MX.sym("w", n), ca.MX.sym("p", p.shape[0])
        LX, LG = ca.MX.sym("lam_x", n), ca.MX.sym("lam_g", g.shape[0])
        LBW, UBW = ca.MX.sym("lbw", n), ca.MX.sym("ubw", n)       # variable bounds, per call (a fixed speed)
        outs = lin(W, P)
        grad, gv, jac, fv = outs[:4]
        lbg, ubg = ca.DM(self._lbg), ca.DM(self._ubg)
        name = self.qp_solver
        if H is None:      # H = 2 J^T J, formed numerically at each call (symbolically it is huge)
            ones = ca.DM(lin.sparsity_out(4), 1.0)
            pattern = ca.mtimes(ones.T, ones) + ca.DM.eye(n)
            qp = self._rti_qp(name, pattern, lin.sparsity_out(2))
            H = 2 * ca.mtimes(outs[4].T, outs[4]) + 1e-8 * ca.DM.eye(n)
        else:
            qp = self._rti_qp(name, H, lin.sparsity_out(2))
        sol = qp(h=H, g=grad, a=jac, lba=lbg - gv, uba=ubg - gv, lbx=LBW - W, ubx=UBW - W, lam_x0=LX, lam_a0=LG)
        dw = sol["x"]
        g_lin = gv + ca.mtimes(jac, dw)
        infeasibility = ca.mmax(ca.vertcat(ca.fmax(lbg - g_lin, 0), ca.fmax(g_lin - ubg, 0)))
        step = ca.Function(f"rti_step_{name}", [W, P, LX, LG, LBW, UBW],
                           [W + dw, sol["lam_x"], sol["lam_a"], fv, infeasibility, ca.mmax(ca.fabs(dw))],
                           ["w", "p", "lam_x", "lam_g", "lbw", "ubw"],
                           ["w_next", "lam_x_next", "lam_g_next", "f", "infeasibility", "step"])
        self.rti_parts = {"lin": lin, "qp": qp, "H": H if isinstance(H, ca.DM) else None}
        """The step's two parts on their own (linearisation, QP), for ``tt-bench``'s breakdown of a step."""
        if self.settings.codegen and name == "qrqp":
            from nmpc_planner.codegen import compiled
            step, self.codegen_note = compiled(step)
        elif self.settings.codegen:
            self.codegen_note = "codegen: not for the hpipm QP (it links hpipm/blasfeo), using the CasADi virtual machine"
        return step

    @staticmethod
    def _rti_qp(name: str, H: ca.DM, a_sparsity: ca.Sparsity, iter_max: int | None = None) -> ca.Function:
        """qrqp (sparse active set: one factorisation per step when warm) or hpipm (Riccati interior
        point; the stage structure is detected from the order of variables and constraints).
        ``iter_max`` caps hpipm's iterations (``tt-bench-step`` times it so: its cost per iteration)."""
        if name == "hpipm":
            cap = {} if iter_max is None else {"iter_max": int(iter_max)}
            return ca.conic("rti_qp_hpipm", "hpipm", {"h": H.sparsity(), "a": a_sparsity},
                            {"error_on_fail": False, "hpipm": {"mode": "speed_abs", "warm_start": 1, **cap}})
        if name == "qpoases":
            return ca.conic("rti_qp_qpoases", "qpoases", {"h": H.sparsity(), "a": a_sparsity},
                            {"error_on_fail": False, "printLevel": "none", "sparse": False})
        if name == "daqp":
            return ca.conic("rti_qp_daqp", "daqp", {"h": H.sparsity(), "a": a_sparsity}, {"error_on_fail": False})
        return ca.conic("rti_qp_qrqp", "qrqp", {"h": H.sparsity(), "a": a_sparsity},
                        {"print_iter": False, "print_header": False, "error_on_fail": False, "max_iter": QRQP_MAX_ITER})

    def _solve_rti(self, w: np.ndarray, p: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray, t0: float,
                   lbw: np.ndarray, ubw: np.ndarray):
        """Up to ``rti_max_qps`` Gauss-Newton steps; the next is skipped once the step is below
        ``rti_tolerance`` or when it would not fit in ``max_cpu_time``. A failed first QP fails the
        solve; a failed later one leaves the iterate before it."""
        s = self.settings
        cost, qps, status, ok = float("nan"), 0, "rti:no_step", False
        while qps < s.rti_max_qps:
            out = self._rti(w, p, lam_x, lam_g, lbw, ubw)
            qps += 1
            w_next, infeasible, step = out[0], float(out[4][0]), float(out[5][0])
            if not (np.all(np.isfinite(w_next)) and infeasible <= RTI_QP_INFEASIBILITY and step < 1e3):
                if not ok:
                    status = f"rti:qp_failed ({self.qp_solver}, infeasibility {infeasible:.2g})"
                break
            w, lam_x, lam_g, cost, ok = w_next, out[1], out[2], float(out[3][0]), True
            status = f"rti:{'converged' if step < s.rti_tolerance else 'step'} ({self.qp_solver})"
            spent = time.perf_counter() - t0
            if step < s.rti_tolerance or spent * (qps + 1) / qps > s.max_cpu_time:
                break
        return w, lam_x, lam_g, cost, status, ok, qps

    # -- numeric ---------------------------------------------------------------------
    def pack_params(self, x0: np.ndarray, u_prev: np.ndarray, ref: np.ndarray, uref: np.ndarray,
                    obstacles: np.ndarray) -> np.ndarray:
        """Parameter vector. ``ref`` (N+1, 4), ``uref`` (N, 2), ``obstacles`` (K, 3) rows ``x, y, radius``
        or (K, 5) rows ``x, y, radius, vx, vy`` (see :mod:`tt_common.movers`)."""
        N = self.N
        obs = obstacle_slots(x0, obstacles, self.M, N * self.settings.dt, self.settings.moving_prediction)
        return np.concatenate([np.asarray(x0, float), np.asarray(u_prev, float),
                               np.asarray(ref, float).reshape(N + 1, NX).ravel(),   # column-major of (NX, N+1)
                               np.asarray(uref, float).reshape(N, NU).ravel(),
                               obs.ravel()])

    def initial_guess(self, x0: np.ndarray, ref: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Cold start: inputs held at ``u_prev``, states rolled out from ``x0``."""
        w0 = np.zeros(self._n_w)
        x = np.asarray(x0, float)
        xs = [x]
        for _ in range(self.N):
            x = np.asarray(self._F(x, u_prev)).ravel()
            xs.append(x)
        for (a, b) in self._idx["u"]:
            w0[a:b] = u_prev
        for k, (a, b) in enumerate(self._idx["x"]):
            w0[a:b] = np.concatenate([xs[k], u_prev])
        return w0

    def _gather_indices(self) -> None:
        """Index arrays that read the inputs, slacks and (multiple shooting) states out of the
        variables, and shift them a stage, in one numpy take each instead of a loop of slices."""
        n = self._w.shape[0]
        self._u_at = np.array([np.arange(a, b) for a, b in self._idx["u"]], dtype=int).reshape(-1, NU)
        self._s_at = np.concatenate([np.arange(a, b) for a, b in self._idx["s"]] or [np.zeros(0)]).astype(int)
        self._x_at = (np.array([np.arange(a, a + NX) for a, _ in self._idx["x"]], dtype=int)
                      if self.settings.shooting == "multiple" else None)
        shift = np.arange(n)
        for kind in ("x", "u", "s"):
            idx = self._idx[kind]
            for (a, b), (c, d) in zip(idx[:-1], idx[1:]):
                shift[a:b] = np.arange(c, d)
        self._shift_at = shift

    def reset(self) -> None:
        """Forget the warm start (e.g. after a mode change or a jump in the pose)."""
        self._warm = None

    @property
    def speed_allowed(self) -> float:
        """The largest planned speed [m/s]: ``speed_max``, or the :attr:`speed_cap` below it."""
        cap, top = self.speed_cap, self.settings.speed_max
        return top if cap is None else min(cap, top)

    def bounds(self, fixed_speed: float | None = None, no_retreat: int = 0,
               speed_now: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the variables; with ``fixed_speed`` [m/s] every planned speed is
        pinned to it (clipped to +-speed_max and the :attr:`speed_cap`), so only the steering is
        optimised. ``no_retreat`` +1 (-1): no planned speed below (above) zero, i.e. never against the
        mission's direction. A :attr:`speed_cap` bounds stage k's speed by the larger of the cap and
        ``|speed_now|`` less k + 1 steps of the acceleration limit (a cap below the speed driven is
        reached by braking at the limit, not by an infeasible problem)."""
        cap = self.speed_cap
        if fixed_speed is None and not no_retreat and cap is None:
            return self._lbw, self._ubw
        lbw, ubw = self._lbw.copy(), self._ubw.copy()
        if cap is not None and fixed_speed is None:
            for k, (a, _) in enumerate(self._idx["u"]):
                limit = capped_speed(self.settings, cap, speed_now, k)
                lbw[a], ubw[a] = max(lbw[a], -limit), min(ubw[a], limit)
        if fixed_speed is not None:
            v = float(np.clip(fixed_speed, -self.speed_allowed, self.speed_allowed))
            for a, _ in self._idx["u"]:        # u_k = (speed, steering)
                lbw[a] = ubw[a] = v
        elif no_retreat > 0:
            for a, _ in self._idx["u"]:
                lbw[a] = 0.0
        elif no_retreat < 0:
            for a, _ in self._idx["u"]:
                ubw[a] = 0.0
        return lbw, ubw

    def solve(self, x0: np.ndarray, u_prev: np.ndarray, ref: np.ndarray, uref: np.ndarray,
              obstacles: np.ndarray = np.zeros((0, 3)), fixed_speed: float | None = None,
              no_retreat: int = 0) -> SolveResult:
        """One solve from ``x0``; ``fixed_speed``: plan the steering for this speed, ``no_retreat``: never
        drive against this direction (see :meth:`bounds`)."""
        lbw, ubw = self.bounds(fixed_speed, no_retreat, float(u_prev[0]))
        if fixed_speed is not None:
            u_prev = np.array([lbw[self._idx["u"][0][0]], u_prev[1]])   # no speed change to limit
        p = self.pack_params(x0, u_prev, ref, uref, obstacles)
        if self._warm is None:
            w0 = self.initial_guess(x0, ref, u_prev)
            lam_x0 = np.zeros(self._n_w)
            lam_g0 = np.zeros(len(self._lbg))
        else:
            w0, lam_x0, lam_g0 = self._warm["w"], self._warm["lam_x"], self._warm["lam_g"]
            if self._idx["x"]:
                w0 = w0.copy()
                # a measured yaw wrapped to (-pi, pi] (a pose topic) against a plan that went on past
                # pi: move the plan by whole turns, or the first gap is 2 pi (fatal for an RTI step)
                turns = round((float(x0[2]) - w0[self._yaw_idx[0]]) / (2 * math.pi))
                if turns:
                    w0[self._yaw_idx] += 2 * math.pi * turns
                a, b = self._idx["x"][0]
                w0[a:b] = np.concatenate([x0, u_prev])
        t0 = time.perf_counter()
        if self._rti is not None:
            w, lam_x, lam_g, cost, status, ok, iterations = self._solve_rti(w0, p, lam_x0, lam_g0, t0, lbw, ubw)
            elapsed = time.perf_counter() - t0
        else:
            sol = self._solver(x0=w0, p=p, lbx=lbw, ubx=ubw, lbg=self._lbg, ubg=self._ubg,
                               lam_x0=lam_x0, lam_g0=lam_g0)
            elapsed = time.perf_counter() - t0
            stats = self._solver.stats()
            status = stats.get("return_status", "unknown")
            status = f"{self.settings.solver}:{status}" if isinstance(status, int) else str(status)
            ok = bool(stats.get("success", False))
            if status in ("Solved_To_Acceptable_Level",):
                ok = True
            if self.settings.solver == "sqp_rti" and status == "Maximum_Iterations_Exceeded":
                ok = True          # one QP per step is the scheme, not a failure
            w, cost, iterations = np.asarray(sol["x"]).ravel(), float(sol["f"]), int(stats.get("iter_count", -1))
            lam_x, lam_g = np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()
        if elapsed > self.settings.max_cpu_time:
            ok, status = False, f"late ({status})"
        u = w[self._u_at]
        x = w[self._x_at] if self._x_at is not None else np.asarray(self._traj(w, p)).T
        slack = float(np.max(w[self._s_at])) if len(self._s_at) else 0.0
        finite = np.all(np.isfinite(w))
        if ok and finite:
            self._warm = {"w": self._shift(w), "lam_x": lam_x, "lam_g": lam_g}
        elif self._rti is not None and self._warm is not None:
            # a failed QP: start the next one from the last good plan, shifted once more, rather than
            # from a cold roll-out (the QP's active set from scratch is what tends to fail again)
            self._warm["w"] = self._shift(self._warm["w"])
        else:
            self._warm = None
        return SolveResult(success=ok and finite, status=status, u=u, x=x, solve_time_s=elapsed,
                           iterations=iterations, cost=cost, max_slack=slack)

    def _shift(self, w: np.ndarray) -> np.ndarray:
        """Shift a solution ahead by one control period, repeating the last stage: one stage when the
        period is ``dt``, else the fraction ``period / dt`` of one, linearly interpolated."""
        shifted = w[self._shift_at]
        fraction = self.settings.period / self.settings.dt
        if fraction >= 1.0 - 1e-12:
            return shifted
        return w + fraction * (shifted - w)
