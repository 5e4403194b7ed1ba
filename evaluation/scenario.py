"""Scenario files: one mission of the tractor-trailer, validated in one place.

Keys (angles in radians, lengths in metres, times in seconds)::

    name: forward_circle                 # required, text
    description: ...                     # optional
    direction: forward | backward | auto # auto: decided from the start pose and the mission
    vehicle: {tractor_wheelbase, trailer_length, hitch_offset, width, ...}   # overrides config/vehicle.yaml
    limits: {speed_max, steering_max, hitch_max, x_range: [min, max], y_range: [min, max],
             accel_max, steer_rate_max}
    planner: {dt, horizon, shooting, solver, integrator, mode, ... any NmpcSettings field}
    start: {x, y, yaw, hitch}            # trailer axle pose
    goal: {x, y, yaw, hitch, tolerance, yaw_tolerance}
    obstacles: [{x, y, radius}, ...]     # static; moving ones add velocity: [vx, vy] or
                                         # waypoints: [[t, x, y], ...] (see tt_common.movers)
    path: {type: arc, center: [x, y], radius, start_angle, end_angle, points}
        | {type: waypoints, points: [[x, y], ...]} | {type: waypoints, file: route.csv}
    max_time: 400.0                      # sim seconds
    plant: {substeps, seed, noise_position, noise_yaw, noise_hitch}   # headless plant

A file that breaks any rule raises :class:`ConfigError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
import types
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from tt_common.errors import ConfigError, check_keys, read_yaml_mapping
from nmpc_planner.feasibility import InfeasibleMission, check_mission, check_movers
from nmpc_planner.mission import COORDINATE_MAX, Goal, Mission, resolve_direction
from nmpc_planner.ocp import NmpcSettings
from nmpc_planner.planner import relevant_obstacles
from nmpc_planner.path import ReferencePath, _check_waypoints, read_waypoint_file
from tt_common.movers import MovingObstacle, parse_mover
from tt_common.vehicle import VehicleParams, vehicle_mapping
from tt_common.resources import package_share

TOP_KEYS = ("name", "description", "direction", "vehicle", "limits", "planner", "start", "goal",
            "obstacles", "path", "max_time", "plant", "world", "speed", "vehicle_params")
LIMIT_KEYS = ("speed_max", "steering_max", "hitch_max", "x_range", "y_range", "accel_max", "steer_rate_max")
PLANNER_KEYS = tuple(f.name for f in dataclasses.fields(NmpcSettings) if f.name not in LIMIT_KEYS)
PLANT_KEYS = ("substeps", "seed", "noise_position", "noise_yaw", "noise_hitch")


@dataclasses.dataclass
class PlantSettings:
    """The headless plant: fine integration and optional seeded measurement noise."""

    substeps: int = 20
    """RK4 steps of the plant per control step."""
    seed: int = 0
    """Seed of the measurement noise."""
    noise_position: float = 0.0
    """Std of the position measurement noise [m]."""
    noise_yaw: float = 0.0
    """Std of the yaw measurement noise [rad]."""
    noise_hitch: float = 0.0
    """Std of the hitch measurement noise [rad]."""


@dataclasses.dataclass
class Scenario:
    name: str
    direction: str
    vehicle: VehicleParams
    settings: NmpcSettings
    start: np.ndarray
    goal: Goal
    obstacles: np.ndarray
    """(K, 3): x, y, radius [m]."""
    path: ReferencePath | None
    max_time: float
    plant: PlantSettings
    description: str = ""
    source: str = ""
    world: str = "yard"
    """The PyBullet world around the mission: a name under ``config/worlds/`` or a YAML path."""
    movers: tuple[MovingObstacle, ...] = ()
    """The moving obstacles (the ``obstacles`` entries with ``velocity`` or ``waypoints``); not in ``obstacles``."""
    cusps: bool = False
    """``direction: auto`` without a path: the planner may change direction (see :class:`Mission`)."""
    warnings: tuple[str, ...] = ()
    """What the feasibility checks accepted near a limit (a path within ``planner.path_limit_margin``)."""
    speed: float | None = None
    """Steering-only: the caller drives at this speed [m/s, > 0] in the mission's direction and the
    planner steers (``LocalPlanner.step(state, speed=...)``); the mission is judged where the trailer
    axle crosses the goal's line. None: the planner chooses the speed."""

    def direction_sign(self) -> int:
        """+1 forward, -1 backward (``auto`` is resolved when the file is read)."""
        return 1 if self.direction == "forward" else -1

    @property
    def mission(self) -> Mission:
        """What the planner is asked to do: goal, direction, path, known obstacles."""
        return Mission(goal=self.goal, direction=self.direction, path=self.path, obstacles=self.obstacles,
                       cusps=self.cusps)


