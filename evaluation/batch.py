"""``tt-batch SUITE.yaml --out DIR``: many missions, each in its own process, on a local pool or a
Ray cluster, into one results file and one summary table.

A suite (``config/suites/*.yaml``, format in docs/scenarios.md) lists cases: scenario files, seeded
random obstacle fields, grids over scenario keys, each headless (``tt-headless``) or on the full
stack (``tt-bringup``), optionally under faults. Every case runs as a subprocess in
``DIR/cases/<id>/`` (its scenario file, its log, its ``metrics.json``); a case that crashes or
outlives its timeout is recorded with that outcome and the batch goes on. Each finished case is
one line of ``DIR/results.jsonl``; a second run with the same ``--out`` skips the cases already
there (``--retry-failed`` runs crashed and timed-out ones again). Full-stack cases reserve a ROS
domain id of their own (``evaluation.domains``), so cases running side by side never see each other.

Exit status: 0 when the suite's summary passes, 1 when it does not, 2 on a bad suite.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import yaml

from evaluation.cli import _Parser
from evaluation.processes import stop_group
from evaluation.scenario import parse_scenario
from tt_common.errors import ConfigError, check_keys, read_yaml_mapping
from tt_common.resources import package_share
from evaluation.reports import cm

MODES = ("headless", "fullstack")
SUITE_KEYS = ("suite", "description", "mode", "timeout", "realtime", "record", "workers", "report", "cases")
CASE_KEYS = ("scenario", "fields", "goals", "courses", "tight", "mode", "set", "grid", "faults", "timeout", "realtime", "record", "name",
             "goal_pose", "navigate")
REPORT_KEYS = ("name", "title", "command", "summary")
SEEDED = ("fields", "goals", "courses", "tight")
"""The kinds of seeded cases a suite may generate."""
FAILED = ("crash", "wall_timeout")
"""Outcomes of a case whose process did not end with its own verdict (a mission's own "timeout",
its max_time of sim time run out, is a verdict)."""
BRINGUP_GRACE = 60.0
"""A full-stack case gets ``--wall-timeout TIMEOUT`` and is killed only this much later: tt-bringup
ends a run that outlasts its wall timeout itself, with its metrics."""
DEFAULT_TIMEOUT = 1800.0
CASES_MAX = 100000


@dataclass(frozen=True)
class Case:
    id: str
    mode: str
    scenario: dict = field(hash=False)
    fault: str | None = None
    realtime: bool = False
    timeout: float = DEFAULT_TIMEOUT
    labels: dict = field(default_factory=dict, hash=False)
    """What the summary groups by: the scenario, the field's seed and direction, the grid values."""
    record: bool = False
    """Full stack: record a rosbag2 of the run (``tt-bringup --record``)."""
    goal_pose: bool = False
    """Full stack: send the goal on ``goal_pose`` as RViz does, not as a parameter (``tt-bringup --goal-pose``)."""
    navigate: bool = False
    """Full stack: send the goal as a navigate_to_pose action goal, as a Nav2 client does (``tt-bringup --navigate``)."""

    def as_dict(self) -> dict:
        return {"id": self.id, "mode": self.mode, "scenario": self.scenario, "fault": self.fault,
                "realtime": self.realtime, "record": self.record, "timeout": self.timeout, "labels": self.labels,
                "goal_pose": self.goal_pose, "navigate": self.navigate}


@dataclass
class Suite:
    name: str
    cases: list[Case]
    report: dict | None = None
    source: str = ""
    description: str = ""
    workers: int | None = None
    """Cases at a time unless the command line says otherwise (1: the report measures timings)."""


# -- reading a suite ------------------------------------------------------------------------------
def _scenario_file(name: str, base: Path) -> Path:
    """A scenario by name (``config/scenarios/<name>.yaml``) or by path (relative to the suite)."""
    if name.endswith((".yaml", ".yml")):
        p = Path(name)
        return p if p.is_absolute() else base / p
    return package_share("config", "scenarios", f"{name}.yaml")


def _absolute_files(data: dict, base: Path) -> dict:
    """The scenario mapping with its file references (a waypoint file, a world YAML) made absolute,
    so that the copy written into the case's folder reads the same files."""
    data = copy.deepcopy(data)
    path = data.get("path")
    if isinstance(path, dict) and isinstance(path.get("file"), str) and not Path(path["file"]).is_absolute():
        path["file"] = str((base / path["file"]).resolve())
    world = data.get("world")
    if isinstance(world, str) and world.endswith((".yaml", ".yml")) and not Path(world).is_absolute():
        data["world"] = str((base / world).resolve())
    return data


