"""Interactive figures for the lessons (ipywidgets), each with a static twin.

Every explorer here comes as a pair: a plotting function that draws one
state on given axes (used for the static figure of the HTML book, where no
kernel runs), and a ``*_explorer`` that wires the same function to sliders.
This module sits on top of the package: nothing else in ``deadtime``
imports it.
"""

from __future__ import annotations

import math

import numpy as np

from .controller import LinearController
from .csg import CSG
from .discretize import c2d
from .fsp import fsp_tuning
from .gpc import GPC
from .indices import loop_response, margins
from .limits import Limits
from .mapping import ConstraintMapping
from .pid import pid_from_fsp
from .plants import DelayedTF, as_delayed_tf, fopdt, ipdt, ufopdt
from .signals import step
from .simulate import label_time_axes, shade_active, simulate

__all__ = ["dead_time_figure", "dead_time_explorer", "sampling_figure", "sampling_explorer",
           "fsp_figure", "fsp_explorer", "pid_fsp_figure", "pid_fsp_explorer", "gpc_figure", "gpc_explorer",
           "antiwindup_figure", "antiwindup_explorer", "mapping_figure", "mapping_explorer",
           "csg_figure", "csg_explorer", "grid_explorer", "margins_readout", "advice_maps", "recommend_grid",
           "recommend_explorer"]


def _pi(Kc, Ti):
    import control

    return control.tf([Kc * Ti, Kc], [Ti, 0.0])


