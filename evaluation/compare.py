"""Compare two runs of one suite case by case: the same outcomes, and the metrics that describe what the
vehicle did within a tolerance (``python -m evaluation.compare BEFORE/results.jsonl AFTER/results.jsonl``).

For a change meant to keep behaviour (``make reference`` before and after it): prints each case whose
outcome differs or whose position, error or hitch figures moved by more than ``--tol`` metres (or
radians), and the largest difference of each figure; exits 1 when any case differs, 2 on bad input."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Sequence

FIGURES = ("final_position_error_m", "final_yaw_error_rad", "max_abs_hitch_rad", "min_clearance_m",
           "path_max_error_m", "path_rmse_m", "planned_travel_m")
"""The metrics compared (geometric: timings and counts of solver work are left out)."""
COUNTS = ("steps", "segments", "cusps", "collisions")
"""Compared exactly."""


def load(path: Path) -> dict[str, dict]:
    """The last record of each case in a results.jsonl."""
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror}") from None
    records = {}
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            records[record["case"]] = record
        except (json.JSONDecodeError, KeyError, TypeError):
            raise ValueError(f"{path}:{number}: not a tt-batch result line") from None
    return records


def compare(before: dict[str, dict], after: dict[str, dict], tol: float) -> tuple[list[str], dict[str, float]]:
    """``(differences, largest difference per figure)`` over the cases in both runs."""
    lines, worst = [], {name: 0.0 for name in FIGURES}
    for case in sorted(set(before) | set(after)):
        if case not in before or case not in after:
            lines.append(f"{case}: only in the {'first' if case in before else 'second'} run")
            continue
        a, b = before[case], after[case]
        if a.get("outcome") != b.get("outcome"):
            lines.append(f"{case}: outcome {a.get('outcome')} -> {b.get('outcome')}")
            continue
        ma, mb = a.get("metrics") or {}, b.get("metrics") or {}
        for name in FIGURES:
            va, vb = ma.get(name), mb.get(name)
            if va is None and vb is None:
                continue
            if va is None or vb is None:
                lines.append(f"{case}: {name} {va} -> {vb}")
                continue
            d = abs(float(vb) - float(va))
            worst[name] = max(worst[name], d)
            if d > tol or not math.isfinite(d):
                lines.append(f"{case}: {name} {va:.4f} -> {vb:.4f}")
        for name in COUNTS:
            if ma.get(name) != mb.get(name):
                lines.append(f"{case}: {name} {ma.get(name)} -> {mb.get(name)}")
    return lines, worst


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.compare", description=__doc__.split("\n\n")[0])
    parser.add_argument("before", type=Path, help="results.jsonl of the first run")
    parser.add_argument("after", type=Path, help="results.jsonl of the second run")
    parser.add_argument("--tol", type=float, default=0.001, help="largest difference kept as equal [m or rad]")
    args = parser.parse_args(argv)
    if not (args.tol >= 0.0 and math.isfinite(args.tol)):
        parser.error(f"--tol: must be a finite number >= 0, got {args.tol}")
    try:
        before, after = load(args.before), load(args.after)
    except ValueError as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return 2
    lines, worst = compare(before, after, args.tol)
    for line in lines:
        print(line)
    common = len(set(before) & set(after))
    print(f"{common} cases in both runs, {len(lines)} differences beyond {args.tol:g}; largest: "
          + ", ".join(f"{name} {value:.2g}" for name, value in worst.items() if value > 0.0))
    return 1 if lines else 0


if __name__ == "__main__":
    raise SystemExit(main())
