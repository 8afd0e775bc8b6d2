"""Time functions that scale loads: data, never code.

Each time function is a small immutable object, callable on a float or an array of times (s) and
returning the dimensionless load factor. Model files name them by ``kind`` (see :data:`TIME_FUNCTIONS`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from reissner.model._validate import check_finite, check_increasing, check_positive

__all__ = [
    "TimeFunction",
    "Constant",
    "Ramp",
    "RectangularPulse",
    "Hat",
    "Sine",
    "PiecewiseLinear",
    "SpinUp",
    "TIME_FUNCTIONS",
]


class TimeFunction:
    """Base class: ``f(t)`` is the load factor at time ``t`` (s); arrays broadcast.

    At a jump (a :class:`RectangularPulse`'s ends) ``f(t)`` is the mean of the one-sided limits, and
    ``limit(t, side)`` gives the limit from the left (side −1) or the right (side +1). The time loop
    evaluates a step's end-point loads with the limits from inside the step (t_n from the right, t_{n+1}
    from the left) and interior points with ``f``: every scheme then receives the exact impulse of a pulse
    whose ends fall on time nodes or mid-points, whatever the round-off of the times."""

    kind: str = ""

    def __call__(self, t):  # pragma: no cover - abstract
        raise NotImplementedError

    def limit(self, t, side: int):
        """The one-sided limit of the load factor at ``t``.

        Parameters
        ----------
        t : float or array_like
            Time (s); arrays broadcast.
        side : int
            < 0 the limit from the left, > 0 from the right, 0 the value ``f(t)``.

        Returns
        -------
        float or numpy.ndarray
            The limit (dimensionless), shaped as ``t``; ``f(t)`` for a continuous function.
        """
        return self(t)

    def to_dict(self) -> dict:
        """Plain-data description (the model-file form)."""
        d = {"kind": self.kind}
        d.update({k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()})
        return d


@dataclass(frozen=True)
class Constant(TimeFunction):
    """A constant load factor: ``f(t) = value`` for all t.

    Parameters
    ----------
    value : float, default 1.0
        The load factor (dimensionless).

    Raises
    ------
    ValueError
        If ``value`` is not a finite number.
    """

    value: float = 1.0
    kind = "constant"

    def __post_init__(self):
        check_finite("value", self.value)

    def __call__(self, t):
        return np.full_like(np.asarray(t, dtype=float), self.value)[()]


@dataclass(frozen=True)
class Ramp(TimeFunction):
    """A ramp: 0 before ``t_start``, linear to ``value`` at ``t_end``, then held.

    Parameters
    ----------
    t_start : float, default 0.0
        Start of the ramp (s).
    t_end : float, default 1.0
        End of the ramp (s), > ``t_start``.
    value : float, default 1.0
        The load factor reached at ``t_end`` and held after it (dimensionless).

    Raises
    ------
    ValueError
        If a parameter is not a finite number or ``t_end <= t_start``.

    Examples
    --------
    >>> from reissner import Ramp
    >>> Ramp(t_start=0.0, t_end=2.0, value=4.0)([0.0, 1.0, 3.0])
    array([0., 2., 4.])
    """

    t_start: float = 0.0
    t_end: float = 1.0
    value: float = 1.0
    kind = "ramp"

    def __post_init__(self):
        check_finite("t_start", self.t_start)
        check_finite("value", self.value)
        check_increasing("t_end", self.t_end, "t_start", self.t_start)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return (self.value * np.clip((t - self.t_start) / (self.t_end - self.t_start), 0.0, 1.0))[()]


@dataclass(frozen=True)
class RectangularPulse(TimeFunction):
    """A rectangular pulse: ``value`` for ``t_start < t < t_end``, 0 outside.

    At the two jumps ``f`` is ``value/2``, the mean of the one-sided limits; :meth:`limit` gives each.

    Parameters
    ----------
    t_start : float, default 0.0
        Time the pulse switches on (s).
    t_end : float, default 1.0
        Time the pulse switches off (s), > ``t_start``.
    value : float, default 1.0
        The load factor during the pulse (dimensionless).

    Raises
    ------
    ValueError
        If a parameter is not a finite number or ``t_end <= t_start``.

    Examples
    --------
    >>> from reissner import RectangularPulse
    >>> f = RectangularPulse(0.0, 2.5)
    >>> f([0.0, 1.0, 2.5, 3.0])
    array([0.5, 1. , 0.5, 0. ])
    >>> float(f.limit(2.5, -1)), float(f.limit(2.5, +1))
    (1.0, 0.0)
    """

    t_start: float = 0.0
    t_end: float = 1.0
    value: float = 1.0
    kind = "pulse"

    def __post_init__(self):
        check_finite("t_start", self.t_start)
        check_finite("value", self.value)
        check_increasing("t_end", self.t_end, "t_start", self.t_start)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        inside = np.where((t > self.t_start) & (t < self.t_end), self.value, 0.0)
        return np.where((t == self.t_start) | (t == self.t_end), 0.5 * self.value, inside)[()]

    def limit(self, t, side: int):
        if side == 0:
            return self(t)
        t = np.asarray(t, dtype=float)
        if side > 0:  # from the right: on at t_start, off at t_end
            on = (t >= self.t_start) & (t < self.t_end)
        else:  # from the left: off at t_start, on at t_end
            on = (t > self.t_start) & (t <= self.t_end)
        return np.where(on, self.value, 0.0)[()]


@dataclass(frozen=True)
class Hat(TimeFunction):
    """A triangle (hat): 0 at ``t_start``, ``value`` at ``t_peak``, 0 at ``t_end`` and after.

    Parameters
    ----------
    t_start : float, default 0.0
        Start of the rise (s); 0 before it.
    t_peak : float, default 0.5
        Time of the peak (s), > ``t_start``.
    t_end : float, default 1.0
        End of the fall (s), > ``t_peak``.
    value : float, default 1.0
        The load factor at the peak (dimensionless).

    Raises
    ------
    ValueError
        If a parameter is not a finite number or the times are not increasing.
    """

    t_start: float = 0.0
    t_peak: float = 0.5
    t_end: float = 1.0
    value: float = 1.0
    kind = "hat"

    def __post_init__(self):
        check_finite("t_start", self.t_start)
        check_finite("value", self.value)
        check_increasing("t_peak", self.t_peak, "t_start", self.t_start)
        check_increasing("t_end", self.t_end, "t_peak", self.t_peak)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return np.interp(t, [self.t_start, self.t_peak, self.t_end], [0.0, self.value, 0.0])[()]


@dataclass(frozen=True)
class Sine(TimeFunction):
    """A sine: ``f(t) = value · sin(2π · frequency · t + phase)``.

    Parameters
    ----------
    frequency : float, default 1.0
        Frequency (Hz), > 0.
    value : float, default 1.0
        Amplitude of the load factor (dimensionless).
    phase : float, default 0.0
        Phase at t = 0 (rad).

    Raises
    ------
    ValueError
        If ``frequency`` is not > 0, or ``value`` or ``phase`` is not a finite number.
    """

    frequency: float = 1.0
    value: float = 1.0
    phase: float = 0.0
    kind = "sine"

    def __post_init__(self):
        check_positive("frequency", self.frequency)
        check_finite("value", self.value)
        check_finite("phase", self.phase)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return (self.value * np.sin(2.0 * np.pi * self.frequency * t + self.phase))[()]


@dataclass(frozen=True)
class PiecewiseLinear(TimeFunction):
    """A table: linear interpolation between the points, held constant outside them.

    Parameters
    ----------
    times : sequence of float, shape (n,), default (0.0, 1.0)
        The table's times (s), strictly increasing, n >= 1. Stored as a tuple of floats.
    values : sequence of float, shape (n,), default (0.0, 1.0)
        The load factor at each time (dimensionless). Stored as a tuple of floats.

    Raises
    ------
    ValueError
        If ``times`` and ``values`` differ in length or are empty, hold a non-finite number, or ``times``
        is not strictly increasing.

    Examples
    --------
    >>> from reissner import PiecewiseLinear
    >>> PiecewiseLinear(times=(0.0, 1.0, 2.0), values=(0.0, 2.0, 2.0))([0.5, 5.0])
    array([1., 2.])
    """

    times: tuple = field(default=(0.0, 1.0))
    values: tuple = field(default=(0.0, 1.0))
    kind = "table"

    def __post_init__(self):
        times = tuple(float(x) for x in np.atleast_1d(np.asarray(self.times, dtype=float)))
        values = tuple(float(x) for x in np.atleast_1d(np.asarray(self.values, dtype=float)))
        if len(times) < 1 or len(times) != len(values):
            raise ValueError(
                f"times and values must have the same length >= 1, got {len(times)} and {len(values)}"
            )
        check_finite("times", times)
        check_finite("values", values)
        if np.any(np.diff(times) <= 0):
            raise ValueError(f"times must be strictly increasing, got {list(times)}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    def __call__(self, t):
        return np.interp(np.asarray(t, dtype=float), self.times, self.values)[()]


@dataclass(frozen=True)
class SpinUp(TimeFunction):
    """A smooth spin-up to a constant rate (the B2 manoeuvre), as an angle (rad).

    The angle for the rate ``omega`` reached at ``t_ramp`` = T:
    f(t) = (ω/T)[t²/2 + (T/2π)²(cos(2πt/T) − 1)] for 0 ≤ t ≤ T, ω(t − T/2) after, 0 before.
    Its rate and acceleration are continuous. Used as the time function of a prescribed rotation of
    amplitude 1 (rad).

    Parameters
    ----------
    omega : float, default 1.0
        The final rate (rad/s).
    t_ramp : float, default 1.0
        Time the final rate is reached (s), > 0.

    Raises
    ------
    ValueError
        If ``omega`` is not a finite number or ``t_ramp`` is not > 0.
    """

    omega: float = 1.0
    t_ramp: float = 1.0
    kind = "spin_up"

    def __post_init__(self):
        check_finite("omega", self.omega)
        check_positive("t_ramp", self.t_ramp)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        T, w = self.t_ramp, self.omega
        tc = np.clip(t, 0.0, T)
        ramp = (w / T) * (tc**2 / 2 + (T / (2 * np.pi)) ** 2 * (np.cos(2 * np.pi * tc / T) - 1.0))
        return np.where(t <= T, ramp, w * (t - T / 2))[()]


#: Model-file names of the time functions.
TIME_FUNCTIONS: dict[str, type[TimeFunction]] = {
    cls.kind: cls for cls in (Constant, Ramp, RectangularPulse, Hat, Sine, PiecewiseLinear, SpinUp)
}