RADIUS_MAX = 1.0e3
"""Largest obstacle radius [m]."""
OBSTACLES_MAX = 1000
"""Most obstacles in one scenario."""
MAX_TIME_MAX = 1.0e5
"""Longest mission [s]."""
POINTS_MAX = 200000
"""Most points of a path (given, read from a file, or resampled)."""


def _number(value: Any, where: str, *, positive: bool = False, non_negative: bool = False,
            limit: float = COORDINATE_MAX) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{where}: must be finite, got {value!r}")
    if abs(value) > limit:
        raise ConfigError(f"{where}: must be within +-{limit:g}, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{where}: must be > 0, got {value!r}")
    if non_negative and value < 0:
        raise ConfigError(f"{where}: must be >= 0, got {value!r}")
    return value


def _integer(value: Any, where: str, minimum: int | None = None, maximum: int = POINTS_MAX) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{where}: expected an integer, got {value!r}")
    if minimum is not None and value < minimum:
        raise ConfigError(f"{where}: must be >= {minimum}, got {value!r}")
    if value > maximum:
        raise ConfigError(f"{where}: must be <= {maximum}, got {value!r}")
    return value


def _mapping(data: Mapping[str, Any], key: str, where: str, required: bool = False) -> Mapping[str, Any]:
    if key not in data:
        if required:
            raise ConfigError(f"{where}.{key}: missing required key")
        return {}
    value = data[key]
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}.{key}: expected a mapping, got {type(value).__name__}")
    return value


