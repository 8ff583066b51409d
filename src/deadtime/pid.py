"""The series PID of eq. (2.17) and its tuning from the filtered Smith predictor.

``C_PID(s) = kc (1 + s Ti)(1 + s Td) / (s Ti (1 + s alpha Td))``

with a reference filter ``F(s) = (1 + s Tr)/(1 + s Ti)`` (eq. 2.11 with the
PID's ``Ti``), which cancels the PID zero at ``-1/Ti`` from the set-point
response. :func:`pid_from_fsp` fills the four parameters from ``T0`` by the
low-frequency approximation of the FSP (Normey-Rico and Guzmán 2013; thesis
eqs. 2.16-2.20): the dead time of the equivalent controller (eq. 2.12) is
replaced by its first-order Padé approximant, which leaves ``Td = L/2`` and
makes ``Ti`` equal to the Padé-based ``beta`` of the FSP's robustness filter.

:meth:`SeriesPID.controller` discretizes the PID and its filter with Tustin's
method (as the CSPS tool does) into a controller for :func:`deadtime.simulate`.
"""

from __future__ import annotations

import numpy as np

from .antiwindup import BackCalculationPID, check_scheme
from .controller import LinearController
from .fsp import first_order_model, lead_lag, tuning_arithmetic
from .mapping import ConstraintMapping
from .validation import check_nonnegative, check_nonzero, check_positive, check_sampling_period

__all__ = ["SeriesPID", "PIDController", "pid_from_fsp"]


