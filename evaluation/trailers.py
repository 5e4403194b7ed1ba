"""Missions of vehicles with two and three trailers, headless: ``docs/results/trailers.md``.

    python -m evaluation.trailers [--report docs/results] [--out DIR]

Runs each scenario of :data:`SCENARIOS` (the paper's circles and obstacle missions scaled to the
two-trailer vehicle ``config/vehicles/two_trailers.yaml``, a reversing start folded on each hitch, and
the circles with three trailers) through :func:`evaluation.closed_loop.run_closed_loop` and writes a
table: outcome, path error, final error, every hitch's largest angle against its limit and the solve
times; then the same missions again at each horizon of :data:`HORIZONS` (how far the horizon may
shrink or must grow with the trailers); then :data:`TRANSIENTS` against their bound (``tt-bound``), with
planned transients and without (:func:`evaluation.transient_table.measure`); then :data:`WEIGHTED`
with one weight scaled at a time (:data:`WEIGHTS`); then :data:`FULLSTACK` through ``tt-bringup``. A mission that fails is a row like the others, with its reason.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import tempfile
import sys
from pathlib import Path

from evaluation.closed_loop import run_closed_loop
from evaluation.reports import cm, write_report
from evaluation.scenario import load_scenario
from evaluation.transient_table import measure, table as transient_table, within
from tt_common.errors import ConfigError
from tt_common.resources import package_share

SCENARIOS = ("two_trailers_forward_circle", "two_trailers_backward_circle", "two_trailers_forward_obstacles",
             "two_trailers_backward_obstacles", "two_trailers_jackknife_hitch1", "two_trailers_jackknife_hitch2",
             "three_trailers_forward_circle", "three_trailers_backward_circle")
TRANSIENTS = ("two_trailers_transient_forward_circle", "two_trailers_transient_backward_circle")
"""Path missions from a start off the path's steady state (both hitches straight on the circle)."""
FULLSTACK = ("fullstack_two_trailers_forward_loop", "fullstack_two_trailers_backward_obstacles")
"""Missions through the full stack (``tt-bringup``: PyBullet, lidar, NDT, perception, the planner node)."""
HORIZONS = (8.0, 12.0, 16.0, 20.0)
"""Horizons [m of travel at speed_max] of the second table (``planner.horizon_distance``)."""
WEIGHTED = ("two_trailers_backward_circle", "two_trailers_backward_obstacles", "two_trailers_jackknife_hitch2",
            "three_trailers_backward_circle")
"""The reversing missions of the weights table (in reverse every hitch is an unstable mode)."""
WEIGHTS = (("weight_hitch", 0.1), ("weight_hitch", 10.0), ("weight_yaw", 0.1), ("weight_yaw", 10.0),
           ("weight_steer_rate", 0.1), ("weight_steer_rate", 10.0))
"""``(planner weight, factor)`` of the weights table's columns: the shipped weight times the factor."""
COMMAND = "make trailers"


def _ms(stats: dict, key: str) -> str:
    return "-" if stats.get(key) is None else f"{stats[key]:.1f}"


def _error(m: dict) -> str:
    """A mission's error in words: its path error max (a path mission), else its final error."""
    return (f"path max {cm(m['path_max_error_m'])} cm" if m["path_max_error_m"] is not None
            else f"final {cm(m['final_position_error_m'])} cm")


def run(out: Path | None = None, horizons=HORIZONS) -> tuple[list[dict], dict[float, list[dict]]]:
    """``(rows as shipped, {horizon: rows})``."""
    rows, by_horizon = [], {h: [] for h in horizons}
    for name in SCENARIOS:
        scenario = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
        for horizon in (None, *horizons):
            run_of = scenario
            if horizon is not None:
                run_of = dataclasses.replace(scenario, settings=dataclasses.replace(
                    scenario.settings, horizon_distance=horizon).validate())
            metrics, _ = run_closed_loop(run_of)
            metrics["solver_used"] = run_of.settings.solver
            metrics["steps_in_horizon"] = run_of.settings.steps
            (rows if horizon is None else by_horizon[horizon]).append(metrics)
            label = "as shipped" if horizon is None else f"horizon {horizon:g} m"
            print(f"{name} ({label}): {metrics['outcome']}", file=sys.stderr, flush=True)
            if out is not None:
                out.mkdir(parents=True, exist_ok=True)
                tag = "" if horizon is None else f"_h{horizon:g}"
                (out / f"{name}{tag}.json").write_text(json.dumps(metrics, indent=1))
    return rows, by_horizon


def run_weights(out: Path | None = None) -> dict[str, list[dict]]:
    """``{mission: rows per column of WEIGHTS}``: each of :data:`WEIGHTED` with one weight scaled."""
    table = {}
    for name in WEIGHTED:
        scenario = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
        table[name] = []
        for key, factor in WEIGHTS:
            settings = dataclasses.replace(scenario.settings, **{key: factor * getattr(scenario.settings, key)})
            metrics, _ = run_closed_loop(dataclasses.replace(scenario, settings=settings.validate()))
            table[name].append(metrics)
            print(f"{name} ({key} x{factor:g}): {metrics['outcome']}", file=sys.stderr, flush=True)
            if out is not None:
                (out / f"{name}_{key}_x{factor:g}.json").write_text(json.dumps(metrics, indent=1))
    return table


