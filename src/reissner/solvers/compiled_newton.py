"""One compiled Newton solve for any scheme's step, on a banded system.

A scheme supplies ``evaluate(m, w, s, c, need_matrix) -> (‖R‖∞, force scale F)``: it reads the unknowns
from ``w.x`` [nx] (band order), writes the residual R into ``w.rhs`` [nx] (band order) and, if
``need_matrix``, the tangent ∂R/∂x into the band storage ``w.ab`` [nx, 3b+1] (LAPACK's layout,
:mod:`reissner.solvers.banded`); it also writes the residual's round-off floor ``c[4]`` (N: ε-multiple of
the largest sum of the absolute values of the terms assembled into one entry,
:func:`~reissner.assembly.compiled.residual_norms`) and, for a scheme with an energy identity, the step's
energy error ``c[8] = |R·Δx|`` (J) and its tolerance ``c[9]`` (``c[8] = 0`` for the others).
:func:`newton` runs the convergence test of :func:`~reissner.solvers.newton.newton_solve` (same rules, same
counters: ``‖R‖∞ ≤ max(rtol·F, floor)`` with the floor only after a correction, and ``c[8] ≤ c[9]``; or
a correction ``‖δx‖∞ ≤ xtol·ℓ`` at a residual within 10³ of that target; the evaluation after a correction
predicted to converge skips the matrix and is repeated with it if the guess fails; a correction asked for
by the energy test alone reuses the last factorization) and the pivoted banded LU. Everything runs inside
the caller's compiled code; the scheme's entry kernel passes its own ``evaluate`` (numba specialises
:func:`newton` for it; the entry kernel is what numba caches).

``c`` is the step's control vector (:data:`CONTROL`): Δt (s), rtol, xtol, ℓ (m), floor (N), the iteration
limit, two entries a scheme's kernels may use between predict and evaluate, the energy error and its
tolerance (J).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from reissner.solvers.banded import gbtrf, gbtrs
from reissner.solvers.newton import NewtonFailure, NewtonInfo, NewtonOptions, not_converged
from reissner.solvers.newton import converged as _converged_rule
from reissner.solvers.newton import rate_predicts as _rate_predicts

__all__ = ["Work", "make_work", "newton", "raise_for_status", "CONTROL"]

# Status codes of a compiled Newton solve.
OK_RESIDUAL, OK_INCREMENT, NOT_FINITE_RESIDUAL, NOT_FINITE_CORRECTION, NOT_CONVERGED, SINGULAR = range(6)

#: Entries of the control vector c.
CONTROL = (
    "dt",
    "rtol",
    "xtol",
    "length_scale",
    "floor",
    "max_iterations",
    "scheme_0",
    "scheme_1",
    "energy",
    "energy_tol",
)


#: Rows of ``Work.v`` (vectors over the dofs) and of ``Work.el`` (element arrays), named for their usual
#: contents; a scheme documents what it keeps where. Why packed: every array of a struct argument costs
#: compile time in every kernel that takes the struct (≈ 10 ms per array and function, measured).
#: FOL, FOL2 the load applied in the latest evaluation (dead loads plus the follower loads there);
#: ABS_F (ABS_F2 of a second force or stage) the sums of the absolute values of the force terms assembled
#: into each entry (the residual's round-off, assembly.compiled.residual_norms).
Q, Q2, DV, DV2, FINT, FINT2, INERTIA, INERTIA2, FULL, FULL2, FN, AUX, AUX2, AUX3, AUX4, AUX5 = range(16)
FOL, FOL2 = 16, 17
ABS_F, ABS_F2 = 18, 19
N_VECTORS = 20
STRESS, STRESS2, STRESS_N, DSTRAIN, DSTRAIN2 = range(5)
N_ELEMENT_ARRAYS = 5


class Work(NamedTuple):
    """Work arrays of one run, reused by every step (nx unknowns, nd dofs, ne elements, b half bandwidth).

    x, rhs [nx] the unknowns and the residual (band order); ab [nx, 3b+1] the Newton matrix; ipiv [nx];
    hist [max_iterations + 2] residual norms; kl [1] the half bandwidth of x's system; v [20, nd] vectors
    (rows :data:`Q` …); el [5, ne, 3] element arrays (rows :data:`STRESS` …); r6 [8, 1, 6], r7 [2, 1, 7],
    r3 [2, 1, 3] element rows; Ke [2, 6, 6], Kb [1, 12, 12] element matrices (scratch)."""

    x: np.ndarray
    rhs: np.ndarray
    ab: np.ndarray
    ipiv: np.ndarray
    hist: np.ndarray
    kl: np.ndarray
    v: np.ndarray
    el: np.ndarray
    r6: np.ndarray
    r7: np.ndarray
    r3: np.ndarray
    Ke: np.ndarray
    Kb: np.ndarray


def make_work(nx: int, kl: int, nd: int, ne: int, max_iterations: int) -> Work:
    """Zeroed :class:`Work` for nx unknowns of half bandwidth kl on a model of nd dofs and ne elements."""
    z = np.zeros
    return Work(
        x=z(nx),
        rhs=z(nx),
        ab=z((nx, 3 * kl + 1)),
        ipiv=z(nx, dtype=np.int64),
        hist=z(max_iterations + 2),
        kl=np.array([kl], dtype=np.int64),
        v=z((N_VECTORS, nd)),
        el=z((N_ELEMENT_ARRAYS, ne, 3)),
        r6=z((8, 1, 6)),
        r7=z((2, 1, 7)),
        r3=z((2, 1, 3)),
        Ke=z((2, 6, 6)),
        Kb=z((1, 12, 12)),
    )


#: the convergence test and Newton's rate prediction, the rules of :mod:`reissner.solvers.newton`
converged = njit(cache=True, inline="always")(_converged_rule)
rate_predicts = njit(cache=True, inline="always")(_rate_predicts)


@njit(cache=True, inline="always")
def predicted_converged(hist, nh, target):  # pragma: no cover
    """:func:`~reissner.solvers.newton.rate_predicts` from the last two residual norms of hist[:nh]."""
    return nh >= 2 and rate_predicts(hist[nh - 1], hist[nh - 2], target)


@njit(cache=True, inline="always")
def chord_converges(r, r_prev, target):  # pragma: no cover
    """Whether a correction from the residual norm ``r`` with the previous iterate's factorization (a chord
    step) is expected to bring the residual far below ``target``: the tangent has changed by about r/r₋
    relative since it was factored (Newton's quadratic rate), so that r₊ ≈ r²/r₋. Measured on P1 at
    10 000 elements (EC, Δt = 0.01): r = 1.7e3, 2.6, 3.9e-7 N, the chord from the last ends at 1e-11 N
    against rtol·F = 8e-9 N, without the third element tangent and factorization."""
    if not (r_prev > 0.0) or r >= r_prev:
        return False
    return r * (r / r_prev) <= 1e-2 * target


@njit(cache=True, error_model="numpy", inline="always")
def newton(evaluate, m, w, s, c):  # pragma: no cover
    """Solve the step's R(x) = 0 from the start ``w.x``; on return w.x holds the solution and the buffers
    the scheme's evaluate wrote hold its last evaluation (at the solution). Returns (status, linear solves,
    number of residual norms in w.hist, force scale F of the last evaluation)."""
    rtol, xtol, ls = c[1], c[2], c[3]
    max_it = int(c[5])
    kl = w.kl[0]
    x, rhs = w.x, w.rhs  # read once (kernel_args)
    nx = x.shape[0]
    nh = 0
    iterations = 0
    status = NOT_CONVERGED
    scale = 0.0
    # runtime booleans, not literals: a literal True/False argument would compile evaluate once per value
    full = max_it >= 0
    need = full
    it = 0
    # evaluate has one call site (it is inlined there): ``redo`` repeats an evaluation whose skipped matrix
    # was needed after all (same x), ``last`` is the evaluation after a converged correction
    redo = not full
    last = not full
    while True:
        res, scale = evaluate(m, w, s, c, need)
        floor = c[4]  # the round-off of this evaluation's sums
        if last:
            w.hist[nh] = res
            nh += 1
            status = OK_INCREMENT
            break
        done = converged(res, rtol * scale, floor, it, c[8], c[9])
        # where the matrix was skipped and the residual meets its test but the energy test asks for more,
        # or is small enough that the tangent has barely changed (chord_converges): one more correction
        # with the factorization of the previous iterate (a chord step) instead of a new matrix
        chord = (
            not need
            and not redo
            and not done
            and it > 0
            and it < max_it
            and (
                converged(res, rtol * scale, floor, it, 0.0, 0.0)
                or chord_converges(res, w.hist[nh - 1], max(rtol * scale, floor))
            )
        )
        if not need and not redo and not done and not chord and it < max_it and np.isfinite(res):
            need = full  # predicted converged, but not: the same evaluation again, with the matrix
            redo = full
            continue
        redo = not full
        w.hist[nh] = res
        nh += 1
        if not np.isfinite(res):
            status = NOT_FINITE_RESIDUAL
            break
        if done:
            status = OK_RESIDUAL
            break
        if it == max_it:
            break
        # skip the matrix where the next residual is expected far below its target; with an energy test
        # (c[9] > 0) already where it is expected to meet rtol: a chord step follows if the energy asks
        target = max(rtol * scale, floor)
        if chord:
            need = not full  # the chord's residual is expected at round-off: no matrix next either
        else:
            need = not predicted_converged(w.hist, nh, 1e2 * target if c[9] > 0.0 else target)
            if need and nh >= 2 and w.hist[nh - 2] > 0.0:
                # the next residual (Newton's rate) is expected small enough for a chord step from it
                r, r_prev = w.hist[nh - 1], w.hist[nh - 2]
                need = not chord_converges(r * (r / r_prev) ** 2, r, target)
        for i in range(nx):
            rhs[i] = -rhs[i]
        if not chord and gbtrf(w.ab, kl, kl, w.ipiv) > 0:
            status = SINGULAR
            break
        gbtrs(w.ab, kl, kl, w.ipiv, w.rhs)
        iterations += 1
        dxmax = 0.0
        finite = True
        for i in range(nx):
            d = rhs[i]
            if not np.isfinite(d):
                finite = False
            dxmax = max(dxmax, abs(d))
            x[i] += d
        if not finite:
            status = NOT_FINITE_CORRECTION
            break
        if dxmax <= xtol * ls and res <= max(1e3 * rtol * scale, 1e3 * floor):
            need = not full
            last = full
        it += 1
    return status, iterations, nh, scale


def raise_for_status(status: int, info: NewtonInfo, options: NewtonOptions) -> None:
    """Set ``info.converged_by`` or raise the :class:`NewtonFailure` of :func:`newton_solve` for a status."""
    n = len(info.residuals)
    if status == OK_RESIDUAL:
        info.converged_by = "residual"
    elif status == OK_INCREMENT:
        info.converged_by = "increment"
    elif status == NOT_FINITE_RESIDUAL:
        raise NewtonFailure(f"residual is not finite (NaN or Inf) at iteration {n - 1}", info)
    elif status in (NOT_FINITE_CORRECTION, SINGULAR):
        raise NewtonFailure(f"Newton correction is not finite at iteration {n - 1} (singular tangent?)", info)
    else:
        raise not_converged(options, info)
