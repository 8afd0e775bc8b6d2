"""The entry function: a loop over an integrator's steps with exact accounting and streamed output."""

from __future__ import annotations

import dataclasses
import logging
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reissner.analysis.checkpoint import Checkpoint, model_fingerprint
from reissner.analysis.result import RecordBlock, Result, Sink, StepRecord, energy_scale, write_block
from reissner.assembly.assembler import Assembly
from reissner.assembly.compiled import compiled_model
from reissner.assembly.hinges import support_forces, support_table
from reissner.integrators import Integrator, State, StepInfo, make_integrator
from reissner.model._validate import check_finite, check_int, check_positive
from reissner.model.model import Model
from reissner.model.timefunctions import TimeFunction
from reissner.solvers.driver import REACT, ChunkRunner
from reissner.solvers.newton import NewtonFailure, NewtonOptions

__all__ = ["simulate", "SimulationError", "StepControl"]

log = logging.getLogger(__name__)


class SimulationError(RuntimeError):
    """A run stopped early: a step failed even after its cut-backs.

    Raised by :func:`simulate` with ``throw=True``; a subclass of RuntimeError.

    Parameters
    ----------
    message : str
        What failed, where (step, time in s) and why.
    result : Result
        Everything computed up to the last converged step, ``status == "failed"``.

    Attributes
    ----------
    result : Result
        As given.
    """

    def __init__(self, message: str, result: Result):
        super().__init__(message)
        self.result = result


