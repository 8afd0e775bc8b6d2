"""Second-order energy-decaying scheme (ED2, docs/theory.md §4b): two coupled half-steps per step."""

from __future__ import annotations

import numpy as np
from numba import njit

from reissner.assembly.assembler import Assembly
from reissner.assembly.compiled import (
    ENERGY_ROUND,
    ROUND,
    add_follower,
    compiled_reason,
    force_terms,
    mass_times,
    rounded_sizes,
)
from reissner.elements.energy_decaying2_numba import ed2_dissipation, ed2_element_kernel
from reissner.elements.spring import ed2_spring_force, spring_dissipation
from reissner.elements.spring_numba import add_springs_ed2, ed2_spring_dissipation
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
    DV2,
    FINT,
    FINT2,
    FN,
    FOL,
    FOL2,
    FULL,
    FULL2,
    INERTIA,
    INERTIA2,
    Q2,
    STRESS,
    STRESS2,
    STRESS_N,
    Q,
)
from reissner.solvers.driver import (
    A1,
    HINGE_ENTRIES,
    Q1,
    QN,
    REACT,
    V1,
    VN,
    CompiledScheme,
    drive,
    hinge_pass,
)
from reissner.solvers.linear import LinearSystem
from reissner.solvers.newton import NewtonOptions, newton_solve

__all__ = ["EnergyDecaying2"]


# ------------------------------------------------------------------------------------ compiled kernels
# The step of EnergyDecaying2 on the compiled model (reissner.solvers.driver): unknowns (q_a, q_b) on the
# free dofs, x-rows s.rows[0] (q_a) and s.rows[1] (q_b) of the stage system (EnergyDecaying2.stage_system);
# residual rows R_a at q_a's row, R_b at q_b's. par = (α, β); loads at t_n + Δt/4, t_n + 3Δt/4 (s.loads
# rows 0, 1); constrained q_a, q_b at s.cvals rows 0, 1. Work vectors: Q, Q2 q_a, q_b; DV, DV2 v_a, v_b;
# AUX, AUX2 v_a − v_n, v_b − v_a; INERTIA, INERTIA2 M(v_a − v_n)/h_s, M(v_b − v_a)/h_s; FINT, FINT2 the
# stage forces F_a, F_b; FULL, FULL2 the stage residuals R_a, R_b (all dofs); AUX3, AUX4 ε and M ε (finish).
# Element arrays: STRESS, STRESS_N the stage resultants σ_a, σ_b, DSTRAIN δS, STRESS2 ½(σ_a + σ_b). Scratch:
# r6[0:3] the element's (q_n, q_a, q_b), r6[3:5] its (f_a, f_b), Kb the 12×12 block.
# c[6] the load scale max(|f₁|, |f₂|) over the free dofs. FOL, FOL2 the applied stage loads (f₁, f₂ plus the
# follower loads, _follower_ed2).


@njit(cache=True, error_model="numpy", inline="always")
def _stage_mass(beta, hs):  # pragma: no cover
    """The stage mass coefficients (EnergyDecaying2._stage_coefficients): ∂(R_a, R_b)/∂(q_a, q_b) per unit
    mass (1/s²), row-major (aa, ab, ba, bb)."""
    d = (0.25 + 2.0 * beta) * hs * hs
    return 0.5 / d, beta / d, -1.5 / d, (0.5 + beta) / d


@njit(cache=True, error_model="numpy", inline="always")
def _follower_ed2(m, w, s, need):  # pragma: no cover
    """The applied stage loads FOL = f₁ + F(t_n + Δt/4, ½(q_n + q_a)), FOL2 = f₂ + F(t_n + 3Δt/4,
    ½(q_a + q_b)) (each half-step's follower loads at its mid configuration, as EC's) and, if need, their
    tangent: −½ ∂F/∂θ into (R_a, q_a), (R_b, q_a) and (R_b, q_b)."""
    la, lb, qn, qa, qb = w.v[FOL], w.v[FOL2], s.state[QN], w.v[Q], w.v[Q2]
    for g in range(qn.shape[0]):
        la[g] = s.loads[0, g]
        lb[g] = s.loads[1, g]
    kv, ra, rb = 2 * w.kl[0], s.rows[0], s.rows[1]
    add_follower(m, w.ab, kv, ra, ra, qn, qa, 0.5, False, 1.0, 0.5, s.fol[0], la, need)
    add_follower(m, w.ab, kv, rb, rb, qa, qb, 0.5, False, 1.0, 0.5, s.fol[1], lb, need)
    add_follower(m, w.ab, kv, rb, ra, qa, qb, 0.5, False, 0.0, 0.5, s.fol[1], lb, need)  # tangent only


