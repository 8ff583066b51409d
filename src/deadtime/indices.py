"""Performance and robustness indices (thesis section 2.4).

- :func:`performance_index`: the IAE-based index J of eq. (2.75).
- :func:`margins`: maximum sensitivity Ms (eq. 2.78), phase margin, gain
  crossover and the delay margin DM = PM/wc (eq. 2.77), taken as the
  minimum over *all* gain crossovers, for loops with an exact dead time.
- :func:`nyquist_stable_batch`: the Nyquist count that :func:`margins` makes
  for stability, for many loops at once (the batch maps use it).
- :func:`robustness_index`: RI(w) = |1 + C P_n| / |C P_n| (eq. 2.76), and
  :func:`uncertainty_bound`, the multiplicative error bound it is compared
  with, built from gain, time-constant and dead-time errors.

Conventions follow python-control: frequencies in rad/s, time in seconds,
phase margin in degrees, gain margin as a ratio (not dB).

The loop is ``L(jw) = C(jw) P(jw)`` when the controller is continuous. When
it is discrete (a python-control TF with ``dt > 0``, or an object with
``dt``/``Ts`` and ``freqresp``), the loop is the sampled one,
``C(e^{jwTs}) P_d(e^{jwTs})`` with ``P_d`` the exact ZOH model of the plant,
evaluated up to the Nyquist frequency ``pi/Ts``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import polynomial as npoly
from scipy.optimize import brentq, minimize_scalar

from .controller import HasCharacteristicFrequencies, HasFeedbackPolynomials, HasUnstablePoles
from .discretize import c2d
from .plants import DelayedTF, as_delayed_tf
from .polynomials import count_zeros_in_unit_disc, evaluate_z, tf_to_z
from .validation import ParameterTypeError, check_integer, check_nonnegative, check_real, is_real

_NYQUIST_MAX_POINTS = 2_000_000   # frequencies one Nyquist count (or one crossover search) may use

__all__ = [
    "performance_index",
    "Margins",
    "margins",
    "loop_response",
    "nyquist_stable_batch",
    "robustness_index",
    "uncertainty_bound",
    "plot_robustness",
]


# --------------------------------------------------------------------------- J
def _iae(t, e, a, b):
    """Integral of |e| over [a, b] for a sampled e, trapezoids on the linear interpolant."""
    if b <= a:
        return 0.0
    inside = (t > a) & (t < b)
    tt = np.concatenate([[a], t[inside], [b]])
    ee = np.abs(np.interp(tt, t, e))
    return float(np.trapezoid(ee, tt))


def performance_index(result=None, *, t=None, r=None, y=None, t_r, t_p, L, per_sample=False):
    """IAE-based performance index J of a reference step and a load step (eq. 2.75).

    ``J = 1/2 [ int_{t_r+L}^{t_p} |r - y| dt + int_{t_p+2L}^{t_end} |r - y| dt ]``

    The first integral measures the reference response from the earliest
    instant a controller can affect it (``t_r + L``); the second the rejection
    of a load disturbance applied at ``t_p`` (at the plant input: it shows at
    ``t_p + L`` and the controller's reaction at ``t_p + 2L``). The error
    that no controller can remove, during the dead time after each event,
    is left out, so J compares controllers on what they can change. The
    infinite upper limit of the thesis is the end of the simulation, so
    ``t_end`` should leave time for the output to settle, and ``t_p`` should
    come after the reference response has settled.

    Pass a :class:`~deadtime.SimResult` or the arrays ``t``, ``r``, ``y``.
    Between samples ``|r - y|`` is interpolated linearly and integrated by
    trapezoids.

    Parameters
    ----------
    result : SimResult, optional
        A simulation (:func:`deadtime.simulate`); its ``t``, ``r`` and ``y``
        are used. Give either ``result`` or all three arrays.
    t : array_like, optional
        Sampling instants in seconds, 1-D, increasing, at least 2 of them.
    r : array_like, optional
        Reference at the instants ``t``.
    y : array_like, optional
        Process output at the instants ``t``.
    t_r : float
        Time of the reference step (seconds).
    t_p : float
        Time of the load step (seconds), ``t_r <= t_p``; the simulation must
        run at least until ``t_p + 2 L``.
    L : float
        Dead time (seconds), ``L >= 0``: the nominal model's dead time
        ``L_n`` of the thesis.
    per_sample : bool, optional
        If True, divide by the mean sampling period: half the *sum* of
        ``|r - y|`` over the samples instead of the integral. The thesis's
        tables appear to use that scale (at ``Ts = 0.1`` s it reproduces the
        printed values of case study 3.1.2; see the errata page). Default
        False (the integral of eq. 2.75, in seconds times the units of y).

    Returns
    -------
    float
        J, non-negative; smaller is better.

    Raises
    ------
    TypeError
        If neither ``result`` nor all of ``t``, ``r``, ``y`` are given.
    ValueError
        If the arrays do not match, ``t_r > t_p``, ``L < 0``, or the
        simulation ends before ``t_p + 2 L``.

    Examples
    --------
    A reference step at ``t_r = 1`` s that the output follows one dead time
    later (``L = 1`` s) as a first-order lag; no load. The first second of
    error after the step is not counted; the rest integrates to
    ``1 - e^-8`` between ``t_r + L = 2`` s and ``t_p = 10`` s, and the tail
    after ``t_p + 2L = 12`` s adds ``e^-10 - e^-18``:

    >>> import numpy as np
    >>> t = np.linspace(0.0, 20.0, 2001)                       # Ts = 0.01 s
    >>> r = np.where(t >= 1.0, 1.0, 0.0)
    >>> y = np.where(t >= 2.0, 1.0 - np.exp(-(t - 2.0)), 0.0)
    >>> J = performance_index(t=t, r=r, y=y, t_r=1.0, t_p=10.0, L=1.0)
    >>> exact = 0.5 * ((1 - np.exp(-8.0)) + (np.exp(-10.0) - np.exp(-18.0)))
    >>> print(f"J = {J:.4f}, analytic {exact:.4f}")
    J = 0.4999, analytic 0.4999

    On the per-sample scale of the thesis's tables J is ``1/Ts`` = 100 times
    larger:

    >>> J100 = performance_index(t=t, r=r, y=y, t_r=1.0, t_p=10.0, L=1.0, per_sample=True)
    >>> print(f"{J100:.2f}")
    49.99
    """
    if result is not None:
        t, r, y = result.t, result.r, result.y
    if t is None or r is None or y is None:
        raise TypeError("pass a SimResult or all of t=, r=, y=")
    t = np.asarray(t, dtype=float)
    e = np.asarray(r, dtype=float) - np.asarray(y, dtype=float)
    if t.ndim != 1 or e.shape != t.shape or t.size < 2:
        raise ValueError("t, r and y must be 1-D arrays of the same length (at least 2 samples)")
    t_r = check_real("t_r", t_r)
    t_p = check_real("t_p", t_p)
    L = check_nonnegative("L (dead time)", L)
    if not t_r <= t_p:
        raise ValueError(f"t_r ({t_r}) must not come after t_p ({t_p})")
    if t_p + 2 * L > t[-1]:
        raise ValueError(f"the simulation ends at {t[-1]:g}, before t_p + 2L = {t_p + 2 * L:g}")
    J = 0.5 * (_iae(t, e, t_r + L, t_p) + _iae(t, e, t_p + 2 * L, t[-1]))
    if per_sample:
        J /= float(np.mean(np.diff(t)))
    return J


# --------------------------------------------------------------------- loops
def _controller_info(controller):
    """(freqresp callable of w, dt, characteristic frequencies, unstable pole count) of a controller.

    Accepts a python-control TF, a number, a :class:`DelayedTF`, or an object
    of the analysis protocol (:class:`deadtime.controller.Analysable`, whose
    ``dt`` may also be given as ``Ts``).
    """
    import control

    if isinstance(controller, control.TransferFunction):
        if controller.ninputs != 1 or controller.noutputs != 1:
            raise ValueError("the controller must be SISO")
        dt = controller.dt
        if dt is True:
            raise ValueError("the controller is discrete with an unspecified sampling period (dt=True)")
        dt = float(dt or 0.0)
        if dt:
            num_x, den_x = tf_to_z(controller, "the controller")
            f = lambda w: evaluate_z(num_x, den_x, w, dt)  # noqa: E731
            return f, dt, [], count_zeros_in_unit_disc(den_x)
        num = np.asarray(controller.num[0][0], dtype=float)
        den = np.asarray(controller.den[0][0], dtype=float)
        poles = np.roots(den) if den.size > 1 else np.zeros(0)
        f = lambda w: np.polyval(num, 1j * w) / np.polyval(den, 1j * w)  # noqa: E731
        roots = np.concatenate([np.roots(num) if num.size > 1 else [], poles])
        freqs = [abs(z) for z in roots if abs(z) > 0]
        return f, dt, freqs, int(np.sum(poles.real > 1e-9))
    if is_real(controller):
        k = float(controller)
        return (lambda w: np.full(np.shape(w), k, dtype=complex)), 0.0, [], 0
    if isinstance(controller, DelayedTF):
        freqs = [abs(z) for z in np.concatenate([controller.poles(), controller.zeros()]) if abs(z) > 0]
        return controller.freqresp, 0.0, freqs, int(np.sum(controller.poles().real > 1e-9))
    fr = getattr(controller, "freqresp", None)
    if not callable(fr):
        raise ParameterTypeError(
            "controller must be a python-control TransferFunction, a number, or an object with freqresp(w) and dt "
            "(deadtime.controller.Analysable)"
        )
    dt = getattr(controller, "dt", None)
    if dt is None:
        dt = getattr(controller, "Ts", 0.0)
    dt = float(dt or 0.0)
    unstable = controller.unstable_pole_count() if isinstance(controller, HasUnstablePoles) else 0
    freqs = []
    if isinstance(controller, HasCharacteristicFrequencies):
        freqs = [float(f) for f in controller.characteristic_frequencies() if np.isfinite(f) and f > 0]
    return (lambda w: np.asarray(fr(np.asarray(w, dtype=float)), dtype=complex)), dt, freqs, int(unstable)


def _loop_function(controller, plant):
    """``w -> L(jw)`` for the loop ``C P``, with the plant (and its ZOH model) prepared once."""
    f, dt = _controller_info(controller)[:2]
    if dt:
        Pfr = c2d(plant, dt).freqresp
    else:
        Pfr = as_delayed_tf(plant).freqresp
    return lambda w: f(np.asarray(w, dtype=float)) * Pfr(np.asarray(w, dtype=float))


def loop_response(controller, plant, w):
    """The open-loop frequency response ``L(jw) = C(jw) P(jw)`` at the frequencies ``w``.

    The plant's dead time is exact: it contributes ``e^{-jwL}``, a phase lag
    ``w L`` (rad) that grows without bound, and no change of magnitude. For
    a discrete controller the loop is the sampled one,
    ``C(e^{jwTs}) P_d(e^{jwTs})`` with the exact ZOH model ``P_d`` of the
    plant (see the module docstring); use frequencies below ``pi/Ts``.

    Parameters
    ----------
    controller : control.TransferFunction, number, or object with ``freqresp(w)``
        Continuous (``dt`` = 0) or discrete (``dt`` or ``Ts`` > 0, seconds),
        as for :func:`margins`.
    plant : DelayedTF, control.TransferFunction or str
        Process model with its exact dead time (seconds).
    w : array_like
        Frequencies in rad/s.

    Returns
    -------
    numpy.ndarray of complex
        ``L`` at each frequency, with the shape of ``w``.

    Examples
    --------
    ``0.5 e^{-s}/s`` at ``w = 0.5`` rad/s: magnitude 1, phase
    ``-90 deg - 0.5 rad = -118.65 deg``:

    >>> import numpy as np
    >>> from deadtime import ipdt
    >>> Lw = loop_response(0.5, ipdt(1.0, 1.0), [0.5])
    >>> print(f"|L| = {abs(Lw[0]):.4f}, phase = {np.degrees(np.angle(Lw[0])):.2f} deg")
    |L| = 1.0000, phase = -118.65 deg
    """
    return _loop_function(controller, plant)(w)


def _default_grid(controller, plant, points_per_decade=400):
    """A log grid that covers the plant's and controller's dynamics (and the Nyquist frequency)."""
    _, dt, cfreqs, _ = _controller_info(controller)
    P = as_delayed_tf(plant)
    freqs = [abs(z) for z in np.concatenate([P.poles(), P.zeros()]) if abs(z) > 1e-12]
    freqs += list(cfreqs)
    if P.delay > 0:
        freqs.append(1.0 / P.delay)
    if dt:
        freqs.append(np.pi / dt)
    if not freqs:
        freqs = [1.0]
    lo = min(freqs) * 1e-3
    hi = np.pi / dt * (1 - 1e-9) if dt else max(freqs) * 1e3
    if dt and lo >= hi:
        lo = hi * 1e-6
    n = int(np.ceil(np.log10(hi / lo) * points_per_decade)) + 1
    return np.logspace(np.log10(lo), np.log10(hi), n)


def _bisect_log_roots(f, lo, hi, iters=60):
    """Roots of ``f`` (vectorised) bracketed by ``[lo, hi]``, by bisection in log frequency."""
    a, b = np.log(lo), np.log(hi)
    fa = f(np.exp(a))
    for _ in range(iters):
        m = 0.5 * (a + b)
        fm = f(np.exp(m))
        left = np.sign(fm) == np.sign(fa)
        a, fa, b = np.where(left, m, a), np.where(left, fm, fa), np.where(left, b, m)
    return np.exp(0.5 * (a + b))


def _crossover_grid(Lfun, grid, Lw, dt, delay, points_per_decade=400, max_points=_NYQUIST_MAX_POINTS):
    """The default grid made fine enough to find every gain crossover: ``(grid, L on it, complete)``.

    Three steps. (1) A continuous loop whose gain reaches 1 in the last
    decade of the grid or beyond it (sampled up to 1e8 times further) gets
    the grid extended, at the same density, to ten times the last sampled
    frequency where ``|L| >= 1/4`` (up to three times), provided ``|L| < 1``
    at the far end of that window (a loop whose gain never falls below 1 is
    of neutral type and unstable anyway). (2) Where ``|L| >= 1/4``, steps
    are cut so that the plant's dead time ``delay`` turns by at most 0.2 rad
    per step: a log grid steps over whole turns of ``e^{-jw delay}`` at high
    frequency, and a turn that is stepped over is invisible to both the
    crossover search and the Nyquist count (it aliases to a small step). An
    FSP of an unstable process with a long dead time keeps ``|L|`` close to 1
    over hundreds of such turns. (3) Where ``|L|`` is within a factor 4 of 1
    and a step still turns ``L`` or ``1 + L`` by more than 0.3 rad, the step
    is cut into parts of about 0.15 rad (at most 17), up to eight times, so
    that pairs of nearby crossovers are not stepped over. ``complete`` is False, with a :class:`RuntimeWarning`,
    when that would need more than ``max_points`` frequencies: crossovers may
    then be missing (the delay margin is an upper bound) and the Nyquist
    count cannot be trusted.
    """
    import warnings

    if not dt:
        for _ in range(3):
            far = np.logspace(0.0, 8.0, 81)[1:] * grid[-1]
            mag = np.abs(Lfun(far))
            if mag[-1] >= 1.0 or not (np.any(mag >= 1.0) or np.any(np.abs(Lw[grid >= 0.1 * grid[-1]]) >= 1.0)):
                break
            quarter = np.flatnonzero(mag >= 0.25)
            top = (far[quarter[-1]] if quarter.size else grid[-1]) * 10.0
            n = int(np.ceil(np.log10(top / grid[-1]) * points_per_decade)) + 1
            extra = np.logspace(np.log10(grid[-1]), np.log10(top), n)[1:]
            grid = np.concatenate([grid, extra])
            Lw = np.concatenate([Lw, Lfun(extra)])
    complete = True
    if delay > 0:
        big = np.maximum(np.abs(Lw[:-1]), np.abs(Lw[1:])) >= 0.25
        cuts = np.where(big, np.ceil(np.diff(grid) * delay / 0.2), 1.0)
        need = float(np.sum(cuts - 1.0))
        if grid.size + need > max_points:
            complete = False
        elif need:
            idx = np.flatnonzero(cuts > 1)
            extra = _interior_points(grid, idx, cuts[idx].astype(int))
            order = np.argsort(np.concatenate([grid, extra]), kind="stable")
            grid = np.concatenate([grid, extra])[order]
            Lw = np.concatenate([Lw, Lfun(extra)])[order]
    if complete:
        near = np.log(4.0)

        def turns(v):
            return np.maximum(np.abs(np.angle(v[1:] / v[:-1])), np.abs(np.angle((1.0 + v[1:]) / (1.0 + v[:-1]))))

        def steps_over_crossovers(w, v):
            lm = np.abs(np.log(np.abs(v)))
            return (np.minimum(lm[:-1], lm[1:]) < near) & (turns(v) > 0.3)

        def parts(w, v, idx):
            return np.minimum(np.ceil(turns(v)[idx] / 0.15), 17).astype(int) + 1

        grid, Lw, complete = _refine(Lfun, grid, Lw, steps_over_crossovers, max_points, parts_of=parts)
    if not complete:
        warnings.warn(f"|L| stays close to 1 over too many turns of the dead time (up to w = {grid[-1]:.3g} rad/s) "
                      f"to resolve every gain crossover with {max_points} frequencies: some may be missing (the "
                      "delay margin is then an upper bound), and stability is left undetermined", RuntimeWarning,
                      stacklevel=4)
    return grid, Lw, complete


@dataclass
class Margins:
    """The robustness measures of one loop, as computed by :func:`margins`.

    A plain record: :func:`margins` fills it, ``print`` gives a one-line
    summary. The fields are the constructor's parameters. Conventions are
    python-control's: frequencies in rad/s, phase margin in degrees, gain
    margin as a ratio (not dB).

    Parameters
    ----------
    Ms : float
        Maximum sensitivity ``max_w |1 + L(jw)|^-1`` (eq. 2.78), at least 1
        when ``|L|`` rolls off at high frequency; 1.2 to 2 is the usual
        industrial range (section 2.4.2), larger is more fragile.
    w_Ms : float
        Frequency (rad/s) of that maximum.
    DM : float
        Delay margin (seconds, eq. 2.77): the smallest extra dead time that
        makes the closed loop unstable; 0 if it is already unstable, inf if
        ``|L|`` never crosses 1.
    PM : float
        Phase margin (degrees, in (-180, 180]) at the gain crossover that
        sets ``DM``; inf without a crossover.
    wc : float
        That gain crossover frequency (rad/s, ``|L(j wc)| = 1``); nan
        without one.
    GM : float
        Gain margin: the smallest ``1/|L|`` over the phase crossovers (where
        ``L`` is real and negative), inf if there is none. A value below 1
        comes from a phase crossover where ``|L| > 1``: it is the factor by
        which *lowering* the gain destabilises a conditionally stable loop.
    wpc : float
        Frequency (rad/s) of the phase crossover that sets ``GM``; nan if
        there is none.
    crossovers : list of (float, float), optional
        Every gain crossover as a ``(wc, PM)`` pair (rad/s, degrees), in
        increasing frequency. Several of them is *crossover proliferation*
        (section 3.1.1), common with dead-time compensators.
    stable : bool or None, optional
        Whether the nominal closed loop is stable (None: not determined).

    Examples
    --------
    The loop ``0.5 e^-s / s`` crosses over at ``wc = 0.5`` rad/s with
    ``PM = 90 deg - 0.5 rad``, so ``DM = PM/wc = pi - 1`` s:

    >>> from deadtime import ipdt
    >>> m = margins(0.5, ipdt(1.0, 1.0))
    >>> print(m)
    stable: Ms = 1.590 (at w = 1.14 rad/s), PM = 61.35 deg at wc = 0.5 rad/s, DM = 2.142 s, GM = 3.14
    >>> import numpy as np
    >>> print(f"DM = {m.DM:.4f} s, pi - 1 = {np.pi - 1:.4f}; crossovers: {len(m.crossovers)}")
    DM = 2.1416 s, pi - 1 = 2.1416; crossovers: 1
    """

    Ms: float
    w_Ms: float
    DM: float
    PM: float
    wc: float
    GM: float
    wpc: float
    crossovers: list = field(default_factory=list)
    stable: bool | None = None

    def __str__(self):
        state = {True: "stable", False: "UNSTABLE", None: "stability unknown"}[self.stable]
        return (f"{state}: Ms = {self.Ms:.3f} (at w = {self.w_Ms:.3g} rad/s), PM = {self.PM:.2f} deg at "
                f"wc = {self.wc:.4g} rad/s, DM = {self.DM:.4g} s, GM = {self.GM:.3g}")


def margins(controller, plant, w=None, *, exact_dm=True):
    """Maximum sensitivity Ms (eq. 2.78), delay margin DM (eq. 2.77), phase and gain margins of the loop ``C P``.

    The loop ``L = C P`` keeps the plant's dead time exact (no Padé
    approximation); for a discrete controller it is the sampled loop (see
    the module docstring). The delay margin answers the question of the
    course: how much *more* dead time than the model's can the loop take
    before it becomes unstable?

    Parameters
    ----------
    controller : control.TransferFunction, number, or object with ``freqresp(w)``
        Continuous (``dt`` = 0) or discrete (``dt`` or ``Ts`` > 0, in
        seconds). The course's designs (:func:`deadtime.fsp_tuning`,
        :func:`deadtime.pid_from_fsp`, :class:`deadtime.GPC`, ...) can be
        passed directly.
    plant : DelayedTF, control.TransferFunction or str
        Process model with its exact dead time (seconds), e.g.
        ``fopdt(1, 1, 0.2)`` or ``"exp(-s)/s"``.
    w : array_like, optional
        Frequency grid (rad/s), at least 3 positive values; a log grid
        covering the loop's dynamics (and up to the Nyquist frequency
        ``pi/Ts`` for a discrete controller) by default. Extrema and
        crossovers are refined between grid points, so a coarse grid is
        enough as long as it does not miss a crossover. The default grid
        is made to find every crossover (see Notes); a grid you give is
        used as it is.
    exact_dm : bool, optional
        For a discrete controller, refine the delay margin on the exactly
        re-sampled loop (default True; see Notes). Ignored for a continuous
        controller.

    Returns
    -------
    Margins
        ``Ms`` = max |1/(1 + L)| (eq. 2.78); for each gain crossover ``wc_i``
        (|L| = 1) the phase margin ``PM_i`` (degrees, wrapped to (-180, 180]);
        ``PM``, ``wc`` at the crossover that gives the smallest delay margin
        ``DM = min_i PM_i[rad] / wc_i`` (eq. 2.77, seconds), where a negative
        ``PM_i`` counts as ``PM_i + 360`` (the extra lag that brings that
        crossover to -180 degrees: loops with several crossovers are often
        stable with a negative phase margin at one of them); ``DM = 0`` when
        the closed loop is already unstable. ``GM`` is the
        smallest ``1/|L|`` over phase crossovers (inf if none). All crossovers
        are listed in ``crossovers`` as ``(wc, PM)`` pairs.

    Raises
    ------
    ValueError
        If the grid ``w`` is not a 1-D array of at least 3 positive
        frequencies, or the loop is not finite on it (a pole on the
        imaginary axis).

    Notes
    -----
    For a discrete controller the rule ``PM/wc`` is only an estimate: a dead
    time that is not a whole number of samples changes the sampled plant by
    more than a phase shift (aliasing), which matters for crossovers close to
    the Nyquist frequency. With ``exact_dm`` (default) the delay margin of a
    sampled loop is refined: the extra dead time is added to the plant, the
    loop is re-sampled exactly, and the estimate is iterated until the loop
    reaches the stability boundary. ``exact_dm=False`` keeps the estimate.

    Stability (``Margins.stable``) is decided by the Nyquist criterion,
    counted numerically, or, for a sampled loop whose controller exposes its
    polynomials, from the closed-loop characteristic polynomial. A
    continuous loop with a dead time whose gain does not fall below 1 at
    high frequency (a biproper plant, or ``K e^{-s}`` with ``|K| >= 1``) is
    unstable whatever its crossovers: ``1 + L = 0`` is then of neutral type,
    with infinitely many roots in the closed right half-plane. The count is
    closed at the top of the grid only if ``|L| < 1`` beyond it; otherwise
    ``stable`` is None. A zero controller gives the plant's own stability
    (no crossovers, ``Ms = 1``). The count is the one of
    :func:`nyquist_stable_batch`.

    With a dead time, ``|L|`` can stay close to 1 over hundreds of turns of
    ``e^{-jwL}`` (the FSP of an unstable process with ``L`` several times its
    time constant: its ``C_eq`` then has hundreds of unstable poles), and a
    log grid steps over whole turns. So the default grid is extended until
    ``|L| < 1`` for good, cut where ``|L| >= 1/4`` so that the dead time
    turns by at most 0.2 rad a step, and refined where ``|L|`` is near 1 and
    ``L`` or ``1 + L`` still turns fast. When that would take more than
    2,000,000 frequencies (that FSP beyond ``L/tau`` of about 8) a
    :class:`RuntimeWarning` says so: some crossovers may be missing (``DM``
    is then an upper bound) and ``stable`` is None.

    Examples
    --------
    An integrator with dead time under proportional control,
    ``L(s) = K e^{-s}/s``, has the textbook answer ``wc = K``,
    ``PM = pi/2 - K`` (rad), ``DM = (pi/2 - K)/K`` and ``GM = pi/(2K)``:

    >>> import numpy as np
    >>> from deadtime import ipdt
    >>> m = margins(0.5, ipdt(1.0, 1.0))
    >>> print(f"wc = {m.wc:.3f} rad/s, PM = {m.PM:.2f} deg, DM = {m.DM:.4f} s, GM = {m.GM:.4f}")
    wc = 0.500 rad/s, PM = 61.35 deg, DM = 2.1416 s, GM = 3.1416
    >>> print(f"{np.degrees(np.pi / 2 - 0.5):.2f} deg, {(np.pi / 2 - 0.5) / 0.5:.4f} s")
    61.35 deg, 2.1416 s

    Above ``K = pi/2`` the loop is unstable, and the delay margin is 0:

    >>> m = margins(2.0, ipdt(1.0, 1.0))
    >>> print(m.stable, m.DM, f"PM = {m.PM:.1f} deg")
    False 0.0 PM = -24.6 deg

    The same gain as a discrete controller sampled every 0.1 s: the
    zero-order hold costs about ``Ts/2`` of the margin:

    >>> import control
    >>> m = margins(control.tf([0.5], [1.0], dt=0.1), ipdt(1.0, 1.0))
    >>> print(f"DM = {m.DM:.3f} s")
    DM = 2.091 s
    """
    return _margins(controller, plant, w, exact_dm=exact_dm, dm_only=False)


def _margins(controller, plant, w, exact_dm, dm_only):
    """:func:`margins`; ``dm_only`` skips what the delay-margin iteration does not need (Ms, GM)."""
    _, dt, _, c_unstable = _controller_info(controller)
    grid = _default_grid(controller, plant) if w is None else np.sort(np.asarray(w, dtype=float))
    if grid.ndim != 1 or grid.size < 3 or np.any(grid <= 0):
        raise ValueError("w must be a 1-D array of at least 3 positive frequencies (rad/s)")
    Lfun = _loop_function(controller, plant)
    Lw = Lfun(grid)
    if not np.all(np.isfinite(Lw)):
        raise ValueError("the loop response is not finite on the frequency grid (a pole on the jw axis?)")
    P = as_delayed_tf(plant)
    complete = True
    neutral = _neutral_loop_stable(Lfun, grid) if not dt and P.delay > 0 else None
    if w is None and np.any(Lw) and neutral is None:
        grid, Lw, complete = _crossover_grid(Lfun, grid, Lw, dt, P.delay)
    if not np.any(Lw):
        # no feedback at all (C = 0): the closed loop is the plant; nothing crosses, nothing is at risk
        stable = bool(np.all(P.poles().real < 0)) and c_unstable == 0
        return Margins(Ms=1.0, w_Ms=float(grid[0]), DM=np.inf if stable else 0.0, PM=np.inf, wc=np.nan,
                       GM=np.inf, wpc=np.nan, crossovers=[], stable=stable)

    # Ms: grid maximum, refined on the neighbouring interval.
    S = 1.0 / np.abs(1.0 + Lw)
    i = int(np.argmax(S))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    w_Ms, Ms = grid[i], S[i]
    if b > a and not dm_only:
        res = minimize_scalar(lambda lw: -1.0 / abs(1.0 + Lfun(np.array([np.exp(lw)]))[0]),
                              bounds=(np.log(a), np.log(b)), method="bounded", options={"xatol": 1e-10})
        if -res.fun > Ms:
            Ms, w_Ms = -res.fun, float(np.exp(res.x))

    # Gain crossovers: sign changes of log|L|.
    logmag = np.log(np.abs(Lw))
    crossovers = []
    brackets = np.flatnonzero(np.sign(logmag[:-1]) != np.sign(logmag[1:]))
    if brackets.size > 64:
        # many crossovers (|L| hovering around 1): refine them all at once
        roots = _bisect_log_roots(lambda ww: np.log(np.abs(Lfun(ww))), grid[brackets], grid[brackets + 1])
        roots = np.where(logmag[brackets] == 0.0, grid[brackets], roots)
        phases = np.degrees(np.angle(Lfun(roots)))
    for i, j in enumerate(brackets):
        if brackets.size > 64:
            wc, phase = roots[i], phases[i]
        elif logmag[j] == 0.0:
            wc = grid[j]
        else:
            wc = brentq(lambda ww: np.log(abs(Lfun(np.array([ww]))[0])), grid[j], grid[j + 1], xtol=1e-14, rtol=1e-12)
        if brackets.size <= 64:
            phase = np.degrees(np.angle(Lfun(np.array([wc]))[0]))
        pm = (phase + 360.0) % 360.0 - 180.0  # 180 + phase, wrapped to [-180, 180)
        if pm == -180.0:
            pm = 180.0
        if not crossovers or abs(crossovers[-1][0] - wc) > 1e-9 * wc:
            crossovers.append((float(wc), float(pm)))
    if crossovers:
        dms = [np.radians(pm % 360.0) / wc for wc, pm in crossovers]
        k = int(np.argmin(dms))
        DM, (wc, PM) = float(dms[k]), crossovers[k]
    else:
        DM, wc, PM = np.inf, np.nan, np.inf

    # Phase crossovers: L real and negative (imag changes sign with real part < 0).
    im = Lw.imag
    GM, wpc = np.inf, np.nan
    cand = [] if dm_only else np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:]))
    cand = [j for j in cand if not (Lw[j].real >= 0 and Lw[j + 1].real >= 0)]
    # GM is set by the phase crossover with the largest |L|: refine the few largest on the grid
    # (loops with a dead time have hundreds of phase crossovers at high frequency).
    cand = sorted(cand, key=lambda j: -max(abs(Lw[j]), abs(Lw[j + 1])))[:8]
    for j in cand:
        try:
            wp = brentq(lambda ww: Lfun(np.array([ww]))[0].imag, grid[j], grid[j + 1], xtol=1e-14, rtol=1e-12)
        except ValueError:
            continue
        Lp = Lfun(np.array([wp]))[0]
        if Lp.real < 0 and 1.0 / abs(Lp) < GM:
            GM, wpc = 1.0 / abs(Lp), float(wp)
    open_loop_unstable = int(np.sum(P.poles().real > 1e-9)) + c_unstable
    stable = _sampled_loop_stable(controller, P, dt) if dt else None
    if stable is None:
        stable = neutral
    if stable is None and complete:
        stable = _nyquist_stable(Lfun, grid, dt, open_loop_unstable)
    if stable is False:
        DM = 0.0
    elif dt and exact_dm and np.isfinite(DM) and DM > 0:
        DM = _sampled_delay_margin(controller, P, DM, dt, w)
    return Margins(Ms=float(Ms), w_Ms=float(w_Ms), DM=DM, PM=float(PM), wc=float(wc), GM=float(GM),
                   wpc=float(wpc), crossovers=crossovers, stable=stable)


def _sampled_loop_stable(controller, P, dt):
    """Exact stability of a sampled loop from its characteristic polynomial, or None if unavailable.

    With ``C = Nc/Dc`` and the ZOH model ``x^{d+1} B/A`` (``x = z^-1``), the closed-loop poles are the
    zeros of ``Dc A + Nc x^{d+1} B``; they are counted inside the unit disc (in ``x``) by the winding
    of that polynomial on the unit circle, which stays reliable at the high degrees a dead time
    gives (polynomial roots would not).
    """
    import control

    polys = None
    if isinstance(controller, control.TransferFunction):
        polys = tf_to_z(controller, "controller")
    elif isinstance(controller, HasFeedbackPolynomials):
        polys = controller.feedback_polynomials()
    if polys is None:
        return None
    Nc, Dc = (np.asarray(p, dtype=float) for p in polys)
    G = c2d(P, dt)
    char = npoly.polyadd(npoly.polymul(Dc, G.a), npoly.polymul(Nc, G.num))
    try:
        n_in = count_zeros_in_unit_disc(char, strip_unit_roots=False)
    except ValueError:   # a closed-loop pole on the unit circle: not asymptotically stable
        return False
    return n_in == 0


def _sampled_delay_margin(controller, P, estimate, dt, w, rtol=1e-4):
    """Smallest extra plant dead time that destabilises a sampled loop, from the PM/wc ``estimate``.

    Each step adds the current estimate to the plant's dead time, re-samples
    the loop exactly (``c2d`` handles fractional delays) and asks ``margins``
    for the remaining estimate. Once a step lands on an unstable loop, the
    boundary is bracketed and found by bisection to ``rtol`` (relative).
    """
    def check(extra):
        return _margins(controller, DelayedTF(P.num, P.den, P.delay + extra), w, exact_dm=False, dm_only=True)

    lo, step = 0.0, float(estimate)
    hi = None
    for _ in range(30):
        m = check(lo + step)
        if m.stable is not True:
            hi = lo + step
            break
        lo += step
        if not np.isfinite(m.DM) or m.DM <= rtol * lo:
            return float(lo + (m.DM if np.isfinite(m.DM) else 0.0))
        step = m.DM
    if hi is None:
        return float(lo)
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if check(mid).stable is True:
            lo = mid
        else:
            hi = mid
    return float(0.5 * (lo + hi))


def _neutral_loop_stable(Lfun, grid):
    """False when a continuous loop with a dead time keeps a gain of 1 or more at high frequency, else None.

    Then ``1 + L = 0`` is an equation of neutral type whose roots approach
    the line ``Re s = ln|L(j inf)|/L`` (``L`` the dead time): with
    ``|L(j inf)| >= 1`` infinitely many of them lie in the closed right
    half-plane, so the loop is unstable however the rest of the Nyquist plot
    looks (e.g. ``2 e^{-s}``, or any biproper loop gain above 1 with a delay).
    """
    top = grid[-1]
    far = np.abs(Lfun(np.array([1e3, 1e4, 1e5]) * top))
    if np.all(far >= 1.0 - 1e-9) and np.ptp(far) <= 1e-6 * far.max():
        return False
    return None




def _interior_points(w, idx, parts):
    """The points that cut each interval ``[w[i], w[i+1]]``, ``i`` in ``idx``, into ``parts`` equal steps."""
    parts = np.broadcast_to(np.asarray(parts, dtype=int), idx.shape)
    rep = np.repeat(idx, parts - 1)
    kk = np.repeat(parts, parts - 1)
    j = np.arange(rep.size) - np.repeat(np.cumsum(parts - 1) - (parts - 1), parts - 1) + 1
    return w[rep] + (w[rep + 1] - w[rep]) * (j / kk)


def _refine(Lfun, w, Lw, bad_of, max_points, rounds=8, parts_of=None):
    """Subdivide the intervals ``bad_of(w, Lw)`` flags, up to ``rounds`` times.

    Each flagged interval is cut into 17 equal parts, or into ``parts_of(w, Lw, idx)`` parts
    (at least 2) if given. Only the new frequencies are evaluated. Returns ``(w, Lw, ok)``;
    ``ok`` is False when the intervals were still flagged after the last round or would need
    more than ``max_points`` frequencies in all (``w`` and ``Lw`` are then those of the last
    complete round).
    """
    for _ in range(rounds):
        bad = np.flatnonzero(bad_of(w, Lw))
        if bad.size == 0:
            return w, Lw, True
        parts = np.full(bad.shape, 17) if parts_of is None else np.maximum(parts_of(w, Lw, bad), 2)
        if w.size + int(np.sum(parts - 1)) > max_points:
            return w, Lw, False
        extra = _interior_points(w, bad, parts)
        w = np.concatenate([w, extra])
        Lw = np.concatenate([Lw, Lfun(extra)])
        order = np.argsort(w, kind="stable")
        w, Lw = w[order], Lw[order]
    return w, Lw, not np.any(bad_of(w, Lw))


def _nyquist_code(Lfun, w, n_int, open_loop_unstable, dt, max_points):
    """The Nyquist count of one loop on its grid ``w``: 1 stable, 0 unstable, -1 undetermined."""
    w = np.asarray(w, dtype=float)
    if n_int:
        w = np.concatenate([np.logspace(np.log10(w[0]) - 3, np.log10(w[0]), 61)[:-1], w])
    vals = 1.0 + Lfun(w)

    def turns_too_far(w, v):
        return np.abs(np.angle(v[1:] / v[:-1])) > 0.3

    w, vals, ok = _refine(lambda x: 1.0 + Lfun(x), w, vals, turns_too_far, max_points)
    if not ok:
        return -1
    delta = float(np.sum(np.angle(vals[1:] / vals[:-1])))
    if not dt:
        # Close the contour: if |L| < 1 from the top of the grid on (sampled up to 1e5 times further),
        # 1 + L keeps a positive real part there and cannot wind around 0; on the large arc in the right
        # half-plane L -> 0 (a strictly proper loop, or e^{-Ls} -> 0), so what is left is the turn from
        # 1 + L(j w_top) back to 1.
        beyond = np.abs(Lfun(np.logspace(0.0, 5.0, 26) * w[-1]))
        if np.max(beyond) >= 1.0:
            return -1
        delta += -np.angle(vals[-1])
    total = 2.0 * delta - n_int * np.pi
    Z = open_loop_unstable - total / (2.0 * np.pi)
    Zr = round(Z)
    if abs(Z - Zr) > 0.25:
        return -1
    return int(Zr == 0)


def nyquist_stable_batch(loop, grids, integrators=0, open_loop_unstable=0, *, dt=0.0,
                         max_points=_NYQUIST_MAX_POINTS):
    """Closed-loop stability of several loops ``1/(1 + L_k)`` by the Nyquist criterion, counted numerically.

    This is the count :func:`margins` makes (``Margins.stable``), written once
    for many loops so that batch code (:mod:`deadtime.maps`) gets the same
    answers. For each loop the winding of ``1 + L`` is summed along ``w``
    from the low end of its grid to infinity (or, for a sampled loop, to the
    end of the grid at the Nyquist frequency), refining the grid until no
    step turns ``1 + L`` by more than 0.3 rad; the mirror half doubles it;
    the small detour around the ``n`` integrators of the loop adds ``-n pi``
    (and the grid is extended three decades down for them). Then
    ``Z = P - N`` closed-loop poles are unstable (``P`` the open-loop ones,
    ``N`` the counter-clockwise encirclements of ``-1``). A continuous
    loop's contour is closed above its grid only if ``|L| < 1`` there
    (sampled up to 1e5 times further).

    Parameters
    ----------
    loop : callable
        ``loop(k, w)`` returns ``L(jw)`` (complex) of loop ``k`` at the
        frequencies ``w`` (rad/s); ``k`` is an integer array of the shape of
        ``w`` (all its entries equal), so a vectorised batch of loops can be
        indexed by it.
    grids : sequence of array_like
        One increasing grid of positive frequencies (rad/s) per loop, at
        least 2 points each, starting below the loop's dynamics and ending
        where ``|L| < 1`` for good (continuous) or at the Nyquist frequency
        (sampled).
    integrators : int or array_like of int, optional
        Number of integrators of each loop (poles at ``s = 0``, or ``z = 1``),
        ``>= 0`` (default 0); one value for all loops or one per loop.
    open_loop_unstable : int or array_like of int, optional
        Number of open-loop poles of each loop in the open right half-plane
        (outside the unit circle), ``>= 0`` (default 0).
    dt : float, optional
        Sampling period (seconds) of sampled loops, whose grids end at
        ``pi/dt``; 0 (default) for continuous loops.
    max_points : int, optional
        Largest number of frequencies one loop's count may use (default
        2,000,000); a loop that needs more is reported undetermined.

    Returns
    -------
    numpy.ndarray of numpy.int8
        One code per loop: 1 stable, 0 unstable, -1 undetermined (the
        refinement did not converge within ``max_points``, ``|L| >= 1``
        above the grid, or the count is not close to an integer).

    Raises
    ------
    ValueError
        If a grid has fewer than 2 points or a non-positive frequency, a
        count is negative, or the numbers of grids and counts differ.

    Examples
    --------
    ``K e^{-s}/s`` is stable for ``K < pi/2`` (the phase reaches -180 deg
    at ``w = pi/2`` rad/s, where ``|L| = K/w``):

    >>> import numpy as np
    >>> K = np.array([0.5, 1.5, 1.6, 3.0])
    >>> def loop(k, w):
    ...     return K[k] * np.exp(-1j * w) / (1j * w)
    >>> w = np.logspace(-3, 3, 2401)
    >>> nyquist_stable_batch(loop, [w] * 4, integrators=1).tolist()
    [1, 1, 0, 0]

    The unstable plant ``e^{-0.5 s}/(s - 1)`` under the gain ``K`` (one
    open-loop pole in the right half-plane) is stable for
    ``1 < K < sqrt(1 + w180^2) = 2.537``, ``w180 = 2.331`` rad/s the root of
    ``arctan(w) = 0.5 w`` where the phase is -180 deg:

    >>> G = lambda w: np.exp(-0.5j * w) / (1j * w - 1.0)
    >>> K2 = np.array([0.9, 1.5, 2.5, 2.6])
    >>> nyquist_stable_batch(lambda k, w: K2[k] * G(w), [w] * 4, open_loop_unstable=1).tolist()
    [0, 1, 1, 0]
    """
    grids = [np.asarray(g, dtype=float) for g in grids]
    m = len(grids)
    n_int = np.broadcast_to(np.asarray(integrators, dtype=int), (m,)) if np.ndim(integrators) == 0 else \
        np.asarray(integrators, dtype=int)
    p_ol = np.broadcast_to(np.asarray(open_loop_unstable, dtype=int), (m,)) if np.ndim(open_loop_unstable) == 0 \
        else np.asarray(open_loop_unstable, dtype=int)
    if n_int.shape != (m,) or p_ol.shape != (m,):
        raise ValueError("integrators and open_loop_unstable must be one count or one per grid")
    if np.any(n_int < 0) or np.any(p_ol < 0):
        raise ValueError("integrators and open_loop_unstable must be >= 0")
    check_integer("max_points", max_points, low=2)
    dt = check_nonnegative("dt (sampling period)", dt)
    out = np.full(m, -1, dtype=np.int8)
    for k, g in enumerate(grids):
        if g.ndim != 1 or g.size < 2 or np.any(g <= 0):
            raise ValueError(f"grids[{k}] must be a 1-D array of at least 2 positive frequencies (rad/s)")
        out[k] = _nyquist_code(lambda x, k=k: loop(np.full(np.shape(x), k), x), g, int(n_int[k]), int(p_ol[k]),
                               dt, max_points)
    return out


def _integrator_count(Lfun, lo):
    """The loop's integrators: slope of log|L| over one decade far below the grid."""
    Llo = np.abs(Lfun(np.array([lo * 1e-3, lo * 1e-2])))
    return max(int(np.round(-np.log10(Llo[1] / Llo[0]))), 0)


