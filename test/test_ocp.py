"""Solved OCPs satisfy their constraints; the transcriptions agree."""

import dataclasses
import math
import shutil

import numpy as np
import pytest

from conftest import SCENARIOS
from evaluation.closed_loop import vehicle_clearance
from nmpc_planner.model import discretize, rates_casadi
from nmpc_planner.backend import make_solver
from nmpc_planner.ocp import NmpcSettings
from nmpc_planner.rti import BufferedFunction
from tt_common.vehicle import VehicleParams

VEH = VehicleParams()


def solve(settings, x0, goal, obstacles=np.zeros((0, 3)), u_prev=np.zeros(2)):
    # these tests check what a solve finds, not how fast: a cold IPOPT solve on a busy machine took
    # 1.1 s, past the default 1 s budget, and came back 'late'
    settings = dataclasses.replace(settings, max_cpu_time=30.0)
    solver = make_solver(settings, VEH)
    N = settings.horizon
    return solver, solver.solve(np.asarray(x0, float), u_prev, np.tile(goal, (N + 1, 1)), np.zeros((N, 2)), obstacles)


def check_constraints(s, res, x0, u_prev, obstacles):
    F = discretize(rates_casadi(VEH), s.dt, s.integrator, s.integrator_substeps)
    assert res.success, res.status
    assert np.all(np.abs(res.u[:, 0]) <= s.speed_max + 1e-6)
    assert np.all(np.abs(res.u[:, 1]) <= s.steering_max + 1e-6)
    du = np.diff(np.vstack([u_prev, res.u]), axis=0)
    assert np.all(np.abs(du[:, 0]) <= s.accel_max * s.dt + 1e-6)
    assert np.all(np.abs(du[:, 1]) <= s.steer_rate_max * s.dt + 1e-6)
    assert np.all(np.abs(res.x[:, 3]) <= s.hitch_max + 1e-5)
    # the predicted states obey the discrete dynamics from x0
    assert np.allclose(res.x[0], x0, atol=1e-8)
    for k in range(s.horizon):
        assert np.allclose(res.x[k + 1], np.asarray(F(res.x[k], res.u[k])).ravel(), atol=1e-6)
    # body circles keep the margin => the true rectangles are clear of every obstacle
    if len(obstacles):
        clear = min(vehicle_clearance(VEH, x, obstacles) for x in res.x)
        assert clear > 0.0


@pytest.mark.parametrize("shooting", ["multiple", "single"])
def test_obstacle_ocp_satisfies_constraints(shooting):
    s = NmpcSettings(horizon=30, shooting=shooting, max_obstacles=2)
    # just ahead of the tractor front (which starts 5.9 m ahead of x0): the vehicle must swerve
    obstacles = np.array([[7.2, 0.6, 0.8], [8.0, -3.0, 0.5]])
    x0 = np.array([0.0, 0.0, 0.0, 0.2])
    _, res = solve(s, x0, [12.0, 0.0, 0.0, 0.0], obstacles)
    check_constraints(s, res, x0, np.zeros(2), obstacles)
    assert min(vehicle_clearance(VEH, x, obstacles) for x in res.x) < 0.6  # the constraint was active


@pytest.mark.parametrize("solver", ["fatrop"])   # sqp (no globalization) does not converge from this cold start
def test_other_backends_solve_the_same_ocp_within_its_constraints(solver):
    obstacles = np.array([[7.2, 0.6, 0.8], [8.0, -3.0, 0.5]])
    x0 = np.array([0.0, 0.0, 0.0, 0.2])
    goal = [12.0, 0.0, 0.0, 0.0]
    s = NmpcSettings(horizon=30, solver=solver, max_obstacles=2)
    _, res = solve(s, x0, goal, obstacles)
    check_constraints(s, res, x0, np.zeros(2), obstacles)
    _, ref = solve(NmpcSettings(horizon=30, max_obstacles=2), x0, goal, obstacles)
    assert res.cost == pytest.approx(ref.cost, rel=1e-3)     # the same optimum as IPOPT's