def weights_table(table: dict[str, list[dict]], shipped: dict[str, dict]) -> str:
    """One row per mission: as shipped, then each scaled weight (outcome, path or final error, hitch max)."""
    def cell(m: dict) -> str:
        if not m["success"]:
            return f"**{m['outcome']}**"
        return f"{_error(m)}, hitch {m['max_abs_hitch_after_start_rad']:.2f}"
    head = " | ".join(f"{key} x{factor:g}" for key, factor in WEIGHTS)
    lines = [f"| mission | as shipped | {head} |", "|---|---|" + "---|" * len(WEIGHTS)]
    for name, rows in table.items():
        lines.append(f"| {name} | {cell(shipped[name])} | " + " | ".join(cell(m) for m in rows) + " |")
    return "\n".join(lines)


def run_fullstack(out: Path | None = None) -> list[dict]:
    """Each :data:`FULLSTACK` mission through ``tt-bringup`` (lockstep), its ``metrics.json``."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in FULLSTACK:
            where = (out if out is not None else Path(tmp)) / name
            cmd = [str(Path(sys.executable).parent / "tt-bringup"), str(package_share("config", "scenarios", f"{name}.yaml")),
                   "--out", str(where), "--no-plots", "--wall-timeout", "900"]
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
            metrics_file = where / "metrics.json"
            if not metrics_file.is_file():
                raise RuntimeError(f"tt-bringup {name} wrote no metrics (exit {res.returncode}): {res.stderr[-500:]}")
            metrics = json.loads(metrics_file.read_text())
            print(f"{name} (full stack): {metrics['outcome']}", file=sys.stderr, flush=True)
            rows.append(metrics)
    return rows


def fullstack_table(rows: list[dict]) -> str:
    lines = ["| mission | outcome | path max / RMS [cm] | final error [cm] | hitch max per trailer [rad] | "
             "NDT error RMS [cm] | obstacles seen | real-time factor | control solve median / p95 [ms] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m in rows:
        hitches = " / ".join(f"{h:.2f}" for h in m["max_abs_hitch_per_trailer_rad"])
        why = m["outcome"] if m["success"] else f"**{m['outcome']}**"
        lines.append(f"| {m['scenario']} | {why} | {cm(m['path_max_error_m'])} / {cm(m['path_rmse_m'])} | "
                     f"{cm(m['final_position_error_m'])} | {hitches} | {cm(m.get('localization_rmse_m'))} | "
                     f"{m.get('obstacles_detected', 0)}/{m.get('obstacles_total', 0)} | {m['real_time_factor']:.2f} | "
                     f"{_ms(m['solve_time_ms'], 'median')} / {_ms(m['solve_time_ms'], 'p95')} |")
    return "\n".join(lines)


def horizon_table(by_horizon: dict[float, list[dict]]) -> str:
    """One row per mission, one column per horizon: the outcome and the path error or final error."""
    horizons = sorted(by_horizon)
    head = " | ".join(f"{h:g} m ({by_horizon[h][0]['steps_in_horizon']} steps)" for h in horizons)
    lines = [f"| mission | {head} |", "|---|" + "---|" * len(horizons)]
    for i, name in enumerate(SCENARIOS):
        cells = []
        for h in horizons:
            m = by_horizon[h][i]
            cells.append(f"{m['outcome']}, {_error(m)}" if m["success"] else f"**{m['outcome']}**")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    succeeded = {h: sum(m["success"] for m in by_horizon[h]) for h in horizons}
    lines.append("| succeed | " + " | ".join(f"{succeeded[h]}/{len(by_horizon[h])}" for h in horizons) + " |")
    return "\n".join(lines)


def report(rows: list[dict], by_horizon: dict[float, list[dict]] | None = None,
           fullstack: list[dict] | None = None, transients: list[dict] | None = None,
           weights: dict[str, list[dict]] | None = None) -> tuple[str, str]:
    """``(headline, body)`` of the table."""
    lines = ["| mission | trailers | solver | outcome | path max / RMS [cm] | final error [cm] | "
             "hitch max per trailer / limit [rad] | solve median / p95 [ms] |",
             "|---|---|---|---|---|---|---|---|"]
    for m in rows:
        hitches = " / ".join(f"{h:.2f}" for h in m["max_abs_hitch_per_trailer_rad"])
        limits = " / ".join(f"{h:.2f}" for h in m["hitch_limits_rad"])
        why = m["outcome"] if m["success"] else f"**{m['outcome']}**" + (f" ({m['stalled']})" if m.get("stalled") else "")
        lines.append(f"| {m['scenario']} | {m['trailers']} | {m['solver_used']} | {why} | {cm(m['path_max_error_m'])} / "
                     f"{cm(m['path_rmse_m'])} | {cm(m['final_position_error_m'])} | {hitches} (limit {limits}) | "
                     f"{_ms(m['solve_time_ms'], 'median')} / {_ms(m['solve_time_ms'], 'p95')} |")
    ok = [m for m in rows if m["success"]]
    paths = [m["path_max_error_m"] for m in ok if m["path_max_error_m"] is not None]
    failed = [m["scenario"] for m in rows if not m["success"]]
    headline = (f"{len(ok)}/{len(rows)} two-/three-trailer missions reach the goal, no collision, every hitch "
                "within its limit"
                + (f"; circles path max {max(paths) * 100:.1f} cm" if paths else "")
                + (f"; failing: {', '.join(failed)}" if failed else ""))
    body = "\n".join(lines) + """

