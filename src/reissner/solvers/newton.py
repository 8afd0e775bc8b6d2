"""Newton's method with a scale-aware convergence test, counters and a residual history."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from reissner.model._validate import check_int, check_positive
from reissner.solvers.linear import LinearSystem

__all__ = [
    "NewtonOptions",
    "NewtonInfo",
    "NewtonFailure",
    "newton_solve",
    "round_off",
    "ROUND",
    "ENERGY_ROUND",
]

#: The residual's round-off floor as a multiple of the largest sum A_i of the absolute values of the terms
#: assembled into an entry (:func:`reissner.assembly.compiled.residual_norms`, whose element terms count the
#: sizes of the strains' own terms and of the unknowns): an upper bound of the level at which Newton stalls
#: and far below rtol·F (tests/test_round_off.py, on the flying beam at 1 000 elements).
ROUND = np.finfo(float).eps
#: The energy test's tolerance: the step's energy error |R·Δx| at most ENERGY_ROUND · F · ‖Δx‖₁ (the
#: round-off of the work of the step's largest force F over its increments). On the flying beam (10
#: elements, Δt = 0.1, EC) |R·Δx| where Newton stalls is 0.002–0.03 of it; 32 rather than 8 saves P1
#: (1 000 elements) 0.27 iterations per step and keeps the drift tests under 1e-13 (docs/robustness.md).
ENERGY_ROUND = 32.0 * np.finfo(float).eps

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class NewtonOptions:
    """Newton options: the convergence test, the iteration limit and the continuation fallback.

    A Newton iteration has converged when ``‖R‖∞ ≤ max(rtol · F, R_floor)``, F the force scale of the
    step (the largest of the inertial, internal and external force norms that make up R, N) and R_floor
    the round-off of the evaluation, ``ε · max_i A_i`` (N; A_i the sum of the absolute values of the terms
    assembled into entry i, formed with R), counted only after a correction; a scheme with an energy
    identity also needs its step's energy error ``|R·Δx|`` within ``32ε · F · ‖Δx‖₁`` (J; the round-off of
    the work of the step's largest force over its increments); or when a correction
    ``‖δx‖∞ ≤ xtol · ℓ`` (ℓ the model's length scale, m) comes at a residual already within 1e3 times
    that target (the round-off stall).

    Parameters
    ----------
    rtol : float, default 1e-10
        Residual tolerance relative to the force scale (dimensionless), 0 < rtol < 1.
    xtol : float, default 1e-13
        Correction tolerance relative to the model's length scale (dimensionless), > 0.
    max_iterations : int, default 25
        Newton iterations (linear solves) per solve, >= 1.
    continuation : bool, default True
        When Newton fails on a time step, solve the same step by continuation in the step length
        (:mod:`reissner.solvers.continuation`) before giving up.

    Raises
    ------
    ValueError
        If ``rtol`` is not in (0, 1), ``xtol`` is not > 0, or ``max_iterations`` is not an integer >= 1.

    Examples
    --------
    >>> from reissner import NewtonOptions
    >>> NewtonOptions(rtol=1e-8, max_iterations=40)
    NewtonOptions(rtol=1e-08, xtol=1e-13, max_iterations=40, continuation=True)
    """

    rtol: float = 1e-10
    xtol: float = 1e-13
    max_iterations: int = 25
    continuation: bool = True

    def __post_init__(self):
        check_positive("NewtonOptions.rtol", self.rtol)
        if not self.rtol < 1.0:
            raise ValueError(
                "NewtonOptions.rtol must be < 1 (a residual relative to the step's force scale), "
                f"got {self.rtol!r}"
            )
        check_positive("NewtonOptions.xtol", self.xtol)
        check_int("NewtonOptions.max_iterations", self.max_iterations, minimum=1)


@dataclass
class NewtonInfo:
    """iterations: number of linear solves; residuals: ‖R‖∞ before each solve and at the end (N);
    scale: force scale F of the last evaluation (N); converged_by: "residual" or "increment"."""

    iterations: int = 0
    residuals: list = field(default_factory=list)
    scale: float = 0.0
    converged_by: str = ""


class NewtonFailure(RuntimeError):
    """Newton's method did not converge; a subclass of RuntimeError.

    Raised by the static analyses (:func:`reissner.solve_static` and the path followers, carrying the
    steps that converged as ``result``) and by a time step that cannot be solved.

    Parameters
    ----------
    message : str
        What did not converge and why.
    info : reissner.solvers.newton.NewtonInfo
        The iteration count, the residual history ‖R‖∞ (N) and the force scale (N).

    Attributes
    ----------
    info : reissner.solvers.newton.NewtonInfo
        As given.
    """

    def __init__(self, message: str, info: NewtonInfo):
        super().__init__(message)
        self.info = info


ResidualFn = Callable[[np.ndarray, bool], tuple[np.ndarray, np.ndarray | None, float]]


def round_off(fun) -> tuple[float, float, float]:
    """(R_floor (N), energy error ``|R·Δx|`` (J), its tolerance (J)) of the latest evaluation of a residual
    function ``fun``, from its attribute ``round_off`` (set at each evaluation; zeros without it)."""
    return getattr(fun, "round_off", (0.0, 0.0, 0.0))


def converged(res: float, target: float, floor: float, it: int, energy: float, energy_tol: float) -> bool:
    """The convergence test of a residual norm ``res`` (N) at iteration ``it``: ``res ≤ max(target,
    floor)`` with the round-off ``floor`` counted only after a correction (the linear solve resolves a
    load below it), and, for a scheme with an energy identity, the step's energy error ``energy`` (J)
    within ``energy_tol`` (a scheme without one passes 0, 0). The one rule of both Newtons: the compiled
    one jits it (:mod:`reissner.solvers.compiled_newton`)."""
    return res <= max(target, floor if it > 0 else 0.0) and energy <= energy_tol


def rate_predicts(r: float, r_prev: float, target: float) -> bool:
    """Whether the residual after the correction from norm ``r`` (the one before it ``r_prev``) is expected
    far below ``target`` under Newton's quadratic rate, r₊ ≈ r³/r₋²: then its evaluation skips the matrix
    (≈ 60 % of an element pass at N ≥ 1 000), and is repeated with it if the guess fails. Shared by both
    Newtons, as :func:`converged`."""
    if not (r_prev > 0.0) or r >= r_prev:
        return False
    return r * (r / r_prev) ** 2 <= 1e-2 * target


def _converged(res: float, target: float, it: int, fun) -> bool:
    """:func:`converged` for the latest evaluation of ``fun``."""
    floor, energy, energy_tol = round_off(fun)
    return converged(res, target, floor, it, energy, energy_tol)


def newton_solve(
    fun: ResidualFn,
    x0: np.ndarray,
    system: LinearSystem,
    options: NewtonOptions,
    length_scale: float = 1.0,
) -> tuple[np.ndarray, NewtonInfo]:
    """Solve R(x) = 0. ``fun(x, need_matrix) -> (R [n], matrix storage or None, force scale F)``; a
    ``fun.round_off`` set at each evaluation gives the round-off of R and the energy test
    (:func:`round_off`, :class:`NewtonOptions`)."""
    x = np.array(x0, dtype=float)
    info = NewtonInfo()
    need = True
    for it in range(options.max_iterations + 1):
        R, A, scale = fun(x, need)
        res = float(np.abs(R).max()) if R.size else 0.0
        if not need and not _converged(res, options.rtol * scale, it, fun) and it < options.max_iterations:
            R, A, scale = fun(x, True)  # predicted converged, but not: the same evaluation, with the matrix
        info.residuals.append(res)
        info.scale = scale
        if not np.isfinite(res):
            raise NewtonFailure(f"residual is not finite (NaN or Inf) at iteration {it}", info)
        if _converged(res, options.rtol * scale, it, fun):
            info.converged_by = "residual"
            return x, info
        if it == options.max_iterations:
            break
        try:
            dx = system.solve(A, -R)
        except np.linalg.LinAlgError as exc:  # a failed step like any other: cut-back and reports apply
            raise NewtonFailure(f"singular tangent at iteration {it} ({exc})", info) from None
        info.iterations += 1
        if not np.all(np.isfinite(dx)):
            raise NewtonFailure(
                f"Newton correction is not finite at iteration {it} (singular tangent?)", info
            )
        x += dx
        floor = round_off(fun)[0]
        target = floor if res <= options.rtol * scale else max(options.rtol * scale, floor)
        need = not _predicted_converged(info.residuals, target)
        if np.abs(dx).max() <= options.xtol * length_scale and res <= max(
            1e3 * options.rtol * scale, 1e3 * floor
        ):
            R, _, scale = fun(x, False)
            info.residuals.append(float(np.abs(R).max()))
            info.converged_by = "increment"
            return x, info
    raise not_converged(options, info)


def _predicted_converged(residuals: list[float], target: float) -> bool:
    """:func:`rate_predicts` from the last two norms of ``residuals``."""
    return len(residuals) >= 2 and rate_predicts(residuals[-1], residuals[-2], target)


def not_converged(options: NewtonOptions, info: NewtonInfo) -> NewtonFailure:
    """The failure of a Newton run that used all ``options.max_iterations``, with its residual history."""
    hist = ", ".join(f"{r:.3e}" for r in info.residuals[-6:])
    return NewtonFailure(
        f"Newton did not converge in {options.max_iterations} iterations: ‖R‖∞ history (last 6) [{hist}] "
        f"against the target {options.rtol * info.scale:.3e} (rtol {options.rtol:g} × force scale "
        f"{info.scale:.3e})",
        info,
    )
