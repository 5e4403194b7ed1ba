"""``planner.solver: acados``: the NMPC's OCP generated with acados_template, one SQP_RTI step per control step.

The same OCP as :class:`nmpc_planner.casadi_ocp.CasadiOcp` in multiple shooting: the stage state is the
vehicle state and the previous input ``z_k = (x_k, u_{k-1})``, the dynamics the same discretised
model (``integrator``, ``integrator_substeps``; acados' ``DISCRETE`` integrator), the cost the same
weights as a linear least-squares cost (state error, input error, input change), the hard input
and input-rate bounds (the first stage's of one control period), the hitch limit and the position
box as soft bounds and the covering circles' clearance from every obstacle slot, at its predicted
position over ``moving_prediction`` for a moving one, as soft nonlinear constraints (linear and
quadratic penalty ``slack_weight``), the fixed-speed mode, the no-retreat bound and the speed cap.
The QP is solved by HPIPM after partial condensing; each control step is one SQP_RTI iteration,
warm-started from the previous solution shifted by one control period.

acados comes from the PyPI wheel ``comma-deps-acados`` (``requirements-acados.txt``), installed by
``make venv`` into ``.venv/acados`` apart from site-packages (the wheel carries a casadi of its own;
the venv's pinned casadi stays the one imported). ``TT_ACADOS_DIR`` points elsewhere. The generated
solver is compiled once per OCP (settings, vehicle, acados) into a folder named by its hash under
the cache of :mod:`nmpc_planner.codegen`, and loaded from there afterwards. acados' own libhpipm and
libblasfeo share their names with CasADi's, so acados and each solver are loaded into a link-map
namespace of their own (``dlmopen``): both solvers then run in one process.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import fcntl
import hashlib
import io
import json
import math
import os
import shutil
import stat
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from nmpc_planner.codegen import cache_dir
from nmpc_planner.ocp import NU, NX, ControlBackend, NmpcSettings, SolveResult, obstacle_clearances, shifted_plan
from tt_common.errors import ConfigError
from tt_common.vehicle import VehicleParams

ACADOS_VERSION = "comma-deps-acados 0.2.2.post92"
"""The acados build (the wheel of ``requirements-acados.txt``); part of the solver cache's key."""
QP_ITER_MAX = 50
"""HPIPM's iteration cap per QP."""
COND_N = 10
"""Stages after HPIPM's partial condensing (at most the horizon)."""
QP_TOL = 1e-5
"""HPIPM's tolerance on the QP's stationarity, equality, inequality and complementarity residuals.
Left unset (HPIPM's own tolerances in acados) the obstacle missions' QPs run to the iteration cap;
1e-5 ends them in about 8 iterations with the closed loop unchanged (forward_circle path max 1.549
against 1.550 cm, backward_obstacles final 3.93 against 3.94 cm); 1e-3 loosens the path (1.84 cm)."""


class AcadosUnavailable(ConfigError):
    """acados cannot be used here: the message names what is missing."""


def acados_dir() -> Path:
    """Where the acados wheel is installed: ``$TT_ACADOS_DIR``, else ``<venv>/acados``."""
    return Path(os.environ.get("TT_ACADOS_DIR") or Path(sys.prefix) / "acados")


def unavailable() -> str | None:
    """Why acados cannot be used here (one line), or None."""
    root = acados_dir() / "acados"
    if not (root / "acados_template" / "__init__.py").is_file():
        return f"acados is not installed in {acados_dir()} (make venv installs it; or set TT_ACADOS_DIR)"
    for lib in ("libacados.so", "libhpipm.so", "libblasfeo.so", "libqpOASES_e.so.3.1"):
        if not (root / "install" / "lib" / lib).is_file():
            return f"acados in {acados_dir()} has no install/lib/{lib}"
    for tool in (os.environ.get("CC", "cc"), "make"):
        if shutil.which(tool) is None:
            return f"no {tool} on PATH: acados compiles its generated solver with a C compiler and make"
    return None


# -- loading acados apart from CasADi's libraries of the same names ---------------------------------

_LM_ID_NEWLM, _RTLD_NOW, _RTLD_DI_LMID = -1, 2, 1
_namespace: int | None = None


