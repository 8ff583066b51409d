"""The constrained comparison of section 3.2.2 over noise level and limit tightness (issue 16).

Section 3.2.2 of the thesis compares, on the integrator with dead time
``e^{-s}/s`` sampled at ``Ts = 0.1`` s (eq. 3.30), a PID with error
recalculation (ER) anti-windup and constraint mapping (sec. 3.2.1) against GPCs,
for one noise level and one set of limits per tuning:

* ``"fast"`` (Fig. 20): perfect model, no noise; PID ``T0 = 0.72`` s (the
  printed 0.73 s is rounded, see the errata page) + ER + mapping over
  ``N = 9``; GPC ``N = 9``, ``Nu = 1``, ``lam = 5`` with hard limits;
  ``u in [-0.1, 0.6]``, ``du in [-0.1, 0.1]``, ``y in [0, 1.1]``;
* ``"robust"`` (Fig. 21): the plant ``1.2 e^{-1.2s}/s`` (20 % more gain and
  dead time than the model); PID ``T0 = 1.78`` s + ER + mapping; GPC
  ``N = 30``, ``Nu = 1``, ``lam = 1250``; DTC-GPC ``N = 15``, ``Nu = 1``,
  ``lam = 1`` with ``F_r`` of eq. 3.33 rescaled to unit static gain
  (:data:`FR_EQ_3_33`); ``u in [-0.1, 0.3]``, ``du in [-0.02, 0.02]``; the
  GPCs' output limits soft (slack cost ``1e3``), the mapping's output
  constraint dropped at the samples where it cannot be met
  (``ConstraintMapping(..., infeasible="drop")``): the reading with which the
  mapping lesson reproduces the printed ``J_PID``.

Both tunings use the reading of book/constraints/mapping.ipynb: a unit reference
step at 1 s, a load step of -0.2 at 50 s, 100 s, and ``J`` of eq. 2.75 on the
per-sample scale (``per_sample=True``) with ``t_r = 1``, ``t_p = 50`` and the
model's ``L = 1``. The fast tuning's mapping also drops an unreachable output
constraint (without noise it never meets one, so Fig. 20 is unchanged).

A fourth controller is the PID from GPC with the control signal governor of
chapter 5 (:func:`deadtime.pid_from_gpc`, Figs. 36-37). That design exists only
for a model *without* dead time, so it is the PI of a GPC with ``Nu = 2`` on the
delay-free model ``0.1 z^-1/(1 - z^-1)``, with its governor for the magnitude
and rate limits (the governor handles no output limits), run on the loop with
dead time. Its ``N`` is chosen so that the PI's integral time is the FSP-rule
PID's of the same tuning (2.44 s and 4.56 s), and ``lam`` so that the nominal
sampled loop has the tuning's ``M_s`` (3.8 and 1.9, the values the thesis tunes
every controller of each part to): ``N = 36``, ``lam = 2230`` (fast; ``Ms`` 3.79,
``Ti`` 2.43 s) and ``N = 68``, ``lam = 20600`` (robust; ``Ms`` 1.90, ``Ti`` 4.57 s).
On this loop it is not the constrained GPC any more (the GPC it stands for does
not know the dead time).

:func:`constrained_comparison` runs every controller of a tuning over a grid of
measured-output noise levels (standard deviation of white Gaussian noise) and
tightness factors ``s`` that multiply **every magnitude and rate limit** of the
tuning (``u in s [u_min, u_max]``, ``du in s [du_min, du_max]``; the output
limits stay ``[0, 1.1]``; ``s = 1`` is the thesis), for several noise seeds, with
:func:`deadtime.simulate` one run at a time. The result,
:class:`ConstrainedComparison`, holds ``J``, the share of samples at which a
limit was active and the largest output-limit violation per run, and is cached
on disk (in :func:`deadtime.maps.default_cache_dir`) keyed by its inputs, the
library version and the source of the modules it uses.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass, field

import numpy as np

from .discretize import c2d
from .gpc import DTCGPC, GPC, QPInfeasible
from .limits import Limits
from .mapping import ConstraintMapping
from .maps import cache_file, library_version, load_cached, save_cached, source_digest
from .pid import pid_from_fsp
from .pid_gpc import pid_from_gpc
from .plants import ipdt
from .signals import step
from .simulate import simulate
from .validation import check_integer, check_real

__all__ = ["TUNINGS", "CONTROLLERS", "FR_EQ_3_33", "DEFAULT_NOISE", "DEFAULT_TIGHTNESS", "ComparisonSetup",
           "comparison_setup", "ConstrainedComparison", "constrained_comparison"]

_FORMAT = 1                      # bump when the arrays or their meaning change (part of the cache key)

TUNINGS = ("fast", "robust")
"""The two tunings of section 3.2.2 (Fig. 20 and Fig. 21)."""

CONTROLLERS = {
    "fast": ("PID+ER+CM", "GPC", "PID from GPC+CSG"),
    "robust": ("PID+ER+CM", "GPC", "DTC-GPC", "PID from GPC+CSG"),
}
"""The controllers compared at each tuning."""

_Z_R, _P_R = 0.977, 0.944
_C_R = (1 - _P_R) ** 2 / (1 - _Z_R)
FR_EQ_3_33 = ([0.0, _C_R, -_C_R * _Z_R], [1.0, -2 * _P_R, _P_R ** 2])
"""``F_r(z)`` of eq. 3.33, ``c (z - 0.977)/(z - 0.944)^2``, in powers of ``z^-1`` with ``c`` giving ``F_r(1) = 1``."""

_SPEC = {
    "fast": dict(plant=(1.0, 1.0), T0=0.72, u=(-0.1, 0.6), du=(-0.1, 0.1), gpc=(9, 1, 5.0), soft_y=None,
                 pid_gpc=(36, 2230.0)),
    "robust": dict(plant=(1.2, 1.2), T0=1.78, u=(-0.1, 0.3), du=(-0.02, 0.02), gpc=(30, 1, 1250.0), soft_y=1e3,
                   pid_gpc=(68, 20600.0)),
}
_MAX_TIGHTNESS = 10.0
_MAX_NOISE = 1.0


def _check_tuning(tuning):
    if tuning not in TUNINGS:
        raise ValueError(f"tuning must be one of {TUNINGS}, got {tuning!r}")
    return tuning


@dataclass(frozen=True)
class ComparisonSetup:
    """The loop of section 3.2.2 at one tuning: plant, model, test signals, limits and controllers.

    Built by :func:`comparison_setup`; :func:`constrained_comparison` runs
    exactly :meth:`controller` through :meth:`run` at every grid point.

    Parameters
    ----------
    tuning : {"fast", "robust"}
        Fig. 20 or Fig. 21.
    plant : DelayedTF
        The real process (``e^{-s}/s``, or ``1.2 e^{-1.2s}/s`` for "robust").
    model : DiscreteModel
        The controllers' model, ``0.1 z^-10/(1 - z^-1)`` (eq. 3.30).
    pid : SeriesPID
        The FSP-rule PID (``T0 = 0.72`` s or 1.78 s).
    pid_gpc : GPCPID
        The PI from the delay-free GPC with ``Nu = 2`` (see the module notes).
    u, du, y : pair of float
        The thesis's limits at this tuning (``s = 1``).
    controllers : tuple of str
        The names :meth:`controller` accepts (:data:`CONTROLLERS`).
    Ts, t_end, t_r, t_p, L, r_step, q_step : float
        Sampling period, run length, reference and load step times, the
        dead time of eq. 2.75's windows, and the step sizes.
    spec : dict
        The tuning's numbers: ``plant`` (gain, dead time), ``T0``, ``u``,
        ``du``, ``gpc`` (N, Nu, lam), ``soft_y`` and ``pid_gpc`` (N, lam).

    Examples
    --------
    >>> from deadtime import comparison
    >>> st = comparison.comparison_setup("fast")
    >>> st.limits(0.5)
    Limits(u=(-0.05, 0.3), du=(-0.05, 0.05), y=(0.0, 1.1))
    >>> res = st.run("GPC", noise=0.0, s=1.0)
    >>> print(f"{st.J(res):.2f}")
    6.81
    """

    tuning: str
    plant: object
    model: object
    pid: object
    pid_gpc: object
    u: tuple
    du: tuple
    y: tuple
    controllers: tuple
    Ts: float = 0.1
    t_end: float = 100.0
    t_r: float = 1.0
    t_p: float = 50.0
    L: float = 1.0
    r_step: float = 1.0
    q_step: float = -0.2
    spec: dict = field(default_factory=dict, repr=False)

    def min_tightness(self):
        """The smallest tightness factor allowed: ``s u_max`` must exceed the load ``|q|`` by 5 %.

        Below it the magnitude limit cannot hold the integrating plant against
        the load step and the output drifts away for every controller.

        Returns
        -------
        float

        Examples
        --------
        >>> from deadtime import comparison
        >>> print(f"{comparison.comparison_setup('robust').min_tightness():.3f}")
        0.700
        """
        return 1.05 * abs(self.q_step) / self.u[1]

    def check_tightness(self, s):
        """Return ``s`` as a float after checking it lies in ``[min_tightness(), 10]``.

        Parameters
        ----------
        s : float
            A tightness factor.

        Returns
        -------
        float

        Examples
        --------
        >>> from deadtime import comparison
        >>> comparison.comparison_setup("robust").check_tightness(0.5)
        Traceback (most recent call last):
            ...
        ValueError: tightness (factor on the u and du limits) must be a finite number in [0.7, 10], got 0.5
        """
        return check_real("tightness (factor on the u and du limits)", s, low=round(self.min_tightness(), 12),
                          high=_MAX_TIGHTNESS)

    def limits(self, s=1.0):
        """The limits at tightness ``s``: ``u`` and ``du`` multiplied by ``s``, ``y`` kept.

        Parameters
        ----------
        s : float
            Tightness factor, in ``[min_tightness(), 10]`` (1: the thesis's limits).

        Returns
        -------
        Limits

        Examples
        --------
        >>> from deadtime import comparison
        >>> comparison.comparison_setup("robust").limits(1.0)
        Limits(u=(-0.1, 0.3), du=(-0.02, 0.02), y=(0.0, 1.1))
        """
        s = self.check_tightness(s)
        return Limits(u=(s * self.u[0], s * self.u[1]), du=(s * self.du[0], s * self.du[1]), y=self.y)

    def controller(self, name, s=1.0):
        """A fresh controller of the comparison, told the limits at tightness ``s``.

        Parameters
        ----------
        name : str
            One of :attr:`controllers`: "PID+ER+CM", "GPC", "DTC-GPC" (robust
            tuning only) or "PID from GPC+CSG".
        s : float
            Tightness factor (see :meth:`limits`).

        Returns
        -------
        controller
            A :class:`deadtime.LinearController`, :class:`deadtime.GPC`,
            :class:`deadtime.DTCGPC` or :class:`deadtime.GPCPIDController`.

        Examples
        --------
        >>> from deadtime import comparison
        >>> comparison.comparison_setup("fast").controller("PID from GPC+CSG")
        GPCPIDController(PI, governor='csg', method='exact', Ts=0.1)
        """
        if name not in self.controllers:
            raise ValueError(f"controller must be one of {self.controllers} for the {self.tuning!r} tuning, got {name!r}")
        lim = self.limits(s)
        sp = self.spec
        if name == "PID+ER+CM":
            cm = ConstraintMapping(self.model, 9, infeasible="drop", limits=lim)
            return self.pid.controller(self.Ts, antiwindup="ER", limits=lim, mapping=cm)
        if name == "GPC":
            N, Nu, lam = sp["gpc"]
            return GPC(self.model, N, Nu, lam, limits=lim, soft_y=sp["soft_y"])
        if name == "DTC-GPC":
            return DTCGPC(self.model, 15, 1, 1.0, Fr=FR_EQ_3_33, limits=lim, soft_y=1e3)
        return self.pid_gpc.controller(Limits(u=lim.u, du=lim.du))

    def run(self, name, noise=0.0, s=1.0, seed=None):
        """One closed-loop run of the comparison (:func:`deadtime.simulate`).

        Parameters
        ----------
        name : str
            The controller (see :meth:`controller`).
        noise : float
            Standard deviation of the white Gaussian noise on the measured
            output (``noise_var = noise**2``), in ``[0, 1]``.
        s : float
            Tightness factor (see :meth:`limits`).
        seed : int, optional
            Seed of the noise (``numpy.random.default_rng(seed)``).

        Returns
        -------
        SimResult

        Examples
        --------
        >>> from deadtime import comparison
        >>> st = comparison.comparison_setup("robust")
        >>> print(f"{st.J(st.run('PID+ER+CM', noise=0.02, seed=1)):.2f}")
        23.87
        """
        noise = check_real("noise (standard deviation)", noise, low=0.0, high=_MAX_NOISE)
        r = step(self.r_step, at=self.t_r)
        q = step(self.q_step, at=self.t_p)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", QPInfeasible)
            return simulate(self.plant, self.controller(name, s), self.t_end, r=r, q=q, noise_var=noise ** 2,
                            seed=seed, limits=self.limits(s))

    def J(self, res):
        """``J`` of eq. 2.75 on the per-sample scale, with this comparison's windows.

        Parameters
        ----------
        res : SimResult
            A run of :meth:`run`.

        Returns
        -------
        float

        Examples
        --------
        >>> from deadtime import comparison
        >>> st = comparison.comparison_setup("fast")
        >>> print(f"{st.J(st.run('PID+ER+CM')):.2f}")
        8.62
        """
        return float(res.performance_index(t_r=self.t_r, t_p=self.t_p, L=self.L, per_sample=True))


def comparison_setup(tuning="fast"):
    """The loop, limits and controllers of section 3.2.2 at one tuning.

    Parameters
    ----------
    tuning : {"fast", "robust"}
        "fast": Fig. 20 (perfect model); "robust": Fig. 21 (20 % error in gain
        and dead time). See the module notes for every parameter.

    Returns
    -------
    ComparisonSetup

    Examples
    --------
    >>> from deadtime import comparison
    >>> st = comparison.comparison_setup("robust")
    >>> st.plant, st.controllers
    (DelayedTF(num=[1.2], den=[1.0, 0.0], delay=1.2), ('PID+ER+CM', 'GPC', 'DTC-GPC', 'PID from GPC+CSG'))
    """
    tuning = _check_tuning(tuning)
    sp = _SPEC[tuning]
    Ts = 0.1
    nominal = ipdt(1.0, 1.0)
    model = c2d(nominal, Ts)
    N, lam = sp["pid_gpc"]
    return ComparisonSetup(tuning=tuning, plant=ipdt(*sp["plant"]), model=model, pid=pid_from_fsp(nominal, sp["T0"]),
                           pid_gpc=pid_from_gpc(c2d(ipdt(1.0, 0.0), Ts), N=N, lam=lam), u=sp["u"], du=sp["du"],
                           y=(0.0, 1.1), controllers=CONTROLLERS[tuning], Ts=Ts, spec=dict(sp))


# ------------------------------------------------------------------ result
@dataclass
class ConstrainedComparison:
    """Indices of the constrained controllers of section 3.2.2 over noise × tightness (from :func:`constrained_comparison`).

    Every array is indexed ``[c, i, j, k]`` for ``controllers[c]``,
    ``noise[i]``, ``tightness[j]`` and ``seeds[k]``.

    Parameters
    ----------
    tuning : {"fast", "robust"}
        The tuning (:func:`comparison_setup`).
    controllers : tuple of str
        The controllers compared.
    noise : numpy.ndarray
        Standard deviations of the measurement noise.
    tightness : numpy.ndarray
        Factors on the magnitude and rate limits.
    seeds : numpy.ndarray
        Noise seeds.
    J : numpy.ndarray
        ``J`` of eq. 2.75, per-sample scale (NaN for a run the simulator
        stopped because it diverged).
    active : numpy.ndarray
        Share of the samples at which a limit (actuator, governor, mapping or
        QP constraint) was active.
    y_over : numpy.ndarray
        Largest violation of the output limits ``[0, 1.1]`` by the real
        (noise-free) output, 0 when they were kept.
    settings : dict
        The inputs and the cache key.

    Examples
    --------
    >>> from deadtime import comparison
    >>> c = comparison.constrained_comparison("fast", noise=[0.0], tightness=[1.0], seeds=[1], cache=False,
    ...                                       progress=False)
    >>> print(f"{c.value('GPC', 0.0, 1.0):.2f} {c.value('PID+ER+CM', 0.0, 1.0):.2f}")
    6.81 8.62
    """

    tuning: str
    controllers: tuple
    noise: np.ndarray
    tightness: np.ndarray
    seeds: np.ndarray
    J: np.ndarray
    active: np.ndarray
    y_over: np.ndarray
    settings: dict

    def index(self, name):
        """Position of a controller in :attr:`controllers`.

        Parameters
        ----------
        name : str
            A controller of this comparison.

        Returns
        -------
        int

        Examples
        --------
        >>> from deadtime import comparison
        >>> c = comparison.constrained_comparison("fast", noise=[0.0], tightness=[1.0], seeds=[1], cache=False,
        ...                                       progress=False)
        >>> c.index("GPC")
        1
        """
        if name not in self.controllers:
            raise ValueError(f"controller must be one of {self.controllers}, got {name!r}")
        return self.controllers.index(name)

    def _point(self, noise, s):
        i = np.flatnonzero(np.isclose(self.noise, noise, rtol=1e-9, atol=1e-12))
        j = np.flatnonzero(np.isclose(self.tightness, s, rtol=1e-9, atol=1e-12))
        if not i.size:
            raise ValueError(f"noise must be one of the grid's levels {self.noise.tolist()}, got {noise!r}")
        if not j.size:
            raise ValueError(f"s must be one of the grid's tightness factors {self.tightness.tolist()}, got {s!r}")
        return int(i[0]), int(j[0])

    def mean(self, quantity="J"):
        """Mean over the seeds of ``J``, ``active`` or ``y_over``, indexed ``[c, i, j]``.

        Parameters
        ----------
        quantity : {"J", "active", "y_over"}
            The quantity.

        Returns
        -------
        numpy.ndarray

        Examples
        --------
        >>> from deadtime import comparison
        >>> c = comparison.constrained_comparison("fast", noise=[0.0], tightness=[1.0], seeds=[1, 2], cache=False,
        ...                                       progress=False)
        >>> c.mean("J").shape
        (3, 1, 1)
        """
        return self._array(quantity).mean(axis=-1)

    def spread(self, quantity="J"):
        """Standard deviation over the seeds (``ddof=0``) of ``J``, ``active`` or ``y_over``, indexed ``[c, i, j]``.

        Parameters
        ----------
        quantity : {"J", "active", "y_over"}
            The quantity.

        Returns
        -------
        numpy.ndarray

        Examples
        --------
        >>> from deadtime import comparison
        >>> c = comparison.constrained_comparison("fast", noise=[0.0], tightness=[1.0], seeds=[1, 2], cache=False,
        ...                                       progress=False)
        >>> float(c.spread("J").max())          # no noise: every seed gives the same run
        0.0
        """
        return self._array(quantity).std(axis=-1)

    def _array(self, quantity):
        if quantity not in ("J", "active", "y_over"):
            raise ValueError(f"quantity must be 'J', 'active' or 'y_over', got {quantity!r}")
        return getattr(self, quantity)

    def value(self, name, noise, s, quantity="J", seed=None):
        """One grid value: the mean over the seeds, or one seed's.

        Parameters
        ----------
        name : str
            The controller.
        noise, s : float
            A noise level and a tightness factor of the grid.
        quantity : {"J", "active", "y_over"}
            The quantity.
        seed : int, optional
            One seed of the grid (default: the mean over the seeds).

        Returns
        -------
        float

        Examples
        --------
        >>> from deadtime import comparison
        >>> c = comparison.constrained_comparison("robust", noise=[0.02], tightness=[1.0], seeds=[1], cache=False,
        ...                                       progress=False, controllers=["PID+ER+CM"])
        >>> print(f"{c.value('PID+ER+CM', 0.02, 1.0, seed=1):.2f}")
        23.87
        """
        c = self.index(name)
        i, j = self._point(noise, s)
        a = self._array(quantity)[c, i, j]
        if seed is None:
            return float(a.mean())
        k = np.flatnonzero(self.seeds == seed)
        if not k.size:
            raise ValueError(f"seed must be one of the grid's seeds {self.seeds.tolist()}, got {seed!r}")
        return float(a[k[0]])

    def ratio(self, a, b):
        """``J`` of controller ``a`` over ``J`` of ``b`` (means over the seeds), indexed ``[noise, tightness]``.

        Parameters
        ----------
        a, b : str
            Two controllers of the comparison.

        Returns
        -------
        numpy.ndarray

        Examples
        --------
        >>> from deadtime import comparison
        >>> c = comparison.constrained_comparison("fast", noise=[0.0], tightness=[1.0], seeds=[1], cache=False,
        ...                                       progress=False)
        >>> print(f"{c.ratio('GPC', 'PID+ER+CM')[0, 0]:.2f}")      # printed 7.7 / 9.8 = 0.79
        0.79
        """
        Jm = self.mean("J")
        return Jm[self.index(a)] / Jm[self.index(b)]

    def table(self, a, b, fmt="{:6.2f}"):
        """The ratio ``J_a/J_b`` as a printable table (rows: noise; columns: tightness).

        Parameters
        ----------
        a, b : str
            Two controllers.
        fmt : str
            Format of each entry.

        Returns
        -------
        str

        Examples
        --------
        >>> from deadtime import comparison
        >>> c = comparison.constrained_comparison("fast", noise=[0.0], tightness=[1.0], seeds=[1], cache=False,
        ...                                       progress=False)
        >>> print(c.table("GPC", "PID+ER+CM"))
        J GPC / J PID+ER+CM
        noise \\ s    1.00
        0.000        0.79
        """
        R = self.ratio(a, b)
        width = len(fmt.format(1.0))
        lines = [f"J {a} / J {b}", "noise \\ s".ljust(10) + " " + " ".join(f"{s:>{width}.2f}" for s in self.tightness)]
        for i, n in enumerate(self.noise):
            lines.append(f"{n:<10.3f} " + " ".join(fmt.format(v) for v in R[i]))
        return "\n".join(lines)

    def plot(self, a="GPC", b="PID+ER+CM", *, ax=None, annotate=True, span=None, cmap="RdBu_r"):
        """Heat map of ``J_a/J_b`` over noise (x) × tightness (y), on a log colour scale centred on 1.

        Blue: ``a`` has the lower ``J``. Each cell is annotated with its ratio;
        a black contour marks ratio = 1 when the map crosses it.

        Parameters
        ----------
        a, b : str
            Two controllers of the comparison.
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; a new figure by default.
        annotate : bool
            Write the ratio in each cell.
        span : float, optional
            The colour scale spans ``[10**-span, 10**span]`` (default: the
            largest ``|log10|`` of the map, at least 0.05).
        cmap : str
            A diverging matplotlib colormap.

        Returns
        -------
        matplotlib.collections.QuadMesh

        Examples
        --------
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> from deadtime import comparison
        >>> c = comparison.constrained_comparison("fast", noise=[0.0], tightness=[1.0], seeds=[1], cache=False,
        ...                                       progress=False)
        >>> art = c.plot("GPC", "PID+ER+CM")
        >>> art.get_array().shape
        (1, 1)
        """
        import matplotlib.pyplot as plt
        from matplotlib.colors import LogNorm

        if ax is None:
            _, ax = plt.subplots(figsize=(5.5, 4.0))
        R = self.ratio(a, b).T                                  # rows: tightness, columns: noise
        finite = R[np.isfinite(R) & (R > 0)]
        if span is None:
            span = float(np.max(np.abs(np.log10(finite)))) if finite.size else 1.0
        span = max(float(span), 0.05)
        norm = LogNorm(vmin=10 ** -span, vmax=10 ** span)
        xi, yi = np.arange(self.noise.size), np.arange(self.tightness.size)
        art = ax.pcolormesh(xi, yi, np.ma.masked_invalid(np.where(R > 0, R, np.nan)), norm=norm, cmap=cmap,
                            shading="nearest")
        if finite.size and finite.min() < 1 < finite.max() and min(R.shape) > 1:
            ax.contour(xi, yi, R, levels=[1.0], colors="k", linewidths=1.0)
        if annotate:
            for j in yi:
                for i in xi:
                    v = R[j, i]
                    if np.isfinite(v):
                        dark = abs(np.log10(v)) > 0.6 * span if v > 0 else False
                        ax.text(i, j, f"{v:.2f}", ha="center", va="center", fontsize="small",
                                color="w" if dark else "k")
        ax.set_xticks(xi, [f"{n:.3g}" for n in self.noise])
        ax.set_yticks(yi, [f"{s:g}" for s in self.tightness])
        ax.set_xlabel(r"noise standard deviation $\sigma$")
        ax.set_ylabel("tightness $s$ (limits × s)")
        ax.set_title(f"{self.tuning}: $J$ {a} / $J$ {b}", fontsize="medium")
        return art

    def plot_noise(self, s=1.0, *, ax=None, controllers=None):
        """``J`` against the noise level at one tightness, one line per controller (mean ± spread over the seeds).

        Parameters
        ----------
        s : float
            A tightness factor of the grid.
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; a new figure by default.
        controllers : sequence of str, optional
            Which controllers (default: all).

        Returns
        -------
        matplotlib.axes.Axes

        Examples
        --------
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> from deadtime import comparison
        >>> c = comparison.constrained_comparison("fast", noise=[0.0], tightness=[1.0], seeds=[1], cache=False,
        ...                                       progress=False)
        >>> len(c.plot_noise(1.0).lines)
        3
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(5.5, 4.0))
        _, j = self._point(self.noise[0], s)
        Jm, Js = self.mean("J"), self.spread("J")
        for name in controllers if controllers is not None else self.controllers:
            c = self.index(name)
            line, = ax.plot(self.noise, Jm[c, :, j], "o-", ms=4, label=name)
            if self.seeds.size > 1:
                ax.fill_between(self.noise, Jm[c, :, j] - Js[c, :, j], Jm[c, :, j] + Js[c, :, j],
                                color=line.get_color(), alpha=0.2, lw=0)
        ax.set_xlabel(r"noise standard deviation $\sigma$")
        ax.set_ylabel("$J$ (per-sample scale)")
        ax.set_title(f"{self.tuning}: $s$ = {s:g}", fontsize="medium")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        return ax


