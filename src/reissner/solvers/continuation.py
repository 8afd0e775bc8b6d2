"""Newton globalisation for one time step: continuation in the step length.

Newton from the explicit predictor can miss the solution of a large, strongly nonlinear step (measured:
B1 with EC at Δt = 0.5 fails at t = 2; trapezoidal at t = 10.5). The step equations of length h have the
trivial solution q_n at h = 0 and depend smoothly on h, so they are solved for h rising from 0 to Δt:
first increment Δt/8, halved on a Newton failure, doubled after an easy solve (≤ 4 iterations), each
solve started from the linear extrapolation of the previous two solutions. The result solves the
equations of the full step Δt — the same discrete scheme, not a smaller step. (Cut-back, which changes
the step, is the next line of defence: :class:`reissner.analysis.simulate.StepControl`.)
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from reissner.solvers.linear import LinearSystem
from reissner.solvers.newton import NewtonFailure, NewtonInfo, NewtonOptions, newton_solve

__all__ = ["continuation_solve"]

log = logging.getLogger(__name__)


def continuation_solve(
    make_residual: Callable[[float], Callable],
    x_start: np.ndarray,
    predictor: Callable[[float], np.ndarray],
    dt: float,
    system: LinearSystem,
    options: NewtonOptions,
    length_scale: float,
    min_fraction: float = 1e-6,
) -> tuple[np.ndarray, NewtonInfo]:
    """Solve ``make_residual(dt)`` by continuation in h ∈ (0, dt]. ``x_start`` is the solution at h = 0
    (q_n on the free dofs), ``predictor(h)`` the scheme's own predictor for the first solve (the residual
    functions carry their round-off, :func:`~reissner.solvers.newton.round_off`). Returns (x, NewtonInfo
    of the last solve with ``iterations`` summed over all solves). Raises :class:`NewtonFailure` when the
    increment falls below ``min_fraction · dt``."""
    hs, xs = [0.0], [np.array(x_start, dtype=float)]
    h, dh, total, solves = 0.0, dt / 8.0, 0, 0
    info = NewtonInfo()
    while h < dt:
        hn = min(h + dh, dt)
        fun = make_residual(hn)
        if len(xs) > 1:
            x0 = xs[-1] + (xs[-1] - xs[-2]) * (hn - hs[-1]) / (hs[-1] - hs[-2])
        else:
            x0 = predictor(hn)
        try:
            x, info = newton_solve(fun, x0, system, options, length_scale)
        except NewtonFailure as exc:
            total += exc.info.iterations
            dh *= 0.5
            if dh < min_fraction * dt:
                exc.info.iterations = total
                raise NewtonFailure(
                    f"continuation in the step length stalled at h = {h:.3g} of dt = {dt:.3g}: {exc}",
                    exc.info,
                ) from exc
            continue
        total += info.iterations
        solves += 1
        hs.append(hn)
        xs.append(x)
        h = hn
        if info.iterations <= 4:
            dh *= 2.0
    info.iterations = total
    log.info("step of dt = %.3g solved by continuation: %d solves, %d iterations", dt, solves, total)
    return xs[-1], info
