"""Point-cloud filters of the lidar pipeline: voxel grid, range crop, own-vehicle removal, ground.

Pure NumPy (open3d is used only where it is much faster). Every function takes and returns
``(n, 3)`` float arrays in one frame, the sensor frame unless said otherwise.
"""

from __future__ import annotations

import numpy as np


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point per occupied voxel: the centroid of its points, in voxel (x, y, z) order.

    The voxel index is packed into one int64 key, so the grouping is one 1-D sort
    (``np.unique(axis=0)`` on the index rows took 10 ms on a 17k-point scan, ``np.unique`` of the
    keys 1 ms, this 0.3 ms: an unstable sort, then sums over the runs of equal keys).
    """
    if len(points) == 0 or voxel <= 0.0:
        return points
    # (3, n), C order: NumPy's axis-0 min of an (n, 3) array is 40x slower than these row reductions
    keys = np.floor(points.T / voxel, order="C").astype(np.int64)
    lo, hi = keys.min(axis=1), keys.max(axis=1)
    span = hi - lo + 1
    if float(span[0]) * float(span[1]) * float(span[2]) < 2.0 ** 62:
        flat = ((keys[0] - lo[0]) * span[1] + (keys[1] - lo[1])) * span[2] + (keys[2] - lo[2])
        order = np.argsort(flat)
        sorted_keys = flat[order]
        change = sorted_keys[1:] != sorted_keys[:-1]
    else:    # too many voxels for one int64 key: sort on the three indices
        order = np.lexsort(keys[::-1])
        sorted_rows = keys[:, order]
        change = np.any(sorted_rows[:, 1:] != sorted_rows[:, :-1], axis=0)
    starts = np.concatenate([[0], np.flatnonzero(change) + 1])
    counts = np.diff(np.append(starts, len(points)))
    return np.add.reduceat(points[order], starts, axis=0) / counts[:, None]


def crop_range(points: np.ndarray, min_range: float, max_range: float, z_min: float = -np.inf,
               z_max: float = np.inf) -> np.ndarray:
    r = np.hypot(points[:, 0], points[:, 1])
    keep = (r >= min_range) & (r <= max_range) & (points[:, 2] >= z_min) & (points[:, 2] <= z_max)
    return points[keep]


def remove_box(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Drop the points inside an axis-aligned box (the own vehicle's footprint in the sensor frame)."""
    inside = np.ones(len(points), dtype=bool)
    for d in range(3):   # column by column: an axis-1 reduction of an (n, 3) array is several times slower
        inside &= (points[:, d] >= lo[d]) & (points[:, d] <= hi[d])
    return points[~inside]


def ground_by_height(points: np.ndarray, sensor_height: float, threshold: float) -> np.ndarray:
    """Mask of ground points: below ``threshold`` above a flat ground ``sensor_height`` under the sensor."""
    return points[:, 2] < -sensor_height + threshold


def fit_plane_ransac(points: np.ndarray, threshold: float, iterations: int = 100, seed: int = 0,
                     max_tilt: float = 0.35) -> tuple[np.ndarray, float] | None:
    """RANSAC plane ``n . p + d = 0`` (unit ``n`` pointing up) with the most inliers.

    Only near-horizontal candidate planes (tilt below ``max_tilt`` rad) are considered, so a
    wall never wins. The winner is refined by least squares on its inliers. None if no
    candidate was found.
    """
    if len(points) < 3:
        return None
    rng = np.random.default_rng(seed)
    # all candidates at once: draw index triples, drop the repeated ones, one normal per triple
    triples = rng.integers(0, len(points), size=(iterations, 3))
    distinct = (triples[:, 0] != triples[:, 1]) & (triples[:, 1] != triples[:, 2]) & (triples[:, 0] != triples[:, 2])
    a, b, c = (points[triples[distinct, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-9
    n = n[ok] / norm[ok, None]
    n *= np.where(n[:, 2] < 0, -1.0, 1.0)[:, None]
    level = n[:, 2] >= np.cos(max_tilt)
    if not np.any(level):
        return None
    n, d = n[level], -np.einsum("ij,ij->i", n[level], a[ok][level])
    # one matrix-vector product per candidate: a single (n, 3) x (3, k) product would be faster
    # alone, but it starts OpenBLAS's threads, whose spin-wait took 4x this node's CPU time
    counts = [np.count_nonzero(np.abs(points @ normal + offset) < threshold) for normal, offset in zip(n, d)]
    best = int(np.argmax(counts))       # the first of the best, as a sequential RANSAC would keep
    n, d = n[best], float(d[best])
    inliers = points[np.abs(points @ n + d) < threshold]
    centroid = inliers.mean(axis=0)
    _, _, vt = np.linalg.svd(inliers - centroid, full_matrices=False)
    n = vt[-1] if vt[-1][2] > 0 else -vt[-1]
    return n, -float(n @ centroid)


def ground_by_plane(points: np.ndarray, threshold: float, seed: int = 0,
                    candidate_height: float | None = None, sensor_height: float | None = None) -> np.ndarray:
    """Mask of ground points by a RANSAC plane fit (handles a sloped or offset ground).

    With ``sensor_height``, candidates are drawn from the points below ``candidate_height``
    above the nominal ground, which keeps the fit on the ground in a cluttered scene.
    """
    pool = points
    if sensor_height is not None and candidate_height is not None:
        low = points[points[:, 2] < -sensor_height + candidate_height]
        if len(low) >= 3:
            pool = low
    plane = fit_plane_ransac(pool, threshold, seed=seed)
    if plane is None:
        return np.zeros(len(points), dtype=bool)
    n, d = plane
    return points @ n + d < threshold