class SeriesPID:
    """A continuous series PID with a derivative filter and a reference filter (eq. 2.17).

    Parameters
    ----------
    kc : float
        Proportional gain (non-zero; negative for a plant with negative gain).
    Ti : float
        Integral time (seconds, > 0).
    Td : float
        Derivative time (seconds, >= 0; 0 gives a PI).
    alpha : float
        Derivative filter factor: the filter pole is at ``-1/(alpha Td)`` (> 0).
    Tr : float or None
        Zero of the reference filter ``F = (1 + s Tr)/(1 + s Ti)``; ``None``
        means no reference filter (``F = 1``).

    ``dt`` is 0 (a continuous controller), so ``margins(pid, plant)`` works.

    Examples
    --------
    The same PID in parallel form (exact, eq. 2.52 before sampling): with
    ``tau = alpha Td = 0.05`` s, ``Kp = kc (Ti + Td - tau)/Ti = 1.225`` and
    ``Ki = kc/Ti = 0.5``. At high frequency the gain tends to ``kc/alpha = 10``:

    >>> import deadtime as dt
    >>> pid = dt.SeriesPID(kc=1.0, Ti=2.0, Td=0.5, alpha=0.1, Tr=1.0)
    >>> {k: round(v, 6) for k, v in pid.parallel().items()}
    {'Kp': 1.225, 'Ki': 0.5, 'Kd': 0.43875, 'Tf': 0.05}
    >>> print(f"{abs(pid.freqresp(1e6)):.4f}")
    10.0000
    """

    dt = 0.0

    def __init__(self, kc, Ti, Td, alpha, Tr=None):
        self.kc = check_nonzero("kc", kc)
        self.Ti = check_positive("Ti", Ti)
        self.Td = check_nonnegative("Td", Td)
        self.alpha = check_positive("alpha", alpha)
        self.Tr = None if Tr is None else check_nonnegative("Tr", Tr)

    # ------------------------------------------------------------ responses
    def __call__(self, s):
        """``C_PID(s)`` of eq. 2.17 at complex ``s``.

        Parameters
        ----------
        s : complex or array_like
            Points of the complex plane (rad/s).

        Returns
        -------
        numpy.ndarray of complex
        """
        s = np.asarray(s, dtype=complex)
        return (self.kc * (1 + s * self.Ti) * (1 + s * self.Td)
                / (s * self.Ti * (1 + s * self.alpha * self.Td)))

    def freqresp(self, w):
        """Frequency response ``C_PID(jw)`` of eq. 2.17.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies (rad/s, >= 0; 0 gives the integrator's infinity).

        Returns
        -------
        numpy.ndarray of complex
            With the shape of ``w``.

        Examples
        --------
        At ``w = 1`` rad/s, ``C(j) = (1 + 2j)(1 + 0.5j)/(2j (1 + 0.05j)) = 1.25/(1 + 0.05j)``:

        >>> import deadtime as dt
        >>> print(f"{complex(dt.SeriesPID(1.0, 2.0, 0.5, 0.1).freqresp(1.0)):.4f}")
        1.2469-0.0623j
        """
        return self(1j * np.asarray(w, dtype=float))

    def characteristic_frequencies(self):
        """Corner frequencies (rad/s) of the PID, for the frequency grid of :func:`deadtime.margins`."""
        times = [self.Ti, self.Td, self.alpha * self.Td]
        return [1.0 / t for t in times if t > 0]

    def reference_filter(self, s):
        """``F(s) = (1 + s Tr)/(1 + s Ti)`` (eq. 2.11) at complex ``s``; 1 without a reference filter.

        Parameters
        ----------
        s : complex or array_like
            Points of the complex plane (rad/s); ``1j * w`` for a frequency response.

        Returns
        -------
        complex or numpy.ndarray of complex

        Examples
        --------
        Unit static gain; at high frequency ``Tr/Ti``:

        >>> import deadtime as dt
        >>> pid = dt.SeriesPID(kc=1.0, Ti=2.0, Td=0.5, alpha=0.1, Tr=1.0)
        >>> print(f"{abs(pid.reference_filter(0.0)):.4f} {abs(pid.reference_filter(1e6j)):.4f}")
        1.0000 0.5000
        """
        return lead_lag(s, self.Tr, self.Ti)

    def tf(self):
        """``(C_PID, F)`` as continuous python-control transfer functions (``F`` is None without a filter)."""
        import control

        num = self.kc * np.polymul([self.Ti, 1.0], [self.Td, 1.0])
        den = np.polymul([self.Ti, 0.0], [self.alpha * self.Td, 1.0])
        C = control.tf(np.trim_zeros(num, "f"), np.trim_zeros(den, "f"))
        F = None if self.Tr is None else control.tf([self.Tr, 1.0], [self.Ti, 1.0])
        return C, F

    def parallel(self):
        """The same PID in parallel form ``Kp + Ki/s + Kd s/(Tf s + 1)`` (eq. 2.52 before sampling).

        Returns a dict with ``Kp``, ``Ki``, ``Kd`` and ``Tf = alpha Td`` (the
        derivative filter time; eq. 2.52 calls it alpha). The conversion is
        exact: both forms have the same transfer function. ``Kd`` is negative
        when ``alpha > 1`` makes the "derivative" part a lag.
        """
        tau = self.alpha * self.Td
        Ki = self.kc / self.Ti
        Kp = self.kc * (self.Ti + self.Td - tau) / self.Ti
        Kd = self.kc * self.Td - Kp * tau
        return {"Kp": Kp, "Ki": Ki, "Kd": Kd, "Tf": tau}

    # ---------------------------------------------------------- discretized
    def controller(self, Ts, antiwindup=None, *, limits=None, mapping=None, Tt=None):
        """A discrete 2DOF controller ``u = C(z)[F(z) r - y]``, both blocks by Tustin's method.

        Parameters
        ----------
        Ts : float
            Sampling period (seconds).
        antiwindup : None, "IA", "BC", "ER" or "RG"
            Anti-windup scheme (section 2.3, :mod:`deadtime.antiwindup`).
            "BC" runs the PID in parallel form (:meth:`parallel`, each part
            by Tustin, so the unsaturated law is unchanged) with
            back-calculation of the integral part.
        limits : Limits, optional
            Limits the controller enforces itself (see :class:`deadtime.LinearController`).
        mapping : int or ConstraintMapping, optional
            Constraint mapping (section 3.2.1) for the output limits in
            ``limits``; an integer ``N`` builds it on the design model
            (``pid_from_fsp`` records it) with horizon ``N``.
        Tt : float, optional
            Tracking time of back-calculation, ``>= Ts`` (default
            ``sqrt(Ti Td)`` of this series PID, or ``Ti`` for a PI, after
            Åström and Hägglund, and at least ``Ts``).

        Returns
        -------
        PIDController

        Raises
        ------
        ValueError
            For an unknown scheme, ``Tt`` without ``antiwindup="BC"``, or
            ``mapping=N`` on a PID that was not designed by :func:`pid_from_fsp`.

        Examples
        --------
        Tustin's method maps ``z = inf`` to ``s = 2/Ts``, so the first control
        of a unit step is ``C(2/Ts) F(2/Ts)``; for the PID of case study
        3.1.2 at ``Ts = 0.1`` s that is ``0.2826 * 1.1338``:

        >>> import deadtime as dt
        >>> pid = dt.pid_from_fsp("exp(-2.7*s)/(0.62*s + 1)", T0=2.0)
        >>> c = pid.controller(0.1)
        >>> print(f"{c.compute(1.0, 0.0):.4f}")
        0.3204
        """
        import control

        antiwindup = check_scheme(antiwindup)
        if Tt is not None and antiwindup != "BC":
            raise ValueError("Tt (tracking time) is a parameter of back-calculation: use it with antiwindup='BC'")
        C, F = self.tf()
        Ts = check_sampling_period(Ts, "Ts")
        Cz = control.sample_system(C, Ts, method="tustin")
        Fz = None if F is None else control.sample_system(F, Ts, method="tustin")
        if mapping is not None and not hasattr(mapping, "bounds"):
            model = getattr(self, "model", None)
            if model is None:
                raise ValueError("mapping=N needs the design model (a PID from pid_from_fsp); otherwise pass "
                                 "mapping=ConstraintMapping(model, N)")
            mapping = ConstraintMapping(model.plant(), mapping, Ts=Ts)
        return PIDController(self, Cz, Ts, Fz, antiwindup=antiwindup, limits=limits, mapping=mapping, Tt=Tt)

    def __repr__(self):
        tr = "" if self.Tr is None else f", Tr={self.Tr:.4g}"
        return f"SeriesPID(kc={self.kc:.4g}, Ti={self.Ti:.4g}, Td={self.Td:.4g}, alpha={self.alpha:.4g}{tr})"