def _set_key(data: dict, dotted: str, value: Any, where: str) -> None:
    """``planner.safety_margin: 0.3`` into the scenario mapping (sections are created as needed)."""
    keys = dotted.split(".")
    node = data
    for k in keys[:-1]:
        node = node.setdefault(k, {})
        if not isinstance(node, dict):
            raise ConfigError(f"{where}: {dotted}: {k!r} is not a section of the scenario")
    node[keys[-1]] = value


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=+-]+", "_", text).strip("_") or "case"


def _positive(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{where}: expected a positive number of seconds, got {value!r}")
    return float(value)


def _seeded_cases(spec: Any, where: str, kind: str) -> list[tuple[str, dict, dict]]:
    """``fields: {seeds: [first, end), directions: [...]}`` (a seeded random obstacle field per seed and
    direction, :mod:`evaluation.fields`) or ``goals: {...}`` (a seeded random goal pose,
    :mod:`evaluation.goals`)."""
    if kind == "courses":
        return _course_cases(spec, where)
    if kind == "tight":
        return _tight_cases(spec, where)
    if kind == "fields":
        from evaluation.fields import field as make
        allowed, label = ("forward", "backward"), "field"
    else:
        from evaluation.goals import DIRECTIONS as allowed, goal_case as make
        label = "goal"
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where}: expected {{seeds: [first, end], directions: [{', '.join(allowed)}]}}")
    extra: dict = {}
    if kind == "fields":        # another vehicle: a preset, the field scaled to it
        check_keys(spec, ("seeds", "directions", "vehicle_params", "scale"), where, required=("seeds",))
        extra = _field_options(spec, where)
    else:
        check_keys(spec, ("seeds", "directions"), where, required=("seeds",))
    seeds = _seeds(spec["seeds"], f"{where}.seeds")
    directions = spec.get("directions", ["forward", "backward"])
    if not isinstance(directions, list) or not directions or any(d not in allowed for d in directions):
        raise ConfigError(f"{where}.directions: expected a list of {' / '.join(allowed)}, got {directions!r}")
    out = []
    for d in directions:
        for seed in range(*seeds):
            data = make(seed, d, **extra)
            out.append((data["name"], data, {label: data["name"], "seed": seed, "direction": d,
                                             "obstacles": len(data["obstacles"])}))
    return out


def _tight_cases(spec: Any, where: str) -> list[tuple[str, dict, dict]]:
    """``tight: {seeds: [first, end), kinds: [lane, bay, shift], vehicle_params: PRESET}``: seeded
    tight-space goals (:mod:`evaluation.tight`), the paper's vehicle or a preset."""
    from evaluation.tight import KINDS, tight_case
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where}: expected {{seeds: [first, end], kinds: [{', '.join(KINDS)}]}}")
    check_keys(spec, ("seeds", "kinds", "vehicle_params"), where, required=("seeds",))
    seeds = _seeds(spec["seeds"], f"{where}.seeds")
    kinds = spec.get("kinds", list(KINDS))
    if not isinstance(kinds, list) or not kinds or any(k not in KINDS for k in kinds):
        raise ConfigError(f"{where}.kinds: expected a list of {' / '.join(KINDS)}, got {kinds!r}")
    preset = spec.get("vehicle_params")
    if preset is not None and (not isinstance(preset, str) or not preset.strip()):
        raise ConfigError(f"{where}.vehicle_params: expected a preset file, got {preset!r}")
    vehicle = "paper" if preset is None else Path(preset).stem
    out = []
    for kind in kinds:
        for seed in range(*seeds):
            data = tight_case(seed, kind, preset)
            if preset is not None:
                data["name"] += f"_{vehicle}"
            out.append((data["name"], data, {"tight": data["name"], "seed": seed, "kind": kind, "vehicle": vehicle,
                                             "obstacles": len(data["obstacles"])}))
    return out


def _field_options(spec: Mapping, where: str) -> dict:
    """``vehicle_params`` and ``scale`` of a ``fields`` case (:func:`evaluation.fields.field`); the case's
    ``set`` changes planner settings over the preset's."""
    from evaluation.scenario import preset_names

    if "vehicle_params" not in spec:
        if "scale" in spec:
            raise ConfigError(f"{where}.scale: goes with vehicle_params (a preset)")
        return {}
    preset = spec["vehicle_params"]
    if preset not in preset_names():
        raise ConfigError(f"{where}.vehicle_params: one of {', '.join(preset_names())}, got {preset!r}")
    return {"vehicle_params": preset, "scale": _positive(spec.get("scale", 1.0), f"{where}.scale")}


