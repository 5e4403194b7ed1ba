"""Scenario parsing: every shipped file loads, and bad input names the key."""

import copy

import numpy as np
import pytest
import yaml

from conftest import SCENARIOS
from tt_common.errors import ConfigError
from nmpc_planner.model import steady_hitch
from evaluation.scenario import load_scenario, parse_scenario

BASE = yaml.safe_load((SCENARIOS / "forward_circle.yaml").read_text())


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_scenarios_load(path):
    sc = load_scenario(path)
    assert sc.direction in ("forward", "backward")
    assert sc.settings.dt == 0.2
    if sc.name.startswith(("forward_", "backward_circle", "backward_obstacles")):
        assert sc.settings.horizon == 60          # the paper's N


def test_paper_tables():
    fo = load_scenario(SCENARIOS / "forward_obstacles.yaml")
    assert (fo.vehicle.tractor_wheelbase, fo.vehicle.trailer_length, fo.vehicle.width) == (1.9, 4.0, 1.0)
    assert (fo.settings.speed_max, fo.settings.steering_max, fo.settings.hitch_max) == (0.2, 0.5, 0.7)
    assert fo.settings.x_range == (-5.0, 45.0) and fo.goal.tolerance == 0.05
    assert len(fo.obstacles) >= 4 and np.all(fo.obstacles[:, 2] == 2.5)
    fc = load_scenario(SCENARIOS / "forward_circle.yaml")
    assert fc.settings.hitch_max == 0.89 and fc.goal.tolerance == 0.1
    assert fc.path.circle == (5.0, 5.0, 5.0)
    # on-path start in the circle's steady state (documented deviation from the paper's hitch 0)
    assert fc.start[3] == pytest.approx(steady_hitch(0.2, fc.vehicle))
    bc = load_scenario(SCENARIOS / "backward_circle.yaml")
    assert bc.start[3] == pytest.approx(steady_hitch(-0.2, bc.vehicle))


def test_straight_line_is_blocked_in_obstacle_scenarios():
    for name in ("forward_obstacles", "backward_obstacles"):
        sc = load_scenario(SCENARIOS / f"{name}.yaml")
        a, b = sc.start[:2], sc.goal.state[:2]
        t = np.linspace(0, 1, 500)[:, None]
        line = a + t * (b - a)
        blocked = [np.min(np.hypot(*(line - o[:2]).T)) < o[2] for o in sc.obstacles]
        assert sum(blocked) >= 2


def bad(mutate):
    data = copy.deepcopy(BASE)
    mutate(data)
    with pytest.raises(ConfigError) as exc:
        parse_scenario(data, source="s.yaml")
    message = str(exc.value)
    assert "\n" not in message and message.startswith("s.yaml")
    return message


def test_unknown_key_suggests():
    assert "did you mean 'speed_max'" in bad(lambda d: d["limits"].update(sped_max=1.0))
    assert "did you mean 'horizon'" in bad(lambda d: d["planner"].update(horizn=10))


def test_missing_key():
    assert "start: missing required key" in bad(lambda d: d.pop("start"))
    assert "start.yaw: missing required key" in bad(lambda d: d["start"].pop("yaw"))


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d["limits"].update(speed_max=-1.0), "limits.speed_max"),
    (lambda d: d["limits"].update(speed_max=0.0), "limits.speed_max"),
    (lambda d: d["planner"].update(horizon=1), "planner.horizon"),
    (lambda d: d["planner"].update(horizon=2.5), "planner.horizon"),
    (lambda d: d["planner"].update(solver="snopt"), "planner.solver"),
    (lambda d: d["goal"].update(tolerance=0.0), "goal.tolerance"),
    (lambda d: d["start"].update(x=100.0), "start.x"),
    (lambda d: d["start"].update(x="five"), "start.x"),
    (lambda d: d["start"].update(x=float("nan")), "start.x"),
    (lambda d: d["limits"].update(x_range=[5.0, 1.0]), "limits.x_range"),
    (lambda d: d.update(direction="sideways"), "direction"),
    (lambda d: d["path"].update(radius=-5.0), "path.radius"),
    (lambda d: d.update(path={"type": "waypoints", "points": [[0.0, 0.0]]}), "path.points"),
    (lambda d: d.update(obstacles=[{"x": 1.0, "y": 2.0}]), "obstacles[0].radius"),
    (lambda d: d.update(max_time=-1), "max_time"),
    (lambda d: d.update(vehicle={"widht": 1.0}), "vehicle.widht: unknown key (did you mean 'width'?)"),
    (lambda d: d.update(vehicle={"trailer_length": -4.0}), "vehicle.trailer_length"),
])
def test_bad_values_name_the_key(mutate, key):
    assert key in bad(mutate)


def test_file_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_scenario(tmp_path / "missing.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="malformed YAML"):
        load_scenario(broken)
    wp = tmp_path / "route.csv"
    wp.write_text("x,y\n0,0\nnan,1\n")
    data = copy.deepcopy(BASE)
    data["path"] = {"type": "waypoints", "file": "route.csv"}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="route.csv:3"):
        load_scenario(tmp_path / "s.yaml")


def test_fuzz_random_scenarios_only_raise_config_errors():
    rng = np.random.default_rng(7)
    values = [None, -1, 0, 1, 2.5, float("nan"), "x", [], {}, [1, 2], [[0, 0], [1, 1]], True]
    keys = ["name", "direction", "limits", "planner", "start", "goal", "obstacles", "path", "max_time",
            "speed_max", "horizon", "x", "y", "yaw", "radius", "type", "bogus"]
    for _ in range(300):
        data = copy.deepcopy(BASE)
        for _ in range(rng.integers(1, 4)):
            target = data
            for _ in range(rng.integers(0, 2)):
                subs = [k for k, v in target.items() if isinstance(v, dict)]
                if not subs:
                    break
                target = target[subs[rng.integers(len(subs))]]
            target[keys[rng.integers(len(keys))]] = values[rng.integers(len(values))]
        try:
            parse_scenario(data, source="fuzz.yaml")
        except ConfigError as exc:
            assert "\n" not in str(exc)