@njit(cache=True, error_model="numpy", inline="always")
def predict_ed2(m, w, s, c):  # pragma: no cover
    """Constant-velocity predictor q_a = q_n + h_s v_n, q_b = q_n + Δt v_n (constrained dofs at their
    values at t_n + Δt/2 and t_n + Δt); the load scale c[6]."""
    dt = c[0]
    hs = 0.5 * dt
    qn, vn = s.state[QN], s.state[VN]
    qa, qb = w.v[Q], w.v[Q2]
    row_a, row_b = s.rows[0], s.rows[1]
    for g in range(qn.shape[0]):
        qa[g] = qn[g] + hs * vn[g]
        qb[g] = qn[g] + dt * vn[g]
    for j in range(m.constrained.shape[0]):
        g = m.constrained[j]
        qa[g] = s.cvals[0, j]
        qb[g] = s.cvals[1, j]
    sc = 0.0
    for i in range(m.free.shape[0]):
        g = m.free[i]
        w.x[row_a[g]] = qa[g]
        w.x[row_b[g]] = qb[g]
        sc = max(sc, abs(s.loads[0, g]), abs(s.loads[1, g]))
    c[6] = sc


@njit(cache=True, error_model="numpy", inline="always")
def evaluate_ed2(m, w, s, c, need):  # pragma: no cover
    """R_a = M(v_a − v_n)/h_s + F_a − f₁, R_b = M(v_b − v_a)/h_s + F_b − f₂ with the stage velocities in
    closed form (EnergyDecaying2.velocities) and the stage forces of
    :func:`~reissner.elements.energy_decaying2_numba.ed2_element_kernel`; tangent its 12×12 block plus the
    stage mass coefficients times the consistent element mass and, on each free dof's (a, b) pair, the
    point mass; the springs' stage forces and tangent
    (:func:`~reissner.elements.spring_numba.add_springs_ed2`); the floor (the stages' sums of the absolute
    values of their terms: the forces' in rows ABS_F, ABS_F2, the inertia's from the positions the stage
    velocities are formed from, and the mass rows) and the energy test
    R_a·(q_a − q_n) + R_b·(q_b − q_a) (the step's energy error) into c."""
    dt, alpha, beta = c[0], s.par[0], s.par[1]
    hs = 0.5 * dt
    st = s.state
    qn, vn = st[QN], st[VN]
    v = w.v
    qa, qb, va, vb, da, db = v[Q], v[Q2], v[DV], v[DV2], v[AUX], v[AUX2]
    fa_, fb_, ina, inb, full_a, full_b = v[FINT], v[FINT2], v[INERTIA], v[INERTIA2], v[FULL], v[FULL2]
    rows = s.rows
    row_a, row_b = rows[0], rows[1]
    pmass, edofs, emass, free, props, mblk = m.pmass, m.edofs, m.emass, m.free, m.props, m.mblk
    mabs = m.mabs
    afa, afb = v[ABS_F], v[ABS_F2]
    x, rhs = w.x, w.rhs  # fields read once (solvers.kernel_args)
    for i in range(free.shape[0]):
        g = free[i]
        qa[g] = x[row_a[g]]
        qb[g] = x[row_b[g]]
    det = 0.25 + 2.0 * beta
    for g in range(qn.shape[0]):
        r1 = (qa[g] - qn[g]) / hs - 0.5 * vn[g] + beta * vn[g]
        r2 = (qb[g] - qa[g]) / hs - beta * vn[g]
        va[g] = ((0.5 + beta) * r1 + beta * r2) / det
        vb[g] = ((0.5 + 2.0 * beta) * r2 - (0.5 - 2.0 * beta) * r1) / det
        da[g] = va[g] - vn[g]
        db[g] = vb[g] - va[g]
        ina[g] = pmass[g] * da[g]
        inb[g] = pmass[g] * db[g]
        fa_[g] = 0.0
        fb_[g] = 0.0
        afa[g] = 0.0
        afb[g] = 0.0
    caa, cab, cba, cbb = _stage_mass(beta, hs)
    ab = w.ab
    kl = w.kl[0]
    kv = 2 * kl
    if need:
        for j in range(ab.shape[0]):
            for r in range(kl, ab.shape[1]):
                ab[j, r] = 0.0
        for i in range(free.shape[0]):
            g = free[i]
            p = pmass[g]
            if p != 0.0:
                ia, ib = row_a[g], row_b[g]
                ab[ia, kv] += caa * p
                ab[ib, kv + ia - ib] += cab * p
                ab[ia, kv + ib - ia] += cba * p
                ab[ib, kv] += cbb * p
    xn, xa, xb, fa, fb = w.r6[0], w.r6[1], w.r6[2], w.r6[3], w.r6[4]
    K = w.Kb
    sig_a, sig_b, dS = w.el[STRESS], w.el[STRESS_N], w.el[DSTRAIN]
    z = edofs.shape[0] * 0  # row 0 of the scratch as a runtime int: a literal 0 compiles the kernel once more
    for e in range(edofs.shape[0]):
        d = edofs[e]
        for k in range(6):
            g = d[k]
            xn[0, k] = qn[g]
            xa[0, k] = qa[g]
            xb[0, k] = qb[g]
        ed2_element_kernel(props, e, xn, xa, xb, z, alpha, need, fa, fb, K, sig_a, sig_b, dS, z)
        ut, ur = rounded_sizes(xa, 1.0)  # the unknowns are the positions q_a, q_b
        ut2, ur2 = rounded_sizes(xb, 1.0)
        st_, sr = force_terms(props, e, xa, xb, ut + ut2, ur + ur2)
        for k in range(6):
            g = d[k]
            fa_[g] += fa[0, k]
            fb_[g] += fb[0, k]
            afa[g] += sr if k == 2 or k == 5 else st_
            afb[g] += sr if k == 2 or k == 5 else st_
        for k in range(3):  # M Δv by the mass's 2 × 2 blocks (the other 24 entries are zero)
            g0, g1 = d[k], d[k + 3]
            ina[g0] += mblk[e, k, 0] * da[g0] + mblk[e, k, 1] * da[g1]
            ina[g1] += mblk[e, k, 2] * da[g0] + mblk[e, k, 3] * da[g1]
            inb[g0] += mblk[e, k, 0] * db[g0] + mblk[e, k, 1] * db[g1]
            inb[g1] += mblk[e, k, 2] * db[g0] + mblk[e, k, 3] * db[g1]
        if need:
            # the element's 12 x-rows (q_a then q_b of its dofs), looked up once
            ra, rb = rows[0], rows[1]
            x12 = (
                ra[d[0]], ra[d[1]], ra[d[2]], ra[d[3]], ra[d[4]], ra[d[5]],
                rb[d[0]], rb[d[1]], rb[d[2]], rb[d[3]], rb[d[4]], rb[d[5]],
            )  # fmt: skip
            for jc in range(2):
                for j in range(6):
                    col = x12[6 * jc + j]
                    if col < 0:
                        continue
                    for jr in range(2):
                        if jr == 0:
                            cm = caa if jc == 0 else cab
                        else:
                            cm = cba if jc == 0 else cbb
                        for k in range(6):
                            row = x12[6 * jr + k]
                            if row >= 0:
                                ab[col, kv + row - col] += K[0, 6 * jr + k, 6 * jc + j] + cm * emass[e, k, j]
    if m.sdofs.shape[0] > 0:  # the springs' stage forces into scratch rows, for their absolute values
        sa, sb = v[AUX5], v[FN]
        for g in range(qn.shape[0]):
            sa[g] = 0.0
            sb[g] = 0.0
        add_springs_ed2(m, ab, rows, kv, qn, qa, qb, alpha, sa, sb, need)
        for g in range(qn.shape[0]):
            fa_[g] += sa[g]
            fb_[g] += sb[g]
            afa[g] += abs(sa[g])
            afb[g] += abs(sb[g])
    _follower_ed2(m, w, s, need)
    la, lb = v[FOL], v[FOL2]
    for g in range(qn.shape[0]):
        ina[g] = ina[g] / hs
        inb[g] = inb[g] / hs
        full_a[g] = ina[g] + fa_[g] - la[g]
        full_b[g] = inb[g] + fb_[g] - lb[g]
    res = 0.0
    sc = c[6]
    amax = 0.0
    en = 0.0
    ea = 0.0
    ei = 0.0
    for i in range(free.shape[0]):
        g = free[i]
        ra, rb = full_a[g], full_b[g]
        rhs[row_a[g]] = ra
        rhs[row_b[g]] = rb
        res = max(res, abs(ra), abs(rb))
        if ra != ra or rb != rb:
            res = np.nan
        sc = max(sc, abs(ina[g]), abs(inb[g]), abs(fa_[g]), abs(fb_[g]), abs(la[g]), abs(lb[g]))
        vt = ((abs(qa[g]) + abs(qb[g]) + abs(qn[g])) / hs + abs(vn[g])) * (1.0 + 4.0 * beta) / det
        ia_, ib_ = mabs[g] * (vt + abs(vn[g])) / hs, mabs[g] * 2.0 * vt / hs
        sum_a = ia_ + afa[g] + abs(la[g])
        sum_b = ib_ + afb[g] + abs(lb[g])
        amax = max(amax, sum_a, sum_b)
        dqa, dqb = qa[g] - qn[g], qb[g] - qa[g]
        en += ra * dqa + rb * dqb
        ea += abs(dqa) + abs(dqb)
        ei += ia_ * abs(dqa) + ib_ * abs(dqb)
    c[4] = ROUND * amax
    c[8] = abs(en)
    # the unknowns are positions: the velocities, and with them the energy, carry ε|q|/h_s (ei)
    c[9] = ENERGY_ROUND * sc * ea + ROUND * ei
    return res, sc