# ------------------------------------------------------------------ cache
_SOURCES = ("comparison", "simulate", "pid", "pid_gpc", "gpc", "mapping", "csg", "antiwindup", "limits", "controller",
            "smith", "fsp", "discretize", "plants", "signals", "indices", "polynomials", "validation")


def _axis(name, values, low, high, low_text=None):
    if isinstance(values, (int, float, np.integer, np.floating)):
        values = [values]
    try:
        vals = [check_real(f"{name}[{i}]", v, low=low, high=high) for i, v in enumerate(values)]
    except TypeError as err:
        if "not iterable" in str(err):
            raise TypeError(f"{name} must be a sequence of numbers in [{low:g}, {high:g}], got {values!r}") from None
        raise
    if not vals:
        raise ValueError(f"{name} must hold at least one value in [{low:g}, {high:g}]")
    if len(set(vals)) != len(vals):
        raise ValueError(f"{name} must not repeat a value, got {vals}")
    return np.array(vals, dtype=float)


def _seeds(seeds):
    if isinstance(seeds, (int, np.integer)):
        seeds = [seeds]
    try:
        vals = [check_integer(f"seeds[{i}]", v, low=0) for i, v in enumerate(seeds)]
    except TypeError as err:
        if "not iterable" in str(err):
            raise TypeError(f"seeds must be a sequence of integers >= 0, got {seeds!r}") from None
        raise
    if not vals:
        raise ValueError("seeds must hold at least one integer >= 0")
    if len(set(vals)) != len(vals):
        raise ValueError(f"seeds must not repeat a value, got {vals}")
    return np.array(vals, dtype=int)


