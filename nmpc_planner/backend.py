"""The control backend of a planner, chosen by ``planner.solver``: the one place that builds it.

Every backend implements :class:`nmpc_planner.ocp.ControlBackend` (``solve``, ``reset``, ``N``, ``M``,
``circles``, ``speed_cap``, ``speed_allowed``, ``qp_solver``):

========== ====================================================================================
``ipopt``   :class:`nmpc_planner.casadi_ocp.IpoptBackend` (the paper's; either shooting)
``fatrop``  :class:`nmpc_planner.casadi_ocp.FatropBackend`
``sqp``     :class:`nmpc_planner.casadi_ocp.SqpBackend`
``sqp_rti`` :class:`nmpc_planner.casadi_ocp.SqpRtiBackend`
``rti``     :class:`nmpc_planner.rti.RtiMultipleShooting` or :class:`nmpc_planner.rti.RtiSingleShooting`
``acados``  :class:`nmpc_planner.acados_backend.AcadosBackend`
========== ====================================================================================
"""

from __future__ import annotations

from nmpc_planner.casadi_ocp import FatropBackend, IpoptBackend, SqpBackend, SqpRtiBackend
from nmpc_planner.ocp import SOLVERS, ControlBackend, NmpcSettings
from nmpc_planner.rti import RtiMultipleShooting, RtiSingleShooting
from tt_common.errors import ConfigError
from tt_common.vehicle import VehicleParams

_CASADI: dict[str, type[ControlBackend]] = {"ipopt": IpoptBackend, "fatrop": FatropBackend, "sqp": SqpBackend,
                                             "sqp_rti": SqpRtiBackend}


def backend_class(settings: NmpcSettings) -> type[ControlBackend]:
    """The class of ``settings.solver`` (for ``rti``: of its ``shooting``)."""
    if settings.solver == "acados":
        from nmpc_planner.acados_backend import AcadosBackend   # ctypes and acados_template only when chosen

        return AcadosBackend
    if settings.solver == "rti":
        return RtiMultipleShooting if settings.shooting == "multiple" else RtiSingleShooting
    return _CASADI[settings.solver]


assert set(_CASADI) | {"rti", "acados"} == set(SOLVERS), "every planner.solver has a backend"


def make_solver(settings: NmpcSettings, vehicle: VehicleParams) -> ControlBackend:
    """The backend of ``settings.solver`` for ``vehicle``, built (an acados solver compiled, or loaded
    from its cache). Raises :class:`nmpc_planner.acados_backend.AcadosUnavailable` (a ConfigError
    naming what is missing) where acados cannot be used, a ConfigError for bad settings."""
    cls = backend_class(settings.validate())
    if vehicle.n_trailers > 1 and settings.solver == "acados":
        raise ConfigError(f"planner.solver: acados drives one trailer, the vehicle has {vehicle.n_trailers} "
                          "(vehicle.extra_trailer_length); use ipopt, rti, fatrop, sqp or sqp_rti")
    return cls(settings, vehicle)