def _course_cases(spec: Any, where: str) -> list[tuple[str, dict, dict]]:
    """``courses: {seeds: [first, end), directions: [...], offsets: [[m, deg, deg], ...], vehicle_params:
    preset, speed: m/s}``: a seeded random course per seed, direction and start offset, driven
    steering-only by the preset (:mod:`evaluation.courses`)."""
    from evaluation.courses import course_case
    from evaluation.scenario import preset_names

    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where}: expected {{seeds: [first, end], directions: [...], offsets: [...], "
                          f"vehicle_params: ..., speed: ...}}")
    check_keys(spec, ("seeds", "directions", "offsets", "vehicle_params", "speed"), where, required=("seeds",))
    seeds = _seeds(spec["seeds"], f"{where}.seeds")
    directions = spec.get("directions", ["forward", "backward"])
    if not isinstance(directions, list) or not directions or any(d not in ("forward", "backward") for d in directions):
        raise ConfigError(f"{where}.directions: expected a list of forward / backward, got {directions!r}")
    offsets = spec.get("offsets", [[0.0, 0.0, 0.0]])
    if (not isinstance(offsets, list) or not offsets
            or any(not isinstance(o, list) or len(o) != 3 or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                                   for v in o) for o in offsets)):
        raise ConfigError(f"{where}.offsets: expected a list of [lateral m, heading deg, hitch deg], got {offsets!r}")
    preset = spec.get("vehicle_params", "paper")
    if preset not in preset_names():
        raise ConfigError(f"{where}.vehicle_params: one of {', '.join(preset_names())}, got {preset!r}")
    speed = spec.get("speed")
    if speed is not None:
        speed = _positive(speed, f"{where}.speed")
    out = []
    for d in directions:
        for offset in offsets:
            for seed in range(*seeds):
                data = course_case(seed, d, [float(v) for v in offset], preset, speed)
                out.append((data["name"], data, {"course": data["name"], "seed": seed, "direction": d,
                                                 "offset": "/".join(f"{float(v):g}" for v in offset),
                                                 "vehicle_params": preset, "speed": data["speed"]}))
    return out


def _seeds(seeds: Any, where: str) -> tuple[int, int]:
    if (not isinstance(seeds, list) or len(seeds) != 2 or not all(isinstance(s, int) and not isinstance(s, bool)
                                                                    for s in seeds)
            or not 0 <= seeds[0] < seeds[1] or seeds[1] - seeds[0] > CASES_MAX):
        raise ConfigError(f"{where}: expected [first, end] integers with 0 <= first < end "
                          f"(at most {CASES_MAX} seeds), got {seeds!r}")
    return seeds[0], seeds[1]


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{where}: expected true or false, got {value!r}")
    return value


