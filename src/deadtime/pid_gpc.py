"""The PI/PID equivalent to a GPC with ``Nu = 2``, and its control signal governor (thesis section 5.3).

For a first-order model without dead time, ``b0 z^-1/(1 + a1 z^-1)`` (eq. 5.42),
the unconstrained GPC law (eq. 5.38)

``Δu(k) = l_y1 y(k) + ... + l_u1 Δu(k-1) + ... + (sum v_i) r(k)``

is a 2DOF PI (eqs. 5.43-5.45); for a second-order model (eq. 5.46) it is a
2DOF PID with a filtered derivative (eqs. 5.47-5.48). The second row of the
same law predicts the unconstrained *next* increment ``Δu_UC(k+1)``
(eqs. 5.49-5.51), and the :class:`deadtime.CSG` turns the pair into the
constrained GPC's move (Figs. 36-37). :func:`pid_from_gpc` computes all of it
from the GPC tuning; :meth:`GPCPID.controller` builds the loop for
:func:`deadtime.simulate`, and the alternatives of Fig. 38 for comparison.

With ``pid_from_gpc(..., disturbance=...)`` (issue 17) both rows of the law
gain the feedforward terms of a measured disturbance, taken from the GPC
with the same disturbance model (:class:`deadtime.GPC`), so that PI/PID +
predictor + CSG is still the constrained GPC move by move.
"""

from __future__ import annotations

import numpy as np

from .antiwindup import BackCalculationPID
from .controller import DiscreteController, LinearController
from .csg import CSG, csg_constants
from .gpc import GPC
from .limits import Limits, limit_code

__all__ = ["GPCPID", "GPCPIDController", "pid_from_gpc"]


def pid_from_gpc(model, N, lam, Nu=2, *, delta=1.0, Ts=None, disturbance=None):
    """The PI/PID, reference filter, predictor and CSG constants of a GPC with ``Nu = 2``.

    Parameters
    ----------
    model : DiscreteModel, or a continuous plant (then ``Ts`` is required)
        First order (``na = 1``, ``nb = 0``) or second order (``na = 2``,
        ``nb = 1``), without dead time (eqs. 5.42 and 5.46); a continuous
        plant is sampled with a ZOH.
    N : int
        Prediction horizon.
    lam : float
        Weight of the control increments (``>= 0``; 0 is allowed, as in section 5.4).
    Nu : int
        Control horizon; must be 2 (the CSG solves the constrained problem for two moves).
    delta : float
        Weight of the tracking errors (``> 0``; default 1).
    Ts : float, optional
        Sampling period (seconds, > 0); required for a continuous plant,
        taken from a discrete model otherwise.
    disturbance : None, "input", (b_v, d_v) or a model, optional
        A measured disturbance for feedforward, as in :class:`deadtime.GPC`
        (``"input"``: a load at the plant input). Both rows of the law gain
        its terms (``l_v`` and ``lv_tilde``), so the PI/PID + predictor + CSG
        stays the constrained GPC with the same disturbance model. Default
        None: no feedforward (the controller of the thesis).

    Returns
    -------
    GPCPID

    Raises
    ------
    ValueError
        If ``Nu != 2``, the model has dead time (``d != 0``) or its order is
        neither (1, 0) nor (2, 1).

    Examples
    --------
    >>> import deadtime as dt
    >>> d = dt.pid_from_gpc(dt.DelayedTF([2.0], [1, 12, 24]), N=10, lam=0.0, Ts=0.02)   # section 5.4
    >>> print(f"K_du = {d.K_du:.3f}, K_u = {d.K_u:.4f}, lu1_tilde = {d.lu1_tilde:.4f}")
    K_du = 1.221, K_u = 0.2575, lu1_tilde = 0.2684

    With a load measured at the plant input the law gains the feedforward
    ``l_v0 Δv(k) + l_v1 Δv(k-1)``; here ``l_v = [-1, l_u1]``, so that
    ``FF(z) = -1``: the unconstrained PID subtracts the measured load.

    >>> f = dt.pid_from_gpc(dt.DelayedTF([2.0], [1, 12, 24]), N=10, lam=0.0, Ts=0.02, disturbance="input")
    >>> print(f"{f.l_v[0]:.4f} {f.l_v[1]:.4f} {f.l_u[0]:.4f}")
    -1.0000 -0.7424 -0.7424
    >>> num, den = f.feedforward
    >>> print(f"{num.sum() / den.sum():.6f}")
    -1.000000

    The predictor's feedforward weighs ``Δv(k-1)`` as it weighs ``Δu(k-1)``
    (``lu1_tilde``) and ``Δv(k)`` not at all: a load at the input acts like
    a past move.

    >>> print(f"{abs(f.lv_tilde[0]) < 1e-12} {f.lv_tilde[1]:.4f} {f.lu1_tilde:.4f}")
    True 0.2684 0.2684
    """
    if Nu != 2:
        raise ValueError(f"Nu must be 2: the control signal governor solves the constrained GPC for Nu = 2, got {Nu!r}")
    g = GPC(model, N, Nu=2, lam=lam, delta=delta, Ts=Ts, disturbance=disturbance)
    m = g.model
    if m.d != 0:
        raise ValueError(
            f"the model has a dead time of {m.d} samples: the PI/PID form of eqs. 5.42-5.48 needs d = 0 (with "
            "dead time the GPC law also uses the d past increments inside the dead time)"
        )
    order = (g.na, g.nb)
    if order not in ((1, 0), (2, 1)):
        raise ValueError(
            f"the PI/PID form needs a first-order model (na = 1, nb = 0, eq. 5.42) or a second-order one (na = 2, "
            f"nb = 1, eq. 5.46); got na = {g.na}, nb = {g.nb}"
        )
    return GPCPID(g)


