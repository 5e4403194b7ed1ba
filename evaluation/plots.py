"""The paper's figures of a closed-loop run, as PNG files (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evaluation.closed_loop import RunLog, tractor_track  # noqa: E402
from nmpc_planner.path import polyline_distance  # noqa: E402
from evaluation.scenario import Scenario  # noqa: E402


def save_plots(scenario: Scenario, log: RunLog, out_dir: Path, route: np.ndarray | None = None) -> list[Path]:
    """Write ``xy.png``, ``controls.png``, ``hitch.png`` and (with a path) ``error.png``."""
    out_dir = Path(out_dir)
    arr = log.arrays()
    states, controls, t = arr["state"], arr["control"], arr["t"]
    veh = scenario.vehicle
    written = []

    fig, ax = plt.subplots(figsize=(7, 7))
    for ob in scenario.obstacles:
        ax.add_patch(plt.Circle(ob[:2], ob[2], color="0.55", alpha=0.8))
    if scenario.path is not None:
        ax.plot(*scenario.path.points.T, "k--", lw=1, label="reference path")
    elif route is not None:
        ax.plot(*route.T, color="0.4", ls=":", lw=1, label="coarse route")
    ax.plot(*states[:, :2].T, "b-", lw=1.5, label="trailer axle")
    tractor = tractor_track(veh, states)
    ax.plot(*tractor.T, "r-", lw=1, label="tractor rear axle")
    for k in np.linspace(0, len(states) - 1, 8).astype(int):
        for rect, color in zip(veh.rectangles(states[k]), ("r",) + ("b", "c", "m") * veh.n_trailers):
            ax.fill(*np.vstack([rect, rect[:1]]).T, fill=False, ec=color, lw=0.7)
    ax.plot(scenario.goal.x, scenario.goal.y, "g*", ms=12, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{scenario.name}: x-y path")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    written.append(_save(fig, out_dir / "xy.png"))

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    s = scenario.settings
    axes[0].plot(t, controls[:, 0], "b-")
    axes[0].axhline(s.speed_max, color="r", ls="--", lw=0.8)
    axes[0].axhline(-s.speed_max, color="r", ls="--", lw=0.8)
    axes[0].set_ylabel("speed [m/s]")
    axes[1].plot(t, controls[:, 1], "b-")
    axes[1].axhline(s.steering_max, color="r", ls="--", lw=0.8)
    axes[1].axhline(-s.steering_max, color="r", ls="--", lw=0.8)
    axes[1].set_ylabel("steering [rad]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title(f"{scenario.name}: applied controls")
    for a in axes:
        a.grid(alpha=0.3)
    written.append(_save(fig, out_dir / "controls.png"))

    fig, ax = plt.subplots(figsize=(8, 3.5))
    t_states = np.concatenate([[0.0], t])
    for i in range(veh.n_trailers):
        ax.plot(t_states, states[:, 3 + i], "-", label="hitch angle" + (f" {i + 1}" if veh.n_trailers > 1 else ""))
    ax.axhline(s.hitch_max, color="r", ls="--", lw=0.8, label="limit")
    ax.axhline(-s.hitch_max, color="r", ls="--", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("hitch [rad]")
    ax.set_title(f"{scenario.name}: hitch angle")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    written.append(_save(fig, out_dir / "hitch.png"))

    if scenario.path is not None:
        err = polyline_distance(states[:, :2], scenario.path.points)
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t_states, err * 100.0, "b-")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("tracking error [cm]")
        ax.set_title(f"{scenario.name}: distance of the trailer axle to the path")
        ax.grid(alpha=0.3)
        written.append(_save(fig, out_dir / "error.png"))
    return written


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
