"""The mid-point family: energy-conserving (EC), energy-decaying (ED), plain mid-point, trapezoidal."""

from __future__ import annotations

import numpy as np
from numba import njit

from reissner.assembly.compiled import (
    add_beams_u,
    add_follower,
    add_springs_u,
    begin_matrix,
    gather_free,
    internal_force_u,
    residual_norms,
    strain_dissipation_u,
)
from reissner.integrators.base import Parameter, TwoPointScheme, check_parameter
from reissner.solvers.compiled_newton import (
    ABS_F,
    ABS_F2,
    AUX,
    AUX2,
    AUX3,
    DSTRAIN,
    DV,
    FINT,
    FINT2,
    FN,
    FOL,
    FULL,
    INERTIA,
    STRESS,
    STRESS2,
    STRESS_N,
    Q,
)
from reissner.solvers.driver import (
    A1,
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

__all__ = ["EnergyConserving", "EnergyDecaying", "Midpoint", "Trapezoidal"]


# ------------------------------------------------------------------------------------ compiled kernels
# The step of TwoPointScheme on the compiled model (reissner.solvers.driver): unknown the increment Δq on
# the free dofs (so that Newton resolves the step's motion to ε|Δq|, not to ε|q|), Δv = (Δq/Δt − v_n)/(½ + β),
# R = M Δv/Δt + f(q_n, q_n + Δq) − f_ext. The configuration is q_n + q_lo (row QLO, the rounding error of
# each q_{n+1} = q_n + Δq, by TwoSum); the forces come from the displacements U = (q_n − q0) + q_lo and Δq
# (assembly.compiled.add_beams_u), whose strains keep their relative precision at any load size.
# par = (α, β). f_ext (FOL) is the dead load AUX plus the follower loads at TwoPointScheme.follower_points.
U, DQ = AUX2, AUX3  # rows of w.v: u_n, Δq


@njit(cache=True, error_model="numpy", inline="always")
def predict_two_point(m, w, s, c):  # pragma: no cover
    """Constant-velocity predictor Δq = Δt v_n (constrained dofs: Δq to their end values); U = u_n; AUX the
    balance load (the load at t_{n+½}, or the mean of the loads at t_n and t_{n+1})."""
    dt = c[0]
    qn, vn, qlo = s.state[QN], s.state[VN], s.state[QLO]
    u, dq, load = w.v[U], w.v[DQ], w.v[AUX]
    q0, constrained, free, band_of, x = m.q0, m.constrained, m.free, m.band_of, w.x
    cvals, loads = s.cvals, s.loads
    for g in range(qn.shape[0]):
        u[g] = (qn[g] - q0[g]) + qlo[g]
        dq[g] = dt * vn[g]
    for j in range(constrained.shape[0]):
        g = constrained[j]
        dq[g] = (cvals[1, j] - qn[g]) - qlo[g]
    for i in range(free.shape[0]):
        g = free[i]
        x[band_of[g]] = dq[g]
    if loads.shape[0] == 1:
        for g in range(qn.shape[0]):
            load[g] = loads[0, g]
    else:
        for g in range(qn.shape[0]):
            load[g] = 0.5 * (loads[0, g] + loads[1, g])


@njit(cache=True, error_model="numpy", inline="always")
def _inertia_begin(m, w, s, c, need):  # pragma: no cover
    """DQ from the unknowns, Q = q_n + Δq (rounded: the follower loads' configuration), DV = Δv, FINT = 0,
    INERTIA = point masses · Δv, ABS_F = 0, the band zeroed (if need); returns
    (1/Δt, mass coefficient 1/((½ + β)Δt²))."""
    dt, beta = c[0], s.par[1]
    qn, vn = s.state[QN], s.state[VN]
    q, dq, dv, fint, inertia = w.v[Q], w.v[DQ], w.v[DV], w.v[FINT], w.v[INERTIA]
    fabs = w.v[ABS_F]
    gather_free(m, w.x, dq)
    inv_dt = 1.0 / dt
    cb = 1.0 / (0.5 + beta)
    pmass = m.pmass
    for g in range(qn.shape[0]):
        q[g] = qn[g] + dq[g]
        dv[g] = (dq[g] * inv_dt - vn[g]) * cb
        fint[g] = 0.0
        inertia[g] = pmass[g] * dv[g]
        fabs[g] = 0.0
    mc = 1.0 / ((0.5 + beta) * dt * dt)
    if need:
        begin_matrix(m, w.ab, mc)
    return inv_dt, mc


@njit(cache=True, error_model="numpy", inline="always")
def _close(m, w, s, c, inv_dt, f, fa, energy, need):  # pragma: no cover
    """f_ext = AUX + the follower loads (one load time: F(q_m) at t_{n+½}; two: ½ F(q_n) at t_n and
    ½ F(q_{n+1}) at t_{n+1}) into FOL, their tangent into the band (if need); R = M Δv/Δt + f − f_ext into
    FULL and w.rhs, the sums of its terms' absolute values into ABS_F (fa [nd] those of f; the inertia's
    from the terms of Δv, |Δq|/Δt and |v_n|, and the mass rows), the floor and (if energy: EC, ED) the
    energy test R·Δq into c; (‖R‖∞, F)."""
    full, inertia, load, applied = w.v[FULL], w.v[INERTIA], w.v[AUX], w.v[FOL]
    qn, q = s.state[QN], w.v[Q]
    for g in range(full.shape[0]):
        applied[g] = load[g]
    kv, bo = 2 * m.band[0], m.band_of
    if s.loads.shape[0] == 1:
        add_follower(m, w.ab, kv, bo, bo, qn, q, 0.5, False, 1.0, 0.5, s.fol[0], applied, need)
    else:
        add_follower(m, w.ab, kv, bo, bo, qn, q, 0.0, False, 0.5, 0.0, s.fol[0], applied, need)
        add_follower(m, w.ab, kv, bo, bo, qn, q, 1.0, False, 0.5, 0.5, s.fol[1], applied, need)
    absum, dq, vn = w.v[ABS_F], w.v[DQ], s.state[VN]
    cm = inv_dt / (0.5 + s.par[1])
    mabs = m.mabs  # read once (solvers.kernel_args)
    for g in range(full.shape[0]):
        full[g] = inertia[g] * inv_dt + f[g] - applied[g]
        absum[g] = mabs[g] * (abs(dq[g]) * inv_dt + abs(vn[g])) * cm + fa[g] + abs(applied[g])
    return residual_norms(
        m, full, w.rhs, inertia, inv_dt, f, 1.0, load, 1.0, applied, 1.0, absum, dq, energy, c
    )


@njit(cache=True, error_model="numpy", inline="always")
def evaluate_algorithmic(m, w, s, c, need):  # pragma: no cover
    """EC/ED: the algorithmic force f_alg(q_n, q_n + Δq; α), tangent ∂f_alg/∂Δq."""
    alpha = s.par[0]
    u, dq, fint = w.v[U], w.v[DQ], w.v[FINT]
    inv_dt, mc = _inertia_begin(m, w, s, c, need)
    on = need or not need  # a runtime True: a literal would compile add_beams_u once more
    fabs = w.v[ABS_F]
    add_beams_u(
        m, w, u, dq, 0.0, 1.0, alpha, 0.0, 1.0, mc, w.v[DV], fint, w.v[INERTIA], fabs, w.el[STRESS],
        w.el[DSTRAIN], need, on,
    )  # fmt: skip
    add_springs_u(m, w.ab, s.state[QN], s.state[QLO], dq, 0.5 + alpha, 0.5 + alpha, fint, fabs, need)
    return _close(m, w, s, c, inv_dt, fint, fabs, on, need)


@njit(cache=True, error_model="numpy", inline="always")
def evaluate_midpoint(m, w, s, c, need):  # pragma: no cover
    """Plain mid-point: f_int(q_m), q_m = q_n + ½Δq, tangent ½ K(q_m)."""
    u, dq, fint = w.v[U], w.v[DQ], w.v[FINT]
    inv_dt, mc = _inertia_begin(m, w, s, c, need)
    on = need or not need
    fabs = w.v[ABS_F]
    add_beams_u(
        m, w, u, dq, 0.5, 0.0, 0.0, 1.0, 0.5, mc, w.v[DV], fint, w.v[INERTIA], fabs, w.el[STRESS],
        w.el[DSTRAIN], need, on,
    )  # fmt: skip
    add_springs_u(m, w.ab, s.state[QN], s.state[QLO], dq, 0.5, 0.5, fint, fabs, need)
    return _close(m, w, s, c, inv_dt, fint, fabs, not on, need)


@njit(cache=True, error_model="numpy", inline="always")
def predict_trapezoidal(m, w, s, c):  # pragma: no cover
    """:func:`predict_two_point` and f_int(q_n) into FN (its terms' absolute sums into ABS_F2)."""
    predict_two_point(m, w, s, c)
    internal_force_u(m, w, s.state[QN], s.state[QLO], w.v[U], w.v[FN], w.v[ABS_F2], w.el[STRESS_N])


@njit(cache=True, error_model="numpy", inline="always")
def evaluate_trapezoidal(m, w, s, c, need):  # pragma: no cover
    """Trapezoidal: ½(f_int(q_n) + f_int(q_{n+1})), tangent ½ K(q_{n+1})."""
    u, dq, fint, fn, fm = w.v[U], w.v[DQ], w.v[FINT], w.v[FN], w.v[FINT2]
    inv_dt, mc = _inertia_begin(m, w, s, c, need)
    on = need or not need
    fabs, fabs_n = w.v[ABS_F], w.v[ABS_F2]
    add_beams_u(
        m, w, u, dq, 1.0, 0.0, 0.0, 1.0, 0.5, mc, w.v[DV], fint, w.v[INERTIA], fabs, w.el[STRESS],
        w.el[DSTRAIN], need, on,
    )  # fmt: skip
    add_springs_u(m, w.ab, s.state[QN], s.state[QLO], dq, 1.0, 0.5, fint, fabs, need)
    for g in range(u.shape[0]):
        fm[g] = 0.5 * (fn[g] + fint[g])
        fabs[g] = 0.5 * (fabs_n[g] + fabs[g])
    return _close(m, w, s, c, inv_dt, fm, fabs, not on, need)


@njit(cache=True, error_model="numpy", inline="always")
def finish_two_point(m, w, s, c):  # pragma: no cover
    """q_{n+1} + q_lo,{n+1} = q_n + q_lo,n + Δq (TwoSum: the rounding error of q_{n+1} is the new q_lo;
    constrained dofs exactly at their values), v_{n+1} = v_n + Δv, the reactions (the residual on the
    constrained dofs), the work of the applied load (FOL: dead and follower) on Δq,
    D_α = α Σ L ΔSᵀCΔS (+ springs), D_β = β Δvᵀ M Δv."""
    alpha, beta = s.par[0], s.par[1]
    st = s.state
    qn, vn, q1, v1, a1, react = st[QN], st[VN], st[Q1], st[V1], st[A1], st[REACT]
    qlo, qlo1 = st[QLO], st[QLO1]
    dq, dv, inertia, full, load = w.v[DQ], w.v[DV], w.v[INERTIA], w.v[FULL], w.v[FOL]
    work = 0.0
    work_r = 0.0
    d_beta = 0.0
    for g in range(qn.shape[0]):
        d = dq[g]
        q1[g], qlo1[g] = two_sum(qn[g], d + qlo[g])
        v1[g] = vn[g] + dv[g]
        a1[g] = 0.0
        react[g] = 0.0
        work += load[g] * d
        d_beta += dv[g] * inertia[g]
    constrained, cvals = m.constrained, s.cvals
    for j in range(constrained.shape[0]):
        g = constrained[j]
        q1[g] = cvals[1, j]
        qlo1[g] = 0.0
        react[g] = full[g]
        work_r += full[g] * dq[g]
    stress, out = w.el[STRESS], w.el[STRESS2]
    for e in range(stress.shape[0]):
        for k in range(3):
            out[e, k] = stress[e, k]
    s.acc[0] = work
    s.acc[1] = work_r
    s.acc[2] = alpha * strain_dissipation_u(m, dq, w.el[DSTRAIN]) if alpha != 0.0 else 0.0
    s.acc[3] = beta * d_beta if beta != 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def chunk_algorithmic(m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec):  # pragma: no cover
    return drive(
        predict_two_point, evaluate_algorithmic, finish_two_point,
        m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def hinges_algorithmic(m, w, s, c, hs, factors, cvtab, ipar, inputs, out):  # pragma: no cover
    hinge_pass(
        predict_two_point,
        evaluate_algorithmic,
        finish_two_point,
        m,
        w,
        s,
        c,
        hs,
        factors,
        cvtab,
        ipar,
        inputs,
        out,
    )


HINGE_ENTRIES[chunk_algorithmic] = hinges_algorithmic


@njit(cache=True, error_model="numpy")
def chunk_midpoint(m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec):  # pragma: no cover
    return drive(
        predict_two_point, evaluate_midpoint, finish_two_point,
        m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def hinges_midpoint(m, w, s, c, hs, factors, cvtab, ipar, inputs, out):  # pragma: no cover
    hinge_pass(
        predict_two_point,
        evaluate_midpoint,
        finish_two_point,
        m,
        w,
        s,
        c,
        hs,
        factors,
        cvtab,
        ipar,
        inputs,
        out,
    )


HINGE_ENTRIES[chunk_midpoint] = hinges_midpoint


@njit(cache=True, error_model="numpy")
def chunk_trapezoidal(m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec):  # pragma: no cover
    return drive(
        predict_trapezoidal, evaluate_trapezoidal, finish_two_point,
        m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def hinges_trapezoidal(m, w, s, c, hs, factors, cvtab, ipar, inputs, out):  # pragma: no cover
    hinge_pass(
        predict_trapezoidal,
        evaluate_trapezoidal,
        finish_two_point,
        m,
        w,
        s,
        c,
        hs,
        factors,
        cvtab,
        ipar,
        inputs,
        out,
    )


HINGE_ENTRIES[chunk_trapezoidal] = hinges_trapezoidal


class EnergyDecaying(TwoPointScheme):
    """Energy-decaying mid-point scheme (docs/theory.md §4, the seed's eqs. 17–20).

    ``N_alg = C(Γ_m + α ΔΓ)``, ``M_alg = EI(κ_m + α Δκ)`` with the exact strain-increment operator, and
    ``Δq = Δt (v_m + β Δv)``; loads at t_{n+½}. Exactly:
    ``E_{n+1} − E_n = f_ext·Δq − α ∫(ΔΓᵀCΔΓ + EIΔκ²) − β ΔvᵀMΔv``. High-frequency limit of the spectral
    radius ``ρ∞ = max(|1−2α|/(1+2α), |1−2β|/(1+2β))``; first order in time unless α = β = 0.

    Parameters
    ----------
    alpha : float, default 0.05
        Stress dissipation α (dimensionless), >= 0.
    beta : float, default 0.05
        Velocity dissipation β (dimensionless), >= 0.

    Raises
    ------
    ValueError
        If ``alpha`` or ``beta`` is not a finite number >= 0.

    See Also
    --------
    EnergyDecaying.from_rho_inf : The scheme with α = β from a chosen high-frequency spectral radius.

    Examples
    --------
    >>> from reissner import EnergyDecaying
    >>> EnergyDecaying(alpha=0.1, beta=0.1).rho_inf
    0.6666666666666667
    >>> EnergyDecaying.from_rho_inf(0.5).parameters
    {'alpha': 0.16666666666666666, 'beta': 0.16666666666666666}
    """

    name = "energy-decaying"
    kernel = chunk_algorithmic
    load_fractions = (0.5,)
    PARAMETERS = (
        Parameter(
            "alpha", 0.05, 0.0, doc="stress dissipation α: N_alg = C(Γ_m + α ΔΓ), M_alg = EI(κ_m + α Δκ)"
        ),
        Parameter("beta", 0.05, 0.0, doc="velocity dissipation β: Δq = Δt (v_m + β Δv)"),
    )
    RHO_INF = Parameter(
        "rho_inf", None, 0.0, 1.0, doc="high-frequency spectral radius ρ∞: α = β = (1 − ρ∞)/(2(1 + ρ∞))"
    )

    def __init__(self, alpha: float = 0.05, beta: float = 0.05):
        alpha_p, beta_p = EnergyDecaying.PARAMETERS
        self.alpha = check_parameter(alpha_p, alpha)
        self.beta = check_parameter(beta_p, beta)
        self.kinematic_beta = self.beta

    @classmethod
    def from_rho_inf(cls, rho_inf: float) -> EnergyDecaying:
        """The scheme with α = β = (1 − ρ∞)/(2(1 + ρ∞)).

        Parameters
        ----------
        rho_inf : float
            The high-frequency spectral radius ρ∞ (dimensionless), in [0, 1].

        Returns
        -------
        EnergyDecaying
            The scheme whose :attr:`rho_inf` is ``rho_inf``.

        Raises
        ------
        ValueError
            If ``rho_inf`` is not a finite number in [0, 1].
        """
        rho_inf = check_parameter(EnergyDecaying.RHO_INF, rho_inf)
        a = (1.0 - rho_inf) / (2.0 * (1.0 + rho_inf))
        return cls(alpha=a, beta=a)

    @property
    def rho_inf(self) -> float:
        """Closed-form high-frequency spectral radius."""
        a, b = self.alpha, self.beta
        return max(abs(1 - 2 * a) / (1 + 2 * a), abs(1 - 2 * b) / (1 + 2 * b))

    energy_identity = True

    def internal(self, assembly, qn, q, tangent):
        f, out = assembly.algorithmic(qn, q, self.alpha, tangent)
        return f, out.tangent, out

    def load(self, assembly, t, dt):
        return assembly.external_force(t + 0.5 * dt)

    def dissipation_alpha(self, assembly, out):
        return assembly.dissipation_alpha(out, self.alpha)

    def kernel_parameters(self) -> tuple:
        return (self.alpha, self.beta)


class EnergyConserving(EnergyDecaying):
    """Energy-conserving mid-point scheme (docs/theory.md §3): :class:`EnergyDecaying` with α = β = 0.

    Total energy is conserved to the Newton tolerance when no load acts (``ΔE = f_ext(t_{n+½})·Δq``);
    linear momentum exactly; angular momentum only to O(Δθ²) (see docs/theory.md §3). Second order. It
    takes no parameters.
    """

    name = "energy-conserving"
    kernel = chunk_algorithmic
    load_fractions = (0.5,)
    PARAMETERS = ()
    RHO_INF = None

    def __init__(self):
        super().__init__(alpha=0.0, beta=0.0)


class Midpoint(TwoPointScheme):
    """Plain implicit mid-point rule: ``M Δv/Δt + f_int(q_m) = f_ext(t_{n+½})``, ``Δq = Δt v_m``.

    Conserves linear and angular momentum exactly; energy is not conserved for the nonlinear beam (the
    reported balance residual is its energy error). Second order. It takes no parameters.
    """

    name = "midpoint"
    kernel = chunk_midpoint
    load_fractions = (0.5,)
    PARAMETERS = ()

    def kernel_parameters(self) -> tuple:
        return (0.0, 0.0)

    def internal(self, assembly, qn, q, tangent):
        f, out = assembly.internal(0.5 * (qn + q), tangent)
        return f, (None if out.tangent is None else 0.5 * out.tangent), out

    def load(self, assembly, t, dt):
        return assembly.external_force(t + 0.5 * dt)


class Trapezoidal(TwoPointScheme):
    """Trapezoidal rule (Newmark β = ¼, γ = ½), with the internal and external forces averaged.

    ``M Δv/Δt + ½(f_int(q_n) + f_int(q_{n+1})) = ½(f_ext(t_n) + f_ext(t_{n+1}))``, ``Δq = Δt v_m``.
    No energy identity for the nonlinear beam (the reported balance residual is its energy error); second
    order. It takes no parameters.
    """

    name = "trapezoidal"
    kernel = chunk_trapezoidal
    load_fractions = (0.0, 1.0)
    PARAMETERS = ()

    def kernel_parameters(self) -> tuple:
        return (0.0, 0.0)

    def __init__(self):
        self._cache_key = None  # q_n of the step whose f_int(q_n) is cached (holds a reference)
        self._fn = None

    def internal(self, assembly, qn, q, tangent):
        if self._cache_key is not qn:  # f_int(q_n) once per step, not once per Newton iteration
            self._fn, _ = assembly.internal(qn, tangent=False)
            self._cache_key = qn
        f, out = assembly.internal(q, tangent)
        return 0.5 * (self._fn + f), (None if out.tangent is None else 0.5 * out.tangent), out

    def absolute_internal(self, assembly, out, q):
        return 0.5 * (np.abs(self._fn) + assembly.absolute_force(out, q))

    def load(self, assembly, t, dt):  # the end points' loads from inside the step (TimeFunction.limit)
        return 0.5 * (assembly.external_force(t, +1) + assembly.external_force(t + dt, -1))

    def follower_points(self, t, dt):
        return ((t, 0.0, 0.5), (t + dt, 1.0, 0.5))
