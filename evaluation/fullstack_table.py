"""The tables of a full-stack batch (``config/suites/fullstack.yaml``, ``make fullstack``): each
mission's result, and the CPU each process spent per simulated second."""

from __future__ import annotations

from tt_common.stack import stack_nodes
from evaluation.reports import cm

FULLSTACK_NOTE = ("Each scenario through tt-bringup: PyBullet world and lidar, NDT localization against "
                  "config/maps/yard.pcd, perception's obstacles, the NMPC planner, each node its own process. "
                  "Success is judged on the simulator's ground truth.")

PROCESSES = tuple(n.executable for n in stack_nodes("sim")) + ("tt-bringup",)
"""Every process of the simulated stack (tt_common/stack.py) and the launcher itself."""
OPTIONAL = ("tt-record",)
"""Processes of some runs only (the rosbag2 recorder): a column when a row has them."""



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
            f"{cm(m['final_position_error_m'])} | {cm(m['path_max_error_m'])} | "
            f"{'-' if clear is None else f'{clear:.2f}'} | {m['max_abs_hitch_rad']:.3f} / {m['hitch_limit_rad']} | "
            f"{cm(m['localization_rmse_m'])} / {cm(m['localization_max_m'])} | "
            f"{m['obstacles_detected']} / {m['obstacles_total']} | "
            f"{st.get('median') or float('nan'):.0f} / {st.get('p95') or float('nan'):.0f} | "
            f"{m['missed_deadlines']} | {m['real_time_factor']:.2f} |")
    return "\n".join(lines)


def cpu_table(rows: list[dict]) -> str:
    """CPU seconds each process spends per sim second (measured by tt-bringup from /proc): what
    bounds the real-time factor on this machine's two cores."""
    names = PROCESSES + tuple(p for p in OPTIONAL if any(p in (m.get("cpu_s_per_sim_s") or {}) for m in rows))
    lines = ["| scenario | " + " | ".join(names) + " | total |", "|---|" + "---|" * (len(names) + 1)]
    for m in rows:
        cpu = m.get("cpu_s_per_sim_s") or {}
        cells = [f"{cpu[p]:.3f}" if p in cpu else "-" for p in names]
        lines.append(f"| {m['scenario']} | " + " | ".join(cells) + f" | {sum(cpu.values()):.3f} |")
    return "\n".join(lines)
