"""``tt-bench-route``: the route optimisation (``nmpc_planner.trajopt``) by each ``planner.route_solver``,
side by side in one run (part of ``make bench``; docs/results/route.md).

The routes are the ones the planner optimises:

- the paper's two obstacle missions from their starts;
- re-plans of them: from the states 25, 50 and 75 % along the solved route, to the same goal around the
  same obstacles (what the planner solves when it re-plans mid-mission);
- the seeded random fields of ``tt-fields`` (``--fields`` per direction, each from its start).

Every route is solved ``--repeats`` times by each solver in turn, through the planner's
:class:`~nmpc_planner.trajopt.RouteRefiner` (fatrop: with its IPOPT fallback); its time is the median of
those. The stage-wise problem is the IPOPT one restated, so the two solutions are compared: the largest
distance between their trailer axle positions over the stages.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from typing import Sequence

import numpy as np

SOLVERS = ("ipopt", "fatrop")
REPLAN_FRACTIONS = (0.25, 0.5, 0.75)
PAPER = ("forward_obstacles", "backward_obstacles")


@dataclasses.dataclass
class Route:
    """One route problem: the scenario (settings, vehicle, goal, obstacles) and the start."""

    name: str
    group: str
    scenario: object
    start: np.ndarray


def routes(fields: int) -> list[Route]:
    """The paper missions, their re-plans and ``fields`` random fields per direction."""
    from evaluation.fields import field
    from evaluation.scenario import load_scenario, parse_scenario
    from nmpc_planner.trajopt import RouteRefiner
    from tt_common.resources import package_share

    out = []
    for name in PAPER:
        sc = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
        out.append(Route(name, "paper missions", sc, sc.start))
        first = RouteRefiner(dataclasses.replace(sc.settings, route_solver="ipopt"), sc.vehicle).refine(
            sc.start, sc.goal.state[:3], sc.direction_sign(), _coarse(sc, sc.start), sc.obstacles)
        for f in REPLAN_FRACTIONS:
            state = first.states[int(round(f * (len(first.states) - 1)))]
            out.append(Route(f"{name} from {100 * f:.0f} %", "paper re-plans", sc, state.copy()))
    for seed in range(fields):
        for direction in ("forward", "backward"):
            sc = parse_scenario(field(seed, direction))
            out.append(Route(sc.name, "random fields", sc, sc.start))
    return out


def _coarse(sc, start: np.ndarray) -> np.ndarray:
    from nmpc_planner.planner import coarse_route
    return coarse_route(sc.settings, sc.vehicle, start, sc.goal.state, sc.direction_sign(), sc.obstacles)


def measure(items: list[Route], repeats: int) -> list[dict]:
    """One row per route (per solver the median solve [ms], iterations, solved, fallbacks) and per solver
    the times [s] to build the problems of all stage buckets, one per settings."""
    from nmpc_planner.trajopt import RouteRefiner

    refiners: dict[tuple, RouteRefiner] = {}
    rows = []
    builds = {s: [] for s in SOLVERS}
    for item in items:
        sc = item.scenario
        route = _coarse(sc, item.start)
        row = {"route": item.name, "group": item.group}
        solutions = {}
        times = {s: [] for s in SOLVERS}
        for _ in range(repeats):
            for solver in SOLVERS:
                settings = dataclasses.replace(sc.settings, route_solver=solver)
                key = dataclasses.astuple(settings)
                if key not in refiners:
                    refiners[key] = RouteRefiner(settings, sc.vehicle)
                    builds[solver].append(refiners[key].prepare())
                refiner = refiners[key]
                fallbacks = refiner.fallbacks
                solutions[solver] = refiner.refine(item.start, sc.goal.state[:3], sc.direction_sign(), route,
                                                   sc.obstacles)
                times[solver].append(refiner.solve_times[-1])
                row[f"{solver}_fallback"] = row.get(f"{solver}_fallback", False) or refiner.fallbacks > fallbacks
        for solver in SOLVERS:
            sol = solutions[solver]
            row[f"{solver}_ms"] = 1e3 * float(np.median(times[solver]))
            row[f"{solver}_solved"] = sol is not None
            row[f"{solver}_iterations"] = sol.iterations if sol is not None else None
            row[f"{solver}_solves"] = sol.solves if sol is not None else None
        a, b = (solutions[s] for s in SOLVERS)
        row["difference_m"] = (float(np.max(np.hypot(*(a.states[:, :2] - b.states[:, :2]).T)))
                               if a is not None and b is not None else None)
        row["stages"] = len(a.states) - 1 if a is not None else None
        rows.append(row)
        print(f"{item.name}: " + ", ".join(f"{s} {row[f'{s}_ms']:.0f} ms" for s in SOLVERS), flush=True)
    return rows, builds


def summary(rows: list[dict]) -> list[dict]:
    """Per group and over all routes: median / p95 / max of the solve times, solved counts."""
    groups = list(dict.fromkeys(r["group"] for r in rows)) + ["all routes"]
    out = []
    for g in groups:
        sel = [r for r in rows if g == "all routes" or r["group"] == g]
        entry = {"group": g, "routes": len(sel)}
        for s in SOLVERS:
            t = np.array([r[f"{s}_ms"] for r in sel])
            entry[s] = (float(np.median(t)), float(np.percentile(t, 95)), float(t.max()))
            entry[f"{s}_solved"] = sum(r[f"{s}_solved"] for r in sel)
        entry["fallbacks"] = sum(r["fatrop_fallback"] for r in sel)
        entry["resolved"] = sum((r["fatrop_solves"] or 1) > 1 for r in sel)
        diffs = [r["difference_m"] for r in sel if r["difference_m"] is not None]
        entry["difference_m"] = max(diffs, default=None)
        entry["ratio"] = entry["ipopt"][0] / entry["fatrop"][0]
        out.append(entry)
    return out


def tables(rows: list[dict], groups: list[dict]) -> str:
    def ms(v):
        return " / ".join(f"{x:.0f}" for x in v)

    lines = ["| routes | count | IPOPT median / p95 / max [ms] | fatrop median / p95 / max [ms] | IPOPT / fatrop "
             "(medians) | solved IPOPT / fatrop | fatrop solved again | fatrop fell back to IPOPT | largest difference [mm] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for g in groups:
        diff = "-" if g["difference_m"] is None else f"{1e3 * g['difference_m']:.2f}"
        lines.append(f"| {g['group']} | {g['routes']} | {ms(g['ipopt'])} | {ms(g['fatrop'])} | {g['ratio']:.1f}x | "
                     f"{g['ipopt_solved']} / {g['fatrop_solved']} | {g['resolved']} | {g['fallbacks']} | {diff} |")
    lines += ["", "| route | stages | IPOPT [ms] | iterations | fatrop [ms] | iterations | difference [mm] |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["group"] == "random fields":
            continue
        diff = "-" if r["difference_m"] is None else f"{1e3 * r['difference_m']:.2f}"
        lines.append(f"| {r['route']} | {r['stages']} | {r['ipopt_ms']:.0f} | {r['ipopt_iterations']} | "
                     f"{r['fatrop_ms']:.0f} | {r['fatrop_iterations']} | {diff} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-bench-route", description=__doc__.splitlines()[0])
    parser.add_argument("--fields", type=int, default=20, help="random fields per direction")
    parser.add_argument("--repeats", type=int, default=3, help="solves per route and solver")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/route.md (make: docs/results)")
    args = parser.parse_args(argv)
    if not 0 <= args.fields <= 1000 or not 1 <= args.repeats <= 100:
        print("tt-bench-route: --fields must be within [0, 1000] and --repeats within [1, 100]", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows, build_times = measure(routes(args.fields), args.repeats)
    builds = {s: float(np.median(t)) for s, t in build_times.items()}
    refiners_measured = build_times[SOLVERS[0]]
    groups = summary(rows)
    body = tables(rows, groups)
    print(body)
    if args.report:
        from evaluation.reports import write_report
        from nmpc_planner.trajopt import STAGE_BUCKETS, STAGE_OBSTACLES
        by = {g["group"]: g for g in groups}
        paper, every = by["paper missions"], by["all routes"]
        headline = (f"route optimisation median {every['fatrop'][0]:.0f} / {every['ipopt'][0]:.0f} ms (fatrop / IPOPT) "
                    f"over {every['routes']} routes; paper missions {paper['fatrop'][0]:.0f} / {paper['ipopt'][0]:.0f} ms "
                    f"({paper['ratio']:.1f}x); {every['fatrop_solved']} / {every['ipopt_solved']} solved")
        text = (f"The route optimisation of the planner (one whole-mission trajectory optimisation per route) by "
                f"each `planner.route_solver`, every route solved {args.repeats} times by each in turn in one run "
                f"(median per route): the paper's obstacle missions, their re-plans from 25 / 50 / 75 % along the "
                f"route, and {args.fields} random fields per direction (`tt-fields`). fatrop solves the same "
                f"problem stated stage-wise, each stage with the clearance rows of its {STAGE_OBSTACLES} nearest "
                f"obstacle slots (of `planner.max_obstacles`); a solution that a left-out slot's obstacle "
                f"comes too close to is solved again (\"solved again\": routes that needed it). The difference is "
                f"the largest distance between the two solutions' trailer axle positions. Problems are built before the timing, as a node builds them at start-up: "
                f"all {len(STAGE_BUCKETS)} stage buckets in " + " / ".join(f"{builds[s]:.1f}" for s in SOLVERS) +
                f" s (IPOPT / fatrop, median over the {len(refiners_measured)} settings measured). "
                f"Run time {time.perf_counter() - t0:.0f} s.\n\n{body}")
        path = write_report("route", "Route optimisation", "make bench", headline, text, directory=args.report)
        print(f"report written to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
