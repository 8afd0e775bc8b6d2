"""The Newmark family: Newmark(β, γ), HHT-α and generalized-α (Chung & Hulbert 1993), docs/theory.md §5.

All three are one scheme with weights on step n (the Chung–Hulbert convention, as in Exudyn and BeamDyn;
OpenSees and PETSc put the weights on step n+1):

    q_{n+1} = q_n + Δt v_n + Δt² [(½ − β) a_n + β a_{n+1}]
    v_{n+1} = v_n + Δt [(1 − γ) a_n + γ a_{n+1}]
    M [(1 − α_m) a_{n+1} + α_m a_n] + (1 − α_f) f_int(q_{n+1}) + α_f f_int(q_n)
        = (1 − α_f) f_ext(t_{n+1}) + α_f f_ext(t_n)

Newmark is α_m = α_f = 0; HHT is α_m = 0, α_f = −α_H; generalized-α takes α_m, α_f, γ, β from ρ∞.
The load is the same weighted average as the internal force (equilibrium "at t_{n+1−α_f}" in the
force-averaged form); with it Newmark(¼, ½) and generalized-α(ρ∞ = 1) reproduce
:class:`~reissner.integrators.Trapezoidal` to solver tolerance.

Follower loads enter as the dead loads do, at the end points and in the same weighted average:
(1 − α_f) F(t_{n+1}, q_{n+1}) + α_f F(t_n, q_n) in the balance, ½(F(t_n, q_n) + F(t_{n+1}, q_{n+1}))·Δq in
the work (:meth:`NewmarkFamily.residual`).

The accelerations a_n [n_dofs] (m/s², rad/s²) are part of the state: ``State.extra["a"]``; so is the
compensation ``State.extra["q_lo"]`` of q of the compiled steps, which solve for the increment Δq (as the
mid-point family's, :mod:`reissner.integrators.midpoint`).
:meth:`NewmarkFamily.init` computes a_0 from ``M a_0 = f_ext(t_0) − f_int(q_0)`` on the free dofs (zero
on fixed dofs, the prescribed history's second derivative on prescribed ones), so the mass must be
nonsingular on the free dofs (every free rotation needs rotary inertia). Constrained dofs take their
prescribed values at t_{n+1}; their a and v follow from the same Newmark formulas, and the full residual
there is reported as the reactions, as in :class:`~reissner.integrators.TwoPointScheme`.

No member of the family has an energy identity for the nonlinear beam, and none is energy stable for stiff
nonlinear problems: the step reports no dissipation, so the energy balance residual of
:func:`reissner.simulate` (``E − E_0 − W + D``) is the scheme's energy error (numerical dissipation and
any spurious energy growth together). The work of a step is the trapezoidal quadrature
``½(f_ext(t_n) + f_ext(t_{n+1}))·Δq`` for every member (second order, and the same as
:class:`~reissner.integrators.Trapezoidal`'s), not the weighted load of the balance: with α_f = 0 that load is
f_ext(t_{n+1}), whose rectangle-rule work would put an O(Δt) error of the quadrature into the energy error.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reissner.assembly.assembler import Assembly
from reissner.assembly.compiled import (
    add_beams_u,
    add_follower,
    add_springs_u,
    begin_matrix,
    gather_free,
    internal_force_u,
    mass_times,
    residual_norms,
)
from reissner.integrators.base import Integrator, Parameter, State, StepInfo, check_parameter
from reissner.solvers.compiled_newton import (
    ABS_F,
    ABS_F2,
    AUX,
    AUX2,
    AUX3,
    AUX4,
    AUX5,
    DSTRAIN,
    DV,
    FINT,
    FN,
    FOL,
    FULL,
    FULL2,
    INERTIA,
    INERTIA2,
    STRESS,
    STRESS2,
    STRESS_N,
    Q,
)
from reissner.solvers.continuation import continuation_solve
from reissner.solvers.driver import (
    A1,
    AN,
    HINGE_ENTRIES,
    Q1,
    QLO,
    QLO1,
    QN,
    REACT,
    V1,
    VN,
    drive,
    hinge_pass,
    two_sum,
)
from reissner.solvers.newton import ROUND, NewtonFailure, NewtonInfo, NewtonOptions, newton_solve

__all__ = ["NewmarkFamily", "Newmark", "HHT", "GeneralizedAlpha"]


# ------------------------------------------------------------------------------------ compiled kernels
# The step of NewmarkFamily on the compiled model (reissner.solvers.driver). Unknown the increment Δq on the
# free dofs (row DQ), the configuration q_n + q_lo compensated as in the mid-point family
# (reissner.integrators.midpoint), the forces from the displacements U = (q_n − q0) + q_lo and Δq.
# par = (β, γ, α_m, α_f); loads
# at t_n and t_{n+1}. Work vectors: AUX the base Δt v_n + (½ − β)Δt² a_n (of Δq), FN f_int(q_n), INERTIA2
# M a_n, FULL2 the weighted load (1 − α_f) f_ext(t_{n+1}) + α_f f_ext(t_n), DV a_{n+1}, INERTIA M a_{n+1},
# FINT f_int(q_{n+1}); AUX2 the follower loads F(t_n, q_n), AUX3 F(t_{n+1}, q_{n+1}), FOL the applied load
# FULL2 + (1 − α_f) AUX3 (FULL2 holds α_f AUX2), Q q_n + Δq rounded (the follower loads' configuration);
# c[6] the force scale of the step-n terms.
U, DQ = AUX4, AUX5


@njit(cache=True, error_model="numpy", inline="always")
def predict_newmark(m, w, s, c):  # pragma: no cover
    """Constant-velocity predictor Δq = Δt v_n and the step-n terms (ABS_F2 the absolute sums of
    f_int(q_n)'s terms). Not the constant-acceleration Δt v_n + ½Δt² a_n: a_n carries the unresolved stiff
    modes at full amplitude (this family's high-frequency accelerations are not damped to zero), so that on
    P1 at 10 000 elements it started with a residual of 2e7 N against 1.7e3 N and took 3.47 iterations per
    step against 2.03 (1 000 elements: 2.87 against 2.01)."""
    dt = c[0]
    b, am, af = s.par[0], s.par[2], s.par[3]
    qn, vn, an, qlo = s.state[QN], s.state[VN], s.state[AN], s.state[QLO]
    u, dq, base, fext, fn, man = w.v[U], w.v[DQ], w.v[AUX], w.v[FULL2], w.v[FN], w.v[INERTIA2]
    fol_n = w.v[AUX2]
    for g in range(qn.shape[0]):
        u[g] = (qn[g] - m.q0[g]) + qlo[g]
        dq[g] = dt * vn[g]
        base[g] = dt * vn[g] + (0.5 - b) * dt * dt * an[g]
        fol_n[g] = 0.0
    no = qn.shape[0] < 0  # a runtime False (no tangent of the step-n follower loads)
    add_follower(m, w.ab, 0, m.band_of, m.band_of, qn, qn, 0.0, False, 1.0, 0.0, s.fol[0], fol_n, no)
    for g in range(qn.shape[0]):
        fext[g] = (1.0 - af) * s.loads[1, g] + af * (s.loads[0, g] + fol_n[g])
    for j in range(m.constrained.shape[0]):
        g = m.constrained[j]
        dq[g] = (s.cvals[1, j] - qn[g]) - qlo[g]
    for i in range(m.free.shape[0]):
        g = m.free[i]
        w.x[m.band_of[g]] = dq[g]
    internal_force_u(m, w, qn, qlo, u, fn, w.v[ABS_F2], w.el[STRESS_N])
    mass_times(m, an, man)
    sc = 0.0
    for i in range(m.free.shape[0]):
        g = m.free[i]
        sc = max(sc, abs(am * man[g]), abs(af * fn[g]), abs(fext[g]))
    c[6] = sc


@njit(cache=True, error_model="numpy", inline="always")
def evaluate_newmark(m, w, s, c, need):  # pragma: no cover
    """R = (1 − α_m) M a + α_m M a_n + (1 − α_f) f_int(q) + α_f f_int(q_n) − f_ext, a = (Δq − base)/(βΔt²),
    q = q_n + Δq, f_ext = FULL2 + (1 − α_f) F(t_{n+1}, q); tangent (1 − α_m)/(βΔt²) M + (1 − α_f)
    (K(q) − ∂F/∂q)."""
    dt = c[0]
    b, am, af = s.par[0], s.par[2], s.par[3]
    q, dq, base, a, fint, inertia = w.v[Q], w.v[DQ], w.v[AUX], w.v[DV], w.v[FINT], w.v[INERTIA]
    full, fext, fn, man = w.v[FULL], w.v[FULL2], w.v[FN], w.v[INERTIA2]
    qn = s.state[QN]
    fabs, fabs_n, an = w.v[ABS_F], w.v[ABS_F2], s.state[AN]
    gather_free(m, w.x, dq)
    ca = 1.0 / (b * dt * dt)
    pmass, mabs = m.pmass, m.mabs  # read once (solvers.kernel_args)
    for g in range(q.shape[0]):
        q[g] = qn[g] + dq[g]
        a[g] = (dq[g] - base[g]) * ca
        fint[g] = 0.0
        inertia[g] = pmass[g] * a[g]
        fabs[g] = 0.0
    mc = (1.0 - am) * ca
    if need:
        begin_matrix(m, w.ab, mc)
    kf = 1.0 - af
    on = need or not need  # a runtime True: a literal would compile add_beams_u once more
    add_beams_u(
        m, w, w.v[U], dq, 1.0, 0.0, 0.0, 1.0, kf, mc, a, fint, inertia, fabs, w.el[STRESS],
        w.el[DSTRAIN], need, on,
    )  # fmt: skip
    add_springs_u(m, w.ab, qn, s.state[QLO], dq, 1.0, kf, fint, fabs, need)
    fol1, applied = w.v[AUX3], w.v[FOL]
    for g in range(q.shape[0]):
        fol1[g] = 0.0
    bo = m.band_of
    add_follower(m, w.ab, 2 * m.band[0], bo, bo, q, q, 1.0, False, 1.0, kf, s.fol[1], fol1, need)
    for g in range(q.shape[0]):
        applied[g] = fext[g] + kf * fol1[g]
        full[g] = (1.0 - am) * inertia[g] + am * man[g] + kf * fint[g] + af * fn[g] - applied[g]
        # the inertia's terms: a from Δq and the base (the mass rows), M a_n from a_n
        mi = mabs[g] * (abs(1.0 - am) * ca * (abs(dq[g]) + abs(base[g])) + abs(am * an[g]))
        fabs[g] = mi + abs(kf) * fabs[g] + abs(af) * fabs_n[g] + abs(applied[g])
    no = not on
    res, sc = residual_norms(
        m, full, w.rhs, inertia, 1.0 - am, fint, kf, applied, 1.0, fint, kf, fabs, dq, no, c
    )
    return res, max(sc, c[6])


@njit(cache=True, error_model="numpy", inline="always")
def finish_newmark(m, w, s, c):  # pragma: no cover
    """v_{n+1} = v_n + Δt[(1 − γ) a_n + γ a_{n+1}]; the end-point reactions R_k = M a_k + f_int(q_k) −
    f_ext(t_k) (follower loads at q_k included) on the constrained dofs and their trapezoidal work; the
    work ½(f_ext(t_n) + f_ext(t_{n+1}))·Δq; the resultants (1 − α_f) N(q_{n+1}) + α_f N(q_n)."""
    dt, gam, af = c[0], s.par[1], s.par[3]
    st = s.state
    qn, vn, an, q1, v1, a1, react = st[QN], st[VN], st[AN], st[Q1], st[V1], st[A1], st[REACT]
    qlo, qlo1 = st[QLO], st[QLO1]
    dq, a, fint, inertia, fn, man = w.v[DQ], w.v[DV], w.v[FINT], w.v[INERTIA], w.v[FN], w.v[INERTIA2]
    fol_n, fol1 = w.v[AUX2], w.v[AUX3]
    work = 0.0
    for g in range(qn.shape[0]):
        q1[g], qlo1[g] = two_sum(qn[g], dq[g] + qlo[g])  # q + q_lo compensated (midpoint.finish_two_point)
        a1[g] = a[g]
        v1[g] = vn[g] + dt * ((1.0 - gam) * an[g] + gam * a[g])
        react[g] = 0.0
        work += 0.5 * (s.loads[0, g] + fol_n[g] + s.loads[1, g] + fol1[g]) * dq[g]
    work_r = 0.0
    for j in range(m.constrained.shape[0]):
        g = m.constrained[j]
        q1[g] = s.cvals[1, j]
        qlo1[g] = 0.0
        r_new = inertia[g] + fint[g] - s.loads[1, g] - fol1[g]
        r_old = man[g] + fn[g] - s.loads[0, g] - fol_n[g]
        react[g] = r_new
        work_r += 0.5 * (r_old + r_new) * dq[g]
    stress, stress_n, out = w.el[STRESS], w.el[STRESS_N], w.el[STRESS2]
    for e in range(stress.shape[0]):
        for k in range(3):
            out[e, k] = (1.0 - af) * stress[e, k] + af * stress_n[e, k]
    s.acc[0] = work
    s.acc[1] = work_r
    s.acc[2] = 0.0
    s.acc[3] = 0.0


@njit(cache=True, error_model="numpy")
def chunk_newmark(m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec):  # pragma: no cover
    return drive(
        predict_newmark, evaluate_newmark, finish_newmark,
        m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def hinges_newmark(m, w, s, c, hs, factors, cvtab, ipar, inputs, out):  # pragma: no cover
    hinge_pass(
        predict_newmark, evaluate_newmark, finish_newmark, m, w, s, c, hs, factors, cvtab, ipar, inputs, out
    )


HINGE_ENTRIES[chunk_newmark] = hinges_newmark


def _newmark_rho_inf(beta: float, gamma: float) -> float:
    """Limit Ω → ∞ of the spectral radius of Newmark(β, γ): the larger root modulus of
    ``λ² − (2 − (γ + ½)/β) λ + (1 − (γ − ½)/β)``."""
    roots = np.roots([1.0, -(2.0 - (gamma + 0.5) / beta), 1.0 - (gamma - 0.5) / beta])
    return float(np.abs(roots).max())


class NewmarkFamily(Integrator):
    """Newmark-type scheme with weights α_m, α_f on step n (module docstring); the common machinery of
    :class:`Newmark`, :class:`HHT` and :class:`GeneralizedAlpha`.

    beta > 0 and gamma (dimensionless) are the Newmark parameters; alpha_m < 1 and alpha_f < 1 the weights
    of step n in the inertia and force terms. Unknown of the Newton iteration: q_{n+1} on the free dofs,
    with the tangent ``(1 − α_m)/(β Δt²) M + (1 − α_f) K_T(q_{n+1})`` (K_T the static tangent).
    """

    PARAMETERS = (
        Parameter("alpha_m", 0.0, upper=1.0, upper_open=True, doc="weight α_m of a_n in the inertia term"),
        Parameter("alpha_f", 0.0, upper=1.0, upper_open=True, doc="weight α_f of step n in the force terms"),
        Parameter("beta", None, 0.0, lower_open=True, doc="Newmark β"),
        Parameter("gamma", None, doc="Newmark γ"),
    )

    def __init__(self, beta: float, gamma: float, alpha_m: float = 0.0, alpha_f: float = 0.0):
        alpha_m_p, alpha_f_p, beta_p, gamma_p = NewmarkFamily.PARAMETERS
        self.beta = check_parameter(beta_p, beta)
        self.gamma = check_parameter(gamma_p, gamma)
        self.alpha_m = check_parameter(alpha_m_p, alpha_m)
        self.alpha_f = check_parameter(alpha_f_p, alpha_f)

    kernel = chunk_newmark
    load_fractions = (0.0, 1.0)

    def kernel_parameters(self) -> tuple:
        return (self.beta, self.gamma, self.alpha_m, self.alpha_f)

    # ------------------------------------------------------------------------------------------ state
    def init(self, assembly: Assembly, state: State) -> State:
        """Add the initial acceleration ``extra["a"]`` [n_dofs] from ``M a_0 = f_ext(t_0) − f_int(q_0)``
        (follower loads at q_0 included) on the free dofs, unless the state already carries one (a restart,
        or a chosen a_0); and the compensation ``extra["q_lo"]`` (zeros) unless it carries one."""
        if "q_lo" not in state.extra:  # the compensation of q the compiled steps carry
            state = State(state.t, state.q, state.v, {**state.extra, "q_lo": np.zeros_like(state.q)})
        if "a" in state.extra:
            return state
        free = assembly.free
        mass_diag = assembly.mass.diagonal()[free]
        massless = free[mass_diag <= 0.0]
        if massless.size:
            raise ValueError(
                f"{type(self).__name__} needs a nonsingular mass matrix on the free dofs, but free dofs "
                f"{massless.tolist()} (3·node + k) have no mass; give the members rhoA, rhoI > 0, add point "
                "masses or rotary inertias there, or use a mid-point scheme (energy-conserving, "
                "energy-decaying), which does not need accelerations"
            )
        a = np.zeros(assembly.n_dofs)
        c = assembly.constrained
        if assembly.prescribed.size:  # the prescribed histories' second derivative (central difference)
            h = 1e-4 * max(1.0, abs(state.t))
            qc = [assembly.constrained_values(state.t + k * h) for k in (-1, 0, 1)]
            a[c] = (qc[0] - 2.0 * qc[1] + qc[2]) / (h * h)
        f_int, _ = assembly.internal(state.q, tangent=False)
        f_ext = assembly.external_force(state.t, +1)
        if getattr(assembly, "has_follower_loads", False):
            f_ext = f_ext + assembly.follower_force(state.t, state.q, +1)[0]
        rhs = (f_ext - f_int - assembly.mass @ a)[free]
        storage = assembly.system.assemble(assembly.element_mass, assembly.point_mass[free])
        a[free] = assembly.system.solve(storage, rhs)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{type(self).__name__}: initial acceleration is not finite (singular mass?)")
        return State(state.t, state.q, state.v, {**state.extra, "a": a})

    def _require_acceleration(self, state: State) -> None:
        if "a" not in state.extra:
            raise ValueError(
                f"{type(self).__name__}.step needs the acceleration State.extra['a']; "
                "start from integrator.init(assembly, state)"
            )

    def at_jump(self, assembly: Assembly, state: State) -> State:
        """At a load jump ΔF = f_ext(t+) − f_ext(t−) the equilibrium acceleration jumps by M⁻¹ΔF (free
        dofs): without it a_n would carry the load of the step before into the next one, and a pulse would
        deliver the impulse ±(1 − γ)Δt ΔF wrong (0.4 N s of 20 on the flying beam at Δt = 0.1)."""
        jump = assembly.external_force(state.t, +1) - assembly.external_force(state.t, -1)
        if getattr(assembly, "has_follower_loads", False):  # at q_n: the configuration does not jump
            jump = jump + (
                assembly.follower_force(state.t, state.q, +1)[0]
                - assembly.follower_force(state.t, state.q, -1)[0]
            )
        free = assembly.free
        if not np.any(jump[free]):
            return state
        storage = assembly.system.assemble(assembly.element_mass, assembly.point_mass[free])
        a = np.array(state.extra["a"], dtype=float)
        a[free] += assembly.system.solve(storage, jump[free])
        return State(state.t, state.q, state.v, {**state.extra, "a": a})

    # ------------------------------------------------------------------------------------------- step
    def residual(self, assembly: Assembly, state: State, dt: float):
        """The step's residual on the free dofs as ``fun(x, need_matrix) -> (R, matrix storage, F)`` with
        x = q_{n+1}[free] (the interface of :meth:`TwoPointScheme.residual`). ``fun.last`` holds (a_{n+1}
        [n_dofs], element output at q_{n+1}, full residual [n_dofs], f_int(q_{n+1}), the follower loads
        F(t_{n+1}, q_{n+1}) [n_dofs]) of the latest evaluation; ``fun.fext`` the step-n and dead part of the
        balance load (the follower loads at q_{n+1} are added per evaluation), ``fun.q_template``
        q_{n+1} with the constrained dofs set; ``fun.round_off`` the round-off of R
        (:func:`~reissner.solvers.newton.round_off`)."""
        self._require_acceleration(state)
        qn, vn, an = state.q, state.v, state.extra["a"]
        free = assembly.free
        b, am, af = self.beta, self.alpha_m, self.alpha_f
        fn, out_n = assembly.internal(qn, tangent=False)
        # the end points' loads from inside the step (TimeFunction.limit)
        f0, f1 = assembly.external_force(state.t, +1), assembly.external_force(state.t + dt, -1)
        follower = getattr(assembly, "has_follower_loads", False)
        if follower:  # the step-n end's follower loads, at q_n (those at q_{n+1} are added in fun)
            f0 = f0 + assembly.follower_force(state.t, qn, +1)[0]
        fext = (1.0 - af) * f1 + af * f0
        base = qn + dt * vn + (0.5 - b) * dt * dt * an  # q_{n+1} = base + β Δt² a_{n+1}
        ca = 1.0 / (b * dt * dt)
        inertia_n = am * (assembly.mass @ an)
        mass_coeff = (1.0 - am) * ca
        # Force scale: the largest of the terms that make up R (the inertia terms may cancel each other).
        scale_n = max(
            float(np.abs(inertia_n[free]).max()),
            float(np.abs(af * fn[free]).max()),
            float(np.abs(fext[free]).max()),
        )
        q_template = qn.copy()
        q_template[assembly.constrained] = assembly.constrained_values(state.t + dt)

        def fun(x, need_matrix):
            q = q_template.copy()
            q[free] = x
            a = (q - base) * ca
            inertia_a = (1.0 - am) * (assembly.mass @ a)
            f, out = assembly.internal(q, need_matrix)
            F1, dF, f_load = no_follower, None, fext
            if follower:
                F1, dF = assembly.follower_force(state.t + dt, q, -1)
                f_load = fext + (1.0 - af) * F1
            full = inertia_a + inertia_n + (1.0 - af) * f + af * fn - f_load
            fun.last = (a, out, full, f, F1)
            # the round-off of R from the sums made: a from the positions q and base (the unknown is q_{n+1})
            absum = (
                abs(1.0 - am) * ca * (assembly.mass_abs @ (np.abs(q) + np.abs(base)))
                + abs_n
                + abs(1.0 - af) * assembly.absolute_force(out, q)
                + np.abs(f_load)
            )[free]
            fun.round_off = (ROUND * float(absum.max(initial=0.0)), 0.0, 0.0)
            scale = max(
                float(np.abs(inertia_a[free]).max()),
                float(np.abs((1.0 - af) * f[free]).max()),
                scale_n,
                float(np.abs(f_load[free]).max()),
            )
            A = None
            if need_matrix:
                A = assembly.system.assemble((1.0 - af) * out.tangent)
                A += mass_coeff * assembly.mass_storage
                if follower:
                    assembly.add_follower_tangent(A, dF, 1.0 - af)
            return full[free], A, scale

        no_follower = np.zeros(assembly.n_dofs)
        abs_n = np.abs(inertia_n) + abs(af) * assembly.absolute_force(out_n, qn)

        fun.fext = fext
        # f_int(q_n), f_ext(t_n) (follower loads at q_n included), the dead f_ext(t_{n+1}): the end-point
        # reactions and the work
        fun.ends = (fn, f0, f1)
        fun.q_template = q_template
        fun.out_n = out_n
        return fun

    def step(
        self, assembly: Assembly, state: State, dt: float, newton: NewtonOptions
    ) -> tuple[State, StepInfo]:
        self._require_acceleration(state)
        fast = self.compiled_step_or_none(assembly, state, dt, newton)
        if fast is not None:
            return fast
        fun = self.residual(assembly, state, dt)
        qn, vn = state.q, state.v
        free = assembly.free

        def predictor(h):  # constant velocity, as the compiled predict_newmark (its docstring says why)
            return (qn + h * vn)[free]

        try:
            x, info = newton_solve(fun, predictor(dt), assembly.system, newton, assembly.length_scale)
        except NewtonFailure:
            if not newton.continuation:
                raise
            x, info = continuation_solve(
                lambda h: self.residual(assembly, state, h),
                qn[free],
                predictor,
                dt,
                assembly.system,
                newton,
                assembly.length_scale,
            )
        return self.finish(assembly, state, dt, fun, x, info)

    def finish(
        self, assembly: Assembly, state: State, dt: float, fun, x: np.ndarray, info: NewtonInfo
    ) -> tuple[State, StepInfo]:
        """New state and :class:`StepInfo` from a solution x = q_{n+1}[free] of ``fun =
        self.residual(assembly, state, dt)`` (found by :meth:`step`'s Newton or by any other solver)."""
        fun(x, False)
        q = fun.q_template.copy()
        q[assembly.free] = x
        a, out, full, f, F1 = fun.last
        qn, vn, an = state.q, state.v, state.extra["a"]
        v = vn + dt * ((1.0 - self.gamma) * an + self.gamma * a)
        # Reactions at the end points, R_k = M a_k + f_int(q_k) − f_ext(t_k) on the constrained dofs, and
        # their work by the trapezoidal rule ½(R_n + R_{n+1})·Δq, as for the loads: second order, so that the
        # balance residual measures the scheme's energy error (the weighted residual at t_{n+1−α_f} that
        # the step solves for is no end-point force, and R_{n+1}·Δq alone is first order).
        c = assembly.constrained
        fn, f0, f1 = fun.ends
        f1 = f1 + F1  # the load at t_{n+1}, follower loads at q_{n+1} included
        reactions = np.zeros_like(q)
        work_r = 0.0
        if c.size:
            r_new = (assembly.mass @ a)[c] + f[c] - f1[c]
            r_old = (assembly.mass @ an)[c] + fn[c] - f0[c]
            reactions[c] = r_new
            work_r = float(0.5 * (r_old + r_new) @ (q - qn)[c])
        af = self.alpha_f
        step_info = StepInfo(
            hinge_forces=self.hinge_forces_vectorised(assembly, state, dt, x),
            newton=info,
            work=float(0.5 * (f0 + f1) @ (q - qn)),
            stress=(1.0 - af) * out.stress + af * fun.out_n.stress,
            reactions=reactions,
            work_reactions=work_r,
        )
        extra = {**state.extra, "a": a}
        if "q_lo" in extra:  # the vectorised step solves for q_{n+1}: no compensation
            extra["q_lo"] = np.zeros_like(q)
        return State(state.t + dt, q, v, extra), step_info

    def reactions_at(self, assembly: Assembly, state: State, dt: float, x: np.ndarray) -> np.ndarray:
        """The end-point reactions R_{n+1} = M a_{n+1} + f_int(q_{n+1}) − f_ext(t_{n+1}) [n_dofs] on the
        constrained dofs at the solution x = q_{n+1}[free] of :meth:`residual` (as :meth:`finish`)."""
        fun = self.residual(assembly, state, dt)
        fun(x, False)
        a, _, _, f, F1 = fun.last
        c = assembly.constrained
        r = np.zeros(assembly.n_dofs)
        r[c] = (assembly.mass @ a)[c] + f[c] - (fun.ends[2] + F1)[c]
        return r


class Newmark(NewmarkFamily):
    """Newmark's method with parameters β > 0, γ (dimensionless); equilibrium at t_{n+1}.

    Unconditionally stable for the linear oscillator when 2β ≥ γ ≥ ½; second order only for γ = ½ (the
    default β = ¼, γ = ½ is the trapezoidal rule, ρ∞ = 1). ``rho_inf`` is the closed-form high-frequency
    spectral radius. No energy identity: the reported balance residual is the energy error.

    Parameters
    ----------
    beta : float, default 0.25
        Newmark β (dimensionless), > 0.
    gamma : float, default 0.5
        Newmark γ (dimensionless), >= 0.

    Raises
    ------
    ValueError
        If ``beta`` is not a finite number > 0 or ``gamma`` not a finite number >= 0.
    """

    name = "newmark"
    kernel = chunk_newmark
    load_fractions = (0.0, 1.0)
    PARAMETERS = (
        Parameter("beta", 0.25, 0.0, lower_open=True, doc="Newmark β (¼ with γ = ½: the trapezoidal rule)"),
        Parameter("gamma", 0.5, 0.0, doc="Newmark γ (second order only for γ = ½)"),
    )

    def __init__(self, beta: float = 0.25, gamma: float = 0.5):
        beta_p, gamma_p = Newmark.PARAMETERS
        super().__init__(beta=check_parameter(beta_p, beta), gamma=check_parameter(gamma_p, gamma))

    @property
    def rho_inf(self) -> float:
        """Closed-form limit Ω → ∞ of the spectral radius."""
        return _newmark_rho_inf(self.beta, self.gamma)


class HHT(NewmarkFamily):
    """Hilber–Hughes–Taylor α-method, with γ = ½ − α, β = (1 − α)²/4, α ∈ [−⅓, 0].

    ``M a_{n+1} + (1 + α) f_int(q_{n+1}) − α f_int(q_n) = (1 + α) f_ext(t_{n+1}) − α f_ext(t_n)``.
    Second order; α = 0 is the trapezoidal rule. No energy identity: the reported balance residual is the
    energy error.

    Parameters
    ----------
    hht_alpha : float, optional
        HHT α_H (dimensionless), in [−1/3, 0]; named apart from the α of the energy-decaying schemes.
        Default −0.05 when neither it nor ``rho_inf`` is given.
    rho_inf : float, optional
        The high-frequency spectral radius ρ∞ = (1 + α_H)/(1 − α_H) (dimensionless), in [0.5, 1], instead of
        ``hht_alpha``.

    Raises
    ------
    ValueError
        If both ``hht_alpha`` and ``rho_inf`` are given, or either is out of its range.
    """

    name = "hht"
    kernel = chunk_newmark
    load_fractions = (0.0, 1.0)
    PARAMETERS = (
        Parameter(
            "hht_alpha", -0.05, -1.0 / 3.0, 0.0, doc="HHT α_H: γ = ½ − α_H, β = (1 − α_H)²/4, α_f = −α_H"
        ),
    )
    RHO_INF = Parameter(
        "rho_inf", None, 0.5, 1.0, doc="high-frequency spectral radius ρ∞ = (1 + α_H)/(1 − α_H)"
    )

    def __init__(self, hht_alpha: float | None = None, rho_inf: float | None = None):
        (alpha_p,) = HHT.PARAMETERS
        if hht_alpha is not None and rho_inf is not None:
            raise ValueError("give either hht_alpha or rho_inf for HHT, not both")
        if rho_inf is not None:
            rho_inf = check_parameter(HHT.RHO_INF, rho_inf)
            hht_alpha = max((rho_inf - 1.0) / (rho_inf + 1.0), alpha_p.lower)  # round-off at ρ∞ = ½
        elif hht_alpha is None:
            hht_alpha = alpha_p.default
        alpha = self.hht_alpha = check_parameter(alpha_p, hht_alpha)
        super().__init__(beta=0.25 * (1.0 - alpha) ** 2, gamma=0.5 - alpha, alpha_m=0.0, alpha_f=-alpha)

    @classmethod
    def from_rho_inf(cls, rho_inf: float) -> HHT:
        """The scheme with α_H = (ρ∞ − 1)/(ρ∞ + 1).

        Parameters
        ----------
        rho_inf : float
            The high-frequency spectral radius ρ∞ (dimensionless), in [0.5, 1].

        Returns
        -------
        HHT
            The scheme whose :attr:`rho_inf` is ``rho_inf``.

        Raises
        ------
        ValueError
            If ``rho_inf`` is not a finite number in [0.5, 1].
        """
        return cls(rho_inf=rho_inf)

    @property
    def rho_inf(self) -> float:
        """Closed-form high-frequency spectral radius (1 + α_H)/(1 − α_H)."""
        return (1.0 + self.hht_alpha) / (1.0 - self.hht_alpha)


class GeneralizedAlpha(NewmarkFamily):
    """Generalized-α of Chung & Hulbert (1993) with weights on step n (docs/theory.md §5).

    ``α_m = (2ρ∞ − 1)/(ρ∞ + 1)``, ``α_f = ρ∞/(ρ∞ + 1)``, ``γ = ½ − α_m + α_f``, ``β = ¼(1 − α_m + α_f)²``.
    At Ω → ∞ all three eigenvalues of the amplification matrix tend to −ρ∞. Second order for every ρ∞;
    ρ∞ = 1 is the trapezoidal rule. No energy identity: the reported balance residual is the energy error.

    Parameters
    ----------
    rho_inf : float, default 0.8
        The high-frequency spectral radius ρ∞ (dimensionless), in [0, 1].

    Raises
    ------
    ValueError
        If ``rho_inf`` is not a finite number in [0, 1].
    """

    name = "generalized-alpha"
    kernel = chunk_newmark
    load_fractions = (0.0, 1.0)
    PARAMETERS = (
        Parameter("rho_inf", 0.8, 0.0, 1.0, doc="high-frequency spectral radius ρ∞ (α_m, α_f, γ, β from it)"),
    )

    def __init__(self, rho_inf: float = 0.8):
        rho_inf = self.rho_inf = check_parameter(GeneralizedAlpha.PARAMETERS[0], rho_inf)
        am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
        af = rho_inf / (rho_inf + 1.0)
        super().__init__(beta=0.25 * (1.0 - am + af) ** 2, gamma=0.5 - am + af, alpha_m=am, alpha_f=af)