def _expand(entry: Any, i: int, defaults: dict, base: Path, where: str) -> list[Case]:
    where = f"{where}: cases[{i}]"
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where}: expected a mapping with scenario:, fields:, goals:, courses: or tight:, got {entry!r}")
    check_keys(entry, CASE_KEYS, where)
    if sum(key in entry for key in ("scenario", *SEEDED)) != 1:
        raise ConfigError(f"{where}: give exactly one of scenario: (a name or a file), fields:, goals:, courses: and tight:")
    mode = entry.get("mode", defaults["mode"])
    if mode not in MODES:
        raise ConfigError(f"{where}.mode: must be one of {', '.join(MODES)}, got {mode!r}")
    timeout = _positive(entry.get("timeout", defaults["timeout"]), f"{where}.timeout")
    realtime = _flag(entry.get("realtime", defaults["realtime"]), f"{where}.realtime")
    # a suite's record: true is the default of its full-stack cases; a headless one asking for it is refused
    record = _flag(entry.get("record", defaults["record"] and mode == "fullstack"), f"{where}.record")
    if record and mode != "fullstack":
        raise ConfigError(f"{where}.record: recording needs mode: fullstack (a rosbag2 of the ROS stack)")
    goal_pose = _flag(entry.get("goal_pose", False), f"{where}.goal_pose")
    if goal_pose and mode != "fullstack":
        raise ConfigError(f"{where}.goal_pose: a goal on goal_pose needs mode: fullstack (the planner node)")
    navigate = _flag(entry.get("navigate", False), f"{where}.navigate")
    if navigate and (mode != "fullstack" or goal_pose):
        raise ConfigError(f"{where}.navigate: a navigate_to_pose goal needs mode: fullstack, and not goal_pose too")
    seeded = next((key for key in SEEDED if key in entry), None)
    if seeded is not None:
        bases = _seeded_cases(entry[seeded], f"{where}.{seeded}", seeded)
    else:
        name = entry["scenario"]
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"{where}.scenario: expected a scenario name or a YAML path, got {name!r}")
        path = _scenario_file(name, base)
        data = _absolute_files(read_yaml_mapping(path), path.parent)
        label = entry.get("name", data.get("name", path.stem))
        bases = [(str(label), data, {"scenario": str(label)})]
    fixed = entry.get("set", {})
    grid = entry.get("grid", {})
    for key, value in (("set", fixed), ("grid", grid)):
        if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
            raise ConfigError(f"{where}.{key}: expected a mapping of scenario keys (planner.horizon: ...)")
    for k, values in grid.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.grid.{k}: expected a non-empty list of values, got {values!r}")
    faults = entry.get("faults", [None])
    if not isinstance(faults, list) or not faults:
        raise ConfigError(f"{where}.faults: expected a non-empty list (none = no fault), got {faults!r}")
    faults = [None if f in (None, "none") else f for f in faults]
    if mode != "fullstack" and any(faults):
        raise ConfigError(f"{where}.faults: faults need mode: fullstack (they act on the ROS stack)")
    from evaluation.bringup import parse_fault

    for f in faults:
        if f is not None:
            try:
                parse_fault(str(f))
            except ConfigError as exc:
                raise ConfigError(f"{where}.faults: {exc}") from None
    combos = [dict(zip(grid, values)) for values in itertools.product(*grid.values())] if grid else [{}]
    cases = []
    for label, data, labels in bases:
        for combo in combos:
            scenario = copy.deepcopy(data)
            for k, v in {**fixed, **combo}.items():
                _set_key(scenario, k, v, where)
            suffix = "".join(f"+{k}={v}" for k, v in combo.items())
            for fault in faults:
                case_id = _safe(label + suffix + (f"+{fault}" if fault else ""))
                parse_scenario(scenario, source=f"{where} ({case_id})", base_dir=base)
                cases.append(Case(case_id, mode, scenario, fault, realtime, timeout,
                                  {**labels, **combo, "fault": fault}, record, goal_pose, navigate))
    return cases


def load_suite(path: str | Path) -> Suite:
    """Read, expand and validate a suite file; every case's scenario is checked before anything runs."""
    path = Path(path)
    return parse_suite(read_yaml_mapping(path), str(path), path.parent)


def parse_suite(data: Mapping[str, Any], where: str, base: Path) -> Suite:
    """A suite mapping (the YAML structure) expanded into its cases; ``base``: where relative
    scenario paths start."""
    check_keys(data, SUITE_KEYS, where, required=("suite", "cases"))
    name = data["suite"]
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{where}: suite: expected a name, got {name!r}")
    mode = data.get("mode", "headless")
    if mode not in MODES:
        raise ConfigError(f"{where}: mode: must be one of {', '.join(MODES)}, got {mode!r}")
    defaults = {"mode": mode, "timeout": _positive(data.get("timeout", DEFAULT_TIMEOUT), f"{where}: timeout"),
                **{k: _flag(data.get(k, False), f"{where}: {k}") for k in ("realtime", "record")}}
    report = data.get("report")
    if report is not None:
        if not isinstance(report, Mapping):
            raise ConfigError(f"{where}: report: expected {{name, title, command, summary}}")
        check_keys(report, REPORT_KEYS, f"{where}: report", required=("name", "title", "command"))
        report = dict(report)
        if report.get("summary", "cases") not in SUMMARIES:
            raise ConfigError(f"{where}: report.summary: must be one of {', '.join(SUMMARIES)}, "
                              f"got {report['summary']!r}")
    entries = data["cases"]
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f"{where}: cases: expected a non-empty list")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{where}: description: expected text, got {description!r}")
    cases = [c for i, e in enumerate(entries) for c in _expand(e, i, defaults, base, where)]
    seen: set[str] = set()
    for c in cases:
        if c.id in seen:
            raise ConfigError(f"{where}: case {c.id!r} appears twice (give one of them a name:)")
        seen.add(c.id)
    if len(cases) > CASES_MAX:
        raise ConfigError(f"{where}: {len(cases)} cases, more than {CASES_MAX}")
    workers = data.get("workers")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"{where}: workers: expected an integer >= 1, got {workers!r}")
    return Suite(name, cases, report, where, description.strip(), workers)


