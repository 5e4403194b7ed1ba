"""Helpers of the rclpy integration tests: isolated domains, node processes, a probe node."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

BIN = Path(sys.executable).parent
_ids = itertools.count(0)


_DOMAINS = range(215, 233)
"""ROS domain ids safe on Linux beside the ephemeral ports (215-232), away from tt-bringup's default (1-199)."""
_BLOCK = 3
_reserved: list[int] = []
_lock = None


def _reserve() -> list[int]:
    """A block of domain ids of this test process's own (a pytest-xdist worker, or a whole run without
    workers): a lock file held while the process lives keeps the other workers and a second test run on
    the same machine (another clone's `make test`) off them, so their nodes never meet."""
    global _lock
    from evaluation.domains import try_lock
    for start in range(_DOMAINS.start, _DOMAINS.stop - _BLOCK + 1, _BLOCK):
        f = try_lock(f"domains_{start}")
        if f is not None:
            _lock = f
            return list(range(start, start + _BLOCK))
    raise RuntimeError(f"no free block of ROS domain ids in {_DOMAINS.start}-{_DOMAINS.stop - 1}: "
                       f"{(_DOMAINS.stop - _DOMAINS.start) // _BLOCK} test runs at once at most")


def domain_id() -> int:
    """A domain per test, cycling through this process's own block (it runs its tests one after the other)."""
    global _reserved
    if not _reserved:
        _reserved = _reserve()
    return _reserved[next(_ids) % len(_reserved)]


def env_for(domain: int) -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    return env


def start(script: str, domain: int, *ros_args: str, log: Path | None = None) -> subprocess.Popen:
    cmd = [str(BIN / script), "--ros-args", *ros_args]
    out = open(log, "w") if log else subprocess.DEVNULL
    return subprocess.Popen(cmd, env=env_for(domain), stdout=out, stderr=subprocess.STDOUT, start_new_session=True)


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


class Probe:
    """A node in its own context on ``domain``, spun by :meth:`spin_for` / :meth:`spin_until`."""

    def __init__(self, domain: int, name: str = "probe"):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until(self, predicate, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return predicate()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def node_args(node: str, scenario: Path, tmp_path: Path, known_obstacles: bool = True, **overrides) -> list[str]:
    """``--params-file`` arguments for ``node`` of the simulated stack on ``scenario``: the shipped
    files, then the scenario's parameters as tt-bringup writes them, then ``overrides``."""
    import yaml

    from evaluation.bringup import node_param_files, put_param, stack_parameters
    from evaluation.scenario import load_scenario
    values = stack_parameters(load_scenario(scenario), known_obstacles=known_obstacles)[node]
    if node == "nmpc_planner":
        # the tests' stand-ins for the simulator publish poses on their own schedule, not in lockstep
        values.update(input_lockstep=0.0)
    for name, value in overrides.items():
        put_param(values, name, value)
    run = tmp_path / f"{node}.run.yaml"
    run.write_text(yaml.safe_dump({f"/**/{node}": {"ros__parameters": values}}))
    return [a for f in node_param_files(node, run) for a in ("--params-file", str(f))]


PACKAGE = "tractor_trailer_nmpc"


def install_like_colcon(tmp: Path) -> Path:
    """The package installed as colcon's ament_python build does it (setup.py egg_info / build /
    install --prefix, on a copy of the source, which is removed afterwards): the install prefix."""
    import shutil
    from conftest import ROOT
    src, build, prefix = tmp / "src", tmp / "build", tmp / "install"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".venv", ".git", "out", "build", "install", "log",
                                                             "*.egg-info", "__pycache__", ".pytest_cache"))
    build.mkdir()
    res = subprocess.run([sys.executable, "setup.py", "egg_info", "--egg-base", str(build), "build", "--build-base",
                          str(build / "build"), "install", "--prefix", str(prefix), "--record", str(build / "install.log"),
                          "--single-version-externally-managed"], cwd=src, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    shutil.rmtree(src)          # nothing may come from the source tree from here on
    return prefix


def prefix_env(prefix: Path, domain: int, *python_paths: Path) -> dict:
    """The environment of a run from ``prefix`` alone (and ``python_paths``), on ``domain``."""
    site = next((prefix / "lib").glob("python3*/site-packages"))
    env = env_for(domain)
    env.update({"AMENT_PREFIX_PATH": f"{prefix}{os.pathsep}{sys.prefix}",
                "PYTHONPATH": os.pathsep.join(map(str, (site, *python_paths)))})
    return env
