"""ROS parameters for the settings dataclasses: one declaration per field, described and bounded
from the dataclass itself, read back into a validated instance."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Mapping

import numpy as np
from rclpy.parameter import Parameter

from tt_common.errors import ConfigError
from tt_common.fields import field_docs
from tt_common.ros.node import ParamError, declare
from tt_common.vehicle import VEHICLE_RANGES, VehicleParams


def declare_fields(node, prefix: str, cls: type, defaults: Any, ranges: Mapping[str, tuple[float, float]],
                   read_only: Iterable[str] = (), all_read_only: bool = False) -> dict[str, Any]:
    """Declare ``<prefix>.<field>`` for every field of the dataclass ``cls`` with the value of
    ``defaults`` as default, the field's docstring as description and ``ranges`` as bounds.
    Returns ``{field: value}``; two-element tuples (ranges) come back as tuples."""
    docs = field_docs(cls)
    read_only = set(read_only)
    values = {}
    for f in dataclasses.fields(cls):
        default = getattr(defaults, f.name)
        is_pair = isinstance(default, tuple)
        if is_pair:
            # an empty list is declared by its type (rclpy would take [] for a byte array)
            default = [float(v) for v in default] or Parameter.Type.DOUBLE_ARRAY
        lo, hi = ranges.get(f.name, (None, None))
        if is_pair:
            lo = hi = None          # ranges of arrays are checked by validate()
        value = declare(node, f"{prefix}.{f.name}", default, docs[f.name] or f.name, low=lo, high=hi,
                        read_only=all_read_only or f.name in read_only)
        values[f.name] = tuple(value or ()) if is_pair else value
    return values


def obstacle_triples(values, name: str = "obstacles") -> np.ndarray:
    """(K, 3) x, y, radius of a flat double-array parameter ``[x1, y1, r1, x2, ...]`` (None: no obstacles);
    raises :class:`ParamError` unless it holds finite triples with radius > 0."""
    flat = [] if values is None else list(values)
    if len(flat) % 3 or not all(math.isfinite(v) for v in flat) or any(r <= 0 for r in flat[2::3]):
        raise ParamError(f"parameter {name!r}: expected finite [x, y, radius > 0, ...] triples, got {flat}")
    return np.array(flat, dtype=float).reshape(-1, 3)


def declare_vehicle(node) -> VehicleParams:
    """The ``vehicle.*`` parameters (defaults: the package's ``config/vehicle.yaml``), read-only."""
    values = declare_fields(node, "vehicle", VehicleParams, VehicleParams.load(), VEHICLE_RANGES, all_read_only=True)
    try:
        vehicle = VehicleParams.from_mapping(values, where="parameter vehicle")
    except ConfigError as exc:
        raise ParamError(str(exc)) from None
    return vehicle