def test_real_time_iteration_follows_the_backward_circle():
    from conftest import SCENARIOS
    from evaluation.closed_loop import run_closed_loop
    from evaluation.scenario import load_scenario
    sc = load_scenario(SCENARIOS / "backward_circle.yaml")
    sc.settings.solver = "sqp_rti"
    metrics, _ = run_closed_loop(sc)
    assert metrics["success"] and metrics["path_max_error_m"] <= 0.05 and metrics["solver_failures"] == 0


@pytest.mark.parametrize("shooting, qp", [("multiple", "hpipm"), ("single", "qpoases")])
def test_gauss_newton_rti_iterated_reaches_the_ipopt_optimum(shooting, qp):
    """Iterated to convergence from a cold start, the RTI lands on IPOPT's optimum of the same
    transcription and within the constraints: it solves the same OCP, not an approximation of it.
    Single shooting's Gauss-Newton Hessian comes from residuals that reproduce the cost exactly."""
    import casadi as ca
    obstacles = np.array([[7.2, 0.6, 0.8], [8.0, -3.0, 0.5]])
    x0 = np.array([0.0, 0.0, 0.0, 0.2])
    goal = [12.0, 0.0, 0.0, 0.0]
    s = NmpcSettings(horizon=30, shooting=shooting, solver="rti", max_obstacles=2, rti_max_qps=100,
                     rti_tolerance=1e-8, max_cpu_time=30.0)
    solver, res = solve(s, x0, goal, obstacles)
    assert solver.qp_solver == qp and res.iterations > 1
    check_constraints(s, res, x0, np.zeros(2), obstacles)
    _, ref = solve(NmpcSettings(horizon=30, shooting=shooting, max_obstacles=2), x0, goal, obstacles)
    assert res.cost == pytest.approx(ref.cost, rel=1e-4)
    # cost = |residuals|^2 + the linear slack term, at any point
    rng = np.random.default_rng(0)
    packed = solver.pack_params(x0, np.zeros(2), np.tile(goal, (31, 1)), np.zeros((30, 2)), obstacles)
    check = ca.Function("c", [solver._w, solver._params],
                        [ca.sumsqr(solver._resid) + solver._lin_cost, solver._cost])
    for _ in range(3):
        a, b = (float(v) for v in check(rng.normal(0.0, 0.3, solver._w.shape[0]), packed))
        assert a == pytest.approx(b, rel=1e-12)


@pytest.mark.parametrize("name", ["backward_circle", "forward_obstacles"])
def test_gauss_newton_rti_closed_loop(name):
    """``rti`` with its automatic QP choice (hpipm) completes a paper mission without a failed solve, as accurately as IPOPT does (README: 1.4 cm, 4.5 cm)."""
    from conftest import SCENARIOS
    from evaluation.closed_loop import run_closed_loop
    from evaluation.scenario import load_scenario
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    sc.settings.solver = "rti"
    metrics, _ = run_closed_loop(sc)
    assert metrics["success"] and metrics["solver_failures"] == 0
    if metrics["path_max_error_m"] is not None:
        assert metrics["path_max_error_m"] <= 0.025
    else:
        assert metrics["final_position_error_m"] <= 0.05 and metrics["collisions"] == 0


def test_the_buffered_rti_step_returns_what_a_plain_call_returns():
    import casadi as ca
    settings = NmpcSettings(solver="rti", horizon=20, max_obstacles=2)
    solver = make_solver(settings, VehicleParams.load())
    x0 = np.array([0.0, 0.0, 0.0, 0.1])
    ref = np.column_stack([np.linspace(0.0, 4.0, 21), np.zeros((21, 3))])
    p = solver.pack_params(x0, np.zeros(2), ref, np.tile([1.0, 0.0], (20, 1)), np.array([[2.0, 1.5, 0.4]]))
    w = solver.initial_guess(x0, np.zeros(2), np.tile([1.0, 0.0], (20, 1)), np.array([[2.0, 1.5, 0.4]]))
    n, ng = len(w), len(solver._lbg)
    lbw, ubw = np.asarray(solver._lbw, float), np.asarray(solver._ubw, float)
    args = (w, p, np.zeros(n), np.zeros(ng), lbw, ubw)
    buffered = solver._step
    plain = [np.asarray(v).ravel() for v in buffered.fn(*args)]
    first = buffered(*args)
    assert all(np.array_equal(a, b) for a, b in zip(plain, first))
    again = buffered(*(a.copy() for a in args))                      # results are copies, not the buffer
    assert all(np.array_equal(a, b) for a, b in zip(first, again)) and first[0] is not again[0]
    x = ca.SX.sym("x", 2)
    sparse = BufferedFunction(ca.Function("f", [x], [ca.vertcat(2 * x[0], ca.SX(1, 1))]))   # a structural zero
    assert sparse._eval is None and np.array_equal(sparse(np.array([1.0, 2.0]))[0], [2.0, 0.0])


