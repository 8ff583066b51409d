"""deadtime: control of processes with dead time, constraints and modelling errors.

The support package of the *deadtime* course (after L. R. da Silva, UFSC 2023).

Plants and models
    :class:`DelayedTF`, :func:`fopdt`, :func:`ipdt`, :func:`ufopdt`,
    :func:`parse_plant`, :func:`c2d`, :class:`DiscreteModel`
Controllers
    :class:`Controller` (the protocol), :class:`DiscreteController`,
    :class:`LinearController`
Dead-time compensators and PID from the FSP
    :class:`SmithPredictor`, :class:`FilteredSmithPredictor`,
    :func:`robustness_filter`, :func:`fsp_discrete_blocks`, :func:`fsp_tuning` (:class:`FSPDesign`),
    :func:`pid_from_fsp` (:class:`SeriesPID`, :class:`PIDController`),
    :func:`first_order_model`
Constraints
    :class:`ConstraintMapping`, :func:`output_bounds`, :func:`control_interval`;
    anti-windup is the ``antiwindup=`` option of the controllers
    (:mod:`deadtime.antiwindup`)
Predictive control
    :class:`GPC`, :class:`DTCGPC`, :func:`diophantine`, :class:`QPInfeasible`
The control signal governor
    :class:`CSG`, :class:`GovernedGPC` (a GPC with ``Nu = 2`` whose constrained
    move, output limits included, the governor gives), :func:`csg_constants`,
    :func:`pid_from_gpc` (:class:`GPCPID`, :class:`GPCPIDController`)
Simulation
    :func:`simulate`, :class:`Limits`, :class:`SimResult`, :func:`step`, and the
    closed-loop figures :func:`time_axes`, :func:`plot_run`, :func:`plot_runs`,
    :func:`label_time_axes`, :func:`shade_active`
Indices
    :func:`performance_index` (J), :func:`margins` (Ms, DM, PM, wc),
    :func:`robustness_index` (RI), :func:`uncertainty_bound`, :func:`plot_robustness`
"""

from .limits import Limits, control_interval, output_bounds
from .plants import DelayedTF, fopdt, ipdt, parse_plant, ufopdt
from .discretize import DiscreteModel, IllConditionedModel, as_discrete_model, c2d, zoh_state_space
from .controller import Analysable, Controller, DiscreteController, LinearController
from .fsp import FirstOrderModel, FSPDesign, first_order_model, fsp_tuning
from .smith import FilteredSmithPredictor, SmithPredictor, fsp_discrete_blocks, robustness_filter
from .pid import PIDController, SeriesPID, pid_from_fsp
from .gpc import DTCGPC, GPC, QPInfeasible, diophantine
from .mapping import ConstraintMapping
from .csg import CSG, GovernedGPC, csg_constants
from .pid_gpc import GPCPID, GPCPIDController, pid_from_gpc
from .signals import Signal, step
from .simulate import SimResult, SimulationDiverged, label_time_axes, plot_run, plot_runs, shade_active, simulate, time_axes
from .indices import (
    Margins,
    loop_response,
    margins,
    performance_index,
    plot_robustness,
    robustness_index,
    uncertainty_bound,
)

__version__ = "0.1.0"

__all__ = [
    "DelayedTF", "fopdt", "ipdt", "ufopdt", "parse_plant",
    "DiscreteModel", "c2d", "zoh_state_space", "as_discrete_model", "IllConditionedModel",
    "Controller", "Analysable", "DiscreteController", "LinearController",
    "FirstOrderModel", "FSPDesign", "first_order_model", "fsp_tuning",
    "FilteredSmithPredictor", "SmithPredictor", "fsp_discrete_blocks", "robustness_filter",
    "PIDController", "SeriesPID", "pid_from_fsp",
    "GPC", "DTCGPC", "QPInfeasible", "diophantine",
    "ConstraintMapping", "output_bounds", "control_interval",
    "CSG", "GovernedGPC", "csg_constants", "GPCPID", "GPCPIDController", "pid_from_gpc",
    "Signal", "step", "Limits", "SimResult", "SimulationDiverged", "simulate", "shade_active", "time_axes", "plot_run", "plot_runs",
    "label_time_axes",
    "Margins", "margins", "loop_response", "performance_index", "robustness_index",
    "uncertainty_bound", "plot_robustness",
]