# -- running one case -----------------------------------------------------------------------------
def case_command(case: Mapping, scenario_file: Path, out: Path) -> list[str]:
    """The subprocess of a case: tt-headless or tt-bringup from this interpreter's environment."""
    bin_dir = Path(sys.executable).parent
    if case["mode"] == "headless":
        return [str(bin_dir / "tt-headless"), str(scenario_file), "--out", str(out), "--quiet", "--no-plots"]
    cmd = [str(bin_dir / "tt-bringup"), str(scenario_file), "--out", str(out), "--no-plots",
           "--wall-timeout", f"{case['timeout']:g}"]
    if case.get("fault"):
        cmd += ["--fault", str(case["fault"])]
    if case.get("realtime"):
        cmd.append("--realtime")
    if case.get("record"):
        cmd.append("--record")
    if case.get("goal_pose"):
        cmd.append("--goal-pose")
    if case.get("navigate"):
        cmd.append("--navigate")
    return cmd


def run_case(case: Mapping, root: str) -> dict:
    """Run one case in its own process; its row for results.jsonl. Never raises for the case's sake:
    a crash or a timeout is the row's outcome. Runs on the machine that executes it (a Ray worker
    too): the row carries the metrics, so a cluster needs no shared folder."""
    folder = Path(root) / "cases" / case["id"]
    folder.mkdir(parents=True, exist_ok=True)
    scenario_file = folder / "scenario.yaml"
    scenario_file.write_text(yaml.safe_dump(case["scenario"], sort_keys=False), encoding="utf-8")
    out = folder / "run"
    metrics_file = out / "metrics.json"
    if metrics_file.exists():
        metrics_file.unlink()          # a stale one from an interrupted earlier run must not count
    t0 = time.monotonic()
    outcome, code, detail = None, None, ""
    with open(folder / "case.log", "w", encoding="utf-8") as log:
        try:
            proc = subprocess.Popen(case_command(case, scenario_file, out), stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=True, env=_case_env())
        except OSError as exc:
            outcome, detail = "crash", f"could not start: {exc}"
        else:
            limit = case["timeout"] + (BRINGUP_GRACE if case["mode"] == "fullstack" else 0.0)
            try:
                code = proc.wait(timeout=limit)
            except subprocess.TimeoutExpired:
                stop_group(proc)
                outcome, detail = "wall_timeout", f"still running after {limit:g} s wall: stopped"
            except BaseException:
                stop_group(proc, grace=10.0)
                raise
    metrics = None
    if outcome is None:
        if code in (0, 1) and metrics_file.is_file():
            metrics = json.loads(metrics_file.read_text())
            outcome = metrics.get("outcome", "goal" if metrics.get("success") else "failed")
        else:
            outcome = "crash"
            tail = (folder / "case.log").read_text(errors="replace").strip().splitlines()[-3:]
            detail = f"exit status {code}" + (": " + " | ".join(tail) if tail else "")
    return _row(case, outcome, metrics, code, detail, round(time.monotonic() - t0, 2), os.uname().nodename)


def _row(case: Mapping, outcome: str, metrics: dict | None = None, exit_code: int | None = None, detail: str = "",
         wall_s: float | None = None, host: str | None = None) -> dict:
    """One line of results.jsonl."""
    return {"case": case["id"], "mode": case["mode"], "fault": case.get("fault"), "labels": case.get("labels", {}),
            "outcome": outcome, "success": bool(metrics and metrics.get("success")), "exit_code": exit_code,
            "detail": detail, "wall_s": wall_s, "host": host, "metrics": metrics}


def _case_env() -> dict:
    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    return env