@njit(cache=True, error_model="numpy", inline="always")
def finish_ed2(m, w, s, c):  # pragma: no cover
    """q_{n+1} = q_b, v_{n+1} = v_b; reactions ½(R_a + R_b) on the constrained dofs and their work
    R_a·(q_a − q_n) + R_b·(q_b − q_a); the work f₁·(q_a − q_n) + f₂·(q_b − q_a); D_α = α Σ L δSᵀCδS,
    D_β = β εᵀMε (ε = v_b − 2v_a + v_n), the springs' α Σ k δu² in D_α; the resultants ½(σ_a + σ_b)."""
    alpha, beta = s.par[0], s.par[1]
    st = s.state
    qn, vn, q1, v1, a1, react = st[QN], st[VN], st[Q1], st[V1], st[A1], st[REACT]
    v = w.v
    qa, qb, va, vb, full_a, full_b = v[Q], v[Q2], v[DV], v[DV2], v[FULL], v[FULL2]
    eps, meps = v[AUX3], v[AUX4]
    work_a = 0.0
    work_b = 0.0
    la, lb = v[FOL], v[FOL2]  # the applied stage loads (dead and follower)
    for g in range(qn.shape[0]):
        work_a += la[g] * (qa[g] - qn[g])
        work_b += lb[g] * (qb[g] - qa[g])
        eps[g] = vb[g] - 2.0 * va[g] + vn[g]
    for g in range(qn.shape[0]):
        q1[g] = qb[g]
        v1[g] = vb[g]
        a1[g] = 0.0
        react[g] = 0.0
    work_ra = 0.0
    work_rb = 0.0
    for j in range(m.constrained.shape[0]):
        g = m.constrained[j]
        react[g] = 0.5 * (full_a[g] + full_b[g])
        work_ra += full_a[g] * (qa[g] - qn[g])
        work_rb += full_b[g] * (qb[g] - qa[g])
    mass_times(m, eps, meps)
    d_beta = 0.0
    for g in range(qn.shape[0]):
        d_beta += eps[g] * meps[g]
    sig_a, sig_b, out = w.el[STRESS], w.el[STRESS_N], w.el[STRESS2]
    for e in range(out.shape[0]):
        for k in range(3):
            out[e, k] = 0.5 * (sig_a[e, k] + sig_b[e, k])
    s.acc[0] = work_a + work_b
    s.acc[1] = work_ra + work_rb
    s.acc[2] = alpha * (ed2_dissipation(m.props, w.el[DSTRAIN]) + ed2_spring_dissipation(m, qn, qa, qb))
    s.acc[3] = beta * d_beta