class GPCPID:
    """The result of :func:`pid_from_gpc` (see there). All values are computed from the unrounded model.

    Attributes
    ----------
    gpc : GPC
        The unconstrained GPC the PI/PID reproduces.
    kind : "PI" or "PID"
    Kp, Ki, Kd, alpha : float
        Gains of eq. 5.45 (PI: ``Kd = alpha = 0``) or 5.48, for
        ``C = Kp + Ki Ts/(1 - z^-1) + Kd/(alpha + Ts/(1 - z^-1))`` (eq. 5.47).
    l_y, l_u, v : arrays
        Coefficients of the first row of the law (eq. 5.39); ``v_sum = sum(v)``.
    ly_tilde, lu1_tilde, v_tilde : array, float, float
        The predictor of ``Δu_UC(k+1)`` (eqs. 5.49-5.51): ``ly_tilde`` are the
        coefficients of ``l~_y(z^-1)``, ``lu1_tilde`` is 0 for a PI.
    K_du, K_u : float
        CSG gains of eq. 5.34.
    C, F : (num, den) in powers of z^-1
        Feedback controller (eq. 5.41) and reference filter (eq. 5.40).
    l_v, lv_tilde : ndarray
        Feedforward coefficients of the two rows (the measured disturbance's
        increments ``[Δv(k), Δv(k-1), ...]``, see :class:`deadtime.GPC`):
        ``Δu_UC(k)`` of eq. 5.38 gains ``l_v . v_1`` and ``Δu_UC(k+1)`` of
        eq. 5.49 gains ``lv_tilde . v_1``. Empty without a disturbance model.
    feedforward : (num, den) in powers of z^-1, or None
        ``u_ff = FF(z) v`` of the unconstrained law (:meth:`deadtime.GPC.feedforward`);
        None without a disturbance model.

    Parameters
    ----------
    gpc : GPC
        An unconstrained GPC with ``Nu = 2`` on a first- or second-order
        model without dead time (:func:`pid_from_gpc` checks this and is the
        usual way to build the object).

    Examples
    --------
    The DC motor of section 5.4: the controller and filter of eq. 5.54,
    ``C = 4085 (1 - 1.256 z^-1 + 0.419 z^-2)/((1 - z^-1)(1 + 0.742 z^-1))``
    and ``F = 0.1633/(1 - 1.256 z^-1 + 0.419 z^-2)``:

    >>> import deadtime as dt
    >>> d = dt.pid_from_gpc(dt.DelayedTF([2.0], [1, 12, 24]), N=10, lam=0.0, Ts=0.02)
    >>> d.kind
    'PID'
    >>> num, den = d.C
    >>> print(f"{num[0]:.1f}", (num / num[0]).round(3).tolist(), den.round(3).tolist())
    4085.4 [1.0, -1.256, 0.419] [1.0, -0.258, -0.742]
    >>> fnum, fden = d.F
    >>> print(f"{fnum[0] / fden[0]:.4f}")
    0.1633
    """

    def __init__(self, gpc):
        self.gpc = g = gpc
        self.Ts = g.Ts
        self.H = g.H
        # first row of the law (eq. 5.39): the GPC's own coefficients
        self.l_y, self.l_u, self.v = g.l_y, g.l_u, g.v
        self.v_sum = float(self.v.sum())
        # second row (eq. 5.50): the same construction with the second row of the gain K = M^-1 G' Q_delta
        k2 = g.K[1]
        self.ly_tilde = -k2 @ g.S
        self.lu1_tilde = float(-k2 @ g.F[:, 0]) if g.F.shape[1] else 0.0
        self.v_tilde = float(k2.sum())
        # feedforward (disturbance model only): the same rows applied to the disturbance's matrix Fv
        self.l_v = g.l_v
        self.lv_tilde = -k2 @ g.Fv if g.Fv.shape[1] else np.zeros(0)
        self.feedforward = g.feedforward() if g.disturbance_model is not None else None
        ly, lu = self.l_y, self.l_u
        Ts = self.Ts
        if g.na == 1:
            self.kind = "PI"
            self.Kp = float(ly[1])                                             # eq. 5.45
            self.Ki = float((-ly[0] - ly[1]) / Ts)
            self.Kd = 0.0
            self.alpha = 0.0
        else:
            self.kind = "PID"
            l1, l2, l3 = (float(v) for v in ly)
            u1 = float(lu[0])
            self.Kp = (l2 + 2 * l3 + u1 * (l1 - l3)) / (u1 - 1) ** 2             # eq. 5.48
            self.Ki = (l1 + l2 + l3) / (Ts * (u1 - 1))
            self.Kd = Ts * (u1 ** 2 * l1 + u1 * l2 + l3) / (u1 - 1) ** 3
            self.alpha = u1 * Ts / (1 - u1)
        self.C = (-ly, np.polynomial.polynomial.polymul([1.0, -1.0], np.concatenate([[1.0], -lu])))   # eq. 5.41
        self.F = (np.array([-self.v_sum]), ly.copy())                                                   # eq. 5.40
        k = csg_constants(g.H)
        self.K_du, self.K_u = float(k["K_du"]), float(k["K_u"])

    def pid_polynomials(self):
        """``Kp + Ki Ts/(1 - z^-1) + Kd/(alpha + Ts/(1 - z^-1))`` (eq. 5.47) as (num, den) in z^-1."""
        P = np.polynomial.polynomial
        Ts = self.Ts
        num = P.polyadd(self.Kp * np.array([1.0, -1.0]), [self.Ki * Ts])
        den = np.array([1.0, -1.0])
        if self.kind == "PID":
            # Kd (1 - z^-1) / ((alpha + Ts) - alpha z^-1)
            dd = np.array([self.alpha + Ts, -self.alpha])
            num = P.polyadd(P.polymul(num, dd), P.polymul(self.Kd * np.array([1.0, -1.0]), den))
            den = P.polymul(den, dd)
        return num / den[0], den / den[0]

    def controller(self, limits=None, handling="csg", method="exact", Tt=1.0):
        """A controller for :func:`deadtime.simulate`.

        Parameters
        ----------
        limits : Limits, optional
            Magnitude (``u``) and increment (``du``) limits; output limits are
            not handled by the CSG and are refused.
        handling : {"csg", "clip", "bc", None}
            How the limits are handled (the cases of Fig. 38):
            ``"csg"``: PI/PID + predictor + CSG (Figs. 36-37), the constrained
            GPC's move; ``"clip"``: the unconstrained incremental law clipped
            to the limits (``Δu = sat(Δu_UC(k))``, eq. 5.28 alone);
            ``"bc"``: the PID of eq. 5.47 with back-calculation (tracking
            time ``Tt``); None: the linear 2DOF controller, which winds up.
        method : {"exact", "thesis"}
            The CSG's method (``handling="csg"`` only).
        Tt : float
            Tracking time of back-calculation (seconds, ``>= Ts``;
            ``handling="bc"`` only); default 1 s, as in section 5.4.

        Returns
        -------
        GPCPIDController or LinearController
            A :class:`GPCPIDController` for "csg" and "clip", a
            :class:`deadtime.LinearController` for "bc" and None (its
            ``limits`` are those of the actuator in :func:`deadtime.simulate`).

        Raises
        ------
        ValueError
            For output limits or an unknown ``handling``, and for "bc" or None
            with a disturbance model (their linear forms have no feedforward
            input; "csg" and "clip" take the measured disturbance through
            :meth:`GPCPIDController.set_disturbance`).

        Examples
        --------
        The four loops of Fig. 38 on a step of 0.5 (section 5.4 limits): the
        peak of the output within 1 s.

        >>> import deadtime as dt
        >>> plant = dt.DelayedTF([2.0], [1, 12, 24])
        >>> d = dt.pid_from_gpc(plant, N=10, lam=0.0, Ts=0.02)
        >>> lim = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
        >>> for handling in ("csg", "clip", "bc", None):
        ...     res = dt.simulate(plant, d.controller(lim, handling=handling), 1.0, r=0.5)
        ...     print(handling, f"{res.y.max():.3f}")
        csg 0.522
        clip 0.616
        bc 0.899
        None 0.972
        """
        limits = Limits.coerce(limits)
        if limits.y is not None:
            raise ValueError("the CSG handles magnitude and increment limits only; output limits are not supported")
        if self.feedforward is not None and handling not in ("csg", "clip"):
            raise ValueError(f"handling={handling!r} has no feedforward input: with a disturbance model use "
                             "handling='csg' or 'clip' (or build the design without disturbance=)")
        if handling in ("csg", "clip"):
            return GPCPIDController(self, limits, governor=handling, method=method)
        if handling is None:
            c = LinearController(self.C, Ts=self.Ts, F=self.F)
            c.limits = limits
            return c
        if handling == "bc":
            return _back_calculation_controller(self, limits, Tt)
        raise ValueError(f"handling must be 'csg', 'clip', 'bc' or None, got {handling!r}")

    def __repr__(self):
        return (f"GPCPID({self.kind}: Kp={self.Kp:.4g}, Ki={self.Ki:.4g}, Kd={self.Kd:.4g}, alpha={self.alpha:.4g}; "
                f"K_du={self.K_du:.4g}, K_u={self.K_u:.4g})")


