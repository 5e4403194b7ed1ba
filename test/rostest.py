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


COLCON_SITE = Path(__file__).resolve().parents[1] / "build" / "colcon" / "site"
"""Where scripts/setup_colcon.sh installs colcon (test/colcon-requirements.txt)."""


def colcon_build(ws: Path, symlink: bool = False) -> Path:
    """The package built by the real colcon (``colcon build``, ``--symlink-install`` if ``symlink``) in the
    workspace ``ws`` from a copy of the source in ``ws/src``, colcon run with this interpreter (the
    venv's: the scripts it installs start with it and have rclpy): ``ws/install``. A plain build's
    ``src`` and ``build`` are removed afterwards: nothing may come from them from here on."""
    import shutil
    from conftest import ROOT
    import fcntl
    (ROOT / "build").mkdir(exist_ok=True)
    with open(ROOT / "build" / "colcon.lock", "a") as lock:    # one setup at a time (two test workers)
        fcntl.flock(lock, fcntl.LOCK_EX)
        res = subprocess.run([str(ROOT / "scripts" / "setup_colcon.sh")], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    shutil.copytree(ROOT, ws / "src" / PACKAGE, ignore=shutil.ignore_patterns(
        ".venv", ".git", "out", "build", "install", "log", "*.egg-info", "__pycache__", ".pytest_cache"))
    env = dict(os.environ, PYTHONPATH=str(COLCON_SITE))
    res = subprocess.run([sys.executable, str(COLCON_SITE / "bin" / "colcon"), "build", "--event-handlers",
                          "console_direct-", *(["--symlink-install"] if symlink else [])],
                         cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0 and f"Finished <<< {PACKAGE}" in res.stdout, res.stdout[-3000:] + res.stderr[-3000:]
    if not symlink:
        shutil.rmtree(ws / "src")
        shutil.rmtree(ws / "build")
    return ws / "install"


def sourced_env(install: Path, domain: int, *python_paths: Path) -> dict:
    """The environment after ``source install/local_setup.bash`` (the venv the underlay, as
    /opt/ros/jazzy would be), on ``domain``, with ``python_paths`` appended to PYTHONPATH."""
    base = env_for(domain)
    base.pop("PYTHONPATH", None)
    base["AMENT_PREFIX_PATH"] = sys.prefix
    res = subprocess.run(["bash", "-c", f"source {install}/local_setup.bash && env -0"], env=base,
                         capture_output=True, timeout=60)
    assert res.returncode == 0, res.stderr.decode()[-2000:]
    env = dict(item.split("=", 1) for item in res.stdout.decode().split("\0") if "=" in item)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (env.get("PYTHONPATH", ""), *map(str, python_paths))))
    return env


