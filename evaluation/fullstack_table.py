"""Run the four full-stack scenarios through ``tt-bringup`` one after the other; print and
(optionally) write their report (docs/results/fullstack.md). ``make fullstack``."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Sequence

from tt_common.resources import package_share
from tt_common.stack import stack_nodes

SCENARIOS = ("fullstack_forward_loop", "fullstack_backward_loop", "fullstack_forward_obstacles",
             "fullstack_backward_obstacles")
FULLSTACK_NOTE = ("Each scenario through tt-bringup: PyBullet world and lidar, NDT localization against "
                  "config/maps/yard.pcd, perception's obstacles, the NMPC planner, each node its own process. "
                  "Success is judged on the simulator's ground truth.")

PROCESSES = tuple(n.executable for n in stack_nodes("sim")) + ("tt-bringup",)
"""Every process of the simulated stack (tt_common/stack.py) and the launcher itself."""


def _cm(v):
    return "-" if v is None else f"{100 * v:.1f}"


def table(rows: list[dict]) -> str:
    lines = ["| scenario | success | final err [cm] | path max [cm] | min clearance [m] | max hitch [rad] | "
             "localization RMSE / max [cm] | obstacles seen | solve median / p95 [ms] | missed deadlines | "
             "real-time factor |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in rows:
        st = m.get("solve_time_ms") or {}
        clear = m.get("min_clearance_m")
        lines.append(
            f"| {m['scenario']} | {'yes' if m['success'] else 'NO (' + m['outcome'] + ')'} | "
            f"{_cm(m['final_position_error_m'])} | {_cm(m['path_max_error_m'])} | "
            f"{'-' if clear is None else f'{clear:.2f}'} | {m['max_abs_hitch_rad']:.3f} / {m['hitch_limit_rad']} | "
            f"{_cm(m['localization_rmse_m'])} / {_cm(m['localization_max_m'])} | "
            f"{m['obstacles_detected']} / {m['obstacles_total']} | "
            f"{st.get('median') or float('nan'):.0f} / {st.get('p95') or float('nan'):.0f} | "
            f"{m['missed_deadlines']} | {m['real_time_factor']:.2f} |")
    return "\n".join(lines)


def cpu_table(rows: list[dict]) -> str:
    """CPU seconds each process spends per sim second (measured by tt-bringup from /proc): what
    bounds the real-time factor on this machine's two cores."""
    lines = ["| scenario | " + " | ".join(PROCESSES) + " | total |", "|---|" + "---|" * (len(PROCESSES) + 1)]
    for m in rows:
        cpu = m.get("cpu_s_per_sim_s") or {}
        cells = [f"{cpu[p]:.3f}" if p in cpu else "-" for p in PROCESSES]
        lines.append(f"| {m['scenario']} | " + " | ".join(cells) + f" | {sum(cpu.values()):.3f} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.fullstack_table", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/fullstack")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/fullstack.md (make: docs/results)")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    parser.add_argument("--realtime", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    bringup = str(Path(sys.executable).parent / "tt-bringup")
    for name in args.scenarios:
        scenario = package_share("config", "scenarios", f"{name}.yaml")
        out = Path(args.out) / name
        cmd = [bringup, str(scenario), "--out", str(out), "--wall-timeout", "1800"]
        if args.realtime:
            cmd.append("--realtime")
        print(f"== {name}", flush=True)
        subprocess.run(cmd, check=False)
        metrics = out / "metrics.json"
        if not metrics.is_file():
            print(f"{name}: no metrics.json written", file=sys.stderr)
            return 1
        rows.append(json.loads(metrics.read_text()))
    text = (table(rows) + f"\n\n(`make fullstack{'-realtime' if args.realtime else ''}`, "
            f"{'paced at wall-clock time' if args.realtime else 'as fast as possible'}, lockstep; this machine, "
            "2 cores.) CPU seconds per sim second of each process while the sim ran (from /proc):\n\n"
            + cpu_table(rows))
    print(text)
    if args.report:
        from evaluation.reports import write_report
        name = "fullstack-realtime" if args.realtime else "fullstack"
        rtf = [r["real_time_factor"] for r in rows if r.get("real_time_factor")]
        paths = [r["path_max_error_m"] for r in rows if r.get("path_max_error_m") is not None]
        head = (f"{sum(r['success'] for r in rows)}/{len(rows)} full-stack missions succeed, "
                f"{sum(r['collisions'] for r in rows)} collisions, "
                f"{sum(r['missed_deadlines'] for r in rows)} missed deadlines, real-time factor "
                f"{min(rtf):.2f}-{max(rtf):.2f}" + (f", path max {100 * max(paths):.1f} cm" if paths else ""))
        write_report(name, "Full stack in " + ("real time" if args.realtime else "lockstep"), f"make {name}", head,
                     FULLSTACK_NOTE + "\n\n" + text, Path(args.report))
    return 0 if all(r["success"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
