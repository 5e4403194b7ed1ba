"""``tt-bench-scaling``: how the control solve and the route solve grow with the number of obstacles
(run by ``make bench``; docs/results/scaling.md and docs/solve_time_vs_obstacles.png).

The paper's forward obstacle mission with its five obstacles plus seeded random ones off its straight
line, ``K`` of them in the OCP's slots (``planner.max_obstacles = K``): the median control solve over
closed-loop steps for IPOPT and ``rti`` (hpipm with slots, qrqp without), one after the other in one
run, and the route optimisation's solve (``nmpc_planner.trajopt``, its slots filled likewise). The
growth rate is the least-squares slope of log(time) against log(K) over K >= 5.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

COUNTS = (0, 5, 10, 20, 40)
BACKENDS = ("ipopt", "rti")


def field(count: int, seed: int = 0) -> np.ndarray:
    """The mission's obstacles and seeded random ones (radius 0.5-1.5 m, at least 4 m off the
    start-goal line and 1 m apart), ``max(count, 5)`` rows ``x, y, r``."""
    from evaluation.scenario import load_scenario
    from tt_common.resources import package_share

    sc = load_scenario(package_share("config", "scenarios", "forward_obstacles.yaml"))
    rng = np.random.default_rng(seed)
    rows = [tuple(o) for o in sc.obstacles]
    a, b = sc.start[:2], sc.goal.state[:2]
    (x0, x1), (y0, y1) = sc.settings.x_range, sc.settings.y_range
    while len(rows) < count:
        x, y, r = rng.uniform(x0 + 2, x1 - 2), rng.uniform(y0 + 2, y1 - 2), rng.uniform(0.5, 1.5)
        t = np.clip(np.dot([x, y] - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        if np.hypot(*([x, y] - (a + t * (b - a)))) < 4.0 + r:
            continue
        if any(np.hypot(x - ox, y - oy) < r + orr + 1.0 for ox, oy, orr in rows):
            continue
        rows.append((x, y, r))
    return np.array(rows, float)


def control_row(backend: str, count: int, steps: int) -> dict:
    """Median / p95 control solve [ms] over ``steps`` closed-loop steps with ``count`` obstacle slots."""
    from evaluation.scenario import load_scenario
    from nmpc_planner.model import make_plant
    from nmpc_planner.ocp import NmpcSolver
    from nmpc_planner.planner import LocalPlanner
    from tt_common.resources import package_share

    sc = load_scenario(package_share("config", "scenarios", "forward_obstacles.yaml"))
    settings = dataclasses.replace(sc.settings, solver=backend, max_obstacles=count, route_optimize=False)
    mission = dataclasses.replace(sc.mission, obstacles=field(count))
    solver = NmpcSolver(settings, sc.vehicle)
    planner = LocalPlanner(sc.vehicle, settings, mission, sc.start, solver)
    plant = make_plant(sc.vehicle, settings.dt)
    x, times = sc.start.copy(), []
    for _ in range(steps):
        out = planner.step(x)
        times.append(out.result.solve_time_s)
        x = plant(x, out.u)
    t = 1e3 * np.array(times[5:])
    return {"kind": "control", "backend": backend, "count": count, "slots": solver.M,
            "median_ms": float(np.median(t)), "p95_ms": float(np.percentile(t, 95))}


def route_row(count: int, repeats: int = 3) -> dict:
    """Median route-optimisation solve [ms] of the mission with ``count`` obstacles (as many slots)."""
    from evaluation.scenario import load_scenario
    from nmpc_planner.route import mission_route
    from nmpc_planner.model import steady_curvature
    from nmpc_planner.trajopt import RouteRefiner
    from tt_common.resources import package_share

    sc = load_scenario(package_share("config", "scenarios", "forward_obstacles.yaml"))
    s = dataclasses.replace(sc.settings, max_obstacles=max(count, 1))
    obstacles = field(count)[:max(count, 0)]
    kappa = steady_curvature(s.hitch_max, sc.vehicle)
    route = mission_route(sc.start, sc.goal.state, 1, obstacles, s.route_clearance, 1.03 / kappa,
                          bounds=(s.x_range, s.y_range), min_clearance=0.5 * sc.vehicle.width + s.safety_margin)
    refiner = RouteRefiner(s, sc.vehicle)
    ok = 0
    for _ in range(repeats):
        ok += refiner.refine(sc.start, sc.goal.state[:3], 1, route, obstacles) is not None
    t = 1e3 * np.array(refiner.solve_times[1:] or refiner.solve_times)
    return {"kind": "route", "backend": "ipopt", "count": count, "slots": refiner.slots,
            "median_ms": float(np.median(t)), "p95_ms": float(np.max(t)), "solved": f"{ok}/{repeats}"}


def slope(rows: list[dict]) -> float:
    """Least-squares slope of log(median) against log(count) over count >= 5."""
    pts = [(r["count"], r["median_ms"]) for r in rows if r["count"] >= 5]
    k, t = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(k, t, 1)[0])


def growth(exponent: float) -> str:
    return ("about constant" if exponent < 0.3 else "sub-linear" if exponent < 0.8 else
            "about linear" if exponent < 1.3 else "between linear and quadratic" if exponent < 1.8 else
            "about quadratic" if exponent < 2.3 else "faster than quadratic")


def plot(curves: dict[str, list[dict]], out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for label, rows in curves.items():
        pts = [(r["count"], r["median_ms"]) for r in rows if r["count"] > 0]
        ax.loglog(*zip(*pts), "o-", label=label)
    ax.set_xlabel("obstacles in the OCP (slots)")
    ax.set_ylabel("median solve [ms]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-bench-scaling", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=60, help="closed-loop steps per control measurement")
    parser.add_argument("--plot", default="docs/solve_time_vs_obstacles.png")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/scaling.md (make: docs/results)")
    args = parser.parse_args(argv)
    curves: dict[str, list[dict]] = {}
    t0 = time.perf_counter()
    for backend in BACKENDS:
        for count in COUNTS:
            row = control_row(backend, count, args.steps)
            curves.setdefault(f"control solve, {backend}", []).append(row)
            print(f"control {backend:6s} K={count:3d}: median {row['median_ms']:.2f} ms", flush=True)
    for count in COUNTS[1:]:
        row = route_row(count)
        curves.setdefault("route optimisation, ipopt", []).append(row)
        print(f"route          K={count:3d}: median {row['median_ms']:.0f} ms ({row['solved']} solved)", flush=True)
    plot(curves, Path(args.plot))
    lines = ["| curve | " + " | ".join(f"K = {k}" for k in COUNTS) + " | slope (log-log, K >= 5) | growth |",
             "|---|" + "---|" * (len(COUNTS) + 2)]
    for label, rows in curves.items():
        by = {r["count"]: r["median_ms"] for r in rows}
        e = slope(rows)
        lines.append(f"| {label} | " + " | ".join(f"{by[k]:.2f}" if k in by else "-" for k in COUNTS)
                     + f" | {e:.2f} | {growth(e)} |")
    text = "\n".join(lines)
    print(text)
    print(f"{time.perf_counter() - t0:.0f} s")
    if args.report:
        from evaluation.reports import write_report
        short = {"control solve, ipopt": "control ipopt", "control solve, rti": "rti",
                 "route optimisation, ipopt": "route"}
        head = "log-log slopes against the obstacle count: " + ", ".join(
            f"{short.get(label, label)} {slope(rows):.2f}" for label, rows in curves.items())
        write_report("scaling", "Scaling with obstacles", "make bench", head,
                     "Median solve time [ms] with K obstacles in the OCP's slots, the paper's forward obstacle "
                     f"mission plus seeded random obstacles off its straight line ({args.steps} closed-loop steps "
                     "per control measurement, the first 5 left out; the route optimisation solved three times "
                     f"with K slots, the first left out), one run, `{args.plot}`. The growth is the slope of "
                     "log(time) against log(K) over K >= 5: 1 is linear, 2 quadratic.\n\n" + text, Path(args.report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