def _back_calculation_controller(design, limits, Tt):
    """The PID of eq. 5.47 (eq. 2.52 with backward differences) with back-calculation."""
    law = BackCalculationPID(design.Kp, design.Ki, design.Kd, design.alpha, design.Ts, Tt=Tt, method="backward")
    return LinearController(design.pid_polynomials(), Ts=design.Ts, F=design.F, limits=limits, law=law)


class GPCPIDController(DiscreteController):
    """PI/PID + predictor + control signal governor (Figs. 36-37), built by :meth:`GPCPID.controller`.

    At each sample: the PI/PID in incremental form gives ``Δu_UC(k)``
    (eq. 5.38), the predictor ``Δu_UC(k+1)`` (eq. 5.49), and the governor
    the move ``Δu*(k)``; ``u(k) = u(k-1) + Δu*(k)``. The memories hold the
    *applied* increments, as the GPC's do.

    After each :meth:`compute`: ``du_uc`` is the pair
    ``(Δu_UC(k), Δu_UC(k+1))``, ``u_unconstrained = u(k-1) + Δu_UC(k)`` and
    ``active_limit`` names the limit the move sits on ("u_max", "du_min",
    ..., "u_next" when the CSG moved ``Δu(k)`` only because ``Δu_UC(k+1)``
    violates a limit, or "").

    Parameters
    ----------
    design : GPCPID
        The PI/PID, predictor and constants (:func:`pid_from_gpc`).
    limits : Limits or None
        Magnitude (``u``) and increment (``du``) limits; either may be None
        (None: no limits).
    governor : {"csg", "clip"}, optional
        "csg" (default): the constrained GPC's move by the :class:`deadtime.CSG`;
        "clip": ``Δu_UC(k)`` clipped into the limits (eq. 5.28 alone).
    method : {"exact", "thesis"}, optional
        The CSG's method (see :class:`deadtime.CSG`; "csg" only).

    Notes
    -----
    With a disturbance model in the design (``pid_from_gpc(...,
    disturbance=...)``) the loop gives the measured ``v(k)`` to
    :meth:`set_disturbance` before each :meth:`compute`; both
    ``Δu_UC(k)`` and ``Δu_UC(k+1)`` gain their feedforward terms, and the
    governor's move is the constrained GPC's with the same disturbance model.
    :func:`deadtime.simulate` does not pass a measured disturbance yet: wrap
    the controller so that its ``compute`` first calls ``set_disturbance``
    with the load of that sample (see ``tests/test_feedforward.py``).

    Examples
    --------
    With the CSG the PID of section 5.4 applies the constrained GPC's moves
    (here to rounding), without a QP solver:

    >>> import numpy as np
    >>> import deadtime as dt
    >>> plant = dt.DelayedTF([2.0], [1, 12, 24])
    >>> lim = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
    >>> pid = dt.pid_from_gpc(plant, N=10, lam=0.0, Ts=0.02).controller(lim)
    >>> gpc = dt.GPC(plant, 10, Nu=2, lam=0.0, Ts=0.02, limits=lim)
    >>> a = dt.simulate(plant, pid, 1.0, r=0.5)
    >>> b = dt.simulate(plant, gpc, 1.0, r=0.5)
    >>> pid, bool(np.max(np.abs(a.u - b.u)) < 1e-8)
    (GPCPIDController(PID, governor='csg', method='exact', Ts=0.02), True)

    One sample by hand: the unconstrained law wants a jump of about 334, the
    increment limit allows 1:

    >>> pid.reset()
    >>> u = pid.compute(0.5, 0.0)
    >>> pid.update(u)
    >>> print(u, f"{pid.du_uc[0]:.1f}", pid.active_limit)
    1.0 333.5 du_max

    Feedforward of a load of 5 measured at the plant input, with the output
    and reference at zero and ``u(k-1) = 6``: the unconstrained law wants
    ``Δu = -5`` at once, the increment limit allows -1:

    >>> ff = dt.pid_from_gpc(plant, N=10, lam=0.0, Ts=0.02, disturbance="input").controller(lim)
    >>> ff.reset()
    >>> ff.u_prev = 6.0
    >>> ff.set_disturbance(5.0)
    >>> u = ff.compute(0.0, 0.0)
    >>> print(f"{ff.du_uc[0]:.4f} {u:.4f}", ff.active_limit)
    -5.0000 5.0000 du_min
    """

    def __init__(self, design, limits, governor="csg", method="exact"):
        super().__init__(design.Ts)
        self.design = design
        self.limits = limits = Limits.coerce(limits)
        self.governor = governor
        du = limits.du
        u = limits.u
        self.csg = CSG(design.H, du_limits=du, u_limits=u, method=method) if governor == "csg" else None
        self._dlo, self._dhi = du if du is not None else (-np.inf, np.inf)
        self._ulo, self._uhi = u if u is not None else (-np.inf, np.inf)
        self._ly = [float(v) for v in design.l_y]
        self._lyt = [float(v) for v in design.ly_tilde]
        self._lu1 = float(design.l_u[0]) if design.l_u.size else 0.0
        self._lv = [float(v) for v in design.l_v]              # feedforward (empty: none)
        self._lvt = [float(v) for v in design.lv_tilde]
        self.reset()

    @property
    def measures_disturbance(self):
        """True when the design has a disturbance model, so that :meth:`set_disturbance` is taken."""
        return bool(self._lv)

    def set_disturbance(self, v):
        """Give the measured disturbance ``v(k)`` for the next :meth:`compute` (held when not called).

        Parameters
        ----------
        v : float
            The measured disturbance, in the units of the design's disturbance
            model (``"input"``: the load added to ``u``).

        Raises
        ------
        ValueError
            Without a disturbance model in the design, or for a non-finite ``v``.
        """
        if not self._lv:
            raise ValueError("this controller has no feedforward: design it with pid_from_gpc(..., disturbance=...)")
        v = float(v)
        if not np.isfinite(v):
            raise ValueError(f"the measured disturbance v must be finite, got {v!r}")
        self.disturbance = v

    def reset(self):
        """Back to rest: zero past outputs, increments and control."""
        self._y = [0.0] * len(self._ly)
        self._du_prev = 0.0
        self.u_prev = 0.0
        self.u_unconstrained = 0.0
        self.active_limit = ""
        self.du_uc = (0.0, 0.0)
        self.disturbance = 0.0
        self._v_last = 0.0
        self._dv = [0.0] * len(self._lv)

    def compute(self, r, y):
        """Control ``u(k) = u(k-1) + Δu*(k)``, from ``Δu_UC(k)`` (eq. 5.38) and ``Δu_UC(k+1)`` (eq. 5.49).

        With feedforward both gain the terms of the measured disturbance
        (``l_v`` and ``lv_tilde`` applied to ``[Δv(k), Δv(k-1), ...]``, with
        ``v(k)`` from :meth:`set_disturbance`).

        Parameters
        ----------
        r : float
            Reference ``r(k)`` (taken as constant over the horizon).
        y : float
            Measured output ``y(k)``.

        Returns
        -------
        float
            The control to send, inside the limits.
        """
        yh = self._y
        yh.pop()
        yh.insert(0, float(y))
        d = self.design
        du0 = d.v_sum * r + self._lu1 * self._du_prev          # eq. 5.38
        du1 = d.v_tilde * r + d.lu1_tilde * self._du_prev      # eq. 5.49
        for c0, c1, v in zip(self._ly, self._lyt, yh):
            du0 += c0 * v
            du1 += c1 * v
        if self._lv:                                          # feedforward: eq. 5.38 and 5.49 with Fv
            dv = self._dv
            dv.pop()
            dv.insert(0, self.disturbance - self._v_last)
            self._v_last = self.disturbance
            for c0, c1, w in zip(self._lv, self._lvt, dv):
                du0 += c0 * w
                du1 += c1 * w
        self.du_uc = (du0, du1)
        self.u_unconstrained = self.u_prev + du0
        up = self.u_prev
        if self.csg is not None:
            du = self.csg.step(du0, du1, up)
        else:                                                 # clipping, eq. 5.28
            lo = max(self._dlo, self._ulo - up)
            hi = min(self._dhi, self._uhi - up)
            du = lo if du0 < lo else (hi if du0 > hi else du0)
        self.active_limit = self._which(du, du0, up)
        return up + du

    def _which(self, du, du0, up):
        if abs(du - du0) <= 1e-12 * max(1.0, abs(du0)):
            return ""
        code = limit_code(up + du, du, self.limits, tol=1e-9)
        return code or ("u_next" if self.governor == "csg" else "")

    def update(self, u_applied):
        """Record the applied control; the next sample's ``Δu(k-1)`` and ``u(k-1)`` come from it.

        Parameters
        ----------
        u_applied : float
            The control ``u_r(k)`` the actuator really applied.
        """
        self._du_prev = float(u_applied) - self.u_prev
        self.u_prev = float(u_applied)

    def __repr__(self):
        m = f", method={self.csg.method!r}" if self.csg is not None else ""
        ff = ", feedforward" if self._lv else ""
        return f"GPCPIDController({self.design.kind}, governor={self.governor!r}{m}{ff}, Ts={self.Ts:g})"