class _Accounting:
    """Running energy and momentum bookkeeping (J, kg m/s)."""

    #: A saved step whose balance residual (energy created by the scheme) exceeds this fraction of the
    #: energy scale (:func:`~reissner.analysis.result.energy_scale`, running) is logged, once per run:
    #: EC/ED/EM/ED2 keep it at solver tolerance, the Newmark family
    #: and the trapezoidal rule do not, and on stiff models their step equations can jump to a spurious
    #: solution with orders of magnitude more energy (docs/integrators.md).
    ENERGY_GROWTH_WARNING = 0.1

    def __init__(self, assembly: Assembly, state: State, scheme: str = ""):
        self.asm = assembly
        self.scheme = scheme
        self._scale = 0.0
        self._warned = False
        self.work = 0.0
        self.work_reactions = 0.0
        self.d_alpha = 0.0
        self.d_beta = 0.0
        self._raw_reactions = None  # the latest step's reactions [n_dofs], made nodal only when read
        self._reactions = None
        self._support = None  # the latest step's reactions [n_dofs] as the supports' view reads them
        self.hinge_forces = None  # the latest step's hinge forces [n_hinges, 2] (N), None before a step
        self.e0 = (
            assembly.kinetic_energy(state.v)
            + assembly.strain_energy(state.q)
            + assembly.gravity_potential(state.q)
        )

    def sums(self) -> dict:
        """The running sums, for a checkpoint."""
        return {
            "work": self.work,
            "work_reactions": self.work_reactions,
            "d_alpha": self.d_alpha,
            "d_beta": self.d_beta,
            "e0": self.e0,
        }

    @property
    def reactions(self) -> np.ndarray | None:
        """Nodal reactions [n_nodes, 3] of the latest step (None if its scheme reports none); converted from
        the dof vector on first read, which only saved steps do."""
        if self._raw_reactions is not None:
            self._reactions = self.asm.nodal_forces(self._raw_reactions)
            self._raw_reactions = None
        return self._reactions

    @reactions.setter
    def reactions(self, value) -> None:
        self._raw_reactions = None
        self._reactions = value
        self._support = None

    def support_forces(self) -> np.ndarray:
        """The supports' forces and moments [n_supports, 3] of the latest step
        (:func:`~reissner.assembly.hinges.support_forces`); NaN before the first step."""
        return support_forces(self.asm, self._support)

    def hinges(self) -> np.ndarray:
        """The hinge forces [n_hinges, 2] of the latest step (N); NaN before the first step."""
        if self.hinge_forces is None:
            return np.full((len(self.asm.model.hinges), 2), np.nan)
        return np.array(self.hinge_forces, dtype=float)

    def restore(self, sums: dict, reactions) -> None:
        self.work = float(sums["work"])
        self.work_reactions = float(sums["work_reactions"])
        self.d_alpha = float(sums["d_alpha"])
        self.d_beta = float(sums["d_beta"])
        self.e0 = float(sums["e0"])
        self.reactions = None if reactions is None else np.array(reactions)

    def add(self, info: StepInfo, q_old: np.ndarray, q_new: np.ndarray) -> None:
        # gravity's work is the change of its potential, which is part of the energy
        self.work += info.work - float(self.asm.gravity_force @ (q_new - q_old))
        self.work_reactions += info.work_reactions
        self.d_alpha += info.dissipation_alpha
        self.d_beta += info.dissipation_beta
        self._raw_reactions = info.reactions
        self._reactions = None
        self._support = info.reactions
        self.hinge_forces = info.hinge_forces

    def sync(self, sums, raw_reactions, hinge_forces=None) -> None:
        """Take the running sums (work, reaction work, D_α, D_β), the latest step's reactions [n_dofs] and
        hinge forces [n_hinges, 2] from the compiled loop."""
        self.work, self.work_reactions, self.d_alpha, self.d_beta = np.asarray(sums, dtype=float).tolist()
        self._raw_reactions = raw_reactions
        self._reactions = None
        self._support = raw_reactions
        self.hinge_forces = hinge_forces

    def record(self, step: int, state: State, newton_iterations: int) -> StepRecord:
        asm = self.asm
        T = asm.kinetic_energy(state.v)
        V = asm.strain_energy(state.q)
        Vg = asm.gravity_potential(state.q)
        momenta = asm.momenta(state.q, state.v)
        return self.make_record(step, state, newton_iterations, T, V, Vg, momenta, asm.resultants(state.q))

    def make_block(self, steps, times, its, sc, sums, q, v, resultants, raw, hinges) -> RecordBlock:
        """The records of n saved steps of the compiled loop, each as :meth:`make_record` makes it (the
        same floating-point operations, element by element): steps, times (s), its [n]; sc [n, 6] (T, V,
        V_g (J), P_x, P_y (kg m/s), H (kg m²/s)); sums [n, 4] (W, W_r, D_α, D_β (J)) after each step; q,
        v, raw (reactions) [n, n_dofs]; resultants [n, ne, 3]; hinges [n, n_hinges, 2] (N) or None. The
        arrays given are not kept (the block's are new)."""
        asm = self.asm
        T, V, Vg, px, py, h = (np.array(sc[:, j], dtype=float) for j in range(6))
        work, work_r, d_alpha, d_beta = (np.array(sums[:, j], dtype=float) for j in range(4))
        D = d_alpha + d_beta
        E = T + V + Vg
        residual = E - self.e0 - work - work_r + D
        terms = np.max([np.abs(T), np.abs(V), np.abs(Vg), np.abs(work), np.abs(work_r), D], axis=0)
        scale = np.maximum(np.maximum.accumulate(terms), energy_scale(self._scale))  # the running scale
        if len(scale):
            if not self._warned:
                grew = np.flatnonzero(residual > self.ENERGY_GROWTH_WARNING * scale)
                if grew.size:
                    i = int(grew[0])
                    self._warn(float(residual[i]), float(times[i]), float(scale[i]))
            self._scale = float(scale[-1])
        n = len(steps)
        if hinges is None:
            hinges = np.full((n, len(asm.model.hinges), 2), np.nan)
        scalars = {
            "energy_kinetic": T,
            "energy_strain": V,
            "energy_gravity": Vg,
            "energy_total": E,
            "work_external": work,
            "work_reactions": work_r,
            "dissipation": D,
            "dissipation_alpha": d_alpha,
            "dissipation_beta": d_beta,
            "energy_balance_residual": residual,
            "momentum_x": px,
            "momentum_y": py,
            "angular_momentum": h,
            "newton_iterations": np.asarray(its, dtype=float),
        }
        return RecordBlock(
            step=np.asarray(steps, dtype=np.int64),
            time=np.asarray(times, dtype=float),
            q=asm.nodal(q),
            v=asm.nodal(v),
            resultants=np.array(resultants, dtype=float),
            scalars=scalars,
            reactions=asm.nodal_forces(raw),
            support_forces=support_forces(asm, raw),
            hinge_forces=np.array(hinges, dtype=float),
        )

    def _warn(self, residual: float, t: float, scale: float) -> None:
        self._warned = True
        log.warning(
            "energy balance residual %.3g J at t = %.6g s is %.0f %% of the energy scale %.3g J: the "
            "scheme %s created energy (not energy-stable on this model and step; an energy-conserving "
            "or energy-decaying scheme, or a smaller dt, avoids it)",
            residual,
            t,
            100 * residual / scale,
            scale,
            self.scheme or "in use",
        )

    def make_record(self, step, state, newton_iterations, T, V, Vg, momenta, resultants) -> StepRecord:
        """The record of ``state`` from its energies (J), momenta (Px, Py, H) and resultants [ne, 3], with
        the running sums as they are now."""
        asm = self.asm
        px, py, h = (float(x) for x in momenta)
        T, V, Vg = float(T), float(V), float(Vg)
        D = self.d_alpha + self.d_beta
        E = T + V + Vg
        residual = E - self.e0 - self.work - self.work_reactions + D
        self._scale = energy_scale(
            self._scale, abs(T), abs(V), abs(Vg), abs(self.work), abs(self.work_reactions), D
        )
        if not self._warned and residual > self.ENERGY_GROWTH_WARNING * self._scale:
            self._warn(residual, state.t, self._scale)
        scalars = {
            "energy_kinetic": T,
            "energy_strain": V,
            "energy_gravity": Vg,
            "energy_total": E,
            "work_external": self.work,
            "work_reactions": self.work_reactions,
            "dissipation": D,
            "dissipation_alpha": self.d_alpha,
            "dissipation_beta": self.d_beta,
            "energy_balance_residual": residual,
            "momentum_x": px,
            "momentum_y": py,
            "angular_momentum": h,
            "newton_iterations": float(newton_iterations),
        }
        return StepRecord(
            step=step,
            time=state.t,
            q=asm.nodal(state.q),
            v=asm.nodal(state.v),
            resultants=resultants,
            scalars=scalars,
            reactions=self.reactions,
            support_forces=self.support_forces(),
            hinge_forces=self.hinges(),
        )