def dead_time_figure(L=0.5, Kc=1.0, Ti=1.0, K=1.0, tau=1.0, Ts=0.05, t_end=20.0, axes=None):
    """Draw PI control of ``K e^{-Ls}/(tau s + 1)``: closed-loop step response and Nyquist plot of the loop.

    The first experiment of the course. The dead time multiplies the loop by
    ``e^{-jwL}``, which keeps every magnitude and turns each point of the
    Nyquist curve clockwise by ``w L`` rad: the curve is pulled towards -1 and
    the phase margin shrinks by ``wc L``. The delay margin ``DM = PM/wc``
    (eq. 2.77) is the extra dead time that would use the phase margin up.

    The right panel draws the loop with and without the dead time, the unit
    circle, -1 and the point of the gain crossover; its title reports PM, DM
    and Ms (:func:`deadtime.margins`, on the continuous loop). The left panel
    simulates a unit reference step at 1 s, with the PI discretized by
    Tustin's method at ``Ts``; the output is clipped for display and the title
    says when the loop is unstable.

    Parameters
    ----------
    L : float, optional
        Dead time of the plant in seconds, ``>= 0`` (default 0.5).
    Kc : float, optional
        Proportional gain of the PI ``Kc (1 + 1/(Ti s))`` (default 1).
    Ti : float, optional
        Integral time of the PI in seconds, ``> 0`` (default 1). With
        ``Ti = tau`` the PI's zero cancels the plant's pole and the loop is
        ``(K Kc / tau) e^{-Ls}/s``.
    K : float, optional
        Static gain of the plant, non-zero (default 1).
    tau : float, optional
        Time constant of the plant in seconds, ``> 0`` (default 1).
    Ts : float, optional
        Sampling period of the simulated controller in seconds, ``> 0``
        (default 0.05).
    t_end : float, optional
        Length of the simulation in seconds (default 20).
    axes : pair of matplotlib.axes.Axes, optional
        Axes for the step response and for the Nyquist plot; a new 1 x 2
        figure by default.

    Returns
    -------
    axes : pair of matplotlib.axes.Axes
        The step-response and Nyquist axes.
    m : Margins
        Margins of the continuous loop.

    Examples
    --------
    With the defaults the PI cancels the pole and the loop is
    ``e^{-0.5s}/s``: it crosses over at 1 rad/s with
    ``PM = 90 deg - 0.5 rad``, so ``DM = pi/2 - 0.5 = 1.0708`` s.

    >>> import matplotlib.pyplot as plt
    >>> axes, m = dead_time_figure(t_end=10.0)
    >>> print(f"wc = {m.wc:.3f} rad/s, PM = {m.PM:.2f} deg, DM = {m.DM:.4f} s")
    wc = 1.000 rad/s, PM = 61.35 deg, DM = 1.0708 s

    At ``wc = 1`` rad/s each extra second of dead time costs 1 rad
    (57.3 deg) of phase margin; 0.7 s more leaves 21.25 deg, and
    ``DM = pi/2 - 1.2``:

    >>> axes, m = dead_time_figure(L=1.2, t_end=10.0)
    >>> print(f"PM = {m.PM:.2f} deg, DM = {m.DM:.4f} s, stable: {m.stable}")
    PM = 21.25 deg, DM = 0.3708 s, stable: True
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 4))
    ax_t, ax_n = axes
    P = fopdt(K, tau, L)
    C = _pi(Kc, Ti)
    m = margins(C, P)
    ctrl = LinearController.from_continuous(C, Ts)
    res = simulate(P, ctrl, t_end, r=step(1.0, 1.0))
    stable = m.stable is not False  # the Nyquist count of margins()
    y = np.clip(res.y, -3, 5)
    ax_t.step(res.t, res.r, where="post", color="0.5", ls="--", lw=1, label="r")
    ax_t.plot(res.t, y, label="y")
    ax_t.set_ylim(-0.5, 2.5)
    ax_t.set_xlabel("time (s)")
    ax_t.set_ylabel("output")
    ax_t.set_title("closed-loop step response" + ("" if stable else " (unstable)"))
    ax_t.grid(True, alpha=0.3)
    ax_t.legend(loc="lower right", fontsize="small")

    w = np.logspace(-2, 2, 3000)
    Lw = loop_response(C, P, w)
    Lw0 = loop_response(C, fopdt(K, tau, 0.0), w)
    th = np.linspace(0, 2 * np.pi, 400)
    ax_n.plot(np.cos(th), np.sin(th), color="0.7", lw=0.8)
    ax_n.plot(Lw0.real, Lw0.imag, color="0.6", ls=":", label="without dead time")
    ax_n.plot(Lw.real, Lw.imag, label=f"L = {L:.2f} s")
    ax_n.plot([-1], [0], "rx", ms=9)
    if np.isfinite(m.wc):
        Lc = loop_response(C, P, np.array([m.wc]))[0]
        ax_n.plot([0, Lc.real], [0, Lc.imag], color="tab:green", lw=1)
        ax_n.plot(Lc.real, Lc.imag, "o", color="tab:green")
    ax_n.set_xlim(-2.5, 1.5)
    ax_n.set_ylim(-2.5, 1.5)
    ax_n.set_aspect("equal")
    ax_n.set_xlabel("Re L(jw)")
    ax_n.set_ylabel("Im L(jw)")
    ax_n.set_title(f"PM = {m.PM:.1f} deg, DM = {m.DM:.2f} s, Ms = {m.Ms:.2f}")
    ax_n.grid(True, alpha=0.3)
    ax_n.legend(loc="lower left", fontsize="small")
    return axes, m


def dead_time_explorer(L=0.5, Kc=1.0, Ti=1.0):
    """Build the interactive :func:`dead_time_figure`: sliders over the dead time and the PI gains.

    The plant is ``e^{-Ls}/(s + 1)``. Releasing a slider redraws the step
    response and the Nyquist plot, so students can watch the Nyquist curve
    turn towards -1 as ``L`` grows and find the dead time at which the loop
    becomes unstable. Returns an ``ipywidgets`` box; display it in
    JupyterLab. In the HTML book (no kernel) show :func:`dead_time_figure`
    for the default state instead.

    Parameters
    ----------
    L : float, optional
        Initial dead time in seconds (default 0.5); the slider spans 0 to 3 s.
    Kc : float, optional
        Initial proportional gain of the PI (default 1); the slider spans 0.1
        to 5.
    Ti : float, optional
        Initial integral time of the PI in seconds (default 1); the slider
        spans 0.2 to 5 s. Initial values outside a slider's span are clipped
        to it by the slider.

    Returns
    -------
    ipywidgets.VBox
        A row of the three sliders above the output area holding the figure.

    Examples
    --------
    Outside a notebook the output area writes terminal control codes while
    it draws; the example silences them.

    >>> import contextlib, io
    >>> import matplotlib.pyplot as plt
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = dead_time_explorer(L=1.0)
    >>> type(box).__name__
    'VBox'
    >>> [(s.description, s.value) for s in box.children[0].children]
    [('L (s)', 1.0), ('Kc', 1.0), ('Ti (s)', 1.0)]
    >>> plt.close("all")
    """
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    sL = ipw.FloatSlider(value=L, min=0.0, max=3.0, step=0.05, description="L (s)", continuous_update=False)
    sK = ipw.FloatSlider(value=Kc, min=0.1, max=5.0, step=0.05, description="Kc", continuous_update=False)
    sT = ipw.FloatSlider(value=Ti, min=0.2, max=5.0, step=0.05, description="Ti (s)", continuous_update=False)

    def draw(L, Kc, Ti):
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        dead_time_figure(L=L, Kc=Kc, Ti=Ti, axes=axes)
        plt.show()

    out = ipw.interactive_output(draw, {"L": sL, "Kc": sK, "Ti": sT})
    return ipw.VBox([ipw.HBox([sL, sK, sT]), out])


def sampling_figure(L=1.05, Ts=0.3, K=1.0, tau=1.0, t_end=6.0, ax=None):
    """Draw the step response of ``K e^{-Ls}/(tau s + 1)`` and of its exact ZOH model sampled every ``Ts``.

    Sampling turns the dead time into ``d`` whole samples of delay plus a
    fraction of a sample. The fraction does not disappear: it becomes a
    second coefficient of ``B`` (an extra zero of the model). The grey curve is
    the continuous response, the dots the sampled model's; the dotted red line
    marks ``t = L``. The title shows ``L/Ts``, ``d``, the coefficients of
    ``B`` and ``a1`` of the model from :func:`deadtime.c2d`.

    Parameters
    ----------
    L : float, optional
        Dead time in seconds, ``>= 0`` (default 1.05 s = 3.5 ``Ts``).
    Ts : float, optional
        Sampling period in seconds, ``> 0`` (default 0.3).
    K : float, optional
        Static gain of the plant, non-zero (default 1).
    tau : float, optional
        Time constant of the plant in seconds, ``> 0`` (default 1).
    t_end : float, optional
        End of the plotted time axis in seconds (default 6).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure by default.

    Returns
    -------
    ax : matplotlib.axes.Axes
        The axes drawn on.
    G : DiscreteModel
        The ZOH model of the plant at ``Ts``.

    Examples
    --------
    ``L = 1`` s is 3 samples of 0.3 s and a fraction ``theta = 0.1`` s. The
    first coefficient of ``B`` is the step response ``Ts - theta`` after the
    dead time, ``1 - e^{-0.2}``; the second brings it to ``1 - e^{-0.3}`` one
    sample later:

    >>> import numpy as np
    >>> import matplotlib.pyplot as plt
    >>> ax, G = sampling_figure(L=1.0, Ts=0.3)
    >>> print(G.d, np.round(G.b, 4).tolist(), f"{G.a[1]:.4f}")
    3 [0.1813, 0.0779] -0.7408
    >>> print(f"{1 - np.exp(-0.2):.4f} {np.exp(-0.2) - np.exp(-0.3):.4f} {-np.exp(-0.3):.4f}")
    0.1813 0.0779 -0.7408

    A dead time of a whole number of samples needs a single coefficient:

    >>> ax, G = sampling_figure(L=0.9, Ts=0.3)
    >>> print(G.d, len(G.b))
    3 1
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    P = fopdt(K, tau, L)
    fine = Ts / 50.0
    n_fine = int(np.floor(t_end / fine)) + 1
    ax.plot(np.arange(n_fine) * fine, c2d(P, fine).step_response(n_fine), color="0.6", label="continuous plant")
    G = c2d(P, Ts)
    n = int(np.floor(t_end / Ts)) + 1
    t = np.arange(n) * Ts
    ax.plot(t, G.step_response(n), "o", color="tab:blue", label=f"sampled, Ts = {Ts:g} s")
    ax.axvline(L, color="tab:red", lw=0.8, ls=":")
    b = ", ".join(f"{v:.3f}" for v in G.b)
    ax.set_title(f"L = {L:g} s = {L / Ts:.2f} Ts  ->  d = {G.d}, B = [{b}], a1 = {G.a[1]:.3f}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("y for a unit step of u")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    return ax, G


def sampling_explorer(L=1.05, Ts=0.3):
    """Build the interactive :func:`sampling_figure`: sliders over the dead time and the sampling period.

    The plant is ``e^{-Ls}/(s + 1)``. Students can watch the second
    coefficient of ``B`` vanish whenever ``L`` is a whole number of samples.
    Returns an ``ipywidgets`` box; display it in JupyterLab.

    Parameters
    ----------
    L : float, optional
        Initial dead time in seconds (default 1.05); the slider spans 0 to
        3 s in steps of 0.05 s.
    Ts : float, optional
        Initial sampling period in seconds (default 0.3); the slider spans
        0.05 to 1 s.

    Returns
    -------
    ipywidgets.VBox
        A row of the two sliders above the output area holding the figure.

    Examples
    --------
    Outside a notebook the output area writes terminal control codes while
    it draws; the example silences them.

    >>> import contextlib, io
    >>> import matplotlib.pyplot as plt
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = sampling_explorer(L=1.0, Ts=0.3)
    >>> type(box).__name__
    'VBox'
    >>> [(s.description, s.value) for s in box.children[0].children]
    [('L (s)', 1.0), ('Ts (s)', 0.3)]
    >>> plt.close("all")
    """
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    sL = ipw.FloatSlider(value=L, min=0.0, max=3.0, step=0.05, description="L (s)", continuous_update=False)
    sT = ipw.FloatSlider(value=Ts, min=0.05, max=1.0, step=0.05, description="Ts (s)", continuous_update=False)

    def draw(L, Ts):
        sampling_figure(L=L, Ts=Ts)
        plt.show()

    out = ipw.interactive_output(draw, {"L": sL, "Ts": sT})
    return ipw.VBox([ipw.HBox([sL, sT]), out])


# ------------------------------------------------------------ FSP and PID

_EXAMPLE_PLANTS = {
    "stable, lag dominant": fopdt(1.0, 1.0, 0.2),
    "stable, delay dominant": fopdt(1.0, 1.0, 5.0),
    "integrating": ipdt(1.0, 1.0),
    "unstable": ufopdt(1.0, 1.0, 1.0),
}


def _sim_window(L, T0):
    """Reference at t = 1, a load step once the set-point transient is over, and the end time."""
    t_load = 1.0 + L + 8.0 * T0 + 2.0 * L
    return t_load, t_load + 2.0 * L + 10.0 * T0


def fsp_figure(plant=None, T0=0.5, beta=None, delay_error=0.0, Ts=None, load=0.5, axes=None):
    """Simulate the FSP of the T0 rule (section 2.1.3) on ``plant`` with a load step; report its Ms and DM.

    The reference step of 1 comes at 1 s and the load step, at the plant
    input, once the reference response has settled (at
    ``1 + 3L + 8 T0`` s); the simulation ends ``2L + 10 T0`` s later. The
    simulated plant may have a longer or shorter dead time than the model
    (``delay_error``), to show how a fast tuning loses robustness. The upper
    axes show ``r``, ``y`` (clipped for display) and the load instant, the
    lower ones ``u``. The title reports Ms and DM of the *nominal* loop
    (:func:`deadtime.margins` on the model, without the dead-time error).

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str, optional
        First-order model with dead time, stable, integrating or unstable, as
        for :func:`deadtime.fsp_tuning`; the same plant is simulated, up to
        ``delay_error``. Default ``e^{-s}/s``, the plant of eq. 3.8 and
        Fig. 15.
    T0 : float, optional
        Closed-loop time constant of the design in seconds, ``> 0`` (default
        0.5). Smaller is faster and more fragile.
    beta : float, optional
        Numerator time constant (seconds) of the robustness filter
        ``(1 + beta s)/(1 + T0 s)`` of eqs. 2.9-2.10. None (default) uses the
        exact value, which removes the model's pole from the disturbance
        response; a number sets it by hand (refused for an unstable model).
    delay_error : float, optional
        Relative error of the simulated dead time: the plant has
        ``L (1 + delay_error)`` (0.1 = 10 % longer than the model's). Default 0.
    Ts : float, optional
        Sampling period of the controller in seconds; default ``L/50``.
    load : float, optional
        Amplitude of the load step, in the units of ``u`` (default 0.5).
    axes : pair of matplotlib.axes.Axes, optional
        Axes for the output and for the control, sharing the time axis; a new
        2 x 1 figure by default.

    Returns
    -------
    axes : pair of matplotlib.axes.Axes
        The output and control axes.
    m : Margins
        Margins of the nominal loop.

    Raises
    ------
    ValueError
        From :func:`deadtime.fsp_tuning`, e.g. a manual ``beta`` for an
        unstable model.

    Examples
    --------
    The fast tuning ``T0 = 0.5`` s of the integrating case of section 3.1.1,
    whose delay margin the thesis prints as 0.142 s:

    >>> import numpy as np
    >>> import matplotlib.pyplot as plt
    >>> axes, m = fsp_figure(T0=0.5)
    >>> print(f"Ms = {m.Ms:.2f}, DM = {m.DM:.3f} s")
    Ms = 2.97, DM = 0.142 s

    A dead time 10 % (0.1 s) longer than the model's is within that margin,
    20 % is not: the output still settles at the end of the first run and
    oscillates with a growing amplitude in the second.

    >>> for err in (0.1, 0.2):
    ...     axes, m = fsp_figure(T0=0.5, delay_error=err)
    ...     y = axes[0].get_lines()[1].get_ydata()
    ...     print(f"{err:.0%}: max |y - 1| over the last 50 samples = {np.abs(y[-50:] - 1).max():.2f}")
    10%: max |y - 1| over the last 50 samples = 0.05
    20%: max |y - 1| over the last 50 samples = 2.82
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt

    P = ipdt(1.0, 1.0) if plant is None else as_delayed_tf(plant)
    design = fsp_tuning(P, T0) if beta is None else fsp_tuning(P, T0, beta=float(beta))
    L = design.model.L
    Ts = L / 50.0 if Ts is None else Ts
    m = margins(design, P)
    real = DelayedTF(P.num, P.den, L * (1.0 + delay_error))
    t_load, t_end = _sim_window(L, T0)
    res = simulate(real, design.controller(Ts), t_end, r=step(1.0, 1.0), q=step(load, t_load))
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    ax_y, ax_u = axes
    y = np.clip(res.y, -2.0, 4.0)
    ax_y.step(res.t, res.r, where="post", color="0.5", ls="--", lw=1, label="r")
    ax_y.plot(res.t, y, label="y")
    ax_y.axvline(t_load, color="tab:red", lw=0.8, ls=":", label="load step")
    ax_u.step(res.t, res.u, where="post", color="tab:orange", label="u")
    ax_y.set_ylim(-0.5, 2.5)
    fr = "exact" if beta is None else f"{design.beta:.3g}"
    state = "" if m.stable else "  (nominal loop unstable)"
    err = f", dead-time error {delay_error:+.0%}" if delay_error else ""
    ax_y.set_title(f"FSP, T0 = {T0:.3g} s, beta = {fr}{err}: Ms = {m.Ms:.2f}, DM = {m.DM:.3f} s{state}")
    label_time_axes(axes)
    return axes, m


def fsp_explorer(plant=None, T0=0.5):
    """Build the interactive :func:`fsp_figure`: sliders over T0, the filter's beta and a dead-time error.

    The beta slider is enabled only when the "exact beta" box is unticked;
    combinations that :func:`deadtime.fsp_tuning` refuses print the reason
    instead of a figure. Returns an ``ipywidgets`` box; display it in
    JupyterLab.

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str, optional
        First-order model with dead time (default ``e^{-s}/s``, Fig. 15). Its
        dead time ``L`` scales the T0 slider, which spans ``0.05 L`` to
        ``3 L``.
    T0 : float, optional
        Initial closed-loop time constant in seconds, ``> 0`` (default 0.5);
        the beta slider starts at the exact beta for this T0.

    Returns
    -------
    ipywidgets.VBox
        Two rows of controls (T0 and dead-time error; the "exact beta" box
        and beta) above the output area holding the figure.

    Examples
    --------
    Outside a notebook the output area writes terminal control codes while
    it draws; the example silences them.

    >>> import contextlib, io
    >>> import matplotlib.pyplot as plt
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = fsp_explorer(T0=0.5)
    >>> type(box).__name__
    'VBox'
    >>> [c.description for row in box.children[:2] for c in row.children]
    ['T0 (s)', 'L error', 'exact beta', 'beta (s)']
    >>> box.children[1].children[1].disabled        # beta follows the exact rule
    True
    >>> plt.close("all")
    """
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    P = ipdt(1.0, 1.0) if plant is None else as_delayed_tf(plant)
    L = P.delay
    sT0 = ipw.FloatSlider(value=T0, min=0.05 * L, max=3.0 * L, step=0.05 * L, description="T0 (s)",
                          continuous_update=False)
    exact = ipw.Checkbox(value=True, description="exact beta")
    beta0 = fsp_tuning(P, T0).beta
    sB = ipw.FloatSlider(value=beta0, min=0.0, max=max(4.0 * beta0, 1.0), step=0.05, description="beta (s)",
                         continuous_update=False, disabled=True)
    sE = ipw.FloatSlider(value=0.0, min=-0.3, max=0.3, step=0.02, description="L error", readout_format=".0%",
                         continuous_update=False)

    def on_exact(change):
        sB.disabled = change["new"]

    exact.observe(on_exact, names="value")

    def draw(T0, use_exact, beta, err):
        try:
            fsp_figure(P, T0=T0, beta=None if use_exact else beta, delay_error=err)
            plt.show()
        except ValueError as exc:  # e.g. an unstable model with a manual beta
            print(f"not available: {exc}")

    out = ipw.interactive_output(draw, {"T0": sT0, "use_exact": exact, "beta": sB, "err": sE})
    return ipw.VBox([ipw.HBox([sT0, sE]), ipw.HBox([exact, sB]), out])


def pid_fsp_figure(plant=None, T0=None, Ts=None, axes=None):
    """Compare the PID of eqs. 2.17-2.20 with the FSP of the same T0 on ``plant``: responses, Ms, DM and J.

    Both designs aim at the same nominal closed-loop time constant ``T0``;
    the PID approximates the FSP's equivalent controller with a first-order
    Padé approximant of the dead time (section 2.1.3). The FSP uses the
    Padé-based filter for stable models (as the thesis's comparison does) and
    the exact one otherwise. Both loops get a unit reference step at 1 s and
    a load step of 0.2 (with the sign of the model's gain) once the reference
    response has settled; the legend reports Ms and DM of each nominal loop
    (:func:`deadtime.margins`) and its J (eq. 2.75 on the per-sample scale of
    the thesis's tables, ``per_sample=True``).

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str, optional
        First-order model with dead time, stable, integrating or unstable.
        Default ``e^{-0.2s}/(s + 1)``, the lag-dominant case of section 3.1.1.
    T0 : float, optional
        Closed-loop time constant of both designs in seconds, ``> 0``;
        default the plant's dead time (``T0/L = 1``).
    Ts : float, optional
        Sampling period of both controllers in seconds; default ``L/50``.
    axes : pair of matplotlib.axes.Axes, optional
        Axes for the output and for the control, sharing the time axis; a new
        2 x 1 figure by default.

    Returns
    -------
    axes : pair of matplotlib.axes.Axes
        The output and control axes.
    margins : dict
        ``{"PID": Margins, "FSP": Margins}`` of the two nominal loops.

    Examples
    --------
    The delay-dominant case of section 3.1.1 (``e^{-5s}/(s + 1)``). With a
    robust tuning both controllers tolerate about the same dead-time error
    (the thesis prints 8.94 s and 9.23 s); with a fast one the FSP's margin
    collapses (printed: 5.52 s and 1.49 s):

    >>> import matplotlib.pyplot as plt
    >>> from deadtime import fopdt
    >>> for T0 in (3.0, 1.0):
    ...     axes, ms = pid_fsp_figure(fopdt(1.0, 1.0, 5.0), T0=T0)
    ...     print(f"T0 = {T0:g} s: DM_PID = {ms['PID'].DM:.3f} s, DM_FSP = {ms['FSP'].DM:.3f} s")
    T0 = 3 s: DM_PID = 8.943 s, DM_FSP = 9.239 s
    T0 = 1 s: DM_PID = 5.527 s, DM_FSP = 1.491 s
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt

    P = fopdt(1.0, 1.0, 0.2) if plant is None else as_delayed_tf(plant)
    pid = pid_from_fsp(P, T0 if T0 is not None else P.delay)
    T0 = pid.T0
    stable = pid.model.kind == "stable"
    fsp = fsp_tuning(P, T0, beta="pade" if stable else "exact")
    L = pid.model.L
    Ts = L / 50.0 if Ts is None else Ts
    t_load, t_end = _sim_window(L, T0)
    ms = {"PID": margins(pid, P), "FSP": margins(fsp, P)}
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    ax_y, ax_u = axes
    ax_y.axhline(1.0, color="0.5", ls="--", lw=1)
    for name, ctrl in (("PID", pid.controller(Ts)), ("FSP", fsp.controller(Ts))):
        res = simulate(P, ctrl, t_end, r=step(1.0, 1.0), q=step(0.2 * np.sign(pid.model.K), t_load))
        m = ms[name]
        J = res.performance_index(t_r=1.0, t_p=t_load, L=L, per_sample=True)   # the thesis's scale, as the lessons
        label = f"{name}: Ms = {m.Ms:.2f}, DM = {m.DM:.3f} s, J = {J:.3g}"
        ax_y.plot(res.t, np.clip(res.y, -2, 4), label=label)
        ax_u.step(res.t, np.clip(res.u, -50, 50), where="post", label=name)
    ax_y.set_ylim(-0.3, 2.0)
    ax_y.set_title(f"{P}, T0 = {T0:.3g} s (T0/L = {T0 / L:.2f})")
    label_time_axes(axes)
    return axes, ms


def pid_fsp_explorer(T0_over_L=1.0, case="stable, lag dominant"):
    """Build the interactive :func:`pid_fsp_figure`: a menu of the four plants of sec. 3.1.1 and a T0/L slider.

    The plants are ``e^{-0.2s}/(s + 1)`` ("stable, lag dominant"),
    ``e^{-5s}/(s + 1)`` ("stable, delay dominant"), ``e^{-s}/s``
    ("integrating") and ``e^{-s}/(s - 1)`` ("unstable"). Sliding T0/L shows
    where the FSP's performance advantage over the PID is bought with
    robustness. Returns an ``ipywidgets`` box; display it in JupyterLab.

    Parameters
    ----------
    T0_over_L : float, optional
        Initial ratio of the closed-loop time constant to the dead time
        (default 1); the slider spans 0.3 to 3.
    case : str, optional
        Initial plant, one of the four names above (default
        "stable, lag dominant").

    Returns
    -------
    ipywidgets.VBox
        The plant menu and the slider above the output area holding the
        figure.

    Examples
    --------
    Outside a notebook the output area writes terminal control codes while
    it draws; the example silences them.

    >>> import contextlib, io
    >>> import matplotlib.pyplot as plt
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = pid_fsp_explorer(T0_over_L=0.5, case="integrating")
    >>> menu, slider = box.children[0].children
    >>> list(menu.options)
    ['stable, lag dominant', 'stable, delay dominant', 'integrating', 'unstable']
    >>> menu.value, slider.value
    ('integrating', 0.5)
    >>> plt.close("all")
    """
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    menu = ipw.Dropdown(options=list(_EXAMPLE_PLANTS), value=case, description="plant")
    sT = ipw.FloatSlider(value=T0_over_L, min=0.3, max=3.0, step=0.05, description="T0/L",
                         continuous_update=False)

    def draw(case, ratio):
        P = _EXAMPLE_PLANTS[case]
        try:
            pid_fsp_figure(P, T0=ratio * P.delay)
            plt.show()
        except ValueError as exc:
            print(f"not available: {exc}")

    out = ipw.interactive_output(draw, {"case": menu, "ratio": sT})
    return ipw.VBox([ipw.HBox([menu, sT]), out])


# ---------------------------------------------------------------------- GPC
def gpc_figure(N=9, Nu=1, lam=5.0, u_max=None, du_max=None, plant=None, Ts=0.1, noise_var=0.0, axes=None):
    """Simulate the GPC (section 2.2.5) on ``plant``, optionally with limits on u and du; report its Ms and DM.

    The default plant is ``e^{-s}/s`` of section 3.2.2 (at ``Ts = 0.1`` s its
    ZOH model is eq. 3.30), and the default tuning is that section's fast
    one. Reference step of 1 at 1 s, load step of -0.05 at
    ``1 + 15 max(L, Ts)`` s, end ``12 max(L, Ts)`` s later. With limits the
    GPC plans its moves with them (a QP) and the actuator enforces them:
    ``u in [-0.1, u_max]`` (the lower limit of section 3.2.2) and
    ``du in [-du_max, du_max]``; the limits of ``u`` are drawn on the control
    axes. The title reports Ms and DM of the unconstrained law (the limits
    make the loop nonlinear; the margins describe the linear controller).

    Parameters
    ----------
    N : int, optional
        Prediction horizon in samples after the dead time, ``>= 1``
        (default 9).
    Nu : int, optional
        Control horizon in samples, ``>= 1``; a value above ``N`` is reduced
        to ``N`` (default 1).
    lam : float, optional
        Weight ``lambda >= 0`` of the control increments in the cost
        (default 5). Larger is slower and more robust.
    u_max : float, optional
        Upper limit of ``u``, above -0.1; None (default) for no magnitude
        limit.
    du_max : float, optional
        Limit of ``|du|`` per sample, ``> 0``; None (default) for no rate
        limit.
    plant : DelayedTF, optional
        The process, also used (sampled at ``Ts``) as the GPC's model; default
        ``e^{-s}/s``.
    Ts : float, optional
        Sampling period in seconds, ``> 0`` (default 0.1).
    noise_var : float, optional
        Variance of the white Gaussian measurement noise, ``>= 0`` (default 0;
        the noise is seeded, so runs repeat).
    axes : pair of matplotlib.axes.Axes, optional
        Axes for the output and for the control, sharing the time axis; a new
        2 x 1 figure by default.

    Returns
    -------
    axes : pair of matplotlib.axes.Axes
        The output and control axes.
    m : Margins
        Margins of the unconstrained GPC's loop.

    Examples
    --------
    The two tunings of section 3.2.2: the fast one (the thesis prints
    ``Ms = 3.8`` and ``DM = 0.09`` s, see the errata page for the 0.083 s of
    the sampled loop) and the robust one (printed ``Ms = 1.9``,
    ``DM = 0.93`` s):

    >>> import matplotlib.pyplot as plt
    >>> axes, m = gpc_figure()
    >>> print(f"Ms = {m.Ms:.2f}, DM = {m.DM:.3f} s")
    Ms = 3.74, DM = 0.083 s
    >>> axes, m = gpc_figure(N=30, lam=1250.0)
    >>> print(f"Ms = {m.Ms:.2f}, DM = {m.DM:.2f} s")
    Ms = 1.90, DM = 0.93 s
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt

    P = ipdt(1.0, 1.0) if plant is None else as_delayed_tf(plant)
    lim = Limits(u=None if u_max is None else (-0.1, float(u_max)),
                 du=None if du_max is None else (-float(du_max), float(du_max)))
    model = c2d(P, Ts)
    g = GPC(model, N=int(N), Nu=int(min(Nu, N)), lam=float(lam), limits=lim)
    m = margins(GPC(model, N=int(N), Nu=int(min(Nu, N)), lam=float(lam)), P)
    L = P.delay
    t_load = 1.0 + 15.0 * max(L, Ts)
    res = simulate(P, g, t_load + 12.0 * max(L, Ts), r=step(1.0, 1.0), q=step(-0.05, t_load), limits=lim,
                   noise_var=noise_var, seed=1)
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    ax_y, ax_u = axes
    ax_y.step(res.t, res.r, where="post", color="0.5", ls="--", lw=1, label="r")
    ax_y.plot(res.t, np.clip(res.y, -2, 4), label="y")
    ax_u.step(res.t, res.u_applied, where="post", color="tab:orange", label="u")
    for v in (lim.u or ()):
        ax_u.axhline(v, color="tab:red", lw=0.8, ls="-.")
    ax_y.set_ylim(-0.3, 2.0)
    state = "" if m.stable else " (unstable)"
    ax_y.set_title(f"GPC N = {int(N)}, Nu = {int(min(Nu, N))}, lambda = {lam:g}: Ms = {m.Ms:.2f}, "
                   f"DM = {m.DM:.3f} s{state}")
    label_time_axes(axes)
    return axes, m


def gpc_explorer(N=9, Nu=1, lam=5.0):
    """Build the interactive :func:`gpc_figure`: sliders over N, Nu, lambda and the limits on u and du.

    The limits apply only when the "limits" box is ticked; the magnitude
    limit is ``u in [-0.1, u max]`` and the rate limit ``|du| <= |du| max``.
    The plant is ``e^{-s}/s`` sampled at 0.1 s. Returns an ``ipywidgets``
    box; display it in JupyterLab.

    Parameters
    ----------
    N : int, optional
        Initial prediction horizon in samples (default 9); the slider spans
        1 to 40.
    Nu : int, optional
        Initial control horizon in samples (default 1); the slider spans 1 to
        10, and the figure uses ``min(Nu, N)``.
    lam : float, optional
        Initial weight of the control increments (default 5); the slider is
        logarithmic, from 0.1 to 10^4.

    Returns
    -------
    ipywidgets.VBox
        Two rows of controls (N, Nu, lambda; the "limits" box, u max,
        |du| max) above the output area holding the figure.

    Examples
    --------
    Outside a notebook the output area writes terminal control codes while
    it draws; the example silences them.

    >>> import contextlib, io
    >>> import matplotlib.pyplot as plt
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = gpc_explorer(N=30, lam=1250.0)
    >>> [(c.description, c.value) for c in box.children[0].children]
    [('N', 30), ('Nu', 1), ('lambda', 1250.0)]
    >>> [c.description for c in box.children[1].children]
    ['limits', 'u max', '|du| max']
    >>> plt.close("all")
    """
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    sN = ipw.IntSlider(value=N, min=1, max=40, description="N", continuous_update=False)
    sNu = ipw.IntSlider(value=Nu, min=1, max=10, description="Nu", continuous_update=False)
    sL = ipw.FloatLogSlider(value=lam, base=10, min=-1, max=4, step=0.1, description="lambda",
                            continuous_update=False)
    use = ipw.Checkbox(value=False, description="limits")
    sU = ipw.FloatSlider(value=0.6, min=0.1, max=2.0, step=0.05, description="u max", continuous_update=False)
    sD = ipw.FloatSlider(value=0.1, min=0.01, max=0.5, step=0.01, description="|du| max", continuous_update=False)

    def draw(N, Nu, lam, use, u_max, du_max):
        gpc_figure(N=N, Nu=min(Nu, N), lam=lam, u_max=u_max if use else None, du_max=du_max if use else None)
        plt.show()

    out = ipw.interactive_output(draw, {"N": sN, "Nu": sNu, "lam": sL, "use": use, "u_max": sU, "du_max": sD})
    return ipw.VBox([ipw.HBox([sN, sNu, sL]), ipw.HBox([use, sU, sD]), out])


_AW_COLORS = {"none": "tab:gray", "IA": "tab:blue", "BC": "tab:green", "ER": "tab:red", "RG": "tab:purple"}


def antiwindup_figure(schemes=("none", "IA", "BC", "ER"), u_max=1.0, du_max=None, noise_var=0.0, r_step=0.9,
                      T0=0.507, Tt=0.68, seed=1, axes=None):
    """Simulate the PID on the plant of eq. 2.65 with a saturating actuator, one run per anti-windup scheme (Fig. 13).

    The plant is the FOPDT whose ZOH model at 0.1 s is eq. 2.65,
    ``0.09 z^-10/(z - 0.9)``: gain 0.9, time constant ``-0.1/ln 0.9 = 0.949``
    s and a dead time of 1 s. The PID is tuned by the T0 rule (eq. 2.18) and
    runs at ``Ts = 0.1`` s. ``u`` is limited to ``[0, u_max]`` (and
    ``|du| <= du_max`` if given); the reference step ``r_step`` comes at
    12 s as in Fig. 13, with optional measurement noise. The output axes show
    ``y``; the control axes the applied control of each scheme and the
    control the loop without anti-windup wanted (dotted), which is where
    windup shows. The runs last 60 s.

    Parameters
    ----------
    schemes : sequence of str, optional
        The schemes to compare, each drawn in its colour: "none" (the
        actuator only clips), "IA" (incremental algorithm, section 2.3.1),
        "BC" (back-calculation, section 2.3.2), "ER" (error recalculation,
        section 2.3.3) and "RG" (reference governor, section 2.3.4). Default
        the first four.
    u_max : float, optional
        Upper limit of the control, ``> 0`` (lower limit 0); default 1, as in
        Fig. 13.
    du_max : float, optional
        Limit of ``|du|`` per sample; None (default) for no rate limit.
    noise_var : float, optional
        Variance of the white Gaussian measurement noise, ``>= 0`` (default 0;
        Fig. 13 uses 0.05).
    r_step : float, optional
        Amplitude of the reference step (default 0.9, as in Fig. 13).
    T0 : float, optional
        Closed-loop time constant of the PID's tuning in seconds (default
        0.507 s, the tuning closest to the printed PID of eq. 2.66; see the
        errata page).
    Tt : float, optional
        Tracking time of back-calculation in seconds, ``> 0`` (default 0.68 s,
        as in section 2.3.3); used only by "BC".
    seed : int, optional
        Seed of the measurement noise (default 1), so runs repeat.
    axes : pair of matplotlib.axes.Axes, optional
        Axes for the output and for the control, sharing the time axis; a new
        2 x 1 figure by default.

    Returns
    -------
    axes : pair of matplotlib.axes.Axes
        The output and control axes.
    errors : dict
        Scheme name -> mean of ``r - y`` over the last 20 s (``t >= 40`` s):
        the steady-state error each scheme leaves.

    Examples
    --------
    With the noise of Fig. 13 the schemes that keep the controller's memory
    consistent with the clipped control leave a steady-state error, ER the
    smallest (the steady state needs ``u = u_max`` exactly, see the errata
    page); without anti-windup the error is almost zero here:

    >>> import matplotlib.pyplot as plt
    >>> axes, errors = antiwindup_figure(noise_var=0.05)
    >>> print(", ".join(f"{k} {v:.3f}" for k, v in errors.items()))
    none 0.005, IA 0.451, BC 0.289, ER 0.143
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt

    P = fopdt(0.9, -0.1 / np.log(0.9), 1.0)
    pid = pid_from_fsp(P, T0)
    lim = Limits(u=(0.0, float(u_max)), du=None if du_max is None else (-float(du_max), float(du_max)))
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    ax_y, ax_u = axes
    errors = {}
    first = True
    for name in schemes:
        aw = None if name == "none" else name
        res = simulate(P, pid.controller(0.1, antiwindup=aw, **({"Tt": Tt} if aw == "BC" else {})), 60.0,
                       r=step(r_step, 12.0), limits=lim, noise_var=noise_var, seed=seed)
        if first:
            ax_y.step(res.t, res.r, where="post", color="0.5", ls="--", lw=1, label="r")
            first = False
        c = _AW_COLORS.get(name, None)
        ax_y.plot(res.t, res.y, color=c, lw=1.2, label=name)
        ax_u.step(res.t, res.u_applied, where="post", color=c, lw=1.0, label=f"{name} applied")
        if aw is None:
            ax_u.step(res.t, np.clip(res.u, -1, 3), where="post", color=c, ls=":", lw=1, label="none wanted")
        m = res.t >= 40.0
        errors[name] = float(np.mean(res.r[m] - res.y[m]))
    for v in lim.u:
        ax_u.axhline(v, color="tab:red", lw=0.8, ls="-.")
    noise = f", noise variance {noise_var:g}" if noise_var else ""
    ax_y.set_title(f"PID (T0 = {T0:g} s), u in [0, {u_max:g}]{noise}")
    label_time_axes(axes)
    return axes, errors


def antiwindup_explorer(u_max=1.0, noise_var=0.0):
    """Build the interactive :func:`antiwindup_figure`: checkboxes for the schemes, sliders for limits, noise and r.

    Below the figure the mean error over the last 20 s of each chosen scheme
    is printed. A rate limit of 0 means no rate limit; with no scheme ticked
    the loop without anti-windup is drawn. Returns an ``ipywidgets`` box;
    display it in JupyterLab.

    Parameters
    ----------
    u_max : float, optional
        Initial upper limit of the control (default 1); the slider spans 0.5
        to 2.
    noise_var : float, optional
        Initial variance of the measurement noise (default 0); the slider
        spans 0 to 0.1.

    Returns
    -------
    ipywidgets.VBox
        A row of scheme checkboxes ("none" and "ER" ticked), two rows of
        sliders (u max, |du| max; noise variance, r step) and the output area.

    Examples
    --------
    Outside a notebook the output area writes terminal control codes while
    it draws; the example silences them.

    >>> import contextlib, io
    >>> import matplotlib.pyplot as plt
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = antiwindup_explorer(noise_var=0.05)
    >>> [(c.description, c.value) for c in box.children[0].children]
    [('none', True), ('IA', False), ('BC', False), ('ER', True), ('RG', False)]
    >>> [(c.description, c.value) for c in box.children[2].children]
    [('noise var', 0.05), ('r step', 0.9)]
    >>> plt.close("all")
    """
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    boxes = {n: ipw.Checkbox(value=n in ("none", "ER"), description=n, indent=False,
                             layout=ipw.Layout(width="70px")) for n in _AW_COLORS}
    sU = ipw.FloatSlider(value=u_max, min=0.5, max=2.0, step=0.05, description="u max", continuous_update=False)
    sD = ipw.FloatSlider(value=0.0, min=0.0, max=0.3, step=0.01, description="|du| max (0: none)",
                         continuous_update=False, style={"description_width": "initial"})
    sN = ipw.FloatSlider(value=noise_var, min=0.0, max=0.1, step=0.005, description="noise var",
                         continuous_update=False)
    sR = ipw.FloatSlider(value=0.9, min=0.1, max=1.5, step=0.05, description="r step", continuous_update=False)

    def draw(u_max, du_max, noise_var, r_step, **flags):
        chosen = [n for n in _AW_COLORS if flags[n]] or ["none"]
        _, errors = antiwindup_figure(chosen, u_max=u_max, du_max=du_max or None, noise_var=noise_var, r_step=r_step)
        plt.show()
        print("mean error over the last 20 s: " + ", ".join(f"{k} {v:.3f}" for k, v in errors.items()))

    out = ipw.interactive_output(draw, {"u_max": sU, "du_max": sD, "noise_var": sN, "r_step": sR, **boxes})
    return ipw.VBox([ipw.HBox(list(boxes.values())), ipw.HBox([sU, sD]), ipw.HBox([sN, sR]), out])


def mapping_figure(T0=0.72, N=9, y_max=1.1, u_max=0.6, du_max=0.1, antiwindup="ER", gain_error=0.0,
                   delay_error=0.0, noise_var=0.0, axes=None):
    """Simulate PID + anti-windup with and without constraint mapping (section 3.2.1) on ``e^{-s}/s`` (Fig. 20).

    Constraint mapping (Algorithm 4) turns the output limits into bounds on
    the current control from the predictions of the model over ``N``
    samples, so that the PID backs off before the output reaches a limit.
    Both runs use the same PID (from the FSP rule, at ``Ts = 0.1`` s) and
    anti-windup on ``e^{-s}/s`` with the limits of section 3.2.2,
    ``u in [-0.1, u_max]``, ``|du| <= du_max``, ``y in [0, y_max]``; without
    mapping only the actuator enforces the limits of ``u`` and ``du``, and
    nothing the output limit. Unit reference step at 1 s and a load step of
    -0.2 at 50 s; the runs last 100 s. The plant's gain and dead time can be
    off the model by the given fractions (the controller keeps the nominal
    model). The control axis shades where each limit of the mapped loop was
    active.

    Parameters
    ----------
    T0 : float, optional
        Closed-loop time constant of the PID's tuning in seconds (default
        0.72 s: the printed 0.73 s is rounded, see the errata page).
    N : int, optional
        Prediction horizon of the mapping in samples, ``>= 1`` (default 9).
    y_max : float, optional
        Upper limit of the output (default 1.1; the lower limit is 0).
    u_max : float, optional
        Upper limit of the control (default 0.6; the lower limit is -0.1).
    du_max : float, optional
        Limit of ``|du|`` per sample, ``> 0`` (default 0.1).
    antiwindup : str or None, optional
        "ER" (default), "RG", "IA", "BC", or "none"/None for none.
    gain_error : float, optional
        Relative error of the plant's gain (0.2 = 20 % more than the model's);
        default 0.
    delay_error : float, optional
        Relative error of the plant's dead time (0.2 = 20 % longer); default 0.
    noise_var : float, optional
        Variance of the white Gaussian measurement noise, ``>= 0`` (default 0;
        the noise is seeded, so runs repeat).
    axes : pair of matplotlib.axes.Axes, optional
        Axes for the output and for the control, sharing the time axis; a new
        2 x 1 figure by default.

    Returns
    -------
    axes : pair of matplotlib.axes.Axes
        The output and control axes.
    info : dict
        For each run, keyed "without mapping" and "with mapping (N = ...)",
        a dict with ``"J"`` (eq. 2.75 on the per-sample scale of the thesis's
        tables, ``t_r = 1`` s, ``t_p = 50`` s, ``L = 1`` s) and ``"y_max"``,
        the largest output.

    Examples
    --------
    Only the mapped loop respects the output limit of 1.1, and it performs
    better too (the thesis prints ``J_PID = 9.8``; on the errata page our
    8.62 is explained):

    >>> import matplotlib.pyplot as plt
    >>> axes, info = mapping_figure()
    >>> for name, v in info.items():
    ...     print(f"{name}: J = {v['J']:.2f}, max y = {v['y_max']:.3f}")
    without mapping: J = 9.57, max y = 1.175
    with mapping (N = 9): J = 8.62, max y = 1.048
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt

    model = ipdt(1.0, 1.0)
    plant = ipdt(1.0 + gain_error, 1.0 + delay_error)
    pid = pid_from_fsp(model, T0)
    lim = Limits(u=(-0.1, float(u_max)), du=(-float(du_max), float(du_max)), y=(0.0, float(y_max)))
    aw = None if antiwindup in (None, "none") else antiwindup
    runs = {}
    for name, kw in (("without mapping", {}),
                     (f"with mapping (N = {int(N)})",
                      {"limits": lim, "mapping": ConstraintMapping(model, int(N), Ts=0.1)})):
        runs[name] = simulate(plant, pid.controller(0.1, antiwindup=aw, **kw), 100.0, r=step(1.0, 1.0),
                              q=step(-0.2, 50.0), limits=lim, noise_var=noise_var, seed=1)
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    ax_y, ax_u = axes
    ax_y.step(runs["without mapping"].t, runs["without mapping"].r, where="post", color="0.5", ls="--", lw=1,
              label="r")
    info = {}
    for (name, res), c in zip(runs.items(), ("tab:gray", "tab:blue")):
        ax_y.plot(res.t, res.y, color=c, label=name)
        ax_u.step(res.t, res.u_applied, where="post", color=c, lw=1.0, label=name)
        info[name] = {"J": res.performance_index(t_r=1.0, t_p=50.0, L=1.0, per_sample=True),
                      "y_max": float(res.y.max())}
    shade_active(ax_u, runs[f"with mapping (N = {int(N)})"])
    for ax, pair in ((ax_u, lim.u), (ax_y, lim.y)):
        for v in pair:
            ax.axhline(v, color="tab:red", lw=0.8, ls="-.")
    ax_y.set_ylim(-0.2, max(1.4, y_max + 0.2))
    ax_y.set_title(f"PID (T0 = {T0:g} s) + {aw or 'no anti-windup'}")
    label_time_axes(axes)
    return axes, info


def mapping_explorer():
    """Build the interactive :func:`mapping_figure`: sliders over limits, horizon, anti-windup and modelling error.

    Below the figure J and the largest output of both loops are printed.
    Every control starts at the default of :func:`mapping_figure`. Returns an
    ``ipywidgets`` box; display it in JupyterLab.

    Returns
    -------
    ipywidgets.VBox
        Three rows of controls (T0, N, anti-windup; y max, u max, |du| max;
        gain error, delay error) above the output area.

    Examples
    --------
    Outside a notebook the output area writes terminal control codes while
    it draws; the example silences them.

    >>> import contextlib, io
    >>> import matplotlib.pyplot as plt
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = mapping_explorer()
    >>> [[c.description for c in row.children] for row in box.children[:3]]
    [['T0', 'N', 'anti-windup'], ['y max', 'u max', '|du| max'], ['gain error', 'delay error']]
    >>> plt.close("all")
    """
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    sT = ipw.FloatSlider(value=0.72, min=0.5, max=3.0, step=0.02, description="T0", continuous_update=False)
    sN = ipw.IntSlider(value=9, min=1, max=30, description="N", continuous_update=False)
    sY = ipw.FloatSlider(value=1.1, min=1.0, max=1.5, step=0.01, description="y max", continuous_update=False)
    sU = ipw.FloatSlider(value=0.6, min=0.2, max=1.5, step=0.05, description="u max", continuous_update=False)
    sD = ipw.FloatSlider(value=0.1, min=0.01, max=0.5, step=0.01, description="|du| max", continuous_update=False)
    aw = ipw.Dropdown(options=["ER", "RG", "IA", "BC", "none"], value="ER", description="anti-windup")
    sK = ipw.FloatSlider(value=0.0, min=-0.3, max=0.3, step=0.05, description="gain error", continuous_update=False)
    sL = ipw.FloatSlider(value=0.0, min=-0.3, max=0.3, step=0.05, description="delay error",
                         continuous_update=False)

    def draw(T0, N, y_max, u_max, du_max, antiwindup, gain_error, delay_error):
        _, info = mapping_figure(T0=T0, N=N, y_max=y_max, u_max=u_max, du_max=du_max, antiwindup=antiwindup,
                                 gain_error=gain_error, delay_error=delay_error)
        plt.show()
        print("; ".join(f"{k}: J = {v['J']:.2f}, max y = {v['y_max']:.3f}" for k, v in info.items()))

    out = ipw.interactive_output(draw, {"T0": sT, "N": sN, "y_max": sY, "u_max": sU, "du_max": sD, "antiwindup": aw,
                                        "gain_error": sK, "delay_error": sL})
    return ipw.VBox([ipw.HBox([sT, sN, aw]), ipw.HBox([sY, sU, sD]), ipw.HBox([sK, sL]), out])


def _polygon(du, ul, u_prev):
    """Vertices (counter-clockwise) of the feasible polygon of Fig. 29 in the (du(k), du(k+1)) plane."""
    dlo, dhi = du
    c, e = ul[0] - u_prev, ul[1] - u_prev
    pts = [(dlo, dlo), (dhi, dlo), (dhi, dhi), (dlo, dhi)]
    # clip the increment box by the four magnitude half-planes (Sutherland-Hodgman)
    for a, b in (((1, 0), e), ((-1, 0), -c), ((1, 1), e), ((-1, -1), -c)):
        out = []
        for i, p in enumerate(pts):
            q = pts[(i + 1) % len(pts)]
            fp = a[0] * p[0] + a[1] * p[1] - b
            fq = a[0] * q[0] + a[1] * q[1] - b
            if fp <= 0:
                out.append(p)
            if fp * fq < 0:
                t = fp / (fp - fq)
                out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
        pts = out
    return np.array(pts)


def csg_figure(du_uc=(0.81, -2.83), u_prev=0.74, H=None, du_limits=(-1.0, 1.0), u_limits=(0.0, 14.0),
               transformed=False, ax=None):
    """Draw the constrained GPC move for Nu = 2 in the (du(k), du(k+1)) plane (Figs. 29-35).

    The feasible polygon (increment box and magnitude band, which moves with
    ``u(k-1)``), level ellipses of the cost centred at the unconstrained
    optimum, the QP optimum (the exact CSG), and the answer of Algorithm 7
    with its conjugate projection (the line ``l_2`` of Figs. 32-35, dashed,
    up to the edge it projects on; its marker uses the best ``du(k+1)`` for
    Algorithm 7's ``du(k)``, since the algorithm computes only the first).
    ``transformed=True`` draws the same in the coordinates ``H^(1/2) du``,
    where the ellipses are circles and the optimum is the Euclidean
    projection (Fig. 31).

    Parameters
    ----------
    du_uc : pair of float, optional
        The unconstrained optimum ``(du_UC(k), du_UC(k+1))`` (default
        ``(0.81, -2.83)``).
    u_prev : float, optional
        The previous control ``u(k-1)`` (default 0.74); it shifts the
        magnitude band.
    H : array_like, optional
        The 2 x 2 Hessian of the GPC's cost in ``(du(k), du(k+1))``,
        symmetric positive definite; default that of the case study of
        section 5.4 (eq. 5.52 at ``Ts = 0.02`` s, ``N = 10``, ``Nu = 2``,
        ``lambda = 0``).
    du_limits : pair of float, optional
        ``(du_min, du_max)``, the limits of each increment (default
        ``(-1, 1)``, as in section 5.4).
    u_limits : pair of float, optional
        ``(u_min, u_max)``, the limits of the control (default ``(0, 14)``,
        as in section 5.4).
    transformed : bool, optional
        Draw in the coordinates ``H^(1/2) du`` (default False).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure by default.

    Returns
    -------
    ax : matplotlib.axes.Axes
        The axes drawn on.
    answers : dict
        ``{"exact": du(k) of the QP optimum, "thesis": du(k) of Algorithm 7}``.

    Examples
    --------
    With the defaults ``du_UC(k+1)`` violates both its limits; Algorithm 7
    then projects on one edge only and misses the QP optimum, which sits on
    ``u(k) = u_min = 0`` (see the errata page):

    >>> import matplotlib.pyplot as plt
    >>> ax, ans = csg_figure()
    >>> print(f"QP {ans['exact']:.4f}, Algorithm 7 {ans['thesis']:.4f}")
    QP -0.7400, Algorithm 7 -0.6888

    When only the increment limit of ``du(k+1)`` is violated the two agree:

    >>> ax, ans = csg_figure(du_uc=(0.5, 1.5))
    >>> print(f"QP {ans['exact']:.4f}, Algorithm 7 {ans['thesis']:.4f}")
    QP 0.9095, Algorithm 7 0.9095
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt
    from scipy.linalg import sqrtm

    if H is None:
        H = GPC(DelayedTF([2.0], [1.0, 12.0, 24.0]), 10, 2, 0.0, Ts=0.02).H
    H = np.asarray(H, dtype=float)
    xuc = np.asarray(du_uc, dtype=float)
    ex = CSG(H, du_limits, u_limits, method="exact")
    th = CSG(H, du_limits, u_limits, method="thesis")
    x1e = ex.step(xuc[0], xuc[1], u_prev)
    x1t = th.step(xuc[0], xuc[1], u_prev)
    # the second coordinate of the optimum: best x2 for the exact x1 (the cost is convex along x2)
    c, e = u_limits[0] - u_prev, u_limits[1] - u_prev

    def best_x2(x1):
        x2 = xuc[1] - H[0, 1] / H[1, 1] * (x1 - xuc[0])
        return float(np.clip(x2, max(du_limits[0], c - x1), min(du_limits[1], e - x1)))

    xe = np.array([x1e, best_x2(x1e)])
    xt = np.array([x1t, best_x2(x1t)])
    T = np.real(sqrtm(H / np.linalg.norm(H))) if transformed else np.eye(2)
    if ax is None:
        _, ax = plt.subplots(figsize=(6.2, 5.6))
    poly = _polygon(du_limits, u_limits, u_prev) @ T.T
    ax.fill(poly[:, 0], poly[:, 1], color="tab:green", alpha=0.18, label="feasible polygon")
    ax.plot(np.r_[poly[:, 0], poly[0, 0]], np.r_[poly[:, 1], poly[0, 1]], color="tab:green", lw=1)
    # level sets through the optimum and a few more
    J = lambda x: float((x - xuc) @ H @ (x - xuc))  # noqa: E731
    L = np.linalg.cholesky(np.linalg.inv(H))
    th_ = np.linspace(0, 2 * np.pi, 200)
    circle = np.vstack([np.cos(th_), np.sin(th_)])
    for k, level in enumerate(np.sqrt(J(xe)) * np.array([0.5, 1.0, 1.5])):
        pts = (xuc[:, None] + level * (L @ circle)).T @ T.T
        ax.plot(pts[:, 0], pts[:, 1], color="0.4", lw=1.2 if k == 1 else 0.6, ls="-" if k == 1 else ":",
                label="cost level through the optimum" if k == 1 else None)
    p = lambda x: x @ T.T  # noqa: E731
    ax.plot(*p(xuc), "k*", ms=11, label="unconstrained optimum")
    ax.plot(*p(xe), "o", color="tab:blue", ms=8, label=f"QP optimum: du(k) = {x1e:.4g}")
    # Algorithm 7's correction: along the line l2 (conjugate to the main active edge) onto that edge
    u1max, u1min = u_limits[1] - u_prev - xuc[0], u_limits[0] - u_prev - xuc[0]
    dlo, dhi = du_limits
    edge = None
    if xuc[1] > min(dhi, u1max):
        edge = ("du", dhi) if dhi < u1max else ("u", e)
    elif xuc[1] < max(dlo, u1min):
        edge = ("du", dlo) if dlo > u1min else ("u", c)
    if edge is not None:
        k = th.K_du if edge[0] == "du" else th.K_u
        sat = min(max(xuc[1], max(dlo, u1min)), min(dhi, u1max))
        x1p = xuc[0] + (xuc[1] - sat) / k
        x2p = edge[1] if edge[0] == "du" else edge[1] - x1p
        seg = np.array([xuc, [x1p, x2p]]) @ T.T
        ax.plot(seg[:, 0], seg[:, 1], "--", color="tab:red", lw=1, label="Algorithm 7's projection (line l2)")
    if abs(x1t - x1e) > 1e-9:
        ax.plot(*p(xt), "x", color="tab:red", ms=9, mew=2, label=f"Algorithm 7: du(k) = {x1t:.4g}")
    else:
        ax.plot([], [], "x", color="tab:red", label="Algorithm 7: the same")
    span = np.ptp(np.vstack([poly, p(xuc)[None, :], p(xe)[None, :]]), axis=0).max()
    ctr = 0.5 * (np.vstack([poly, p(xuc)[None, :]]).min(axis=0) + np.vstack([poly, p(xuc)[None, :]]).max(axis=0))
    ax.set_xlim(ctr[0] - 0.65 * span, ctr[0] + 0.65 * span)
    ax.set_ylim(ctr[1] - 0.65 * span, ctr[1] + 0.65 * span)
    ax.set_aspect("equal")
    lab = ("H^(1/2) du" if transformed else "du")
    ax.set_xlabel(f"{lab} (k)")
    ax.set_ylabel(f"{lab} (k+1)")
    ax.set_title(f"u(k-1) = {u_prev:g}" + (", transformed coordinates" if transformed else ""))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return ax, {"exact": x1e, "thesis": x1t}


def csg_explorer(du_uc=(0.81, -2.83), u_prev=0.74):
    """Build the interactive :func:`csg_figure`: sliders over the unconstrained optimum and u(k-1).

    Below the figure the QP optimum's ``du(k)`` and Algorithm 7's are
    printed, so students can search for the cases where they differ; a
    checkbox switches to the coordinates ``H^(1/2) du``. The Hessian and the
    limits are those of section 5.4. Returns an
    ``ipywidgets`` box; display it in JupyterLab.

    Parameters
    ----------
    du_uc : pair of float, optional
        Initial unconstrained optimum ``(du_UC(k), du_UC(k+1))`` (default
        ``(0.81, -2.83)``); both sliders span -4 to 4.
    u_prev : float, optional
        Initial ``u(k-1)`` (default 0.74); the slider spans 0 to 14.

    Returns
    -------
    ipywidgets.VBox
        Two rows of controls (the two components of the optimum; u(k-1) and
        the coordinates box) above the output area.

    Examples
    --------
    Outside a notebook the output area writes terminal control codes while
    it draws; the example silences them.

    >>> import contextlib, io
    >>> import matplotlib.pyplot as plt
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = csg_explorer(du_uc=(0.5, 1.5))
    >>> [(c.description, c.value) for row in box.children[:2] for c in row.children]
    [('du_UC(k)', 0.5), ('du_UC(k+1)', 1.5), ('u(k-1)', 0.74), ('H^(1/2) coordinates', False)]
    >>> plt.close("all")
    """
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    s0 = ipw.FloatSlider(value=du_uc[0], min=-4, max=4, step=0.05, description="du_UC(k)", continuous_update=False)
    s1 = ipw.FloatSlider(value=du_uc[1], min=-4, max=4, step=0.05, description="du_UC(k+1)", continuous_update=False)
    su = ipw.FloatSlider(value=u_prev, min=0.0, max=14.0, step=0.1, description="u(k-1)", continuous_update=False)
    tr = ipw.Checkbox(value=False, description="H^(1/2) coordinates")

    def draw(a, b, u, transformed):
        _, ans = csg_figure((a, b), u, transformed=transformed)
        plt.show()
        print(f"QP optimum du(k) = {ans['exact']:.5f};  Algorithm 7: {ans['thesis']:.5f}")

    out = ipw.interactive_output(draw, {"a": s0, "b": s1, "u": su, "transformed": tr})
    return ipw.VBox([ipw.HBox([s0, s1]), ipw.HBox([su, tr]), out])


# --------------------------------------------------------------------------
# explorers for the HTML book: a grid computed at build time, switched by CSS
# --------------------------------------------------------------------------

_GRID_COUNTER = [0]


def grid_explorer(draw, grid, *, readout=None, fixed=None, start=None, dpi=72, name=None):
    """An explorer that works without a kernel: every setting of a small grid drawn in advance.

    The HTML book has no kernel, so an ipywidgets explorer cannot re-plot
    there. This draws ``draw(**setting)`` for every combination of the
    values in ``grid`` when the lesson is executed (the book's build), and
    returns one HTML block whose buttons switch between the drawings. The
    switching is plain CSS (radio inputs and ``:checked`` selectors): no
    script, nothing loaded from outside, and every button changes the
    figure and the readout to what the library computed for that setting.
    Keep the grid small: each setting is one PNG of about 40-60 kB.

    Parameters
    ----------
    draw : callable
        A ``*_figure`` function of this module (or any function that draws
        on new matplotlib axes and returns ``(axes, info)``).
    grid : dict of str to sequence
        Parameter name -> the values offered, in the order of the buttons
        (at most 12 per parameter, at most 60 settings in all).
    readout : callable, optional
        ``readout(info, setting) -> str``: the text under the figure for a
        setting (e.g. its margins); default none.
    fixed : dict, optional
        Further keyword arguments passed to ``draw`` for every setting.
    start : dict, optional
        The setting shown first (parameter name -> one of its values);
        default the first value of each parameter.
    dpi : int, optional
        Resolution of the drawings (default 72).
    name : str, optional
        A stable id for the block (default: numbered in order).

    Returns
    -------
    IPython.display.HTML
        Displayed as the explorer; ``.data`` is the HTML text.

    Raises
    ------
    ValueError
        For an empty grid or one that is too large.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> html = grid_explorer(sampling_figure, {"Ts": [0.3, 0.5]},
    ...                      readout=lambda G, s: f"d = {G.d}").data
    >>> html.count("data-setting="), "d = 3" in html
    (2, True)
    """
    import base64
    import html as _html
    import io
    import itertools

    import matplotlib.pyplot as plt
    from IPython.display import HTML

    names = list(grid)
    values = [list(grid[n]) for n in names]
    if not names or any(not v for v in values):
        raise ValueError("grid must give at least one value for at least one parameter")
    if any(len(v) > 12 for v in values) or math.prod(len(v) for v in values) > 60:
        raise ValueError("grid is too large for a page: at most 12 values per parameter and 60 settings")
    fixed = dict(fixed or {})
    first = [0] * len(names)
    for n, v in (start or {}).items():
        if n not in grid or v not in values[names.index(n)]:
            raise ValueError(f"start: {n} = {v!r} is not a value of the grid")
        first[names.index(n)] = values[names.index(n)].index(v)
    uid = _grid_uid(name)
    states, rules = [], []
    for combo in itertools.product(*[range(len(v)) for v in values]):
        setting = {n: values[i][j] for i, (n, j) in enumerate(zip(names, combo))}
        out = draw(**fixed, **setting)
        drawn = out[0] if isinstance(out, tuple) else out
        ax0 = drawn[0] if isinstance(drawn, (list, tuple, np.ndarray)) else drawn
        fig = ax0.figure
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
        plt.close(fig)
        info = out[1] if isinstance(out, tuple) and len(out) > 1 else None
        text = readout(info, setting) if readout is not None else ""
        key = "-".join(str(j) for j in combo)
        label = ", ".join(f"{n} = {v:g}" if isinstance(v, (int, float)) else f"{n} = {v}" for n, v in setting.items())
        states.append(f'<div class="dtx-state dtx-s-{key}" data-setting="{_html.escape(label)}">'
                      f'<img alt="{_html.escape(label)}" src="data:image/png;base64,'
                      f'{base64.b64encode(buf.getvalue()).decode()}"/>'
                      f'<p class="dtx-readout">{_html.escape(text)}</p></div>')
        rules.append(f"{_checked(uid, combo)}.dtx-states .dtx-s-{key} {{display: block;}}")
    inputs, controls, button_rules = _radio_controls(uid, names, values, first)
    style = (_control_style(uid) + f"#{uid} .dtx-state {{display: none;}}"
             f"#{uid} .dtx-state img {{max-width: 100%;}}"
             f"#{uid} .dtx-readout {{font-family: monospace; margin: 0.2em 0 0 0;}}" + "".join(rules + button_rules))
    body = (f'<div class="dtx-explorer" id="{uid}"><style>{style}</style>{inputs}{controls}'
            f'<div class="dtx-states">{"".join(states)}</div></div>')
    return HTML(body)


def _grid_uid(name):
    """A stable id for a CSS-switched block (numbered in order when no name is given)."""
    if name is None:
        _GRID_COUNTER[0] += 1
        name = f"dtx{_GRID_COUNTER[0]}"
    return "".join(ch if ch.isalnum() else "-" for ch in str(name))


def _checked(uid, combo):
    """The CSS selector prefix that holds when button ``combo[i]`` of every parameter ``i`` is checked."""
    return f"#{uid} > " + "".join(f".dtx-p{i}-{j}:checked ~ " for i, j in enumerate(combo))


def _button_text(v):
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


def _radio_controls(uid, names, values, first):
    """(inputs, controls, rules): one radio group per parameter, its buttons, and the rules that light them."""
    import html as _html

    inputs, controls, rules = [], [], []
    for i, (n, vals) in enumerate(zip(names, values)):
        buttons = []
        for j, v in enumerate(vals):
            iid = f"{uid}-p{i}-{j}"
            inputs.append(f'<input type="radio" class="dtx-p{i}-{j}" name="{uid}-p{i}" id="{iid}"'
                          f'{" checked" if j == first[i] else ""}/>')
            buttons.append(f'<label for="{iid}">{_html.escape(_button_text(v))}</label>')
            rules.append(f'#{uid} > .dtx-p{i}-{j}:checked ~ .dtx-controls label[for="{iid}"] '
                         "{background: #1f6fb2; color: white;}")
        controls.append(f'<div class="dtx-param"><span class="dtx-name">{_html.escape(n)}</span> {"".join(buttons)}</div>')
    return "".join(inputs), f'<div class="dtx-controls">{"".join(controls)}</div>', rules


def _control_style(uid):
    return (f"#{uid} > input {{position: absolute; opacity: 0; pointer-events: none;}}"
            f"#{uid} .dtx-controls label {{display: inline-block; padding: 2px 8px; margin: 2px; border: 1px solid #999;"
            " border-radius: 4px; cursor: pointer; font-size: 0.85em;}"
            f"#{uid} .dtx-name {{display: inline-block; min-width: 5em; font-weight: bold;}}")


def margins_readout(m, setting=None) -> str:
    """The readout of the margin explorers: ``PM = 45.0 deg, DM = 0.91 s, Ms = 1.87`` (or unstable).

    Parameters
    ----------
    m : Margins or dict
        Margins, or ``{"PID": Margins, "FSP": Margins}`` (each given in turn).
    setting : dict, optional
        Ignored (the signature :func:`grid_explorer` calls).

    Returns
    -------
    str

    Examples
    --------
    >>> import deadtime as dt
    >>> margins_readout(dt.margins(1.0, "exp(-0.5*s)/s"))
    'PM = 61.4 deg, DM = 1.07 s, Ms = 1.59'
    """
    if isinstance(m, dict):
        return "; ".join(f"{k}: {margins_readout(v)}" for k, v in m.items())
    if m.stable is False:
        return "unstable loop"
    return f"PM = {m.PM:.1f} deg, DM = {m.DM:.2f} s, Ms = {m.Ms:.2f}"


# ------------------------------------------------------------------ which controller for my process?
_ADVICE_T0 = (0.1, 10.0, 81)          # T0/L axis of the advice tables: recommend()'s range, a step of 5.9 %


def _requirement_label(req):
    if "Ms_max" in req:
        return f"Ms ≤ {req['Ms_max']:g}"
    v = req["DM_min"]
    return f"DM ≥ {v.replace('L', ' L')}" if isinstance(v, str) else f"DM ≥ {v:g} s"


def _check_requirements(requirements):
    out = []
    for req in requirements:
        if not (isinstance(req, dict) and len(req) == 1 and set(req) <= {"Ms_max", "DM_min"}):
            raise ValueError("requirements must be one-key mappings {'Ms_max': value} or {'DM_min': value}; "
                             f"got {req!r}")
        out.append(dict(req))
    if not out:
        raise ValueError("requirements must hold at least one requirement")
    return out


def advice_maps(x=(0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0), errors=(0.02, 0.10, 0.20), *, progress=False):
    """The maps behind :func:`recommend_grid`: one row per ``x`` and a fine ``T0/L`` axis, per process class.

    Each class gets a :func:`deadtime.maps.process_map` over the given rows
    and 81 values of ``T0/L`` from 0.1 to 10 (the range
    :func:`deadtime.advisor.recommend` searches, a step of 5.9 %), for the
    given model errors; the maps are cached on disk like every map.

    Parameters
    ----------
    x : sequence of float
        The rows: ``L/tau`` (``L`` in seconds for the integrating class), each
        in ``[0.05, 20]``.
    errors : sequence of float
        Relative model errors (gain, time constant and dead time alike), each
        in ``[0, 1)``.
    progress : bool, optional
        Show a progress bar while a map is computed (default False).

    Returns
    -------
    dict of str to ProcessMap
        ``"stable"``, ``"integrating"``, ``"unstable"``.

    Examples
    --------
    >>> m = advice_maps(x=(1.0,), errors=(0.02,))
    >>> m["stable"].t0.size, float(m["stable"].t0[0]), float(m["stable"].t0[-1])
    (81, 0.1, 10.0)
    """
    from .maps import KINDS, process_map

    lo, hi, n = _ADVICE_T0
    t0 = np.logspace(math.log10(lo), math.log10(hi), n)
    return {k: process_map(k, x=list(x), t0=t0, model_errors=tuple(errors), progress=progress) for k in KINDS}


def _advice_background(pmap, *, figsize=(5.6, 3.9), dpi=90):
    """(PNG bytes, to_fraction): the J-ratio map of a class on fixed axes, and where a point lands in the image."""
    import io

    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter

    fig = plt.figure(figsize=figsize, dpi=dpi)
    ax = fig.add_axes([0.13, 0.14, 0.62, 0.76])
    cax = fig.add_axes([0.80, 0.14, 0.03, 0.76])
    art = pmap.plot("J", ax=ax, cases=False)
    bar = fig.colorbar(art, cax=cax, label="$J$ FSP / PID")
    plain = FormatStrFormatter("%.2g")
    bar.ax.yaxis.set_major_formatter(plain)
    bar.ax.yaxis.set_minor_formatter(plain)
    lo, hi, _ = _ADVICE_T0
    ax.set_ylim(lo, hi)
    ax.set_xlim(0.04, 25.0)
    ax.set_title(f"{pmap.kind}: where the two tunings sit", fontsize="medium")
    fig.canvas.draw()
    W, H = fig.canvas.get_width_height()

    def to_fraction(x, y):
        px, py = ax.transData.transform((x, y))
        return 100.0 * px / W, 100.0 * (1.0 - py / H)

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue(), to_fraction


def recommend_grid(*, x=(0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0), errors=(0.02, 0.10, 0.20),
                   requirements=({"Ms_max": 1.4}, {"Ms_max": 1.7}, {"Ms_max": 2.0}, {"DM_min": "0.5L"},
                                 {"DM_min": "1L"}),
                   start=None, background=None, dpi=90, name=None):
    """"Which controller for my process?" without a kernel: every answer of a grid, switched by CSS.

    For each process class, row ``x``, model error and requirement, the
    advice of :func:`deadtime.advisor.recommend_from_map` is read off the maps
    of :func:`advice_maps` (nothing is simulated here) and written as the
    table of :meth:`~deadtime.advisor.Recommendation.summary`. The block shows
    the J-ratio map of the chosen class (the chapter's 40 × 40 map), with the
    two tunings marked on it (circle: PID, square: FSP, filled: the one
    recommended), and the table under it. As :func:`grid_explorer`, the
    buttons are radio inputs switched by CSS: no script and nothing loaded
    from outside, so it works in the HTML book.

    Parameters
    ----------
    x : sequence of float
        ``L/tau`` values offered (``L`` in seconds for the integrating class,
        whose answers scale with ``L``), in ``[0.05, 20]``, at most 12.
    errors : sequence of float
        Model errors offered (relative, in gain, time constant and dead time
        alike), at most 6.
    requirements : sequence of dict
        One-key mappings ``{"Ms_max": value}`` or ``{"DM_min": value}`` (seconds
        or ``"0.5L"``), at most 8.
    start : dict, optional
        The setting shown first, with keys ``"class"``, ``"x"``, ``"error"``,
        ``"requirement"`` (an index into ``requirements``); default the stable
        class, ``x = 1``, the first error, the requirement ``Ms <= 2`` if
        offered.
    background : dict of str to ProcessMap, optional
        The maps drawn behind the markers, one per class; default the
        chapter's maps (:func:`deadtime.maps.process_maps` with its defaults).
    dpi : int, optional
        Resolution of the map images (default 90).
    name : str, optional
        A stable id for the block (default: numbered in order).

    Returns
    -------
    IPython.display.HTML
        ``.data`` is the HTML text; each answer is a ``pre.dtx-advice``
        element with ``data-setting`` naming its setting.

    Raises
    ------
    ValueError
        For an empty or too large axis, an ``x`` outside ``[0.05, 20]`` or a
        malformed requirement.

    Examples
    --------
    >>> rows = advice_maps(x=(1.0,), errors=(0.02,))
    >>> html = recommend_grid(x=(1.0,), errors=(0.02,), requirements=({"Ms_max": 2.0},), background=rows).data
    >>> html.count('<pre class="dtx-advice '), "recommended: FSP" in html
    (3, True)
    """
    import base64
    import html as _html
    import itertools
    import warnings

    from IPython.display import HTML

    from .advisor import recommend_from_map
    from .maps import KINDS, process_maps

    xs = [float(v) for v in x]
    errs = [float(e) for e in errors]
    reqs = _check_requirements(requirements)
    if not xs or len(xs) > 12 or not all(0.05 <= v <= 20.0 for v in xs):
        raise ValueError(f"x must give 1 to 12 values in [0.05, 20]; got {x!r}")
    if not errs or len(errs) > 6:
        raise ValueError(f"errors must give 1 to 6 model errors; got {errors!r}")
    if len(reqs) > 8:
        raise ValueError(f"requirements must give at most 8 requirements; got {len(reqs)}")
    tables = advice_maps(xs, errs)
    if background is None:
        background = process_maps(progress=False)
    elif not (isinstance(background, dict) and set(KINDS) <= set(background)):
        raise ValueError(f"background must map each class {KINDS} to a ProcessMap; got {background!r}")
    names = ["class", "L/τ (L)", "model error", "requirement"]
    values = [list(KINDS), xs, [f"{100 * e:g} %" for e in errs], [_requirement_label(r) for r in reqs]]
    start = dict(start or {})
    unknown = set(start) - {"class", "x", "error", "requirement"}
    if unknown:
        raise ValueError(f"start has unknown keys {sorted(unknown)}; use class, x, error, requirement")
    default_req = next((k for k, r in enumerate(reqs) if r.get("Ms_max") == 2.0), 0)
    first = [KINDS.index(start.get("class", "stable")),
             int(np.argmin(np.abs(np.log(xs) - math.log(start.get("x", 1.0))))),
             errs.index(start["error"]) if "error" in start else 0,
             int(start.get("requirement", default_req))]
    uid = _grid_uid(name)
    images, markers, texts, rules = [], [], [], []
    for ci, kind in enumerate(KINDS):
        png, where = _advice_background(background[kind], dpi=dpi)
        images.append(f'<img class="dtx-map dtx-m-{ci}" alt="{kind} map of J FSP/PID" '
                      f'src="data:image/png;base64,{base64.b64encode(png).decode()}"/>')
        rules.append(f"#{uid} > .dtx-p0-{ci}:checked ~ .dtx-stage .dtx-m-{ci} {{display: block;}}")
        for combo in itertools.product(range(len(xs)), range(len(errs)), range(len(reqs))):
            xi, ei, ri = combo
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)   # "neither meets": the table says so
                rec = recommend_from_map(tables[kind], xs[xi], model_error=errs[ei], **reqs[ri])
            key = f"{ci}-{xi}-{ei}-{ri}"
            label = f"{kind}, {rec.map_point['x_label']} = {xs[xi]:g}, error {100 * errs[ei]:g} %, {values[3][ri]}"
            dots = []
            for t, shape in ((rec.pid, "pid"), (rec.fsp, "fsp")):
                if t.design is None:
                    continue
                left, top = where(rec.map_point["x"], t.T0 / rec.model.L)
                fill = " dtx-chosen" if t is rec.chosen else ""
                dots.append(f'<span class="dtx-dot dtx-{shape}{fill}" title="{t.name}: T0/L = {t.T0 / rec.model.L:.3g}"'
                            f' style="left: {left:.2f}%; top: {top:.2f}%;"></span>')
            markers.append(f'<div class="dtx-mark dtx-k-{key}">{"".join(dots)}</div>')
            texts.append(f'<pre class="dtx-advice dtx-t-{key}" data-setting="{_html.escape(label)}">'
                         f"{_html.escape(rec.summary())}</pre>")
            sel = _checked(uid, (ci,) + combo)
            rules.append(f"{sel}.dtx-stage .dtx-k-{key}, {sel}.dtx-texts .dtx-t-{key} {{display: block;}}")
    inputs, controls, button_rules = _radio_controls(uid, names, values, first)
    style = (_control_style(uid) +
             f"#{uid} .dtx-stage {{position: relative; display: inline-block; max-width: 100%;}}"
             f"#{uid} .dtx-map, #{uid} .dtx-mark, #{uid} .dtx-advice {{display: none;}}"
             f"#{uid} .dtx-map {{max-width: 100%;}}"
             f"#{uid} .dtx-mark {{position: absolute; inset: 0; pointer-events: none;}}"
             f"#{uid} .dtx-dot {{position: absolute; width: 11px; height: 11px; margin: -6px 0 0 -6px;"
             " border: 2px solid black; background: white;}"
             f"#{uid} .dtx-pid {{border-radius: 50%;}}"
             f"#{uid} .dtx-chosen {{background: black;}}"
             f"#{uid} .dtx-advice {{font-size: 0.8em; overflow-x: auto; margin: 0.3em 0 0 0;}}"
             + "".join(rules + button_rules))
    legend = ('<p class="dtx-legend">circle: PID, square: FSP, filled: the one recommended; the table is read '
              "off a map row (T0/L on a grid of 81 values from 0.1 to 10), not computed for your exact process.</p>")
    body = (f'<div class="dtx-advisor" id="{uid}"><style>{style}</style>{inputs}{controls}'
            f'<div class="dtx-stage">{"".join(images)}{"".join(markers)}</div>{legend}'
            f'<div class="dtx-texts">{"".join(texts)}</div></div>')
    return HTML(body)


def recommend_explorer(process="1, 1, 0.5", kind="stable", model_error=0.02, requirement="Ms <=", value=2.0, *,
                       on_map=True):
    """Build the interactive "which controller for my process?" of :func:`deadtime.advisor.recommend`.

    The process is typed either as ``K, tau, L`` (three numbers; ``tau`` is
    ignored for the integrating class) or as a plant string of the CSPS tool
    (``"2*exp(-3*s)/((4*s+1)*(s+1))"``, reduced to a first-order model when it
    is not one). With the model error and one requirement (``Ms <=``, ``DM >=``
    in seconds, or ``DM >=`` in dead times), *Recommend* runs
    :func:`~deadtime.advisor.recommend` and shows its table, the responses of
    both tunings and the process's point on the chapter's map of its class.
    Bad input is reported under the controls (the message names the field);
    nothing is evaluated as code. Returns an ``ipywidgets`` box; display it in
    JupyterLab. :func:`recommend_grid` is its twin for the HTML book.

    Parameters
    ----------
    process : str, optional
        Initial text of the process field (default ``"1, 1, 0.5"``).
    kind : {"stable", "integrating", "unstable"}, optional
        Initial class for ``K, tau, L`` input.
    model_error : float, optional
        Initial relative model error, in ``[0, 0.5]`` (default 0.02).
    requirement : {"Ms <=", "DM >= (s)", "DM >= (x L)"}, optional
        Initial kind of requirement.
    value : float, optional
        Initial value of the requirement (default 2.0).
    on_map : bool, optional
        Also draw the process on the map of its class (default True; the
        first time, the map is computed, about 10 s, unless it is cached).

    Returns
    -------
    ipywidgets.VBox
        The controls (process, class, model error, requirement, value, the
        button), the message line and the output area. After each press its
        attribute ``recommendation`` holds the last
        :class:`~deadtime.advisor.Recommendation` (None before, or after bad
        input).

    Examples
    --------
    >>> import contextlib, io
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     box = recommend_explorer()
    >>> [c.description for c in box.children[0].children]
    ['process', 'class', 'model error']
    >>> box.children[3].value           # the message line: what to do
    'Type a process and press Recommend.'
    """
    import warnings

    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    from .advisor import recommend

    kinds = ("stable", "integrating", "unstable")
    reqs = ("Ms <=", "DM >= (s)", "DM >= (x L)")
    if kind not in kinds:
        raise ValueError(f"kind must be one of {kinds}; got {kind!r}")
    if requirement not in reqs:
        raise ValueError(f"requirement must be one of {reqs}; got {requirement!r}")
    tp = ipw.Text(value=str(process), description="process", placeholder="K, tau, L  or  exp(-2*s)/(3*s+1)",
                  layout=ipw.Layout(width="22em"))
    dk = ipw.Dropdown(options=kinds, value=kind, description="class")
    se = ipw.BoundedFloatText(value=float(model_error), min=0.0, max=0.5, step=0.01, description="model error")
    dr = ipw.Dropdown(options=reqs, value=requirement, description="requirement")
    fv = ipw.FloatText(value=float(value), description="value")
    go = ipw.Button(description="Recommend", button_style="primary")
    msg = ipw.Label(value="Type a process and press Recommend.")
    out = ipw.Output()

    def read_process(text):
        parts = [p.strip() for p in text.split(",")]
        if len(parts) == 3:
            try:
                K, tau, L = (float(p) for p in parts)
            except ValueError:
                raise ValueError("process: K, tau, L must be three numbers (or type a plant string such as "
                                 "exp(-2*s)/(3*s+1))") from None
            return (K, tau if dk.value != "integrating" else 1.0, L, dk.value)
        return text                                   # a plant string: parsed by the library, never evaluated

    def run(_=None):
        from .maps import process_map

        out.clear_output()
        box.recommendation = None
        msg.value = "computing ..."
        try:
            proc = read_process(tp.value)
            req = {"Ms <=": {"Ms_max": fv.value}, "DM >= (s)": {"DM_min": fv.value},
                   "DM >= (x L)": {"DM_min": f"{fv.value!r}L"}}[dr.value]
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", UserWarning)
                rec = recommend(proc, model_error=se.value, **req)
        except (ValueError, TypeError) as exc:
            msg.value = f"error: {exc}"
            return
        box.recommendation = rec
        msg.value = f"recommended: {rec.structure}" + (f" ({caught[0].message})" if caught else "")
        with out:
            print(rec.summary())
            fig, axes = plt.subplots(1, 2, figsize=(11.0, 3.8))
            rec.plot(ax=axes[0])
            if on_map and rec.map_point["inside"]:
                rec.plot(ax=axes[1], on_map=process_map(rec.model.kind, progress=True))
            else:
                axes[1].set_axis_off()
                axes[1].text(0.5, 0.5, "this process or its tunings lie outside the map's axes" if on_map
                             else "(map not drawn: on_map=False)", ha="center", transform=axes[1].transAxes)
            fig.tight_layout()
            plt.show()

    box = ipw.VBox([ipw.HBox([tp, dk, se]), ipw.HBox([dr, fv]), go, msg, out])
    box.recommendation = None
    go.on_click(run)
    return box
