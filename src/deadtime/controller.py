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
    """What the simulator needs from a controller (see the module docstring)."""

    Ts: float

    def reset(self) -> None:
        """Return to the initial state (zero memories)."""

    def compute(self, r: float, y: float) -> float:
        """Control wanted at this sample, from the reference and the measured output."""

    def update(self, u_applied: float) -> None:
        """The control the actuator really applied at this sample."""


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
    """

    dt: float

    def freqresp(self, w) -> np.ndarray:
        """Frequency response of the feedback path at ``w`` (rad/s)."""


@runtime_checkable
class HasFeedbackPolynomials(Protocol):
    """A discrete controller whose feedback path is ``num/den`` in powers of ``z^-1``.

    :func:`deadtime.margins` then decides the stability of the sampled loop
    exactly, from the characteristic polynomial ``den A + num z^-(d+1) B``.
    """

    def feedback_polynomials(self) -> tuple:
        """``(num, den)`` of the feedback path in ascending powers of ``z^-1``."""


@runtime_checkable
class HasUnstablePoles(Protocol):
    """A controller or design that knows how many poles its feedback path has in the unstable region.

    (Right half-plane for ``dt = 0``, outside the unit circle otherwise.) The
    Nyquist count of :func:`deadtime.margins` needs that number; without it
    the path is taken to be stable.
    """

    def unstable_pole_count(self) -> int:
        """Number of unstable poles of the feedback path."""


@runtime_checkable
class HasCharacteristicFrequencies(Protocol):
    """A design that names the corner frequencies of its blocks, so the default frequency grid covers them."""

    def characteristic_frequencies(self) -> list:
        """Corner frequencies (rad/s)."""


class DiscreteController:
    """Convenience base class: stores ``Ts``, has a no-op ``update`` and ``reset``.

    Subclasses implement :meth:`compute` (and usually :meth:`reset`).
    """

    def __init__(self, Ts):
        self.Ts = check_sampling_period(Ts)

    @property
    def dt(self):
        """Sampling period, under python-control's name."""
        return self.Ts

    def reset(self):
        pass

    def compute(self, r, y):  # pragma: no cover - abstract
        raise NotImplementedError

    def update(self, u_applied):
        pass


class DiscreteFilter:
    """``y = N(z^-1)/D(z^-1) x`` run one sample at a time (direct form II transposed).

    ``num`` and ``den`` are coefficients in ascending powers of ``z^-1``;
    ``den[0]`` must be non-zero. Implemented with plain Python floats: for the
    low orders of controllers this is several times faster than numpy calls.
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
        self.z = [0.0] * (self.n - 1)

    def step(self, x):
        b, a, z = self.b, self.a, self.z
        y = b[0] * x + (z[0] if z else 0.0)
        for i in range(len(z)):
            nxt = z[i + 1] if i + 1 < len(z) else 0.0
            z[i] = b[i + 1] * x - a[i + 1] * y + nxt
        return y

    def peek(self):
        """Output at this sample of a strictly proper filter (``num[0] == 0``), before its input is known.

        ``step(x)`` then returns the same value and advances the state.
        """
        if self.b[0] != 0.0:
            raise ValueError("peek() needs a strictly proper filter (num[0] == 0)")
        return self.z[0] if self.z else 0.0

    def freqresp(self, w, Ts):
        """``N/D`` at ``z = e^{jwTs}``, ``w`` in rad/s."""
        return evaluate_z(self.b, self.a, w, Ts)


def _as_filter(obj, Ts, name):
    """A DiscreteFilter from a discrete control TF, a (num, den) pair in z^-1, or a number (None: None)."""
    if obj is None:
        return None
    return DiscreteFilter(*z_fraction(obj, Ts, name, continuous="error"))


class PathOutputs:
    """Mixin for controllers that run a :class:`deadtime.antiwindup.ControlPath` as ``self.path``."""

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
        """Discretize continuous python-control controllers (Tustin by default, as CSPS does).

        Keyword arguments (``antiwindup``, ``limits``, ``mapping``) go to the constructor.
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
        self.path.reset()

    def compute(self, r, y):
        return self.path.compute(r, y, y)

    def update(self, u_applied):
        self.path.update(u_applied)

    def freqresp(self, w):
        """Feedback part ``C(e^{jwTs})``, ``w`` in rad/s."""
        return self._C.freqresp(w, self.Ts)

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
