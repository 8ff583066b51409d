"""Sampled-data closed-loop simulation with an exact plant between samples.

The real plant is continuous and is driven through a zero-order hold; its
state is propagated exactly over each sampling period (matrix exponentials,
fractional dead times included, see :func:`deadtime.zoh_state_space`). The
controller only ever sees the sampled, possibly noisy, output. Because the
plant is given separately from whatever model the controller was tuned on,
modelling errors are simulated simply by passing a different plant.

Signal flow at sample ``k`` (time ``t_k = k*Ts``)::

    y(k)      = plant output at t_k          (exact)
    y_meas(k) = y(k) + n(k)                  (white noise of variance noise_var)
    u(k)      = controller.compute(r(k), y_meas(k))
    u_a(k)    = actuator(u(k))               (Limits.u and Limits.du)
    controller.update(u_a(k))
    active(k) = the limit that set u_a(k)    ("u_max", "du_min", "y_max", ... or "")
    plant input on [t_k, t_k+1) = u_a(k) + q(k)   (q: load disturbance)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numbers
import warnings

import numpy as np

from .discretize import zoh_state_space
from .indices import performance_index
from .limits import Limits
from .plants import as_delayed_tf
from .signals import as_signal_array
from .validation import ParameterTypeError, check_nonnegative, check_positive, check_sampling_period

__all__ = ["SimResult", "SimulationDiverged", "simulate", "shade_active", "time_axes", "plot_run", "plot_runs",
           "label_time_axes"]

_DIVERGED = 1e6      # |y| above this many times the run's scale: the loop diverged
_STOP = 1e12         # ... and above this many times, the simulation stops (the rest is NaN)
_LEFT = 10.0         # the divergence "began" when |y| last rose above this many times the scale


class SimulationDiverged(RuntimeWarning):
    """Warning: the closed loop of :func:`simulate` diverged (see ``SimResult.diverged_at``).

    Parameters
    ----------
    *args : object
        As for any warning: the message, which says when the divergence began.
    **kwargs
        None are accepted (the constructor is the built-in warning's).

    Examples
    --------
    >>> import warnings, deadtime as dt
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     res = dt.simulate("2/(s+1)*exp(-s)", dt.LinearController(([3.0], [1.0]), Ts=0.1), 200.0)
    >>> caught[0].category.__name__, res.diverged_at is not None
    ('SimulationDiverged', True)
    """


@dataclass
class SimResult:
    """Closed-loop trajectories, one value per sample.

    ``t``, ``r``, ``y`` (true plant output), ``y_meas`` (what the controller
    saw), ``u`` (what the controller sent), ``u_applied`` (after the
    actuator), ``q`` (load disturbance).

    ``u_unconstrained`` is what the controller's law wanted before the limits
    it enforces itself (a GPC's unconstrained move, a PID's output before
    constraint mapping); it equals ``u`` for controllers that enforce none.
    ``active`` names, per sample, the limit that set ``u_applied``: the
    actuator's ("u_min", "u_max", "du_min", "du_max") when it changed ``u``,
    otherwise the one the controller reports (its ``active_limit``, which
    can also be "y_min"/"y_max", or "u_next" when a control signal governor
    moved ``u(k)`` because of a limit on the next move), or "" when none did. ``saturated`` is True
    where the actuator changed the control; ``constrained`` where any limit
    was active.

    :func:`simulate` builds it; the parameters are its fields.

    Parameters
    ----------
    t : ndarray
        Sampling instants ``0, Ts, 2 Ts, ...`` (seconds).
    r : ndarray
        Reference at each sample.
    y : ndarray
        True plant output at each sample.
    y_meas : ndarray
        Measured output (``y`` plus measurement noise), what the controller saw.
    u : ndarray
        Control the controller sent.
    u_applied : ndarray
        Control after the actuator's limits, what the plant received.
    q : ndarray
        Load disturbance added at the plant input.
    Ts : float
        Sampling period (seconds).
    limits : Limits, optional
        The limits of the loop (default: none).
    u_unconstrained : ndarray, optional
        Control the law wanted before the limits it enforces itself
        (default: a copy of ``u``).
    active : ndarray of str, optional
        Per sample, the name of the limit that set ``u_applied``, or ""
        (default: "u" where the actuator changed ``u``).
    diverged_at : float or None, optional
        None for a loop that did not diverge. Otherwise the time (s) from which
        ``|y|`` grew without coming back: :func:`simulate` flags a run whose
        output exceeds a million times its scale (the largest of 1, ``|r|``
        and ``|q|`` times the plant's static gain), warns
        (:class:`SimulationDiverged`), and stops it once ``|y|`` passes
        ``1e12`` times that scale, leaving NaN in the remaining samples.

    Examples
    --------
    >>> import deadtime as dt
    >>> res = dt.simulate(dt.fopdt(1.0, 1.0, 0.5), dt.LinearController(([0.5, -0.4], [1, -1]), Ts=0.1), 5.0,
    ...                   limits=dt.Limits(u=(0.0, 0.8)))
    >>> res
    SimResult(51 samples, Ts=0.1, t_end=5, y(end)=0.7904, u(end)=0.8, a limit active 92 % of samples)
    >>> str(res.active[-1]), round(res.active_fraction()["u_max"], 3)
    ('u_max', 0.922)
    """

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    y_meas: np.ndarray
    u: np.ndarray
    u_applied: np.ndarray
    q: np.ndarray
    Ts: float
    limits: Limits = field(default_factory=Limits)
    u_unconstrained: np.ndarray | None = None
    active: np.ndarray | None = None
    diverged_at: float | None = None

    def __post_init__(self):
        if self.u_unconstrained is None:
            self.u_unconstrained = self.u.copy()
        if self.active is None:
            self.active = np.where(self.saturated, "u", "").astype("<U6")

    def __repr__(self):
        act = 100.0 * np.mean(self.constrained)
        div = "" if self.diverged_at is None else f", DIVERGED from t = {self.diverged_at:g}"
        return (f"SimResult({self.t.size} samples, Ts={self.Ts:g}, t_end={self.t[-1]:g}, "
                f"y(end)={self.y[-1]:.4g}, u(end)={self.u_applied[-1]:.4g}, a limit active {act:.0f} % of samples"
                f"{div})")

    @property
    def saturated(self):
        """True where the actuator changed the control the controller sent."""
        return np.abs(self.u - self.u_applied) > 1e-12 * np.maximum(1.0, np.abs(self.u))

    @property
    def constrained(self):
        """True where a limit (the actuator's or one the controller enforces) set the applied control."""
        return self.active != ""

    def active_fraction(self):
        """Share of the samples at which each limit was active, as a dict (only the limits that were)."""
        names, counts = np.unique(self.active[self.constrained], return_counts=True)
        return {str(n): float(c) / self.t.size for n, c in zip(names, counts)}

    def performance_index(self, t_r, t_p, L, per_sample=False):
        """IAE-based index J of eq. (2.75); see :func:`deadtime.performance_index`.

        Parameters
        ----------
        t_r : float
            Time of the reference step (seconds).
        t_p : float
            Time of the load step (seconds).
        L : float
            Dead time of the process (seconds): the integrals start at
            ``t_r + L`` and ``t_p + 2L``.
        per_sample : bool
            Divide by the sampling period (half the sum of ``|r - y|`` over
            the samples instead of the integral).

        Returns
        -------
        float
        """
        return performance_index(self, t_r=t_r, t_p=t_p, L=L, per_sample=per_sample)

    def plot(self, axes=None, label=None, show_limits=True, shade=False):
        """Output (top) and control (bottom) against time; returns the two axes.

        The control the law wanted is drawn dotted where it differs from the
        applied one (see :func:`plot_run`).

        Parameters
        ----------
        axes : pair of matplotlib axes, optional
            Where to draw (default: new ones from :func:`time_axes`).
        label : str, optional
            Legend label of this run.
        show_limits : bool
            Draw the magnitude and output limits as dash-dotted lines.
        shade : bool
            Shade the samples at which a limit was active on the control
            axis (:func:`shade_active`).

        Returns
        -------
        array of two axes
        """
        axes = plot_run(self, label=label or "y", axes=axes, wanted=True)
        if shade:
            shade_active(axes[1], self)
        label_time_axes(axes, limits=self.limits if show_limits else None)
        return axes


def time_axes(title=None, *, increments=False, cols=1, figsize=None, sharex=True, sharey=False):
    """A new figure with the output axis on top and the control axis below, sharing the time axis.

    The layout of every closed-loop figure of the course (height ratio 3:2).

    Parameters
    ----------
    title : str, optional
        Title of the figure (over the output axis; a figure title with
        several columns).
    increments : bool
        Add a third axis for the increments ``du`` (GPC's rate limits).
    cols : int
        Columns of such pairs, side by side.
    figsize : (float, float), optional
        Size in inches (default 8 x 4.5, or 8 x 6 with increments).
    sharex : bool or {"col", "row", "all", "none"}
        How the axes share the time axis (:func:`matplotlib.pyplot.subplots`);
        ``"col"`` lets side-by-side columns show different time windows.
    sharey : bool or {"col", "row", "all", "none"}
        How the axes share their y axes; ``"row"`` gives the columns the same
        output and control scales.

    Returns
    -------
    ndarray of axes
        Shape ``(rows,)`` for one column, ``(rows, cols)`` otherwise.

    Examples
    --------
    >>> axes = time_axes("a title")
    >>> len(axes)
    2
    >>> time_axes(cols=2, increments=True, sharex="col").shape
    (3, 2)
    """
    import matplotlib.pyplot as plt

    rows = 3 if increments else 2
    if figsize is None:
        figsize = (8, 6 if increments else 4.5)
    fig, axes = plt.subplots(rows, cols, sharex=sharex, sharey=sharey, figsize=figsize,
                             height_ratios=(3, 2, 2)[:rows], squeeze=False)
    if title:
        if cols == 1:
            axes[0, 0].set_title(title)
        else:
            fig.suptitle(title, fontsize="medium")
    return axes[:, 0] if cols == 1 else axes


def plot_run(res, label=None, axes=None, *, wanted=False, reference=True, **style):
    """Draw one :class:`SimResult`: output on ``axes[0]``, applied control on ``axes[1]`` (steps).

    Parameters
    ----------
    res : SimResult
        The run.
    label : str, optional
        Legend label (the same on every axis).
    axes : sequence of axes, optional
        Output and control axes, and optionally a third one for the
        increments ``du``; default: new ones from :func:`time_axes`.
    wanted : bool
        Also draw, dotted, the control the law wanted
        (``res.u_unconstrained``) where it differs from the applied one.
    reference : bool
        Draw the reference (dashed, grey) if the output axis is still empty.
    **style
        Line properties for matplotlib (``color``, ``ls``, ``lw``, ...).

    Returns
    -------
    the axes

    Examples
    --------
    >>> import deadtime as dt
    >>> res = dt.simulate(dt.fopdt(1, 1, 0.5), dt.LinearController(([0.5, -0.4], [1, -1]), Ts=0.1), 5.0)
    >>> axes = plot_run(res, "PI")
    >>> [line.get_label() for line in axes[0].lines]
    ['reference r', 'PI']
    """
    if axes is None:
        axes = time_axes()
    ax_y, ax_u = axes[0], axes[1]
    if reference and not ax_y.lines:
        ax_y.step(res.t, res.r, where="post", color="0.5", ls="--", lw=1, label="reference r")
    (line,) = ax_y.plot(res.t, res.y, label=label, **style)
    style = dict(style, color=line.get_color())
    ax_u.step(res.t, res.u_applied, where="post", label=label, **style)
    u_w = res.u_unconstrained
    if wanted and np.any(np.abs(u_w - res.u_applied) > 1e-12 * np.maximum(1.0, np.abs(u_w))):
        ax_u.step(res.t, u_w, where="post", color=style["color"], ls=":", lw=1,
                  label=f"{label}, wanted" if label else "wanted")
    if len(axes) > 2:
        axes[2].step(res.t[1:], np.diff(res.u_applied), where="post", label=label, **style)
    return axes


def plot_runs(runs, axes=None, *, title=None, wanted=False, shade=None, limits=None,
              labels=("output y", "control u", "increment du"), fontsize="small", xlabel="time (s)",
              legend=True, **style):
    """Several :class:`SimResult` on shared output and control axes, labelled and with a legend.

    Parameters
    ----------
    runs : dict of label -> SimResult, or sequence of SimResult
        The runs, in drawing order.
    axes : sequence of axes, optional
        Where to draw (default: new ones from :func:`time_axes`; pass three
        axes to draw the increments too).
    title : str, optional
        Title of a new figure.
    wanted : bool
        Draw the control each law wanted, dotted, where it was limited.
    shade : label or SimResult, optional
        Shade, on the control axis, where a limit was active in that run
        (:func:`shade_active`).
    limits : Limits, optional
        Draw these magnitude and output limits (dash-dotted), and the rate
        limits on an increment axis.
    labels : sequence of str
        Axis labels, top to bottom.
    fontsize : str
        Legend font size.
    xlabel : str
        Label of the time axis.
    legend : bool or sequence of bool
        Legends on every axis, on none, or one flag per axis, top to bottom
        (see :func:`label_time_axes`).
    **style
        Line properties applied to every run.

    Returns
    -------
    the axes

    Examples
    --------
    >>> import deadtime as dt
    >>> P = dt.fopdt(1.0, 1.0, 0.5)
    >>> runs = {f"Kc = {k}": dt.simulate(P, dt.LinearController(([k, -0.8 * k], [1, -1]), Ts=0.1), 5.0)
    ...         for k in (0.5, 1.0)}
    >>> axes = plot_runs(runs, title="two PI gains")
    >>> axes[1].get_ylabel()
    'control u'
    >>> axes = plot_runs(runs, legend=(True, False), xlabel="time (min)")
    >>> axes[1].get_legend() is None, axes[1].get_xlabel()
    (True, 'time (min)')
    """
    if isinstance(runs, SimResult):
        runs = [runs]
    items = list(runs.items()) if isinstance(runs, dict) else [(None, r) for r in runs]
    if axes is None:
        axes = time_axes(title)
    for label, res in items:
        plot_run(res, label, axes, wanted=wanted, **style)
    if shade is not None:
        shade_active(axes[1], runs[shade] if not isinstance(shade, SimResult) else shade)
    label_time_axes(axes, labels=labels, limits=limits, fontsize=fontsize, xlabel=xlabel, legend=legend)
    return axes


_SHADE = {"u": ("tab:red", "u limit active"), "du": ("tab:orange", "du limit active"),
          "y": ("tab:purple", "y limit active"), "next": ("tab:green", "governor acting for u(k+1)")}


def _kind(code):
    return "next" if code == "u_next" else code.split("_")[0]


def shade_active(ax, res, alpha=0.15):
    """Shade, on ``ax``, the samples of a :class:`SimResult` at which a limit was active.

    Magnitude limits in red, rate limits in orange, output limits (enforced
    by the controller) in purple, and in green the samples where a control
    signal governor changed ``u(k)`` for the sake of the next move
    (``"u_next"``); one legend entry per kind that occurs.

    Parameters
    ----------
    ax : matplotlib axes
        Where to shade (usually the control axis).
    res : SimResult
        The run; its ``active`` codes decide what is shaded.
    alpha : float
        Opacity of the shading.

    Returns
    -------
    the axes

    Examples
    --------
    >>> import deadtime as dt
    >>> res = dt.simulate(dt.fopdt(1, 1, 0.5), dt.LinearController(([0.5, -0.4], [1, -1]), Ts=0.1), 5.0,
    ...                   limits=dt.Limits(u=(0.0, 0.8)))
    >>> ax = shade_active(plot_run(res)[1], res)
    >>> [p.get_label() for p in ax.patches if not p.get_label().startswith("_")]
    ['u limit active']
    """
    kinds = np.array([_kind(a) for a in res.active])
    t, Ts = res.t, res.Ts
    for kind, (color, label) in _SHADE.items():
        on = kinds == kind
        if not on.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        first = True
        for a, b in zip(edges[::2], edges[1::2]):
            ax.axvspan(t[a], t[b - 1] + Ts, color=color, alpha=alpha, lw=0, label=label if first else None)
            first = False
    return ax


def label_time_axes(axes, labels=("output", "control", "increment"), *, limits=None, fontsize="small",
                    xlabel="time (s)", legend=True):
    """Labels, grid and legends of a column of time axes (output, control and optionally increment).

    Parameters
    ----------
    axes : sequence of axes
        Top to bottom; the last one gets the time label.
    labels : sequence of str
        Their y labels.
    limits : Limits, optional
        Draw its magnitude limits on the control axis, its output limits
        on the output axis and, if there is a third axis, its rate limits
        on that increment axis (dash-dotted red lines).
    fontsize : str
        Legend font size.
    xlabel : str
        Label of the time axis (e.g. ``"time (min)"``).
    legend : bool or sequence of bool
        ``True``: a legend on every axis that has labelled artists;
        ``False``: none; or one flag per axis, top to bottom (e.g.
        ``(True, False)`` for a legend on the output axis only).

    Examples
    --------
    >>> import deadtime as dt
    >>> res = dt.simulate(dt.fopdt(1, 1, 0.5), dt.LinearController(([0.5, -0.4], [1, -1]), Ts=0.1), 5.0)
    >>> axes = plot_run(res, "PI")
    >>> label_time_axes(axes, labels=("output y", "control u"), limits=dt.Limits(u=(0.0, 1.0)),
    ...                 legend=(True, False))
    >>> axes[0].get_ylabel(), axes[1].get_xlabel(), axes[1].get_legend() is None
    ('output y', 'time (s)', True)
    >>> len(axes[1].lines)        # the applied control and the two magnitude limits
    3
    """
    if limits is not None:
        pairs = [(axes[1], limits.u), (axes[0], limits.y)]
        if len(axes) > 2:
            pairs.append((axes[2], limits.du))
        for ax, pair in pairs:
            for v in (pair or ()):
                if np.isfinite(v):
                    ax.axhline(v, color="tab:red", lw=0.8, ls="-.")
    flags = [bool(legend)] * len(axes) if isinstance(legend, bool) else list(legend)
    for ax, lab, flag in zip(axes, labels, flags + [False] * (len(axes) - len(flags))):
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
        if flag and ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=fontsize)
    axes[-1].set_xlabel(xlabel)


def _n_samples(t_end, Ts):
    t_end = check_positive("t_end (seconds)", t_end)
    n = int(np.floor(t_end / Ts + 1e-9)) + 1
    if n > 5_000_000:
        raise ValueError(f"t_end/Ts gives {n} samples; at most 5,000,000 are allowed")
    return n


def simulate(plant, controller, t_end, r=1.0, q=None, noise_var=0.0, seed=None, limits=None, Ts=None, q_meas=None):
    """Simulate a sampled closed loop with an exact continuous plant.

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str
        The real process (it may differ from the controller's model).
    controller : object following :class:`deadtime.Controller`
        Its ``Ts`` is the sampling period (``Ts=`` may repeat it).
    t_end : float
        Final time (seconds); samples are taken at ``0, Ts, ..., t_end``.
    r, q : number, Signal, callable or array, optional
        Reference and load disturbance (added to the control at the plant
        input). Default: a unit reference step at t = 0, no disturbance.
    noise_var : float, optional
        Variance of white Gaussian measurement noise added to ``y``.
    seed : int or numpy Generator, optional
        Seed of the noise generator (set it for repeatable results).
    limits : Limits, optional
        Actuator magnitude (``u``) and rate (``du``) limits; ``y`` limits are
        only recorded. Default: the controller's own ``limits`` (the limits it
        was told about are those of the actuator), or none.
    Ts : float, optional
        Sampling period (seconds); needed only if the controller has no
        ``Ts`` attribute, and otherwise it must equal the controller's.
    q_meas : number, Signal, callable or array, optional
        The disturbance as a controller with feedforward measures it
        (``controller.measures_disturbance`` true): it is given to
        ``controller.set_disturbance`` before each ``compute``. Default ``q``
        itself (a perfect measurement); other controllers ignore it.

    Returns
    -------
    SimResult

    Examples
    --------
    A PI loop on ``e^{-0.5s}/(s+1)`` with a reference step at 1 s and a load
    step at 10 s:

    >>> import deadtime as dt
    >>> pi = dt.LinearController(([0.5, -0.4], [1, -1]), Ts=0.1)
    >>> res = dt.simulate(dt.fopdt(1.0, 1.0, 0.5), pi, 20.0, r=dt.step(1.0, at=1.0), q=dt.step(-0.2, at=10.0))
    >>> res.t.size, bool(abs(res.r[-1] - res.y[-1]) < 0.01)      # the integrator removes the load's offset
    (201, True)
    """
    P = as_delayed_tf(plant)
    for name in ("compute", "update"):
        if not callable(getattr(controller, name, None)):
            raise ParameterTypeError(f"controller has no {name}() method; see deadtime.Controller for the protocol")
    ctrl_ts = getattr(controller, "Ts", None)
    if Ts is None:
        if ctrl_ts is None:
            raise ValueError("the controller has no Ts attribute; pass Ts=")
        Ts = ctrl_ts
    Ts = check_sampling_period(Ts)
    if ctrl_ts is not None and abs(float(ctrl_ts) - Ts) > 1e-9 * Ts:
        raise ValueError(f"Ts={Ts} differs from the controller's Ts={ctrl_ts}")
    n = _n_samples(t_end, Ts)
    noise_var = check_nonnegative("noise_var", noise_var)
    if limits is None:
        limits = getattr(controller, "limits", None)
        if not isinstance(limits, Limits):
            limits = Limits()
    else:
        limits = Limits.coerce(limits)

    t = np.arange(n) * Ts
    r_arr = as_signal_array(r, t, "r")
    q_arr = as_signal_array(q, t, "q")
    measures = bool(getattr(controller, "measures_disturbance", False))
    if measures:
        if not callable(getattr(controller, "set_disturbance", None)):
            raise ParameterTypeError("controller says it measures the disturbance but has no set_disturbance()")
        qm_list = (q_arr if q_meas is None else as_signal_array(q_meas, t, "q_meas")).tolist()
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    noise = rng.normal(0.0, np.sqrt(noise_var), n) if noise_var > 0 else np.zeros(n)

    Phi, G0, G1, C, D, m, theta = zoh_state_space(P, Ts)
    if D != 0.0 and m == 0 and theta == 0.0:
        raise ValueError("the plant has direct feedthrough and no dead time: the loop would be algebraic")
    nx = Phi.shape[0]
    # Plain-Python state update: faster than numpy for the few states of process models.
    Phi_l = Phi.tolist()
    g0 = G0.ravel().tolist()
    g1 = G1.ravel().tolist()
    c = C.ravel().tolist()
    x = [0.0] * nx
    frac = theta > 0.0

    u_lo, u_hi = limits.u if limits.u is not None else (-np.inf, np.inf)
    du_lo, du_hi = limits.du if limits.du is not None else (-np.inf, np.inf)
    has_du = limits.du is not None

    y = np.empty(n)
    u_w = np.empty(n)
    u_a = np.empty(n)
    u_unc = np.empty(n)
    active = [""] * n
    reports = hasattr(controller, "active_limit")
    wants = hasattr(controller, "u_unconstrained")
    w = np.zeros(n)  # plant input u_a + q, per sample
    if hasattr(controller, "reset"):
        controller.reset()
    compute, update = controller.compute, controller.update
    u_prev = 0.0
    r_list, q_list, noise_list = r_arr.tolist(), q_arr.tolist(), noise.tolist()
    scale = _run_scale(P, r_arr, q_arr)
    stop_at = _STOP * scale
    stopped = None
    for k in range(n):
        v = w[k - m] if k - m >= 0 else 0.0           # input switching in at t_k + theta
        v_old = w[k - m - 1] if k - m - 1 >= 0 else 0.0  # input held over [t_k, t_k + theta)
        yk = D * (v_old if frac else v)
        for i in range(nx):
            yk += c[i] * x[i]
        y[k] = yk
        if not abs(yk) <= stop_at:                    # also NaN: nothing more to learn from this run
            stopped = k
            break
        if measures:                                  # feedforward: the measured load of this sample first
            controller.set_disturbance(qm_list[k])
        uk = compute(r_list[k], yk + noise_list[k])
        if type(uk) is not float:
            uk = _as_control(uk, k)
        if not np.isfinite(uk):
            raise ValueError(f"controller.compute returned {uk} at sample {k} (t = {t[k]:g})")
        ua, code = uk, ""
        if has_du:
            if ua > u_prev + du_hi:
                ua, code = u_prev + du_hi, "du_max"
            elif ua < u_prev + du_lo:
                ua, code = u_prev + du_lo, "du_min"
        if ua > u_hi:
            ua, code = u_hi, "u_max"
        elif ua < u_lo:
            ua, code = u_lo, "u_min"
        if not code and reports:
            code = controller.active_limit
        active[k] = code
        u_unc[k] = controller.u_unconstrained if wants else uk
        update(ua)
        u_w[k] = uk
        u_a[k] = ua
        u_prev = ua
        w[k] = ua + q_list[k]
        # Inputs over [t_k, t_k+1): v_old until t_k + theta, then v (re-read: with m = 0 it is w[k]).
        if nx:
            v = w[k - m] if k - m >= 0 else 0.0
            x = [sum(Phi_l[i][j] * x[j] for j in range(nx)) + g0[i] * v + g1[i] * v_old for i in range(nx)]
    if stopped is not None:
        y[stopped:] = np.nan
        u_w[stopped:] = u_a[stopped:] = u_unc[stopped:] = np.nan
    diverged_at = _divergence_start(t, y, scale, stopped)
    if diverged_at is not None:
        end = "the run was stopped there and the rest is NaN" if stopped is not None else "the run went on"
        where = t[stopped] if stopped is not None else t[int(np.nanargmax(np.abs(y)))]
        warnings.warn(
            f"simulate: the closed loop diverged: |y| rose above {_LEFT:g} x the run's scale ({scale:.3g}) at "
            f"t = {diverged_at:g} s and kept growing (past {_DIVERGED:g} x the scale; largest near t = {where:g} s, "
            f"{end}). The loop is unstable for this plant: check the tuning, the model error or the limits",
            SimulationDiverged, stacklevel=2)
    return SimResult(t=t, r=r_arr, y=y, y_meas=y + noise, u=u_w, u_applied=u_a, q=q_arr, Ts=Ts, limits=limits,
                     u_unconstrained=u_unc, active=np.array(active, dtype="<U6"), diverged_at=diverged_at)


def _run_scale(P, r, q):
    """The size a healthy run's output stays within a few times of: references, loads through the static gain."""
    K = abs(P.dcgain())
    K = K if np.isfinite(K) else 1.0
    return max(1.0, float(np.max(np.abs(r))), float(np.max(np.abs(q))) * max(1.0, K))


def _divergence_start(t, y, scale, stopped):
    """The time from which |y| grew without coming back (None if the loop did not diverge)."""
    mag = np.abs(y[:stopped]) if stopped is not None else np.abs(y)
    over = np.flatnonzero(mag > _DIVERGED * scale)
    if stopped is None and over.size == 0:
        return None
    k_end = int(over[0]) if over.size else len(mag) - 1
    below = np.flatnonzero(mag[: k_end + 1] <= _LEFT * scale)
    return float(t[below[-1] + 1]) if below.size else float(t[0])


def _as_control(uk, k):
    """The control a controller returned, as a float; strings, bools and arrays of several values are refused."""
    if isinstance(uk, numbers.Real) and not isinstance(uk, bool):
        return float(uk)
    if isinstance(uk, np.ndarray) and uk.size == 1 and uk.dtype.kind in "fiu":
        return float(uk.reshape(()))
    raise ParameterTypeError(
        f"controller.compute returned {type(uk).__name__} {uk!r} at sample {k}; expected a real number")
