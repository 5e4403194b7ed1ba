"""``tt-bench-scaling``: how the solves and the stack's CPU grow with the problem (run by ``make bench``;
docs/results/scaling.md and docs/scaling.png).

Each sweep varies one size, one after the other in one run:

- obstacles: the paper's forward obstacle mission with its five obstacles plus seeded random ones off its
  straight line, ``K`` of them in the OCP's slots (``planner.max_obstacles = K``): the median control solve
  over closed-loop steps for IPOPT and ``rti`` (its automatic QP, hpipm), and the route optimisation's
  solve by each route solver (``nmpc_planner.trajopt``, its slots filled likewise);
- horizon: the same mission with its five obstacles, the control solve at horizon ``N``;
- route length: the route optimisation of a straight obstacle-free mission of ``L`` metres (the stage
  count grows with the length in buckets of ``nmpc_planner.trajopt.STAGE_BUCKETS``);
- NDT: one match (tracking: the finest cell only) of scans along the yard loop against the yard map
  tiled ``n x n`` times (map points), and of scans of a finer or coarser lidar (scan points);
- full stack (``--stack``, part of ``make bench``): the CPU seconds per sim second of all the processes
  of ``tt-bringup`` on the forward yard loop with a finer or coarser lidar (rays per scan).

The growth rate is the least-squares slope of log(time) against log(size) over the sweep's points
(obstacles: K >= 5).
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
HORIZONS = (20, 40, 60, 90, 120)
ROUTE_LENGTHS = (12.0, 24.0, 48.0, 96.0)
BACKENDS = ("ipopt", "rti")
ROUTE_SOLVERS = ("fatrop", "ipopt")


def _mission():
    """The paper's forward obstacle mission, the scenario every control and route sweep starts from."""
    from evaluation.scenario import load_scenario
    from tt_common.resources import package_share

    return load_scenario(package_share("config", "scenarios", "forward_obstacles.yaml"))


def field(count: int, seed: int = 0) -> np.ndarray:
    """The mission's obstacles and seeded random ones (radius 0.5-1.5 m, at least 4 m off the
    start-goal line and 1 m apart), ``max(count, 5)`` rows ``x, y, r``."""
    sc = _mission()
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


def control_row(backend: str, count: int, steps: int, horizon: int | None = None) -> dict:
    """Median / p95 control solve [ms] over ``steps`` closed-loop steps with ``count`` obstacle slots
    (``horizon``: the OCP's N instead of the scenario's; then the mission's own obstacles)."""
    from nmpc_planner.model import make_plant
    from nmpc_planner.backend import make_solver
    from nmpc_planner.planner import LocalPlanner

    sc = _mission()
    settings = dataclasses.replace(sc.settings, solver=backend, max_obstacles=count, route_optimize=False,
                                   **({"horizon": horizon} if horizon else {}))
    mission = dataclasses.replace(sc.mission, obstacles=field(count))
    solver = make_solver(settings, sc.vehicle)
    planner = LocalPlanner(sc.vehicle, settings, mission, sc.start, solver)
    plant = make_plant(sc.vehicle, settings.dt)
    x, times = sc.start.copy(), []
    for _ in range(steps):
        out = planner.step(x)
        times.append(out.result.solve_time_s)
        x = plant(x, out.u)
    t = 1e3 * np.array(times[5:])
    return {"x": horizon or count, "slots": solver.M, "median_ms": float(np.median(t)),
            "p95_ms": float(np.percentile(t, 95))}


def route_row(count: int, repeats: int = 3, length: float | None = None, solver: str = "fatrop") -> dict:
    """Median route-optimisation solve [ms] by ``solver`` of the mission with ``count`` obstacles (as
    many slots), or (``length``) of a straight obstacle-free mission of that many metres from the same
    start."""
    from nmpc_planner.planner import coarse_route
    from nmpc_planner.trajopt import RouteRefiner, stages_for

    sc = _mission()
    s = dataclasses.replace(sc.settings, max_obstacles=max(count, 1), route_solver=solver)
    goal = sc.goal.state.copy()
    obstacles = field(count)[:max(count, 0)]
    if length is not None:
        goal = sc.start.copy()
        goal[:2] += length * np.array([np.cos(sc.start[2]), np.sin(sc.start[2])])
        lo, hi = np.minimum(sc.start[:2], goal[:2]) - 10.0, np.maximum(sc.start[:2], goal[:2]) + 10.0
        s = dataclasses.replace(s, x_range=(float(lo[0]), float(hi[0])), y_range=(float(lo[1]), float(hi[1])))
        obstacles = np.zeros((0, 3))
    route = coarse_route(s, sc.vehicle, sc.start, goal, 1, obstacles)
    refiner = RouteRefiner(s, sc.vehicle)
    ok = 0
    for _ in range(repeats):
        ok += refiner.refine(sc.start, goal[:3], 1, route, obstacles) is not None
    t = 1e3 * np.array(refiner.solve_times[1:] or refiner.solve_times)
    return {"x": length if length is not None else count, "slots": refiner.slots, "stages": stages_for(route),
            "median_ms": float(np.median(t)), "p95_ms": float(np.max(t)), "solved": f"{ok}/{repeats}"}


