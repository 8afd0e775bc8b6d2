"""Static path following: displacement control at a node and the arc-length method (Crisfield).

Equilibrium ``R(u, λ) = f_int(u) − λ P(u) = 0`` on the free dofs, with ``P`` the reference load (all loads
with their time functions ignored or taken at ``time``, plus gravity; follower forces turn with their node)
and ``λ`` the load factor, an unknown here. One more equation closes the system:

* displacement control: the dof ``(node, dof)`` takes prescribed values ``u_c``; λ follows. This passes
  limit points in load (snap-through) but not in the controlled displacement (snap-back).
* arc length (Crisfield 1981, cylindrical for ``psi = 0``, spherical otherwise):
  ``Δuᵀ W Δu + ψ² u_ref² Δλ² = Δl²`` per step, with ``Δu, Δλ`` the increments from the last converged point,
  ``W`` = 1 on translations and ``rotation_scale²`` (m²) on rotations, divided by the number of nodes (so
  ``Δl`` is a root-mean-square nodal increment (m) and means the same on any mesh), ``u_ref²`` the squared
  W-norm of the first tangent displacement per unit λ. Passes limit points in load and in displacement.

Each Newton iteration solves ``K a = −R`` and ``K b = P`` (``K = ∂R/∂u``, two factorisations of the same
matrix, since :meth:`LinearSystem.solve` factorises in place) and sets ``δu = a + δλ b``, with ``δλ`` from the
constraint (linear for displacement control, the smaller-angle root of Crisfield's quadratic for the arc).
The predictor follows the tangent ``b`` with the sign of ``Δu_prevᵀ W b`` (the path keeps its direction
through limit points). The arc length adapts as ``Δl ← Δl·√(N_d/N)`` (factor clipped to [½, 2]) from the
iteration count ``N`` against the desired ``N_d``; a failed step (no convergence, no real root) is retried at
half the arc length. When a step crosses the end load factor the step is redone with λ fixed at that value.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reissner.analysis.static import OnStep, StaticResult, StaticStep
from reissner.assembly.assembler import Assembly
from reissner.model._validate import check_finite, check_int, check_positive
from reissner.model.model import DOF_NAMES, Model
from reissner.solvers.newton import ROUND, NewtonFailure, NewtonOptions, converged

__all__ = ["PathResult", "solve_arclength", "solve_displacement_control", "plot_path"]

log = logging.getLogger(__name__)


@dataclass
class PathResult(StaticResult):
    """A traced equilibrium path (a :class:`StaticResult` whose λ need not be monotonic).

    lam [ns] load factors (step 0 the start); q [ns, n_nodes, 3]; resultants [ns, n_elements, 3];
    newton_iterations [ns]; arc [ns] arc length (or controlled increment) of each step (0 for step 0);
    monitor (node, dof name) or None and displacement [ns] the monitored dof minus its reference value
    (m or rad); status "completed", or the reason the path stopped early; info: counters.
    """

    arc: np.ndarray = field(default_factory=lambda: np.zeros(0))
    monitor: tuple[int, str] | None = None
    displacement: np.ndarray = field(default_factory=lambda: np.zeros(0))
    status: str = "completed"

    def limit_points(self) -> np.ndarray:
        """Indices of the interior steps where λ has a local maximum or minimum along the path."""
        d = np.diff(self.lam)
        return np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0) + 1

    def limit_load(self, which: int = 0, *, step: int | None = None) -> float:
        """λ at limit point number ``which`` along the path (0 the first, −1 the last; the steps of
        :meth:`limit_points`), or at the interior step ``step``, refined by a parabola through the three
        steps there in the cumulative arc-length parameter. IndexError if there is no such limit point or
        step (a path without a limit point has no limit load)."""
        if step is None:
            points = self.limit_points()
            if not -points.size <= which < points.size:
                raise IndexError(
                    f"the path has {points.size} limit point(s): limit point {which} does not exist"
                )
            step = int(points[which])
        elif not 1 <= step <= self.lam.size - 2:
            raise IndexError(f"step {step} is not an interior step of the path (1 … {self.lam.size - 2})")
        s = np.concatenate([[0.0], np.cumsum(self.arc[1:])])
        i = int(step)
        c = np.polyfit(s[i - 1 : i + 2], self.lam[i - 1 : i + 2], 2)
        if c[0] == 0.0:
            return float(self.lam[i])
        return float(np.polyval(c, -c[1] / (2 * c[0])))


def _solve(system, A: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """system.solve, with a singular tangent reported as a failed step (so that the step is cut back)."""
    try:
        return system.solve(A, rhs)
    except np.linalg.LinAlgError as exc:
        raise NewtonFailure(f"singular tangent ({exc})", _info([], 0)) from None


class _Path:
    """Residual, tangent and bordered Newton corrector of one model (internal)."""

    def __init__(
        self,
        model: Model,
        newton: NewtonOptions,
        time: float | None,
        rotation_scale: float | None,
        on_step: OnStep | None = None,
    ):
        self.asm = asm = Assembly(model)
        self.model = model
        self.newton = newton
        self.time = time
        self.f_ref = asm.reference_load() if time is None else asm.external_force(time)
        self.free = asm.free
        q, _ = model.initial_state()
        q[asm.constrained] = asm.constrained_values(0.0 if time is None else time)
        self.q_start = q
        rs = asm.length_scale if rotation_scale is None else float(rotation_scale)
        nd = asm.node_dofs
        w = np.ones(asm.n_dofs)
        w[nd[:, 2]] = rs * rs
        # divided by the number of nodes: Δl is a root-mean-square nodal increment, independent of the mesh
        self.w = w[self.free] / model.n_nodes
        self.rotation_scale = rs
        # the converged steps; each is handed to on_step as it is added
        self.on_step = on_step
        self.monitor: tuple[int, str] | None = None
        self.xs, self.lams, self.its, self.arcs = [], [], [], []
        self.nodal, self.res, self.disp = [], [], []

    def add(self, x: np.ndarray, lam: float, iterations: int, arc: float) -> None:
        """Record a converged step (x the free dofs) and hand it to ``on_step``."""
        asm = self.asm
        q = self.full(x)
        nodal, res = asm.nodal(q), asm.resultants(q)
        disp = 0.0
        if self.monitor is not None:
            k = asm.node_dofs[self.monitor[0], DOF_NAMES.index(self.monitor[1])]
            disp = float(q[k] - self.q_start[k])
        for store, value in zip(
            (self.xs, self.lams, self.its, self.arcs, self.nodal, self.res, self.disp),
            (x.copy(), float(lam), int(iterations), float(arc), nodal, res, disp),
            strict=True,
        ):
            store.append(value)
        if self.on_step is not None:
            step = StaticStep(
                len(self.xs) - 1, float(lam), nodal, res, int(iterations), float(arc), self.monitor, disp
            )
            self.on_step(step)

    def full(self, x: np.ndarray) -> np.ndarray:
        q = self.q_start.copy()
        q[self.free] = x
        return q

    def evaluate(self, x: np.ndarray, lam: float, need_matrix: bool = True):
        """R [nf], P [nf] (∂R/∂λ = −P), matrix storage or None, force scale (N); ``self.floor`` the
        round-off of R (N, :func:`~reissner.solvers.newton.round_off`)."""
        asm = self.asm
        q = self.full(x)
        f, out = asm.internal(q, need_matrix)
        P = self.f_ref.copy()
        dF = None
        if asm.has_follower_loads:
            ff, dF = asm.follower_force(self.time, q)
            P = P + ff
        R = (f - lam * P)[self.free]
        scale = max(float(np.abs(f[self.free]).max()), float(np.abs(lam * P[self.free]).max()))
        absum = (asm.absolute_force(out, q) + np.abs(lam * P))[self.free]
        self.floor = ROUND * float(absum.max(initial=0.0))
        A = None
        if need_matrix:
            A = asm.system.assemble(out.tangent)
            if dF is not None:
                asm.add_follower_tangent(A, dF, lam)
        return R, P[self.free], A, scale

    def solve2(self, A: np.ndarray, R: np.ndarray, P: np.ndarray):
        """a = −K⁻¹R, b = K⁻¹P."""
        sys_ = self.asm.system
        b = _solve(sys_, A.copy(), P)
        a = _solve(sys_, A, -R)
        return a, b

    def tangent(self, x: np.ndarray, lam: float) -> np.ndarray:
        R, P, A, _ = self.evaluate(x, lam)
        return _solve(self.asm.system, A, P)

    def correct(self, x, lam, constraint):
        """Newton on (u, λ) from (x, lam) with ``constraint(dx, dlam, a, b) -> δλ`` (None: no real root).
        Returns (x, lam, iterations); raises NewtonFailure."""
        opt = self.newton
        x = x.copy()
        history = []
        for it in range(opt.max_iterations + 1):
            R, P, A, scale = self.evaluate(x, lam)
            res = float(np.abs(R).max()) if R.size else 0.0
            history.append(res)
            if not np.isfinite(res):
                raise NewtonFailure(f"residual is not finite at iteration {it}", _info(history, it))
            if it > 0 and converged(res, opt.rtol * scale, self.floor, it, 0.0, 0.0):  # λ needs a correction
                return x, lam, it
            if it == opt.max_iterations:
                break
            a, b = self.solve2(A, R, P)
            if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
                raise NewtonFailure(f"correction is not finite at iteration {it}", _info(history, it))
            dlam = constraint(x, lam, a, b)
            if dlam is None:
                raise NewtonFailure("the arc-length constraint has no real root", _info(history, it))
            x = x + a + dlam * b
            lam = lam + dlam
        hist = ", ".join(f"{r:.3e}" for r in history[-6:])
        raise NewtonFailure(
            f"path step did not converge in {opt.max_iterations} iterations: ‖R‖∞ (last 6) [{hist}]",
            _info(history, opt.max_iterations),
        )

    def result(self, status: str, info: dict) -> PathResult:
        """The steps added so far as a :class:`PathResult`."""
        return PathResult(
            lam=np.array(self.lams),
            q=np.array(self.nodal),
            resultants=np.array(self.res),
            newton_iterations=np.array(self.its),
            info=info,
            arc=np.array(self.arcs),
            monitor=self.monitor,
            displacement=np.array(self.disp),
            status=status,
        )


def _info(history, iterations):
    from reissner.solvers.newton import NewtonInfo

    return NewtonInfo(iterations=iterations, residuals=list(history))


def _monitor_dof(model: Model, asm: Assembly, monitor, name: str) -> tuple[int, str, int]:
    """(node, dof name, free-dof index) of a monitored/controlled dof, validated."""
    try:
        node, dof = monitor
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (node, dof) pair such as (12, 'y'), got {monitor!r}") from None
    node = model._check_node(f"{name} node", node)
    if dof not in DOF_NAMES:
        raise ValueError(f"{name} dof must be one of {DOF_NAMES}, got {dof!r}")
    k = int(asm.node_dofs[node, DOF_NAMES.index(dof)])
    fi = int(asm.free_index[k])
    if fi < 0:
        raise ValueError(f"{name}: dof {dof!r} of node {node} is fixed or prescribed; choose a free dof")
    return node, dof, fi


def solve_displacement_control(
    model: Model,
    node: int,
    dof: str,
    target: float,
    n_steps: int = 10,
    newton: NewtonOptions | None = None,
    time: float | None = None,
    max_cutbacks: int = 8,
    on_step: OnStep | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> PathResult:
    """Trace an equilibrium path by displacement control of one dof.

    The displacement of ``dof`` of ``node`` goes from 0 to ``target`` (relative to the reference) in
    ``n_steps`` equal increments; λ, the factor on the model's reference load (all loads and gravity), is
    the unknown that makes each state an equilibrium. This passes limit points in load (snap-through) but
    not in the controlled displacement (snap-back). A failed step is halved, up to ``max_cutbacks`` times
    in a row (logged as a warning).

    Parameters
    ----------
    model : Model
        The model; its masses and initial velocities are not used.
    node : int
        Index of the controlled node.
    dof : {"x", "y", "theta"}
        The controlled dof of ``node``; it must be free (not fixed or prescribed).
    target : float
        The controlled displacement to reach (m or rad), nonzero: m for "x" and "y", rad for "theta".
    n_steps : int, default 10
        Number of equal displacement increments, >= 1.
    newton : NewtonOptions, optional
        Convergence test and iteration limit (default ``NewtonOptions()``).
    time : float, optional
        Time (s) at which the loads' time functions and the prescribed motion are evaluated; None ignores
        the time functions.
    max_cutbacks : int, default 8
        How many times in a row a failing increment may be halved, >= 0.
    on_step : callable, optional
        ``on_step(step)`` receives every converged step, as in :func:`solve_static`.
    should_stop : callable, optional
        Polled after each step; a true value ends the path there with status "interrupted".

    Returns
    -------
    reissner.analysis.arclength.PathResult
        A :class:`StaticResult` monitoring ``(node, dof)``: ``lam`` (ns,) the load factor,
        ``displacement`` (ns,) the controlled displacement (m or rad), ``arc`` (ns,) each step's increment,
        ``q`` (ns, n_nodes, 3) in (m, m, rad), ``resultants`` (ns, n_elements, 3) in (N, N, N m).

    Raises
    ------
    ValueError
        If ``n_steps`` or ``max_cutbacks`` is not a valid integer, ``target`` is zero or not finite,
        ``node`` is not a node index, ``dof`` is not a dof name, the dof is fixed or prescribed, or the
        model cannot be analysed.
    NewtonFailure
        If a step still fails after ``max_cutbacks`` halvings, or the controlled dof does not respond to
        the load; its ``result`` attribute holds the path so far.

    Examples
    --------
    Mattiasson's cantilever (tip load P, PL²/EI = λ) pushed down at the tip by 0.1, 0.2 and 0.3 L:

    >>> import reissner
    >>> from reissner.model.library import tip_loaded_cantilever
    >>> path = reissner.solve_displacement_control(
    ...     tip_loaded_cantilever(n_elements=8), node=8, dof="y", target=-0.3, n_steps=3
    ... )
    >>> path.monitor, path.displacement
    ((8, 'y'), array([ 0. , -0.1, -0.2, -0.3]))
    >>> path.lam.round(2)
    array([0.  , 0.3 , 0.63, 1.  ])
    """
    check_int("n_steps", n_steps, minimum=1)
    check_int("max_cutbacks", max_cutbacks, minimum=0)
    check_finite("target", target)
    if target == 0.0:
        raise ValueError("target must be nonzero (the displacement to reach, m or rad)")
    path = _Path(model, NewtonOptions() if newton is None else newton, time, None, on_step)
    node, dof, c = _monitor_dof(model, path.asm, (node, dof), "control")
    path.monitor = (int(node), dof)
    x = path.q_start[path.free].copy()
    u0 = x[c]
    lam = 0.0
    path.add(x, 0.0, 0, 0.0)
    done, du, depth = 0.0, target / n_steps, 0
    prev_dx, prev_dlam = None, None
    while abs(done - target) > 1e-12 * abs(target):
        step = du if abs(du) < abs(target - done) else target - done
        goal = u0 + done + step
        if prev_dx is None or depth > 0:
            b = path.tangent(x, lam)
            if abs(b[c]) < 1e-300:
                raise NewtonFailure("the controlled dof does not respond to the load (b_c = 0)", _info([], 0))
            dlam0 = step / b[c]
            x_pred, lam_pred = x + dlam0 * b, lam + dlam0
        else:  # secant predictor: the last step's increment, scaled
            r = step / prev_dx[c]
            x_pred, lam_pred = x + r * prev_dx, lam + r * prev_dlam

        def constraint(xx, ll, a, b, goal=goal):
            return (goal - xx[c] - a[c]) / b[c] if b[c] != 0.0 else None

        x_pred[c] = goal
        try:
            x_new, lam_new, it = path.correct(x_pred, lam_pred, constraint)
        except NewtonFailure as exc:
            if depth >= max_cutbacks:
                message = f"displacement step to {goal - u0:.6g} failed after {depth} cut-backs: {exc}"
                failure = NewtonFailure(message, exc.info)
                failure.result = path.result(message, {"steps": len(path.xs) - 1})
                raise failure from exc
            depth += 1
            du *= 0.5
            log.warning("displacement step failed; halving it to %.3g", du)
            continue
        prev_dx, prev_dlam = x_new - x, lam_new - lam
        x, lam = x_new, lam_new
        done += step
        depth = 0
        path.add(x, lam, it, abs(step))
        if should_stop is not None and should_stop():
            log.warning("displacement control interrupted after %d steps", len(path.xs) - 1)
            return path.result("interrupted", {"steps": len(path.xs) - 1})
    return path.result("completed", {"steps": len(path.xs) - 1})


def solve_arclength(
    model: Model,
    arc_length: float | None = None,
    lam_end: float | None = 1.0,
    max_steps: int = 200,
    monitor: tuple[int, str] | None = None,
    max_displacement: float | None = None,
    psi: float = 0.0,
    desired_iterations: int = 5,
    min_arc_length: float | None = None,
    max_arc_length: float | None = None,
    rotation_scale: float | None = None,
    newton: NewtonOptions | None = None,
    time: float | None = None,
    max_cutbacks: int = 10,
    raise_on_failure: bool = True,
    on_step: OnStep | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> PathResult:
    """Trace an equilibrium path with Crisfield's arc-length method.

    The path starts at the reference (λ = 0) and follows the model's reference load (all loads and
    gravity) through limit points in load and in displacement. Each step satisfies
    ``ΔuᵀWΔu + ψ²u_ref²Δλ² = Δl²`` (W = 1 on translations, ``rotation_scale²`` on rotations, divided
    by the number of nodes, so Δl is a root-mean-square nodal increment (m)). Δl adapts to
    ``desired_iterations``. The path ends when λ reaches ``lam_end`` (the crossing step is redone at
    λ = lam_end exactly), when the monitored displacement reaches ±``max_displacement``, after
    ``max_steps`` steps, or when a step fails ``max_cutbacks`` times in a row.

    Parameters
    ----------
    model : Model
        The model; its masses and initial velocities are not used.
    arc_length : float, optional
        The first step's Δl (m); by default the length of the linear response to Δλ = lam_end/10 (or 0.1).
    lam_end : float or None, default 1.0
        End load factor (dimensionless), nonzero; None: no such end.
    max_steps : int, default 200
        At most this many steps, >= 1.
    monitor : tuple of (int, str), optional
        ``(node, dof)`` whose displacement (m or rad) is recorded, e.g. ``(12, "y")``; a free dof.
    max_displacement : float, optional
        Stop once the monitored displacement reaches this magnitude (m or rad), > 0; needs ``monitor``.
    psi : float, default 0.0
        Weight of λ in the constraint (dimensionless), >= 0: 0 is the cylindrical arc, > 0 spherical.
    desired_iterations : int, default 5
        Newton iterations per step that Δl adapts to, >= 1.
    min_arc_length, max_arc_length : float, optional
        Bounds of Δl (m); default Δl₀/1000 and 10·Δl₀.
    rotation_scale : float, optional
        Length (m) that weighs rotations against translations in W, > 0; default the model's length scale.
    newton : NewtonOptions, optional
        Convergence test and iteration limit (default ``NewtonOptions()``).
    time : float, optional
        Time (s) at which the loads' time functions and the prescribed motion are evaluated; None ignores
        the time functions.
    max_cutbacks : int, default 10
        How many times in a row a failing step may be halved, >= 0.
    raise_on_failure : bool, default True
        When a step fails for good: True raises NewtonFailure; False returns the path so far with
        ``status`` saying why.
    on_step : callable, optional
        ``on_step(step)`` receives every converged step, as in :func:`solve_static`.
    should_stop : callable, optional
        Polled after each step; a true value ends the path there with status "interrupted".

    Returns
    -------
    reissner.analysis.arclength.PathResult
        A :class:`StaticResult` whose λ need not be monotonic: ``lam`` (ns,), ``arc`` (ns,) the arc length
        of each step (m), ``displacement`` (ns,) the monitored dof (m or rad), ``q`` (ns, n_nodes, 3),
        ``resultants`` (ns, n_elements, 3); ``status`` "completed" or why the path stopped;
        ``limit_points()`` and ``limit_load()`` locate the limit points.

    Raises
    ------
    ValueError
        If an integer or a length is out of range (``psi < 0``, ``lam_end == 0``, a non-positive
        ``max_displacement``, ``rotation_scale`` or ``arc_length``), ``max_displacement`` is given without
        ``monitor``, ``monitor`` is not a free ``(node, dof)``, the reference load is zero on the free
        dofs, or the model cannot be analysed.
    NewtonFailure
        With ``raise_on_failure=True``, if a step fails ``max_cutbacks`` times in a row; its ``result``
        attribute holds the path so far.

    Examples
    --------
    Lee's frame past its limit load (λ = PL²/EI):

    >>> import reissner
    >>> from reissner.model.library import lee_frame
    >>> model, node = lee_frame(n=10)
    >>> path = reissner.solve_arclength(
    ...     model, lam_end=None, arc_length=2.0, monitor=(node, "y"), max_displacement=60.0
    ... )
    >>> path.status, path.limit_points()
    ('completed', array([16]))
    >>> round(path.limit_load(), 1)
    18.8
    """
    check_int("max_steps", max_steps, minimum=1)
    check_int("desired_iterations", desired_iterations, minimum=1)
    check_int("max_cutbacks", max_cutbacks, minimum=0)
    check_finite("psi", psi)
    if psi < 0:
        raise ValueError(f"psi must be >= 0 (0: cylindrical arc length), got {psi!r}")
    if lam_end is not None:
        check_finite("lam_end", lam_end)
        if lam_end == 0.0:
            raise ValueError("lam_end must be nonzero (or None for no end load factor)")
    if max_displacement is not None:
        check_positive("max_displacement", max_displacement)
        if monitor is None:
            raise ValueError("max_displacement needs monitor=(node, dof)")
    if rotation_scale is not None:
        check_positive("rotation_scale", rotation_scale)
    path = _Path(model, NewtonOptions() if newton is None else newton, time, rotation_scale, on_step)
    c = None
    if monitor is not None:
        node, dof, c = _monitor_dof(model, path.asm, monitor, "monitor")
        path.monitor = (int(node), dof)
    w = path.w
    x = path.q_start[path.free].copy()
    lam = 0.0
    b0 = path.tangent(x, lam)
    u_ref2 = float(b0 @ (w * b0))
    if not u_ref2 > 0.0:
        raise ValueError("the reference load is zero on the free dofs: nothing to follow")
    direction = 1.0 if lam_end is None else float(np.sign(lam_end))
    if arc_length is None:
        arc_length = 0.1 * abs(lam_end if lam_end is not None else 1.0) * np.sqrt(u_ref2)
    check_positive("arc_length", arc_length)
    dl_min = arc_length * 1e-3 if min_arc_length is None else float(min_arc_length)
    dl_max = arc_length * 10.0 if max_arc_length is None else float(max_arc_length)
    psi2 = psi * psi * u_ref2
    dl = float(arc_length)
    path.add(x, 0.0, 0, 0.0)
    prev_dx, prev_dlam = None, None
    status, depth, cutbacks, u_start = "completed", 0, 0, (x[c] if c is not None else 0.0)
    while len(path.xs) - 1 < max_steps:
        b = path.tangent(x, lam)
        norm = np.sqrt(float(b @ (w * b)) + psi2)
        if prev_dx is None:
            sign = direction
        else:
            sign = float(np.sign(prev_dx @ (w * b) + psi2 * prev_dlam)) or 1.0
        dlam0 = sign * dl / norm
        x_pred, lam_pred = x + dlam0 * b, lam + dlam0
        x_n, lam_n = x, lam

        def constraint(xx, ll, a, bb, x_n=x_n, lam_n=lam_n, dl=dl):
            du = xx - x_n + a
            dlm = ll - lam_n
            A2 = float(bb @ (w * bb)) + psi2
            A1 = 2.0 * (float(du @ (w * bb)) + psi2 * dlm)
            A0 = float(du @ (w * du)) + psi2 * dlm * dlm - dl * dl
            disc = A1 * A1 - 4.0 * A2 * A0
            if disc < 0.0:
                return None
            sq = np.sqrt(disc)
            roots = ((-A1 + sq) / (2 * A2), (-A1 - sq) / (2 * A2))
            old = xx - x_n
            old_l = dlm

            def cosine(r):  # Crisfield: the root whose new increment turns least from the current one
                new = du + r * bb
                return float(old @ (w * new)) + psi2 * old_l * (dlm + r)

            return max(roots, key=cosine)

        try:
            x_new, lam_new, it = path.correct(x_pred, lam_pred, constraint)
        except NewtonFailure as exc:
            if depth >= max_cutbacks or dl * 0.5 < dl_min:
                status = (
                    f"arc-length step {len(path.xs)} failed after {depth} cut-backs (Δl = {dl:.3g}): {exc}"
                )
                if raise_on_failure:
                    failure = NewtonFailure(status, exc.info)
                    info = {"steps": len(path.xs) - 1, "cutbacks": cutbacks}
                    failure.result = path.result(status, info)
                    raise failure from exc
                log.warning("%s", status)
                break
            depth += 1
            cutbacks += 1
            dl *= 0.5
            log.info("arc-length step failed; halving the arc length to %.3g", dl)
            continue
        if lam_end is not None and (lam_new - lam_end) * (lam - lam_end) < 0.0:
            # crossed the end: redo from the last point with λ fixed at lam_end (linear predictor)
            t = (lam_end - lam) / (lam_new - lam)
            x_pred = x + t * (x_new - x)
            x_end, _, it_end = path.correct(x_pred, lam_end, lambda *_: 0.0)
            arc_end = float(np.sqrt((x_end - x) @ (w * (x_end - x)) + psi2 * (lam_end - lam) ** 2))
            path.add(x_end, float(lam_end), it_end, arc_end)
            break
        prev_dx, prev_dlam = x_new - x, lam_new - lam
        x, lam = x_new, lam_new
        path.add(x, lam, it, dl)
        depth = 0
        if should_stop is not None and should_stop():
            status = "interrupted"
            log.warning("arc-length path interrupted after %d steps at λ = %.6g", len(path.xs) - 1, lam)
            break
        factor = float(np.clip(np.sqrt(desired_iterations / max(it, 1)), 0.5, 2.0))
        dl = float(np.clip(dl * factor, dl_min, dl_max))
        if c is not None and max_displacement is not None and abs(x[c] - u_start) >= max_displacement:
            break
    else:
        status = f"stopped after max_steps = {max_steps} steps at λ = {lam:.6g}"
        log.info("%s", status)
    if lam_end is not None and path.lams[-1] != lam_end and status == "completed":
        stopped = "max_displacement reached" if max_displacement is not None else "stopped"
        status = f"{stopped} at λ = {path.lams[-1]:.6g} before lam_end = {lam_end:g}"
    info = {
        "steps": len(path.xs) - 1,
        "cutbacks": cutbacks,
        "rotation_scale": path.rotation_scale,
        "psi": psi,
    }
    return path.result(status, info)


def plot_path(
    result: PathResult,
    path: str | Path,
    load_scale: float = 1.0,
    load_label: str = "load factor λ",
    title: str | None = None,
    node_label: str | None = None,
    unit: str | None = None,
) -> Path:
    """Load–displacement figure: ``load_scale·λ`` against the monitored displacement (steps marked; limit
    points circled). ``node_label`` names the monitored node (``beam1.end``; default ``node i``), ``unit``
    the displacement's unit (default m, rad for θ: what an SI results file records; ``""``: none, a model
    in unnamed consistent units). Returns the path of the PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if result.monitor is None:
        raise ValueError("the path has no monitored dof; trace it with monitor=(node, dof)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(5.0, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(result.displacement, load_scale * result.lam, "-", color="C0", lw=1.2)
    ax.plot(result.displacement, load_scale * result.lam, ".", color="C0", ms=3)
    for i in result.limit_points():
        ax.plot(result.displacement[i], load_scale * result.lam[i], "o", mfc="none", color="C3", ms=6)
    node, dof = result.monitor
    unit = ("rad" if dof == "theta" else "m") if unit is None else unit  # "": a unit not named
    name = f"{node_label} (node {node})" if node_label else f"node {node}"
    quantity = "rotation θ" if dof == "theta" else f"displacement u_{dof}"
    ax.set_xlabel(f"{quantity} of {name}" + (f" ({unit})" if unit else ""))
    ax.set_ylabel(load_label)
    ax.grid(alpha=0.3)
    ax.axhline(0.0, color="0.6", lw=0.6)
    if title:
        ax.set_title(title, fontsize=9)
    fig.savefig(path, dpi=130)
    log.info("wrote %s", path)
    return path