@njit(cache=True, error_model="numpy")
def chunk_energy_decaying2(
    m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec
):  # pragma: no cover
    return drive(
        predict_ed2, evaluate_ed2, finish_ed2,
        m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def hinges_energy_decaying2(m, w, s, c, hs, factors, cvtab, ipar, inputs, out):  # pragma: no cover
    hinge_pass(predict_ed2, evaluate_ed2, finish_ed2, m, w, s, c, hs, factors, cvtab, ipar, inputs, out)


HINGE_ENTRIES[chunk_energy_decaying2] = hinges_energy_decaying2


class EnergyDecaying2(Integrator):
    """Second-order energy-decaying scheme (docs/theory.md §4b).

    Two half-steps ``q_n → q_a → q_b = q_{n+1}`` (``h_s = Δt/2``), solved together in one Newton system of
    size 2n over ``(q_a, q_b)``, with the EC force between two configurations (§3) fed with the stresses
    ``C[½(S_n + S_a) − α δS]`` and ``C[½(S_a + S_b) + α δS]``, ``δS = S_b − 2S_a + S_n``, and the
    kinematics ``(q_a − q_n)/h_s = ½(v_n + v_a) − β ε``, ``(q_b − q_a)/h_s = ½(v_a + v_b) + β ε``,
    ``ε = v_b − 2v_a + v_n``;
    loads at ``t_n + Δt/4`` and ``t_n + 3Δt/4`` (follower loads there at each half-step's mid configuration
    ½(q_n + q_a), ½(q_a + q_b)). Exactly (to the Newton tolerance), with f₁, f₂ the applied loads,

        E_{n+1} − E_n = f₁·(q_a − q_n) + f₂·(q_b − q_a) − α Σ_e L_e δSᵀ C δS − β εᵀ M ε ,

    so without load the energy never increases. Second order for any α, β ≥ 0; damping ratio
    ``(α+β)Ω³/32``; ``ρ∞ = max(|1−8α|/(1+8α), |1−8β|/(1+8β))``. α = β = 0 is EC over two half-steps.
    Linear momentum is exact, angular momentum is not (inherited from EC). Springs take the same stage
    forces with their second difference δu (:func:`~reissner.elements.spring.ed2_spring_force`); their
    α δuᵀKδu is part of D_α.
    Cost: one coupled 2n solve per step, whose half bandwidth is 11 (EC's: 5; an element couples 12
    unknowns), so that its banded LU alone costs about 6× EC's at 1 000 elements. In the compiled loop
    (kernels at the top of this module), P1 (flying beam, Δt = 0.01, rtol 1e-10), CPU time per step on the
    2-core development machine under load: 57–61 µs at 10 elements (EC 21–24 µs, 2.5–2.8×) and 6.1–6.3 ms
    at 1 000 elements (EC 1.7–1.8 ms, 3.5–3.7×).

    Parameters
    ----------
    alpha : float, default 0.05
        Stress dissipation α on δS (dimensionless), >= 0.
    beta : float, default 0.05
        Velocity dissipation β on ε (dimensionless), >= 0.

    Raises
    ------
    ValueError
        If ``alpha`` or ``beta`` is not a finite number >= 0.
    """

    name = "energy-decaying-2"
    kernel = chunk_energy_decaying2
    load_fractions = (0.25, 0.75)
    PARAMETERS = (
        Parameter("alpha", 0.05, 0.0, doc="stress dissipation α on δS = S_b − 2S_a + S_n"),
        Parameter("beta", 0.05, 0.0, doc="velocity dissipation β on ε = v_b − 2v_a + v_n"),
    )
    RHO_INF = Parameter(
        "rho_inf", None, 0.0, 1.0, doc="high-frequency spectral radius ρ∞: α = β = (1 − ρ∞)/(8(1 + ρ∞))"
    )

    def __init__(self, alpha: float = 0.05, beta: float = 0.05):
        alpha_p, beta_p = EnergyDecaying2.PARAMETERS
        self.alpha = check_parameter(alpha_p, alpha)
        self.beta = check_parameter(beta_p, beta)
        self._cache: tuple | None = None  # (assembly, 2n system, stage dof table)
        self._mass_cache: tuple | None = None  # (assembly, h_s, mass storage of the 2n system)
        self._rows_cache: tuple | None = None  # (2n system, x-rows [2, n_dofs] of its unknowns)

    @classmethod
    def from_rho_inf(cls, rho_inf: float) -> EnergyDecaying2:
        """The scheme with α = β = (1 − ρ∞)/(8(1 + ρ∞)).

        Parameters
        ----------
        rho_inf : float
            The high-frequency spectral radius ρ∞ (dimensionless), in [0, 1].

        Returns
        -------
        EnergyDecaying2
            The scheme whose high-frequency spectral radius is ``rho_inf``.

        Raises
        ------
        ValueError
            If ``rho_inf`` is not a finite number in [0, 1].
        """
        rho_inf = check_parameter(EnergyDecaying2.RHO_INF, rho_inf)
        a = (1.0 - rho_inf) / (8.0 * (1.0 + rho_inf))
        return cls(alpha=a, beta=a)

    @property
    def rho_inf(self) -> float:
        """Closed-form high-frequency spectral radius."""
        a, b = self.alpha, self.beta
        return max(abs(1 - 8 * a) / (1 + 8 * a), abs(1 - 8 * b) / (1 + 8 * b))

    # ------------------------------------------------------------------ the coupled 2n system
    def stage_system(self, assembly: Assembly) -> tuple[LinearSystem, np.ndarray]:
        """The linear system of the 2n stage unknowns and its element dof table.

        The unknowns are interleaved (free dof i → 2i for q_a, 2i + 1 for q_b, which keeps the band narrow).
        With springs the pattern also holds each spring group's table (ns, 2k) (a-stage k, b-stage k), after
        the elements' in the flat layout of :meth:`LinearSystem.assemble`.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.

        Returns
        -------
        system : reissner.solvers.linear.LinearSystem
            The system on 2·n_free unknowns (cached per assembly).
        table : numpy.ndarray of int, shape (ne, 12)
            Stage-system index of each element dof (a-stage 6, b-stage 6), −1 on constrained dofs.
        """
        if self._cache is None or self._cache[0] is not assembly:

            def stages(dofs):
                fi = assembly.free_index[dofs]
                return np.concatenate(
                    [np.where(fi >= 0, 2 * fi, -1), np.where(fi >= 0, 2 * fi + 1, -1)], axis=1
                )

            table = stages(assembly.elements.dofs)
            springs = [stages(sp.dofs) for sp in getattr(assembly, "spring_groups", [])]
            pattern = [table, *springs] if springs else table
            system = LinearSystem(pattern, 2 * assembly.free.size, method=assembly.system.method)
            self._cache = (assembly, system, table)
            self._mass_cache = None
        return self._cache[1], self._cache[2]

    def kernel_parameters(self) -> tuple:
        return (self.alpha, self.beta)

    def stage_rows(self, assembly: Assembly) -> np.ndarray:
        """The rows of the (renumbered) stage system of each free dof's unknowns.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.

        Returns
        -------
        numpy.ndarray of int64, shape (2, n_dofs)
            The row of q_a (row 0) and q_b (row 1) of each free dof, −1 on constrained dofs.
        """
        system, _ = self.stage_system(assembly)
        if self._rows_cache is None or self._rows_cache[0] is not system:
            rows = np.full((2, assembly.n_dofs), -1, dtype=np.int64)
            nf = assembly.free.size
            rows[0, assembly.free] = system.band_dof[0 : 2 * nf : 2]
            rows[1, assembly.free] = system.band_dof[1 : 2 * nf : 2]
            self._rows_cache = (system, rows)
        return self._rows_cache[1]

    def compiled(self, assembly: Assembly) -> CompiledScheme | None:
        """The compiled form on ``assembly``: unknowns (q_a, q_b) in the stage system (:meth:`stage_system`).

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.

        Returns
        -------
        reissner.integrators.base.CompiledScheme or None
            The compiled form; None where the kernels do not take the model (no kernel declared by this
            class; higher-order elements or a sparse system,
            :func:`~reissner.assembly.compiled.compiled_reason`).
        """
        if getattr(assembly, "has_higher_order", False):  # the kernels take 2-node elements only
            return None
        kernel = type(self).__dict__.get("kernel")
        if kernel is None or compiled_reason(assembly) is not None:
            return None
        system, _ = self.stage_system(assembly)
        par = tuple(float(p) for p in self.kernel_parameters())
        return CompiledScheme(kernel, par, self.load_fractions, system=system, rows=self.stage_rows(assembly))

    def _stage_coefficients(self, hs: float) -> np.ndarray:
        """∂(inertia rows)/∂(q_a, q_b) per unit mass: rows (R_a, R_b), columns (q_a, q_b) (1/s²)."""
        b = self.beta
        det = 0.25 + 2.0 * b
        return np.array([[0.5, b], [-1.5, 0.5 + b]]) / (det * hs * hs)

    def _mass_storage(self, assembly: Assembly, system: LinearSystem, hs: float) -> np.ndarray:
        """Storage of the inertia part of the 2n tangent (consistent and lumped masses)."""
        if self._mass_cache is not None and self._mass_cache[0] is assembly and self._mass_cache[1] == hs:
            return self._mass_cache[2]
        cm = self._stage_coefficients(hs)
        Me = assembly.group_mass[0]
        ne = Me.shape[0]
        K = np.zeros((ne, 12, 12))
        for i in range(2):
            for j in range(2):
                K[:, 6 * i : 6 * i + 6, 6 * j : 6 * j + 6] = cm[i, j] * Me
        # lumped masses: each goes to one element holding its dof (the a/b coupling is off-diagonal)
        dofs = assembly.elements.dofs
        first = {}
        for e in range(ne):
            for k in range(6):
                first.setdefault(int(dofs[e, k]), (e, k))
        for dof in np.flatnonzero(assembly.point_mass):
            e, k = first[int(dof)]
            for i in range(2):
                for j in range(2):
                    K[e, 6 * i + k, 6 * j + k] += cm[i, j] * assembly.point_mass[dof]
        storage = system.assemble(self._flat(assembly, K, None))
        self._mass_cache = (assembly, hs, storage)
        return storage

    @staticmethod
    def _flat(assembly: Assembly, K: np.ndarray, springs: list | None) -> np.ndarray:
        """The element matrices [ne, 12, 12] and the springs' [ns, 2k, 2k] (None: zeros) in the flat layout
        of the stage system (:meth:`stage_system`)."""
        groups = getattr(assembly, "spring_groups", [])
        if not groups:
            return K
        if springs is None:
            springs = [np.zeros(4 * sp.stiffness_matrix.size) for sp in groups]
        return np.concatenate([K.ravel()] + [Ks.ravel() for Ks in springs])

    def _add_follower_tangent(self, assembly: Assembly, A: np.ndarray, dPa: np.ndarray, dPb: np.ndarray):
        """The follower loads' part of the 2n tangent: −½ ∂F_a/∂θ at (R_a, q_a), −½ ∂F_b/∂θ at (R_b, q_a)
        and (R_b, q_b) (F_a, F_b at the half-steps' mid configurations; dPa, dPb [n_follower, 2])."""
        system, _ = self.stage_system(assembly)
        which = assembly._fol_which
        if not which.size:
            return
        fi = assembly.free_index[assembly._fol_dofs]
        r, c = fi[which[:, 0], which[:, 1]], fi[which[:, 0], 2]
        for (ir, ic), dP in (((0, 0), dPa), ((1, 0), dPb), ((1, 1), dPb)):
            np.subtract.at(A, system.positions(2 * r + ir, 2 * c + ic), 0.5 * dP[which[:, 0], which[:, 1]])

    def velocities(self, qn, vn, qa, qb, hs):
        """The stage velocities from the linear kinematic relations (closed form, docs/theory.md §4b).

        Parameters
        ----------
        qn, vn : numpy.ndarray
            Configuration (m, rad) and velocity (m/s, rad/s) at t_n, same shape (n,).
        qa, qb : numpy.ndarray
            Stage configurations (m, rad), shape (n,).
        hs : float
            The half step Δt/2 (s).

        Returns
        -------
        va, vb : numpy.ndarray
            The stage velocities (m/s, rad/s), shape (n,).
        """
        b = self.beta
        r1 = (qa - qn) / hs - 0.5 * vn + b * vn
        r2 = (qb - qa) / hs - b * vn
        det = 0.25 + 2.0 * b
        va = ((0.5 + b) * r1 + b * r2) / det
        vb = ((0.5 + 2.0 * b) * r2 - (0.5 - 2.0 * b) * r1) / det
        return va, vb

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
        assembly.require_linear_elements("energy-decaying-2")
        return state

    def residual(self, assembly: Assembly, state: State, dt: float):
        """The step's residual, a function of the interleaved stage unknowns X = (q_a, q_b) on the free dofs.

        ``fun(X, need_matrix) -> (R, storage or None, force scale)``, R of shape (2·n_free,) (N, N m);
        ``fun.last`` holds (q_a, q_b, v_a, v_b, δS, the two stage stresses (ne, 3), the two full stage
        residuals (n_dofs,)) of the latest evaluation, and ``fun.d_springs`` the springs' Σ k δu² (J; their
        share of D_α is α times it).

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
            assembly.require_linear_elements("energy-decaying-2")
        qn, vn = state.q, state.v
        free = assembly.free
        nf = free.size
        hs = 0.5 * dt
        alpha = self.alpha
        f1 = assembly.external_force(state.t + 0.25 * dt)
        f2 = assembly.external_force(state.t + 0.75 * dt)
        fext_norm = max(float(np.abs(f1[free]).max()), float(np.abs(f2[free]).max()))
        qne = assembly.gather(qn)
        elements = assembly.element_functions
        spring_groups = getattr(assembly, "spring_groups", [])
        con = assembly.constrained
        qa_t, qb_t = qn.copy(), qn.copy()
        if con.size:
            qa_t[con] = assembly.constrained_values(state.t + hs)
            qb_t[con] = assembly.constrained_values(state.t + dt)

        def fun(X, need_matrix):
            qa, qb = qa_t.copy(), qb_t.copy()
            qa[free], qb[free] = X[0::2], X[1::2]
            va, vb = self.velocities(qn, vn, qa, qb, hs)
            qae, qbe = assembly.gather(qa), assembly.gather(qb)
            # EC force of each half-step with the stress shifted by ±α C δS, and the coupled 12×12 tangent
            fa, fb, K, sig_a, sig_b, dS = elements.energy_decaying2(qne, qae, qbe, alpha, need_matrix)
            ina = assembly.mass @ (va - vn) / hs
            inb = assembly.mass @ (vb - va) / hs
            Fa, Fb = assembly.scatter(fa), assembly.scatter(fb)
            # the sums of the absolute values of the terms: velocities from the positions (the unknowns)
            vterms = (np.abs(qa) + np.abs(qb) + np.abs(qn)) / hs + np.abs(vn)
            pos = assembly.position_terms(qa) + assembly.position_terms(qb)  # the strains' terms
            inert = 2.0 * (assembly.mass_abs @ vterms) / hs  # the inertia's terms, both stages
            aa = inert + assembly.scatter(np.abs(fa)) + pos
            abb = inert + assembly.scatter(np.abs(fb)) + pos
            spring_K, d_springs = [], 0.0
            for sp in spring_groups:
                d = sp.dofs
                fsa, fsb, Ks, du = ed2_spring_force(sp, qn[d], qa[d], qb[d], alpha, need_matrix)
                Fa += np.bincount(d.ravel(), weights=fsa.ravel(), minlength=assembly.n_dofs)
                Fb += np.bincount(d.ravel(), weights=fsb.ravel(), minlength=assembly.n_dofs)
                aa += np.bincount(d.ravel(), weights=np.abs(fsa).ravel(), minlength=assembly.n_dofs)
                abb += np.bincount(d.ravel(), weights=np.abs(fsb).ravel(), minlength=assembly.n_dofs)
                spring_K.append(Ks)
                d_springs += spring_dissipation(sp, du, 1.0)
            g1, g2, dP = f1, f2, None
            if follower:  # each half-step's follower loads at its mid configuration
                Pa, dPa = assembly.follower_force(state.t + 0.25 * dt, qn + 0.5 * (qa - qn))
                Pb, dPb = assembly.follower_force(state.t + 0.75 * dt, qa + 0.5 * (qb - qa))
                g1, g2, dP = f1 + Pa, f2 + Pb, (dPa, dPb)
            full_a, full_b = ina + Fa - g1, inb + Fb - g2
            fun.last = (qa, qb, va, vb, dS, sig_a, sig_b, full_a, full_b)
            fun.d_springs = d_springs
            fun.applied = (g1, g2)
            R = np.empty(2 * nf)
            R[0::2] = full_a[free]
            R[1::2] = full_b[free]
            scale = max(
                float(np.abs(ina[free]).max()),
                float(np.abs(inb[free]).max()),
                float(np.abs(Fa[free]).max()),
                float(np.abs(Fb[free]).max()),
                fext_norm,
                float(np.abs(g1[free]).max()),
                float(np.abs(g2[free]).max()),
            )
            sa, sb = (aa + np.abs(g1))[free], (abb + np.abs(g2))[free]
            dqa, dqb = (qa - qn)[free], (qb - qa)[free]
            fun.round_off = (
                ROUND * max(float(sa.max(initial=0.0)), float(sb.max(initial=0.0))),
                abs(float(full_a[free] @ dqa + full_b[free] @ dqb)),
                ENERGY_ROUND * scale * float(np.abs(dqa).sum() + np.abs(dqb).sum())
                + ROUND * float(inert[free] @ (np.abs(dqa) + np.abs(dqb))),
            )
            if not need_matrix:
                return R, None, scale
            system, _ = self.stage_system(assembly)  # built once per assembly, when a matrix is needed
            A = system.assemble(self._flat(assembly, K, spring_K))
            A += self._mass_storage(assembly, system, hs)
            if follower:
                self._add_follower_tangent(assembly, A, *dP)
            return R, A, scale

        follower = getattr(assembly, "has_follower_loads", False)
        fun.fext = (f1, f2)
        return fun

    def reactions_at(self, assembly: Assembly, state: State, dt: float, x: np.ndarray) -> np.ndarray:
        """The reactions ½(R_a + R_b) on the constrained dofs at a solution of :meth:`residual`.

        Parameters
        ----------
        assembly : reissner.assembly.assembler.Assembly
            The model's arrays and operators.
        state : reissner.integrators.base.State
            Time t (s), configuration q and velocity v, each of shape (n_dofs,).
        dt : float
            The step (s).
        x : numpy.ndarray, shape (2·n_free,)
            The solution X, interleaved (q_a, q_b) on the free dofs.

        Returns
        -------
        numpy.ndarray, shape (n_dofs,)
            The reactions (N, N m) on the constrained dofs, zero elsewhere.
        """
        fun = self.residual(assembly, state, dt)
        fun(x, False)
        full_a, full_b = fun.last[7], fun.last[8]
        con = assembly.constrained
        r = np.zeros(assembly.n_dofs)
        r[con] = 0.5 * (full_a[con] + full_b[con])
        return r

    def step(
        self, assembly: Assembly, state: State, dt: float, newton: NewtonOptions
    ) -> tuple[State, StepInfo]:
        # the vectorised step below has no continuation: where the compiled step applies, its failure is
        # the step's failure (repeating the same Newton solve in numpy would only cost time)
        fast = self.compiled_step(assembly, state, dt, newton)
        if fast is not None:
            return fast
        system, _ = self.stage_system(assembly)
        free = assembly.free
        qn, vn = state.q, state.v
        hs = 0.5 * dt
        fun = self.residual(assembly, state, dt)
        X0 = np.empty(2 * free.size)
        X0[0::2] = qn[free] + hs * vn[free]
        X0[1::2] = qn[free] + dt * vn[free]
        n_fact = system.n_factorizations
        X, info = newton_solve(fun, X0, system, newton, assembly.length_scale)
        # the run's factorization counter lives on the assembly's system: count the 2n solves there
        assembly.system.n_factorizations += system.n_factorizations - n_fact
        qa, qb, va, vb, dS, sig_a, sig_b, full_a, full_b = fun.last
        con = assembly.constrained
        ra, rb = np.zeros(assembly.n_dofs), np.zeros(assembly.n_dofs)
        ra[con], rb[con] = full_a[con], full_b[con]
        f1, f2 = fun.applied
        e = assembly.elements
        d_alpha = self.alpha * (
            float(np.sum(e.length * (e.EA * dS[:, 0] ** 2 + e.GA * dS[:, 1] ** 2 + e.EI * dS[:, 2] ** 2)))
            + fun.d_springs
        )
        eps = vb - 2.0 * va + vn
        d_beta = self.beta * float(eps @ (assembly.mass @ eps))
        info_out = StepInfo(
            newton=info,
            work=float(f1 @ (qa - qn) + f2 @ (qb - qa)),
            dissipation_alpha=d_alpha,
            dissipation_beta=d_beta,
            stress=0.5 * (sig_a + sig_b),
            reactions=0.5 * (ra + rb),
            work_reactions=float(ra @ (qa - qn) + rb @ (qb - qa)),
            hinge_forces=self.hinge_forces_vectorised(assembly, state, dt, X),
        )
        return State(state.t + dt, qb, vb), info_out
