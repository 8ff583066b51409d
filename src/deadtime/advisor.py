"""Which controller for my process? A PID or an FSP, and its tuning, for one process (issue 16).

Section 3.1.1 of the thesis compares the PID of eqs. 2.16-2.20 with the
filtered Smith predictor (FSP) of eqs. 2.8-2.15, both tuned by the single
parameter ``T0`` of section 2.1.3, and concludes (end of section 3.1.1) that

* when the loop must be robust, a well-tuned PID does about as well as the
  FSP, even for a delay-dominant process;
* when a fast response matters more, the FSP performs better, even for a
  lag-dominant process, but it tolerates much less dead-time error;
* for an unstable process the FSP is better over the whole range of ``T0``.

:func:`recommend` applies that comparison to *one* process with the
library's one-at-a-time functions (:func:`deadtime.margins`,
:func:`deadtime.robustness_index`, :func:`deadtime.uncertainty_bound`,
:func:`deadtime.simulate`, :func:`deadtime.performance_index`). For each
structure it searches ``T0`` for the fastest tuning that meets the user's
robustness requirement (a minimum delay margin and/or a maximum ``Ms``) and
the robust-stability test ``R_I(w) > dP(w)`` (eq. 2.76) for the model error
the user expects; it then compares ``J`` (eq. 2.75, reference and load step,
noise-free, on the per-sample scale of the thesis's tables), ``DM`` and
``Ms`` of the two tunings, and recommends:

* the FSP if the PID rules give no design at all (an unstable process with
  ``L >= 2 tau``, eq. 2.20), or if only the FSP meets the requirement;
* the PID if only the PID meets it;
* when both meet it (so both sit at the limit of the same requirement), the
  FSP if it is clearly better: its ``J`` at least ``min_improvement``
  (default 10 %) lower than the PID's, or a lower ``J`` with a ``DM`` at
  least 10 % larger and an ``Ms`` at least 10 % smaller (this second case
  arises when both are given the same ``T0``, at different robustness, as
  in section 3.1.1); the PID (the simpler structure) otherwise.

When neither meets the requirement in the searched range, :func:`recommend`
does not raise: it warns (``UserWarning``), returns the most robust tuning
it found for each structure, flags ``met`` False and says so in ``reason``.

The process is a first-order model with dead time (stable, integrating or
unstable, as :func:`deadtime.first_order_model` reads it) given by its
parameters or as a model; a higher-order stable model is reduced to a
first-order one by a least-squares fit of its step response, and the result
says so (``reduced``) and how good the fit is (``fit_error``).

``advisor`` is a sub-module (``from deadtime import advisor``), not
re-exported by ``deadtime``.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from .fsp import FirstOrderModel, first_order_model, fsp_tuning
from .indices import margins, performance_index, robustness_index, uncertainty_bound
from .maps import ProcessMap, ri_grid
from .pid import pid_from_fsp
from .plants import DelayedTF, as_delayed_tf
from .signals import step
from .simulate import SimulationDiverged, simulate
from .validation import ParameterTypeError, check_integer, check_positive, check_real

__all__ = ["Tuning", "Recommendation", "recommend", "recommend_from_map", "reduce_to_first_order"]

_KINDS = ("stable", "integrating", "unstable")
_STRUCTURES = ("pid", "fsp")
_NAMES = {"pid": "PID", "fsp": "FSP"}
_SETTLE_TOL = 1e-6          # |r - y| relative to the step sizes at the end of each segment of the J run


# ------------------------------------------------------------------ results
@dataclass
class Tuning:
    """One structure (PID or FSP) at the tuning :func:`recommend` chose for it, with its indices.

    Parameters
    ----------
    structure : {"pid", "fsp"}
        Which structure.
    design : SeriesPID or FSPDesign or None
        The continuous design (:func:`deadtime.pid_from_fsp` or
        :func:`deadtime.fsp_tuning`); None if the T0 rule gives no design
        anywhere in the searched range.
    T0 : float
        The tuning parameter (seconds); nan without a design.
    met : bool
        Whether the tuning meets the requirement (nominally stable, ``DM``,
        ``Ms``, ``R_I > dP``).
    DM, Ms, wc : float
        Delay margin (seconds), maximum sensitivity and the crossover (rad/s)
        that sets ``DM``, from :func:`deadtime.margins` on the continuous loop.
    ri_margin : float
        ``min_w R_I(w)/dP(w)`` (above 1: the robust-stability test of eq. 2.76
        holds); inf for a zero model error.
    J : float
        J of eq. 2.75 on the per-sample scale (``performance_index(...,
        per_sample=True)``) of the sampled loop run by :func:`deadtime.simulate`
        (inf if it diverges).
    settled : bool
        The run of J settled (``|r - y|`` below 1e-6 of the steps at the end
        of both segments).
    limited_by : str
        What stops a faster tuning: ``"DM"``, ``"Ms"``, ``"R_I"``,
        ``"stability"``, ``"design"`` (the rule gives no design below), ``"range"``
        (the searched range ends), ``"given"`` (``T0`` given) or ``"none"``.
    run : SimResult or None
        The simulation behind ``J``.
    margins : Margins or None
        The full output of :func:`deadtime.margins`.

    Examples
    --------
    >>> from deadtime import advisor
    >>> rec = advisor.recommend((1.0, 1.0, 1.0), DM_min="0.5L")
    >>> t = rec.pid
    >>> print(f"{t.structure} T0 = {t.T0:.3f} s, DM = {t.DM:.3f} s, met: {t.met}, limited by {t.limited_by}")
    pid T0 = 0.337 s, DM = 0.500 s, met: True, limited by DM
    """

    structure: str
    design: object
    T0: float
    met: bool
    DM: float = math.nan
    Ms: float = math.nan
    wc: float = math.nan
    ri_margin: float = math.nan
    J: float = math.nan
    settled: bool = False
    limited_by: str = "none"
    run: object = field(default=None, repr=False)
    margins: object = field(default=None, repr=False)

    @property
    def name(self):
        """``"PID"`` or ``"FSP"``."""
        return _NAMES[self.structure]

    def __repr__(self):
        return (f"Tuning({self.name}: T0={self.T0:.4g} s, J={self.J:.4g}, DM={self.DM:.4g} s, Ms={self.Ms:.4g}, "
                f"min R_I/dP={self.ri_margin:.4g}, met={self.met})")


@dataclass
class Recommendation:
    """The advice of :func:`recommend`: the structure, both tunings and the numbers behind the choice.

    Parameters
    ----------
    structure : {"PID", "FSP"}
        The recommended structure.
    reason : str
        Why, in one sentence.
    model : FirstOrderModel
        The first-order model both designs use.
    plant : DelayedTF
        The process as given (equal to ``model.plant()`` unless it was reduced).
    reduced : bool
        Whether ``plant`` was reduced to ``model`` (by
        :func:`reduce_to_first_order`).
    fit_error : float
        For a reduced plant, the largest step-response error of the model
        relative to the plant's static gain; 0 otherwise.
    pid, fsp : Tuning
        The two structures at their tunings.
    requirement : dict
        ``DM_min`` (seconds or None), ``Ms_max`` (or None), ``model_error``
        (``{"gain", "tau", "delay"}``, relative), ``min_improvement``.
    Ts : float
        Sampling period (seconds) of the runs that give J.
    experiment : dict
        The runs of J, the same for both structures: ``r_step`` at ``t = 0``,
        ``q_step`` at ``t_p`` (at the plant input, once both reference
        responses have settled), to ``t_end`` (seconds).
    map_point : dict
        Where the process sits on the maps of :mod:`deadtime.maps`:
        ``kind``, ``x`` (``L/tau``, or ``L`` for the integrating class),
        ``x_label``, ``t0`` (``T0/L`` per structure) and ``inside`` (both
        inside the default map axes, ``x`` in [0.05, 20], ``T0/L`` in [0.3, 5]).
    on_plant : dict or None
        For a reduced plant, each design checked on the plant as given
        (``{"pid": {...}, "fsp": {...}}`` with ``stable``, ``DM``, ``Ms`` from
        :func:`deadtime.margins` and ``J`` of the same experiment); None when
        no reduction was made (the model is the plant).
    source : {"search", "map"}
        ``"search"``: :func:`recommend` searched ``T0`` with the one-at-a-time
        functions; ``"map"``: :func:`recommend_from_map` read the tunings off a
        row of a :class:`deadtime.maps.ProcessMap` (``T0/L`` on the map's grid,
        no runs stored; ``map_point`` then also holds ``row``, the row's index).

    Examples
    --------
    The unstable process of section 3.1.1, ``e^{-s}/(s - 1)``, with a delay
    margin of at least 0.1 s (the thesis's tunings have 0.06 s to 0.18 s):

    >>> from deadtime import advisor
    >>> rec = advisor.recommend((1.0, 1.0, 1.0, "unstable"), DM_min=0.1)
    >>> rec
    Recommendation(FSP: T0_PID=1.54 s, T0_FSP=0.94 s, J_FSP/J_PID=0.395; PID and FSP meet the requirement and the FSP's J is 60 % lower (rule: at least 10 %).)
    >>> rec.design is rec.fsp.design
    True
    """

    structure: str
    reason: str
    model: FirstOrderModel
    plant: DelayedTF
    reduced: bool
    fit_error: float
    pid: Tuning
    fsp: Tuning
    requirement: dict
    Ts: float
    experiment: dict
    map_point: dict
    on_plant: dict = None
    source: str = "search"

    @property
    def chosen(self):
        """The :class:`Tuning` of the recommended structure."""
        return self.fsp if self.structure == "FSP" else self.pid

    @property
    def design(self):
        """The recommended design (a ``SeriesPID`` or an ``FSPDesign``)."""
        return self.chosen.design

    @property
    def T0(self):
        """``T0`` (seconds) of the recommended tuning."""
        return self.chosen.T0

    def controller(self, Ts=None):
        """The discrete implementation of the recommended design, ready for :func:`deadtime.simulate`.

        Parameters
        ----------
        Ts : float, optional
            Sampling period (seconds); default the one J was computed with.

        Returns
        -------
        Controller
        """
        return self.design.controller(self.Ts if Ts is None else check_positive("Ts", Ts))

    def __repr__(self):
        ratio = self.fsp.J / self.pid.J if np.isfinite(self.pid.J) and self.pid.J > 0 else math.nan
        return (f"Recommendation({self.structure}: T0_PID={self.pid.T0:.3g} s, T0_FSP={self.fsp.T0:.3g} s, "
                f"J_FSP/J_PID={ratio:.3g}; {self.reason})")

    def summary(self):
        """A fixed-precision table of the process, the requirement and both tunings, and the advice.

        Returns
        -------
        str
        """
        m = self.model
        if m.kind == "integrating":
            proc = f"integrating, K = {m.K:.4g}, L = {m.L:.4g} s"
        else:
            proc = f"{m.kind}, K = {m.K:.4g}, tau = {m.T:.4g} s, L = {m.L:.4g} s, L/tau = {m.L / m.T:.3f}"
        lines = [f"process: {proc}" + (f" (reduced, step-response fit error {100 * self.fit_error:.1f} %)"
                                        if self.reduced else "")]
        req = self.requirement
        parts = []
        if req["DM_min"] is not None:
            parts.append(f"DM >= {req['DM_min']:.4g} s ({req['DM_min'] / m.L:.3f} L)")
        if req["Ms_max"] is not None:
            parts.append(f"Ms <= {req['Ms_max']:.3f}")
        e = req["model_error"]
        parts.append(f"R_I > dP for errors of {100 * e['gain']:.1f} % (gain), {100 * e['tau']:.1f} % (tau), "
                     f"{100 * e['delay']:.1f} % (dead time)")
        lines.append("requirement: " + ", ".join(parts))
        lines.append(f"J: reference step {self.experiment['r_step']:.3g} at t = 0, load step "
                     f"{self.experiment['q_step']:.3g} at t_p, Ts = {self.Ts:.4g} s, per-sample scale")
        if self.source == "map":
            lines.append(f"read from the {m.kind} map: row {self.map_point['x_label']} = {self.map_point['x']:.4g}, "
                         "T0/L on the map's grid (the first grid value that meets the requirement)")
        lines.append(f"{'':4} {'T0 (s)':>9} {'T0/L':>7} {'J':>10} {'DM (s)':>9} {'Ms':>7} {'R_I/dP':>8} "
                     f"{'met':>4}  limited by")
        for t in (self.pid, self.fsp):
            if t.design is None:
                lines.append(f"{t.name:4} {'no design for any T0 in the searched range':>58}")
                continue
            lines.append(f"{t.name:4} {t.T0:9.4f} {t.T0 / m.L:7.3f} {t.J:10.4f} {t.DM:9.4f} {t.Ms:7.3f} "
                         f"{t.ri_margin:8.3f} {'yes' if t.met else 'no':>4}  {t.limited_by}")
        if self.on_plant:
            for c, v in self.on_plant.items():
                state = {True: "stable", False: "UNSTABLE", None: "stability undetermined"}[v["stable"]]
                lines.append(f"{_NAMES[c]} on the plant as given: {state}, J = {v['J']:.4f}, DM = {v['DM']:.4f} s, "
                             f"Ms = {v['Ms']:.3f}")
        lines.append(f"recommended: {self.structure}. {self.reason}")
        return "\n".join(lines)

    def plot(self, ax=None, *, on_map=None, quantity="J"):
        """Draw the responses of both tunings (default), or the process's point on a map of :mod:`deadtime.maps`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; a new figure by default.
        on_map : ProcessMap, optional
            A map of the process's class (:func:`deadtime.maps.process_map`):
            draw its ratio ``quantity`` and mark the process at ``T0/L`` of
            both tunings instead of the responses.
        quantity : {"J", "DM", "Ms", "ri_margin"}, optional
            The map's ratio drawn (with ``on_map`` only).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6.4, 3.6))
        if on_map is not None:
            if on_map.kind != self.model.kind:
                raise ValueError(f"on_map is a map of the {on_map.kind} class; this process is {self.model.kind}")
            on_map.plot(quantity, ax=ax, cases=False)
            x = self.map_point["x"]
            for t, marker in ((self.pid, "o"), (self.fsp, "s")):
                if t.design is not None:
                    ax.plot([x], [t.T0 / self.model.L], marker, color="k", mfc="w" if t is not self.chosen else "k",
                            ms=8, label=f"{t.name} (T0 = {t.T0:.3g} s)")
            ax.legend(fontsize="small", loc="upper right")
            return ax
        if self.pid.run is None and self.fsp.run is None:
            raise ValueError("this recommendation holds no runs (it was read from a map): pass on_map= to draw "
                             "its point, or simulate rec.controller() yourself")
        drawn = False
        for t, style in ((self.pid, "-"), (self.fsp, "--")):
            if t.run is None:
                continue
            if not drawn:
                ax.plot(t.run.t, t.run.r, color="0.6", lw=1.0, label="reference")
                drawn = True
            ax.plot(t.run.t, t.run.y, style, label=f"{t.name}, T0 = {t.T0:.3g} s, J = {t.J:.3g}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("output")
        ax.set_title(f"recommended: {self.structure}")
        ax.legend(fontsize="small")
        return ax


# ------------------------------------------------------------------ reduction
def reduce_to_first_order(plant, *, n_points=2000):
    """Fit a first-order model with dead time ``K e^{-Ls}/(tau s + 1)`` to a stable plant's step response.

    ``K`` is the plant's static gain; ``tau`` and ``L`` minimise the squared
    error of the step responses on ``n_points`` instants up to the plant's
    settling (the slowest pole's time constant times 10, plus the dead time).

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str
        A stable plant (every pole in the open left half-plane) with a
        non-zero static gain.
    n_points : int, optional
        Instants of the fit, ``>= 50`` (default 2000).

    Returns
    -------
    model : FirstOrderModel
        The stable first-order model.
    fit_error : float
        The largest step-response error relative to ``|K|``.

    Raises
    ------
    ValueError
        If the plant has a pole on or right of the imaginary axis, or a zero
        static gain.

    Examples
    --------
    The second-order process of case study 3.1.2 (eq. 3.12); the thesis's
    model (eq. 3.13) is ``e^{-2.7s}/(0.62 s + 1)``. No first-order model
    follows its 25 % overshoot, hence the large fit error:

    >>> m, err = reduce_to_first_order("exp(-2*s)/(s^2 + 0.8*s + 1)")
    >>> print(f"K = {m.K:.3f}, tau = {m.T:.3f} s, L = {m.L:.3f} s, fit error {100 * err:.1f} %")
    K = 1.000, tau = 0.527 s, L = 2.735 s, fit error 26.0 %
    """
    from scipy.optimize import least_squares
    from scipy.signal import step as sp_step

    P = as_delayed_tf(plant)
    n_points = check_integer("n_points", n_points, low=50)
    poles = P.poles()
    if poles.size == 0 or np.any(poles.real >= 0):
        raise ValueError(f"plant must be stable (every pole with Re p < 0) to be reduced to a stable "
                         f"first-order model; got poles {np.round(poles, 6).tolist()} of {P}. Give a first-order "
                         f"integrating or unstable model directly")
    K = float(P.dcgain())
    if not np.isfinite(K) or K == 0:
        raise ValueError(f"plant must have a finite non-zero static gain to be reduced; got {K!r} for {P}")
    t_slow = 1.0 / float(np.min(-poles.real))
    t = np.linspace(0.0, P.delay + 10.0 * t_slow, n_points)
    _, y_rat = sp_step((P.num, P.den), T=t)
    y = np.interp(t - P.delay, t, y_rat, left=0.0)

    def model(p):
        tau, L = np.exp(p[0]), p[1]
        return np.where(t > L, K * (1.0 - np.exp(-np.maximum(t - L, 0.0) / tau)), 0.0)

    # initial guess: the 28 % / 63 % two-point method
    yn = y / K
    t28 = float(np.interp(0.283, np.maximum.accumulate(yn), t))
    t63 = float(np.interp(0.632, np.maximum.accumulate(yn), t))
    tau0 = max(1.5 * (t63 - t28), 1e-3 * t_slow)
    L0 = max(t63 - tau0, 0.0)
    sol = least_squares(lambda p: model(p) - y, [np.log(tau0), L0], bounds=([-np.inf, 0.0], [np.inf, np.inf]))
    tau, L = float(np.exp(sol.x[0])), float(sol.x[1])
    err = float(np.max(np.abs(model(sol.x) - y)) / abs(K))
    return FirstOrderModel("stable", K, tau, L), err


# ------------------------------------------------------------------ input
def _process(process, delay):
    """(FirstOrderModel, plant, reduced, fit_error) from what the user gave."""
    if isinstance(process, dict) or (isinstance(process, (tuple, list)) and not isinstance(process, str)):
        if delay is not None:
            raise ValueError("delay= is only for a python-control TransferFunction (the tuple or mapping holds L)")
        if isinstance(process, dict):
            unknown = set(process) - {"K", "tau", "T", "L", "kind"}
            if unknown:
                raise ValueError(f"process mapping has unknown keys {sorted(unknown)}; use K, tau, L and kind")
            kind = process.get("kind", "stable")
            K, L = process.get("K"), process.get("L")
            tau = process.get("tau", process.get("T"))
            if K is None or L is None or (tau is None and kind != "integrating"):
                raise ValueError("process mapping needs K, L and (unless kind='integrating') tau")
        else:
            if len(process) not in (3, 4):
                raise ValueError(f"process must be (K, tau, L) or (K, tau, L, kind); got {len(process)} values")
            K, tau, L = process[:3]
            kind = process[3] if len(process) == 4 else "stable"
        if kind not in _KINDS:
            raise ValueError(f"process kind must be one of {_KINDS}; got {kind!r}")
        K = check_real("K (process gain)", K, nonzero=True)
        L = check_positive("L (dead time, seconds)", L)
        if kind == "integrating":
            tau = math.nan
        else:
            tau = check_positive("tau (time constant, seconds)", tau)
        m = FirstOrderModel(kind, K, tau, L)
        return m, m.plant(), False, 0.0
    if delay is not None:
        delay = check_real("delay (seconds)", delay, low=0.0)
        try:
            import control
        except ImportError:  # pragma: no cover - python-control is a dependency
            control = None
        if control is None or not isinstance(process, control.TransferFunction):
            raise ParameterTypeError("delay= is only for a python-control TransferFunction "
                                     f"(which has no dead time); got a {type(process).__name__}")
        P = DelayedTF.from_tf(process, delay)
    else:
        try:
            P = as_delayed_tf(process)
        except ParameterTypeError:
            raise ParameterTypeError(
                "process must be (K, tau, L), (K, tau, L, kind), a mapping {K, tau, L, kind}, a DelayedTF, a "
                f"python-control TransferFunction (with delay=) or a plant string; got a {type(process).__name__}"
            ) from None
    try:
        m = first_order_model(P, name="process")
        reduced, err = False, 0.0
    except ValueError:
        m, err = reduce_to_first_order(P)
        reduced = True
    if not m.L > 0:
        raise ValueError(f"process must have a dead time L > 0 (the T0 rules of section 2.1.3 need it); got "
                         f"L = {m.L:g} for {P}")
    return m, P, reduced, err


def _model_error(model_error, kind):
    names = ("gain", "tau", "delay")
    if isinstance(model_error, dict):
        unknown = set(model_error) - set(names)
        if unknown:
            raise ValueError(f"model_error has unknown keys {sorted(unknown)}; use gain, tau, delay")
        vals = {k: model_error.get(k, 0.0) for k in names}
    elif isinstance(model_error, (tuple, list, np.ndarray)):
        if len(model_error) != 3:
            raise ValueError(f"model_error must be one number or (gain, tau, delay); got {model_error!r}")
        vals = dict(zip(names, model_error))
    else:
        vals = {k: model_error for k in names}
    out = {k: check_real(f"model_error ({k}, a relative error)", v, low=0.0, high=1.0, high_open=True)
           for k, v in vals.items()}
    if kind == "integrating":
        out["tau"] = 0.0                    # an integrator has no time constant to be wrong about
    return out


def _dm_min(DM_min, L):
    if DM_min is None:
        return None
    if isinstance(DM_min, str):
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*\*?\s*L\s*", DM_min)
        if not m:
            raise ValueError(f"DM_min must be seconds (a number) or a multiple of L such as '0.5L'; got {DM_min!r}")
        value = float(m.group(1)) * L
        if not value > 0:
            raise ValueError(f"DM_min must be > 0; got {DM_min!r}")
        return value
    return check_positive("DM_min (minimum delay margin, seconds)", DM_min)


# ------------------------------------------------------------------ evaluation
class _Evaluator:
    """Designs and robustness indices of one structure at any T0, cached."""

    def __init__(self, structure, model, fsp_beta, DM_min, Ms_max, errors):
        self.structure = structure
        self.model = model
        self.plant = model.plant()
        self.beta = ("pade" if model.kind == "stable" else "exact") if fsp_beta == "thesis" else fsp_beta
        self.DM_min = DM_min
        self.Ms_max = Ms_max
        self.errors = errors
        self.w = ri_grid(model.L)
        self.dP = uncertainty_bound(self.plant, self.w, gain=errors["gain"], tau=errors["tau"],
                                    delay=errors["delay"])
        self.cache = {}

    def design(self, T0):
        try:
            if self.structure == "pid":
                return pid_from_fsp(self.plant, T0)
            return fsp_tuning(self.plant, T0, beta=self.beta)
        except ValueError:
            return None

    def __call__(self, T0):
        """dict: design, margins, ri_margin, slack (>= 1 meets), met, limited_by."""
        key = float(T0)
        if key in self.cache:
            return self.cache[key]
        d = self.design(T0)
        out = {"T0": key, "design": d, "margins": None, "ri_margin": math.nan, "slack": -math.inf,
               "met": False, "limited_by": "design"}
        if d is not None:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    mg = margins(d, self.plant)
            except (RuntimeError, ValueError):
                mg = None
            out["margins"] = mg
            if mg is not None and mg.stable:
                ri = robustness_index(d, self.plant, self.w)
                with np.errstate(divide="ignore"):
                    rim = float(np.min(ri / self.dP)) if np.any(self.dP > 0) else math.inf
                out["ri_margin"] = rim
                out["slack"], out["limited_by"], out["met"] = _judge(rim, mg.DM, mg.Ms, self.DM_min, self.Ms_max)
            else:
                out["limited_by"] = "stability"
        self.cache[key] = out
        return out


def _judge(ri_margin, DM, Ms, DM_min, Ms_max):
    """(slack, worst term, met) of one stable tuning: each term is >= 1 when its requirement holds."""
    terms = {"R_I": ri_margin}
    if DM_min is not None:
        terms["DM"] = DM / DM_min
    if Ms_max is not None:
        terms["Ms"] = Ms_max / Ms
    worst = min(terms, key=terms.get)
    met = ri_margin > 1.0 and (DM_min is None or DM >= DM_min) and (Ms_max is None or Ms <= Ms_max)
    return terms[worst], worst, bool(met)


def _search(ev, L, lo, hi, n, rtol):
    """The fastest T0 in [lo L, hi L] that meets the requirement: log grid, then bisection; else the most robust."""
    grid = np.logspace(np.log10(lo), np.log10(hi), n) * L
    evals = [ev(T0) for T0 in grid]
    ok = [k for k, e in enumerate(evals) if e["met"]]
    if ok:
        k = ok[0]
        if k == 0:
            best = dict(evals[0])
            best["limited_by"] = "range"
            return best
        a, b = grid[k - 1], grid[k]          # a fails, b meets
        while b / a > 1.0 + rtol:
            mid = math.sqrt(a * b)
            if ev(mid)["met"]:
                b = mid
            else:
                a = mid
        best = dict(ev(b))
        fail = ev(a)
        best["limited_by"] = fail["limited_by"] if fail["design"] is not None else "design"
        return best
    valid = [e for e in evals if e["design"] is not None]
    if not valid:
        return None
    return max(valid, key=lambda e: e["slack"])


def _horizon(model, designs):
    """A first guess of the time the loops need to settle (seconds)."""
    times = [model.L]
    if model.kind != "integrating":
        times.append(model.T)
    for d in designs:
        if d is None:
            continue
        for name in ("T0", "Ti", "tau_i", "beta", "Tf"):
            v = getattr(d, name, None)
            if v is not None and np.isfinite(v):
                times.append(abs(float(v)))
    return 3.0 * sum(sorted(times)[-3:])


def _run_J(plant, design, Ts, L, H, r_step, q_step, times=None, max_samples=200_000):
    """(J, settled, run, t_p, t_end) of a reference step at 0 and a load step at t_p, noise-free.

    With ``times = (t_p, t_end)`` the run is made once with those times.

    A run of the reference step alone, doubled until ``|r - y|`` stays below the tolerance over its
    last fifth, gives the settling time; the load step comes at 1.25 times that (and at least 3 L),
    rounded up to a sampling instant (a step between samples would act at the next one, and J's
    limits ``t_p + 2L`` would not match it),
    and the run lasts twice as long, doubled while the load response has not settled either.
    """
    ctrl = design.controller(Ts)
    tol = _SETTLE_TOL * max(abs(r_step), abs(q_step * float(plant.dcgain())) if plant.den[-1] != 0 else 0.0)
    quiet = (SimulationDiverged, RuntimeWarning)

    def run(t_end, q):
        with warnings.catch_warnings():
            for w in quiet:
                warnings.simplefilter("ignore", w)
            return simulate(plant, ctrl, t_end, r=step(r_step, at=0.0), q=q)

    settled = True
    if times is not None:
        t_p, t_end = times
        res = run(t_end, step(q_step, at=t_p))
        e = np.abs(res.r - res.y)
        if not np.all(np.isfinite(e)):
            return math.inf, False, res, t_p, t_end
        k_p = int(np.searchsorted(res.t, t_p))
        settled = bool(np.all(e[int(0.8 * k_p):k_p] <= tol) and np.all(e[k_p + int(0.8 * (e.size - k_p)):] <= tol))
        return performance_index(res, t_r=0.0, t_p=t_p, L=L, per_sample=True), settled, res, t_p, t_end
    while True:
        res = run(H, None)
        e = np.abs(res.r - res.y)
        if not np.all(np.isfinite(e)):
            return math.inf, False, res, math.nan, H
        bad = np.flatnonzero(e > tol)
        if bad.size == 0 or bad[-1] < 0.8 * e.size:
            t_settle = float(res.t[bad[-1] + 1]) if bad.size else 0.0
            break
        if 2 * res.t.size > max_samples // 2:
            t_settle, settled = H, False
            break
        H *= 2.0
    t_p = Ts * math.ceil(max(1.25 * t_settle, t_settle + 2.0 * L, 3.0 * L) / Ts - 1e-9)   # a sampling instant
    t_end = 2.0 * t_p
    while True:
        res = run(t_end, step(q_step, at=t_p))
        e = np.abs(res.r - res.y)
        if not np.all(np.isfinite(e)):
            return math.inf, False, res, t_p, t_end
        k_p = int(np.searchsorted(res.t, t_p))
        tail = e[k_p + int(0.8 * (e.size - k_p)):]
        if np.all(tail <= tol):
            break
        if 2 * res.t.size > max_samples:
            settled = False
            break
        t_end = t_p + 2.0 * (t_end - t_p)
    J = performance_index(res, t_r=0.0, t_p=t_p, L=L, per_sample=True)
    return J, settled, res, t_p, t_end


# ------------------------------------------------------------------ recommend
def recommend(process, *, model_error=0.02, DM_min=None, Ms_max=None, T0=None, Ts=None, delay=None,
              min_improvement=0.10, T0_range=(0.1, 10.0), r_step=1.0, q_step=None, fsp_beta="thesis"):
    """Recommend a PID or an FSP, and its T0 tuning, for one process with dead time (section 3.1.1).

    For each structure the T0 rule of section 2.1.3 (:func:`deadtime.pid_from_fsp`,
    :func:`deadtime.fsp_tuning`) is searched for the smallest ``T0`` (the
    fastest tuning) that meets the requirement: a nominally stable loop,
    ``DM >= DM_min``, ``Ms <= Ms_max`` (:func:`deadtime.margins`) and
    ``R_I(w) > dP(w)`` at every frequency (eq. 2.76,
    :func:`deadtime.robustness_index` against :func:`deadtime.uncertainty_bound`
    for ``model_error``, on ``w L`` from 1e-4 to 1e4). The search is a log grid
    of 25 values of ``T0/L`` over ``T0_range`` refined by bisection to 0.2 %.
    Both tunings are then run (:func:`deadtime.simulate`, noise-free, a
    reference step ``r_step`` at ``t = 0`` and a load step ``q_step`` at the
    plant input once the reference response has settled) for J of eq. 2.75 on
    the per-sample scale (:func:`deadtime.performance_index` with
    ``per_sample=True``). The rule: the FSP when the PID rule gives no design
    or only the FSP meets the requirement; the PID when only the PID meets it;
    when both do, the FSP if ``J_FSP <= (1 - min_improvement) J_PID``, or if
    ``J_FSP < J_PID`` with ``DM_FSP >= (1 + min_improvement) DM_PID`` and
    ``Ms_FSP <= (1 - min_improvement) Ms_PID``, else the PID (simpler). If neither meets it, a ``UserWarning`` says so and the most
    robust tuning found for each structure is returned (``met`` False), the
    structure with the larger robustness slack recommended.

    Parameters
    ----------
    process : tuple, dict, DelayedTF, control.TransferFunction or str
        ``(K, tau, L)`` (stable ``K e^{-Ls}/(tau s + 1)``), ``(K, tau, L,
        kind)`` with kind ``"stable"``, ``"integrating"`` (``K e^{-Ls}/s``,
        tau ignored) or ``"unstable"`` (``K e^{-Ls}/(tau s - 1)``), a mapping
        with keys ``K``, ``tau``, ``L``, ``kind``; or a model, read by
        :func:`deadtime.first_order_model`, and if it is not first order (a
        stable higher-order plant) reduced by :func:`reduce_to_first_order`
        (the result has ``reduced`` True and the fit's ``fit_error``, and
        ``on_plant`` checks both designs on the plant as given: a fit error
        is a model error that ``model_error`` should cover).
        ``K != 0``, ``tau > 0``, ``L > 0`` (seconds).
    model_error : float, (float, float, float) or dict, optional
        The relative model error expected in gain, time constant and dead
        time (one number for all three, a triple, or a mapping with keys
        ``gain``, ``tau``, ``delay``), each in ``[0, 1)``; default 0.02
        (2 %, section 3.1.1). The integrating class has no time-constant error.
    DM_min : float or str, optional
        Minimum delay margin: seconds (``> 0``), or a multiple of the dead
        time written ``"0.5L"``.
    Ms_max : float, optional
        Maximum sensitivity allowed, ``> 1``. Default: 2.0 if neither
        ``DM_min`` nor ``T0`` is given (the thesis's fast tunings of section
        3.1.2 use ``Ms = 2``), none otherwise.
    T0 : float, optional
        Use this ``T0`` (seconds, ``> 0``) for both structures instead of
        searching; ``met`` then says whether it meets the requirement.
    Ts : float, optional
        Sampling period of the runs of J (seconds, ``> 0``); default ``L/20``
        (as :func:`deadtime.maps.process_map`).
    delay : float, optional
        Dead time (seconds, ``>= 0``) to attach to a python-control
        ``TransferFunction``, which has none; only for that input.
    min_improvement : float, optional
        How much better the FSP must be for the FSP to be recommended when
        both meet the requirement (J that much lower, or DM and Ms both that
        much better with a lower J), in ``[0, 1)``; default 0.10 (10 %).
    T0_range : (float, float), optional
        The searched ``T0/L`` interval, ``0 < low < high``; default (0.1, 10).
    r_step : float, optional
        Reference step at ``t = 0`` for J (non-zero; default 1).
    q_step : float, optional
        Load step at the plant input for J; default ``-0.2/K`` (the load of
        section 3.1.2 for a unit-gain process, scaled so that its effect on
        the output does not depend on ``K``).
    fsp_beta : {"thesis", "exact", "pade"}, optional
        The FSP's robustness filter, as in :func:`deadtime.maps.process_map`:
        ``"thesis"`` (default) is the Padé ``beta`` for a stable process (the
        thesis's ``F_r = 1/F``) and the exact one otherwise.

    Returns
    -------
    Recommendation

    Raises
    ------
    ValueError
        For a value out of its range (``L <= 0``, ``model_error`` outside
        ``[0, 1)``, ``DM_min <= 0``, ``Ms_max <= 1``, ...), a plant that is
        neither first order nor stable, or an unknown ``fsp_beta``.
    TypeError
        For a process or a parameter of the wrong type.

    Notes
    -----
    "Fastest" means the smallest ``T0`` (the closed-loop time constant the
    rules aim at), not the lowest J. The two agree except for the PID of a
    delay-dominant process, whose J grows again below ``T0/L`` of about 0.3
    (at ``L/tau = 5``: J = 7.0 at ``T0/L = 0.29``, 10.9 at 0.1, with ``Ms``
    rising from 2.0 to 3.1) while its delay margin stays large; give
    ``Ms_max`` as well as ``DM_min`` there. Both tunings meet the same
    requirement, so their comparison is at equal robustness in the sense of
    that requirement; at a given ``T0`` (as in section 3.1.1) it is not.

    Examples
    --------
    The lag-dominant process of section 3.1.1, ``e^{-0.2s}/(s + 1)``, with a
    delay margin of at least one dead time: both structures reach it with
    about the same J, so the simpler PID is recommended.

    >>> from deadtime import advisor
    >>> rec = advisor.recommend((1.0, 1.0, 0.2), DM_min="1L")
    >>> rec.structure
    'PID'
    >>> print(rec.summary())
    process: stable, K = 1, tau = 1 s, L = 0.2 s, L/tau = 0.200
    requirement: DM >= 0.2 s (1.000 L), R_I > dP for errors of 2.0 % (gain), 2.0 % (tau), 2.0 % (dead time)
    J: reference step 1 at t = 0, load step -0.2 at t_p, Ts = 0.01 s, per-sample scale
            T0 (s)    T0/L          J    DM (s)      Ms   R_I/dP  met  limited by
    PID     0.2359   1.179    12.8501    0.2002   2.050   16.186  yes  DM
    FSP     0.2208   1.104    12.2886    0.2002   1.880   17.486  yes  DM
    recommended: PID. PID and FSP meet the requirement and the FSP's J is only 4 % lower (rule: at least 10 %).

    With a looser requirement (``Ms <= 3``) the tunings are faster and the
    FSP's J is less than half the PID's:

    >>> advisor.recommend((1.0, 1.0, 0.2), Ms_max=3.0).structure
    'FSP'

    A bad requirement names the parameter:

    >>> advisor.recommend((1.0, 1.0, 0.2), DM_min=-1.0)
    Traceback (most recent call last):
        ...
    ValueError: DM_min (minimum delay margin, seconds) must be a finite number > 0, got -1.0
    """
    m, P, reduced, fit_error = _process(process, delay)
    errors = _model_error(model_error, m.kind)
    DMm = _dm_min(DM_min, m.L)
    if Ms_max is not None:
        Ms_max = check_real("Ms_max (maximum sensitivity)", Ms_max, low=1.0, low_open=True)
    elif DMm is None and T0 is None:
        Ms_max = 2.0
    if T0 is not None:
        T0 = check_positive("T0 (seconds)", T0)
    Ts = m.L / 20.0 if Ts is None else check_positive("Ts (sampling period, seconds)", Ts)
    min_improvement = check_real("min_improvement", min_improvement, low=0.0, high=1.0, high_open=True)
    if not (isinstance(T0_range, (tuple, list)) and len(T0_range) == 2):
        raise ParameterTypeError(f"T0_range must be a pair (low, high) of T0/L values; got {T0_range!r}")
    lo = check_positive("T0_range[0] (lowest T0/L)", T0_range[0])
    hi = check_positive("T0_range[1] (highest T0/L)", T0_range[1])
    if not lo < hi:
        raise ValueError(f"T0_range must have low < high; got {T0_range!r}")
    r_step = check_real("r_step", r_step, nonzero=True)
    q_step = -0.2 / m.K if q_step is None else check_real("q_step", q_step)
    if fsp_beta not in ("thesis", "exact", "pade"):
        raise ValueError(f"fsp_beta must be 'thesis', 'exact' or 'pade'; got {fsp_beta!r}")
    if fsp_beta == "pade" and m.kind == "unstable":
        raise ValueError("fsp_beta='pade' is not possible for an unstable process (the FSP needs the exact beta)")

    found = {}
    for c in _STRUCTURES:
        ev = _Evaluator(c, m, fsp_beta, DMm, Ms_max, errors)
        if T0 is not None:
            e = dict(ev(T0))
            if e["design"] is not None:
                e["limited_by"] = "given"
            found[c] = e
        else:
            found[c] = _search(ev, m.L, lo, hi, 25, 2e-3)

    model_plant = m.plant()
    designs = [found[c]["design"] if found[c] else None for c in _STRUCTURES]
    H = _horizon(m, designs)
    runs = {c: _run_J(model_plant, found[c]["design"], Ts, m.L, H, r_step, q_step)
            for c in _STRUCTURES if found[c] is not None and found[c]["design"] is not None}
    # one experiment for both: the later load step, the longer tail (J does not depend on them once settled)
    finite = [r for r in runs.values() if np.isfinite(r[3])]
    t_p = max((r[3] for r in finite), default=math.nan)
    t_end = t_p + max((r[4] - r[3] for r in finite), default=math.nan)
    for c, r in runs.items():
        if np.isfinite(r[3]) and (r[3] != t_p or r[4] != t_end):
            runs[c] = _run_J(model_plant, found[c]["design"], Ts, m.L, H, r_step, q_step, times=(t_p, t_end))
    tunings = {}
    for c in _STRUCTURES:
        e = found[c]
        if c not in runs:
            tunings[c] = Tuning(c, None, math.nan, False, limited_by="design")
            continue
        mg = e["margins"]
        J, settled, res = runs[c][:3]
        tunings[c] = Tuning(c, e["design"], e["T0"], e["met"],
                            DM=mg.DM if mg else math.nan, Ms=mg.Ms if mg else math.nan,
                            wc=mg.wc if mg else math.nan, ri_margin=e["ri_margin"], J=J, settled=settled,
                            limited_by=e["limited_by"], run=res, margins=mg)
    pid, fsp = tunings["pid"], tunings["fsp"]
    structure, reason = _decide(m, pid, fsp, found, min_improvement, T0 is not None)

    x = m.L if m.kind == "integrating" else m.L / m.T
    t0 = {c: tunings[c].T0 / m.L for c in _STRUCTURES}
    inside = bool(0.05 <= x <= 20.0 and all(0.3 <= v <= 5.0 for v in t0.values() if np.isfinite(v)))
    map_point = {"kind": m.kind, "x": x, "x_label": "L" if m.kind == "integrating" else "L/tau", "t0": t0,
                 "inside": inside}
    requirement = {"DM_min": DMm, "Ms_max": Ms_max, "model_error": errors, "min_improvement": min_improvement}
    experiment = {"r_step": r_step, "q_step": q_step, "t_p": t_p, "t_end": t_end}
    on_plant = None
    if reduced:
        on_plant = {}
        for c in _STRUCTURES:
            t = tunings[c]
            if t.design is None:
                continue
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    mg = margins(t.design, P)
                stable, DM, Ms = mg.stable, mg.DM, mg.Ms
            except (RuntimeError, ValueError):
                stable, DM, Ms = None, math.nan, math.nan
            J = _run_J(P, t.design, Ts, m.L, H, r_step, q_step)[0] if stable else math.inf
            on_plant[c] = {"stable": stable, "DM": DM, "Ms": Ms, "J": J}
    return Recommendation(structure, reason, m, P, reduced, fit_error, pid, fsp, requirement, Ts, experiment,
                          map_point, on_plant)


def _decide(m, pid, fsp, found, min_improvement, given):
    what = "the requirement at the given T0" if given else "the requirement"
    if pid.design is None and fsp.design is None:    # pragma: no cover - the FSP rule always gives a design
        raise ValueError("neither T0 rule gives a design for this process in the searched range")
    if pid.design is None or fsp.design is None:
        only, absent = (fsp, "PID") if pid.design is None else (pid, "FSP")
        if pid.design is None:
            why = ("the PID of eq. 2.20 needs L < 2 tau for an unstable process" if m.kind == "unstable"
                   else "the PID rule (eqs. 2.18-2.20) gives no design in the searched T0 range")
        else:
            why = "the FSP rule gives no design in the searched T0 range"
        short = ""
        if not only.met:
            short = (f"; the {only.name} does not meet {what} either (robustness slack "
                     f"{found[only.structure]['slack']:.3f}, 1 would meet it): its most robust tuning is shown")
            warnings.warn(f"the {absent} has no design and no {only.name} tuning meets the requirement; the most "
                          f"robust {only.name} tuning found is returned ({only.limited_by})", UserWarning,
                          stacklevel=3)
        return only.name, f"{why}, so the {only.name} is the only structure of the two{short}."
    if pid.met and fsp.met:
        if not (np.isfinite(pid.J) and np.isfinite(fsp.J)):
            better = "FSP" if np.isfinite(fsp.J) else "PID"
            return better, f"both meet {what}, but only the {better}'s sampled loop is stable at this Ts."
        gain = 1.0 - fsp.J / pid.J
        if gain >= min_improvement:
            return "FSP", (f"PID and FSP meet {what} and the FSP's J is {100 * gain:.0f} % lower "
                           f"(rule: at least {100 * min_improvement:.0f} %).")
        if (gain > 0 and fsp.DM >= (1.0 + min_improvement) * pid.DM
                and fsp.Ms <= (1.0 - min_improvement) * pid.Ms):
            return "FSP", (f"PID and FSP meet {what} and the FSP is better on every count: J "
                           f"{100 * gain:.0f} % lower, DM {100 * (fsp.DM / pid.DM - 1):.0f} % larger, Ms "
                           f"{100 * (1 - fsp.Ms / pid.Ms):.0f} % smaller (rule: J at least "
                           f"{100 * min_improvement:.0f} % lower, or lower J with DM and Ms both "
                           f"{100 * min_improvement:.0f} % better).")
        if abs(gain) < 0.005:
            return "PID", f"PID and FSP meet {what} with J within 0.5 % of each other."
        if gain >= 0:
            return "PID", (f"PID and FSP meet {what} and the FSP's J is only {100 * gain:.0f} % lower "
                           f"(rule: at least {100 * min_improvement:.0f} %).")
        return "PID", f"PID and FSP meet {what} and the PID's J is {100 * (fsp.J / pid.J - 1):.0f} % lower."
    if pid.met:
        return "PID", f"only the PID meets {what}."
    if fsp.met:
        return "FSP", f"only the FSP meets {what}."
    where = "at the given T0" if given else "in the searched range"
    warnings.warn(f"no T0 {where} meets the requirement for either structure; the most robust "
                  f"tunings found are returned (PID: {pid.limited_by}, FSP: {fsp.limited_by})", UserWarning,
                  stacklevel=3)
    s_pid, s_fsp = found["pid"]["slack"], found["fsp"]["slack"]
    best = "FSP" if s_fsp > s_pid else "PID"
    return best, (f"neither structure meets the requirement {where}; the {best} comes closest "
                  f"(robustness slack {max(s_pid, s_fsp):.3f}, 1 would meet it).")


# ------------------------------------------------------------------ from a map
def recommend_from_map(pmap, x, *, model_error=None, DM_min=None, Ms_max=None, min_improvement=0.10):
    """The advice of :func:`recommend` read off one row of a map, without computing anything new.

    A :class:`deadtime.maps.ProcessMap` already holds, for every ``T0/L`` of
    its grid, ``Ms``, ``DM``, the robust-stability test ``R_I > dP`` for its
    model errors and ``J`` of both structures, for the normalised processes
    ``K = tau = 1`` s. This takes the row nearest to ``x`` (on the log axis),
    picks for each structure the first ``T0/L`` of the grid (the fastest) that
    meets the requirement, and applies the rule of :func:`recommend` to the
    two. It is how the HTML book answers "which controller?" without a
    kernel: the answer is that of the map's process, with ``T0/L`` only as
    fine as the map's grid (a step of 7.5 % on the default 40-point axis), so
    :func:`recommend` on the same process finds the same structure and a
    ``T0`` at most one grid step faster.

    Parameters
    ----------
    pmap : ProcessMap
        A map of :func:`deadtime.maps.process_map`.
    x : float
        ``L/tau`` (``L`` in seconds for the integrating class) of the process,
        inside the map's axis; the nearest row is used.
    model_error : float, optional
        The relative error in gain, time constant and dead time, one of the
        map's ``settings["model_errors"]`` (default the first: 2 % on the
        default maps).
    DM_min : float or str, optional
        Minimum delay margin, seconds of the map's process (``> 0``) or a
        multiple of its dead time written ``"0.5L"``.
    Ms_max : float, optional
        Maximum sensitivity, ``> 1``; default 2.0 if ``DM_min`` is not given
        either (as :func:`recommend`).
    min_improvement : float, optional
        As in :func:`recommend`, in ``[0, 1)``; default 0.10.

    Returns
    -------
    Recommendation
        With ``source == "map"``, the tunings' ``run`` and ``margins`` None,
        and ``map_point["row"]`` the row used.

    Raises
    ------
    TypeError
        If ``pmap`` is not a ``ProcessMap``.
    ValueError
        For ``x`` outside the map's axis, a ``model_error`` the map does not
        hold, or a requirement out of range.

    Examples
    --------
    The delay-dominant process of section 3.1.1, ``e^{-5s}/(s + 1)``, on a
    one-row map with 21 values of ``T0/L`` from 0.1 to 10, with the
    requirement ``DM >= 1 L`` (:func:`recommend` finds ``T0/L`` = 0.166 and
    0.272 and a J ratio of 0.47):

    >>> import numpy as np
    >>> from deadtime import advisor, maps
    >>> m = maps.process_map("stable", x=[5.0], t0=np.logspace(-1, 1, 21), cache=False, progress=False)
    >>> rec = advisor.recommend_from_map(m, 5.0, DM_min="1L")
    >>> print(f"{rec.structure}: T0/L PID {rec.pid.T0 / 5:.3f}, FSP {rec.fsp.T0 / 5:.3f}, "
    ...       f"J ratio {rec.fsp.J / rec.pid.J:.2f}")
    FSP: T0/L PID 0.200, FSP 0.316, J ratio 0.58
    """
    if not isinstance(pmap, ProcessMap):
        raise ParameterTypeError(f"pmap must be a deadtime.maps.ProcessMap; got a {type(pmap).__name__}")
    x = check_positive("x (L/tau, or L for the integrating class)", x)
    xs = np.asarray(pmap.x, dtype=float)
    if not xs.min() * (1 - 1e-9) <= x <= xs.max() * (1 + 1e-9):
        raise ValueError(f"x must lie on the map's axis [{xs.min():g}, {xs.max():g}]; got {x:g}")
    i = int(np.argmin(np.abs(np.log(xs) - math.log(x))))
    errors = list(pmap.settings["model_errors"])
    if model_error is None:
        k = 0
    else:
        model_error = check_real("model_error", model_error, low=0.0, high=1.0, high_open=True)
        hits = [n for n, e in enumerate(errors) if abs(e - model_error) <= 1e-12]
        if not hits:
            raise ValueError(f"model_error must be one of the map's model errors {errors}; got {model_error:g}")
        k = hits[0]
    err = float(errors[k])
    s = pmap.settings
    point = pmap.point(i, 0)
    plant, L = point["plant"], point["L"]
    m = first_order_model(plant, name="the map's process")
    DMm = _dm_min(DM_min, L)
    if Ms_max is not None:
        Ms_max = check_real("Ms_max (maximum sensitivity)", Ms_max, low=1.0, low_open=True)
    elif DMm is None:
        Ms_max = 2.0
    min_improvement = check_real("min_improvement", min_improvement, low=0.0, high=1.0, high_open=True)

    found, tunings = {}, {}
    t0 = np.asarray(pmap.t0, dtype=float)
    for c in _STRUCTURES:
        rows = []
        for j in range(t0.size):
            ok = bool(pmap.valid[c][i, j])
            if not ok:
                rows.append({"design": False, "slack": -math.inf, "met": False, "limited_by": "design"})
            elif pmap.stable[c][i, j] != 1 or not np.isfinite(pmap.J[c][i, j]):
                rows.append({"design": True, "slack": -math.inf, "met": False, "limited_by": "stability"})
            else:
                slack, worst, met = _judge(float(pmap.ri_margin[c][k, i, j]), float(pmap.DM[c][i, j]),
                                           float(pmap.Ms[c][i, j]), DMm, Ms_max)
                rows.append({"design": True, "slack": slack, "met": met, "limited_by": worst})
        ok = [j for j, r in enumerate(rows) if r["met"]]
        if ok:
            j = ok[0]
            limited = "range" if j == 0 else rows[j - 1]["limited_by"]
        else:
            cands = [j for j, r in enumerate(rows) if r["design"]]
            j = max(cands, key=lambda n: rows[n]["slack"]) if cands else None
            limited = rows[j]["limited_by"] if j is not None else "design"
        found[c] = {"slack": rows[j]["slack"] if j is not None else -math.inf}
        if j is None:
            tunings[c] = Tuning(c, None, math.nan, False, limited_by="design")
            continue
        design = pmap.point(i, j)[c]
        tunings[c] = Tuning(c, design, float(t0[j]) * L, rows[j]["met"], DM=float(pmap.DM[c][i, j]),
                            Ms=float(pmap.Ms[c][i, j]), wc=float(pmap.wc[c][i, j]),
                            ri_margin=float(pmap.ri_margin[c][k, i, j]), J=float(pmap.J[c][i, j]),
                            settled=bool(pmap.settled[c][i, j]), limited_by=limited)
    pid, fsp = tunings["pid"], tunings["fsp"]
    structure, reason = _decide(m, pid, fsp, found, min_improvement, False)
    xi = float(xs[i])
    map_point = {"kind": m.kind, "x": xi, "x_label": "L" if m.kind == "integrating" else "L/tau",
                 "t0": {c: tunings[c].T0 / L for c in _STRUCTURES}, "inside": True, "row": i}
    requirement = {"DM_min": DMm, "Ms_max": Ms_max, "model_error": _model_error(err, m.kind),
                   "min_improvement": min_improvement}
    experiment = {"r_step": s["r_step"], "q_step": s["q_step"], "t_p": math.nan, "t_end": math.nan}
    return Recommendation(structure, reason, m, plant, False, 0.0, pid, fsp, requirement, float(pmap.Ts[i]),
                          experiment, map_point, None, source="map")