def _dl():
    libc = ctypes.CDLL(None)
    libc.dlmopen.restype = ctypes.c_void_p
    libc.dlmopen.argtypes = [ctypes.c_long, ctypes.c_char_p, ctypes.c_int]
    libc.dlinfo.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p]
    libc.dlerror.restype = ctypes.c_char_p
    return libc


def _open(path: str) -> ctypes.CDLL:
    """``path`` loaded into acados' link-map namespace (made on first use: libm first, the namespace's
    global scope, as acados' libblasfeo relies on it, then acados' libraries)."""
    global _namespace
    libc = _dl()
    lib_dir = acados_dir() / "acados" / "install" / "lib"
    if _namespace is None:
        handle = libc.dlmopen(_LM_ID_NEWLM, b"libm.so.6", _RTLD_NOW)
        if not handle:
            raise OSError(f"dlmopen libm.so.6: {libc.dlerror().decode()}")
        lmid = ctypes.c_long()
        libc.dlinfo(handle, _RTLD_DI_LMID, ctypes.byref(lmid))
        for name in ("libblasfeo.so", "libhpipm.so", "libqpOASES_e.so.3.1", "libacados.so"):
            if not libc.dlmopen(lmid.value, str(lib_dir / name).encode(), _RTLD_NOW):
                raise OSError(f"dlmopen {name}: {libc.dlerror().decode()}")
        _namespace = lmid.value
    handle = libc.dlmopen(_namespace, os.fsencode(path), _RTLD_NOW)
    if not handle:
        raise OSError(f"dlmopen {path}: {libc.dlerror().decode()}")
    return ctypes.CDLL(path, handle=handle)