def _nyquist_stable(Lfun, grid, dt, open_loop_unstable):
    """Closed-loop stability of ``1/(1 + L)`` (see :func:`nyquist_stable_batch`): True, False or None.

    The number of integrators is read from the low-frequency slope of ``|L|``.
    """
    code = nyquist_stable_batch(lambda k, w: Lfun(w), [grid], _integrator_count(Lfun, grid[0]),
                                open_loop_unstable, dt=dt)[0]
    return {1: True, 0: False, -1: None}[int(code)]


# ------------------------------------------------------------------ RI, dP
def robustness_index(controller, plant_n, w):
    """The robustness index RI(w) = |1 + C(jw) P_n(jw)| / |C(jw) P_n(jw)| (eq. 2.76).

    RI is the size of the relative plant error that would bring the loop to
    the critical point at each frequency. A nominally stable loop stays
    stable for every multiplicative uncertainty ``P = P_n (1 + dP)`` with
    ``|dP(w)| <= dP_bar(w)`` if ``RI(w) > dP_bar(w)`` at every frequency
    (compare with :func:`uncertainty_bound`, or draw both with
    :func:`plot_robustness`). The test says nothing about a loop that is
    unstable already: check :func:`margins` first.

    Parameters
    ----------
    controller : control.TransferFunction, number, or object with ``freqresp(w)``
        The controller, continuous or discrete, as for :func:`margins`.
    plant_n : DelayedTF, control.TransferFunction or str
        The nominal model ``P_n`` the controller was tuned for, with its
        dead time (seconds).
    w : array_like
        Frequencies in rad/s.

    Returns
    -------
    numpy.ndarray
        RI at each frequency (positive, dimensionless).

    Examples
    --------
    At the gain crossover ``|L| = 1``, so ``RI = |1 + L| = 2 sin(PM/2)``;
    for ``0.5 e^{-s}/s`` (``wc = 0.5`` rad/s, ``PM = 61.35`` deg):

    >>> import numpy as np
    >>> from deadtime import ipdt
    >>> ri = robustness_index(0.5, ipdt(1.0, 1.0), [0.5])
    >>> print(f"{ri[0]:.4f} {2 * np.sin((np.pi / 2 - 0.5) / 2):.4f}")
    1.0204 1.0204

    The robust PID of section 3.1.1 (lag-dominant plant, ``T0 = 0.3`` s)
    against errors of 2 % in gain, time constant and dead time:

    >>> from deadtime import fopdt, pid_from_fsp
    >>> P = fopdt(1.0, 1.0, 0.2)
    >>> w = np.logspace(-2, 2, 400)
    >>> ri = robustness_index(pid_from_fsp(P, 0.3), P, w)
    >>> bool(np.all(ri > uncertainty_bound(P, w, gain=0.02, tau=0.02, delay=0.02)))
    True
    """
    Lw = loop_response(controller, plant_n, w)
    return np.abs(1.0 + Lw) / np.abs(Lw)