@pytest.mark.parametrize("qp", ["qrqp", "hpipm"])
def test_rti_takes_a_measured_yaw_wrapped_past_pi(qp):
    """A pose topic wraps yaw to (-pi, pi]; the warm start may sit a whole turn away. The solver
    moves its warm start by whole turns (an RTI step across a 2 pi gap fails)."""
    s = NmpcSettings(horizon=20, solver="rti", rti_qp=qp)
    N = s.horizon
    solver = make_solver(s, VEH)

    def ref_from(x0):      # straight ahead along the trailer's heading, 0.2 m per stage
        k = np.arange(N + 1)[:, None]
        return np.hstack([x0[:2] + 0.2 * k * np.array([math.cos(x0[2]), math.sin(x0[2])]),
                          np.full((N + 1, 1), x0[2]), np.zeros((N + 1, 1))])

    x0 = np.array([0.0, 0.0, math.pi - 0.01, 0.0])
    u = np.array([0.2, 0.0])
    first = solver.solve(x0, u, ref_from(x0), np.tile(u, (N, 1)))
    assert first.success, first.status
    x1 = first.x[1].copy()
    x1[2] += 0.03 - 2 * math.pi             # the same pose, a little off, its yaw a turn lower
    assert x1[2] < -math.pi + 0.05
    second = solver.solve(x1, first.u[0], ref_from(x1), np.tile(u, (N, 1)))
    assert second.success, second.status
    assert np.all(np.abs(second.x[:, 2] - x1[2]) < 0.1)      # the plan around the measured yaw
    assert second.iterations == 1 and "converged" in second.status   # no 2 pi step to take


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (the fallback is tested below)")
def test_codegen_compiles_once_and_matches_the_virtual_machine(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    x0 = np.array([0.0, 0.0, 0.0, 0.1])
    goal = [3.0, 0.3, 0.0, 0.0]
    base = dict(horizon=10, solver="rti", rti_qp="qrqp")
    _, plain = solve(NmpcSettings(**base), x0, goal)
    solver, compiled = solve(NmpcSettings(**base, codegen=True), x0, goal)
    assert solver.codegen_note.startswith("codegen: compiled"), solver.codegen_note
    assert len(list((tmp_path / "tractor_trailer_nmpc").glob("*.so"))) == 1
    assert np.allclose(compiled.u, plain.u, atol=1e-9) and compiled.success
    again, _ = solve(NmpcSettings(**base, codegen=True), x0, goal)
    assert again.codegen_note.startswith("codegen: loaded")      # the cache, no second compile


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_a_compiled_call_that_fails_gives_nan_not_the_last_results(tmp_path, monkeypatch):
    """Compiled code reports a failure by its return code, not an exception: the buffered call then
    gives NaN (which the rti step counts as a failed QP) rather than what the buffer held before."""
    import casadi as ca
    from nmpc_planner.codegen import compiled
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    x = ca.MX.sym("x", 2)
    fn, note = compiled(ca.Function("f_positive", [x], [2 * x.attachAssert(x[0] > 0, "x[0] must be positive")]))
    assert note.startswith("codegen: compiled"), note
    call = BufferedFunction(fn)
    assert call._eval is not None
    assert np.array_equal(call(np.array([1.0, 2.0]))[0], [2.0, 4.0])
    assert np.all(np.isnan(call(np.array([-1.0, 2.0]))[0]))
    assert np.array_equal(call(np.array([3.0, 1.0]))[0], [6.0, 2.0])


def test_codegen_without_a_compiler_falls_back(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    solver, res = solve(NmpcSettings(horizon=10, solver="rti", rti_qp="qrqp", codegen=True),
                        np.array([0.0, 0.0, 0.0, 0.1]), [3.0, 0.3, 0.0, 0.0])
    assert "no C compiler" in solver.codegen_note and res.success
    assert not (tmp_path / "tractor_trailer_nmpc").exists()


def test_reverse_ocp_keeps_hitch_bound():
    s = NmpcSettings(horizon=40, hitch_max=0.3, soft_constraints=False)
    x0 = np.array([0.0, 0.0, 0.0, 0.25])
    _, res = solve(s, x0, [-5.0, 2.0, 0.0, 0.0])
    check_constraints(s, res, x0, np.zeros(2), np.zeros((0, 3)))
    assert np.all(res.u[:, 0] <= 1e-6) and res.x[-1, 0] < -0.5  # reverses


def test_single_and_multiple_shooting_agree():
    x0 = np.array([0.0, 0.0, 0.0, 0.0])
    goal = [1.5, 0.5, 0.0, 0.0]
    _, a = solve(NmpcSettings(horizon=25, shooting="multiple"), x0, goal)
    _, b = solve(NmpcSettings(horizon=25, shooting="single"), x0, goal)
    assert a.success and b.success
    assert np.allclose(a.u, b.u, atol=1e-3)
    assert a.cost == pytest.approx(b.cost, rel=1e-4)


def test_terminal_equality_constraint_is_met():
    s = NmpcSettings(horizon=40, terminal_constraint="equality")
    x0 = np.zeros(4)
    goal = np.array([1.2, 0.0, 0.0, 0.0])
    _, res = solve(s, x0, goal)
    assert res.success
    assert np.allclose(res.x[-1], goal, atol=1e-5)


def test_warm_start_cuts_iterations():
    s = NmpcSettings(horizon=40)
    solver, first = solve(s, np.zeros(4), [4.0, 1.0, 0.0, 0.0])
    second = solver.solve(first.x[1], first.u[0], np.tile([4.0, 1.0, 0.0, 0.0], (41, 1)), np.zeros((40, 2)))
    assert second.success and second.iterations < first.iterations


def test_settings_validate_rejects_nonsense():
    from tt_common.errors import ConfigError
    for kw in ({"horizon": 1}, {"dt": 0.0}, {"solver": "nope"}, {"steering_max": 2.0},
               {"lookahead_distance": 0.5}, {"solver": "fatrop", "shooting": "single"},
               {"rti_qp": "hpipm", "solver": "rti", "shooting": "single"}, {"rti_qp": "osqp"}, {"rti_max_qps": 0},
               {"rti_tolerance": -1.0}, {"codegen": "yes"}):
        with pytest.raises(ConfigError, match=f"planner.{next(iter(kw))}"):
            NmpcSettings(**kw).validate()


def test_the_step_breakdown_times_nested_parts_of_the_same_steps():
    """``tt-bench-step``'s breakdown (its numbers are timings, never asserted): every part is measured
    on the same steps, so the nested ones never exceed their whole, and each step made a QP."""
    from evaluation.solver_bench import breakdown_table, step_breakdown
    row = step_breakdown("forward_circle", steps=20)
    assert row["qp"] == "hpipm" and row["horizon"] == 60 and row["qps_per_step"] >= 1.0
    for stat in (0, 1):        # median, p95 of per-step values that are nested step by step
        assert row["step"][stat] >= row["solve"][stat] >= row["calls"][stat] > 0.0
        assert row["solve"][stat] >= row["pack"][stat] > 0.0
        assert row["plain"][stat] > 0.0 and row["lin"][stat] > 0.0 and row["qp_time"][stat] > 0.0
    assert row["qp_iterations"] > 3
    # the QP timed again with hpipm's iterations capped ran no more than its cap
    assert row["qp_cap_iterations"] == {1: 1, 3: 3}
    assert row["qp_cap1"][0] > 0.0 and row["qp_cap3"][0] > 0.0 and "qp_fixed" in row and "qp_per_iteration" in row
    assert "| forward_circle | 60 / 0 / hpipm |" in breakdown_table([row])


def test_the_scaling_bench_fields_and_growth_rates():
    """``tt-bench-scaling``'s obstacle fields and its growth estimate (its timings are never asserted)."""
    from evaluation.scaling_bench import field, growth, slope
    from evaluation.scenario import load_scenario
    sc = load_scenario(SCENARIOS / "forward_obstacles.yaml")
    rows = field(40)
    assert len(rows) == 40 and np.array_equal(rows[:len(sc.obstacles)], sc.obstacles)
    a, b = sc.start[:2], sc.goal.state[:2]
    for x, y, r in rows[len(sc.obstacles):]:
        t = np.clip(np.dot([x, y] - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        assert np.hypot(*([x, y] - (a + t * (b - a)))) >= 4.0 + r     # off the mission's line
    assert np.array_equal(field(40), rows)                              # seeded
    quadratic = [{"x": k, "median_ms": 0.1 * k ** 2} for k in (0, 5, 10, 20, 40)]
    assert slope(quadratic) == pytest.approx(2.0) and growth(2.0) == "about quadratic"
    # the obstacle sweep's slope is taken over K >= 5: a K = 0 point off the line does not move it
    assert slope([{"x": 1, "median_ms": 50.0}] + quadratic[1:], low=5) == pytest.approx(2.0)
    assert growth(slope([{"x": k, "median_ms": 3.0 * k} for k in (5, 10, 20)])) == "about linear"


def test_the_scaling_bench_tiles_the_map_and_tabulates_each_sweep():
    from evaluation.scaling_bench import table, tiled
    xyz = np.array([[0.0, 0.0, 0.0], [4.0, 2.0, 1.0]])
    four = tiled(xyz, 2, gap=10.0)
    assert len(four) == 8 and np.array_equal(four[:2], xyz)
    assert {tuple(p) for p in four[:, :2] - np.tile(xyz[:, :2], (4, 1))} == {(0, 0), (0, 12), (14, 0), (14, 12)}
    sweep = {"title": "horizon N", "unit": "ms", "curves": {
        "a": [{"x": 20, "median_ms": 1.0}, {"x": 40, "median_ms": 2.0}], "b": [{"x": 40, "median_ms": 4.0}]}}
    rows = table(sweep).splitlines()
    assert rows[0].startswith("| horizon N (cells: ms) | 20 | 40 |")
    assert rows[2] == "| a | 1.00 | 2.00 | 1.00 | about linear |" and rows[3] == "| b | - | 4.00 | - | - |"


BACKEND_CLASSES = [("ipopt", "multiple", "IpoptBackend"), ("ipopt", "single", "IpoptBackend"),
                   ("fatrop", "multiple", "FatropBackend"), ("sqp", "multiple", "SqpBackend"),
                   ("sqp_rti", "multiple", "SqpRtiBackend"), ("rti", "multiple", "RtiMultipleShooting"),
                   ("rti", "single", "RtiSingleShooting"), ("acados", "multiple", "AcadosBackend")]


def _short_drive(solver: str, shooting: str, steps: int = 25):
    """``steps`` control steps of forward_circle from its start, the planner on the backend that
    ``make_solver`` builds: (the backend, every solve's success, the states driven)."""
    from evaluation.scenario import load_scenario
    from nmpc_planner.model import make_plant
    from nmpc_planner.planner import LocalPlanner
    sc = load_scenario(SCENARIOS / "forward_circle.yaml")
    settings = dataclasses.replace(sc.settings, solver=solver, shooting=shooting, max_cpu_time=30.0)
    backend = make_solver(settings, sc.vehicle)
    planner = LocalPlanner(sc.vehicle, settings, sc.mission, sc.start, backend)
    plant = make_plant(sc.vehicle, settings.dt)
    x, ok, states = sc.start.copy(), [], []
    for _ in range(steps):
        out = planner.step(x)
        ok.append(out.result.success)
        x = plant(x, out.u)
        states.append(x)
    return backend, ok, np.array(states)


@pytest.mark.parametrize("solver, shooting, cls", BACKEND_CLASSES)
def test_every_backend_drives_a_short_mission_through_the_one_interface(solver, shooting, cls):
    """make_solver picks one class per backend, each a ControlBackend; the planner drives 5 s of the
    paper's forward circle on each with every solve a success, to within 2 cm of where IPOPT (same
    transcription) drives it: the same OCP behind the one interface."""
    from nmpc_planner.ocp import ControlBackend
    if solver == "acados":
        from nmpc_planner.acados_backend import unavailable
        if unavailable():
            pytest.skip(unavailable())
    backend, ok, states = _short_drive(solver, shooting)
    assert isinstance(backend, ControlBackend) and type(backend).__name__ == cls and backend.name == solver
    assert all(ok), ok
    _, _, reference = _short_drive("ipopt", shooting)
    assert np.max(np.hypot(*(states[:, :2] - reference[:, :2]).T)) < 0.02


def test_stage_positions_keep_each_stages_nearest_slots_at_the_stages_time():
    """Each stage's obstacle rows are the slots where they are at the stage's time (a moving one at its
    velocity, parked far away after its time); with ``per_stage`` K the K nearest the stage's body
    circles, in slot order; K >= slots keeps every slot."""
    from nmpc_planner.ocp import FAR_AWAY, body_circle_centres, circle_list, obstacle_slots, stage_positions
    vehicle = VehicleParams.load()
    circles = circle_list(vehicle, 2, 3)
    # the trailer axle drives along y = 0 at 1 m per stage; the obstacles: one ahead on the line, one
    # far to the side, one beside the start, one crossing (vx 0) for 1 s
    states = np.column_stack([np.arange(11.0), np.zeros((11, 3))])
    obstacles = np.array([[8.0, 0.0, 0.5, 0.0, 0.0], [5.0, 30.0, 0.5, 0.0, 0.0],
                          [1.0, 2.0, 0.5, 0.0, 0.0], [4.0, -3.0, 0.5, 0.0, 2.0]])
    slots = obstacle_slots(states[0], obstacles, 4, 2.0, 1.0)
    every = stage_positions(slots, states, 0, 0.2, vehicle, circles)
    assert every.shape == (11, 3, 4)
    assert np.array_equal(stage_positions(slots, states, 4, 0.2, vehicle, circles), every)
    order = list(map(tuple, slots[:, :2]))
    crossing = order.index((4.0, -3.0))
    assert every[3, 1, crossing] == pytest.approx(-3.0 + 0.6 * 2.0)        # at 0.6 s, 2 m/s
    assert every[6, 0, crossing] == pytest.approx(4.0 + FAR_AWAY)           # after its 1 s
    two = stage_positions(slots, states, 2, 0.2, vehicle, circles)
    assert two.shape == (11, 3, 2)
    for k in range(11):
        x = states[k][:, None]
        gaps = [min(np.hypot(cx - every[k, 0, j], cy - every[k, 1, j]) - r - every[k, 2, j]
                    for cx, cy, r in body_circle_centres(x, vehicle, circles, lib=np)).item() for j in range(4)]
        keep = sorted(np.argsort(gaps, kind="stable")[:2])
        assert np.array_equal(two[k], every[k][:, keep])
    far = order.index((5.0, 30.0))
    assert not np.any(np.isclose(two[:, 1, :], every[0, 1, far]))           # the far one is never kept


def test_stage_obstacles_must_fit_in_the_slots():
    from tt_common.errors import ConfigError
    with pytest.raises(ConfigError, match="planner.stage_obstacles: must be at most max_obstacles = 3"):
        NmpcSettings(max_obstacles=3, stage_obstacles=4).validate()


@pytest.mark.parametrize("solver", ["rti", "acados"])
def test_fewer_obstacle_rows_per_stage_drive_the_obstacle_mission_as_every_row_does(solver):
    """``stage_obstacles: 2`` (each stage against its two nearest of five slots): the forward obstacle
    mission succeeds without a failed solve or a collision, within 1 cm of the final error and the
    clearance of the mission with every slot on every stage."""
    from conftest import SCENARIOS
    from evaluation.closed_loop import run_closed_loop
    from evaluation.scenario import load_scenario
    if solver == "acados":
        from nmpc_planner.acados_backend import unavailable
        if unavailable():
            pytest.skip(unavailable())
    runs = {}
    for k in (0, 2):
        sc = load_scenario(SCENARIOS / "forward_obstacles.yaml")
        sc.settings.solver, sc.settings.stage_obstacles = solver, k
        runs[k], _ = run_closed_loop(sc)
        assert runs[k]["success"] and runs[k]["solver_failures"] == 0 and runs[k]["collisions"] == 0
    assert abs(runs[2]["final_position_error_m"] - runs[0]["final_position_error_m"]) < 0.01
    assert abs(runs[2]["min_clearance_m"] - runs[0]["min_clearance_m"]) < 0.01
