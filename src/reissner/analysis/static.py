"""Static equilibrium by load stepping with Newton: f_int(q) = λ F_ref, λ from 0 to 1."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from reissner.assembly.assembler import Assembly
from reissner.model._validate import check_finite, check_int
from reissner.model.model import Model
from reissner.solvers.newton import ROUND, NewtonFailure, NewtonOptions, newton_solve

__all__ = ["StaticResult", "StaticStep", "solve_static"]

log = logging.getLogger(__name__)


@dataclass
class StaticResult:
    """The converged load steps of a static analysis.

    :func:`~reissner.solve_static`, :func:`~reissner.solve_displacement_control` and
    :func:`~reissner.solve_arclength` return one; ns is the number of converged steps, step 0 the
    unloaded reference state.

    Parameters
    ----------
    lam : numpy.ndarray, shape (ns,)
        Load factor λ of each step (dimensionless; 0 at step 0).
    q : numpy.ndarray, shape (ns, n_nodes, 3)
        Nodal (x, y, θ) of each step (m, m, rad).
    resultants : numpy.ndarray, shape (ns, n_elements, 3)
        Material stress resultants (N, Q, M) (N, N, N m) of each element at its Gauss point.
    newton_iterations : numpy.ndarray of int, shape (ns,)
        Newton iterations (linear solves) of each step; 0 at step 0.
    info : dict
        Counters, e.g. ``info["cutbacks"]``; a traced path adds its arc lengths and monitored dof.
    status : str, default "completed"
        "completed", or "interrupted" when ``should_stop`` ended the analysis early (a traced path may
        also report why it stopped).

    Attributes
    ----------
    final : numpy.ndarray, shape (n_nodes, 3)
        The last converged configuration, ``q[-1]``.
    """

    lam: np.ndarray
    q: np.ndarray
    resultants: np.ndarray
    newton_iterations: np.ndarray
    info: dict
    status: str = "completed"

    @property
    def final(self) -> np.ndarray:
        """Final configuration [n_nodes, 3]."""
        return self.q[-1]


@dataclass(frozen=True)
class StaticStep:
    """One converged step of a static analysis, as handed to ``on_step`` the moment it converges.

    index: 0 for the reference state, then 1, 2, ...; lam: load factor; q [n_nodes, 3]: x, y (m), θ (rad);
    resultants [n_elements, 3]: N, Q (N), M (N·m); newton_iterations; for a traced path also arc (the
    step's arc length or controlled increment, 0 for step 0), monitor (node, dof name) or None, and
    displacement (the monitored dof minus its reference value, m or rad)."""

    index: int
    lam: float
    q: np.ndarray
    resultants: np.ndarray
    newton_iterations: int
    arc: float | None = None
    monitor: tuple[int, str] | None = None
    displacement: float | None = None


#: ``on_step`` callback of the static solvers: called with each converged step, in order.
OnStep = Callable[[StaticStep], None]


def solve_static(
    model: Model,
    n_steps: int = 10,
    newton: NewtonOptions | None = None,
    time: float | None = None,
    max_cutbacks: int = 8,
    solver: str = "auto",
    on_step: OnStep | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> StaticResult:
    """Solve the static equilibrium by load stepping in ``n_steps`` equal increments of λ.

    The reference load is the sum of the loads and gravity, each load times its time function at ``time``
    when given (otherwise time functions are ignored). Prescribed dofs take their values at ``time`` (or 0)
    and are not scaled by λ. Each step is solved by Newton's method from the previous one. A load step
    whose Newton iteration fails is halved, up to ``max_cutbacks`` times (logged as a warning).

    Parameters
    ----------
    model : Model
        The model; its masses and initial velocities are not used.
    n_steps : int, default 10
        Number of equal load increments from λ = 0 to λ = 1, >= 1.
    newton : NewtonOptions, optional
        Convergence test and iteration limit (default ``NewtonOptions()``).
    time : float, optional
        Time (s) at which the loads' time functions and the prescribed motion are evaluated; None ignores
        the time functions (every load at its full value) and puts the prescribed dofs at their reference.
    max_cutbacks : int, default 8
        How many times a failing load increment may be halved, >= 0.
    solver : {"auto", "banded", "sparse"}, default "auto"
        Linear solver of the Newton steps.
    on_step : callable, optional
        ``on_step(step)`` receives every converged step as a
        :class:`~reissner.analysis.static.StaticStep`, the reference state first, as it converges
        (the command line streams them to ``results.nc``).
    should_stop : callable, optional
        ``should_stop()`` is polled after each step; a true value ends the analysis there with status
        "interrupted".

    Returns
    -------
    StaticResult
        The converged steps, ns = n_steps + 1 (more after cut-backs): ``lam`` (ns,), ``q``
        (ns, n_nodes, 3) in (m, m, rad), ``resultants`` (ns, n_elements, 3) in (N, N, N m).

    Raises
    ------
    ValueError
        If ``n_steps`` or ``max_cutbacks`` is not a non-negative integer (``n_steps`` >= 1), ``time`` is
        not finite, ``solver`` is not a known name, or the model cannot be analysed (no elements, nodes
        without elements, a dof both fixed and prescribed).
    NewtonFailure
        If a load step still fails after ``max_cutbacks`` halvings; its ``result`` attribute holds the
        steps that converged (a :class:`StaticResult`).

    See Also
    --------
    solve_displacement_control, solve_arclength : Paths past limit points.

    Examples
    --------
    Mattiasson's cantilever under a tip load with PL²/EI = 1 (tip deflection 0.3017 L):

    >>> import reissner
    >>> from reissner.model.library import tip_loaded_cantilever
    >>> static = reissner.solve_static(tip_loaded_cantilever(n_elements=8), n_steps=4)
    >>> static.status, static.lam
    ('completed', array([0.  , 0.25, 0.5 , 0.75, 1.  ]))
    >>> static.q.shape
    (5, 9, 3)
    >>> round(float(-static.final[-1, 1]), 3)
    0.301
    """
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
    steps = _Steps(asm, on_step)
    steps.add(0.0, q, 0)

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
            absum = (asm.absolute_force(out, qq) + np.abs(load))[free]  # the round-off of R: its terms
            fun.round_off = (ROUND * float(absum.max(initial=0.0)), 0.0, 0.0)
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
            x, info = newton_solve(make_fun(target), q[free], asm.system, newton, asm.length_scale)
        except NewtonFailure as exc:
            if depth >= max_cutbacks:
                failure = NewtonFailure(
                    f"static load step to λ = {target:.6g} failed after {depth} cut-backs: {exc}", exc.info
                )
                failure.result = steps.result(depth)  # the steps computed, kept
                raise failure from exc
            depth += 1
            dlam *= 0.5
            log.warning("static step to λ = %.6g failed; halving the load increment to %.3g", target, dlam)
            continue
        q = q.copy()
        q[free] = x
        lam = target
        steps.add(lam, q, info.iterations)
        if should_stop is not None and should_stop():
            log.warning("static analysis interrupted after %d steps at λ = %.6g", len(steps.lams) - 1, lam)
            return steps.result(depth, "interrupted")
    return steps.result(depth)


class _Steps:
    """The converged steps of a load stepping, each handed to ``on_step`` as it is added (internal)."""

    def __init__(self, asm: Assembly, on_step: OnStep | None):
        self.asm, self.on_step = asm, on_step
        self.lams: list[float] = []
        self.qs: list[np.ndarray] = []
        self.res: list[np.ndarray] = []
        self.its: list[int] = []

    def add(self, lam: float, q: np.ndarray, iterations: int) -> None:
        nodal, res = self.asm.nodal(q), self.asm.resultants(q)
        self.lams.append(lam)
        self.qs.append(nodal)
        self.res.append(res)
        self.its.append(iterations)
        if self.on_step is not None:
            self.on_step(StaticStep(len(self.lams) - 1, float(lam), nodal, res, int(iterations)))

    def result(self, cutbacks: int, status: str = "completed") -> StaticResult:
        return StaticResult(
            lam=np.array(self.lams),
            q=np.array(self.qs),
            resultants=np.array(self.res),
            newton_iterations=np.array(self.its),
            info={"cutbacks": cutbacks},
            status=status,
        )
