"""Blocks of the shipped params files that are generated from the settings classes.

``config/nmpc_planner.yaml`` carries a ``planner:`` block with every :class:`NmpcSettings` field,
its default, its range and its docstring, and ``config/vehicle.yaml`` the vehicle; a test checks
that the shipped files hold exactly what this module prints (``python -m evaluation.config_files``
prints the planner block).
"""

from __future__ import annotations

import dataclasses

from nmpc_planner.ocp import SETTINGS_CHOICES, SETTINGS_CONCERNS, SETTINGS_RANGES, STRUCTURAL, NmpcSettings
from tt_common.fields import field_docs

PLANNER_BLOCK_START = "    # -- generated from NmpcSettings (python -m evaluation.config_files); a test checks it --"
PLANNER_BLOCK_END = "    # -- end of the generated block --"


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return "[" + ", ".join(_yaml_value(float(v)) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def planner_block() -> str:
    """The ``planner:`` block of ``config/nmpc_planner.yaml``, with its start and end markers."""
    docs = field_docs(NmpcSettings)
    defaults = NmpcSettings()
    lines = [PLANNER_BLOCK_START, "    planner:"]
    heading = {dataclasses.fields(c)[0].name: c for c in SETTINGS_CONCERNS}
    for f in dataclasses.fields(NmpcSettings):
        if f.name in heading:
            concern = heading[f.name]
            lines.append(f"      # {concern.__name__}: {' '.join(concern.__doc__.split())}")
        notes = []
        if f.name in SETTINGS_RANGES:
            lo, hi = SETTINGS_RANGES[f.name]
            notes.append(f"range [{lo:g}, {hi:g}]")
        if f.name in SETTINGS_CHOICES:
            notes.append("one of " + ", ".join(SETTINGS_CHOICES[f.name]))
        if f.name in STRUCTURAL:
            notes.append("read-only")
        note = f" ({'; '.join(notes)})" if notes else ""
        value = getattr(defaults, f.name)
        if value == ():     # an empty list is no ROS parameter value (rcl leaves it unset): shown, not set
            lines.append(f"      # {f.name}: [...]  # {docs[f.name]}{note}")
            continue
        lines.append(f"      {f.name}: {_yaml_value(value)}  # {docs[f.name]}{note}")
    lines.append(PLANNER_BLOCK_END)
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(planner_block(), end="")
