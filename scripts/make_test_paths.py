"""Write the waypoint files of the transient scenarios (config/waypoints/s_curve.csv, figure_eight.csv).

    python scripts/make_test_paths.py

s_curve: 2 m straight along +x, a 90 degree left arc of radius 6 m, a 90 degree right arc of
radius 6 m, 6 m straight (room for the trailer to straighten before the goal). figure_eight: two circles of radius 5 m that touch at the origin, the
right one driven counter-clockwise in full, then the left one clockwise for three quarters.
Points every 0.1 m or closer.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent.parent / "config" / "waypoints"


def arc(center, radius, a0, a1, spacing=0.1):
    n = max(2, int(math.ceil(abs(a1 - a0) * radius / spacing)) + 1)
    a = np.linspace(a0, a1, n)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])


def line(p0, p1, spacing=0.1):
    n = max(2, int(math.ceil(math.dist(p0, p1) / spacing)) + 1)
    return np.linspace(p0, p1, n)


def s_curve(radius=6.0, lead=2.0, lead_out=6.0):
    first = arc((lead, radius), radius, -math.pi / 2, 0.0)                   # left turn to heading +y
    second = arc((lead + 2 * radius, radius), radius, math.pi, math.pi / 2)  # right turn back to +x
    end = second[-1]
    return np.vstack([line((0.0, 0.0), (lead, 0.0))[:-1], first, second[1:],
                      line(end, (end[0] + lead_out, end[1]))[1:]])


def figure_eight(radius=5.0):
    right = arc((0.0, radius), radius, -math.pi / 2, 1.5 * math.pi)          # from the origin heading +x
    left = arc((0.0, -radius), radius, math.pi / 2, -math.pi)                # clockwise, 3/4 of it
    return np.vstack([right, left[1:]])


def main() -> None:
    for name, points in (("s_curve", s_curve()), ("figure_eight", figure_eight())):
        path = OUT / f"{name}.csv"
        np.savetxt(path, points, fmt="%.4f", delimiter=",", header="x,y", comments="")
        print(f"{path}: {len(points)} points")


if __name__ == "__main__":
    main()
