"""Integrator interface: small configuration objects; the state is passed explicitly.

``step(assembly, state, dt, newton) -> (new_state, StepInfo)`` advances one step. A user can drive it by
hand (see ``docs/``); :func:`reissner.simulate` is a loop over it with accounting and output.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from fractions import Fraction
from typing import ClassVar

import numpy as np

from reissner.assembly.assembler import Assembly
from reissner.assembly.compiled import compiled_model, to_segments
from reissner.assembly.hinges import hinge_split
from reissner.solvers.compiled_newton import STRESS2, raise_for_status
from reissner.solvers.continuation import continuation_solve
from reissner.solvers.driver import REACT, ChunkRunner, CompiledScheme
from reissner.solvers.newton import (
    ENERGY_ROUND,
    ROUND,
    NewtonFailure,
    NewtonInfo,
    NewtonOptions,
    newton_solve,
)

__all__ = ["Parameter", "check_parameter", "State", "StepInfo", "Integrator", "TwoPointScheme"]


def _number(x: float) -> str:
    """``0.5``, ``-1/3``, ``1e-06``: the shortest exact text of a bound."""
    text = f"{x:g}"
    if float(text) == x:
        return text
    frac = Fraction(x).limit_denominator(1000)
    return f"{frac.numerator}/{frac.denominator}" if float(frac) == x else repr(x)


@dataclass(frozen=True)
class Parameter:
    """One parameter of a time-integration scheme, declared once in the scheme's class (``PARAMETERS``,
    ``RHO_INF``); :func:`reissner.make_integrator`, the ``[analysis]`` keys of a model file, the flags of
    ``reissner run`` and the parameters table of ``docs/schemes.md`` are derived from the declarations.

    ``name``: the keyword of the constructor, the model-file key and (``_`` → ``-``) the command-line flag;
    ``default``: the value the constructor uses when it is not given (None: no default, e.g. ``rho_inf`` as
    an alternative to the other parameters); the allowed values lie between ``lower`` and ``upper`` (±inf:
    unbounded), which belong to them unless ``lower_open`` / ``upper_open``; ``doc``: what it is, one
    line; ``unit``: its unit ("" for a dimensionless number)."""

    name: str
    default: float | None
    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = False
    upper_open: bool = False
    doc: str = ""
    unit: str = ""

    @property
    def flag(self) -> str:
        """The command-line flag, e.g. ``--rho-inf``."""
        return "--" + self.name.replace("_", "-")

    @property
    def allowed(self) -> str:
        """The allowed values, as messages write them: ``in [0, 1]``, ``>= 0``, ``> 0``, ``< 1``, or
        ``a finite number``."""
        lo, hi = math.isfinite(self.lower), math.isfinite(self.upper)
        if lo and hi:
            left, right = "(" if self.lower_open else "[", ")" if self.upper_open else "]"
            return f"in {left}{_number(self.lower)}, {_number(self.upper)}{right}"
        if lo:
            return f"{'>' if self.lower_open else '>='} {_number(self.lower)}"
        if hi:
            return f"{'<' if self.upper_open else '<='} {_number(self.upper)}"
        return "a finite number"

    def admits(self, value: float) -> bool:
        """Whether the finite number ``value`` lies in the allowed interval."""
        above = value > self.lower if self.lower_open else value >= self.lower
        below = value < self.upper if self.upper_open else value <= self.upper
        return bool(above and below)


def check_parameter(parameter: Parameter, value) -> float:
    """``value`` as a float if it is a finite number that ``parameter`` allows; otherwise a ValueError that
    names the parameter, the value and what is allowed (``rho_inf must be in [0, 1], got 1.5``)."""
    allowed = parameter.allowed
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        what = "a finite number" + ("" if allowed == "a finite number" else f" {allowed}")
        raise ValueError(f"{parameter.name} must be {what}, got {value!r}")
    if not parameter.admits(float(value)):
        raise ValueError(f"{parameter.name} must be {allowed}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class State:
    """Time t (s), configuration q [n_dofs] and velocity v [n_dofs] (dof order x, y, θ per node);
    ``extra`` holds scheme-specific state (for example accelerations of the Newmark family, ``"a"``, and
    the compensation ``"q_lo"`` [n_dofs] of the schemes that carry one: the configuration is q + q_lo,
    q the rounded positions every other use reads)."""

    t: float
    q: np.ndarray
    v: np.ndarray
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class StepInfo:
    """What one step did. work: discrete external work f_ext·Δq of the scheme's loads, gravity included (J);
    dissipation_alpha, dissipation_beta: the scheme's algorithmic dissipation D_α, D_β in the step (J);
    stress [ne, 3]: algorithmic resultants used in the step (N, N, N m), or None; reactions [n_dofs]: the
    scheme's constraint forces (zero on free dofs) (N, N m), or None; work_reactions: reactions·Δq (J);
    hinge_forces [n_hinges, 2]: the force (x, y) (N) the pin of each hinge exerts on the side of its second
    node (:mod:`reissner.assembly.hinges`), in the sense of the reactions, or None (no hinges)."""

    newton: NewtonInfo
    work: float
    dissipation_alpha: float = 0.0
    dissipation_beta: float = 0.0
    stress: np.ndarray | None = None
    reactions: np.ndarray | None = None
    work_reactions: float = 0.0
    hinge_forces: np.ndarray | None = None


class Integrator(ABC):
    """Base class of the time integrators.

    Subclasses set ``name`` (the CLI/model-file name), declare their parameters in their own class body
    (``PARAMETERS``, and ``RHO_INF`` where ``from_rho_inf`` is the alternative; every scheme of
    :data:`reissner.INTEGRATORS` declares ``PARAMETERS``, () for none) and implement :meth:`step`.

    A scheme with a compiled form declares, in its own class body, ``kernel`` (its chunk entry kernel:
    :func:`reissner.solvers.driver.drive` over its predict, evaluate and finish kernels) and
    ``load_fractions`` (its load times t_n + f Δt), and returns its parameter vector from
    :meth:`kernel_parameters`; :func:`reissner.simulate` then runs it in the compiled loop. A subclass
    that does not declare ``kernel`` itself (one that changes the physics of :meth:`step`) runs
    :meth:`step`.

    Attributes
    ----------
    name : str
        The registry name, e.g. "energy-decaying".
    PARAMETERS : tuple of Parameter
        The scheme's parameters: the keywords of its constructor, each an attribute of the same name.
    RHO_INF : Parameter or None
        The high-frequency spectral radius, given instead of ``PARAMETERS`` (``cls.from_rho_inf``).
    parameters : dict
        The declared parameters and their values, as plain data.
    """

    name: ClassVar[str] = ""
    kernel: ClassVar[object] = None
    load_fractions: ClassVar[tuple] = ()
    #: The scheme's parameters: the keywords of its constructor, each an attribute of the same name.
    PARAMETERS: ClassVar[tuple[Parameter, ...]] = ()
    #: The high-frequency spectral radius, given instead of ``PARAMETERS`` (``cls.from_rho_inf``), or None.
    RHO_INF: ClassVar[Parameter | None] = None

    @property
    def parameters(self) -> dict:
        """The scheme's declared parameters (``PARAMETERS``) and their values, as plain data."""
        return {p.name: getattr(self, p.name) for p in type(self).PARAMETERS}

    def init(self, assembly: Assembly, state: State) -> State:
        """Complete the initial state (for example the initial accelerations); the default keeps it.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).

        Returns
        -------
        reissner.integrators.base.State
            The state the first step starts from.
        """
        return state

    def at_jump(self, assembly: Assembly, state: State) -> State:
        """The state to step on from ``state`` when a load jumps at its time.

        A load jumps where its left and right limits differ
        (:meth:`~reissner.model.timefunctions.TimeFunction.limit`). Schemes whose state carries the loads
        (accelerations) correct it here; the default keeps it.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).

        Returns
        -------
        reissner.integrators.base.State
            The state to step on.
        """
        return state

    def kernel_parameters(self) -> tuple:
        """The parameter vector ``par`` of the compiled kernels.

        Returns
        -------
        tuple of float
            The scheme's parameters in the kernels' order (dimensionless); () for none.
        """
        return ()

    def compiled(self, assembly: Assembly) -> CompiledScheme | None:
        """The compiled form of this scheme on a model.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.

        Returns
        -------
        reissner.integrators.base.CompiledScheme or None
            Its entry kernel, parameter vector and load fractions; None when this class declares no kernel
            or the kernels do not take the model.
        """
        kernel = type(self).__dict__.get("kernel")
        if kernel is None:
            return None
        return CompiledScheme(kernel, tuple(float(p) for p in self.kernel_parameters()), self.load_fractions)

    def compiled_step_or_none(
        self, assembly: Assembly, state: State, dt: float, newton: NewtonOptions
    ) -> tuple[State, StepInfo] | None:
        """One step through the compiled loop, or None where it does not apply or its Newton fails.

        None also when Newton fails and ``newton.continuation`` lets the vectorised step (with
        continuation) try again.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        dt : float
            The step (s).
        newton : NewtonOptions
            Convergence test and iteration limit.

        Returns
        -------
        tuple of (State, StepInfo) or None
            The new state and what the step did, as :meth:`step`; or None.

        Raises
        ------
        NewtonFailure
            If Newton fails and ``newton.continuation`` is off.
        """
        try:
            return self.compiled_step(assembly, state, dt, newton)
        except NewtonFailure:
            if not newton.continuation:
                raise
            return None

    def compiled_step(
        self, assembly: Assembly, state: State, dt: float, newton: NewtonOptions
    ) -> tuple[State, StepInfo] | None:
        """One step through the compiled loop (a chunk of one step), or None where that does not apply.

        None where the scheme or the model has no compiled form or the assembly's element functions are
        not the compiled ones (:class:`~reissner.assembly.assembler.ElementFunctions`).

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        dt : float
            The step (s).
        newton : NewtonOptions
            Convergence test and iteration limit.

        Returns
        -------
        tuple of (State, StepInfo) or None
            The new state and what the step did, as :meth:`step`; or None.

        Raises
        ------
        NewtonFailure
            If Newton fails, with the residual history.
        """
        if not getattr(getattr(assembly, "element_functions", None), "compiled", True):
            return None
        scheme = self.compiled(assembly)
        m = None if scheme is None else compiled_model(assembly)
        if m is None:
            return None
        runners = assembly.__dict__.setdefault("_step_runners", {})
        key = (scheme.entry, scheme.par, scheme.load_fractions, newton)
        runner = runners.get(key)
        if runner is None:
            runner = runners[key] = ChunkRunner(assembly, m, scheme, newton, 0.0, dt, 1.0, 2**62, 1, 1)
        q, v = state.q.copy(), state.v.copy()
        a = np.array(state.extra["a"], dtype=float) if "a" in state.extra else np.zeros_like(q)
        lo = np.array(state.extra["q_lo"], dtype=float) if "q_lo" in state.extra else None
        zero_sums, zero_counts = np.zeros(4), np.zeros(4, dtype=np.int64)
        done, status, its = runner.run(q, v, a, state.t, 1, 1, zero_sums, zero_counts, h=dt, q_lo=lo)
        nh = int(runner.nhist[0])
        info = NewtonInfo(
            iterations=int(runner.its[0]) if done else its,
            residuals=runner.work.hist[:nh].tolist(),
            scale=float(runner.c[7]),
        )
        raise_for_status(int(runner.nhist[1]), info, newton)
        assembly.system.n_factorizations += info.iterations
        s = runner.data
        step_info = StepInfo(
            newton=info,
            work=float(s.acc[0]),
            dissipation_alpha=float(s.acc[2]),
            dissipation_beta=float(s.acc[3]),
            stress=to_segments(m, runner.work.el[STRESS2]),
            reactions=s.state[REACT].copy(),
            work_reactions=float(s.acc[1]),
            hinge_forces=runner.rec_h[0].copy() if runner.rec_h.shape[1] else None,
        )
        extra = {**state.extra, "a": a} if "a" in state.extra else dict(state.extra)
        if lo is not None:
            extra["q_lo"] = lo
        return State(state.t + dt, q, v, extra), step_info

    @abstractmethod
    def step(
        self, assembly: Assembly, state: State, dt: float, newton: NewtonOptions
    ) -> tuple[State, StepInfo]:
        """Advance a state by one step.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        dt : float
            The step (s).
        newton : NewtonOptions
            Convergence test and iteration limit.

        Returns
        -------
        state : reissner.integrators.base.State
            The state at t + dt.
        info : reissner.integrators.base.StepInfo
            What the step did: Newton counters, external and reaction work (J), dissipation D_α, D_β (J),
            reactions (n_dofs,) (N, N m) and hinge forces (n_hinges, 2) (N).

        Raises
        ------
        NewtonFailure
            If the step's equations cannot be solved (with the residual history).
        """

    def reactions_at(self, assembly: Assembly, state: State, dt: float, x: np.ndarray) -> np.ndarray:
        """The step's reactions on the constrained dofs at a solution of the scheme's vectorised residual.

        Formed as the vectorised step forms its reactions. A scheme without it reports no hinge forces on
        the vectorised path (NaN).

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        dt : float
            The step (s).
        x : numpy.ndarray
            The solution of the scheme's vectorised residual (its layout: k unknowns per free dof,
            interleaved), shape (k·n_free,).

        Returns
        -------
        numpy.ndarray, shape (n_dofs,)
            The reactions (N, N m) on ``assembly.constrained``, zero elsewhere.

        Raises
        ------
        NotImplementedError
            If the scheme does not form them.
        """
        raise NotImplementedError

    def hinge_forces_vectorised(
        self, assembly: Assembly, state: State, dt: float, x: np.ndarray
    ) -> np.ndarray | None:
        """The hinge forces of the vectorised step from ``state`` whose solution is ``x``.

        Formed by :meth:`reactions_at` on the split model (:mod:`reissner.assembly.hinges`).

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        dt : float
            The step (s).
        x : numpy.ndarray
            The solution of the scheme's vectorised residual (its layout: k unknowns per free dof,
            interleaved), shape (k·n_free,).

        Returns
        -------
        numpy.ndarray or None
            The force (x, y) (N) of each hinge, shape (n_hinges, 2); None for a model without hinges.
        """
        split = hinge_split(assembly) if hasattr(assembly, "model") else None
        if split is None:
            return None
        extra = {
            k: split.expand(v) if isinstance(v, np.ndarray) and v.shape == state.q.shape else v
            for k, v in state.extra.items()
        }
        s = State(state.t, split.expand(state.q), split.expand(state.v), extra)
        try:
            r = self.reactions_at(split.assembly, s, dt, split.expand_unknowns(assembly, x))
        except NotImplementedError:
            return np.full(split.shadow.shape, np.nan)
        return r[split.shadow]

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.parameters.items())
        return f"{type(self).__name__}({params})"