class PIDController(LinearController):
    """A :class:`SeriesPID` discretized by Tustin's method (see :meth:`SeriesPID.controller`).

    ``pid`` holds the continuous design; ``C`` and ``F`` the discrete blocks
    as python-control transfer functions in ``z``. With ``antiwindup="BC"``
    the law is a :class:`deadtime.antiwindup.BackCalculationPID` (``law``).
    Usually built by :meth:`SeriesPID.controller` rather than directly.

    Parameters
    ----------
    pid : SeriesPID
        The continuous design (its parallel form feeds back-calculation).
    C : control.TransferFunction (discrete) or (num, den) in powers of z^-1
        The discretized PID.
    Ts : float
        Sampling period (seconds, > 0).
    F : same types as ``C``, or None, optional
        The discretized reference filter (default: none).
    antiwindup : None, "IA", "BC", "ER" or "RG"
        Anti-windup scheme (section 2.3); "BC" replaces the law by a
        back-calculation PID in parallel form, discretized by Tustin.
    limits : Limits, optional
        Limits the controller enforces itself (see :class:`deadtime.LinearController`).
    mapping : ConstraintMapping, optional
        Constraint mapping (section 3.2.1) for the output limits.
    Tt : float, optional
        Tracking time of back-calculation (seconds, ``>= Ts``); default
        ``max(sqrt(Ti Td), Ts)``, or ``max(Ti, Ts)`` for a PI.

    Examples
    --------
    The PID of case study 3.1.2 with back-calculation: the default tracking
    time is ``sqrt(Ti Td) = sqrt(1.758 * 1.35)``:

    >>> import deadtime as dt
    >>> pid = dt.pid_from_fsp("exp(-2.7*s)/(0.62*s + 1)", T0=2.0)
    >>> c = pid.controller(0.1, antiwindup="BC")
    >>> c, type(c.law).__name__, round(c.law.Tt, 4)
    (PIDController(Ts=0.1, antiwindup='BC'), 'BackCalculationPID', 1.5406)
    """

    def __init__(self, pid, C, Ts, F=None, *, antiwindup=None, limits=None, mapping=None, Tt=None):
        self.pid = pid
        law = None
        if antiwindup == "BC":
            if Tt is None:        # Astrom and Hagglund's rule on the series times, at least one sample
                Tt = max(np.sqrt(pid.Ti * pid.Td) if pid.Td > 0 else pid.Ti, float(Ts))
            law = BackCalculationPID(**pid.parallel(), Ts=Ts, Tt=Tt, method="tustin")
            antiwindup = None
        super().__init__(C, Ts=Ts, F=F, antiwindup=antiwindup, limits=limits, mapping=mapping, law=law)
        self.C = C
        self.F = F


