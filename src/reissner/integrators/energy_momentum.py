"""Energy–momentum scheme (EM, docs/theory.md §3b): exact energy, linear and angular momentum."""

from __future__ import annotations

import logging

import numpy as np
from numba import njit

from reissner.assembly.assembler import Assembly
from reissner.assembly.compiled import (
    add_element_matrix,
    add_follower,
    begin_matrix,
    force_terms,
    gather_free,
    mass_times,
    residual_norms,
    rounded_sizes,
)
from reissner.elements.energy_momentum import cayley_angle
from reissner.elements.energy_momentum_numba import em_element_kernel
from reissner.elements.spring import em_spring_force
from reissner.elements.spring_numba import add_springs_em
from reissner.integrators.base import Integrator, State, StepInfo
from reissner.integrators.midpoint import EnergyConserving
from reissner.solvers.compiled_newton import (
    ABS_F,
    DV2,
    FINT,
    FOL,
    FULL,
    INERTIA,
    INERTIA2,
    STRESS,
    STRESS2,
    Q,
)
from reissner.solvers.driver import A1, HINGE_ENTRIES, Q1, QN, REACT, V1, VN, drive, hinge_pass
from reissner.solvers.newton import (
    ENERGY_ROUND,
    ROUND,
    NewtonFailure,
    NewtonInfo,
    NewtonOptions,
    newton_solve,
)

__all__ = ["EnergyMomentum"]

log = logging.getLogger(__name__)

#: Newton iterates with |cos((Δθ₂ − Δθ₁)/2)| below this (an element's relative rotation increment within
#: ~23° of ±π, the invariants' singularity) are rejected as having left the solution's basin.
_GUARD = 0.2


# ------------------------------------------------------------------------------------ compiled kernels
# The step of EnergyMomentum on the compiled model (reissner.solvers.driver): unknowns x = (Δr, w) with
# w = 2 tan(Δθ/2) on the free dofs (band order), R = (2/Δt²) M x − (2/Δt) M v_n + f_alg(x) − f_ext(t_{n+½}).
# No parameters; one load time (t_{n+½}: s.loads[0]). Work vectors: Q the unknowns on all dofs (the
# constrained ones set by the predictor), INERTIA2 M v_n, INERTIA the inertia term, FINT f_alg, FULL R, FOL
# f_ext: the dead load plus the follower loads at θ_n + Δθ/2 (EnergyMomentum.residual).


@njit(cache=True, error_model="numpy", inline="always")
def predict_em(m, w, s, c):  # pragma: no cover
    """Predictor x = Δt v_n on the free dofs; the constrained dofs' unknowns of (value at t_n + Δt − q_n)
    (Cayley parameters on rotations); M v_n."""
    dt = c[0]
    qn, vn = s.state[QN], s.state[VN]
    x = w.v[Q]
    for j in range(m.constrained.shape[0]):
        g = m.constrained[j]
        d = s.cvals[1, j] - qn[g]
        x[g] = 2.0 * np.tan(0.5 * d) if m.is_rot[g] else d
    for i in range(m.free.shape[0]):
        g = m.free[i]
        w.x[m.band_of[g]] = dt * vn[g]
    mass_times(m, vn, w.v[INERTIA2])


