"""``planner.solver: acados`` (nmpc_planner/acados_backend.py): installed by make venv beside the
pinned casadi, the same closed loop as IPOPT on a paper circle, the same planner interface."""

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evaluation.closed_loop import run_closed_loop
from evaluation.scenario import load_scenario
from nmpc_planner.acados_backend import AcadosUnavailable, unavailable
from nmpc_planner.backend import make_solver

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"
WHY = unavailable()
needs_acados = pytest.mark.skipif(WHY is not None, reason=f"acados cannot be used here: {WHY}")


def _pinned_casadi() -> str:
    line = next(line for line in (ROOT / "requirements.txt").read_text().splitlines() if line.startswith("casadi=="))
    return line.split("==", 1)[1].split()[0]


@needs_acados
def test_acados_beside_the_venv_keeps_the_pinned_casadi_the_one_imported():
    """The acados wheel carries a casadi of its own; installed apart from site-packages, the venv's
    pinned casadi is the one imported, also after an acados solver was built and loaded."""
    code = ("import casadi, dataclasses; from evaluation.scenario import load_scenario; "
            "from nmpc_planner.backend import make_solver; "
            f"sc = load_scenario({str(SCENARIOS / 'forward_circle.yaml')!r}); "
            "make_solver(dataclasses.replace(sc.settings, solver='acados'), sc.vehicle); "
            "import casadi as again; print(again.__version__, again.__file__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    version, path = out.stdout.split()[-2:]
    assert version == _pinned_casadi(), out.stdout
    assert "site-packages" in path and "acados" not in path, path


@needs_acados
def test_acados_iterated_to_convergence_reaches_ipopts_optimum():
    """The same OCP: from 0.3 m off the paper circle, SQP iterations of the acados solver end at the
    optimum IPOPT finds for the CasADi transcription (cost and inputs)."""
    from nmpc_planner.planner import LocalPlanner
    sc = load_scenario(SCENARIOS / "forward_circle.yaml")
    x = sc.start + np.array([0.0, 0.3, 0.0, 0.0])
    u_prev = np.array([0.2, 0.0])
    solved = {}
    for solver in ("ipopt", "acados"):
        settings = dataclasses.replace(sc.settings, solver=solver, max_cpu_time=100.0)
        planner = LocalPlanner(sc.vehicle, settings, sc.mission, sc.start)
        ref, uref = planner.reference(x)
        result = planner.solver.solve(x, u_prev, ref, uref)
        assert result.success, result.status
        if solver == "acados":
            acados = planner.solver._solver
            for _ in range(30):
                assert acados.solve() == 0
            result = dataclasses.replace(result, cost=acados.get_cost(),
                                         u=np.array([acados.get(k, "u") for k in range(planner.solver.N)]))
        solved[solver] = result
    assert solved["acados"].cost == pytest.approx(solved["ipopt"].cost, rel=1e-3)   # IPOPT: to its tolerances
    np.testing.assert_allclose(solved["acados"].u, solved["ipopt"].u, atol=2e-3)


@needs_acados
def test_acados_tracks_the_paper_circle_within_half_a_centimetre_of_ipopt():
    """forward_circle: the acados backend's closed loop against IPOPT's (the paper's solver), path
    max and final error within 0.5 cm; rti (CasADi's hpipm) in the same process afterwards still
    solves (acados' libhpipm is kept apart from CasADi's)."""
    sc = load_scenario(SCENARIOS / "forward_circle.yaml")
    runs = {}
    for solver in ("acados", "ipopt", "rti"):
        settings = dataclasses.replace(sc.settings, solver=solver)
        runs[solver], _ = run_closed_loop(dataclasses.replace(sc, settings=settings))
        assert runs[solver]["success"], (solver, runs[solver]["outcome"])
    a, i = runs["acados"], runs["ipopt"]
    assert abs(a["path_max_error_m"] - i["path_max_error_m"]) <= 0.005, (a["path_max_error_m"], i["path_max_error_m"])
    assert abs(a["final_position_error_m"] - i["final_position_error_m"]) <= 0.005
    assert a["solver_failures"] == 0


@needs_acados
def test_acados_keeps_the_obstacles_the_fixed_speed_and_the_hitch_limit():
    """forward_obstacles with acados: reached without a collision, the hitch within its limit; steering
    only at a fixed speed every planned speed is that speed."""
    sc = load_scenario(SCENARIOS / "forward_obstacles.yaml")
    sc = dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, solver="acados"))
    metrics, _ = run_closed_loop(sc)
    assert metrics["success"] and metrics["collisions"] == 0, metrics["outcome"]
    assert metrics["max_abs_hitch_rad"] <= sc.settings.hitch_max + 1e-3
    solver = make_solver(sc.settings, sc.vehicle)
    N = solver.N
    ref = np.tile(sc.start, (N + 1, 1))
    result = solver.solve(sc.start, np.zeros(2), ref, np.zeros((N, 2)), sc.obstacles, fixed_speed=0.15)
    assert result.success and np.allclose(result.u[:, 0], 0.15)


def test_selecting_acados_where_it_cannot_be_used_fails_with_one_line_naming_what_is_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("TT_ACADOS_DIR", str(tmp_path / "nowhere"))
    sc = load_scenario(SCENARIOS / "forward_circle.yaml")
    with pytest.raises(AcadosUnavailable) as exc:
        make_solver(dataclasses.replace(sc.settings, solver="acados"), sc.vehicle)
    text = str(exc.value)
    assert text.startswith("planner.solver: acados: acados is not installed in ") and "\n" not in text, text
    # every other backend still works
    rti = make_solver(dataclasses.replace(sc.settings, solver="rti"), sc.vehicle)
    assert type(rti).__name__ == "RtiMultipleShooting"


def test_tt_headless_refuses_acados_where_it_cannot_be_used_with_exit_2(tmp_path):
    env = dict(os.environ, TT_ACADOS_DIR=str(tmp_path / "nowhere"))
    out = subprocess.run([sys.executable, "-c", "import sys; from evaluation.cli import headless_main as m; "
                          "sys.exit(m(sys.argv[1:]))", str(SCENARIOS / "forward_circle.yaml"), "--out",
                          str(tmp_path / "o"), "--solver", "acados", "--quiet"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr and "planner.solver: acados: acados is not installed" in out.stderr
    assert not (tmp_path / "o").exists()