The state is the last trailer's axle pose and one hitch angle per trailer; the OCP bounds each hitch by
its own limit and keeps body circles of every unit clear of the obstacles. The missions start at rest;
a jackknife start is judged from the moment every hitch is back within its limit.

Goal poses are driven on the optimised route (one whole-mission trajectory of the whole chain, every
hitch within its bound); a jackknife recovery pulls a chain of more than one trailer nearly straight
(every hitch below a quarter of its limit) before it reverses again. What the planner does for one
trailer only, and refuses with more (a one-line error naming the key): the acados backend."""
    if weights:
        shipped = {m["scenario"]: m for m in rows}
        base = load_scenario(package_share("config", "scenarios", f"{WEIGHTED[0]}.yaml")).settings
        given = ", ".join(f"`{k}` {getattr(base, k):g}" for k in ("weight_position", "weight_yaw", "weight_hitch",
                                                                 "weight_steer_rate"))
        body += ("\n\n## The reversing missions with other weights\n\nOne `planner.*` weight scaled, "
                 f"everything else as shipped (the preset keeps the package's weights: {given}); the hitch is "
                 "the largest of every hitch after the start (after a jackknife start: once back within its "
                 "limit).\n\n" + weights_table(weights, shipped))
    if transients:
        at = sum(within(r["planned"]["path_max_error_m"], r["bound_m"]) and r["planned"]["success"]
                 for r in transients)
        headline += f"; transients {at}/{len(transients)} within 10 % of their bound"
        body += ("\n\n## Transients against the bound\n\nFrom a start on the circle with both hitches "
                 "straight. The bound is `tt-bound`: the smallest max path error any controller driving in one "
                 "direction reaches from the start, the whole chain within its limits (forward, the 14 m "
                 "chain's last axle runs off the circle until the hitches have built up, whatever the "
                 "controller does). Planned: the planner solves that problem from the start and tracks its "
                 "solution; unplanned: the preview reference puts the steady hitches at every stage from "
                 "the first.\n\n" + transient_table(transients))
    if fullstack:
        ok = sum(m["success"] for m in fullstack)
        headline += f"; full stack {ok}/{len(fullstack)}"
        body += ("\n\n## Through the full stack\n\n`tt-bringup` in lockstep: the PyBullet vehicle with one hitch "
                 "joint per trailer, the lidar on the first trailer, NDT (its pose: the first trailer's axle, "
                 "against which the NDT error is measured), perception and the planner node, which reads every "
                 "hitch from `joint_states`.\n\n" + fullstack_table(fullstack))
    if by_horizon:
        body += ("\n\n## The same missions at other horizons\n\n`planner.horizon_distance` [m of travel at "
                 "speed_max] replaced, everything else as shipped; the vehicle is 14 m (tractor front axle to the "
                 "last trailer's axle) with two trailers, 15 m with three.\n\n" + horizon_table(by_horizon))
    return headline, body


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.trailers", description=__doc__.splitlines()[0])
    parser.add_argument("--report", default=None, help="write trailers.md into this directory (docs/results)")
    parser.add_argument("--out", default=None, help="also write each mission's metrics.json here")
    args = parser.parse_args(argv)
    try:
        rows, by_horizon = run(Path(args.out) if args.out else None)
        transients = [measure(name) for name in TRANSIENTS]
        for row in transients:
            if args.out:
                (Path(args.out) / f"{row['scenario']}.json").write_text(json.dumps(row, indent=1))
            print(f"{row['scenario']} (transient): bound {cm(row['bound_m'])} cm, planned "
                  f"{cm(row['planned']['path_max_error_m'])} cm", file=sys.stderr, flush=True)
        weights = run_weights(Path(args.out) if args.out else None)
        fullstack = run_fullstack(Path(args.out) if args.out else None)
    except ConfigError as exc:
        print(f"trailers: error: {exc}", file=sys.stderr)
        return 2
    headline, body = report(rows, by_horizon, fullstack, transients, weights)
    print(headline)
    if args.report:
        write_report("trailers", "Two and three trailers (headless)", COMMAND, headline, body, Path(args.report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