class TwoPointScheme(Integrator):
    """Schemes on (q_n, q_{n+1}) with the kinematics ``Δq = Δt (v_m + β Δv)`` and the balance
    ``M Δv/Δt + f(q_n, q_{n+1}) = f_ext``. Unknown of this vectorised reference step: q_{n+1} on the free
    dofs; with ``Δv = (Δq/Δt − v_n)/(½ + β)`` the Newton tangent is ``M/((½ + β)Δt²) + ∂f/∂q_{n+1}``.
    The compiled kernels (:mod:`reissner.integrators.midpoint`) solve for the increment Δq instead and
    carry the compensation ``State.extra["q_lo"]`` (:meth:`init`), so that a motion far below ε|q|
    is resolved; the vectorised step keeps q_{n+1} (and sets q_lo to zero).
    Subclasses provide the internal force, its element tangent and the load of the step."""

    kinematic_beta: float = 0.0
    #: Whether the step has an energy identity whose error is R·Δq (Newton then also tests it,
    #: :class:`~reissner.solvers.newton.NewtonOptions`).
    energy_identity: bool = False

    def init(self, assembly: Assembly, state: State) -> State:
        """The state with the compensation ``extra["q_lo"]`` [n_dofs] (zeros if not given)."""
        if "q_lo" in state.extra:
            return state
        return State(state.t, state.q, state.v, {**state.extra, "q_lo": np.zeros_like(state.q)})

    @abstractmethod
    def internal(self, assembly: Assembly, qn: np.ndarray, q: np.ndarray, tangent: bool):
        """The scheme's internal force of the step between two configurations.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        qn : numpy.ndarray, shape (n_dofs,)
            Configuration at t_n (m, rad).
        q : numpy.ndarray, shape (n_dofs,)
            Configuration at t_{n+1} (m, rad), the Newton iterate.
        tangent : bool
            Whether to form the element tangent.

        Returns
        -------
        f : numpy.ndarray, shape (n_dofs,)
            The internal force (N, N m).
        tangent : numpy.ndarray or None
            The element tangent ∂f/∂q_{n+1}, shape (ne, 6, 6), or None.
        out : object
            The element output (stresses, strains) of the evaluation.
        """

    @abstractmethod
    def load(self, assembly: Assembly, t: float, dt: float) -> np.ndarray:
        """The external force of a step.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        t : float
            Start of the step t_n (s).
        dt : float
            The step (s).

        Returns
        -------
        numpy.ndarray, shape (n_dofs,)
            The external force (N, N m) the scheme applies in the step.
        """

    def dissipation_alpha(self, assembly: Assembly, out) -> float:
        return 0.0

    def follower_points(self, t: float, dt: float) -> tuple[tuple[float, float, float], ...]:
        """Where configuration-dependent (follower) loads are evaluated in a step.

        The mid-point family: one point at t_{n+½}, in q_m.

        Parameters
        ----------
        t : float
            Start of the step t_n (s).
        dt : float
            The step (s).

        Returns
        -------
        tuple of tuple of (float, float, float)
            ``(time (s), weight w of q_{n+1} in the configuration q_n + w (q_{n+1} − q_n), factor)`` of
            each point.
        """
        return ((t + 0.5 * dt, 0.5, 1.0),)

    def residual(self, assembly: Assembly, state: State, dt: float):
        """The step's residual on the free dofs as ``fun(x, need_matrix) -> (R, matrix storage, F)``, with
        x = q_{n+1}[free]; ``fun.last`` holds the Δv and element output of the latest evaluation."""
        qn, vn = state.q, state.v
        free = assembly.free
        b = self.kinematic_beta
        fext = self.load(assembly, state.t, dt)
        fext_norm = float(np.abs(fext[free]).max())
        mass_coeff = 1.0 / ((0.5 + b) * dt * dt)
        q_template = qn.copy()
        q_template[assembly.constrained] = assembly.constrained_values(state.t + dt)

        points = self.follower_points(state.t, dt) if assembly.has_follower_loads else ()

        def fun(x, need_matrix):
            q = q_template.copy()
            q[free] = x
            dv = ((q - qn) / dt - vn) / (0.5 + b)
            inertia = assembly.mass @ dv / dt
            f, Ke, out = self.internal(assembly, qn, q, need_matrix)
            f_load, tangents = fext, []
            for time, w, factor in points:
                side = 1 if w == 0.0 else (-1 if w == 1.0 else 0)  # end points: limits from inside the step
                ff, dF = assembly.follower_force(time, qn + w * (q - qn), side)
                f_load = f_load + factor * ff
                tangents.append((dF, factor * w))
            full = inertia + f - f_load
            fun.last = (dv, out, full, f_load)
            R = full[free]
            scale = max(
                float(np.abs(inertia[free]).max()),
                float(np.abs(f[free]).max()),
                fext_norm,
                float(np.abs(f_load[free]).max()),
            )
            # the round-off of R from the sums made: Δv from the positions q, q_n (this step's unknown is
            # q_{n+1}), the element and spring terms (the strains from the positions), the loads
            dv_terms = ((np.abs(q) + np.abs(qn)) / dt + np.abs(vn)) / (0.5 + b)
            inert = ((assembly.mass_abs @ dv_terms) / dt)[free]
            absum = inert + (self.absolute_internal(assembly, out, q) + np.abs(f_load))[free]
            dq = np.abs((q - qn)[free])
            with np.errstate(over="ignore", invalid="ignore"):  # a diverged iterate: Newton reports it
                fun.round_off = (
                    ROUND * float(absum.max(initial=0.0)),
                    abs(float(R @ (q - qn)[free])) if self.energy_identity else 0.0,
                    # the velocities come from the positions: the energy carries their ε|q|/Δt too
                    ENERGY_ROUND * scale * float(dq.sum()) + ROUND * float(inert @ dq),
                )
            A = None
            if need_matrix:
                A = assembly.system.assemble(Ke)
                A += mass_coeff * assembly.mass_storage
                for dF, weight in tangents:
                    assembly.add_follower_tangent(A, dF, weight)
            return R, A, scale

        fun.q_template = q_template
        return fun

    def reactions_at(self, assembly: Assembly, state: State, dt: float, x: np.ndarray) -> np.ndarray:
        """The residual [n_dofs] on the constrained dofs at the solution x = q_{n+1}[free] of
        :meth:`residual` (as :meth:`finish`)."""
        fun = self.residual(assembly, state, dt)
        fun(x, False)
        full = fun.last[2]
        c = assembly.constrained
        r = np.zeros(assembly.n_dofs)
        r[c] = full[c]
        return r

    def predictor(self, state: State, dt: float, free: np.ndarray) -> np.ndarray:
        """Constant-velocity predictor q_n + Δt v_n on the free dofs."""
        return state.q[free] + dt * state.v[free]

    def absolute_internal(self, assembly: Assembly, out, q: np.ndarray) -> np.ndarray:
        """The sums of the absolute values of the terms of the step's internal force f.

        They scale the round-off floor of the step's residual (:class:`~reissner.NewtonOptions`).

        Parameters
        ----------
        assembly : Assembly
            The model's assembly.
        out : ElementOutput
            The element output of :meth:`internal` at q_{n+1} = ``q``.
        q : numpy.ndarray, shape (n_dofs,)
            The configuration q_{n+1} (m, rad).

        Returns
        -------
        numpy.ndarray, shape (n_dofs,)
            The sums (N, N m), :meth:`Assembly.absolute_force`.
        """
        return assembly.absolute_force(out, q)

    def step(self, assembly, state, dt, newton):
        free = assembly.free
        try:
            fast = self.compiled_step(assembly, state, dt, newton)
            if fast is not None:
                return fast
            fun = self.residual(assembly, state, dt)
            x0 = self.predictor(state, dt, free)
            x, info = newton_solve(fun, x0, assembly.system, newton, assembly.length_scale)
        except NewtonFailure:
            if not newton.continuation:
                raise
            x, info = continuation_solve(
                lambda h: self.residual(assembly, state, h),
                state.q[free],
                lambda h: self.predictor(state, h, free),
                dt,
                assembly.system,
                newton,
                assembly.length_scale,
            )
            fun = self.residual(assembly, state, dt)
            fun(x, False)
        return self.finish(assembly, state, dt, fun, x, info)

    def finish(self, assembly: Assembly, state: State, dt: float, fun, x: np.ndarray, info: NewtonInfo):
        """New state and :class:`StepInfo` from a solution x = q_{n+1}[free] of ``fun = self.residual(...)``
        whose latest evaluation was at x."""
        qn, vn = state.q, state.v
        q = fun.q_template.copy()
        q[assembly.free] = x
        dv, out, full, f_load = fun.last
        b = self.kinematic_beta
        d_beta = b * float(dv @ (assembly.mass @ dv)) if b else 0.0
        reactions = np.zeros_like(q)
        reactions[assembly.constrained] = full[assembly.constrained]
        step_info = StepInfo(
            newton=info,
            work=float(f_load @ (q - qn)),
            dissipation_alpha=self.dissipation_alpha(assembly, out),
            dissipation_beta=d_beta,
            stress=None if out is None else out.stress,
            reactions=reactions,
            work_reactions=float(reactions @ (q - qn)),
            hinge_forces=self.hinge_forces_vectorised(assembly, state, dt, x),
        )
        extra = {**state.extra, "q_lo": np.zeros_like(q)} if "q_lo" in state.extra else dict(state.extra)
        return State(state.t + dt, q, vn + dv, extra), step_info
