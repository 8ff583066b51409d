"""The CSPS tool of chapter 4 as a plain-Python session: five panels, a run, a script that repeats it.

The thesis's *constrained SISO-process simulator* (Fig. 25, sections
4.1.1-4.1.3) has five panels: *Process*, *Simulation*, *Constraints*,
*Controller* and *Performance and robustness*.  A :class:`Session` holds one
dataclass per panel and runs them::

    s = Session.example("boiler")              # case study 4.2
    s.controller.T0 = 4.0
    s.constraints.antiwindup = "ER"
    run = s.run()                              # the simulation and the indices
    print(run.summary())
    print(s.to_python())                       # public deadtime calls that repeat the run exactly

Nothing here draws a widget: an app edits a session and draws its runs, so
everything an app can do is a call a test (or a user's script) can make.

How a run is built
------------------
The session turns its panels into a *recipe*: a short list of calls of
public ``deadtime`` functions (parse the plant, sample the model, design the
controller, simulate, compute the indices).  :meth:`Session.run` performs
those calls; :meth:`Session.to_python` writes the same calls as a script.
One list for both, so the script repeats the run to the last bit, and no
text typed by a user is ever evaluated: plant strings go to the parser
(:func:`deadtime.parse_plant`), numbers are checked and written with
``repr``.

Bad input raises :class:`FieldError`, a ``ValueError`` that names the panel
field it concerns (``"process.plant"``, ``"controller.T0"``...), so an app
can show the message next to that field and keep the last good run on
screen.  A loop that runs but diverges, or a QP that is infeasible at some
samples, gives a run whose :attr:`Run.problems` say so ("retune").

Anti-windup "IA" on the FSP of an integrating model (whose primary
controller is a pure gain) runs as the thesis's tool ran it (Fig. 27), and
the run's :attr:`Run.problems` say what it does: without an integrator the
incremental algorithm loses the clipped part of every increment for good
(:class:`deadtime.antiwindup.IncrementalWithoutIntegrator`).

Indices: ``J`` is eq. 2.75 on the per-sample scale that reproduces the
thesis's tables (``J_time`` is the time integral, ``J * Ts``); ``Ms``, ``DM``,
``GM`` and ``PM`` of the loop with the model (:func:`deadtime.margins`);
``R_I(w)`` (eq. 2.76) against ``|dP(w)|``, the error of the model against
the plant, and against the band of a stated model error (gain, time
constant and dead time in percent, :func:`deadtime.uncertainty_bound`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import time
import warnings
from typing import Any

import numpy as np

from .antiwindup import IncrementalWithoutIntegrator
from .discretize import IllConditionedModel, c2d
from .fsp import fsp_tuning
from .gpc import DTCGPC, GPC, QPInfeasible
from .indices import margins, performance_index, robustness_index, uncertainty_bound
from .limits import Limits
from .pid import SeriesPID, pid_from_fsp
from .pid_gpc import pid_from_gpc
from .plants import parse_plant
from .signals import step
from .simulate import label_time_axes, plot_run, simulate, time_axes
from .smith import FilteredSmithPredictor

__all__ = [
    "FieldError",
    "ProcessPanel",
    "SimulationPanel",
    "ConstraintsPanel",
    "ControllerPanel",
    "AnalysisPanel",
    "Run",
    "Session",
    "EXAMPLES",
    "FAMILIES",
    "ANTIWINDUP",
]

#: Controller families of the Controller panel (sec. 4.1.3).
FAMILIES = ("PID", "FSP", "GPC", "DTC-GPC", "PID-GPC")
#: Tunings per family.
TUNINGS = {"PID": ("T0", "manual"), "FSP": ("T0", "GPC", "manual"), "GPC": ("GPC",), "DTC-GPC": ("GPC",),
           "PID-GPC": ("GPC",)}
#: Anti-windup choices of the Constraints panel (sec. 4.1.2; RG, the reference governor, is the course's own).
ANTIWINDUP = (None, "IA", "BC", "ER", "RG")


class FieldError(ValueError):
    """Bad input for one field of a panel: the message is meant to be shown next to that field.

    Parameters
    ----------
    field : str
        ``"<panel>.<field>"``, e.g. ``"process.plant"`` or ``"controller.T0"``.
    message : str
        What is wrong, in words for the user.

    Examples
    --------
    >>> err = FieldError("process.Ts", "Ts must be > 0, got 0")
    >>> err.field, str(err)
    ('process.Ts', 'process.Ts: Ts must be > 0, got 0')
    """

    def __init__(self, field: str, message: str) -> None:
        self.field, self.message = str(field), str(message)
        super().__init__(f"{self.field}: {self.message}")


# --------------------------------------------------------------------------
# the five panels
# --------------------------------------------------------------------------


@dataclasses.dataclass
class ProcessPanel:
    """The Process panel (sec. 4.1.1): the plant, the model of the model-based controllers, the sampling period.

    Parameters
    ----------
    plant : str
        ``P(s)`` as a CSPS-style string, e.g. ``"1/(s+1)*exp(-2*s)"`` (eq. 4.1).
    model : str
        ``P_n(s)``, the model the controllers are designed for.
    Ts : float
        Sampling period (time unit of the plant strings), > 0.

    Examples
    --------
    >>> ProcessPanel().plant
    '1/(s+1)*exp(-2*s)'
    """

    plant: str = "1/(s+1)*exp(-2*s)"
    model: str = "1/(s+1)*exp(-2*s)"
    Ts: float = 0.1


@dataclasses.dataclass
class SimulationPanel:
    """The Simulation panel: duration, reference step, load step, measurement noise.

    Parameters
    ----------
    t_end : float
        Duration, > 0.
    r_amplitude, r_time : float
        The reference step ``r_amplitude`` at ``r_time``.
    q_amplitude, q_time : float
        The load step at the plant's input (0: none).
    noise_var : float
        Variance of the white measurement noise (>= 0).
    seed : int
        Seed of the noise.

    Examples
    --------
    >>> SimulationPanel().t_end
    40.0
    """

    t_end: float = 40.0
    r_amplitude: float = 1.0
    r_time: float = 1.0
    q_amplitude: float = -0.2
    q_time: float = 20.0
    noise_var: float = 0.0
    seed: int = 0


@dataclasses.dataclass
class ConstraintsPanel:
    """The Constraints panel (sec. 4.1.2): limits, anti-windup, constraint mapping.

    Parameters
    ----------
    enabled : bool
        Whether the limits apply (the panel's "enable constraints" box).
    u_min, u_max : float or None
        Magnitude limits of the control (None: none on that side).
    du_max : float or None
        Rate limit ``|du| <= du_max`` per sample (the thesis's ``du_sat``).
    y_min, y_max : float or None
        Output limits (for constraint mapping and the GPCs).
    antiwindup : {None, "IA", "BC", "ER", "RG"}
        Anti-windup of the PID and FSP.
    Tt : float or None
        Tracking time of back-calculation (None: the library's default).
    mapping : int or None
        Horizon N of constraint mapping (sec. 3.2.1) for the PID and FSP; None: off.
    soft_y : float or None
        Weight of the softened output limits of the GPCs (None: hard).

    Examples
    --------
    >>> ConstraintsPanel(enabled=True, u_min=-0.05, u_max=0.05).antiwindup is None
    True
    """

    enabled: bool = False
    u_min: float | None = None
    u_max: float | None = None
    du_max: float | None = None
    y_min: float | None = None
    y_max: float | None = None
    antiwindup: str | None = None
    Tt: float | None = None
    mapping: int | None = None
    soft_y: float | None = None


@dataclasses.dataclass
class ControllerPanel:
    """The Controller panel (sec. 4.1.3): family, tuning and its parameters.

    Parameters
    ----------
    family : {"PID", "FSP", "GPC", "DTC-GPC", "PID-GPC"}
        PID (eq. 2.17), DTC as a filtered Smith predictor, the MPCs, or the
        PID from a GPC with the control signal governor (ch. 5).
    tuning : {"T0", "manual", "GPC"}
        PID: ``"T0"`` (the FSP rule, sec. 2.1.3) or ``"manual"`` (kc, Ti,
        Td, alpha); FSP: ``"T0"``, ``"GPC"`` (the unconstrained GPC as an
        FSP, eqs. 2.45-2.47) or ``"manual"`` (discrete F, C, Fr); the GPCs
        and PID-GPC: ``"GPC"``.
    T0 : float
        Closed-loop time constant of the T0 rules.
    kc, Ti, Td, alpha : float
        Manual series PID (eq. 2.17).
    N, Nu : int
        Prediction and control horizons.
    lam : float
        Weight of the control increments.
    F, C, Fr : tuple of two sequences
        Manual FSP blocks as ``(num, den)`` in powers of ``z^-1``; ``Fr`` is
        also the DTC-GPC's predictor filter (eq. 4.7 is
        ``([0, 1.13, -1.12], [1, -0.99])``).

    Examples
    --------
    >>> ControllerPanel().family
    'PID'
    """

    family: str = "PID"
    tuning: str = "T0"
    T0: float = 1.0
    kc: float = 1.0
    Ti: float = 1.0
    Td: float = 0.0
    alpha: float = 0.1
    N: int = 20
    Nu: int = 2
    lam: float = 1.0
    F: tuple = ((1.0,), (1.0,))
    C: tuple = ((1.0,), (1.0,))
    Fr: tuple = ((1.0,), (1.0,))


@dataclasses.dataclass
class AnalysisPanel:
    """The Performance and robustness panel: what the indices are computed with.

    Parameters
    ----------
    robustness : bool
        Compute Ms, DM, GM and R_I (slower than the simulation); default True.
    gain_error, tau_error, delay_error : float
        The model error the R_I plot is compared with, in percent of the
        model's gain, time constant(s) and dead time (eq. 2.76's bound).
    n_w : int
        Points of the frequency grid of R_I.

    Examples
    --------
    >>> AnalysisPanel().delay_error
    0.0
    """

    robustness: bool = True
    gain_error: float = 0.0
    tau_error: float = 0.0
    delay_error: float = 0.0
    n_w: int = 300


#: The course's processes, ready to load with :meth:`Session.example`.
EXAMPLES = {
    "first-order": dict(process=dict(plant="1/(s+1)*exp(-2*s)", model="1/(s+1)*exp(-2*s)", Ts=0.1),
                        simulation=dict(t_end=40.0, r_time=1.0, q_amplitude=-0.2, q_time=20.0),
                        controller=dict(family="PID", tuning="T0", T0=1.0)),
    "boiler": dict(process=dict(plant="2*exp(-5*s)/(s*(s+1)*(0.5*s+1)*(0.1*s+1))", model="2/s*exp(-6.5*s)", Ts=0.5),
                   simulation=dict(t_end=250.0, r_time=1.0, q_amplitude=-0.04, q_time=100.0),
                   constraints=dict(enabled=True, u_min=-0.05, u_max=0.05, du_max=0.01, y_min=0.0, y_max=1.1),
                   controller=dict(family="PID", tuning="T0", T0=4.0)),
    "shower": dict(process=dict(plant="18.7*exp(-8*s)/(13.7*s+1)", model="18.7*exp(-8*s)/(13.7*s+1)", Ts=1.0),
                   simulation=dict(t_end=400.0, r_amplitude=14.0, r_time=5.0, q_amplitude=-0.15, q_time=200.0),
                   constraints=dict(enabled=True, u_min=0.0, u_max=1.0, antiwindup="ER"),
                   controller=dict(family="PID", tuning="T0", T0=8.0)),
    "case-3.1.2": dict(process=dict(plant="exp(-2*s)/(s^2+0.8*s+1)", model="exp(-2.7*s)/(0.62*s+1)", Ts=0.1),
                       simulation=dict(t_end=100.0, r_time=1.0, q_amplitude=-0.2, q_time=50.0, noise_var=0.02),
                       controller=dict(family="PID", tuning="T0", T0=2.0)),
    "integrator": dict(process=dict(plant="exp(-s)/s", model="exp(-s)/s", Ts=0.1),
                       simulation=dict(t_end=100.0, r_time=1.0, q_amplitude=-0.2, q_time=50.0),
                       constraints=dict(enabled=True, u_min=-0.1, u_max=0.6, du_max=0.1, y_min=0.0, y_max=1.1,
                                        antiwindup="ER", mapping=9),
                       controller=dict(family="PID", tuning="T0", T0=0.72)),
}


# --------------------------------------------------------------------------
# recipes: the calls a run makes, performed or written out
# --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Ref:
    name: str


@dataclasses.dataclass
class _Step:
    target: str
    func: str                     # "dt.<name>" or "<ref>.<method>"
    args: tuple = ()
    kwargs: dict = dataclasses.field(default_factory=dict)
    field: str = ""               # the panel field an error of this step concerns


_PUBLIC = {
    "dt.parse_plant": parse_plant, "dt.c2d": c2d, "dt.Limits": Limits, "dt.step": step,
    "dt.pid_from_fsp": pid_from_fsp, "dt.SeriesPID": SeriesPID, "dt.fsp_tuning": fsp_tuning, "dt.GPC": GPC,
    "dt.DTCGPC": DTCGPC, "dt.FilteredSmithPredictor": FilteredSmithPredictor, "dt.pid_from_gpc": pid_from_gpc,
    "dt.simulate": simulate,
}


def _literal(value: Any) -> str:
    if isinstance(value, _Ref):
        return value.name
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else f"float({str(value)!r})"
    if isinstance(value, tuple):
        inner = ", ".join(_literal(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if isinstance(value, list):
        return "[" + ", ".join(_literal(v) for v in value) + "]"
    return repr(value)


def _render(step: _Step) -> str:
    parts = [_literal(a) for a in step.args] + [f"{k}={_literal(v)}" for k, v in step.kwargs.items()]
    return f"{step.target} = {step.func}({', '.join(parts)})"


def _resolve(value: Any, values: dict) -> Any:
    if isinstance(value, _Ref):
        name, _, attr = value.name.partition(".")
        return getattr(values[name], attr) if attr else values[name]
    if isinstance(value, tuple):
        return tuple(_resolve(v, values) for v in value)
    if isinstance(value, list):
        return [_resolve(v, values) for v in value]
    return value


def _perform(step: _Step, values: dict) -> Any:
    if step.func in _PUBLIC:
        fn = _PUBLIC[step.func]
    else:
        owner, method = step.func.split(".", 1)
        fn = getattr(values[owner], method)
    args = [_resolve(a, values) for a in step.args]
    kwargs = {k: _resolve(v, values) for k, v in step.kwargs.items()}
    return fn(*args, **kwargs)


def _number(field: str, value: Any, *, low: float | None = None, strict: bool = False, integer: bool = False,
            optional: bool = False):
    if value is None and optional:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise FieldError(field, f"needs a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise FieldError(field, f"needs a finite number, got {value!r}")
    if integer:
        if not x.is_integer():
            raise FieldError(field, f"needs a whole number, got {value!r}")
        x = int(x)
    if low is not None and (x <= low if strict else x < low):
        raise FieldError(field, f"must be {'>' if strict else '>='} {low:g}, got {value!r}")
    return x


# --------------------------------------------------------------------------
# a run
# --------------------------------------------------------------------------


@dataclasses.dataclass
class Run:
    """One run of a session: the simulation, its indices, what went wrong, and the settings it used.

    Parameters
    ----------
    label : str
        A name for tables and legends (the controller, by default).
    result : SimResult
        The simulation.
    J : float
        Eq. 2.75 on the per-sample scale of the thesis's tables.
    J_time : float
        The same as a time integral (``J * Ts``).
    margins : Margins or None
        Ms, PM, DM, GM of the loop with the model (None if not computed or
        not available; see ``problems``).
    w, RI, dP, band : ndarray or None
        The frequency grid, R_I(w) (eq. 2.76), ``|P/P_n - 1|`` and the band of
        the stated model error.
    problems : list of (str, str)
        ``(field, message)`` pairs: an unstable loop, infeasible QPs ("retune"),
        indices that could not be computed.
    settings : dict
        The five panels as plain data.
    seconds : float
        Time the run took.
    objects : dict, optional
        The plant, model and controller the run was made with (for
        :meth:`Session.analyse`); not compared or shown.

    Examples
    --------
    >>> run = Session().run()
    >>> round(run.J, 2), round(run.margins.Ms, 2)
    (7.7, 1.87)
    """

    label: str
    result: Any
    J: float
    J_time: float
    margins: Any
    w: Any
    RI: Any
    dP: Any
    band: Any
    problems: list
    settings: dict
    seconds: float
    objects: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)

    def indices(self) -> dict:
        """The run's numbers as a dict: J, J_time, Ms, DM, GM, PM, min R_I/|dP| (None where not computed).

        Returns
        -------
        dict
        """
        m = self.margins
        ratio = None
        if self.RI is not None and self.dP is not None and np.any(self.dP > 0):
            ok = self.dP > 0
            ratio = float(np.min(self.RI[ok] / self.dP[ok]))
        return {"label": self.label, "J": self.J, "J_time": self.J_time,
                "Ms": None if m is None else m.Ms, "DM": None if m is None else m.DM,
                "GM": None if m is None else m.GM, "PM": None if m is None else m.PM,
                "min RI/dP": ratio}

    def summary(self) -> str:
        """One line: ``PID T0 = 4: J = 29.0, Ms = 4.65, DM = 1.87, GM = 1.5``.

        Returns
        -------
        str
        """
        d = self.indices()
        parts = [f"J = {d['J']:.4g}"]
        for k in ("Ms", "DM", "GM"):
            if d[k] is not None:
                parts.append(f"{k} = {d[k]:.3g}")
        text = f"{self.label}: " + ", ".join(parts)
        if self.problems:
            text += " (" + "; ".join(msg for _, msg in self.problems) + ")"
        return text


# --------------------------------------------------------------------------
# the session
# --------------------------------------------------------------------------


class Session:
    """The CSPS tool's state: five panels, the last run, the pinned runs.

    Parameters
    ----------
    process, simulation, constraints, controller, analysis : panel, optional
        The panels (defaults: eq. 4.1 with a PID, T0 = 1).

    Attributes
    ----------
    last : Run or None
        The last successful run.
    pinned : list of Run
        Runs kept for comparison (:meth:`pin`).

    Examples
    --------
    >>> from deadtime.csps import Session
    >>> s = Session.example("boiler")
    >>> s.constraints.antiwindup = "ER"
    >>> print(s.run().summary())
    PID T0 = 4, ER: J = 23.02, Ms = 5.31, DM = 1.63, GM = 1.26
    >>> s.controller.T0 = -1
    >>> try:
    ...     s.run()
    ... except FieldError as err:
    ...     print(err.field)
    controller.T0
    """

    def __init__(self, process=None, simulation=None, constraints=None, controller=None, analysis=None) -> None:
        self.process = process or ProcessPanel()
        self.simulation = simulation or SimulationPanel()
        self.constraints = constraints or ConstraintsPanel()
        self.controller = controller or ControllerPanel()
        self.analysis = analysis or AnalysisPanel()
        self.last: Run | None = None
        self.pinned: list[Run] = []

    # -- construction ----------------------------------------------------
    @classmethod
    def example(cls, name: str) -> "Session":
        """A session loaded with one of the course's processes (:data:`EXAMPLES`).

        Parameters
        ----------
        name : {"first-order", "boiler", "shower", "case-3.1.2", "integrator"}
            Eq. 4.1; the boiler of eqs. 4.2-4.3 (case study 4.2); the electric
            shower of eq. 3.34; the second-order process of case study 3.1.2
            with its FOPDT model (eqs. 3.12-3.13, noise variance 0.02); the
            integrator of section 3.2.2.

        Returns
        -------
        Session

        Raises
        ------
        ValueError
            For an unknown name.
        """
        if name not in EXAMPLES:
            raise ValueError(f"name must be one of {', '.join(EXAMPLES)}, got {name!r}")
        s = cls()
        s.update(EXAMPLES[name])
        return s

    def update(self, settings: dict) -> "Session":
        """Set fields from ``{"panel": {"field": value}}`` (or ``{"panel.field": value}``); return the session.

        Parameters
        ----------
        settings : dict
            Panels' fields to change.

        Returns
        -------
        Session
            ``self``.

        Raises
        ------
        FieldError
            For a panel or field that does not exist.
        """
        flat: dict = {}
        for key, value in settings.items():
            if isinstance(value, dict):
                for sub, v in value.items():
                    flat[f"{key}.{sub}"] = v
            else:
                flat[key] = value
        for key, value in flat.items():
            panel_name, _, field = key.partition(".")
            panel = getattr(self, panel_name, None) if panel_name in self._PANELS else None
            if panel is None or field not in {f.name for f in dataclasses.fields(panel)}:
                raise FieldError(key, "no such field")
            setattr(panel, field, value)
        return self

    _PANELS = ("process", "simulation", "constraints", "controller", "analysis")

    def settings(self) -> dict:
        """The five panels as plain data (``{"process": {...}, ...}``).

        Returns
        -------
        dict
        """
        return {name: dataclasses.asdict(getattr(self, name)) for name in self._PANELS}

    # -- the recipe ------------------------------------------------------
    def label(self) -> str:
        """The run's default label, e.g. ``"PID T0 = 4, ER + CM N = 6"``.

        Returns
        -------
        str
        """
        c, k = self.controller, self.constraints
        if c.family in ("PID", "FSP") and c.tuning == "T0":
            text = f"{c.family} T0 = {c.T0:g}"
        elif c.family in ("PID", "FSP") and c.tuning == "manual":
            text = f"{c.family} (manual)"
        else:
            text = f"{c.family} N = {c.N}, Nu = {c.Nu}, λ = {c.lam:g}"
        if k.enabled and c.family in ("PID", "FSP"):
            extra = [k.antiwindup] if k.antiwindup else []
            if k.mapping:
                extra.append(f"CM N = {k.mapping}")
            if extra:
                text += ", " + " + ".join(extra)
        return text

    def _limits_kwargs(self) -> dict | None:
        k = self.constraints
        if not k.enabled:
            return None
        u = None
        lo = _number("constraints.u_min", k.u_min, optional=True)
        hi = _number("constraints.u_max", k.u_max, optional=True)
        if lo is not None or hi is not None:
            u = (-math.inf if lo is None else lo, math.inf if hi is None else hi)
            if not u[0] < u[1]:
                raise FieldError("constraints.u_max", f"needs u_min < u_max, got {lo} and {hi}")
        du_max = _number("constraints.du_max", k.du_max, low=0.0, strict=True, optional=True)
        y = None
        ylo = _number("constraints.y_min", k.y_min, optional=True)
        yhi = _number("constraints.y_max", k.y_max, optional=True)
        if ylo is not None or yhi is not None:
            y = (-math.inf if ylo is None else ylo, math.inf if yhi is None else yhi)
            if not y[0] < y[1]:
                raise FieldError("constraints.y_max", f"needs y_min < y_max, got {ylo} and {yhi}")
        kw = {}
        if u is not None:
            kw["u"] = u
        if du_max is not None:
            kw["du"] = (-du_max, du_max)
        if y is not None:
            kw["y"] = y
        return kw

    def recipe(self) -> list:
        """The calls of a run, checked: process, model, limits, controller, simulation.

        Returns
        -------
        list
            Steps (private records) for :meth:`run` and :meth:`to_python`.

        Raises
        ------
        FieldError
            For a value that is out of range (checked here, before any call).
        """
        p, sim, k, c = self.process, self.simulation, self.constraints, self.controller
        for name in ("plant", "model"):
            if not isinstance(getattr(p, name), str) or not getattr(p, name).strip():
                raise FieldError(f"process.{name}", "needs a transfer function such as 1/(s+1)*exp(-2*s)")
        Ts = _number("process.Ts", p.Ts, low=0.0, strict=True)
        steps = [_Step("plant", "dt.parse_plant", (p.plant,), field="process.plant"),
                 _Step("model", "dt.parse_plant", (p.model,), field="process.model")]
        lim_kw = self._limits_kwargs()
        lim = None
        if lim_kw:
            steps.append(_Step("limits", "dt.Limits", (), lim_kw, field="constraints"))
            lim = _Ref("limits")
        if c.family not in FAMILIES:
            raise FieldError("controller.family", f"must be one of {', '.join(FAMILIES)}, got {c.family!r}")
        if c.tuning not in TUNINGS[c.family]:
            raise FieldError("controller.tuning", f"for {c.family}: one of {', '.join(TUNINGS[c.family])}, "
                                                  f"got {c.tuning!r}")
        aw = k.antiwindup if k.enabled else None
        if aw not in ANTIWINDUP:
            raise FieldError("constraints.antiwindup", f"must be None, IA, BC, ER or RG, got {aw!r}")
        mapping = _number("constraints.mapping", k.mapping, low=1, integer=True, optional=True) if k.enabled else None
        if mapping is not None and "y" not in (lim_kw or {}):
            raise FieldError("constraints.mapping", "constraint mapping needs output limits (y_min or y_max)")
        ctl_kw: dict = {}
        if c.family in ("PID", "FSP"):
            if aw is not None:
                ctl_kw["antiwindup"] = aw
            if lim is not None:
                ctl_kw["limits"] = lim
            if mapping is not None:
                ctl_kw["mapping"] = mapping
        if c.family == "PID":
            if aw == "BC" and k.Tt is not None:
                ctl_kw["Tt"] = _number("constraints.Tt", k.Tt, low=0.0, strict=True)
            if c.tuning == "T0":
                T0 = _number("controller.T0", c.T0, low=0.0, strict=True)
                steps.append(_Step("design", "dt.pid_from_fsp", (_Ref("model"), T0), field="controller.T0"))
            else:
                vals = [_number(f"controller.{n}", getattr(c, n), low=0.0, strict=n in ("Ti", "alpha"))
                        for n in ("kc", "Ti", "Td", "alpha")]
                steps.append(_Step("design", "dt.SeriesPID", tuple(vals), field="controller.kc"))
            steps.append(_Step("controller", "design.controller", (Ts,), ctl_kw, field="controller"))
        elif c.family == "FSP":
            if aw == "BC":
                raise FieldError("constraints.antiwindup", "back-calculation is for the PID; use IA, ER or RG "
                                                           "with the FSP")
            if c.tuning == "T0":
                T0 = _number("controller.T0", c.T0, low=0.0, strict=True)
                steps.append(_Step("design", "dt.fsp_tuning", (_Ref("model"), T0), field="controller.T0"))
                steps.append(_Step("controller", "design.controller", (Ts,), ctl_kw, field="controller"))
            else:
                if c.tuning == "GPC":
                    N, Nu, lam = self._gpc_numbers()
                    steps.append(_Step("model_z", "dt.c2d", (_Ref("model"), Ts), field="process.model"))
                    steps.append(_Step("gpc", "dt.GPC", (_Ref("model_z"), N, Nu, lam), field="controller.N"))
                    steps.append(_Step("fsp", "gpc.fsp", (), field="controller.N"))
                    blocks = (_Ref("fsp.C"), _Ref("fsp.Fr"), _Ref("fsp.F"))
                    steps.append(_Step("controller", "dt.FilteredSmithPredictor", (_Ref("model_z"), *blocks),
                                       ctl_kw, field="controller"))
                else:
                    steps.append(_Step("model_z", "dt.c2d", (_Ref("model"), Ts), field="process.model"))
                    blocks = tuple(self._block(n) for n in ("C", "Fr", "F"))
                    steps.append(_Step("controller", "dt.FilteredSmithPredictor", (_Ref("model_z"), *blocks),
                                       ctl_kw, field="controller.C"))
        else:
            N, Nu, lam = self._gpc_numbers()
            steps.append(_Step("model_z", "dt.c2d", (_Ref("model"), Ts), field="process.model"))
            if c.family == "GPC":
                kw = {"limits": lim} if lim is not None else {}
                if k.enabled and k.soft_y is not None:
                    kw["soft_y"] = _number("constraints.soft_y", k.soft_y, low=0.0, strict=True)
                steps.append(_Step("controller", "dt.GPC", (_Ref("model_z"), N, Nu, lam), kw, field="controller.N"))
            elif c.family == "DTC-GPC":
                kw = {"Fr": self._block("Fr")}
                if lim is not None:
                    kw["limits"] = lim
                if k.enabled and k.soft_y is not None:
                    kw["soft_y"] = _number("constraints.soft_y", k.soft_y, low=0.0, strict=True)
                steps.append(_Step("controller", "dt.DTCGPC", (_Ref("model_z"), N, Nu, lam), kw,
                                   field="controller.Fr"))
            else:
                if Nu != 2:
                    raise FieldError("controller.Nu", "the PID from a GPC needs Nu = 2 (the governor solves two moves)")
                steps.append(_Step("design", "dt.pid_from_gpc", (_Ref("model_z"), N, lam), field="process.model"))
                kw = {"limits": lim} if lim is not None else {}
                if lim_kw and "y" in lim_kw:
                    raise FieldError("constraints.y_max", "the control signal governor handles u and du limits "
                                                          "only: clear the output limits")
                steps.append(_Step("controller", "design.controller", (), kw, field="controller"))
        steps += self._simulation_steps(lim)
        return steps

    def _gpc_numbers(self):
        c = self.controller
        N = _number("controller.N", c.N, low=1, integer=True)
        Nu = _number("controller.Nu", c.Nu, low=1, integer=True)
        if Nu > N:
            raise FieldError("controller.Nu", f"needs Nu <= N, got Nu = {Nu} and N = {N}")
        lam = _number("controller.lam", c.lam, low=0.0)
        return N, Nu, lam

    def _block(self, name: str) -> tuple:
        value = getattr(self.controller, name)
        field = f"controller.{name}"
        try:
            num, den = value
            num = tuple(_number(field, float(v)) for v in num)
            den = tuple(_number(field, float(v)) for v in den)
        except FieldError:
            raise
        except (TypeError, ValueError):
            raise FieldError(field, "needs (num, den) in powers of z^-1, e.g. ((0.0, 1.13, -1.12), (1.0, -0.99))") \
                from None
        if not num or not den or den[0] == 0:
            raise FieldError(field, "needs a non-empty numerator and a denominator with den[0] != 0")
        return (num, den)

    def _simulation_steps(self, lim) -> list:
        sim = self.simulation
        t_end = _number("simulation.t_end", sim.t_end, low=0.0, strict=True)
        ra = _number("simulation.r_amplitude", sim.r_amplitude)
        rt = _number("simulation.r_time", sim.r_time, low=0.0)
        qa = _number("simulation.q_amplitude", sim.q_amplitude)
        qt = _number("simulation.q_time", sim.q_time, low=0.0)
        var = _number("simulation.noise_var", sim.noise_var, low=0.0)
        seed = _number("simulation.seed", sim.seed, low=0, integer=True)
        if rt >= t_end:
            raise FieldError("simulation.r_time", f"the reference step at {rt:g} is after the end, {t_end:g}")
        steps = [_Step("r", "dt.step", (ra,), {"at": rt}, field="simulation.r_amplitude")]
        kw: dict = {"r": _Ref("r")}
        if qa != 0.0:
            steps.append(_Step("q", "dt.step", (qa,), {"at": qt}, field="simulation.q_amplitude"))
            kw["q"] = _Ref("q")
        if var > 0:
            kw["noise_var"] = var
            kw["seed"] = seed
        if lim is not None:
            kw["limits"] = lim
        steps.append(_Step("result", "dt.simulate", (_Ref("plant"), _Ref("controller"), t_end), kw,
                           field="simulation"))
        return steps

    # -- running -----------------------------------------------------------
    def _build(self, steps: list) -> dict:
        values: dict = {}
        for step in steps:
            try:
                values[step.target] = _perform(step, values)
            except FieldError:
                raise
            except (ValueError, TypeError, ZeroDivisionError, np.linalg.LinAlgError) as exc:
                message = str(exc).split("\n")[0]
                field = step.field or step.target
                if field == "controller":          # the library names the option it refuses: point at its field
                    for word, where in (("antiwindup", "constraints.antiwindup"), ("mapping", "constraints.mapping"),
                                        ("Tt", "constraints.Tt"), ("limits", "constraints.u_max")):
                        if word in message:
                            field = where
                            break
                raise FieldError(field, message) from None
        return values

    def run(self, label: str | None = None, *, robustness: bool | None = None) -> Run:
        """Build the controller, simulate, compute the indices; keep the run as :attr:`last`.

        Parameters
        ----------
        label : str, optional
            Name of the run (default :meth:`label`).
        robustness : bool, optional, keyword-only
            Compute Ms, DM, GM and R_I now (default: ``analysis.robustness``);
            an app can run without them, draw, and call :meth:`analyse` next.

        Returns
        -------
        Run

        Raises
        ------
        FieldError
            For bad input (the field it concerns is ``.field``); :attr:`last`
            is left as it was.
        """
        start = time.perf_counter()
        steps = self.recipe()
        problems: list = []
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            values = self._build(steps)
        res = values["result"]
        infeasible = [w for w in caught if issubclass(w.category, QPInfeasible)]
        if infeasible:
            problems.append(("controller", f"the QP was infeasible at {len(infeasible)} sample(s): retune "
                                           "(a larger λ or N, softer output limits)"))
        if res.diverged_at is not None:
            problems.append(("controller", f"the closed loop is unstable: it diverges from t = {res.diverged_at:g}"))
        for w in caught:
            if issubclass(w.category, IllConditionedModel):
                problems.append(("process.model", str(w.message).split(".")[0]))
        if any(issubclass(w.category, IncrementalWithoutIntegrator) for w in caught):
            problems.append(("constraints.antiwindup", "IA on a controller without integral action: the clipped "
                                                       "part of every increment is lost for good, so the loop "
                                                       "keeps an offset after each saturation (use ER or RG)"))
        L = values["model"].delay
        sim = self.simulation
        t_p = sim.q_time if sim.q_amplitude != 0.0 else sim.t_end
        try:
            J = performance_index(res, t_r=sim.r_time, t_p=t_p, L=L, per_sample=True)
            J_time = performance_index(res, t_r=sim.r_time, t_p=t_p, L=L)
        except ValueError as exc:
            J = J_time = float("nan")
            problems.append(("simulation", f"J: {exc}"))
        run = Run(label or self.label(), res, float(J), float(J_time), None, None, None, None, None, problems,
                  self.settings(), time.perf_counter() - start,
                  {k: values[k] for k in ("plant", "model", "controller")})
        if self.analysis.robustness if robustness is None else robustness:
            self.analyse(run)
        self.last = run
        return run

    def analyse(self, run: Run) -> Run:
        """Compute the robustness indices of ``run`` (Ms, DM, GM, PM, R_I, |dP|, the error band) in place.

        Parameters
        ----------
        run : Run
            A run of this session (it keeps its controller and models).

        Returns
        -------
        Run
            ``run``, with ``margins``, ``w``, ``RI``, ``dP`` and ``band`` set.
        """
        start = time.perf_counter()
        run.margins, run.w, run.RI, run.dP, run.band = self._robustness(run.objects, run.problems)
        run.seconds += time.perf_counter() - start
        return run

    def _robustness(self, values: dict, problems: list):
        a = self.analysis
        ctrl, model, plant = values["controller"], values["model"], values["plant"]
        analysed = ctrl                        # the sampled controller: the loop that was simulated
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = margins(analysed, model)
        except (ValueError, TypeError, AttributeError) as exc:
            problems.append(("analysis", f"no margins for this controller: {str(exc).splitlines()[0]}"))
            return None, None, None, None, None
        Ts = float(self.process.Ts)
        n = _number("analysis.n_w", a.n_w, low=10, integer=True)
        w = np.logspace(np.log10(1e-3 / max(model.delay, Ts)), np.log10(0.999 * np.pi / Ts), n)
        try:
            RI = robustness_index(analysed, model, w)
        except (ValueError, TypeError, AttributeError) as exc:
            problems.append(("analysis", f"no R_I for this controller: {str(exc).splitlines()[0]}"))
            RI = None
        dP = np.abs(plant.freqresp(w) / model.freqresp(w) - 1.0)
        errs = [_number(f"analysis.{n}", getattr(a, n), low=0.0) / 100.0 for n in ("gain_error", "tau_error",
                                                                                   "delay_error")]
        band = uncertainty_bound(model, w, *errs) if any(errs) else None
        return m, w, RI, dP, band

    # -- compare and export ----------------------------------------------
    def pin(self, label: str | None = None) -> Run:
        """Keep the last run for comparison (run first if there is none); return it.

        Parameters
        ----------
        label : str, optional
            A new label for it.

        Returns
        -------
        Run
        """
        run = self.last or self.run()
        if label is not None:
            run = dataclasses.replace(run, label=str(label))
        self.pinned.append(run)
        return run

    def table(self) -> list[dict]:
        """The indices of the pinned runs and the last one (if not pinned), one dict per run.

        Returns
        -------
        list of dict
        """
        runs = list(self.pinned)
        if self.last is not None and all(r is not self.last for r in runs):
            runs.append(self.last)
        return [r.indices() for r in runs]

    def to_csv(self, out=None) -> str:
        """The pinned runs and the last one as CSV: ``t``, ``r``, then ``y`` and ``u`` of each run.

        Parameters
        ----------
        out : str or path-like or file, optional
            Where to write it; the text is returned either way.

        Returns
        -------
        str
        """
        runs = list(self.pinned)
        if self.last is not None and all(r is not self.last for r in runs):
            runs.append(self.last)
        if not runs:
            raise ValueError("nothing to export: run the session first")
        n = min(len(r.result.t) for r in runs)
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(["t", "r"] + [f"{col} [{r.label}]" for r in runs for col in ("y", "u")])
        base = runs[0].result
        for i in range(n):
            row = [repr(float(base.t[i])), repr(float(base.r[i]))]
            for r in runs:
                row += [repr(float(r.result.y[i])), repr(float(r.result.u_applied[i]))]
            writer.writerow(row)
        text = buf.getvalue()
        if out is not None:
            if hasattr(out, "write"):
                out.write(text)
            else:
                with open(out, "w", newline="", encoding="utf-8") as fh:
                    fh.write(text)
        return text

    def to_python(self) -> str:
        """A short script of public ``deadtime`` calls that repeats the current settings' run exactly.

        It prints ``J``, ``Ms`` and ``DM`` as :meth:`run` computes them.

        Returns
        -------
        str
            Python source.

        Raises
        ------
        FieldError
            For bad input, as :meth:`run`.
        """
        steps = self.recipe()
        lines = ["import deadtime as dt", "", f"# {self.label()}: the CSPS session's settings as a script", ""]
        lines += [_render(step) for step in steps]
        sim = self.simulation
        t_p = sim.q_time if sim.q_amplitude != 0.0 else sim.t_end
        lines += ["",
                  f"J = dt.performance_index(result, t_r={_literal(float(sim.r_time))}, t_p={_literal(float(t_p))}, "
                  "L=model.delay, per_sample=True)",
                  "print(f\"J = {J!r}\")"]
        if self.analysis.robustness:
            lines += ["margins = dt.margins(controller, model)",
                      "print(f\"Ms = {margins.Ms!r}, DM = {margins.DM!r}, GM = {margins.GM!r}\")"]
        return "\n".join(lines) + "\n"

    def figure(self, axes=None, *, runs=None):
        """Draw the pinned runs and the last one on shared axes (output and control); return the figure.

        Parameters
        ----------
        axes : sequence of two matplotlib Axes, optional
            Where to draw (default: new axes from :func:`deadtime.time_axes`).
        runs : list of Run, optional
            What to draw (default: pinned + last).

        Returns
        -------
        matplotlib.figure.Figure
        """
        if runs is None:
            runs = list(self.pinned)
            if self.last is not None and all(r is not self.last for r in runs):
                runs.append(self.last)
        if axes is None:
            axes = time_axes(f"CSPS: {self.process.plant}")
        for r in runs:
            plot_run(r.result, r.label, axes)
        lim = Limits(**self._limits_kwargs()) if self._limits_kwargs() else None
        label_time_axes(axes, labels=("output y", "control u"), limits=lim, fontsize="x-small")
        return axes[0].figure