def _compute(setup, names, noise, tightness, seeds, progress):
    from tqdm import tqdm

    shape = (len(names), noise.size, tightness.size, seeds.size)
    J, active, y_over = np.full(shape, np.nan), np.full(shape, np.nan), np.full(shape, np.nan)
    runs = len(names) * tightness.size * sum(1 if n == 0 else seeds.size for n in noise)
    lo, hi = setup.y
    with tqdm(total=runs, desc=f"{setup.tuning} comparison", unit="run", disable=not progress, file=sys.stderr,
              leave=False) as bar:
        for c, name in enumerate(names):
            for i, n in enumerate(noise):
                for j, s in enumerate(tightness):
                    for k, seed in enumerate(seeds):
                        if n == 0 and k > 0:                  # no noise: every seed gives the same run
                            J[c, i, j, k], active[c, i, j, k], y_over[c, i, j, k] = (J[c, i, j, 0], active[c, i, j, 0],
                                                                                  y_over[c, i, j, 0])
                            continue
                        res = setup.run(name, noise=float(n), s=float(s), seed=int(seed))
                        J[c, i, j, k] = setup.J(res)
                        active[c, i, j, k] = float(np.mean(res.active != ""))
                        y = res.y[np.isfinite(res.y)]
                        y_over[c, i, j, k] = max(0.0, float(y.max()) - hi, lo - float(y.min())) if y.size else np.nan
                        bar.update(1)
    return J, active, y_over


