"""``tt-bench-start``: how long the planner takes to be ready, and what caching its problems would save
(``make bench-start``; docs/results/start.md).

1. Each problem the planner node builds (the NMPC NLP of the shipped settings, the route optimiser's
   stage buckets), ``--repeats`` times each, median: built as the node builds it; loaded from a
   serialised copy of the whole solver (``casadi.Function.serialize``, what a cache of the built solver
   would load); loaded from a serialised copy of the NLP's expression graph and handed to ``nlpsol``
   (a cache of the Python construction only).
2. The full stack (``tt-bringup`` of a point-to-point goal, ``--runs`` times, stopped after
   ``--max-time`` s of sim time), from the planner's log: NLP build, the route optimiser built in the
   background, the first manoeuvre's planning, and the planner's age when its mission started.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

SCENARIO = "fullstack_goal_sideways.yaml"
LOG_FIELDS = {
    "nlp_build_s": r"NLP built in ([\d.]+) s",
    "route_background_s": r"route optimiser built in the background in ([\d.]+) s",
    "first_plan_s": r"planned in ([\d.]+) s",
    "mission_start_age_s": r"; ([\d.]+) s after the process started",
}
"""What is read from the planner's log of a bringup run: a number per pattern (first match)."""


def problem_times(repeats: int) -> list[dict]:
    """Per problem: median build, whole-solver load and graph load + nlpsol times [s], serialised sizes."""
    import casadi as ca

    import nmpc_planner.ocp as ocp
    from nmpc_planner.backend import make_solver
    import nmpc_planner.trajopt as trajopt
    from tt_common.vehicle import VehicleParams

    vehicle, settings = VehicleParams.load(), ocp.NmpcSettings().validate()
    captured: dict[str, tuple] = {}
    nlpsol = ca.nlpsol

    def spy(name, solver, nlp, opts):
        captured["last"] = (name, solver, nlp, opts)
        return nlpsol(name, solver, nlp, opts)

    problems = [(f"NMPC ({settings.solver}, N={settings.horizon}, {settings.shooting} shooting)",
                 lambda: make_solver(settings, vehicle))]
    problems += [(f"route optimiser ({settings.route_solver}, {m} stages)",
                  lambda m=m: trajopt.RouteRefiner(settings, vehicle)._optimizer(m)) for m in trajopt.STAGE_BUCKETS]
    rows = []
    ocp.ca.nlpsol = trajopt.ca.nlpsol = spy
    try:
        for label, make in problems:
            build, whole, graph = [], [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                built = make()
                build.append(time.perf_counter() - t0)
                name, solver, nlp, opts = captured["last"]
                blob = built._solver.serialize()
                t0 = time.perf_counter()
                ca.Function.deserialize(blob)
                whole.append(time.perf_counter() - t0)
                expr = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).serialize()
                t0 = time.perf_counter()
                fn = ca.Function.deserialize(expr)
                x, p = ca.SX.sym("x", fn.size1_in(0)), ca.SX.sym("p", fn.size1_in(1))
                f, g = fn(x, p)
                nlpsol(name, solver, {"x": x, "p": p, "f": f, "g": g}, opts)
                graph.append(time.perf_counter() - t0)
            rows.append({"problem": label, "build_s": statistics.median(build),
                         "whole_load_s": statistics.median(whole), "whole_mb": len(blob) / 1e6,
                         "graph_load_s": statistics.median(graph), "graph_mb": len(expr) / 1e6})
    finally:
        ocp.ca.nlpsol = trajopt.ca.nlpsol = nlpsol
    return rows


def stack_start(runs: int, max_time: float) -> list[dict]:
    """The planner's start in ``runs`` bringups of :data:`SCENARIO` (values of :data:`LOG_FIELDS`)."""
    from tt_common.resources import package_share

    scenario = package_share("config", "scenarios", SCENARIO)
    out = []
    for i in range(runs):
        with tempfile.TemporaryDirectory() as tmp:
            run = subprocess.run([str(Path(sys.executable).parent / "tt-bringup"), str(scenario), "--out", tmp,
                                  "--no-plots", "--max-time", str(max_time), "--wall-timeout", "300"],
                                 capture_output=True, text=True, timeout=600)
            log = Path(tmp, "logs", "nmpc_planner.log")
            text = log.read_text() if log.is_file() else ""
        values = {}
        for key, pattern in LOG_FIELDS.items():
            m = re.search(pattern, text)
            values[key] = float(m.group(1)) if m else None
        if values["mission_start_age_s"] is None:
            raise RuntimeError(f"run {i + 1}: the planner did not start its mission (exit {run.returncode}):\n"
                               + (text or run.stdout + run.stderr)[-2000:])
        out.append(values)
    return out


def _median(values) -> str:
    values = [v for v in values if v is not None]
    return f"{statistics.median(values):.2f}" if values else "-"


def report(problems: list[dict], starts: list[dict], repeats: int, runs: int) -> tuple[str, str]:
    """``(headline, body)`` of docs/results/start.md."""
    lines = [f"## Building each problem, or loading it from a serialised copy ({repeats} times, median)", "",
             "| problem | built [s] | whole solver loaded [s] | its size [MB] | NLP graph loaded + nlpsol [s] "
             "| its size [MB] |", "|---|---|---|---|---|---|"]
    for r in problems:
        lines.append(f"| {r['problem']} | {r['build_s']:.2f} | {r['whole_load_s']:.2f} | {r['whole_mb']:.0f} | "
                     f"{r['graph_load_s']:.2f} | {r['graph_mb']:.1f} |")
    built = sum(r["build_s"] for r in problems)
    whole = sum(r["whole_load_s"] for r in problems)
    graph = sum(r["graph_load_s"] for r in problems)
    lines += ["", f"All of them: built {built:.2f} s, loaded whole {whole:.2f} s, loaded as graphs {graph:.2f} s.",
              "", f"## The planner's start in the full stack ({SCENARIO}, {runs} runs, median)", "",
              "| NLP built [s] | route optimiser built in the background [s] | first manoeuvre planned in [s] "
              "| mission started, after the process started [s] |", "|---|---|---|---|",
              "| " + " | ".join(_median(s[k] for s in starts) for k in LOG_FIELDS) + " |"]
    headline = (f"planner mission start {_median(s['mission_start_age_s'] for s in starts)} s after its process "
                f"started; problems built {built:.1f} s, loaded serialised {whole:.1f} s")
    return headline, "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-bench-start", description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="builds and loads per problem")
    parser.add_argument("--runs", type=int, default=3, help="full-stack bringups")
    parser.add_argument("--max-time", type=float, default=5.0, help="sim seconds per bringup")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/start.md (make: docs/results)")
    args = parser.parse_args(argv)
    for name in ("repeats", "runs"):
        if getattr(args, name) < 1:
            parser.exit(2, f"tt-bench-start: error: --{name}: must be >= 1, got {getattr(args, name)}\n")
    problems = problem_times(args.repeats)
    starts = stack_start(args.runs, args.max_time)
    headline, body = report(problems, starts, args.repeats, args.runs)
    print(headline)
    print(body)
    if args.report:
        from evaluation.reports import write_report
        write_report("start", "Start-up", "make bench-start", headline, body, directory=args.report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