@njit(cache=True, error_model="numpy", inline="always")
def evaluate_em(m, w, s, c, need):  # pragma: no cover
    """R and, if need, the tangent (2/Δt²) M + ∂f_alg/∂x; (NaN, 0) for an iterate with an element's
    |cos((Δθ₂ − Δθ₁)/2)| < _GUARD (from the Cayley parameters: (1 + w₁w₂/4)/√((1 + w₁²/4)(1 + w₂²/4)));
    the floor and the energy test R·x (the step's energy error: the work is f_ext·x) into c."""
    dt = c[0]
    c2 = 2.0 / (dt * dt)
    qn = s.state[QN]
    x, fint, inertia, mvn, full = w.v[Q], w.v[FINT], w.v[INERTIA], w.v[INERTIA2], w.v[FULL]
    vn = s.state[VN]
    load = s.loads[0]
    gather_free(m, w.x, x)
    nd = x.shape[0]
    pmass, mabs = m.pmass, m.mabs  # fields read once (solvers.kernel_args)
    fabs = w.v[ABS_F]
    for g in range(nd):
        fint[g] = 0.0
        inertia[g] = pmass[g] * x[g]
        fabs[g] = 0.0
    if need:
        begin_matrix(m, w.ab, c2)
    edofs, emass, props, eband, mblk = m.edofs, m.emass, m.props, m.eband, m.mblk
    kv = 2 * m.band[0]
    ab = w.ab
    qe, xe, fe, Ke = w.r6[0], w.r6[1], w.r6[2], w.Ke
    stress = w.el[STRESS]
    for e in range(edofs.shape[0]):
        for a in range(6):
            g = edofs[e, a]
            qe[0, a] = qn[g]
            xe[0, a] = x[g]
        em_element_kernel(props, e, qe, xe, 0, need, fe, Ke, stress, 0)
        w1, w2 = xe[0, 2], xe[0, 5]
        if abs(1.0 + 0.25 * w1 * w2) < _GUARD * np.sqrt((1.0 + 0.25 * w1 * w1) * (1.0 + 0.25 * w2 * w2)):
            return np.nan, 0.0  # an iterate near the invariants' singularity: Newton has left the basin
        ut, ur = rounded_sizes(xe, 1.0)  # the unknowns (Δr, w); q_n is stored, its differences exact
        st, sr = force_terms(props, e, qe, xe, ut, ur)
        for a in range(6):
            g = edofs[e, a]
            fint[g] += fe[0, a]
            fabs[g] += sr if a == 2 or a == 5 else st
            t = 0.0
            for b in range(6):
                t += emass[e, a, b] * xe[0, b]
            inertia[g] += t
        if need:
            add_element_matrix(eband, mblk, kv, ab, e, Ke, 1.0, c2)
    if m.sdofs.shape[0] > 0:  # the springs' force into a scratch row, for its absolute values
        fs = w.v[DV2]
        for g in range(nd):
            fs[g] = 0.0
        add_springs_em(m, ab, qn, x, fs, need)
        for g in range(nd):
            fint[g] += fs[g]
            fabs[g] += abs(fs[g])
    applied = w.v[FOL]
    for g in range(nd):
        applied[g] = load[g]
    bo = m.band_of
    add_follower(m, ab, 2 * m.band[0], bo, bo, qn, x, 0.5, True, 1.0, 0.5, s.fol[0], applied, need)
    cv = 2.0 / dt
    for g in range(nd):
        inertia[g] = c2 * inertia[g] - cv * mvn[g]
        full[g] = inertia[g] + fint[g] - applied[g]
        fabs[g] += mabs[g] * (c2 * abs(x[g]) + cv * abs(vn[g])) + abs(applied[g])
    on = need or not need
    return residual_norms(m, full, w.rhs, inertia, 1.0, fint, 1.0, load, 1.0, applied, 1.0, fabs, x, on, c)


@njit(cache=True, error_model="numpy", inline="always")
def finish_em(m, w, s, c):  # pragma: no cover
    """q_{n+1} = q_n + (2 arctan(w/2) on rotations, Δr on translations), v_{n+1} = 2x/Δt − v_n, the
    reactions (R on the constrained dofs), the work f_ext·x and the reactions' work; no dissipation."""
    dt = c[0]
    st = s.state
    qn, vn, q1, v1, a1, react = st[QN], st[VN], st[Q1], st[V1], st[A1], st[REACT]
    x, full = w.v[Q], w.v[FULL]
    load = w.v[FOL]  # the applied load (dead and follower)
    work = 0.0
    for g in range(qn.shape[0]):
        xg = x[g]
        q1[g] = qn[g] + (2.0 * np.arctan(0.5 * xg) if m.is_rot[g] else xg)
        v1[g] = 2.0 * xg / dt - vn[g]
        a1[g] = 0.0
        react[g] = 0.0
        work += load[g] * xg
    work_r = 0.0
    for j in range(m.constrained.shape[0]):
        g = m.constrained[j]
        react[g] = full[g]
        work_r += full[g] * x[g]
    stress, out = w.el[STRESS], w.el[STRESS2]
    for e in range(stress.shape[0]):
        for k in range(3):
            out[e, k] = stress[e, k]
    s.acc[0] = work
    s.acc[1] = work_r
    s.acc[2] = 0.0
    s.acc[3] = 0.0