DEFAULT_NOISE = (0.0, 0.01, 0.02, 0.05, 0.02 ** 0.5)
"""Default noise levels (standard deviations): none, three small ones and ``sqrt(0.02)``, the thesis's variance read literally."""

DEFAULT_TIGHTNESS = (0.75, 1.0, 2.5)
"""Default tightness factors: just above the robust tuning's smallest (0.7), the thesis's, and limits 2.5 times as wide."""


def constrained_comparison(tuning="fast", noise=DEFAULT_NOISE, tightness=DEFAULT_TIGHTNESS, seeds=(1, 2, 3), *,
                           controllers=None, progress=True, cache=True, cache_dir=None):
    """Run the constrained controllers of section 3.2.2 over noise level × limit tightness.

    Every grid point is one :meth:`ComparisonSetup.run` per controller and seed
    (:func:`deadtime.simulate`, 1001 samples); without noise one run stands for
    every seed. A run costs about 10 ms (PID from GPC + CSG), 20 ms (PID + ER +
    CM), 50 ms (fast GPC) and 90 ms (robust GPC, DTC-GPC) on an idle core, and
    two to three times as much on a busy one, so the default grid (5 noise
    levels × 3 tightness factors × 3 seeds, 39 runs per controller) takes about
    3 s for "fast" and 8 s for "robust" on an idle machine; a cached grid loads
    in milliseconds.

    Parameters
    ----------
    tuning : {"fast", "robust"}
        Fig. 20 (perfect model) or Fig. 21 (model error); see the module notes.
    noise : sequence of float
        Standard deviations of the white Gaussian noise on the measured output,
        each in ``[0, 1]`` (0: noise-free). The thesis's "variance of 0.02"
        is ``sqrt(0.02) = 0.141``; the reading that reproduces its ``J_PID`` is 0.02.
    tightness : sequence of float
        Factors ``s`` on every magnitude and rate limit (``u`` and ``du``; the
        output limits are kept), each in ``[min_tightness(), 10]``: below, ``s
        u_max`` cannot hold the load (1/3 × 1.05 for "fast", 2/3 × 1.05 for
        "robust"). 1 is the thesis; smaller is tighter.
    seeds : sequence of int
        Noise seeds (``numpy.random.default_rng(seed)``), integers ``>= 0``.
    controllers : sequence of str, optional
        A subset of :data:`CONTROLLERS` ``[tuning]`` (default: all of them).
    progress : bool
        Show a progress bar (tqdm, on stderr) while computing.
    cache : bool
        Read the result from the cache if it is there, save it after computing.
    cache_dir : str or path-like, optional
        Where the cache lives; default :func:`deadtime.maps.default_cache_dir`.

    Returns
    -------
    ConstrainedComparison

    Raises
    ------
    ValueError, TypeError
        For an unknown tuning or controller, or a grid value out of range.

    Examples
    --------
    >>> from deadtime import comparison
    >>> c = comparison.constrained_comparison("fast", noise=[0.0, 0.02], tightness=[1.0], seeds=[1],
    ...                                       controllers=["PID+ER+CM", "PID from GPC+CSG"], cache=False,
    ...                                       progress=False)
    >>> print(c.mean("J").round(2).tolist())
    [[[8.62], [14.56]], [[22.8], [24.22]]]
    >>> comparison.constrained_comparison("fast", noise=[-0.1])
    Traceback (most recent call last):
        ...
    ValueError: noise[0] must be a finite number in [0, 1], got -0.1
    """
    setup = comparison_setup(tuning)
    if controllers is None:
        names = setup.controllers
    else:
        if isinstance(controllers, str):
            controllers = [controllers]
        names = tuple(controllers)
        bad = [n for n in names if n not in setup.controllers]
        if bad or not names or len(set(names)) != len(names):
            raise ValueError(f"controllers must be distinct names among {setup.controllers} for the {tuning!r} "
                             f"tuning, got {list(names)}")
    noise = _axis("noise", noise, 0.0, _MAX_NOISE)
    tightness = _axis("tightness", tightness, round(setup.min_tightness(), 12), _MAX_TIGHTNESS)
    seeds = _seeds(seeds)
    settings = {"tuning": tuning, "controllers": list(names), "noise": noise.tolist(), "tightness": tightness.tolist(),
                "seeds": seeds.tolist(), "noise_is": "standard deviation", "J_scale": "per_sample",
                "version": library_version(), "source": source_digest(_SOURCES), "format": _FORMAT}
    digest, path = cache_file(f"comparison-{tuning}", settings, cache_dir)
    settings["key"] = digest
    if cache:
        hit = load_cached(path, digest)
        if hit is not None and {"J", "active", "y_over"} <= set(hit[1]):
            stored, arrays = hit
            return ConstrainedComparison(tuning, names, noise, tightness, seeds, settings=stored,
                                         **{k: arrays[k] for k in ("J", "active", "y_over")})
    J, active, y_over = _compute(setup, names, noise, tightness, seeds, bool(progress))
    out = ConstrainedComparison(tuning, names, noise, tightness, seeds, J, active, y_over, settings)
    if cache:
        save_cached(path, settings, {"J": J, "active": active, "y_over": y_over})
    return out
