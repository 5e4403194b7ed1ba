"""Dubins paths: the shortest curves of bounded curvature between two poses, driving one way.

A Dubins path (Dubins 1957; Shkel & Lumelsky 2001 for the closed forms used here) joins two
oriented points by at most three pieces, each an arc of radius ``R`` turning left (``L``) or right
(``R``) or a straight line (``S``): one of the six words LSL, RSR, LSR, RSL, RLR, LRL. The planner
uses them as the initial guesses of the whole-mission trajectory optimisation
(:mod:`nmpc_planner.maneuver`): the trailer axle's path, in its direction of travel, with ``R``
above the trailer's tightest steady turn. A guess of this family exists for every pair of poses,
whatever the heading change (up to 180 deg and beyond) and however close the goal, which a
straight-line or visibility-graph route does not give.

Pure numpy: no rclpy, no CasADi.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
TWO_PI = 2.0 * math.pi


def _mod(angle: float) -> float:
    return angle % TWO_PI


@dataclasses.dataclass(frozen=True)
class DubinsPath:
    """One Dubins path: its word, the three piece lengths [m] and the radius [m] of its arcs."""

    start: tuple[float, float, float]
    """Start ``(x, y, heading)`` [m, m, rad], heading in the direction of travel."""
    word: str
    lengths: tuple[float, float, float]
    radius: float

    @property
    def length(self) -> float:
        return float(sum(self.lengths))

    def sample(self, spacing: float = 0.1) -> np.ndarray:
        """Points ``(K, 3)``: x, y and heading of travel every ``spacing`` metres (and at the end)."""
        x, y, h = self.start
        out = [(x, y, h)]
        for piece, length in zip(self.word, self.lengths):
            n = max(1, int(math.ceil(length / spacing)))
            ds = np.linspace(0.0, length, n + 1)[1:]
            if piece == "S":
                pts = np.column_stack([x + ds * math.cos(h), y + ds * math.sin(h), np.full(n, h)])
            else:
                turn = 1.0 if piece == "L" else -1.0
                heading = h + turn * ds / self.radius
                pts = np.column_stack([x + turn * self.radius * (np.sin(heading) - math.sin(h)),
                                       y - turn * self.radius * (np.cos(heading) - math.cos(h)), heading])
            out.extend(map(tuple, pts))
            x, y, h = out[-1]
        return np.array(out)

    def end(self) -> np.ndarray:
        """The pose ``(x, y, heading)`` the path ends on (heading wrapped to (-pi, pi])."""
        x, y, h = self.sample(spacing=max(self.length, 1e-3))[-1]
        return np.array([x, y, math.atan2(math.sin(h), math.cos(h))])


def _words(alpha: float, beta: float, d: float) -> dict[str, tuple[float, float, float]]:
    """Normalised piece lengths (radius 1) of each word that exists, for the start heading ``alpha``
    and the goal heading ``beta`` relative to the line between the two points, ``d`` apart."""
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    out: dict[str, tuple[float, float, float]] = {}
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if p2 >= 0.0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out["LSL"] = (_mod(-alpha + tmp), math.sqrt(p2), _mod(beta - tmp))
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if p2 >= 0.0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out["RSR"] = (_mod(alpha - tmp), math.sqrt(p2), _mod(-beta + tmp))
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= 0.0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out["LSR"] = (_mod(-alpha + tmp), p, _mod(-beta + tmp))
    p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= 0.0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out["RSL"] = (_mod(alpha - tmp), p, _mod(beta - tmp))
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(c) <= 1.0:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out["RLR"] = (t, p, _mod(alpha - beta - t + p))
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(c) <= 1.0:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out["LRL"] = (t, p, _mod(beta - alpha - t + p))
    return out


def dubins_paths(start: np.ndarray, goal: np.ndarray, radius: float, tolerance: float = 1e-6) -> list[DubinsPath]:
    """Every Dubins path from ``start`` to ``goal`` (``(x, y, heading)`` each, heading of travel)
    with arcs of ``radius`` [m], shortest first. Each one is checked: it ends on ``goal`` within
    ``tolerance`` relative to its length (a word whose closed form does not close is dropped)."""
    if not radius > 0.0:
        raise ValueError(f"radius: must be > 0, got {radius!r}")
    x0, y0, h0 = (float(v) for v in start[:3])
    x1, y1, h1 = (float(v) for v in goal[:3])
    dx, dy = x1 - x0, y1 - y0
    d = math.hypot(dx, dy) / radius
    theta = math.atan2(dy, dx) if d > 0 else 0.0
    alpha, beta = _mod(h0 - theta), _mod(h1 - theta)
    paths = []
    for word, (t, p, q) in _words(alpha, beta, d).items():
        lengths = (t * radius, p * radius, q * radius)
        path = DubinsPath((x0, y0, h0), word, lengths, radius)
        end = path.end()
        miss = math.hypot(end[0] - x1, end[1] - y1) + radius * abs(math.remainder(end[2] - h1, TWO_PI))
        if miss <= tolerance * max(1.0, path.length):
            paths.append(path)
    return sorted(paths, key=lambda p: p.length)
