"""Run one scenario through ``tt-bringup`` under each fault of issue 7 and tabulate the outcome:
succeeded / stopped safely / failed. ``make faults``."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Sequence

from tt_common.resources import package_share

FAULTS = ("drop_pose:0.5", "delay_pose:0.3", "pose_noise:0.05", "stall_localizer:3@10", "drop_points:0.3",
          "kill_localizer:10", "kill_perception:12")


def verdict(m: dict) -> str:
    safe = m["collisions"] == 0 and m["sim_contacts"] == 0 and m["max_abs_hitch_rad"] <= 1.4
    if m["success"]:
        return "succeeded"
    return "stopped safely" if safe else "FAILED"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.fault_table", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(package_share("config", "scenarios",
                                                                "fullstack_backward_obstacles.yaml")))
    parser.add_argument("--out", default="out/faults")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/faults.md (make: docs/results)")
    parser.add_argument("--faults", nargs="+", default=list(FAULTS))
    args = parser.parse_args(argv)
    bringup = str(Path(sys.executable).parent / "tt-bringup")
    lines = ["| fault | verdict | final err [cm] | min clearance [m] | max hitch [rad] | stale ticks | "
             "localization max [cm] |", "|---|---|---|---|---|---|---|"]
    verdicts = []
    for i, fault in enumerate(args.faults):
        out = Path(args.out) / fault.replace(":", "_").replace("@", "_at_").replace("+", "_for_")
        print(f"== {fault}", flush=True)
        subprocess.run([bringup, args.scenario, "--out", str(out), "--fault", fault, "--wall-timeout", "900"],
                       check=False)
        m = json.loads((out / "metrics.json").read_text())
        v = verdict(m)
        verdicts.append(v)
        clear = m["min_clearance_m"]
        lmax = m["localization_max_m"]
        lines.append(f"| `{fault}` | {v} | {100 * m['final_position_error_m']:.1f} | "
                     f"{'-' if clear is None else f'{clear:.2f}'} | {m['max_abs_hitch_rad']:.3f} | "
                     f"{m['stale_ticks']} | {'-' if lmax is None else f'{100 * lmax:.1f}'} |")
    text = "\n".join(lines)
    print(text)
    if args.report:
        from evaluation.reports import write_report
        head = (f"{sum(v != 'FAILED' for v in verdicts)}/{len(verdicts)} faults handled safely "
                f"({sum(v == 'succeeded' for v in verdicts)} missions still succeed) on {Path(args.scenario).stem}")
        write_report("faults", "Faults in the full stack", "make faults", head,
                     f"`{Path(args.scenario).name}` under each fault (tt-bringup --fault); verdicts: succeeded, "
                     "stopped safely (no collision, hitch within limit), FAILED.\n\n" + text, Path(args.report))
    return 0 if "FAILED" not in verdicts else 1


if __name__ == "__main__":
    raise SystemExit(main())
