"""Interactive figures for the lessons (ipywidgets), each with a static twin.

Every explorer here comes as a pair: a plotting function that draws one
state on given axes (used for the static figure of the HTML book, where no
kernel runs), and a ``*_explorer`` that wires the same function to sliders.
This module sits on top of the package: nothing else in ``deadtime``
imports it.
"""

from __future__ import annotations

import numpy as np

from .controller import LinearController
from .discretize import c2d
from .indices import loop_response, margins
from .plants import fopdt
from .simulate import simulate
from .signals import step

__all__ = ["dead_time_figure", "dead_time_explorer", "sampling_figure", "sampling_explorer"]


def _pi(Kc, Ti):
    import control

    return control.tf([Kc * Ti, Kc], [Ti, 0.0])


def dead_time_figure(L=0.5, Kc=1.0, Ti=1.0, K=1.0, tau=1.0, Ts=0.05, t_end=20.0, axes=None):
    """PI control of ``K e^{-Ls}/(tau s + 1)``: step response and Nyquist plot of the loop.

    The Nyquist plot shows where the dead time rotates the loop's response
    (``e^{-jwL}`` only changes the phase) and the phase margin at the gain
    crossover. Returns the two axes and the :class:`~deadtime.Margins`.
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
    """Sliders over the dead time and the PI gains, redrawing :func:`dead_time_figure`.

    Returns an ``ipywidgets`` box; display it in JupyterLab. In the HTML book
    (no kernel) show :func:`dead_time_figure` for the default state instead.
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
    """The step response of ``K e^{-Ls}/(tau s + 1)`` and of its exact ZOH model sampled every ``Ts``.

    The title shows the discrete model: ``d`` whole samples of delay and the
    coefficients of ``B`` (two of them when ``L`` is not a multiple of ``Ts``).
    Returns the axes and the :class:`~deadtime.DiscreteModel`.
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
    """Sliders over the dead time and the sampling period, redrawing :func:`sampling_figure`."""
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    sL = ipw.FloatSlider(value=L, min=0.0, max=3.0, step=0.05, description="L (s)", continuous_update=False)
    sT = ipw.FloatSlider(value=Ts, min=0.05, max=1.0, step=0.05, description="Ts (s)", continuous_update=False)

    def draw(L, Ts):
        sampling_figure(L=L, Ts=Ts)
        plt.show()

    out = ipw.interactive_output(draw, {"L": sL, "Ts": sT})
    return ipw.VBox([ipw.HBox([sL, sT]), out])
