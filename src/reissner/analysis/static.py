"""Static equilibrium by load stepping with Newton: f_int(q) = λ F_ref, λ from 0 to 1."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from reissner.assembly.assembler import Assembly
from reissner.model._validate import check_finite, check_int
from reissner.model.model import Model
from reissner.solvers.newton import NewtonFailure, NewtonOptions, newton_solve

__all__ = ["StaticResult", "solve_static"]

log = logging.getLogger(__name__)


@dataclass
class StaticResult:
    """Converged load steps. lam [ns] load factors (step 0 is the unloaded reference); q [ns, n_nodes, 3];
    resultants [ns, n_elements, 3] (N, Q, M); newton_iterations [ns]."""

    lam: np.ndarray
    q: np.ndarray
    resultants: np.ndarray
    newton_iterations: np.ndarray
    info: dict

    @property
    def final(self) -> np.ndarray:
        """Final configuration [n_nodes, 3]."""
        return self.q[-1]


def solve_static(
    model: Model,
    n_steps: int = 10,
    newton: NewtonOptions | None = None,
    time: float | None = None,
    max_cutbacks: int = 8,
    solver: str = "auto",
) -> StaticResult:
    """Load stepping in ``n_steps`` equal increments of λ. The reference load is the sum of the loads and
    gravity, each load times its time function at ``time`` when given (otherwise time functions are
    ignored). Prescribed dofs take their values at ``time`` (or 0) and are not scaled by λ.
    A load step whose Newton iteration fails is halved, up to ``max_cutbacks`` times (logged); if it still
    fails, the :class:`NewtonFailure` raised carries the converged steps as ``result`` (a StaticResult)."""
    check_int("n_steps", n_steps, minimum=1)
    check_int("max_cutbacks", max_cutbacks, minimum=0)
    if time is not None:
        check_finite("time", time)
    newton = NewtonOptions() if newton is None else newton
    asm = Assembly(model, solver=solver)
    if time is None:
        f_ref = asm.reference_load()
    else:
        f_ref = asm.external_force(time)
    free = asm.free
    q, _ = model.initial_state()
    q[asm.constrained] = asm.constrained_values(0.0 if time is None else time)
    lams, qs, its = [0.0], [q.copy()], [0]

    def make_fun(lam):
        fe = lam * f_ref

        def fun(x, need_matrix):
            qq = q.copy()
            qq[free] = x
            f, out = asm.internal(qq, need_matrix)
            load = fe
            if asm.has_follower_loads:
                ff, dF = asm.follower_force(time, qq)
                load = fe + lam * ff
            R = (f - load)[free]
            scale = max(float(np.abs(f[free]).max()), float(np.abs(load[free]).max()))
            A = None
            if need_matrix:
                A = asm.system.assemble(out.tangent)
                if asm.has_follower_loads:
                    asm.add_follower_tangent(A, dF, lam)
            return R, A, scale

        return fun

    lam, dlam, depth = 0.0, 1.0 / n_steps, 0
    while lam < 1.0 - 1e-14:
        target = lam + dlam
        if target > 1.0 - 1e-12:  # land exactly on λ = 1, not on a sum of increments
            target = 1.0
        try:
            x, info = newton_solve(
                make_fun(target), q[free], asm.system, newton, asm.length_scale, asm.force_floor
            )
        except NewtonFailure as exc:
            if depth >= max_cutbacks:
                failure = NewtonFailure(
                    f"static load step to λ = {target:.6g} failed after {depth} cut-backs: {exc}", exc.info
                )
                failure.result = _result(asm, lams, qs, its, depth)  # the steps computed, kept
                raise failure from exc
            depth += 1
            dlam *= 0.5
            log.warning("static step to λ = %.6g failed; halving the load increment to %.3g", target, dlam)
            continue
        q = q.copy()
        q[free] = x
        lam = target
        lams.append(lam)
        qs.append(q.copy())
        its.append(info.iterations)
    return _result(asm, lams, qs, its, depth)


def _result(asm: Assembly, lams: list, qs: list, its: list, cutbacks: int) -> StaticResult:
    q_arr = np.array([asm.nodal(qq) for qq in qs])
    res = np.array([asm.resultants(qq) for qq in qs])
    return StaticResult(
        lam=np.array(lams),
        q=q_arr,
        resultants=res,
        newton_iterations=np.array(its),
        info={"cutbacks": cutbacks},
    )
