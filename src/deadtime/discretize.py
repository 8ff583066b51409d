"""Exact zero-order-hold discretization of plants with dead time.

The discrete model follows the thesis's convention (eq. 2.27, without the
noise term):

    A(z^-1) y(k) = z^-d B(z^-1) u(k-1),

    A(z^-1) = 1 + a_1 z^-1 + ... + a_na z^-na,
    B(z^-1) = b_0 + b_1 z^-1 + ... + b_nb z^-nb,

so the input-output transfer function is ``z^-(d+1) B(z^-1) / A(z^-1)``.

The zero-order hold is exact also when the dead time ``L`` is not a multiple
of the sampling period ``Ts``: writing ``L = m*Ts + theta`` with
``0 <= theta < Ts``, the input seen by the plant switches from ``u(k-m-1)``
to ``u(k-m)`` at ``t = k*Ts + theta``, and the fraction ``theta`` adds one
coefficient to ``B`` (the modified z-transform). Then ``d = m`` for strictly
proper plants.

Numerics: the polynomial form is the thesis's, and it is what GPC and the
other model-based controllers use. Like any transfer-function form it gets
ill-conditioned when many poles ``z = e^(p Ts)`` crowd near 1 (high order and a
small ``Ts``); :func:`simulate` therefore propagates the plant in state space
(:func:`zoh_state_space`), which stays exact to rounding errors.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import tf2ss

from .plants import as_delayed_tf
from .polynomials import evaluate_z, tf_to_z, z_to_tf
from .validation import check_integer, check_sampling_period

__all__ = ["DiscreteModel", "c2d", "zoh_state_space", "as_discrete_model", "IllConditionedModel"]

_FORM_RTOL = 1e-6     # relative accuracy the polynomial form must keep, or c2d warns


class IllConditionedModel(RuntimeWarning):
    """Warning: the polynomial form of a sampled model does not hold it to six digits (see :func:`c2d`).

    Parameters
    ----------
    *args : object
        As for any warning: the message, with the error and the frequency where it is largest.
    **kwargs
        None are accepted (the constructor is the built-in warning's).

    Examples
    --------
    >>> import warnings, deadtime as dt
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     G = dt.c2d("1/(s+1)^8", 0.01)
    >>> caught[0].category.__name__
    'IllConditionedModel'
    """

# A delay within this many sampling periods of a multiple of Ts counts as a multiple,
# so that 1.0 / 0.1 = 9.999999999999998 gives d = 10 rather than d = 9 plus a tiny fraction.
_DELAY_SNAP = 1e-9


@dataclass(frozen=True, eq=False)
class DiscreteModel:
    """Discrete model with dead time ``A(z^-1) y(k) = z^-d B(z^-1) u(k-1)`` (thesis eq. 2.27, eq. 2.23).

    This is the form every model-based controller of the package works with
    (Smith predictors, GPC, constraint mapping). The whole input-output
    transfer function is ``z^-(d+1) B(z^-1)/A(z^-1)``: the extra sample of
    delay is the "no instantaneous response" assumption of eq. 2.22, so
    ``d`` counts the samples of dead time *beyond* that one. The noise term
    of the CARIMA model (eq. 2.27) is not part of the object; GPC adds it.

    Usually built by :func:`c2d` from a continuous plant (exact ZOH) or by
    :meth:`from_tf` from a discrete python-control transfer function.

    Parameters
    ----------
    b : array_like
        Coefficients ``b_0, b_1, ..., b_nb`` of ``B(z^-1)`` (ascending powers
        of ``z^-1``), finite, not empty.
    a : array_like
        Coefficients ``a_0, a_1, ..., a_na`` of ``A(z^-1)``, finite, with
        ``a[0] != 0``. Both ``a`` and ``b`` are divided by ``a[0]``, so that
        the stored ``a[0]`` is 1.
    d : int
        Dead time in samples, ``d >= 0`` (an integer, not a bool).
    Ts : float
        Sampling period in seconds, ``> 0``.

    Attributes
    ----------
    b : ndarray
        Coefficients ``b_0, b_1, ...`` of ``B(z^-1)``.
    a : ndarray
        Coefficients ``1, a_1, a_2, ...`` of ``A(z^-1)`` (``a[0] == 1``).
    d : int
        Dead time in samples (``d >= 0``).
    Ts : float
        Sampling period in seconds.

    Examples
    --------
    The integrating plant ``e^-s/s`` sampled at 0.1 s is ``0.1 z^-10/(z - 1)``
    (eq. 3.30): ``B = 0.1``, ``A = 1 - z^-1`` and ``d = 10``, so a unit step
    applied at ``k = 0`` reaches the output at ``k = d + 1 = 11`` and then
    ramps by 0.1 per sample.

    >>> import deadtime as dt
    >>> G = dt.DiscreteModel(b=[0.1], a=[1.0, -1.0], d=10, Ts=0.1)
    >>> G.step_response(14).round(4).tolist()[9:]
    [0.0, 0.0, 0.1, 0.2, 0.3]
    >>> G.dcgain()
    inf

    The coefficients are normalised so that ``a[0] = 1``:

    >>> dt.DiscreteModel(b=[0.2], a=[2.0, -1.8], d=0, Ts=1.0)
    DiscreteModel(b=[0.1], a=[1, -0.9], d=0, Ts=1)
    """

    b: np.ndarray
    a: np.ndarray
    d: int
    Ts: float

    def __post_init__(self):
        b = np.atleast_1d(np.asarray(self.b, dtype=float))
        a = np.atleast_1d(np.asarray(self.a, dtype=float))
        if b.ndim != 1 or a.ndim != 1 or a.size == 0 or b.size == 0:
            raise ValueError("b and a must be non-empty 1-D coefficient arrays in powers of z^-1")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ValueError("b and a must be finite")
        if a[0] == 0:
            raise ValueError("a[0] must be non-zero (it is normalised to 1)")
        b, a = b / a[0], a / a[0]
        d = check_integer("d", self.d, low=0)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "d", d)
        object.__setattr__(self, "Ts", check_sampling_period(self.Ts))

    # ---------------------------------------------------------------- views
    @property
    def num(self):
        """Numerator of the whole transfer function in powers of z^-1 (delay included)."""
        return np.concatenate([np.zeros(self.d + 1), self.b])

    @property
    def den(self):
        """Denominator in powers of z^-1 (same as ``a``)."""
        return self.a

    def dcgain(self):
        """Static gain ``B(1)/A(1)`` (``inf`` for an integrating model)."""
        s = self.a.sum()
        if abs(s) <= 64 * np.finfo(float).eps * np.abs(self.a).sum():     # A(1) = 0 to rounding: an integrator
            return np.inf
        return self.b.sum() / s

    def freqresp(self, w):
        """Frequency response ``z^-(d+1) B/A`` at ``z = e^(j w Ts)``, dead time included.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies in rad/s, ``0 <= w <= pi/Ts`` is the useful
            range (above the Nyquist frequency the response repeats).

        Returns
        -------
        complex ndarray
            One value per frequency.

        Examples
        --------
        The ZOH model of ``e^(-0.5 s)/(s + 1)`` keeps the static gain 1 and,
        at 1 rad/s, nearly the continuous gain ``1/sqrt(2)``; its phase lags
        that of the continuous plant by about half a sample (the hold).

        >>> import numpy as np, deadtime as dt
        >>> G = dt.c2d(dt.fopdt(1.0, 1.0, 0.5), 0.1)
        >>> print(np.round(np.abs(G.freqresp([0.0, 1.0])), 4))
        [1.     0.7074]
        >>> print(f"{np.angle(G.freqresp(1.0)):.4f} vs {-np.pi / 4 - 0.5 - 0.05:.4f}")
        -1.3362 vs -1.3354
        """
        return evaluate_z(self.num, self.a, w, self.Ts)

    def step_response(self, n):
        """The first ``n`` samples of the unit step response, y(0) ... y(n-1).

        The step ``u(k) = 1`` for ``k >= 0`` is applied to the model at rest;
        the first ``d + 1`` samples are zero.

        Parameters
        ----------
        n : int
            Number of samples, ``>= 0``.

        Returns
        -------
        ndarray
            ``y(0), ..., y(n-1)``.

        Examples
        --------
        For a FOPDT sampled with a ZOH the step response after the dead time
        is ``1 - e^(-k Ts/T)``, here ``1 - e^(-0.1) = 0.0952`` after one sample:

        >>> import deadtime as dt
        >>> dt.c2d(dt.fopdt(1.0, 1.0, 0.5), 0.1).step_response(8).round(4).tolist()
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0952, 0.1813]
        """
        from scipy.signal import lfilter

        return lfilter(self.num, self.a, np.ones(int(n)))

    def to_tf(self):
        """Discrete python-control ``TransferFunction`` in ``z`` (``dt = Ts``)."""
        return z_to_tf(self.num, self.a, self.Ts)

    @classmethod
    def from_tf(cls, tf):
        """Build the model of eq. 2.27 from a discrete SISO python-control ``TransferFunction``.

        The transfer function must be strictly proper in ``z`` (at least one
        sample of delay), as the convention ``y(k) = z^-d B u(k-1)`` requires.
        The relative degree minus one becomes ``d``.

        Parameters
        ----------
        tf : control.TransferFunction
            Discrete (``tf.dt`` a sampling period in seconds), SISO, non-zero
            and strictly proper in ``z``.

        Returns
        -------
        DiscreteModel

        Raises
        ------
        TypeError
            If ``tf`` is not a python-control transfer function.
        ValueError
            If it is continuous, not SISO, zero or not strictly proper.

        Examples
        --------
        ``0.1/(z^3 - z^2)`` is ``z^-3 0.1/(1 - z^-1)``: relative degree 3, so ``d = 2``.

        >>> import control, deadtime as dt
        >>> dt.DiscreteModel.from_tf(control.tf([0.1], [1.0, -1.0, 0.0, 0.0], 0.1))
        DiscreteModel(b=[0.1], a=[1, -1], d=2, Ts=0.1)
        """
        import control

        if not isinstance(tf, control.TransferFunction):
            raise TypeError(f"expected a control.TransferFunction, got {type(tf).__name__}")
        if tf.ninputs != 1 or tf.noutputs != 1:
            raise ValueError("only SISO transfer functions are supported")
        if tf.dt is None or isinstance(tf.dt, bool) or tf.dt == 0:    # (1.0 == True: test bools by type)
            raise ValueError(f"expected a discrete transfer function with a sampling period, got dt={tf.dt}")
        if not np.any(tf.num[0][0]):
            raise ValueError("the transfer function is zero")
        try:
            num, den = tf_to_z(tf)                 # num starts with rel = deg den - deg num zeros
        except ValueError:                         # not causal
            num = den = None
        rel = 0 if num is None else int(np.flatnonzero(num)[0])
        if rel < 1:
            raise ValueError("the transfer function must be strictly proper in z (at least one sample of delay)")
        # (trailing zeros are zero coefficients of high powers of z^-1)
        return cls(b=np.trim_zeros(num[rel:], "b"), a=np.trim_zeros(den, "b"), d=rel - 1, Ts=tf.dt)

    def __repr__(self):
        fmt = lambda x: "[" + ", ".join(f"{v:.6g}" for v in x) + "]"  # noqa: E731
        return f"DiscreteModel(b={fmt(self.b)}, a={fmt(self.a)}, d={self.d}, Ts={self.Ts:g})"


def zoh_state_space(plant, Ts):
    """Matrices of the exact ZOH sampling of a plant with dead time, in state space.

    The dead time is split as ``L = m*Ts + theta`` with ``0 <= theta < Ts``.
    Inside one sampling period the held input switches from ``u(k-m-1)`` to
    ``u(k-m)`` at ``t = k*Ts + theta``, so the state update sees two held
    values, weighted by the integral of ``e^(A t) B`` over the two parts of
    the period (``Gamma1`` over the first ``theta`` seconds, ``Gamma0`` over
    the remaining ``Ts - theta``). This is the state-space form of the
    modified z-transform that :func:`c2d` turns into the polynomials of
    eq. 2.27; :func:`deadtime.simulate` propagates the plant with it.

    Returns ``(Phi, Gamma0, Gamma1, C, D, m, theta)`` such that, with ``v(k) = u(k-m)``,

        x(k+1) = Phi x(k) + Gamma0 v(k) + Gamma1 v(k-1)
        y(k)   = C x(k) + D v(k)      if theta == 0
        y(k)   = C x(k) + D v(k-1)    if theta > 0

    where ``L = m*Ts + theta``. ``y(k)`` is the plant output at ``t = k*Ts``.

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str
        The continuous plant (a string is read by :func:`deadtime.parse_plant`).
        The state-space realization is scipy's ``tf2ss`` of its rational part.
    Ts : float
        Sampling period in seconds, ``> 0``.

    Returns
    -------
    Phi : ndarray (n, n)
        ``e^(A Ts)``.
    Gamma0, Gamma1 : ndarray (n, 1)
        Input matrices of ``v(k)`` and ``v(k-1)`` (``Gamma1`` is zero when ``theta == 0``).
    C : ndarray (1, n)
        Output matrix.
    D : float
        Direct feedthrough of the rational part.
    m : int
        Whole samples of dead time.
    theta : float
        Remaining fraction of the dead time in seconds, ``0 <= theta < Ts``
        (a delay within ``1e-9 Ts`` of a multiple of ``Ts`` counts as a multiple).

    Examples
    --------
    ``e^(-0.25 s)/(s + 1)`` at ``Ts = 0.1`` s: ``m = 2`` whole samples and
    ``theta = 0.05`` s. ``Phi = e^(-Ts) = 0.904837``, the hold over the late
    part gives ``Gamma0 = 1 - e^(-0.05)`` and the early part
    ``Gamma1 = e^(-0.05) (1 - e^(-0.05))``; they add up to ``1 - e^(-Ts)``.

    >>> import deadtime as dt
    >>> Phi, G0, G1, C, D, m, theta = dt.zoh_state_space(dt.fopdt(1.0, 1.0, 0.25), 0.1)
    >>> m, round(theta, 12)
    (2, 0.05)
    >>> print(f"{Phi[0, 0]:.6f} {G0[0, 0]:.6f} {G1[0, 0]:.6f} {G0[0, 0] + G1[0, 0]:.6f}")
    0.904837 0.048771 0.046392 0.095163
    """
    P = as_delayed_tf(plant)
    Ts = check_sampling_period(Ts)
    ratio = P.delay / Ts
    m = int(np.floor(ratio + _DELAY_SNAP))
    theta = P.delay - m * Ts
    if theta < _DELAY_SNAP * Ts:
        theta = 0.0
    n = P.order
    if n == 0:
        Phi = np.zeros((0, 0))
        G0 = np.zeros((0, 1))
        G1 = np.zeros((0, 1))
        C = np.zeros((1, 0))
        D = float(P.num[-1] / P.den[-1])
        return Phi, G0, G1, C, D, m, theta
    A, B, C, D = tf2ss(P.num, P.den)
    D = float(np.asarray(D).ravel()[0])

    def hold(t):
        """e^(A t) and int_0^t e^(A tau) dtau B, by one block exponential."""
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = A
        M[:n, n:] = B
        E = expm(M * t)
        return E[:n, :n], E[:n, n:]

    Phi, _ = hold(Ts)
    E_late, G0 = hold(Ts - theta)
    if theta > 0:
        _, int_theta = hold(theta)
        G1 = E_late @ int_theta
    else:
        G1 = np.zeros((n, 1))
    return Phi, G0, G1, C, D, m, theta


def c2d(plant, Ts):
    """Exact zero-order-hold discretization of a plant with dead time, in the form of eq. 2.27.

    The denominator ``A(z^-1)`` has the poles ``e^(p Ts)`` of the continuous
    poles ``p``; the numerator comes from the Markov parameters of the exact
    sampled system (:func:`zoh_state_space`). When the dead time is not a
    multiple of ``Ts`` (``L = m Ts + theta``, ``theta > 0``), ``B`` gets one
    extra coefficient (modified z-transform) and ``d = m``. A plant with
    direct feedthrough needs at least one whole sample of dead time.

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str
        The continuous plant (a python-control transfer function has no delay;
        a string is read by :func:`deadtime.parse_plant`).
    Ts : float
        Sampling period (seconds), ``> 0``.

    Returns
    -------
    DiscreteModel
        ``A(z^-1) y(k) = z^-d B(z^-1) u(k-1)`` (thesis eq. 2.27).

    Raises
    ------
    ValueError
        If the plant has direct feedthrough and less than one sample of dead time.

    Warns
    -----
    IllConditionedModel
        When the polynomial form cannot hold the sampled model to six
        digits: with a high order and a small ``Ts`` the poles ``e^(p Ts)``
        crowd near ``z = 1`` and the coefficients of ``A`` lose the
        information (``1/(s+1)^8`` at ``Ts = 0.01`` is off by 100 %). The
        check compares the model's frequency response with the exact one of
        the state-space form at seven frequencies. :func:`deadtime.simulate`
        is not affected (it propagates the plant in state space); a
        controller designed on the model is.

    Examples
    --------
    >>> from deadtime import ipdt
    >>> G = c2d(ipdt(1.0, 1.0), 0.1)        # e^-s/s  ->  0.1 z^-10/(z - 1), eq. 3.30
    >>> G.d, G.b.round(12).tolist(), G.a.tolist()
    (10, [0.1], [1.0, -1.0])

    A fractional dead time (0.25 s = 2.5 samples) adds a coefficient to ``B``;
    the pole is ``e^(-Ts/T)`` and the static gain stays 1:

    >>> from deadtime import fopdt
    >>> G = c2d(fopdt(1.0, 1.0, 0.25), 0.1)
    >>> G
    DiscreteModel(b=[0.0487706, 0.046392], a=[1, -0.904837], d=2, Ts=0.1)
    >>> print(f"{G.dcgain():.6f}")
    1.000000
    """
    P = as_delayed_tf(plant)
    Phi, G0, G1, C, D, m, theta = zoh_state_space(P, Ts)
    n = P.order
    # A(z^-1) from the continuous poles mapped by z = e^(p Ts): better conditioned than the
    # eigenvalues of Phi, whose poles crowd near z = 1 when Ts is small.
    a = np.real(np.poly(np.exp(np.roots(P.den) * Ts))) if n else np.ones(1)
    # Markov parameters h_j of the map v -> y (v(k) = u(k-m)), j = 0 .. n+1.
    h = np.zeros(n + 2)
    if theta == 0:
        h[0] = D
    else:
        h[1] += D
    if n:
        CPk = C.copy()  # C Phi^(j-1), starting at j = 1
        prev = None     # C Phi^(j-2)
        for j in range(1, n + 2):
            h[j] += (CPk @ G0).item()
            if prev is not None:
                h[j] += (prev @ G1).item()
            prev, CPk = CPk, CPk @ Phi
    # Numerator N(z^-1) = A(z^-1) H(z^-1), exact up to degree n+1.
    N = np.array([sum(a[i] * h[j - i] for i in range(min(j, n) + 1)) for j in range(n + 2)])
    strictly_proper = P.is_strictly_proper
    if theta == 0 and strictly_proper:
        b, d = N[1:n + 1], m
    elif theta > 0:
        b, d = N[1:n + 2], m
    else:  # biproper plant, delay a whole number of samples: N[0] = D
        if m == 0:
            raise ValueError(
                "the plant has direct feedthrough and no dead time: its discrete model cannot be "
                "written as y(k) = z^-d B(z^-1) u(k-1) (eq. 2.27); add at least one sample of delay"
            )
        b, d = N[0:n + 1], m - 1
    model = DiscreteModel(b=b, a=a, d=d, Ts=float(Ts))
    err, w_err = _polynomial_form_error(P, model, Phi, G0, G1, C, D, m, theta)
    if err > _FORM_RTOL:
        warnings.warn(
            f"c2d: the polynomial model A(z^-1), B(z^-1) of this order-{n} plant at Ts = {Ts:g} s is off by "
            f"{err:.2g} (relative) at w = {w_err:.3g} rad/s: its {n} poles e^(p Ts) crowd near z = 1 and the "
            "coefficients cannot hold them. simulate() is exact (it uses state space), but controllers designed "
            "on this model inherit the error: sample more slowly or reduce the model's order",
            IllConditionedModel, stacklevel=2)
    return model


def _polynomial_form_error(P, model, Phi, G0, G1, C, D, m, theta):
    """Largest relative difference between the model's frequency response and the exact ZOH one, and where.

    The exact response comes from the state-space form of :func:`zoh_state_space`,
    ``y = [C (zI - Phi)^-1 (Gamma0 + Gamma1 z^-1) + D z^-[theta>0]] z^-m u``, at
    seven frequencies from well below the slowest pole up to the Nyquist frequency.
    """
    n = Phi.shape[0]
    if n == 0:
        return 0.0, 0.0
    Ts = model.Ts
    corners = [abs(p) for p in P.poles() if abs(p) > 1e-12] + ([1.0 / P.delay] if P.delay > 0 else [])
    lo = 1e-2 * min(corners + [1.0 / Ts])
    w = np.logspace(np.log10(lo), np.log10(0.9 * np.pi / Ts), 7)
    z = np.exp(1j * w * Ts)
    exact = np.empty(w.size, dtype=complex)
    eye = np.eye(n)
    for i, zi in enumerate(z):
        x = np.linalg.solve(zi * eye - Phi, (G0 + G1 / zi).ravel())
        exact[i] = ((C @ x).item() + D * (1.0 / zi if theta > 0 else 1.0)) * zi ** (-m)
    with np.errstate(all="ignore"):
        rel = np.abs(model.freqresp(w) - exact) / np.abs(exact)
    rel = np.where(np.isfinite(rel), rel, np.inf)
    k = int(np.argmax(rel))
    return float(rel[k]), float(w[k])


def as_discrete_model(model, Ts=None):
    """A :class:`DiscreteModel` from a discrete model or a continuous plant (sampled with the exact ZOH).

    Every model-based controller (Smith predictors, GPC, constraint mapping)
    takes its model through this function.

    Parameters
    ----------
    model : DiscreteModel, DelayedTF, control.TransferFunction or str
        The model; a continuous one is discretized with :func:`c2d`.
    Ts : float, optional
        Sampling period in seconds: required for a continuous model; for a
        discrete one it may be omitted, and if given it must agree with the
        model's.

    Returns
    -------
    DiscreteModel
        ``model`` itself when it is already discrete.

    Raises
    ------
    ValueError
        If ``Ts`` is missing for a continuous model or differs from a
        discrete model's.

    Examples
    --------
    >>> as_discrete_model("exp(-s)/s", 0.1).d
    10
    """
    if isinstance(model, DiscreteModel):
        if Ts is not None and abs(float(Ts) - model.Ts) > 1e-12 * model.Ts:
            raise ValueError(f"Ts={Ts} differs from the model's Ts={model.Ts}")
        return model
    if Ts is None:
        raise ValueError("Ts is required when the model is continuous (it is discretized with a ZOH)")
    return c2d(model, Ts)
