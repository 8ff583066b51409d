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

import numbers
from dataclasses import dataclass, field

import numpy as np

from .discretize import _check_ts, zoh_state_space
from .plants import as_delayed_tf
from .signals import as_signal_array

__all__ = ["Limits", "SimResult", "simulate", "shade_active", "limit_code"]


def _pair(value, name):
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a (low, high) pair of numbers or None, got {value!r}") from exc
    if np.isnan(lo) or np.isnan(hi) or not lo < hi:
        raise ValueError(f"{name} must satisfy low < high, got ({lo}, {hi})")
    return (lo, hi)


@dataclass(frozen=True)
class Limits:
    """Actuator and output limits.

    ``u``: magnitude limits ``(u_min, u_max)`` of the control signal;
    ``du``: limits ``(du_min, du_max)`` of its increment per sample
    (``u(k) - u(k-1)``, the thesis's Δu); ``y``: output limits. The actuator
    enforces ``u`` and ``du``; output limits cannot be enforced by an
    actuator, they are recorded for controllers that handle them (GPC,
    constraint mapping) and for plots. Use ``None`` or ``±inf`` for "no limit".
    """

    u: tuple | None = None
    du: tuple | None = None
    y: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "u", _pair(self.u, "Limits.u"))
        object.__setattr__(self, "du", _pair(self.du, "Limits.du"))
        object.__setattr__(self, "y", _pair(self.y, "Limits.y"))
        if self.du is not None and not (self.du[0] <= 0.0 <= self.du[1]):
            raise ValueError(f"Limits.du must contain 0 (holding u must be allowed), got {self.du}")


def limit_code(u, du, limits, tol=1e-9):
    """Which magnitude or increment limit ``u`` (= ``u(k-1) + du``) sits on: "u_max", "u_min", "du_max",
    "du_min" (tested in this order, within a relative ``tol``) or ""."""
    for pair, value, names in ((limits.u, u, ("u_min", "u_max")), (limits.du, du, ("du_min", "du_max"))):
        if pair is not None:
            lo, hi = pair
            if value >= hi - tol * max(1.0, abs(hi)):
                return names[1]
            if value <= lo + tol * max(1.0, abs(lo)):
                return names[0]
    return ""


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

    def __post_init__(self):
        if self.u_unconstrained is None:
            self.u_unconstrained = self.u.copy()
        if self.active is None:
            self.active = np.where(self.saturated, "u", "").astype("<U6")

    def __repr__(self):
        act = 100.0 * np.mean(self.constrained)
        return (f"SimResult({self.t.size} samples, Ts={self.Ts:g}, t_end={self.t[-1]:g}, "
                f"y(end)={self.y[-1]:.4g}, u(end)={self.u_applied[-1]:.4g}, a limit active {act:.0f} % of samples)")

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
        """IAE-based index J of eq. (2.75); see :func:`deadtime.performance_index`."""
        from .indices import performance_index

        return performance_index(self, t_r=t_r, t_p=t_p, L=L, per_sample=per_sample)

    def plot(self, axes=None, label=None, show_limits=True, shade=False):
        """Output (top) and control (bottom) against time; returns the two axes.

        ``shade=True`` shades the samples at which a limit was active on the
        control axis (:func:`shade_active`).
        """
        import matplotlib.pyplot as plt

        if axes is None:
            _, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
        ax_y, ax_u = axes
        if not ax_y.lines:
            ax_y.step(self.t, self.r, where="post", color="0.5", ls="--", lw=1, label="r")
        ax_y.plot(self.t, self.y, label=label or "y")
        (line,) = ax_u.step(self.t, self.u_applied, where="post", label=(label or "u") + " applied")
        wanted = self.u_unconstrained
        if np.any(np.abs(wanted - self.u_applied) > 1e-12 * np.maximum(1.0, np.abs(wanted))):
            ax_u.step(self.t, wanted, where="post", color=line.get_color(), ls=":", lw=1,
                      label=(label or "u") + " wanted")
        if shade:
            shade_active(ax_u, self)
        if show_limits:
            for ax, lim in ((ax_u, self.limits.u), (ax_y, self.limits.y)):
                if lim is not None:
                    for v in lim:
                        if np.isfinite(v):
                            ax.axhline(v, color="tab:red", lw=0.8, ls="-.")
        label_time_axes(axes)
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


def label_time_axes(axes):
    """Labels, grid and legends of an (output, control) pair of time axes (shared by the plots)."""
    ax_y, ax_u = axes
    ax_y.set_ylabel("output")
    ax_u.set_ylabel("control")
    ax_u.set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")


def _n_samples(t_end, Ts):
    if isinstance(t_end, bool) or not isinstance(t_end, numbers.Real) or not np.isfinite(t_end) or t_end <= 0:
        raise ValueError(f"t_end must be a finite number > 0 (seconds), got {t_end!r}")
    n = int(np.floor(t_end / Ts + 1e-9)) + 1
    if n > 5_000_000:
        raise ValueError(f"t_end/Ts gives {n} samples; at most 5,000,000 are allowed")
    return n


def simulate(plant, controller, t_end, r=1.0, q=None, noise_var=0.0, seed=None, limits=None, Ts=None):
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

    Returns
    -------
    SimResult
    """
    P = as_delayed_tf(plant)
    for name in ("compute", "update"):
        if not callable(getattr(controller, name, None)):
            raise TypeError(f"controller has no {name}() method; see deadtime.Controller for the protocol")
    ctrl_ts = getattr(controller, "Ts", None)
    if Ts is None:
        if ctrl_ts is None:
            raise ValueError("the controller has no Ts attribute; pass Ts=")
        Ts = ctrl_ts
    Ts = _check_ts(Ts)
    if ctrl_ts is not None and abs(float(ctrl_ts) - Ts) > 1e-9 * Ts:
        raise ValueError(f"Ts={Ts} differs from the controller's Ts={ctrl_ts}")
    n = _n_samples(t_end, Ts)
    if isinstance(noise_var, bool) or not isinstance(noise_var, numbers.Real) or not np.isfinite(noise_var) \
            or noise_var < 0:
        raise ValueError(f"noise_var must be a finite number >= 0, got {noise_var!r}")
    if limits is None:
        limits = getattr(controller, "limits", None)
        if not isinstance(limits, Limits):
            limits = Limits()
    elif not isinstance(limits, Limits):
        raise TypeError(f"limits must be a deadtime.Limits, got {type(limits).__name__}")

    t = np.arange(n) * Ts
    r_arr = as_signal_array(r, t, "r")
    q_arr = as_signal_array(q, t, "q")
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
    for k in range(n):
        v = w[k - m] if k - m >= 0 else 0.0           # input switching in at t_k + theta
        v_old = w[k - m - 1] if k - m - 1 >= 0 else 0.0  # input held over [t_k, t_k + theta)
        yk = D * (v_old if frac else v)
        for i in range(nx):
            yk += c[i] * x[i]
        y[k] = yk
        uk = compute(r_list[k], yk + noise_list[k])
        try:
            uk = float(uk)
        except (TypeError, ValueError):
            raise TypeError(f"controller.compute returned {type(uk).__name__} at sample {k}; expected a number")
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
    return SimResult(t=t, r=r_arr, y=y, y_meas=y + noise, u=u_w, u_applied=u_a, q=q_arr, Ts=Ts, limits=limits,
                     u_unconstrained=u_unc, active=np.array(active, dtype="<U6"))