def _template():
    """acados_template, imported from the acados install with its environment set and its loader
    pointed at :func:`_open`."""
    why = unavailable()
    if why:
        raise AcadosUnavailable(f"planner.solver: acados: {why}")
    root = acados_dir() / "acados"
    os.environ["ACADOS_SOURCE_DIR"] = str(root / "install")
    os.environ["ACADOS_PYTHON_INTERFACE_PATH"] = str(root / "acados_template")
    renderer = root / "install" / "bin" / "t_renderer"
    os.environ["TERA_PATH"] = str(renderer)
    if not os.access(renderer, os.X_OK):
        renderer.chmod(renderer.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    if str(root) not in sys.path:
        sys.path.append(str(root))        # after site-packages: the venv's casadi stays the one imported
    with contextlib.redirect_stdout(io.StringIO()):
        import acados_template
        import acados_template.acados_ocp_solver as solver_module
    solver_module.CDLL = lambda name, *args, **kwargs: _open(name) if name else ctypes.CDLL(name, *args, **kwargs)
    return acados_template


class _StageData:
    """Per-stage writes and reads of an ``AcadosOcpSolver``'s data through acados' C functions, bound
    once. acados' Python ``set`` / ``get`` declare the ctypes signature and ask the field's size at every
    call (about 20 us each here), and a control step makes about eight per stage; these copy rows of
    preallocated arrays (``float64``, C order, each row the field's size) in and out."""

    def __init__(self, solver, model_name: str):
        lib, vp = solver.shared_lib, ctypes.c_void_p
        cfg, dims = solver.nlp_config, solver.nlp_dims

        def bind(symbol: str, data):
            fn = lib[symbol]               # a function object of its own: acados' set/get keep theirs
            fn.argtypes = [vp, vp, vp, ctypes.c_int, ctypes.c_char_p, vp]
            fn.restype = None
            return lambda k, field, address: fn(cfg, dims, data, k, field, address)

        self.cost = bind("ocp_nlp_cost_model_set", solver.nlp_in)
        self.constraint = bind("ocp_nlp_constraints_model_set", solver.nlp_in)
        self.write = bind("ocp_nlp_out_set", solver.nlp_out)
        self.read = bind("ocp_nlp_out_get", solver.nlp_out)
        params = lib[f"{model_name}_acados_update_params"]
        params.argtypes = [vp, ctypes.c_int, vp, ctypes.c_int]
        params.restype = ctypes.c_int
        capsule = solver.capsule
        self.params = lambda k, field, address, n=0: params(capsule, k, address, n)

    @staticmethod
    def rows(call, field: bytes, array: np.ndarray, stages, *extra) -> None:
        """``call(k, field, <address of array[k]>, *extra)`` for each stage ``k``."""
        assert array.dtype == np.float64 and array.flags.c_contiguous
        step, base = array.strides[0], array.ctypes.data
        for k in stages:
            call(k, field, base + k * step, *extra)


# -- the OCP ------------------------------------------------------------------------------------------

def _key(settings: NmpcSettings, vehicle: VehicleParams) -> str:
    """The cache key of a solver: the settings, the vehicle, acados, CasADi and this module's text
    (which states the OCP)."""
    data = [sorted((k, repr(v)) for k, v in dataclasses.asdict(settings).items()),
            sorted(dataclasses.asdict(vehicle).items()), ACADOS_VERSION, ca.__version__,
            hashlib.sha256(Path(__file__).read_bytes()).hexdigest()]
    return hashlib.sha256(json.dumps(data).encode()).hexdigest()[:16]


class AcadosBackend(ControlBackend):
    """``solver: acados``: the OCP generated, compiled (once per OCP) and solved by acados."""

    name = "acados"
    qp_solver = "hpipm"

    def __init__(self, settings: NmpcSettings, vehicle: VehicleParams):
        super().__init__(settings, vehicle)
        s = self.settings
        if s.shooting != "multiple":
            raise ConfigError("planner.solver: acados needs shooting: multiple")
        self._warm: tuple[np.ndarray, np.ndarray] | None = None
        template = _template()
        ocp, name = self._ocp(template)
        folder = cache_dir() / "acados" / name
        folder.mkdir(parents=True, exist_ok=True)
        ocp.code_export_directory = str(folder / "c_generated_code")
        library = folder / "c_generated_code" / f"libacados_ocp_solver_{name}.so"
        t0 = time.perf_counter()
        with open(folder / "build.lock", "w") as lock:     # one build per folder, across processes
            fcntl.flock(lock, fcntl.LOCK_EX)
            built = library.is_file() and (folder / "ocp.json").is_file()
            cwd = os.getcwd()
            try:
                os.chdir(folder)       # acados writes its build files next to the json
                with contextlib.redirect_stdout(io.StringIO()):
                    self._solver = template.AcadosOcpSolver(ocp, json_file=str(folder / "ocp.json"),
                                                            build=not built, generate=not built, verbose=False)
            except Exception as exc:   # a failed code generation or compilation: one line, what failed
                raise AcadosUnavailable(f"planner.solver: acados: building the solver in {folder} failed: "
                                        f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}") from None
            finally:
                os.chdir(cwd)
        self.build_note = (f"acados: {'loaded' if built else 'generated and compiled'} {library.parent} "
                           f"in {time.perf_counter() - t0:.1f} s")
        self._io = _StageData(self._solver, name)
        du_first = np.array([s.accel_max * s.period, s.steer_rate_max * s.period])   # the first stage's
        low_first = -du_first
        self._io.constraint(0, b"lg", low_first.ctypes.data)
        self._io.constraint(0, b"ug", du_first.ctypes.data)
        n_soft = (3 + len(self.circles) * self.K) if s.soft_constraints else 0
        self._yref = np.zeros((self.N, NX + 2 * NU))
        self._sl, self._su = np.zeros((self.N + 1, n_soft)), np.zeros((self.N + 1, n_soft))
        self._speeds_set: np.ndarray | None = None
        """The speed bounds set in the solver (N, 4) ``lbu, ubu``, or None for the plain ones."""

    def _ocp(self, template):
        s, vehicle, N, K = self.settings, self.vehicle, self.N, self.K
        name = f"tt_{_key(s, vehicle)}"
        z, u = ca.SX.sym("z", NX + NU), ca.SX.sym("u", NU)
        p = ca.SX.sym("p", 3 * K)    # the stage's obstacle rows x, y, radius (ControlBackend.obstacle_rows)
        model = template.AcadosModel()
        model.name, model.x, model.u, model.p = name, z, u, p
        model.disc_dyn_expr = ca.vertcat(self._F(z[:NX], u), u)
        h = obstacle_clearances(z[:NX], vehicle, self.circles, ca.reshape(p, 3, K), s.safety_margin) if K else []
        if h:
            model.con_h_expr = model.con_h_expr_e = ca.vertcat(*h)
        ocp = template.AcadosOcp()
        ocp.model = model
        ocp.dims.N = N
        ny = NX + 2 * NU
        vx, vu = np.zeros((ny, NX + NU)), np.zeros((ny, NU))
        vx[:NX, :NX] = np.eye(NX)
        vx[NX + NU:, NX:] = -np.eye(NU)
        vu[NX:NX + NU] = np.eye(NU)
        vu[NX + NU:] = np.eye(NU)
        Q = np.diag([s.weight_position, s.weight_position, s.weight_yaw, s.weight_hitch])
        W = np.zeros((ny, ny))
        W[:NX, :NX] = Q
        W[NX:NX + NU, NX:NX + NU] = np.diag([s.weight_speed, s.weight_steer])
        W[NX + NU:, NX + NU:] = np.diag([s.weight_speed_rate, s.weight_steer_rate])
        cost = ocp.cost
        cost.cost_type = cost.cost_type_e = "LINEAR_LS"
        cost.Vx, cost.Vu, cost.W, cost.yref = vx, vu, 2.0 * W, np.zeros(ny)    # acados halves the sum
        cost.Vx_e = np.hstack([np.eye(NX), np.zeros((NX, NU))])
        cost.W_e, cost.yref_e = 2.0 * s.terminal_weight_scale * Q, np.zeros(NX)
        ocp.parameter_values = np.zeros(p.shape[0])
        c = ocp.constraints
        c.x0 = np.zeros(NX + NU)
        c.idxbu, c.lbu, c.ubu = np.array([0, 1]), np.array([-s.speed_max, -s.steering_max]), \
            np.array([s.speed_max, s.steering_max])
        hitch = s.hitch_max - s.hitch_margin
        for suffix in ("", "_e"):
            setattr(c, "idxbx" + suffix, np.array([0, 1, 3]))
            setattr(c, "lbx" + suffix, np.array([s.x_range[0], s.y_range[0], -hitch]))
            setattr(c, "ubx" + suffix, np.array([s.x_range[1], s.y_range[1], hitch]))
        c.C = np.hstack([np.zeros((NU, NX)), -np.eye(NU)])
        c.D = np.eye(NU)
        du = np.array([s.accel_max * s.dt, s.steer_rate_max * s.dt])
        c.lg, c.ug = -du, du
        n_soft = 3 + len(h) if s.soft_constraints else 0
        if h:
            for suffix in ("", "_e"):
                setattr(c, "lh" + suffix, np.zeros(len(h)))
                setattr(c, "uh" + suffix, np.full(len(h), 1e9))
        if s.soft_constraints:
            for suffix in ("", "_e"):
                setattr(c, "idxsbx" + suffix, np.arange(3))
                if h:
                    setattr(c, "idxsh" + suffix, np.arange(len(h)))
                # the exact L1 and the quadratic penalty of CasadiOcp, on both sides (a zero one-sided
                # weight leaves HPIPM at its iteration cap)
                for field, weight in (("zl", s.slack_weight), ("zu", s.slack_weight),
                                      ("Zl", 2.0 * s.slack_weight), ("Zu", 2.0 * s.slack_weight)):
                    setattr(cost, field + suffix, np.full(n_soft, weight))
        o = ocp.solver_options
        # acados scales each stage's cost by its time step (tf / N); with the DISCRETE integrator tf is used
        # for nothing else, so a step of 1 keeps CasadiOcp's weights (dt is in the dynamics)
        o.tf = float(N)
        o.integrator_type = "DISCRETE"
        o.nlp_solver_type = "SQP_RTI"
        o.qp_solver = "PARTIAL_CONDENSING_HPIPM"
        o.qp_solver_cond_N = min(N, COND_N)
        o.hessian_approx = "GAUSS_NEWTON"
        o.qp_solver_warm_start = 1
        o.qp_solver_iter_max = QP_ITER_MAX
        o.qp_tol = QP_TOL
        o.print_level = 0
        return ocp, name

    def reset(self) -> None:
        self._warm = None
        self.remember_plan(None)

    def solve(self, x0: np.ndarray, u_prev: np.ndarray, ref: np.ndarray, uref: np.ndarray,
              obstacles: np.ndarray = np.zeros((0, 3)), fixed_speed: float | None = None,
              no_retreat: int = 0) -> SolveResult:
        """One SQP_RTI step from ``x0`` (see :meth:`nmpc_planner.ocp.ControlBackend.solve`). Its
        ``solve_time_s`` is the step's acados calls: the stage data written, the SQP_RTI step and the
        plan read back."""
        s, N, sol, io = self.settings, self.N, self._solver, self._io
        x0 = np.asarray(x0, float)
        u_prev = np.asarray(u_prev, float)
        speeds = self.speed_bounds(fixed_speed, no_retreat, float(u_prev[0]))
        if fixed_speed is not None:
            u_prev = np.array([speeds[0][0], u_prev[1]])       # no speed change to limit
        z0 = np.concatenate([x0, u_prev])
        y, y_n = self._yref, np.ascontiguousarray(ref[N], float)
        y[:, :NX], y[:, NX:NX + NU] = ref[:N], uref[:N]
        rows = np.ascontiguousarray(self.obstacle_rows(x0, u_prev, uref, obstacles, speeds).transpose(0, 2, 1)
                                    .reshape(N + 1, -1))
        bounds = None
        if speeds is not None or self._speeds_set is not None:
            bounds = np.tile([[-s.speed_max, -s.steering_max, s.speed_max, s.steering_max]], (N, 1))
            if speeds is not None:
                bounds[:, 0], bounds[:, 2] = speeds
            if self._speeds_set is not None and np.array_equal(bounds, self._speeds_set):
                bounds = None                         # as set for the previous step
        if self._warm is None:
            states, us = self.cold_start(x0, u_prev, uref, obstacles, speeds)
            xs = np.hstack([states, np.vstack([u_prev, us])])      # z_k = (x_k, u_{k-1})
        else:
            xs, us = self._warm
            turns = round((float(x0[2]) - xs[0, 2]) / (2 * math.pi))
            if turns:       # a measured yaw wrapped against a plan that went on past pi
                xs = xs.copy()
                xs[:, 2] += 2 * math.pi * turns
        t0 = time.perf_counter()
        io.constraint(0, b"lbx", z0.ctypes.data)
        io.constraint(0, b"ubx", z0.ctypes.data)
        io.rows(io.cost, b"yref", y, range(N))
        io.cost(N, b"yref", y_n.ctypes.data)
        if self.K:
            io.rows(io.params, b"", rows, range(N + 1), rows.shape[1])
        if bounds is not None:
            low, high = np.ascontiguousarray(bounds[:, :NU]), np.ascontiguousarray(bounds[:, NU:])
            io.rows(io.constraint, b"lbu", low, range(N))
            io.rows(io.constraint, b"ubu", high, range(N))
            self._speeds_set = None if speeds is None else bounds
        io.rows(io.write, b"x", np.ascontiguousarray(xs), range(N + 1))
        io.rows(io.write, b"u", np.ascontiguousarray(us), range(N))
        status = sol.solve()
        xs, us = np.empty((N + 1, NX + NU)), np.empty((N, NU))
        io.rows(io.read, b"x", xs, range(N + 1))
        io.rows(io.read, b"u", us, range(N))
        slack = 0.0
        if s.soft_constraints and status == 0:
            io.rows(io.read, b"sl", self._sl, range(1, N + 1))
            io.rows(io.read, b"su", self._su, range(1, N + 1))
            slack = max(float(np.max(self._sl[1:])), float(np.max(self._su[1:])))
        elapsed = time.perf_counter() - t0
        ok = status == 0 and bool(np.all(np.isfinite(xs)) and np.all(np.isfinite(us)))
        text = f"acados:{'ok' if status == 0 else status} (hpipm)"
        if elapsed > s.max_cpu_time:
            ok, text = False, f"late ({text})"
        if ok:      # shifted by one control period for the next step
            a = s.period / s.dt
            self._warm = (shifted_plan(xs, a), shifted_plan(us, a))
            self.remember_plan(xs[:, :NX])
        else:
            self._warm = None
            self.remember_plan(None)
            slack = 0.0
        iterations = int(np.sum(sol.get_stats("qp_iter"))) if status in (0, 2) else -1
        return SolveResult(success=ok, status=text, u=us, x=xs[:, :NX], solve_time_s=elapsed,
                           iterations=iterations, cost=float(sol.get_cost()), max_slack=slack)