# -- where cases run ------------------------------------------------------------------------------
def run_local(cases: Sequence[Case], root: Path, workers: int, on_row: Callable[[dict], None]) -> None:
    """A pool of ``workers`` threads, each waiting on one case's process at a time."""
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_case, c.as_dict(), str(root)) for c in cases]
        try:
            for f in as_completed(futures):
                on_row(f.result())
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def run_ray(cases: Sequence[Case], root: Path, address: str, on_row: Callable[[dict], None]) -> None:
    """The same cases as Ray tasks (one CPU each) on the cluster at ``address`` (``auto``: the one
    this machine belongs to; ``local``: a new instance on this machine for this batch only). The
    workers need this package installed at the same paths."""
    import ray

    local = {"num_cpus": os.cpu_count() or 1} if address == "local" else {}
    ray.init(address=address, include_dashboard=False, log_to_driver=False, **local)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_case)
        pending = {remote.remote(c.as_dict(), str(root.resolve())): c.as_dict() for c in cases}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            case = pending.pop(done[0])
            try:
                row = ray.get(done[0])
            except Exception as exc:        # the worker died (out of memory, node lost): that case's outcome
                row = _row(case, "crash", detail=f"ray: {exc!r}"[:500])
            on_row(row)
    finally:
        ray.shutdown()


def read_results(path: Path) -> dict[str, dict]:
    """The rows of a results.jsonl by case id (a torn last line from an interrupted run is ignored)."""
    rows: dict[str, dict] = {}
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[row["case"]] = row
    return rows


# -- summaries ------------------------------------------------------------------------------------

