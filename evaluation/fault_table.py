"""The fault table of a batch (``config/suites/faults.yaml``, ``make faults``): each full-stack case
under a fault, judged succeeded / stopped safely / FAILED."""

from __future__ import annotations

HITCH_SAFE_RAD = 1.4
"""A fault run is safe without a hitch beyond this (the trailer's mechanical stop)."""


def verdict(m: dict | None) -> str:
    if not m:
        return "FAILED"          # the run crashed or timed out: nothing says the vehicle was safe
    safe = m["collisions"] == 0 and m["sim_contacts"] == 0 and m["max_abs_hitch_rad"] <= HITCH_SAFE_RAD
    if m["success"]:
        return "succeeded"
    return "stopped safely" if safe else "FAILED"


def fault_rows(rows: list[dict]) -> tuple[str, list[str]]:
    """The markdown table of a batch's fault cases and each case's verdict."""
    lines = ["| scenario | fault | verdict | final err [cm] | min clearance [m] | max hitch [rad] | stale ticks | "
             "localization max [cm] |", "|---|---|---|---|---|---|---|---|"]
    verdicts = []
    for r in rows:
        m = r["metrics"]
        v = verdict(m)
        verdicts.append(v)
        name, fault = r["labels"].get("scenario", r["case"]), r["fault"] or "none"
        if not m:
            lines.append(f"| {name} | `{fault}` | {v} ({r['outcome']}) | - | - | - | - | - |")
            continue
        clear, lmax = m["min_clearance_m"], m["localization_max_m"]
        lines.append(f"| {name} | `{fault}` | {v} | {100 * m['final_position_error_m']:.1f} | "
                     f"{'-' if clear is None else f'{clear:.2f}'} | {m['max_abs_hitch_rad']:.3f} | "
                     f"{m['stale_ticks']} | {'-' if lmax is None else f'{100 * lmax:.1f}'} |")
    return "\n".join(lines), verdicts
