"""The point layout of the lidar's clouds (a Velodyne driver's fields), shared by the simulator and the ROS conversions."""

import numpy as np

POINT_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("ring", "<u2"),
                        ("pad", "<u2")])
"""20-byte point: the PointCloud2 layout published on ``/points_raw``."""