def summary_cases(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    """One row per case, and the success rate per grid value when the suite has a grid."""
    lines = ["| case | outcome | final err [cm] | path max [cm] | min clearance [m] | max hitch [rad] | wall [s] |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["metrics"] or {}
        clear = m.get("min_clearance_m")
        hitch = m.get("max_abs_hitch_rad")
        lines.append(f"| {r['case']} | {r['outcome']} | {cm(m.get('final_position_error_m'))} | "
                     f"{cm(m.get('path_max_error_m'))} | {'-' if clear is None else f'{clear:.2f}'} | "
                     f"{'-' if hitch is None else f'{hitch:.3f}'} | {r['wall_s'] if r['wall_s'] is not None else '-'} |")
    ok = sum(r["success"] for r in rows)
    head = f"{ok}/{len(rows)} cases succeed, {sum((r['metrics'] or {}).get('collisions', 0) for r in rows)} collisions"
    failed = [r for r in rows if r["outcome"] in FAILED]
    if failed:
        head += f", {len(failed)} crashed or timed out"
    return "\n".join(lines), head, ok == len(rows)


def summary_fields(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    from evaluation.fields import field_row, fields_table, percent, summarize

    runs = [field_row(r) for r in rows]
    summary = summarize(runs)
    text = fields_table(runs)
    total = sum(s["fields"] for s in summary.values())
    head = (f"{sum(r['success'] for r in runs)}/{total} seeded random obstacle fields succeed (" + ", ".join(
        f"{d} {percent(s['success_rate'])}" for d, s in summary.items()) + f"), "
        f"{sum(s['collisions'] for s in summary.values())} collisions, "
        f"{sum(s['hitch_violations'] for s in summary.values())} hitch violations")
    ok = all(s["success_rate"] >= 0.95 and s["collisions"] == 0 and s["hitch_violations"] == 0
             for s in summary.values())
    return text, head, ok


def summary_fullstack(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    from evaluation.fullstack_table import FULLSTACK_NOTE, cpu_table, table

    metrics = [r["metrics"] for r in rows if r["metrics"]]
    realtime = any(r["metrics"] and r["metrics"].get("realtime") for r in rows)
    pace = "paced at wall-clock time" if realtime else "as fast as possible, lockstep"
    if any(r["metrics"] and r["metrics"].get("recorded") for r in rows):
        pace += ", recording a rosbag2 (tt-bringup --record)"
    text = (FULLSTACK_NOTE + "\n\n" + table(metrics) + f"\n\n({pace}; one case at a time.) CPU seconds per sim "
            "second of each process while the sim ran (from /proc):\n\n" + cpu_table(metrics))
    rtf = [m["real_time_factor"] for m in metrics if m.get("real_time_factor")]
    paths = [m["path_max_error_m"] for m in metrics if m.get("path_max_error_m") is not None]
    head = (f"{sum(m['success'] for m in metrics)}/{len(rows)} full-stack missions succeed, "
            f"{sum(m['collisions'] for m in metrics)} collisions, "
            f"{sum(m['missed_deadlines'] for m in metrics)} missed deadlines"
            + (f", real-time factor {min(rtf):.2f}-{max(rtf):.2f}" if rtf else "")
            + (f", path max {100 * max(paths):.1f} cm" if paths else ""))
    return text, head, len(metrics) == len(rows) and all(m["success"] for m in metrics)


def summary_faults(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    from evaluation.fault_table import fault_rows

    text, verdicts = fault_rows(rows)
    scenarios = sorted({r["labels"].get("scenario", "?") for r in rows})
    head = (f"{sum(v != 'FAILED' for v in verdicts)}/{len(verdicts)} faults handled safely "
            f"({sum(v == 'succeeded' for v in verdicts)} missions still succeed) on {', '.join(scenarios)}")
    return ("Each scenario under each fault (tt-bringup --fault); verdicts: succeeded, stopped safely (no "
            "collision, hitch within limit), FAILED.\n\n" + text), head, "FAILED" not in verdicts


def summary_goals(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    from evaluation.goals import summary

    return summary(rows)


def summary_tight(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    from evaluation.tight import summary

    return summary(rows)


def summary_courses(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    from evaluation.courses import summary

    return summary(rows)


def summary_fullstack_goals(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    """The full-stack table, and each goal mission's manoeuvre as the planner node drove it."""
    from evaluation.goals import fullstack_maneuvers

    text, head, ok = summary_fullstack(rows, suite)
    table, ok_goals = fullstack_maneuvers(rows)
    return text + "\n\n" + table, head, ok and ok_goals


def summary_fullstack_nav2(rows: list[dict], suite: Suite) -> tuple[str, str, bool]:
    """The full-stack goal table, and what the navigate_to_pose client saw of each mission."""
    text, head, ok = summary_fullstack_goals(rows, suite)
    lines = ["| case | goals sent | replaced | acknowledged, median / max [ms] | feedback | distance_remaining "
             "first / last [m] | result |", "|---|---|---|---|---|---|---|"]
    acks = []
    for r in rows:
        a = (r.get("metrics") or {}).get("action")
        if not a:
            ok = False
            lines.append(f"| {r['case']} | - | - | - | - | - | no action record |")
            continue
        acks.append(a["ack_ms"]["max"] or 0.0)
        first, last = a["distance_remaining_first"], a["distance_remaining_last"]
        result = {4: "succeeded", 5: "canceled", 6: "aborted"}.get(a["status"], str(a["status"]))
        ok = ok and a["status"] == 4
        lines.append(f"| {r['case']} | {a['goals']} | {a['replaced']} | {a['ack_ms']['median']:.1f} / "
                     f"{a['ack_ms']['max']:.1f} | {a['feedback']} | "
                     f"{'-' if first is None else f'{first:.2f}'} / {'-' if last is None else f'{last:.2f}'} | "
                     f"{result}{(': ' + a['error_msg']) if a['error_msg'] else ''} |")
    note = ("Acknowledgement: from the client's send to its receipt of the server's answer, on tt-bringup's "
            "monitor (its own loop included), while the planner drives and solves.")
    head += f"; navigate_to_pose goals acknowledged in at most {max(acks):.0f} ms" if acks else ""
    return text + "\n\n" + "\n".join(lines) + "\n\n" + note, head, ok


SUMMARIES: dict[str, Callable[[list[dict], Suite], tuple[str, str, bool]]] = {
    "cases": summary_cases, "fields": summary_fields, "fullstack": summary_fullstack, "faults": summary_faults,
    "goals": summary_goals, "courses": summary_courses, "tight": summary_tight, "fullstack_goals": summary_fullstack_goals, "fullstack_nav2": summary_fullstack_nav2}


def _goals_figure(rows: list[dict], folder: Path) -> Path:
    from evaluation.goals import figure

    return figure(rows, folder)


FIGURES: dict[str, Callable[[list[dict], Path], Path]] = {"goals": _goals_figure}
"""Report kinds that draw a figure beside their page, into the report folder."""


# -- the command ----------------------------------------------------------------------------------
@dataclass
class BatchOptions:
    out: Path
    workers: int | None = None
    """Cases at a time on the local pool; None: the suite's ``workers``, else the number of cores."""
    ray: str | None = None
    retry_failed: bool = False
    fresh: bool = False
    """Forget the results of an earlier run in ``out`` (the report targets measure anew)."""
    limit: int | None = None
    report: str | None = None
    """Folder to write the suite's report into (docs/results), or None."""


def execute(suite: Suite, opts: BatchOptions) -> int:
    """Run the suite's cases not yet in ``out/results.jsonl``, then write the summary. Exit status."""
    if opts.report and not suite.report:
        sys.stderr.write(f"tt-batch: error: {suite.source}: --report needs a report: section in the suite\n")
        return 2
    cases = suite.cases[: opts.limit] if opts.limit else suite.cases
    workers = opts.workers or suite.workers or os.cpu_count() or 1
    root = Path(opts.out)
    root.mkdir(parents=True, exist_ok=True)
    results = root / "results.jsonl"
    if opts.fresh and results.exists():
        results.unlink()
    done = read_results(results)
    wanted = {c.id for c in cases}
    keep = {k: r for k, r in done.items() if k in wanted and not (opts.retry_failed and r["outcome"] in FAILED)}
    todo = [c for c in cases if c.id not in keep]
    where = f"ray {opts.ray}" if opts.ray else f"{workers} local worker{'s' if workers > 1 else ''}"
    print(f"tt-batch: {suite.name}: {len(cases)} cases, {len(keep)} already in {results}, {len(todo)} to run "
          f"on {where}", flush=True)
    from evaluation.progress import Progress

    progress = Progress(len(cases), suite.name, stream=sys.stderr)
    progress.update(len(keep))
    t0 = time.monotonic()

    def on_row(row: dict) -> None:
        keep[row["case"]] = row
        with open(results, "a", encoding="utf-8") as f:      # one line per finished case: resumable
            f.write(json.dumps(row) + "\n")
        m = row["metrics"] or {}
        err = m.get("final_position_error_m")
        progress.write(f"{row['case']}: {row['outcome']}" + (f", final error {100 * err:.1f} cm" if err is not None
                                                             else f" ({row['detail']})" if row["detail"] else "")
                       + (f", {row['wall_s']:.0f} s" if row["wall_s"] is not None else ""))
        progress.update(len(keep), f"{sum(r['success'] for r in keep.values())} succeeded")

    try:
        if todo:
            if opts.ray:
                run_ray(todo, root, opts.ray, on_row)
            else:
                run_local(todo, root, workers, on_row)
    except KeyboardInterrupt:
        progress.close()
        sys.stderr.write(f"tt-batch: interrupted; {len(keep)}/{len(cases)} cases in {results} (run again to go on)\n")
        return 130
    progress.close()
    wall = time.monotonic() - t0
    rows = [keep[c.id] for c in cases]
    kind = (suite.report or {}).get("summary", "cases")
    text, head, ok = SUMMARIES[kind](rows, suite)
    if suite.description:
        text = suite.description + "\n\n" + text
    (root / "summary.md").write_text(f"**{head}**\n\n{text}\n", encoding="utf-8")
    print(text)
    print(f"\n{head}\ntt-batch: {len(todo)} cases run in {wall:.0f} s wall on {where}; wrote {results} and "
          f"{root / 'summary.md'}")
    if opts.report:
        from evaluation.reports import write_report

        rep = suite.report
        if kind in FIGURES:
            picture = FIGURES[kind](rows, Path(opts.report))
            text += f"\n\n![a few of the missions]({picture.name})"
        write_report(rep["name"], rep["title"], rep["command"], head, text, Path(opts.report))
    return 0 if ok else 1


def main(argv: Sequence[str] | None = None) -> int:
    parser = _Parser(prog="tt-batch", description=__doc__.splitlines()[0].split(": ", 1)[-1])
    parser.add_argument("suite", help="suite YAML (config/suites/*.yaml)")
    parser.add_argument("--out", required=True, help="results folder: results.jsonl, summary.md, cases/")
    parser.add_argument("--workers", type=int, default=None,
                        help="cases at a time on the local pool (default: the suite's workers, else the number of cores)")
    parser.add_argument("--ray", metavar="ADDRESS", help="run the cases as Ray tasks: a cluster's host:port, auto "
                        "(the cluster this machine is in), or local (a Ray instance of this batch's own)")
    parser.add_argument("--retry-failed", action="store_true", help="run crashed and timed-out cases again")
    parser.add_argument("--fresh", action="store_true", help="forget the results already in --out: run every case")
    parser.add_argument("--report", metavar="DIR", help="also write the suite's report into DIR (make: docs/results)")
    parser.add_argument("--limit", type=int, default=None, help="only the first N cases of the suite")
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    if args.limit is not None and args.limit < 1:
        parser.error(f"--limit must be >= 1, got {args.limit}")
    try:
        suite = load_suite(args.suite)
    except ConfigError as exc:
        sys.stderr.write(f"{parser.prog}: error: {exc}\n")
        return 2
    return execute(suite, BatchOptions(Path(args.out), args.workers, args.ray, args.retry_failed, args.fresh,
                                       args.limit, args.report))


if __name__ == "__main__":
    raise SystemExit(main())