NDT_TILES = (1, 2, 3, 4)
"""The yard map tiled n x n times (the map points grow as n^2)."""
NDT_RESOLUTIONS = (0.8, 0.4, 0.2, 0.1)
"""Lidar azimuth steps [deg] of the scan-points sweep (16 channels; 0.2 is the simulated VLP-16)."""
NDT_SCANS = 30


def _yard_scans(resolution: float, scans: int = NDT_SCANS, spacing: float = 0.1):
    """(sensor-frame points, true lidar pose) of ``scans`` scans along the yard loop, driven forward."""
    from evaluation.perception_eval import lane_states, scans_along
    from sim_bridge.geometry import load_world
    from sim_bridge.lidar import LidarConfig
    from sim_bridge.world import SimWorld
    from tt_common.vehicle import VehicleParams

    vehicle = VehicleParams()
    sim = SimWorld(vehicle, load_world("yard"), lidar=LidarConfig(resolution_deg=resolution), seed=3)
    try:
        return list(scans_along(sim, lane_states(vehicle, +1, spacing)[:scans]))
    finally:
        sim.close()


def ndt_row(map_xyz: np.ndarray, scans: list, size: str, spacing: float = 0.1) -> dict:
    """Median / p95 match [ms] of ``scans`` (a scan every ``spacing`` m at 1 m/s, so the matcher
    tracks) against the map ``map_xyz``, and the matcher's set-up (map thinning and index) [ms];
    ``x`` is the row's ``size`` (``map_points`` or ``scan_points``)."""
    from perception.ndt import NdtMatcher, to_cloud

    t0 = time.perf_counter()
    matcher = NdtMatcher(to_cloud(map_xyz))
    setup = time.perf_counter() - t0
    times, ok = [], 0
    for k, (pts, truth) in enumerate(scans):
        if k == 0:
            matcher.initialise(truth, 0.0)
        result = matcher.match(pts, k * spacing)
        times.append(result.seconds)
        ok += result.ok
    t = 1e3 * np.array(times[2:])         # the first two run every pass (no velocity yet)
    row = {"map_points": len(map_xyz), "scan_points": float(np.median([len(p) for p, _ in scans])),
           "median_ms": float(np.median(t)), "p95_ms": float(np.percentile(t, 95)), "setup_ms": 1e3 * setup,
           "matched": f"{ok}/{len(scans)}"}
    return {**row, "x": row[size]}


def tiled(xyz: np.ndarray, n: int, gap: float = 10.0) -> np.ndarray:
    """``xyz`` repeated on an n x n grid of copies ``gap`` metres apart (the original at the corner)."""
    span = xyz[:, :2].max(axis=0) - xyz[:, :2].min(axis=0) + gap
    return np.concatenate([xyz + np.array([i * span[0], j * span[1], 0.0]) for i in range(n) for j in range(n)])


STACK_RESOLUTIONS = (0.8, 0.4, 0.2)
STACK_SECONDS = 20.0
SENSING = ("sim_bridge", "ndt_localizer", "perception")
"""The processes whose work grows with the rays (ray casting, scan matching, clustering)."""


def stack_row(resolution: float, out: Path, seconds: float = STACK_SECONDS) -> dict:
    """CPU seconds per sim second of every process of ``tt-bringup`` on the forward yard loop for
    ``seconds`` of sim time, the lidar's azimuth step ``resolution`` [deg]."""
    import json

    from evaluation.processes import run_stopping_cleanly
    from tt_common.resources import find_executable, package_share

    run = out / f"stack_{resolution:g}"
    cmd = [find_executable("tt-bringup") or "tt-bringup", str(package_share("config", "scenarios",
           "fullstack_forward_loop.yaml")), "--out", str(run), "--no-plots", "--max-time", str(seconds),
           "--set", f"sim_bridge:lidar.resolution_deg={resolution}"]
    run_stopping_cleanly(cmd, timeout=900)
    m = json.loads((run / "metrics.json").read_text())
    cpu = m["cpu_s_per_sim_s"]
    rays = 16 * int(round(360.0 / resolution))
    sensing = sum(cpu.get(k, 0.0) for k in SENSING)
    return {"x": rays, "median_ms": 1e3 * float(sum(cpu.values())), "sensing_ms": 1e3 * float(sensing),
            "cpu": cpu, "rtf": m["real_time_factor"],
            "path_max_cm": 100 * float(m["path_max_error_m"] or 0.0), "localization_rmse_cm":
            100 * float(m["localization_rmse_m"] or 0.0)}