def _scaled_time_constants(P, factor):
    """The plant with every non-zero pole's time constant multiplied by ``factor``.

    ``den = s^n0 prod(-p_i) prod(1 + s/(-p_i))`` becomes
    ``s^n0 prod(-p_i) prod(1 + factor s/(-p_i))``: the static (or integrator)
    gain is kept.
    """
    den = np.ones(1, dtype=complex)
    scale = 1.0 + 0j
    for p in P.poles():
        if abs(p) < 1e-12:
            den = np.polymul(den, [1.0, 0.0])
        else:
            den = np.polymul(den, [-factor / p, 1.0])
            scale *= -p
    den = np.real(den * scale)
    return DelayedTF(P.num, den, P.delay)


def _max_over_delay_error(c, theta_max):
    """``max |c e^{-j theta} - 1|`` over ``|theta| <= theta_max``, exactly.

    ``|c e^{-j theta} - 1|^2 = |c|^2 + 1 - 2|c| cos(arg c - theta)`` is largest
    where ``arg c - theta`` is closest to an odd multiple of pi: ``|c| + 1`` if
    the interval reaches one, otherwise at one of its ends.
    """
    phi = np.angle(c)
    dist = np.abs((phi - np.pi + np.pi) % (2 * np.pi) - np.pi)  # distance of phi to the nearest odd multiple of pi
    ends = np.maximum(np.abs(c * np.exp(-1j * theta_max) - 1.0), np.abs(c * np.exp(1j * theta_max) - 1.0))
    return np.where(dist <= theta_max, np.abs(c) + 1.0, ends)


