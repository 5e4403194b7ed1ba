"""``tt-moving``: the moving-obstacle missions, headless and through the full stack (``make moving``,
docs/results/moving.md).

Headless, each mission runs three times: the planner told where each moving obstacle is and how fast
it goes (what the full stack's perception estimates), told only where it is (as if static), and told
nothing. Clearance is measured every step against the obstacle's true position. The full-stack runs
go through ``tt-bringup``: the PyBullet world moves the obstacle as a kinematic body, the lidar sees
it, perception tracks it and estimates its velocity, and the planner knows only that.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Sequence

from evaluation.reports import cm

HEADLESS = ("moving_crossing_backward", "moving_overtaking_forward", "moving_headon_forward")
FULLSTACK = ("fullstack_moving_crossing", "fullstack_moving_overtaking", "fullstack_moving_headon")
KNOWLEDGE_LABEL = {"velocity": "position + velocity", "position": "position only", "blind": "nothing"}



def _m(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def headless_rows() -> list[dict]:
    from evaluation.closed_loop import MOVER_KNOWLEDGE, run_closed_loop
    from evaluation.scenario import load_scenario
    from tt_common.resources import package_share

    rows = []
    for name in HEADLESS:
        scenario = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
        for knowledge in MOVER_KNOWLEDGE:
            metrics, _ = run_closed_loop(scenario, movers=knowledge)
            metrics["movers"] = knowledge
            metrics["safety_margin"] = scenario.settings.safety_margin
            rows.append(metrics)
            print(f"{name} ({knowledge}): {'success' if metrics['success'] else metrics['outcome']}, "
                  f"min clearance {_m(metrics['min_clearance_m'])} m", flush=True)
    return rows


def fullstack_rows(out: Path) -> list[dict]:
    from evaluation.processes import run_stopping_cleanly
    from tt_common.resources import find_executable, package_share

    rows = []
    for name in FULLSTACK:
        run_dir = out / name
        cmd = [find_executable("tt-bringup"), str(package_share("config", "scenarios", f"{name}.yaml")),
               "--out", str(run_dir), "--no-plots"]
        res = run_stopping_cleanly(cmd)
        metrics_file = run_dir / "metrics.json"
        if not metrics_file.is_file():
            raise RuntimeError(f"{name}: tt-bringup wrote no metrics (exit {res.returncode}): {res.stderr[-500:]}")
        metrics = json.loads(metrics_file.read_text())
        rows.append(metrics)
        print(f"{name}: {'success' if metrics['success'] else metrics['outcome']}, "
              f"min clearance {_m(metrics['min_clearance_m'])} m", flush=True)
    return rows


def headless_table(rows: list[dict]) -> str:
    lines = ["| scenario | planner told | success | outcome | min clearance [m] | path max [cm] | max hitch [rad] | "
             "mission time [s] |", "|---|---|---|---|---|---|---|---|"]
    for m in rows:
        lines.append(f"| {m['scenario']} | {KNOWLEDGE_LABEL[m['movers']]} | {'yes' if m['success'] else 'NO'} | "
                     f"{m['outcome']} | {_m(m['min_clearance_m'])} | {cm(m['path_max_error_m'])} | "
                     f"{m['max_abs_hitch_rad']:.3f} | {m['sim_time_s']:.1f} |")
    return "\n".join(lines)


def fullstack_table(rows: list[dict]) -> str:
    lines = ["| scenario | success | min clearance [m] | path max [cm] | final err [cm] | max hitch [rad] | "
             "tracked moving | centre err median / max [cm] | velocity err median / max [m/s] | "
             "mission time [s] | real-time factor |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in rows:
        pos = m.get("moving_position_error_m") or {}
        vel = m.get("moving_velocity_error_m_s") or {}
        lines.append(
            f"| {m['scenario']} | {'yes' if m['success'] else 'NO (' + m['outcome'] + ')'} | "
            f"{_m(m['min_clearance_m'])} | {cm(m['path_max_error_m'])} | {cm(m['final_position_error_m'])} | "
            f"{m['max_abs_hitch_rad']:.3f} | {m.get('moving_tracked', 0)} / {m.get('moving_total', 0)} | "
            f"{cm(pos.get('median'))} / {cm(pos.get('max'))} | {_m(vel.get('median'))} / {_m(vel.get('max'))} | "
            f"{m['sim_time_s']:.1f} | {m['real_time_factor']:.2f} |")
    return "\n".join(lines)


def report(headless: list[dict], fullstack: list[dict]) -> tuple[str, str]:
    """``(headline, body)`` of docs/results/moving.md."""
    aware = [m for m in headless if m["movers"] == "velocity"]
    blind = [m for m in headless if m["movers"] == "blind"]
    ok_h = sum(m["success"] for m in aware)
    ok_f = sum(m["success"] for m in fullstack)
    clear = [m["min_clearance_m"] for m in aware + fullstack if m["min_clearance_m"] is not None]
    margin = aware[0]["safety_margin"] if aware else 0.3
    headline = (f"{ok_h}/{len(aware)} headless, {ok_f}/{len(fullstack)} full-stack missions succeed; min clearance "
                f"to the moving body {min(clear):.2f} m (margin {margin:g} m); told nothing of it, "
                f"{sum(m['outcome'] == 'collision' for m in blind)}/{len(blind)} collide")
    body = "\n\n".join([
        "A cart crossing the lane of a reversing trailer, a cart overtaking at walking pace that cuts in ahead "
        "and walks on slower, and a vehicle coming head-on down a lane too narrow to pass that stops in it "
        "for 25 s (`config/scenarios/moving_*.yaml`, `fullstack_moving_*.yaml`; the obstacles' scripts are "
        "in the files). Clearance is between the vehicle's true rectangles and the obstacle's true circle "
        "at every control step; success needs the goal, no collision and the hitch within its limit.",
        "## Headless\n\nThe same mission with the planner told the obstacle's position and velocity every "
        "step (the default), only its position (as if it stood still), or nothing.\n\n" + headless_table(headless),
        "## Full stack in lockstep\n\nPyBullet moves the obstacle as a kinematic body; the planner knows it only "
        "from perception (a cluster tracked with a constant-velocity Kalman filter, published with its velocity "
        "arrow). Centre and velocity errors are perception's moving track against the truth at the scan's "
        "stamp (the largest velocity errors fall on the scripted instant stops and turns).\n\n"
        + fullstack_table(fullstack),
    ])
    return headline, body


def main(argv: Sequence[str] | None = None) -> int:
    from evaluation.cli import _Parser
    from evaluation.reports import write_report

    parser = _Parser(prog="tt-moving", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/moving", help="folder of the full-stack runs")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/moving.md (make: docs/results)")
    parser.add_argument("--headless-only", action="store_true", help="skip the full-stack runs")
    args = parser.parse_args(argv)
    if args.report and args.headless_only:
        parser.error("--report needs the full-stack runs (drop --headless-only)")
    headless = headless_rows()
    fullstack = [] if args.headless_only else fullstack_rows(Path(args.out))
    headline, body = report(headless, fullstack)
    print(headline)
    if args.report:
        write_report("moving", "Moving obstacles", "make moving", headline, body, Path(args.report))
    return 0 if all(m["success"] for m in headless if m["movers"] == "velocity") and \
        all(m["success"] for m in fullstack) else 1


if __name__ == "__main__":
    sys.exit(main())