def slope(rows: list[dict], low: float = 0.0) -> float:
    """Least-squares slope of log(median) against log(size ``x``) over the rows with ``x`` >= ``low``
    (and > 0)."""
    pts = [(r["x"], r["median_ms"]) for r in rows if r["x"] >= low and r["x"] > 0]
    if len({p[0] for p in pts}) < 2:
        return float("nan")
    k, t = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(k, t, 1)[0])


def growth(exponent: float) -> str:
    return ("about constant" if exponent < 0.3 else "sub-linear" if exponent < 0.8 else
            "about linear" if exponent < 1.3 else "between linear and quadratic" if exponent < 1.8 else
            "about quadratic" if exponent < 2.3 else "faster than quadratic")


def plot(sweeps: list[dict], out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sweeps), figsize=(4.2 * len(sweeps), 3.8))
    for ax, sweep in zip(np.atleast_1d(axes), sweeps):
        for label, rows in sweep["curves"].items():
            pts = [(r["x"], r["median_ms"]) for r in rows if r["x"] > 0]
            ax.loglog(*zip(*pts), "o-", label=label)
        ax.set_xlabel(sweep["axis"])
        ax.set_ylabel(sweep["unit"])
        ax.set_title(sweep["title"], fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)


def table(sweep: dict) -> str:
    """One sweep's table: a row per curve, a column per size, then the slope and the growth."""
    low = sweep.get("low", 0.0)
    sizes = sorted({r["x"] for rows in sweep["curves"].values() for r in rows})
    fmt = sweep.get("fmt", "{:g}")
    lines = [f"| {sweep['title']} (cells: {sweep['unit']}) | " + " | ".join(fmt.format(x) for x in sizes)
             + " | slope (log-log) | growth |",
             "|---|" + "---|" * (len(sizes) + 2)]
    for label, rows in sweep["curves"].items():
        by = {r["x"]: r["median_ms"] for r in rows}
        e = slope(rows, low)
        lines.append(f"| {label} | " + " | ".join(f"{by[x]:.2f}" if x in by else "-" for x in sizes)
                     + (f" | {e:.2f} | {growth(e)} |" if np.isfinite(e) else " | - | - |"))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-bench-scaling", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=60, help="closed-loop steps per control measurement")
    parser.add_argument("--stack", action="store_true", help="also the full-stack sweep (tt-bringup runs)")
    parser.add_argument("--plot", default="docs/scaling.png")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/scaling.md (make: docs/results)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()

    def say(what: str, row: dict) -> dict:
        print(f"{what}: median {row['median_ms']:.2f}", flush=True)
        return row

    obstacles = {f"control solve, {b}": [say(f"control {b} K={k}", control_row(b, k, args.steps)) for k in COUNTS]
                 for b in BACKENDS}
    for sv in ROUTE_SOLVERS:
        obstacles[f"route optimisation, {sv}"] = [say(f"route {sv} K={k}", route_row(k, solver=sv))
                                                  for k in COUNTS[1:]]
    horizon = {f"control solve, {b}": [say(f"control {b} N={n}", control_row(b, 5, args.steps, horizon=n))
                                       for n in HORIZONS] for b in BACKENDS}
    length = {f"route optimisation, {sv}": [say(f"route {sv} L={v}", route_row(0, length=v, solver=sv))
                                            for v in ROUTE_LENGTHS] for sv in ROUTE_SOLVERS}

    from perception.ndt import load_map
    from tt_common.resources import package_share
    yard = np.asarray(load_map(package_share("config", "maps", "yard.pcd")).points)
    from sim_bridge.lidar import LidarConfig
    simulated = LidarConfig().resolution_deg
    base = _yard_scans(simulated)
    maps = [say(f"ndt map x{n * n}", ndt_row(tiled(yard, n), base, "map_points")) for n in NDT_TILES]
    scans = [say(f"ndt scan {res} deg", ndt_row(yard, base if res == simulated else _yard_scans(res),
                                                "scan_points")) for res in NDT_RESOLUTIONS]
    setup = [{"x": r["x"], "median_ms": r["setup_ms"]} for r in maps]
    sweeps = [
        {"title": "obstacle slots K", "axis": "obstacles in the OCP (slots)", "unit": "median solve [ms]",
         "low": 5, "curves": obstacles},
        {"title": "horizon N", "axis": "horizon N (5 obstacles)", "unit": "median solve [ms]",
         "curves": horizon},
        {"title": "route length [m]", "axis": "straight route [m]", "unit": "median solve [ms]",
         "curves": length},
        {"title": "map points", "axis": "NDT map points", "unit": "[ms]", "fmt": "{:.0f}",
         "curves": {"NDT match": maps, "matcher set-up (thinning, index)": setup}},
        {"title": "scan points", "axis": "lidar points per scan", "unit": "median match [ms]",
         "fmt": "{:.0f}", "curves": {"NDT match": scans}},
    ]
    if args.stack:
        import tempfile
        with tempfile.TemporaryDirectory() as tmp:
            stack = [say(f"stack {res} deg", stack_row(res, Path(tmp))) for res in STACK_RESOLUTIONS]
        sweeps.append({"title": "lidar rays per scan", "axis": "lidar rays per scan", "unit": "CPU ms per sim s",
                       "curves": {"all processes": stack, " + ".join(SENSING): [
                           {"x": r["x"], "median_ms": r["sensing_ms"]} for r in stack]}})
    plot(sweeps, Path(args.plot))
    text = "\n\n".join(table(sw) for sw in sweeps)
    first = length[f"route optimisation, {ROUTE_SOLVERS[0]}"]
    notes = [f"- route length: stages {', '.join(str(r['stages']) for r in first)} "
             f"for L = {', '.join(f'{v:g}' for v in ROUTE_LENGTHS)} m; solved " + "; ".join(
                 f"{sv} {', '.join(r['solved'] for r in length[f'route optimisation, {sv}'])}" for sv in ROUTE_SOLVERS)
             + ".",
             f"- NDT: {NDT_SCANS} scans 0.1 m apart along the yard loop (the first two left out), matched "
             f"{', '.join(r['matched'] for r in maps)} (map sweep), {', '.join(r['matched'] for r in scans)} "
             f"(scan sweep); lidar azimuth steps {', '.join(f'{v:g}' for v in NDT_RESOLUTIONS)} deg, 16 channels."]
    if args.stack:
        notes.append("- full stack: " + "; ".join(
            f"{r['x']} rays: real-time factor {r['rtf']:.2f}, path max {r['path_max_cm']:.1f} cm, localization "
            f"RMSE {r['localization_rmse_cm']:.1f} cm, per process " + ", ".join(
                f"{k} {1e3 * v:.0f}" for k, v in r["cpu"].items()) for r in stack) + " (CPU ms per sim s).")
    text += "\n\n" + "\n".join(notes)
    print(text)
    print(f"{time.perf_counter() - t0:.0f} s")
    if args.report:
        from evaluation.reports import write_report
        def k(i: int, label: str) -> str:
            sw = sweeps[i]
            return f"{slope(sw['curves'][label], sw.get('low', 0.0)):.2f}"
        ipopt, rti = "control solve, ipopt", "control solve, rti"
        head = (f"log-log slopes: control vs obstacles {k(0, ipopt)} / {k(0, rti)} (IPOPT / rti), vs horizon "
                f"{k(1, ipopt)} / {k(1, rti)}; route vs obstacles {k(0, 'route optimisation, fatrop')} / "
                f"{k(0, 'route optimisation, ipopt')}, vs length {k(2, 'route optimisation, fatrop')} / "
                f"{k(2, 'route optimisation, ipopt')} (fatrop / IPOPT); NDT vs map points {k(3, 'NDT match')}, vs scan points "
                f"{k(4, 'NDT match')}" + (f"; sensing CPU vs rays {k(5, ' + '.join(SENSING))}" if args.stack else ""))
        write_report("scaling", "Scaling", "make bench", head,
                     "Median time [ms] against the size of the problem, one sweep after the other in one run, "
                     f"`{args.plot}`. Control solves: {args.steps} closed-loop steps of the paper's forward "
                     "obstacle mission (the first 5 left out), K slots filled with its obstacles and seeded random "
                     "ones off its line; the route optimisation solved three times, the first left out. The growth "
                     "is the slope of log(time) against log(size) (obstacles: over K >= 5): 1 is linear, 2 "
                     "quadratic.\n\n" + text, Path(args.report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