def _pair(value: Any, where: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ConfigError(f"{where}: expected [min, max], got {value!r}")
    lo, hi = (_number(v, where) for v in value)
    if lo >= hi:
        raise ConfigError(f"{where}: min must be < max, got {value!r}")
    return lo, hi


def _parse_path(data: Mapping[str, Any], where: str, base_dir: Path) -> ReferencePath:
    kind = data.get("type")
    if kind == "arc":
        check_keys(data, ("type", "center", "radius", "start_angle", "end_angle", "points"), where,
                   required=("center", "radius", "start_angle", "end_angle"))
        center = data["center"]
        if not isinstance(center, (list, tuple)) or len(center) != 2:
            raise ConfigError(f"{where}.center: expected [x, y], got {center!r}")
        cx, cy = (_number(v, f"{where}.center") for v in center)
        radius = _number(data["radius"], f"{where}.radius", positive=True)
        a0 = _number(data["start_angle"], f"{where}.start_angle")
        a1 = _number(data["end_angle"], f"{where}.end_angle")
        if a0 == a1:
            raise ConfigError(f"{where}.end_angle: must differ from start_angle")
        points = _integer(data.get("points", 2000), f"{where}.points", minimum=2)
        return ReferencePath.arc((cx, cy), radius, a0, a1, points)
    if kind == "waypoints":
        check_keys(data, ("type", "points", "file", "resample"), where)
        if ("points" in data) == ("file" in data):
            raise ConfigError(f"{where}: give exactly one of 'points' or 'file'")
        if "file" in data:
            if not isinstance(data["file"], str):
                raise ConfigError(f"{where}.file: expected a file name, got {data['file']!r}")
            pts = read_waypoint_file(base_dir / data["file"], f"{where}.file")
        else:
            raw = data["points"]
            if not isinstance(raw, list) or not all(isinstance(p, (list, tuple)) and len(p) >= 2 for p in raw):
                raise ConfigError(f"{where}.points: expected a list of [x, y], got {raw!r}")
            pts = np.array([[_number(v, f"{where}.points") for v in p[:2]] for p in raw])
            pts = _check_waypoints(pts.reshape(-1, 2), f"{where}.points")
        resample = _integer(data.get("resample", 2000), f"{where}.resample", minimum=2)
        return ReferencePath.from_waypoints(pts, resample)
    raise ConfigError(f"{where}.type: must be 'arc' or 'waypoints', got {kind!r}")


def preset_names() -> list[str]:
    """The vehicle presets: ``paper`` (``config/vehicle.yaml``, the default) and ``config/vehicles/*``."""
    return ["paper"] + sorted(p.stem for p in package_share("config", "vehicles").glob("*.yaml"))


def preset_file(value: str, base_dir: Path = Path(".")) -> Path:
    """The params file of a preset name, or ``value`` itself as a path (relative to ``base_dir``)."""
    if "/" in value or value.endswith(".yaml"):
        return base_dir / value
    return package_share("config", "vehicle.yaml") if value == "paper" else package_share("config", "vehicles", f"{value}.yaml")


def preset_settings(value: str) -> tuple[VehicleParams, NmpcSettings]:
    """The vehicle and the planner settings of a preset (the NmpcSettings defaults under its tuning)."""
    path, planner = _vehicle_params(value, "vehicle_params", Path("."))
    check_keys(planner, [f.name for f in dataclasses.fields(NmpcSettings)], f"{path}: planner")
    return VehicleParams.load(path), NmpcSettings(**{k: tuple(v) if isinstance(v, list) else v
                                                     for k, v in planner.items()}).validate()


def _vehicle_params(value: Any, where: str, base_dir: Path) -> tuple[Path, Mapping[str, Any]]:
    """A vehicle preset: a name of :func:`preset_names` or a params file (``/**: ros__parameters:
    {vehicle: {...}, planner: {...}}``, as ``vehicle_params:=`` of the launch files takes). Returns
    the file and its ``planner`` block."""
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{where}: expected a preset name or a params file, got {value!r}")
    path = preset_file(value, base_dir)
    if not path.is_file():
        raise ConfigError(f"{where}: no such file {path} (presets: {', '.join(preset_names())})")
    data = read_yaml_mapping(path)
    vehicle_mapping(data, str(path))          # a params file with a vehicle block
    (node,) = data.values()
    planner = node["ros__parameters"].get("planner", {}) if isinstance(node, Mapping) and "ros__parameters" in node else {}
    if not isinstance(planner, Mapping):
        raise ConfigError(f"{path}: planner: expected a mapping of planner settings, got {planner!r}")
    return path, planner


def parse_scenario(data: Mapping[str, Any], source: str = "<scenario>", base_dir: Path | None = None,
                   vehicle_file: Path | None = None) -> Scenario:
    """Validate a scenario mapping and build a :class:`Scenario`."""
    where = source
    base_dir = base_dir or Path(".")
    check_keys(data, TOP_KEYS, where, required=("name", "start", "max_time"))
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{where}: name: expected a non-empty text, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{where}: description: expected text, got {description!r}")
    direction = data.get("direction", "auto")
    if direction not in ("forward", "backward", "auto"):
        raise ConfigError(f"{where}: direction: must be forward, backward or auto, got {direction!r}")

    preset_planner: Mapping[str, Any] = {}
    if "vehicle_params" in data:      # a vehicle preset: its dimensions and its planner tuning
        vehicle_file, preset_planner = _vehicle_params(data["vehicle_params"], f"{where}: vehicle_params", base_dir)
    vehicle = VehicleParams.load(vehicle_file)
    v_data = _mapping(data, "vehicle", where)
    if v_data:
        vehicle = vehicle.replace_checked(v_data, where=f"{where}: vehicle")

    settings_kw: dict[str, Any] = {}
    limits = dict(_mapping(data, "limits", where))
    planner = dict(_mapping(data, "planner", where))
    for key, value in preset_planner.items():     # the scenario's own values win
        (limits if key in LIMIT_KEYS else planner).setdefault(key, value)
    check_keys(limits, LIMIT_KEYS, f"{where}: limits")
    for key, value in limits.items():
        if key in ("x_range", "y_range"):
            settings_kw[key] = _pair(value, f"{where}: limits.{key}")
        else:
            settings_kw[key] = _number(value, f"{where}: limits.{key}", positive=True)
    check_keys(planner, PLANNER_KEYS, f"{where}: planner")
    defaults = NmpcSettings()
    for key, value in planner.items():
        default = getattr(defaults, key)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{where}: planner.{key}: expected true or false, got {value!r}")
        elif isinstance(default, int):
            value = _integer(value, f"{where}: planner.{key}")
        elif isinstance(default, float):
            value = _number(value, f"{where}: planner.{key}", limit=1e12)
        elif isinstance(default, str) and not isinstance(value, str):
            raise ConfigError(f"{where}: planner.{key}: expected text, got {value!r}")
        elif isinstance(default, tuple):
            if not isinstance(value, list):
                raise ConfigError(f"{where}: planner.{key}: expected a list of numbers, got {value!r}")
            value = tuple(_number(v, f"{where}: planner.{key}[{i}]") for i, v in enumerate(value))
        settings_kw[key] = value

    start_d = _mapping(data, "start", where, required=True)
    check_keys(start_d, ("x", "y", "yaw", "hitch"), f"{where}: start", required=("x", "y", "yaw"))
    start = np.array([_number(start_d["x"], f"{where}: start.x"), _number(start_d["y"], f"{where}: start.y"),
                      _number(start_d["yaw"], f"{where}: start.yaw"),
                      *_hitches(start_d.get("hitch", 0.0), vehicle.n_trailers, f"{where}: start.hitch")])
    for i, hitch in enumerate(start[3:]):
        if abs(hitch) >= math.pi / 2:
            label = "start.hitch" if vehicle.n_trailers == 1 else f"start.hitch[{i}]"
            raise ConfigError(f"{where}: {label}: must be within +-pi/2, got {hitch}")

    path = None
    if "path" in data:
        path = _parse_path(_mapping(data, "path", where), f"{where}: path", base_dir)

    goal_d = _mapping(data, "goal", where)
    if goal_d:
        check_keys(goal_d, ("x", "y", "yaw", "hitch", "tolerance", "yaw_tolerance"), f"{where}: goal",
                   required=("x", "y", "yaw"))
        goal = Goal(_number(goal_d["x"], f"{where}: goal.x"), _number(goal_d["y"], f"{where}: goal.y"),
                    _number(goal_d["yaw"], f"{where}: goal.yaw"),
                    _number(goal_d.get("hitch", 0.0), f"{where}: goal.hitch"),
                    _number(goal_d.get("tolerance", 0.1), f"{where}: goal.tolerance", positive=True),
                    _number(goal_d.get("yaw_tolerance", 0.1), f"{where}: goal.yaw_tolerance", positive=True))
    elif path is not None:
        raise ConfigError(f"{where}: goal: missing required key (the pose at the end of the path)")
    else:
        raise ConfigError(f"{where}: goal: missing required key")

    obstacles, movers = [], []
    raw_obs = data.get("obstacles", [])
    if not isinstance(raw_obs, list):
        raise ConfigError(f"{where}: obstacles: expected a list of {{x, y, radius}}, got {raw_obs!r}")
    if len(raw_obs) > OBSTACLES_MAX:
        raise ConfigError(f"{where}: obstacles: at most {OBSTACLES_MAX}, got {len(raw_obs)}")
    for i, ob in enumerate(raw_obs):
        w = f"{where}: obstacles[{i}]"
        if not isinstance(ob, Mapping):
            raise ConfigError(f"{w}: expected a mapping {{x, y, radius}}, got {ob!r}")
        mover = parse_mover(ob, w, COORDINATE_MAX, RADIUS_MAX)
        if mover is not None:
            movers.append(mover)
            continue
        obstacles.append([_number(ob["x"], f"{w}.x"), _number(ob["y"], f"{w}.y"),
                          _number(ob["radius"], f"{w}.radius", positive=True, limit=RADIUS_MAX)])
    obstacles_arr = np.array(obstacles, dtype=float).reshape(-1, 3)

    max_time = _number(data["max_time"], f"{where}: max_time", positive=True, limit=MAX_TIME_MAX)

    world = data.get("world", "yard")
    if not isinstance(world, str) or not world.strip():
        raise ConfigError(f"{where}: world: expected a world name or a YAML path, got {world!r}")
    if world.endswith((".yaml", ".yml")):
        world_path = Path(world) if Path(world).is_absolute() else base_dir / world
        world = str(world_path)
    else:
        world_path = package_share("config", "worlds", f"{world}.yaml")
    if not world_path.is_file():
        raise ConfigError(f"{where}: world: no world file {str(world_path)!r}")

    plant_d = _mapping(data, "plant", where)
    check_keys(plant_d, PLANT_KEYS, f"{where}: plant")
    plant = PlantSettings(
        substeps=_integer(plant_d.get("substeps", 20), f"{where}: plant.substeps", minimum=1, maximum=1000),
        seed=_integer(plant_d.get("seed", 0), f"{where}: plant.seed", minimum=0, maximum=2**31 - 1),
        noise_position=_number(plant_d.get("noise_position", 0.0), f"{where}: plant.noise_position", non_negative=True),
        noise_yaw=_number(plant_d.get("noise_yaw", 0.0), f"{where}: plant.noise_yaw", non_negative=True),
        noise_hitch=_number(plant_d.get("noise_hitch", 0.0), f"{where}: plant.noise_hitch", non_negative=True),
    )

    # no more obstacle slots than obstacles that can touch the vehicle inside its box: fewer
    # constraints, faster solves (an obstacle far outside the box changes nothing)
    box = types.SimpleNamespace(safety_margin=settings_kw.get("safety_margin", NmpcSettings().safety_margin),
                                x_range=settings_kw.get("x_range", NmpcSettings().x_range),
                                y_range=settings_kw.get("y_range", NmpcSettings().y_range))
    relevant = relevant_obstacles(obstacles_arr, box, vehicle)
    settings_kw.setdefault("max_obstacles", min(len(relevant) + len(movers), NmpcSettings().max_obstacles))
    try:
        settings = NmpcSettings(**settings_kw).validate()
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    except TypeError as exc:
        raise ConfigError(f"{where}: planner: {exc}") from None

    for label, value, rng in (("start.x", start[0], settings.x_range), ("start.y", start[1], settings.y_range),
                              ("goal.x", goal.x, settings.x_range), ("goal.y", goal.y, settings.y_range)):
        if not rng[0] <= value <= rng[1]:
            axis = "x_range" if label.endswith("x") else "y_range"
            raise ConfigError(f"{where}: {label}: {value} is outside limits.{axis} {list(rng)}")

    speed = None
    if "speed" in data:
        speed = _number(data["speed"], f"{where}: speed", positive=True)
        if speed > settings.speed_max:
            raise ConfigError(f"{where}: speed: {speed:g} m/s is above limits.speed_max {settings.speed_max:g}")
    scenario = Scenario(name=name, direction=direction, vehicle=vehicle, settings=settings, start=start,
                        goal=goal, obstacles=obstacles_arr, path=path, max_time=max_time, plant=plant,
                        description=description, source=source, world=world, movers=tuple(movers), speed=speed)
    scenario.direction = resolve_direction(direction, start, goal, path)
    scenario.cusps = direction == "auto" and path is None
    try:   # a mission that cannot succeed is refused before anything drives
        scenario.warnings = tuple(check_mission(vehicle, settings, start, scenario.mission))
        check_movers(vehicle, settings, start, scenario.mission, scenario.movers)
    except InfeasibleMission as exc:
        raise InfeasibleMission(f"{where}: {exc}") from None
    return scenario


def _hitches(value: Any, n: int, where: str) -> list[float]:
    """The start's hitch angles: a number (one trailer; 0 also means straight for more), or a list of
    one per trailer, front to back."""
    if isinstance(value, list):
        if len(value) != n:
            raise ConfigError(f"{where}: {len(value)} angle(s) for {n} trailer(s); give {n}")
        return [_number(v, f"{where}[{i}]") for i, v in enumerate(value)]
    number = _number(value, where)
    if n > 1 and number != 0.0:
        raise ConfigError(f"{where}: the vehicle has {n} trailers: give a list of {n} angles, front to back")
    return [number] * n


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    path = Path(path)
    data = read_yaml_mapping(path)
    return parse_scenario(data, source=str(path), base_dir=path.parent)
