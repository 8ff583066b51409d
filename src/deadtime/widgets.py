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
from .csg import CSG
from .discretize import c2d
from .fsp import fsp_tuning
from .gpc import GPC
from .indices import loop_response, margins
from .limits import Limits
from .mapping import ConstraintMapping
from .pid import pid_from_fsp
from .plants import DelayedTF, fopdt, ipdt, ufopdt
from .signals import step
from .simulate import label_time_axes, shade_active, simulate

__all__ = ["dead_time_figure", "dead_time_explorer", "sampling_figure", "sampling_explorer",
           "fsp_figure", "fsp_explorer", "pid_fsp_figure", "pid_fsp_explorer", "gpc_figure", "gpc_explorer",
           "antiwindup_figure", "antiwindup_explorer", "mapping_figure", "mapping_explorer",
           "csg_figure", "csg_explorer"]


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
    """The FSP of the T0 rule on ``plant`` with a load step, and its robustness readouts.

    Parameters
    ----------
    plant : first-order model with dead time (default ``e^{-s}/s``, Fig. 15)
    T0 : closed-loop time constant of the design (seconds)
    beta : None for the exact filter (eqs. 2.9-2.10 with the pole removed), or a number
    delay_error : relative error of the real dead time (0.1 = 10 % longer than the model's)
    Ts : sampling period (default L/50)
    load : amplitude of the load step

    The title reports Ms and DM of the nominal loop (:func:`deadtime.margins`).
    Returns the two axes and the :class:`~deadtime.Margins`.
    """
    import matplotlib.pyplot as plt

    P = ipdt(1.0, 1.0) if plant is None else plant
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
    """Sliders over T0, the filter's beta (or the exact rule) and a dead-time error, redrawing :func:`fsp_figure`."""
    import ipywidgets as ipw
    import matplotlib.pyplot as plt

    P = ipdt(1.0, 1.0) if plant is None else plant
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
    """PID (eqs. 2.17-2.20) and FSP tuned with the same T0 on ``plant``: responses and Ms/DM of each.

    The FSP uses the Padé-based filter for stable models (as the thesis's
    comparison does) and the exact one otherwise. Returns the two axes and a
    dict ``{"PID": Margins, "FSP": Margins}``.
    """
    import matplotlib.pyplot as plt

    P = fopdt(1.0, 1.0, 0.2) if plant is None else plant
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
        J = res.performance_index(t_r=1.0, t_p=t_load, L=L)
        label = f"{name}: Ms = {m.Ms:.2f}, DM = {m.DM:.3f} s, J = {J:.3g}"
        ax_y.plot(res.t, np.clip(res.y, -2, 4), label=label)
        ax_u.step(res.t, np.clip(res.u, -50, 50), where="post", label=name)
    ax_y.set_ylim(-0.3, 2.0)
    ax_y.set_title(f"{P}, T0 = {T0:.3g} s (T0/L = {T0 / L:.2f})")
    label_time_axes(axes)
    return axes, ms


def pid_fsp_explorer(T0_over_L=1.0, case="stable, lag dominant"):
    """A plant menu (the four normalised cases of sec. 3.1.1) and a T0/L slider, redrawing :func:`pid_fsp_figure`."""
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
    """The GPC on ``plant`` (default ``e^{-s}/s``, section 3.2.2), optionally with limits on ``u`` and ``du``.

    Reference step at 1 s, load step of -0.05 later. ``u_max``/``du_max``
    (None: no limit) set symmetric-free limits ``u in [-0.1, u_max]`` and
    ``du in [-du_max, du_max]``, planned by the GPC and enforced by the actuator.
    The title reports Ms and DM of the unconstrained law. Returns the axes and
    the :class:`~deadtime.Margins`.
    """
    import matplotlib.pyplot as plt

    P = ipdt(1.0, 1.0) if plant is None else plant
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
    """Sliders over N, Nu, lambda and the limits on u and du, redrawing :func:`gpc_figure`."""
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
    """PID from the FSP on the plant of eq. 2.65 with a saturating actuator, one line per anti-windup scheme.

    ``u`` in ``[0, u_max]`` (and ``|du| <= du_max`` if given), reference step
    ``r_step`` at 12 s as in Fig. 13, optional measurement noise. The output
    axis shows ``y``; the control axis the applied control of each scheme and
    the control the loop without anti-windup wanted (dotted), which is where
    windup shows. Back-calculation uses the tracking time ``Tt`` (0.68 s as
    in section 2.3.3). Returns the axes and a dict scheme -> mean error over
    the last 20 s.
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
    """Checkboxes for the schemes and sliders for the limits and the noise, redrawing :func:`antiwindup_figure`."""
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
    """PID + anti-windup with and without constraint mapping on the IPDT of section 3.2.2 (Fig. 20).

    Limits ``u in [-0.1, u_max]``, ``|du| <= du_max``, ``y in [0, y_max]``;
    unit reference step at 1 s and a load step of -0.2 at 50 s. The plant's
    gain and dead time can be off the model by the given fractions. The
    control axis shades where each limit of the mapped loop was active.
    Returns the axes and a dict with J and the largest output of both loops.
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
    """Sliders over the limits, the horizon and the modelling error, redrawing :func:`mapping_figure`."""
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
    """The constrained GPC move for Nu = 2 drawn in the (du(k), du(k+1)) plane (Figs. 29-35).

    The feasible polygon (increment box and magnitude band, which moves with
    ``u(k-1)``), level ellipses of the cost centred at the unconstrained
    optimum, the QP optimum (the exact CSG), and the answer of Algorithm 7
    with its conjugate projection (the line ``l_2`` of Figs. 32-35, dashed,
    up to the edge it projects on; its marker uses the best ``du(k+1)`` for
    Algorithm 7's ``du(k)``, since the algorithm computes only the first). ``transformed=True`` draws the same
    in the coordinates ``H^(1/2) du``, where the ellipses are circles and the
    optimum is the Euclidean projection (Fig. 31). ``H`` defaults to the
    Hessian of the case study of section 5.4. Returns the axis and a dict
    with both answers.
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
    """Sliders for the unconstrained optimum and u(k-1), redrawing :func:`csg_figure`."""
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