def pid_from_fsp(plant, T0, *, Tr=None):
    """Tune the series PID of eq. (2.17) from the FSP with closed-loop time constant ``T0``.

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str
        Stable ``K e^{-Ls}/(sT+1)``, integrating ``K e^{-Ls}/s`` or unstable
        ``K e^{-Ls}/(sT-1)`` model; the kind is read from its pole.
    T0 : float
        Desired closed-loop time constant (seconds, > 0).
    Tr : float, optional
        Zero of the reference filter (eq. 2.11); default ``T0``, which makes
        the nominal set-point response close to ``e^{-Ls}/(1 + s T0)``.

    Returns
    -------
    SeriesPID
        with ``Td = L/2`` and ``Ti``, ``kc``, ``alpha`` from eq. (2.18)
        (stable), (2.19) (integrating) or (2.20) (unstable); the attributes
        ``model`` and ``T0`` record the design.

    Examples
    --------
    >>> pid = pid_from_fsp("exp(-2.7*s)/(0.62*s + 1)", T0=2.0)     # case study 3.1.2
    >>> print(f"{pid.kc:.3f} {pid.Ti:.3f} {pid.Td:.2f} {pid.alpha:.3f}")
    0.356 1.758 1.35 1.306
    """
    T0 = check_positive("T0", T0)
    m = first_order_model(plant)
    K, L = m.K, m.L
    if L <= 0:
        raise ValueError("the plant has no dead time: the FSP-based PID (eqs. 2.17-2.20) needs L > 0")
    with tuning_arithmetic(m, T0):
        if m.kind == "stable":
            T = m.T
            Ti = T * (1 - (2 * T - L) * (T - T0) ** 2 / ((2 * T + L) * T ** 2))   # eq. 2.18
            den_k = L + 2 * T0 - Ti
            kc = Ti / (K * den_k) if den_k != 0 else np.inf
            den_a = L + T0 + L * Ti / (2 * T0) - T0 * L / (2 * T)
            alpha = T0 / den_a if den_a != 0 else np.inf
        elif m.kind == "integrating":
            Ti = 2 * T0 + L                                                       # eq. 2.19
            delta = T0 + 0.5 * L * (4 + L / T0)
            kc = (2 + L / T0) / (K * delta)
            alpha = T0 / delta
        else:
            T = m.T
            if L >= 2 * T:
                raise ValueError(
                    f"the PID of eq. (2.20) needs L < 2T for an unstable model (the Padé approximant of the "
                    f"FSP then has a valid series form); got L = {L:g}, T = {T:g}"
                )
            Ti = (T0 * (2 * T + T0) * (2 + L / T) + 2 * L * T) / (2 * T - L)       # eq. 2.20
            delta = T0 ** 2 - T * (L + T0 * (2 + T0 / T) - Ti)
            kc = Ti * T / (K * delta) if delta != 0 else np.inf
            alpha = T0 ** 2 / delta if delta != 0 else np.inf
    if not (np.isfinite(kc) and np.isfinite(alpha) and np.isfinite(Ti) and Ti > 0 and alpha > 0 and kc * K > 0):
        raise ValueError(
            f"T0 = {T0:g} gives no valid series PID for this {m.kind} model (Ti = {Ti:.4g}, "
            f"kc = {kc:.4g}, alpha = {alpha:.4g}); try a T0 closer to the dead time L = {L:g}"
        )
    pid = SeriesPID(kc, Ti, 0.5 * L, alpha, Tr=T0 if Tr is None else Tr)
    pid.model = m
    pid.T0 = T0
    return pid