@dataclass(frozen=True)
class StepControl:
    """Cut-back on failure: how often a failed time step is halved before the run gives up.

    A step whose Newton iteration fails (diverges, stagnates, reaches its iteration limit or meets NaN)
    is split in two halves, recursively, up to ``max_cutbacks`` levels (a step of dt/2^max_cutbacks at
    the finest); the next step starts at the full dt again. Every cut-back is logged as a warning and
    counted in ``Result.info["cutbacks"]``. The saved output stays on the grid of the requested dt.

    Parameters
    ----------
    max_cutbacks : int, default 4
        Levels of halving, >= 0; 0 turns cut-backs off.

    Raises
    ------
    ValueError
        If ``max_cutbacks`` is not an integer >= 0.
    """

    max_cutbacks: int = 4

    def __post_init__(self):
        check_int("StepControl.max_cutbacks", self.max_cutbacks, minimum=0)


def simulate(
    model: Model,
    integrator: Integrator | str,
    *,
    dt: float,
    t_end: float,
    t_start: float = 0.0,
    save_every: int = 1,
    newton: NewtonOptions | None = None,
    sinks: Sequence[Sink] = (),
    throw: bool = True,
    solver: str = "auto",
    progress: Callable[[int, int, float, int, float], None] | None = None,
    step_control: StepControl | None = None,
    should_stop: Callable[[], bool] | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_every: int = 0,
    resume: Checkpoint | None = None,
    checkpoint_inputs: dict | None = None,
    keep_in_memory: int | None = None,
    output_warning_bytes: float = 2e9,
    batched: bool = True,
    poll: str = "step",
) -> Result:
    """Integrate ``model`` in time from ``t_start`` to ``t_end`` (s) with a constant step ``dt`` (s).

    The time grid t_k = t_start + k·dt is computed from k (never summed) and ends exactly at ``t_end``: the
    last step is shortened to land on it. Every ``save_every``-th state (and the first and the last) goes
    to the returned :class:`Result` and to each sink.

    Parameters
    ----------
    model : Model
        The model; its initial state is the reference configuration with the initial velocities
        (prescribed dofs start at their prescribed value and rate).
    integrator : Integrator or str
        The scheme: an :class:`Integrator` or a registry name (:data:`reissner.INTEGRATORS`, e.g.
        ``"energy-decaying"``), built with its default parameters.
    dt : float
        Time step (s), > 0 (and Δt² must not underflow: at least about 1.5e-154 s).
    t_end : float
        End time (s), > ``t_start``.
    t_start : float, default 0.0
        Start time (s).
    save_every : int, default 1
        Save every ``save_every``-th step (and the first and the last), >= 1.
    newton : NewtonOptions, optional
        Convergence test of each step's Newton iteration (default ``NewtonOptions()``).
    sinks : sequence of Sink, default ()
        Further receivers of the saved records (``open``, ``write``, ``close``), e.g.
        :class:`reissner.io.NetCDFWriter`; they are closed with the run's status.
    throw : bool, default True
        When a step fails for good: True raises :class:`SimulationError`; False returns the partial
        result with ``status == "failed"``.
    solver : {"auto", "banded", "sparse"}, default "auto"
        Linear solver of the Newton steps.
    progress : callable, optional
        ``progress(step, n_steps, t, newton_iterations, energy_total)`` is called after every step, with
        t in s and the total energy in J (NaN for a step that is not saved).
    step_control : StepControl, optional
        Cut-back of failed steps (default ``StepControl()``; ``StepControl(0)`` for none).
    should_stop : callable, optional
        ``should_stop()`` is polled after every step (or chunk, ``poll``): when it returns True the run
        stops there with status "interrupted".
    checkpoint : str or pathlib.Path, optional
        Path of a :class:`~reissner.analysis.checkpoint.Checkpoint` of the last saved step, written every
        ``checkpoint_every`` steps, at the end, on interruption and on failure.
    checkpoint_every : int, default 0
        Steps between checkpoints, a multiple of ``save_every``; 0: only at the end, on interruption and
        on failure.
    resume : Checkpoint, optional
        Continue from this checkpoint, giving bitwise the results of the uninterrupted run (the first
        record written is then the saved step after the checkpoint's). The run's settings (those above,
        the Newton options, the package version), the model's fingerprint
        (:func:`~reissner.analysis.checkpoint.model_fingerprint`, time functions included) and
        ``checkpoint_inputs`` must be those the checkpoint recorded.
    checkpoint_inputs : dict, optional
        JSON data describing the caller's further inputs (e.g. the normalised model file), recorded in a
        checkpoint and compared on resume.
    keep_in_memory : int, optional
        Keep only the last ``keep_in_memory`` saved steps in the returned :class:`Result`, >= 1 (runs that
        stream to a file); None keeps all.
    output_warning_bytes : float, default 2e9
        Log a warning before a run whose stored output is estimated above this size (bytes).
    batched : bool, default True
        Run a compiled scheme in chunks of up to 1024 steps per call of the compiled loop; False: chunks
        of one step.
    poll : {"step", "chunk"}, default "step"
        When ``progress`` and ``should_stop`` are called: after every step, or after the last step of each
        chunk only (and after every step outside the compiled loop), so that a stop request is honoured
        within a chunk and a run with a record every step spends no Python per step.

    Returns
    -------
    Result
        The saved steps: ``time`` (nt,) (s), ``q`` and ``v`` (nt, n_nodes, 3) in (m, m, rad) and
        (m/s, m/s, rad/s), ``resultants`` (nt, n_elements, 3) in (N, N, N m), the energy, work and
        momentum series (J, kg m/s), ``status`` "completed", "failed" (``throw=False``) or "interrupted",
        and ``info`` (the run's settings and counters: ``wall_time``, ``chunk_time`` and ``compile_time`` (s),
        ``cutbacks``, ``batched_steps``, Newton iteration counts).

    Raises
    ------
    ValueError
        If ``integrator`` is neither an Integrator nor a known name, ``dt`` is not > 0 (or so small that
        Δt² underflows), ``t_start`` or ``t_end`` is not finite, ``t_end <= t_start``, ``save_every``,
        ``checkpoint_every`` or ``keep_in_memory`` is not a valid integer, ``checkpoint_every`` is not a
        multiple of ``save_every``, a fixed dof has an initial velocity, ``solver`` is not a known name,
        the model cannot be analysed (no elements, nodes without elements, a dof both fixed and
        prescribed), or ``resume`` belongs to a different run (the message names what changed).
    SimulationError
        With ``throw=True``, if a step still fails after its cut-backs; its ``result`` holds the steps
        computed up to the last converged one.

    See Also
    --------
    make_integrator : A scheme by name with parameters.
    Result : What the run returns.

    Notes
    -----
    Robustness: a failed step is cut back (``step_control``). If it still fails, the sinks are closed with
    status "failed" and the run raises or returns as ``throw`` says.

    Speed: a scheme with a compiled form (:meth:`Integrator.compiled`; every registry scheme's step on a
    banded system of beam elements of order 1–3, springs, point masses and follower loads) runs in the
    compiled loop of :mod:`reissner.solvers.driver`, in chunks of up to 1024 steps (fewer on large
    models: at most 2^15 dofs × steps, about 20 ms of work) per call, the records of saved steps computed
    there too; the sinks then receive a chunk's records as one
    :class:`~reissner.analysis.result.RecordBlock` (``write_block``, or ``write`` per record for a sink
    without it), checkpoints and stop requests follow step by step as above. A step that fails in a
    chunk, and the rest of its output interval, take the scheme's :meth:`~Integrator.step` (cut-back,
    continuation). ``Result.info["batched_steps"]`` counts the steps taken in the compiled loop.
    ``Result.info["wall_time"]`` (s) is the stepping's wall time, records and sinks included,
    ``info["chunk_time"]`` (s) the part inside the compiled loop's calls; preparing the compiled loop before
    it (its buffers, and the entry kernel compiled or loaded from numba's cache) is
    ``info["compile_time"]``, and ``info["compiled"]`` says whether it compiled.

    Examples
    --------
    The flying beam (a free beam thrown by a force and moment pulse) with the energy-decaying scheme:

    >>> import reissner
    >>> from reissner.model.library import flying_beam
    >>> result = reissner.simulate(
    ...     flying_beam(n_elements=4), reissner.EnergyDecaying(alpha=0.1), dt=0.1, t_end=1.0, save_every=5
    ... )
    >>> result.status, result.time, result.q.shape
    ('completed', array([0. , 0.5, 1. ]), (3, 5, 3))
    >>> result.info["integrator"], result.info["dt"]
    ('energy-decaying', 0.1)

    Bad input is a named error:

    >>> reissner.simulate(flying_beam(n_elements=4), "energy-decaying", dt=-0.1, t_end=1.0)
    Traceback (most recent call last):
        ...
    ValueError: dt must be > 0, got -0.1
    """
    if isinstance(integrator, str):
        integrator = make_integrator(integrator)
    if not isinstance(integrator, Integrator):
        raise ValueError(f"integrator must be a reissner Integrator or a name, got {integrator!r}")
    check_positive("dt", dt)
    if dt * dt < np.finfo(float).tiny:  # the schemes divide by Δt²: 1/Δt² must be a finite number
        raise ValueError(f"dt must be at least about 1.5e-154 s (Δt² must not underflow), got {dt!r}")
    check_finite("t_start", t_start)
    check_finite("t_end", t_end)
    if not t_end > t_start:
        raise ValueError(f"t_end must be > t_start = {t_start!r}, got {t_end!r}")
    check_int("save_every", save_every, minimum=1)
    check_int("checkpoint_every", checkpoint_every, minimum=0)
    if checkpoint_every % save_every:
        raise ValueError(
            f"checkpoint_every must be a multiple of save_every = {save_every} (a checkpoint is a saved "
            f"step), got {checkpoint_every}"
        )
    newton = NewtonOptions() if newton is None else newton
    control = StepControl() if step_control is None else step_control

    assembly = Assembly(model, solver=solver)
    q0, v0 = model.initial_state()
    moving_fixed = assembly.fixed[v0[assembly.fixed] != 0.0]
    if moving_fixed.size:
        nodes = sorted(
            {int(n) for n in np.flatnonzero(np.isin(assembly.node_dofs, moving_fixed).any(axis=1))}
        )
        raise ValueError(
            f"initial velocities on fixed dofs of nodes {nodes} must be 0; a fixed dof cannot move"
        )
    # Prescribed dofs start at their prescribed value, with the rate of their history (central difference).
    q0[assembly.constrained] = assembly.constrained_values(t_start)
    eps = 1e-6 * dt
    rate = assembly.constrained_values(t_start + eps) - assembly.constrained_values(t_start - eps)
    v0[assembly.constrained] = rate / (2 * eps)
    n_steps = max(1, int(np.ceil((t_end - t_start) / dt - 1e-9)))
    state = integrator.init(assembly, State(float(t_start), q0, v0))
    acc = _Accounting(assembly, state, integrator.name)
    settings = {
        "integrator": integrator.name,
        "parameters": integrator.parameters,
        "dt": float(dt),
        "t_start": float(t_start),
        "t_end": float(t_end),
        "save_every": int(save_every),
        "n_steps": n_steps,
        "newton": dataclasses.asdict(newton),
        "reissner_version": _package_version(),
        "inputs": dict(checkpoint_inputs or {}),
    }
    fingerprint = model_fingerprint(assembly)
    iterations = _IterationCounter()
    first_step = 1
    if resume is not None:
        state, first_step = _resume(resume, settings, fingerprint, state, acc, iterations, n_steps)

    if keep_in_memory is not None:
        check_int("keep_in_memory", keep_in_memory, minimum=1)
    result = Result(keep=keep_in_memory)
    all_sinks = [result, *sinks]
    n_saved = n_steps // save_every + 2
    per_record = 8 * (6 * model.n_nodes + 3 * model.n_elements + 3 * model.n_nodes + 20)
    estimate = n_saved * per_record * (1 + len(sinks) if keep_in_memory is None else len(sinks))
    if estimate > output_warning_bytes:
        log.warning(
            "this run will store about %.3g GB of output (%d saved steps of %d nodes and %d elements); "
            "raise save_every or pass keep_in_memory to keep it smaller",
            estimate / 1e9,
            n_saved,
            model.n_nodes,
            model.n_elements,
        )
    info = {
        "model_name": model.name,
        "integrator": integrator.name,
        "integrator_parameters": integrator.parameters,
        "dt": float(dt),
        "t_start": float(t_start),
        "t_end": float(t_end),
        "n_steps": n_steps,
        "save_every": int(save_every),
        "n_nodes": model.n_nodes,
        "n_elements": model.n_elements,
        "connectivity": model.connectivity,
        "reference_positions": model.reference_positions,
        "linear_solver": assembly.system.method,
        "supports": support_table(model),
        "hinges": [
            {"name": model.hinge_name(k), "nodes": [int(a), int(b)]} for k, (a, b) in enumerate(model.hinges)
        ],
        "resumed_from_step": None if resume is None else first_step - 1,
    }
    for s in all_sinks:
        s.open(info)
    if resume is None:
        record = acc.record(0, state, 0)
        for s in all_sinks:
            s.write(record)

    log.info(
        "simulate %s with %s: dt=%g, %d steps, %d free dofs (%s solver)",
        model.name,
        integrator,
        dt,
        n_steps,
        assembly.free.size,
        assembly.system.method,
    )
    wall0 = _time.perf_counter()
    timing = {"compile_time": 0.0, "compiled": False}
    chunk_time = [0.0]  # seconds inside the compiled loop's calls (ChunkRunner.run)
    last_saved = first_step - 1
    cutbacks: list[tuple[float, int]] = []

    # A checkpoint always describes a saved step, so that a resumed run rewrites nothing it already wrote.
    snapshot = {
        "step": first_step - 1,
        "state": state,
        "sums": acc.sums(),
        "reactions": acc.reactions,
        "iterations": iterations.as_array(),
    }

    def save_checkpoint() -> None:
        if checkpoint is None:
            return
        for s in all_sinks:  # the file must hold the checkpoint's step before the checkpoint exists
            getattr(s, "sync", lambda: None)()
        st = snapshot["state"]
        Checkpoint(
            step=snapshot["step"],
            t=st.t,
            q=st.q,
            v=st.v,
            extra=dict(st.extra),
            sums=snapshot["sums"],
            settings=settings,
            fingerprint=fingerprint,
            reactions=snapshot["reactions"],
            iterations=snapshot["iterations"],
        ).save(checkpoint)

    def finish(status: str, message: str) -> Result:
        result.info.update(_counters(iterations, wall0, assembly))
        result.info.update(timing)
        result.info["chunk_time"] = chunk_time[0]
        result.info["cutbacks"] = len(cutbacks)
        result.info["cutback_log"] = cutbacks
        result.info["batched_steps"] = n_batched
        for s in all_sinks:
            s.close(status, message)
        return result

    def conclude(step: int, its: int, t: float, saved_step) -> Result | None:
        """What follows a converged step on either path (the accounting and the iteration counters are
        already at ``step``): the record and snapshot of a saved step (``saved_step()`` gives its State and
        StepRecord), checkpoint, progress and the stop request. A Result when the run stops here."""
        nonlocal last_saved
        rec = None
        if step % save_every == 0 or step == n_steps:
            st, rec = saved_step()
            for s in all_sinks:
                s.write(rec)
            last_saved = step
            snapshot.update(
                step=step,
                state=st,
                sums=acc.sums(),
                reactions=acc.reactions,
                iterations=iterations.as_array(),
            )
        if checkpoint_every and step % checkpoint_every == 0:
            save_checkpoint()
        if progress is not None:
            progress(step, n_steps, t, its, np.nan if rec is None else rec.scalars["energy_total"])
        if should_stop is not None and step < n_steps and should_stop():
            return interrupted(step, t)
        return None

    def interrupted(step: int, t: float) -> Result:
        """Stop after ``step`` (ending at t (s)) on request: checkpoint the last saved step, close."""
        save_checkpoint()
        message = (
            f"interrupted after step {step} at t = {t:.6g} s; the last saved step is "
            f"{snapshot['step']} (t = {snapshot['state'].t:.6g} s)"
        )
        log.warning(message)
        return finish("interrupted", message)

    def take_snapshot(r: int, k: int, first: int) -> None:
        """The snapshot (what a checkpoint saves) of the chunk's saved step first + k, record row r of
        the compiled loop's buffers; the accounting and counters are set to that step."""
        nonlocal last_saved
        iterations.restore(chunks.cnt[k])
        acc.sync(chunks.sums_out[k], chunks.rec_r[r].copy())
        st = _state(
            float(chunks.times[k + 1]),
            chunks.rec_q[r].copy(),
            chunks.rec_v[r].copy(),
            chunks.rec_a[r],
            state,
            chunks.rec_lo[r],
        )
        last_saved = first + k
        snapshot.update(
            step=last_saved,
            state=st,
            sums=acc.sums(),
            reactions=acc.reactions,
            iterations=iterations.as_array(),
        )

    def grid(k: int) -> float:
        """Time of step k's end (s): t_start + k·dt from k, the last exactly t_end."""
        return float(t_end) if k >= n_steps else float(t_start + k * dt)

    prepare0 = _time.perf_counter()
    chunks = _chunk_runner(integrator, assembly, newton, t_start, dt, t_end, n_steps, save_every, batched)
    if chunks is not None:  # compile (or load) the step kernels first: the steps' wall time leaves it out
        compiled = chunks.compile()[1]
        seconds = _time.perf_counter() - prepare0
        wall0 += seconds
        timing.update(compile_time=seconds, compiled=compiled)
        if compiled:
            log.info("compiled the step kernels of %s in %.1f s (numba caches them)", integrator, seconds)
    if poll not in ("step", "chunk"):
        raise ValueError(f"poll must be 'step' or 'chunk', got {poll!r}")
    every_step = progress is not None or should_stop is not None  # callbacks see every step (or chunk)
    # Schemes whose state carries the loads (the Newmark family's accelerations) are told of a load jump
    # at a time node (Integrator.at_jump); a chunk then ends at the node.
    watch_jumps = type(integrator).at_jump is not Integrator.at_jump and _has_jumps(assembly)
    jumped_at = -1

    def next_jump(first: int, count: int) -> int:
        """The number of steps from ``first`` before the first load jump at an interior node (count if
        none)."""
        if not watch_jumps or count <= 1:
            return count
        nodes = np.array([grid(k) for k in range(first, first + count - 1)])
        where = np.flatnonzero(_jump_nodes(assembly, nodes))
        return count if where.size == 0 else int(where[0]) + 1

    def run_batch(first: int) -> tuple[int, bool, Result | None]:
        """Steps from ``first`` on through the compiled loop (:mod:`reissner.solvers.driver`), each
        concluded in order. Returns (steps done, whether the next step failed its Newton solve, a Result
        if the run stops)."""
        nonlocal state, n_batched
        count = next_jump(first, min(chunks.capacity, n_steps - first + 1))
        q, v = state.q.copy(), state.v.copy()
        a = state.extra["a"].copy() if "a" in state.extra else np.zeros_like(q)
        lo = np.array(state.extra["q_lo"], dtype=float) if "q_lo" in state.extra else None
        sums = np.array([acc.work, acc.work_reactions, acc.d_alpha, acc.d_beta])
        total0, fact0, batched0 = iterations.total, assembly.system.n_factorizations, n_batched
        t_chunk = _time.perf_counter()
        done, status, _ = chunks.run(q, v, a, state.t, first, count, sums, iterations.as_array(), q_lo=lo)
        chunk_time[0] += _time.perf_counter() - t_chunk
        ks = np.array(_saved_in(first, done, save_every, n_steps), dtype=np.int64)  # rows of rec_*
        end, stop = done, False  # the steps concluded: all, or up to a stop request
        if every_step:  # the callbacks see every step, in order, before its chunk's records are written
            energy = np.full(done, np.nan)
            sc = chunks.rec_sc
            energy[ks] = sc[: ks.size, 0] + sc[: ks.size, 1] + sc[: ks.size, 2]  # E as make_record sums it
            its_list, times_list, energy_list = (
                chunks.its[:done].tolist(),
                chunks.times.tolist(),
                energy.tolist(),
            )
            for k in range(done) if poll == "step" else range(max(done - 1, 0), done):
                step = first + k
                if progress is not None:
                    progress(step, n_steps, times_list[k + 1], its_list[k], energy_list[k])
                if should_stop is not None and step < n_steps and should_stop():
                    end, stop = k + 1, True
                    break
        n_rec = int(np.count_nonzero(ks < end))
        # a checkpoint (a multiple of save_every: a saved step) needs the records up to it in the sinks
        at = (first + ks[:n_rec]) % checkpoint_every == 0 if checkpoint_every else np.zeros(n_rec, dtype=bool)
        rows = (np.flatnonzero(at) + 1).tolist()
        r0 = 0
        for r1 in sorted({*rows, n_rec}) if n_rec else []:
            if r1 > r0:
                sl = slice(r0, r1)
                block = acc.make_block(
                    first + ks[sl],
                    chunks.times[ks[sl] + 1],
                    chunks.its[ks[sl]],
                    chunks.rec_sc[sl],
                    chunks.sums_out[ks[sl]],
                    chunks.rec_q[sl],
                    chunks.rec_v[sl],
                    chunks.rec_res[sl],
                    chunks.rec_r[sl],
                    chunks.rec_h[sl] if chunks.rec_h.shape[1] else None,
                )
                for s in all_sinks:
                    write_block(s, block)
                take_snapshot(r1 - 1, int(ks[r1 - 1]), first)
                r0 = r1
            if r1 in rows:
                save_checkpoint()
        k = end - 1
        if end:
            iterations.restore(chunks.cnt[k])
            assembly.system.n_factorizations = fact0 + iterations.total - total0
            n_batched = batched0 + end
        if stop:
            saved = bool(n_rec) and int(ks[n_rec - 1]) == k
            acc.sync(chunks.sums_out[k], chunks.rec_r[n_rec - 1].copy() if saved else None)
            return end, False, interrupted(first + k, float(chunks.times[k + 1]))
        if done:
            state = _state(float(chunks.times[done]), q, v, a, state, lo)
            acc.sync(sums, chunks.data.state[REACT].copy())
        return done, status >= 0, None

    n_batched = 0
    step = first_step
    per_step_until = 0  # a step that failed in a batch and the rest of its output interval go step by step
    while step <= n_steps:
        if watch_jumps and step > 1 and jumped_at != step and _jump_nodes(assembly, [grid(step - 1)])[0]:
            state = integrator.at_jump(assembly, state)
            jumped_at = step
        if chunks is not None and step > per_step_until:
            done, failed, stopped = run_batch(step)
            if stopped is not None:
                return stopped
            step += done
            if failed:
                per_step_until = min(n_steps, step + (-step) % save_every)
            continue
        h = grid(step) - grid(step - 1)
        try:
            new_state, its = _advance(integrator, assembly, state, h, newton, control, acc, cutbacks, 0)
        except NewtonFailure as exc:
            finest = h / 2**control.max_cutbacks
            cut = f" after {control.max_cutbacks} cut-backs (down to dt = {finest:.3g} s)"
            message = (
                f"step {step} from t = {state.t:.6g} s with dt = {h:.3g} s failed"
                + (cut if control.max_cutbacks else "")
                + f": {exc}. Results up to t = {state.t:.6g} s are kept. Likely causes: a step too large "
                "for the nonlinearity (try a smaller dt), a load too large, or an unsupported (singular) "
                "model."
            )
            log.error(message)
            save_checkpoint()
            if last_saved != step - 1:  # the last converged state, for the post-mortem
                rec = acc.record(step - 1, state, iterations.last)
                for s in all_sinks:
                    s.write(rec)
            finish("failed", message)
            if throw:
                raise SimulationError(message, result) from exc
            return result
        # on the grid (the sum of a step's cut-back halves may differ from it by round-off)
        state = State(grid(step), new_state.q, new_state.v, new_state.extra)
        iterations.add(its)
        stopped = conclude(step, its, state.t, lambda st=state, k=step, n=its: (st, acc.record(k, st, n)))
        if stopped is not None:
            return stopped
        step += 1
    save_checkpoint()
    finish("completed", f"{n_steps} steps to t = {state.t:.6g} s")
    log.info(
        "completed in %.3f s, mean %.2f Newton iterations",
        result.info["wall_time"],
        result.info["newton_iterations_mean"],
    )
    return result