def uncertainty_bound(plant_n, w, gain=0.0, tau=0.0, delay=0.0, n_grid=11):
    """The multiplicative uncertainty bound dP_bar(w) of parametric errors in gain, time constants and dead time.

    This is the curve that the robustness index of eq. 2.76 is compared
    with (``RI(w) > dP_bar(w)`` at every frequency). The real plant is taken
    to differ from ``plant_n`` by a relative gain error in ``[-gain, gain]``,
    all its time constants (the non-zero poles) scaled by a factor in
    ``[1 - tau, 1 + tau]``, and its dead time scaled by
    ``[1 - delay, 1 + delay]`` (e.g. ``gain=0.02`` for 2 %, the errors of
    section 3.1.1), and ``dP_bar(w) = max |P(jw)/P_n(jw) - 1|`` over those
    errors.

    The maximum over the gain error is reached at an end of its interval
    (``|(1+k) x - 1|`` is convex in ``k``) and the maximum over the delay
    error is computed in closed form; the time-constant factor is sampled at
    ``n_grid`` values, the ends included.

    Parameters
    ----------
    plant_n : DelayedTF, control.TransferFunction or str
        The nominal model, with its dead time (seconds).
    w : array_like
        Frequencies in rad/s.
    gain : float, optional
        Largest relative gain error, in ``[0, 1)`` (default 0).
    tau : float, optional
        Largest relative error of the time constants, in ``[0, 1)``
        (default 0). The static gain (or the integrator's gain) is kept.
    delay : float, optional
        Largest relative error of the dead time, in ``[0, 1)`` (default 0).
    n_grid : int, optional
        Number of time-constant factors tried, ``>= 2`` (default 11).

    Returns
    -------
    numpy.ndarray
        dP_bar at each frequency (non-negative, dimensionless), with the
        shape of ``w``.

    Raises
    ------
    ValueError
        If an error is outside ``[0, 1)`` or ``n_grid < 2``.

    Examples
    --------
    A gain error alone is the same at every frequency:

    >>> import numpy as np
    >>> from deadtime import fopdt
    >>> P = fopdt(1.0, 1.0, 1.0)
    >>> uncertainty_bound(P, [0.1, 1.0, 10.0], gain=0.02).round(4).tolist()
    [0.02, 0.02, 0.02]

    A dead-time error of 10 % (0.1 s here) gives ``2 sin(0.1 w / 2)``, which
    grows with frequency up to 2: dead-time errors matter at high frequency.

    >>> uncertainty_bound(P, [0.1, 1.0, 10.0], delay=0.1).round(5).tolist()
    [0.01, 0.09996, 0.95885]
    >>> (2 * np.sin(0.1 * np.array([0.1, 1.0, 10.0]) / 2)).round(5).tolist()
    [0.01, 0.09996, 0.95885]
    """
    Pn = as_delayed_tf(plant_n)
    w = np.asarray(w, dtype=float)
    gain, tau, delay = (check_real(f"{name} (a relative error)", v, low=0.0, high=1.0, high_open=True)
                        for name, v in (("gain", gain), ("tau", tau), ("delay", delay)))
    check_integer("n_grid", n_grid, low=2)
    base = np.polyval(Pn.num, 1j * w) / np.polyval(Pn.den, 1j * w)
    ks = (-gain, gain) if gain else (0.0,)
    taus = np.linspace(-tau, tau, n_grid) if tau else (0.0,)
    theta_max = w * delay * Pn.delay
    out = np.zeros(w.shape)
    for e_tau in taus:
        Pt = _scaled_time_constants(Pn, 1.0 + e_tau) if e_tau else Pn
        ratio = (np.polyval(Pt.num, 1j * w) / np.polyval(Pt.den, 1j * w)) / base
        for k in ks:
            out = np.maximum(out, _max_over_delay_error((1.0 + k) * ratio, theta_max))
    return out