@njit(cache=True, error_model="numpy")
def chunk_energy_momentum(
    m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec
):  # pragma: no cover
    return drive(
        predict_em, evaluate_em, finish_em,
        m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def hinges_energy_momentum(m, w, s, c, hs, factors, cvtab, ipar, inputs, out):  # pragma: no cover
    hinge_pass(predict_em, evaluate_em, finish_em, m, w, s, c, hs, factors, cvtab, ipar, inputs, out)


HINGE_ENTRIES[chunk_energy_momentum] = hinges_energy_momentum


class EnergyMomentum(Integrator):
    """Energy–momentum scheme over the linear Reissner element (docs/theory.md §3b).

    Positions by the mid-point rule ``Δr = Δt v_m``; each nodal rotation by a Cayley step
    ``w = 2 tan(Δθ/2) = Δt (ω_n + ω_{n+1})/2``. Newton unknowns ``x = (Δr_i, w_i)`` on the free dofs,

        R(x) = (2/Δt²) M x − (2/Δt) M v_n + f_alg(x) − f_ext(t_{n+½}),

    with the invariant-based discrete gradient of :mod:`reissner.elements.energy_momentum`. Exactly
    (to the Newton tolerance): ``E_{n+1} − E_n = f_ext·x`` (external moments do work ``M·w``), ``ΔP = Δt ΣF``
    and ``ΔH = Δt (Σ r_m × F + Σ M)``; without load E, P and H are conserved. Second order; no numerical
    dissipation. Springs take the force of :func:`~reissner.elements.spring.em_spring_force` (exact
    energy; a spring between two rotations keeps H). Fixed rotations have w = 0, prescribed ones
    w = 2 tan(Δθ/2). Limits: ``|Δθ_i| < π`` per step (always, by the Cayley map) and relative rotation
    increments ``|Δθ₂ − Δθ₁| < π`` per element and step.

    Follower loads are evaluated at t_{n+½} in the mid rotation θ_n + Δθ/2 of their node and are part of
    f_ext: their work F·Δr closes the energy identity; their torque is in ΔH (they are not conservative).

    On the compiled model (banded system, linear elements) the step runs in the compiled
    loop (kernels ``predict_em``, ``evaluate_em``, ``finish_em``; :func:`reissner.simulate` in chunks,
    :meth:`step` one step at a time); the vectorised path (:meth:`residual`, with the same compiled element)
    takes the other models and the EC restart of a failed Newton solve.
    """

    name = "energy-momentum"
    kernel = chunk_energy_momentum
    load_fractions = (0.5,)
    PARAMETERS = ()

    def kernel_parameters(self) -> tuple:
        return ()

    def compiled(self, assembly: Assembly):
        """The compiled form (:meth:`Integrator.compiled`); refuses higher-order elements.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.

        Returns
        -------
        reissner.integrators.base.CompiledScheme or None
            The compiled form, or None where the kernels do not take the model.

        Raises
        ------
        ValueError
            If the model has higher-order elements (the scheme is derived for the 2-node element).
        """
        if getattr(assembly, "has_higher_order", False):  # the kernels take 2-node elements only
            assembly.require_linear_elements("energy-momentum")
        return super().compiled(assembly)

    def init(self, assembly: Assembly, state: State) -> State:
        """Check the model and keep the initial state.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).

        Returns
        -------
        reissner.integrators.base.State
            ``state``, unchanged.

        Raises
        ------
        ValueError
            If the model has higher-order elements (the scheme is derived for the 2-node element).
        """
        assembly.require_linear_elements("energy-momentum")
        return state

    def residual(self, assembly: Assembly, state: State, dt: float):
        """The step's residual, a function of the unknowns x = (Δr, w) on the free dofs.

        ``fun(x, need_matrix) -> (R, matrix storage or None, force scale)``, R of shape (n_free,) (N, N m);
        ``fun.last`` holds the element output, the full residual (n_dofs,) and the applied load (dead and
        follower) (n_dofs,) of the latest evaluation, ``fun.fext`` the dead load of the step (n_dofs,) and
        ``fun.x_template`` the unknowns (n_dofs,) with the constrained dofs' values (Δr, or w of a prescribed
        rotation).

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        dt : float
            The step (s).

        Returns
        -------
        callable
            The residual function ``fun``.

        Raises
        ------
        ValueError
            If the model has higher-order elements (the scheme is derived for the 2-node element).
        """
        if getattr(assembly, "has_higher_order", False):
            assembly.require_linear_elements("energy-momentum")
        qn, vn = state.q, state.v
        free = assembly.free
        elements = assembly.element_functions
        qe = assembly.gather(qn)
        fext = assembly.external_force(state.t + 0.5 * dt)
        fext_norm = float(np.abs(fext[free]).max())
        follower = getattr(assembly, "has_follower_loads", False)
        c2 = 2.0 / (dt * dt)
        mvn = assembly.mass @ vn
        mvn_2 = (2.0 / dt) * (assembly.mass_abs @ np.abs(vn))
        x_template = np.zeros(assembly.n_dofs)
        rot_mask = self.rotation_mask(assembly)
        springs = [(sp, rot_mask[sp.dofs]) for sp in assembly.spring_groups]
        con = assembly.constrained
        if con.size:
            x_template[con] = self.unknowns(
                assembly, assembly.constrained_values(state.t + dt) - qn[con], con
            )

        def fun(x, need_matrix):
            x_full = x_template.copy()
            x_full[free] = x
            out = elements.energy_momentum(qe, assembly.gather(x_full), need_matrix)
            if np.abs(np.cos(0.5 * out.phi_new)).min() < _GUARD:
                # an iterate near the invariants' singularity: Newton has left the basin of the solution
                return np.full(free.size, np.nan), None, 0.0
            f = assembly.scatter(out.force)
            fabs = assembly.absolute_force(out, qn + np.where(rot_mask, cayley_angle(x_full), x_full))
            tangents = [out.tangent]
            for sp, rot in springs:
                o = em_spring_force(sp, qn[sp.dofs], x_full[sp.dofs], rot, need_matrix)
                f += np.bincount(sp.dofs.ravel(), weights=o.force.ravel(), minlength=assembly.n_dofs)
                fabs += np.bincount(
                    sp.dofs.ravel(), weights=np.abs(o.force).ravel(), minlength=assembly.n_dofs
                )
                tangents.append(o.tangent)
            inertia = c2 * (assembly.mass @ x_full) - (2.0 / dt) * mvn
            f_load = fext
            if follower:  # at t_{n+½}, in the mid rotation θ_n + Δθ/2 = θ_n + arctan(w/2)
                dq = np.where(rot_mask, cayley_angle(x_full), x_full)
                F, dF = assembly.follower_force(state.t + 0.5 * dt, qn + 0.5 * dq, 0)
                f_load = fext + F
            full = inertia + f - f_load
            fun.last = (out, full, f_load)
            R = full[free]
            scale = max(
                float(np.abs(inertia[free]).max()),
                float(np.abs(f[free]).max()),
                fext_norm,
                float(np.abs(f_load[free]).max()),
            )
            # the round-off of R from the sums made (the strains from the positions q_n and x); the
            # step's energy error is R·x (its work is f_ext·x)
            absum = (c2 * (assembly.mass_abs @ np.abs(x_full)) + mvn_2 + fabs + np.abs(f_load))[free]
            fun.round_off = (
                ROUND * float(absum.max(initial=0.0)),
                abs(float(R @ x)),
                ENERGY_ROUND * scale * float(np.abs(x).sum()),
            )
            A = None
            if need_matrix:
                flat = np.concatenate([K.ravel() for K in tangents]) if springs else out.tangent
                A = assembly.system.assemble(flat)
                A += c2 * assembly.mass_storage
                if follower:  # ∂θ_m/∂w = ½ dΔθ/dw = ½/(1 + w²/4)
                    wf = x_full[assembly._fol_dofs[:, 2]]
                    assembly.add_follower_tangent(A, dF / (1.0 + 0.25 * wf * wf)[:, None], 0.5)
            return R, A, scale

        fun.fext = fext
        fun.x_template = x_template
        return fun

    @staticmethod
    def rotation_mask(assembly: Assembly) -> np.ndarray:
        """The rotation dofs of a model.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.

        Returns
        -------
        numpy.ndarray of bool, shape (n_dofs,)
            True on the rotation dofs.
        """
        mask = np.zeros(assembly.n_dofs, dtype=bool)
        mask[assembly.node_dofs[:, 2]] = True
        return mask

    def unknowns(self, assembly: Assembly, dq: np.ndarray, dofs: np.ndarray) -> np.ndarray:
        """The unknowns (Δr, w = 2 tan(Δθ/2)) of given increments.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        dq : numpy.ndarray, shape (k,)
            Increments (m, rad) on the global dofs ``dofs``.
        dofs : numpy.ndarray of int, shape (k,)
            Their global dof indices.

        Returns
        -------
        numpy.ndarray, shape (k,)
            Δr (m) on translations, w (dimensionless) on rotations.
        """
        x = np.array(dq, dtype=float)
        rot = self.rotation_mask(assembly)[dofs]
        x[rot] = 2.0 * np.tan(0.5 * x[rot])
        return x

    def update(self, assembly: Assembly, state: State, x: np.ndarray, dt: float) -> State:
        """The state at t + dt from the step's unknowns.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        x : numpy.ndarray, shape (n_dofs,)
            The unknowns (Δr, w), constrained dofs included (m, dimensionless).
        dt : float
            The step (s).

        Returns
        -------
        reissner.integrators.base.State
            The state at t + dt.
        """
        rot = self.rotation_mask(assembly)
        q = state.q + np.where(rot, cayley_angle(x), x)
        v = 2.0 * x / dt - state.v
        return State(state.t + dt, q, v)

    def step(
        self, assembly: Assembly, state: State, dt: float, newton: NewtonOptions
    ) -> tuple[State, StepInfo]:
        """Advance a state by one step, in the compiled loop where the model has a compiled form.

        Otherwise the step solves :meth:`residual`. If Newton from the predictor Δt v_n fails (either way),
        it starts again from the EC step's solution.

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
            What the step did (work and reaction work in J, reactions (n_dofs,) in N and N m).

        Raises
        ------
        NewtonFailure
            If the step cannot be solved from either start.
        """
        free = assembly.free
        failed = None
        try:  # the compiled step (None where the model or the element kernel has no compiled form)
            fast = self.compiled_step(assembly, state, dt, newton)
        except NewtonFailure as exc:
            fast, failed = None, exc.info
        if fast is not None:
            return fast
        fun = self.residual(assembly, state, dt)
        if failed is None:
            try:
                xf, info = newton_solve(
                    fun, dt * state.v[free], assembly.system, newton, assembly.length_scale
                )
            except NewtonFailure as exc:
                failed = exc.info
        if failed is not None:  # Newton from the explicit predictor failed (compiled or not)
            xf, info = self._restart_from_ec(assembly, state, dt, newton, fun, failed)
        x = fun.x_template.copy()
        x[free] = xf
        out, full, f_load = fun.last
        con = assembly.constrained
        reactions = np.zeros(assembly.n_dofs)
        reactions[con] = full[con]
        return self.update(assembly, state, x, dt), StepInfo(
            newton=info,
            work=float(f_load @ x),
            stress=out.stress,
            reactions=reactions,
            work_reactions=float(reactions @ x),
            hinge_forces=self.hinge_forces_vectorised(assembly, state, dt, xf),
        )

    def reactions_at(self, assembly: Assembly, state: State, dt: float, x: np.ndarray) -> np.ndarray:
        """The residual on the constrained dofs at a solution of :meth:`residual`: the reactions.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        dt : float
            The step (s).
        x : numpy.ndarray, shape (n_free,)
            The solution (Δr, w) on the free dofs.

        Returns
        -------
        numpy.ndarray, shape (n_dofs,)
            The reactions (N, N m) on the constrained dofs, zero elsewhere.
        """
        fun = self.residual(assembly, state, dt)
        fun(x, False)
        full = fun.last[1]
        con = assembly.constrained
        r = np.zeros(assembly.n_dofs)
        r[con] = full[con]
        return r

    def _restart_from_ec(self, assembly, state, dt, newton, fun, failed: NewtonInfo):
        """Second attempt from a better predictor: the EC step's solution, mapped to (Δr, 2 tan(Δθ/2)).

        Needed for violent states at large Δt (stiff modes far from resolved: 5 % position noise on B1 data
        at Δt = 0.1, ω_max Δt ≈ 30), where Newton from the explicit predictor wanders off (EC's Newton from
        the same predictor converges); from the EC solution EM converges in about 2 iterations. The
        returned :class:`NewtonInfo` counts the iterations of all three solves."""
        free = assembly.free
        log.debug("energy-momentum: Newton failed from the explicit predictor at t = %g; EC restart", state.t)
        ec_state, ec_info = EnergyConserving().step(assembly, state, dt, newton)
        x0 = self.unknowns(assembly, (ec_state.q - state.q)[free], free)
        xf, info = newton_solve(fun, x0, assembly.system, newton, assembly.length_scale)
        info.iterations += failed.iterations + ec_info.newton.iterations
        info.residuals = failed.residuals + ec_info.newton.residuals + info.residuals
        return xf, info