def _saved_in(first: int, done: int, save_every: int, n_steps: int) -> list[int]:
    """Offsets k < done of the saved steps first + k (multiples of save_every, and the last step)."""
    ks = list(range((-first) % save_every, done, save_every))
    if first <= n_steps < first + done and n_steps % save_every:
        ks.append(n_steps - first)
    return ks


#: Chunks of up to this many steps, and of at most about this many dofs times steps (so that a chunk
#: takes ~20 ms at any size and a stop request is honoured promptly). 1024 rather than 256: the Python
#: per chunk (records, sinks) is then ≈ 1 µs per step of the 10-element flying beam.
_MAX_CHUNK, _CHUNK_DOF_STEPS = 1024, 2**15


def _chunk_runner(integrator, assembly, newton, t_start, dt, t_end, n_steps, save_every, batched):
    """The compiled loop's buffers for this run, or None where the scheme has no compiled form for the
    model (:meth:`Integrator.compiled`, :func:`~reissner.assembly.compiled.compiled_reason`)."""
    scheme = integrator.compiled(assembly)
    m = None if scheme is None else compiled_model(assembly)
    if m is None:
        return None
    capacity = max(1, min(_MAX_CHUNK, _CHUNK_DOF_STEPS // assembly.n_dofs)) if batched else 1
    return ChunkRunner(assembly, m, scheme, newton, t_start, dt, t_end, n_steps, save_every, capacity)


def _has_jumps(assembly) -> bool:
    """Whether any load's time function can jump (a rectangular pulse)."""
    tfs = list(assembly._time_functions) + list(getattr(assembly, "_fol_tf", []))
    return any(type(tf).limit is not TimeFunction.limit for tf in tfs)


def _jump_nodes(assembly, times) -> np.ndarray:
    """Boolean [len(times)]: whether a load's time function jumps at each time (left ≠ right limit)."""
    times = np.asarray(times, dtype=float)
    out = np.zeros(times.shape, dtype=bool)
    for tf in list(assembly._time_functions) + list(getattr(assembly, "_fol_tf", [])):
        if type(tf).limit is not TimeFunction.limit:
            out |= np.asarray(tf.limit(times, -1) != tf.limit(times, 1)).reshape(times.shape)
    return out


def _state(t: float, q: np.ndarray, v: np.ndarray, a: np.ndarray, like: State, q_lo=None) -> State:
    """A State at t with q, v and, for schemes that carry accelerations (``like.extra["a"]``), a, and for
    those that carry the compensation of q (``like.extra["q_lo"]``), q_lo."""
    extra = {**like.extra, "a": a.copy()} if "a" in like.extra else dict(like.extra)
    if "q_lo" in like.extra and q_lo is not None:
        extra["q_lo"] = np.array(q_lo, dtype=float)
    return State(t, q, v, extra)


def _advance(integrator, assembly, state, h, newton, control, acc, cutbacks, depth):
    """One step of length h, split in halves on failure down to ``control.max_cutbacks`` levels.
    Returns (new state, Newton iterations summed over the sub-steps)."""
    try:
        new_state, info = integrator.step(assembly, state, h, newton)
    except NewtonFailure as exc:
        if depth >= control.max_cutbacks:
            raise
        log.warning(
            "step from t = %.6g s with dt = %.3g s failed (%s); cutting back to dt = %.3g s",
            state.t,
            h,
            str(exc).split(":")[0],
            h / 2,
        )
        cutbacks.append((float(state.t), depth + 1))
        mid, its1 = _advance(integrator, assembly, state, 0.5 * h, newton, control, acc, cutbacks, depth + 1)
        end, its2 = _advance(integrator, assembly, mid, 0.5 * h, newton, control, acc, cutbacks, depth + 1)
        return end, its1 + its2
    acc.add(info, state.q, new_state.q)
    return new_state, info.newton.iterations


def _resume(ckpt: Checkpoint, settings: dict, fingerprint: dict, state, acc, iterations, n_steps: int):
    """State and first step of a resumed run; the accounting sums and iteration counts restored. ValueError
    (:meth:`Checkpoint.check_run`) if the checkpoint belongs to another run or its arrays do not fit."""
    ckpt.check_run(settings, fingerprint, state, (acc.asm.model.n_nodes, 3), n_steps)
    if set(ckpt.sums) != set(acc.sums()):
        raise ValueError(
            f"cannot resume: the checkpoint's sums are {sorted(ckpt.sums)}, not {sorted(acc.sums())}"
        )
    acc.restore(ckpt.sums, ckpt.reactions)
    iterations.restore(ckpt.iterations)
    state = State(ckpt.t, np.array(ckpt.q, dtype=float), np.array(ckpt.v, dtype=float), dict(ckpt.extra))
    return state, ckpt.step + 1


def _package_version() -> str:
    from reissner.io.netcdf import package_version

    return package_version()


class _IterationCounter:
    """Newton iterations per step as running counts (steps, total, max, last): constant memory over any
    number of steps."""

    def __init__(self):
        self.steps = self.total = self.max = self.last = 0

    def add(self, its: int) -> None:
        self.steps += 1
        self.total += int(its)
        self.max = max(self.max, int(its))
        self.last = int(its)

    def as_array(self) -> np.ndarray:
        return np.array([self.steps, self.total, self.max, self.last], dtype=np.int64)

    def restore(self, counts) -> None:
        self.steps, self.total, self.max, self.last = np.asarray(counts, dtype=np.int64).ravel()[:4].tolist()


def _counters(iterations: _IterationCounter, wall0: float, assembly: Assembly) -> dict:
    return {
        "steps_done": iterations.steps,
        "wall_time": _time.perf_counter() - wall0,
        "newton_iterations_total": iterations.total,
        "newton_iterations_mean": iterations.total / iterations.steps if iterations.steps else 0.0,
        "newton_iterations_max": iterations.max,
        "factorizations": assembly.system.n_factorizations,
    }
