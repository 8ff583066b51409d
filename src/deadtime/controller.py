"""The controller protocol shared by every controller of the course.

A controller is a discrete-time object sampled every ``Ts`` seconds. At each
sampling instant ``k`` the loop (``simulate``, a widget, a real plant) does::

    u_wanted = controller.compute(r_k, y_k)   # reference and measured output
    u_applied = actuator(u_wanted)            # saturation, rate limit, ...
    controller.update(u_applied)              # what the plant really got

``compute`` returns the control the controller wants; ``update`` tells it the
control that was really applied, so that anti-windup schemes, predictors and
GPC's past-input memory stay consistent with the plant. ``compute`` is called
exactly once per sample and is always followed by one ``update``. ``reset``
puts the controller back to its initial state (at rest, all memories zero);
``simulate`` calls it before every run, so one controller object can be
simulated many times.

Controllers that also have a linear feedback part follow the analysis
protocol (:class:`Analysable`): ``freqresp(w)`` (the response of the feedback
path ``C(e^{jwTs})`` at ``w`` in rad/s) and ``dt`` (= ``Ts``, python-control's
name), so :func:`deadtime.margins` accepts them, and, optionally,
``feedback_polynomials()`` (:class:`HasFeedbackPolynomials`: exact stability
of the sampled loop), ``unstable_pole_count()`` (:class:`HasUnstablePoles`:
the Nyquist count) and ``characteristic_frequencies()``
(:class:`HasCharacteristicFrequencies`: the frequency grid).

:class:`LinearController` is the simplest member of the family: a fixed
two-degree-of-freedom discrete transfer function with no anti-windup.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .antiwindup import AntiWindupLaw, ControlPath
from .polynomials import count_zeros_in_unit_disc, evaluate_z, normalized, z_fraction
from .validation import check_sampling_period, is_real

__all__ = ["Controller", "Analysable", "HasFeedbackPolynomials", "HasUnstablePoles",
           "HasCharacteristicFrequencies", "DiscreteController", "LinearController", "DiscreteFilter",
           "PathOutputs"]


@runtime_checkable
class Controller(Protocol):
    """What the simulator needs from a controller: ``Ts``, ``reset``, ``compute`` and ``update``.

    The protocol of one sample (see the module docstring): ``compute(r, y)``
    returns the control the controller wants, the loop applies what the
    actuator allows, and ``update(u_applied)`` reports it back. Any object
    with these members is a controller for :func:`deadtime.simulate`; no
    inheritance is needed (:class:`DiscreteController` is only a
    convenience). ``isinstance(obj, Controller)`` checks that the members
    exist, not what they compute.

    Parameters
    ----------
    *args, **kwargs
        None: a protocol is not instantiated; it describes the objects that
        :func:`deadtime.simulate` accepts (the signature is the one
        ``typing.Protocol`` gives every protocol).

    Attributes
    ----------
    Ts : float
        Sampling period (seconds, > 0).

    Examples
    --------
    >>> import deadtime as dt
    >>> c = dt.LinearController(([0.5], [1.0]), Ts=0.1)     # u = 0.5 (r - y)
    >>> u = c.compute(1.0, 0.2)                             # the control it wants
    >>> c.update(u)                                         # what the actuator applied
    >>> round(u, 6), isinstance(c, dt.Controller), isinstance(3.0, dt.Controller)
    (0.4, True, False)
    """

    Ts: float

    def reset(self) -> None:
        """Return to the initial state (at rest, all memories zero).

        Called by :func:`deadtime.simulate` before every run, so one object
        can be simulated many times.
        """

    def compute(self, r: float, y: float) -> float:
        """Control wanted at this sample, from the reference and the measured output.

        Called exactly once per sample, and always followed by one
        :meth:`update`.

        Parameters
        ----------
        r : float
            Reference ``r(k)``.
        y : float
            Measured output ``y(k)`` (noise included).

        Returns
        -------
        float
            The control ``u(k)`` the controller wants, before the actuator.
        """

    def update(self, u_applied: float) -> None:
        """Tell the controller the control the actuator really applied at this sample.

        Parameters
        ----------
        u_applied : float
            ``u_r(k)``: the control after the actuator's saturation and rate
            limit. Anti-windup schemes, predictors and the GPC's memory of
            past increments use it instead of their own ``u(k)``.
        """


@runtime_checkable
class Analysable(Protocol):
    """What :func:`deadtime.margins` and the other loop analyses need from a controller or a design.

    A python-control ``TransferFunction``, a number and a
    :class:`deadtime.DelayedTF` are accepted as they are; any other object
    needs these two members:

    ``dt``
        0 for a continuous design (``freqresp`` at ``s = jw``; the loop is
        ``C(jw) P(jw)`` with the exact dead time), or the sampling period of a
        discrete controller (``freqresp`` at ``z = e^{jwTs}``; the loop is the
        sampled one, with the exact ZOH model of the plant).
    ``freqresp(w)``
        The feedback path at the angular frequencies ``w`` (rad/s).

    Three optional capabilities, each its own protocol, make the analysis
    exact or better sampled: :class:`HasFeedbackPolynomials`,
    :class:`HasUnstablePoles`, :class:`HasCharacteristicFrequencies`.

    Parameters
    ----------
    *args, **kwargs
        None: a protocol is not instantiated (the signature is the one
        ``typing.Protocol`` gives every protocol).

    Examples
    --------
    A continuous series PID (``dt = 0``) is analysable; at ``w = 1`` rad/s
    ``C(j) = kc (1 + 2j)(1 + 0.5j)/(2j (1 + 0.05j)) = 1.25/(1 + 0.05j)``:

    >>> import deadtime as dt
    >>> pid = dt.SeriesPID(kc=1.0, Ti=2.0, Td=0.5, alpha=0.1)
    >>> isinstance(pid, dt.Analysable), pid.dt
    (True, 0.0)
    >>> print(f"{complex(pid.freqresp([1.0])[0]):.4f}")
    1.2469-0.0623j
    """

    dt: float

    def freqresp(self, w) -> np.ndarray:
        """Frequency response of the feedback path at the angular frequencies ``w``.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies (rad/s, >= 0). A discrete path is evaluated
            at ``z = e^{jwTs}``, so only ``w`` up to the Nyquist frequency
            ``pi/Ts`` is meaningful.

        Returns
        -------
        numpy.ndarray of complex
            ``C(jw)`` (``dt = 0``) or ``C(e^{jw dt})``, with the shape of ``w``.
        """


@runtime_checkable
class HasFeedbackPolynomials(Protocol):
    """A discrete controller whose feedback path is ``num/den`` in powers of ``z^-1``.

    :func:`deadtime.margins` then decides the stability of the sampled loop
    exactly, from the characteristic polynomial ``den A + num z^-(d+1) B``.

    Parameters
    ----------
    *args, **kwargs
        None: a protocol is not instantiated (the signature is the one
        ``typing.Protocol`` gives every protocol).

    Examples
    --------
    The PI ``0.5 + 0.1/(1 - z^-1) = (0.6 - 0.5 z^-1)/(1 - z^-1)``:

    >>> import deadtime as dt
    >>> from deadtime.controller import HasFeedbackPolynomials
    >>> pi = dt.LinearController(([0.6, -0.5], [1.0, -1.0]), Ts=0.1)
    >>> isinstance(pi, HasFeedbackPolynomials)
    True
    >>> num, den = pi.feedback_polynomials()
    >>> num.tolist(), den.tolist()
    ([0.6, -0.5], [1.0, -1.0])
    >>> isinstance(dt.SeriesPID(1.0, 2.0, 0.5, 0.1), HasFeedbackPolynomials)   # continuous: no z^-1 form
    False
    """

    def feedback_polynomials(self) -> tuple:
        """``(num, den)`` of the feedback path in ascending powers of ``z^-1``.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Coefficients of ``num`` and ``den`` (``num[i]`` multiplies ``z^-i``).
        """


@runtime_checkable
class HasUnstablePoles(Protocol):
    """A controller or design that knows how many poles its feedback path has in the unstable region.

    (Right half-plane for ``dt = 0``, outside the unit circle otherwise.) The
    Nyquist count of :func:`deadtime.margins` needs that number; without it
    the path is taken to be stable.

    Parameters
    ----------
    *args, **kwargs
        None: a protocol is not instantiated (the signature is the one
        ``typing.Protocol`` gives every protocol).

    Examples
    --------
    ``1/(1 - 2 z^-1)`` has its pole at ``z = 2``; the PI's integrator at
    ``z = 1`` is on the circle and does not count:

    >>> import deadtime as dt
    >>> from deadtime.controller import HasUnstablePoles
    >>> unstable = dt.LinearController(([1.0], [1.0, -2.0]), Ts=0.1)
    >>> pi = dt.LinearController(([0.6, -0.5], [1.0, -1.0]), Ts=0.1)
    >>> isinstance(unstable, HasUnstablePoles), unstable.unstable_pole_count(), pi.unstable_pole_count()
    (True, 1, 0)
    """

    def unstable_pole_count(self) -> int:
        """Number of unstable poles of the feedback path.

        Returns
        -------
        int
            Poles in the open right half-plane (``dt = 0``) or outside the
            unit circle (discrete); poles on the boundary do not count.
        """


@runtime_checkable
class HasCharacteristicFrequencies(Protocol):
    """A design that names the corner frequencies of its blocks, so the default frequency grid covers them.

    Parameters
    ----------
    *args, **kwargs
        None: a protocol is not instantiated (the signature is the one
        ``typing.Protocol`` gives every protocol).

    Examples
    --------
    The series PID of eq. 2.17 has corners at ``1/Ti``, ``1/Td`` and
    ``1/(alpha Td)``:

    >>> import deadtime as dt
    >>> from deadtime.controller import HasCharacteristicFrequencies
    >>> pid = dt.SeriesPID(kc=1.0, Ti=2.0, Td=0.5, alpha=0.1)
    >>> isinstance(pid, HasCharacteristicFrequencies)
    True
    >>> [round(w, 6) for w in pid.characteristic_frequencies()]
    [0.5, 2.0, 20.0]
    """

    def characteristic_frequencies(self) -> list:
        """Corner frequencies of the design's blocks.

        Returns
        -------
        list of float
            Angular frequencies (rad/s, > 0) that the frequency grid of
            :func:`deadtime.margins` must cover.
        """


class DiscreteController:
    """Convenience base class of a :class:`Controller`: stores ``Ts``, has a no-op ``update`` and ``reset``.

    Subclasses implement :meth:`compute` (and usually :meth:`reset`, and
    :meth:`update` when they keep a memory of the applied control).

    Parameters
    ----------
    Ts : float
        Sampling period (seconds, finite and > 0); also readable as ``dt``
        (python-control's name).

    Examples
    --------
    A proportional controller in three lines:

    >>> import deadtime as dt
    >>> class Gain(dt.DiscreteController):
    ...     def compute(self, r, y):
    ...         return 2.0 * (r - y)
    >>> g = Gain(Ts=0.1)
    >>> g.compute(1.0, 0.25), g.dt, isinstance(g, dt.Controller)
    (1.5, 0.1, True)
    """

    def __init__(self, Ts):
        self.Ts = check_sampling_period(Ts)

    @property
    def dt(self):
        """Sampling period, under python-control's name."""
        return self.Ts

    def reset(self):
        """Return to the initial state; here nothing to do (subclasses with memories override it)."""
        pass

    def compute(self, r, y):  # pragma: no cover - abstract
        """Control wanted at this sample; subclasses must implement it.

        Parameters
        ----------
        r : float
            Reference ``r(k)``.
        y : float
            Measured output ``y(k)``.

        Returns
        -------
        float
            The control ``u(k)`` the controller wants.

        Raises
        ------
        NotImplementedError
            Always, in this base class.
        """
        raise NotImplementedError

    def update(self, u_applied):
        """Record the control the actuator applied; here it is ignored (a controller without memory of it).

        Parameters
        ----------
        u_applied : float
            The control ``u_r(k)`` really applied at this sample.
        """
        pass


class DiscreteFilter:
    """The output ``y = N(z^-1)/D(z^-1) x`` of a discrete filter, one sample at a time (direct form II transposed).

    Implemented with plain Python floats: for the low orders of controllers
    this is several times faster than numpy calls. The state starts at rest.

    Parameters
    ----------
    num, den : sequences of float
        Coefficients of ``N`` and ``D`` in ascending powers of ``z^-1``;
        ``den[0]`` must be non-zero (both are normalised so that it is 1).

    Examples
    --------
    The first-order lag ``0.5/(1 - 0.5 z^-1)`` has unit static gain; its step
    response approaches 1 by halving the distance every sample:

    >>> from deadtime.controller import DiscreteFilter
    >>> f = DiscreteFilter([0.5], [1.0, -0.5])
    >>> [f.step(1.0) for _ in range(3)]
    [0.5, 0.75, 0.875]
    >>> complex(f.freqresp(0.0, Ts=0.1))
    (1+0j)
    """

    __slots__ = ("b", "a", "z", "n")

    def __init__(self, num, den):
        b, a = normalized(num, den)
        n = max(len(b), len(a))
        self.b = b + [0.0] * (n - len(b))
        self.a = a + [0.0] * (n - len(a))
        self.n = n
        self.z = [0.0] * (n - 1)

    def reset(self):
        """Clear the state: the filter is at rest again (zero past inputs and outputs)."""
        self.z = [0.0] * (self.n - 1)

    def step(self, x):
        """Output ``y(k)`` for the input ``x(k)``; advances the state by one sample.

        Parameters
        ----------
        x : float
            Input at this sample.

        Returns
        -------
        float
            ``y(k) = b_0 x(k) + ...`` (the recursion of ``N/D``).
        """
        b, a, z = self.b, self.a, self.z
        y = b[0] * x + (z[0] if z else 0.0)
        for i in range(len(z)):
            nxt = z[i + 1] if i + 1 < len(z) else 0.0
            z[i] = b[i + 1] * x - a[i + 1] * y + nxt
        return y

    def peek(self):
        """Output at this sample of a strictly proper filter (``num[0] == 0``), before its input is known.

        ``step(x)`` then returns the same value and advances the state.

        Returns
        -------
        float

        Raises
        ------
        ValueError
            If ``num[0] != 0`` (the output then depends on the current input).

        Examples
        --------
        >>> from deadtime.controller import DiscreteFilter
        >>> f = DiscreteFilter([0.0, 0.5], [1.0, -0.5])      # 0.5 z^-1/(1 - 0.5 z^-1)
        >>> f.peek(), f.step(1.0), f.peek(), f.step(1.0)
        (0.0, 0.0, 0.5, 0.5)
        """
        if self.b[0] != 0.0:
            raise ValueError("peek() needs a strictly proper filter (num[0] == 0)")
        return self.z[0] if self.z else 0.0

    def freqresp(self, w, Ts):
        """Frequency response ``N/D`` at ``z = e^{jwTs}``.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies (rad/s, >= 0; meaningful up to ``pi/Ts``).
        Ts : float
            Sampling period (seconds, > 0); the filter itself does not store it.

        Returns
        -------
        complex or numpy.ndarray of complex
        """
        return evaluate_z(self.b, self.a, w, Ts)


def _as_filter(obj, Ts, name):
    """A DiscreteFilter from a discrete control TF, a (num, den) pair in z^-1, or a number (None: None)."""
    if obj is None:
        return None
    return DiscreteFilter(*z_fraction(obj, Ts, name, continuous="error"))


class PathOutputs:
    """Mixin that exposes ``u_unconstrained`` and ``active_limit`` of a controller's ``self.path``.

    For controllers that run a :class:`deadtime.antiwindup.ControlPath` as
    ``self.path`` (:class:`LinearController`, the Smith predictors): after
    each ``compute``, ``u_unconstrained`` is the law's control before any
    limit and ``active_limit`` names the limit the returned control sits on.

    Examples
    --------
    The PI ``(0.6 - 0.5 z^-1)/(1 - z^-1)`` on a constant error of 1 wants
    0.6, then 0.7; it knows the limit 0.65:

    >>> import deadtime as dt
    >>> from deadtime.controller import PathOutputs
    >>> pi = dt.LinearController(([0.6, -0.5], [1.0, -1.0]), Ts=0.1, limits=dt.Limits(u=(0.0, 0.65)))
    >>> isinstance(pi, PathOutputs)
    True
    >>> for k in range(2):
    ...     u = pi.compute(1.0, 0.0)
    ...     pi.update(u)
    >>> round(u, 6), round(pi.u_unconstrained, 6), pi.active_limit
    (0.65, 0.7, 'u_max')
    """

    @property
    def u_unconstrained(self):
        """The law's control at the last sample, before the limits the controller enforces."""
        return self.path.u_unconstrained

    @property
    def active_limit(self):
        """The limit the last control sits on ("u_max", "du_min", "y_max", ...) or ""."""
        return self.path.active_limit


class LinearController(PathOutputs, DiscreteController):
    """2DOF discrete controller ``u = C(z) [F(z) r - y]``, optionally with anti-windup and limits.

    Parameters
    ----------
    C : control.TransferFunction (discrete) or (num, den) in powers of z^-1
        Feedback controller ``B_c/A_c`` (eq. 2.48).
    Ts : float
        Sampling period; taken from ``C.dt`` when ``C`` is a python-control TF.
    F : same types as ``C``, or a number, optional
        Reference prefilter (default 1).
    antiwindup : None, "IA", "ER" or "RG"
        Anti-windup scheme of section 2.3 (see :mod:`deadtime.antiwindup`).
        ``None``: the controller ignores what the actuator applied, so under
        saturation its integrator winds up. The schemes only act when the
        applied control differs from the computed one (bumpless).
    limits : Limits, optional
        Limits the controller knows. Magnitude and rate limits make
        ``compute`` return a control inside them (the actuator would clip it
        anyway; :func:`deadtime.simulate` uses them as the actuator's limits
        when it is given none). Output limits need ``mapping``.
    mapping : ConstraintMapping, optional
        Constraint mapping (section 3.2.1): the output limits become an
        interval for ``u(k)`` at every sample (Algorithm 4).
    law : AntiWindupLaw or BackCalculationPID, optional
        A law built elsewhere to run instead of ``AntiWindupLaw(C, antiwindup)``
        (the back-calculation PIDs do this); its ``scheme`` is reported as
        ``antiwindup``. ``C`` stays the feedback path for the analyses.

    After each ``compute``: ``u_unconstrained`` is the law's control before
    any limit, ``active_limit`` names the limit the returned control sits
    on ("u_max", "du_min", "y_max", ... or ""). ``path`` is the
    :class:`deadtime.antiwindup.ControlPath` that runs filter, law and limits.

    Examples
    --------
    The PI ``0.5 + 0.1/(1 - z^-1) = (0.6 - 0.5 z^-1)/(1 - z^-1)`` on a
    constant error of 1 adds 0.1 per sample. With an actuator limit of 0.65
    and error recalculation (eq. 2.64) it stores the error that would have
    given 0.65, so it wants less than the plain PI's 0.8 at the third sample:

    >>> import deadtime as dt
    >>> pi = dt.LinearController(([0.6, -0.5], [1.0, -1.0]), Ts=0.1,
    ...                          antiwindup="ER", limits=dt.Limits(u=(0.0, 0.65)))
    >>> for k in range(3):
    ...     u = pi.compute(1.0, 0.0)
    ...     pi.update(u)
    ...     print(f"{u:.4f} {pi.u_unconstrained:.4f} {pi.active_limit!r}")
    0.6000 0.6000 ''
    0.6500 0.7000 'u_max'
    0.6500 0.7917 'u_max'
    """

    def __init__(self, C, Ts=None, F=None, *, antiwindup=None, limits=None, mapping=None, law=None):
        if Ts is None:
            Ts = getattr(C, "dt", None)
            if Ts in (None, 0, True, False):
                raise ValueError("Ts is required when C is not a discrete control.TransferFunction")
        super().__init__(Ts)
        self._C = _as_filter(C, self.Ts, "C")
        self._F = _as_filter(F, self.Ts, "F")
        if law is None:
            law = AntiWindupLaw(self._C.b, self._C.a, antiwindup)
        elif antiwindup is not None:
            raise ValueError("give either antiwindup= or law=, not both (a law carries its own scheme)")
        F = None if self._F is None else (self._F.b, self._F.a)
        self.path = ControlPath(law, F, limits, mapping)
        self.antiwindup = law.scheme
        self.limiter = self.path.limiter
        self.limits = self.limiter.limits
        self.mapping = mapping

    @classmethod
    def from_continuous(cls, C, Ts, F=None, method="tustin", **kwargs):
        """A LinearController from continuous python-control controllers, discretized (Tustin by default, as CSPS does).

        Parameters
        ----------
        C : control.TransferFunction (continuous) or number
            Feedback controller ``C(s)``.
        Ts : float
            Sampling period (seconds, > 0).
        F : control.TransferFunction (continuous), number or None, optional
            Reference prefilter ``F(s)`` (default: none, ``F = 1``).
        method : str, optional
            Discretization method of ``control.sample_system`` (default
            ``"tustin"``; e.g. ``"zoh"``, ``"backward_diff"``).
        **kwargs
            ``antiwindup``, ``limits``, ``mapping`` or ``law``, passed to the
            constructor.

        Returns
        -------
        LinearController

        Raises
        ------
        TypeError
            If ``C`` or ``F`` is a discrete transfer function or not a
            transfer function at all.

        Examples
        --------
        The PI ``(s + 1)/s`` by Tustin's method, ``s -> (2/Ts)(1 - z^-1)/(1 + z^-1)``,
        with ``Ts = 0.1`` s is ``(21 - 19 z^-1)/(20 - 20 z^-1)``:

        >>> import control
        >>> import deadtime as dt
        >>> pi = dt.LinearController.from_continuous(control.tf([1.0, 1.0], [1.0, 0.0]), Ts=0.1)
        >>> num, den = pi.feedback_polynomials()
        >>> num.round(6).tolist(), den.round(6).tolist()
        ([1.05, -0.95], [1.0, -1.0])
        """
        import control

        def disc(obj, name):
            if obj is None or is_real(obj):
                return obj
            if not isinstance(obj, control.TransferFunction) or obj.dt not in (0, None):
                raise TypeError(f"{name} must be a continuous control.TransferFunction")
            return control.sample_system(obj, Ts, method=method)

        return cls(disc(C, "C"), Ts=Ts, F=disc(F, "F"), **kwargs)

    def reset(self):
        """Back to rest: the filter's, the law's and the limiter's memories are cleared."""
        self.path.reset()

    def compute(self, r, y):
        """Control ``u(k) = C [F r(k) - y(k)]`` at this sample, inside the limits the controller knows.

        Parameters
        ----------
        r : float
            Reference ``r(k)``.
        y : float
            Measured output ``y(k)``.

        Returns
        -------
        float
            The control to send; ``u_unconstrained`` keeps the law's value
            before the limits.
        """
        return self.path.compute(r, y, y)

    def update(self, u_applied):
        """Record the applied control; the anti-windup scheme corrects the memories when it differs from ``u(k)``.

        Parameters
        ----------
        u_applied : float
            The control ``u_r(k)`` the actuator really applied.
        """
        self.path.update(u_applied)

    def freqresp(self, w):
        """Frequency response of the feedback part, ``C(e^{jwTs})``.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies (rad/s, >= 0; meaningful up to ``pi/Ts``).

        Returns
        -------
        numpy.ndarray of complex

        Examples
        --------
        At the Nyquist frequency ``z = -1``, so the PI
        ``(0.6 - 0.5 z^-1)/(1 - z^-1)`` gives ``1.1/2``:

        >>> import numpy as np
        >>> import deadtime as dt
        >>> pi = dt.LinearController(([0.6, -0.5], [1.0, -1.0]), Ts=0.1)
        >>> c = complex(pi.freqresp(np.pi / 0.1))
        >>> print(f"{c.real:.4f}", abs(c.imag) < 1e-12)
        0.5500 True
        """
        return self._C.freqresp(w, self.Ts)

    @property
    def law(self):
        """The running law: an :class:`~deadtime.antiwindup.AntiWindupLaw`, or the one given as ``law=``
        (a :class:`~deadtime.antiwindup.BackCalculationPID` with back-calculation)."""
        return self.path.law

    def feedback_polynomials(self):
        """The feedback part ``C = num/den`` as coefficient arrays in powers of z^-1 (for exact stability tests)."""
        return np.array(self._C.b), np.array(self._C.a)

    def unstable_pole_count(self):
        """Number of poles of the feedback part outside the unit circle (for the Nyquist count).

        Integrators (poles at ``z = 1``) and poles at ``z = -1`` do not count.
        """
        return count_zeros_in_unit_disc(self._C.a)

    def __repr__(self):
        aw = "" if self.antiwindup is None else f", antiwindup={self.antiwindup!r}"
        return f"{type(self).__name__}(Ts={self.Ts:g}{aw})"
