"""The control backend of a planner, chosen by ``planner.solver``: the one place that builds it.

Every backend has the interface of :class:`nmpc_planner.ocp.NmpcSolver` (``solve``, ``reset``,
``N``, ``M``, ``circles``, ``speed_cap``, ``speed_allowed``, ``qp_solver``): the CasADi backends
(``ipopt``, ``fatrop``, ``sqp``, ``sqp_rti``, ``rti``) are that class, ``acados`` is
:class:`nmpc_planner.acados_backend.AcadosSolver`.
"""

from __future__ import annotations

from nmpc_planner.ocp import NmpcSettings, NmpcSolver
from tt_common.vehicle import VehicleParams


def make_solver(settings: NmpcSettings, vehicle: VehicleParams):
    """The backend of ``settings.solver`` for ``vehicle``, built (an acados solver compiled, or loaded
    from its cache). Raises :class:`nmpc_planner.acados_backend.AcadosUnavailable` (a ConfigError
    naming what is missing) where acados cannot be used."""
    if settings.solver == "acados":
        from nmpc_planner.acados_backend import AcadosSolver

        return AcadosSolver(settings, vehicle)
    return NmpcSolver(settings, vehicle)