def plot_robustness(controllers, plant_n, w=None, dP=None, ax=None, labels=None):
    """Plot the robustness index RI(w) (eq. 2.76) of one or several controllers against an uncertainty bound (log-log).

    A loop passes the robust-stability test where its RI curve stays above
    the dashed ``dP`` curve at every frequency; the frequencies where they
    come close are where the model must be good.

    Parameters
    ----------
    controllers : controller or list of controllers
        One controller or a list (or tuple) of them, each as for
        :func:`robustness_index`.
    plant_n : DelayedTF, control.TransferFunction or str
        The nominal model the controllers were tuned for.
    w : array_like, optional
        Frequencies in rad/s; by default a log grid covering the dynamics of
        the first controller's loop.
    dP : array_like, optional
        Uncertainty bound at the frequencies ``w`` (e.g. from
        :func:`uncertainty_bound`), drawn dashed; not drawn if None. Give
        ``w`` too, so that both share the grid.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure by default.
    labels : list of str, optional
        Legend label of each controller, in order; by default "controller 1",
        "controller 2", ... (or just R_I for a single controller).

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    The fast and the robust PID of the lag-dominant case of section 3.1.1:

    >>> import numpy as np
    >>> import matplotlib.pyplot as plt
    >>> from deadtime import fopdt, pid_from_fsp
    >>> P = fopdt(1.0, 1.0, 0.2)
    >>> w = np.logspace(-2, 2, 200)
    >>> dP = uncertainty_bound(P, w, gain=0.02, tau=0.02, delay=0.02)
    >>> ax = plot_robustness([pid_from_fsp(P, 0.3), pid_from_fsp(P, 0.15)], P, w, dP=dP,
    ...                      labels=["T0 = 0.3 s", "T0 = 0.15 s"])
    >>> len(ax.get_lines())                   # two RI curves and the bound
    3
    >>> [line.get_label() for line in ax.get_lines()][:2]
    ['$R_I$ T0 = 0.3 s', '$R_I$ T0 = 0.15 s']
    >>> plt.close("all")
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 4))
    if not isinstance(controllers, (list, tuple)):
        controllers = [controllers]
    if labels is None:
        labels = [f"controller {i + 1}" if len(controllers) > 1 else "RI" for i in range(len(controllers))]
    if w is None:
        w = _default_grid(controllers[0], plant_n, points_per_decade=100)
    for C, lab in zip(controllers, labels):
        ax.loglog(w, robustness_index(C, plant_n, w), label=f"$R_I$ {lab}" if lab != "RI" else "$R_I(\\omega)$")
    if dP is not None:
        ax.loglog(w, dP, "k--", label=r"$\overline{\delta P}(\omega)$")
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel("magnitude")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return ax
