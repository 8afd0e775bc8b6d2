"""The fast paths against their references: compiled banded LU against dense solves, and the compiled
loop's step of every compiled scheme (compiled model, scheme kernels, one compiled Newton) against the
vectorised step with the numpy reference element, to 1e-12."""

import copy

import numpy as np
import pytest
from numba import njit

import reissner
from oracle import reference_assembly
from reissner.assembly import Assembly
from reissner.assembly.compiled import add_beams_u, add_springs_u, begin_matrix, gather_free, residual_norms
from reissner.integrators import State, TwoPointScheme
from reissner.integrators.midpoint import DQ, U, finish_two_point, predict_two_point
from reissner.model.library import flying_beam
from reissner.solvers import LinearSystem
from reissner.solvers.banded import SPECIALISED, _gbtrf, _gbtrs, band_index, gbtrf, gbtrs
from reissner.solvers.compiled_newton import ABS_F, AUX, DV, FINT, FULL, INERTIA
from reissner.solvers.driver import QLO, QN, VN, drive

from conftest import assert_steps_agree, paired_steps, pinned_model


def band_matrix(rng, n, kl, ku, diag_shift=0.0):
    A = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            A[i, j] = rng.normal()
    return A + diag_shift * np.eye(n)


@pytest.mark.parametrize("n, kl, ku", [(1, 0, 0), (2, 1, 1), (7, 2, 3), (40, 5, 5), (25, 3, 1), (9, 0, 2)])
def test_banded_lu_with_pivoting_matches_dense(rng, n, kl, ku):
    A = band_matrix(rng, n, kl, ku)  # no diagonal dominance: pivoting is exercised
    ab = np.zeros((n, 2 * kl + ku + 1))
    i, j = np.nonzero(A)
    ab.ravel()[band_index(i, j, kl, ku)] = A[i, j]
    ipiv = np.zeros(n, dtype=np.int64)
    assert gbtrf(ab, kl, ku, ipiv) == 0
    b = rng.normal(size=n)
    x = b.copy()
    gbtrs(ab, kl, ku, ipiv, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=0, atol=1e-10 * np.abs(x).max())


@pytest.mark.parametrize("n", [1, 4, 6, 11, 12, 60])
def test_specialised_banded_lu_is_bitwise_the_generic_one(rng, n):
    """The half bandwidths of SPECIALISED run a copy of the loops with constant trip counts: the same
    operations in the same order as the generic loops (called here with a runtime kl), so bitwise equal,
    with pivoting exercised and the last kl columns (shorter trip counts) included."""
    for kl in SPECIALISED:
        A = band_matrix(rng, n, kl, kl)
        A[::3, ::3] *= 1e-3  # small pivots: row interchanges
        ab = np.zeros((n, 3 * kl + 1))
        i, j = np.nonzero(A)
        ab.ravel()[band_index(i, j, kl, kl)] = A[i, j]
        ab2, ip1, ip2 = ab.copy(), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        assert gbtrf(ab, kl, kl, ip1) == _gbtrf(ab2, kl, kl, ip2) == 0
        assert np.array_equal(ab, ab2) and np.array_equal(ip1, ip2) and (ip1 != np.arange(n)).any() == (n > 1)
        b = rng.normal(size=n)
        x1, x2 = b.copy(), b.copy()
        gbtrs(ab, kl, kl, ip1, x1)
        _gbtrs(ab2, kl, kl, ip2, x2)
        assert np.array_equal(x1, x2)
        np.testing.assert_allclose(A @ x1, b, rtol=0, atol=1e-9 * np.abs(A).max() * np.abs(x1).max())


def test_banded_solve_reports_a_singular_matrix():
    system = LinearSystem(np.array([[0, 1]]), 2, method="banded")
    data = system.assemble(np.zeros((1, 2, 2)))
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        system.solve(data, np.ones(2))


#: Every scheme with a compiled form, with non-trivial parameters.
COMPILED_SCHEMES = [
    reissner.EnergyConserving(),
    reissner.EnergyDecaying(alpha=0.1, beta=0.05),
    reissner.Midpoint(),
    reissner.Trapezoidal(),
    reissner.GamsViscous(c=0.1),
    reissner.Newmark(beta=0.3, gamma=0.6),
    reissner.HHT(hht_alpha=-0.1),
    reissner.GeneralizedAlpha(rho_inf=0.6),
]


@pytest.mark.parametrize("integrator", COMPILED_SCHEMES, ids=repr)
@pytest.mark.parametrize("which", ["flying", "pinned"])
def test_compiled_step_agrees_with_python_step_and_numpy_kernel(rng, integrator, which):
    """The compiled loop's step (compiled model, scheme kernels, one compiled Newton) against the
    vectorised step with the numpy reference element: same iterates to round-off."""
    model = flying_beam(6) if which == "flying" else pinned_model(rng)
    fast = Assembly(model)
    ref = reference_assembly(model)
    q, v = model.initial_state()
    v[fast.free] = rng.normal(0, 0.5, fast.free.size)
    state = State(0.0, q, v)
    assert integrator.compiled_step(fast, integrator.init(fast, state), 0.05, reissner.NewtonOptions())
    assert integrator.compiled_step(ref, integrator.init(ref, state), 0.05, reissner.NewtonOptions()) is None
    state = integrator.init(ref, state)
    for s_fast, i_fast, s_ref, i_ref in paired_steps(integrator, fast, ref, state, 0.05, 6):
        assert_steps_agree(
            s_fast, i_fast, s_ref, i_ref, ("work", "dissipation_alpha", "dissipation_beta", "work_reactions")
        )
        if "a" in s_ref.extra:
            a_ref = s_ref.extra["a"]
            np.testing.assert_allclose(s_fast.extra["a"], a_ref, rtol=0, atol=1e-8 * np.abs(a_ref).max())


def vectorised(integrator):
    """A copy of ``integrator`` of a subclass without kernels: its steps are the vectorised ones."""
    plain = copy.copy(integrator)
    plain.__class__ = type("Vectorised" + type(integrator).__name__, (type(integrator),), {})
    return plain


#: Every scheme with non-trivial parameters, the two with their own element functions included.
ALL_SCHEMES = [*COMPILED_SCHEMES, reissner.EnergyMomentum(), reissner.EnergyDecaying2(alpha=0.1, beta=0.05)]


@pytest.mark.parametrize("integrator", ALL_SCHEMES, ids=repr)
@pytest.mark.parametrize("which", ["flying", "pinned", "order 2"])
def test_vectorised_step_with_the_compiled_elements_agrees_with_the_oracle(rng, integrator, which):
    """The vectorised step evaluates the compiled elements; on the oracle's assembly the numpy ones: the
    same iterates to round-off, on linear and higher-order models."""
    if which == "order 2" and isinstance(integrator, (reissner.EnergyMomentum, reissner.EnergyDecaying2)):
        pytest.skip("derived for 2-node elements")
    if which == "order 2":
        model = reissner.Model("order 2")
        sec = reissner.Section(EA=1e3, GA=5e2, EI=20.0, rhoA=1.0, rhoI=0.5)
        model.add_member((0.0, 0.0), (2.0, 1.0), 3, sec, order=2)
        model.fix(0, ("x", "y"))
        model.add_nodal_load(4, fx=2.0, moment=0.5)
    else:
        model = flying_beam(6) if which == "flying" else pinned_model(rng)
    integ = vectorised(integrator)
    fast, ref = Assembly(model), reference_assembly(model)
    q, v = model.initial_state()
    v[fast.free] = rng.normal(0, 0.5, fast.free.size)
    state = integ.init(ref, State(0.0, q, v))
    for s_fast, i_fast, s_ref, i_ref in paired_steps(integ, fast, ref, state, 0.05, 4):
        assert_steps_agree(
            s_fast, i_fast, s_ref, i_ref, ("work", "dissipation_alpha", "dissipation_beta", "work_reactions")
        )
    assert i_fast.newton.iterations > 1


def test_compiled_step_reports_newton_failure_like_the_python_step():
    model = flying_beam(10)
    few = reissner.NewtonOptions(max_iterations=1, continuation=False)
    for asm in (Assembly(model), reference_assembly(model)):
        q, v = model.initial_state()
        with pytest.raises(reissner.NewtonFailure, match="did not converge in 1 iterations") as err:
            reissner.EnergyConserving().step(asm, State(0.0, q, v), 0.5, few)
        assert len(err.value.info.residuals) == 2


def test_a_subclass_that_changes_the_physics_runs_its_own_step():
    """A subclass that does not declare a kernel of its own gets no compiled form: its overridden methods
    are what runs (here a heavier inertia), in simulate and in step."""

    class Heavier(reissner.EnergyDecaying):
        def internal(self, assembly, qn, q, tangent):
            f, K, out = super().internal(assembly, qn, q, tangent)
            return 1.5 * f, (None if K is None else 1.5 * K), out

    model = flying_beam(6)
    asm = Assembly(model)
    assert Heavier(0.1, 0.1).compiled(asm) is None
    assert reissner.EnergyDecaying(0.1, 0.1).compiled(asm) is not None
    kw = dict(dt=0.05, t_end=0.5)
    heavy = reissner.simulate(model, Heavier(0.1, 0.1), **kw)
    plain = reissner.simulate(model, reissner.EnergyDecaying(0.1, 0.1), **kw)
    assert heavy.info["batched_steps"] == 0 and plain.info["batched_steps"] == 10
    assert np.abs(heavy.q[-1] - plain.q[-1]).max() > 1e-3


@pytest.mark.parametrize("integrator", COMPILED_SCHEMES, ids=repr)
def test_chunks_of_one_step_give_the_chunked_results(integrator):
    """The compiled loop in chunks of 256 and of 1 step (``batched=False``) is the same computation."""
    kw = dict(dt=0.05, t_end=1.0, save_every=3)
    a = reissner.simulate(flying_beam(6), integrator, **kw)
    b = reissner.simulate(flying_beam(6), integrator, batched=False, **kw)
    assert a.info["batched_steps"] == b.info["batched_steps"] == 20
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.energy_balance_residual, b.energy_balance_residual)


# ------------------------------------------------------------------- a scheme defined in a test file
# The θ-method Δq = Δt[(1 − θ) v_n + θ v_{n+1}], M Δv/Δt + f_int(q_n + θΔq) = f_ext(t_n + θΔt): the
# vectorised step on TwoPointScheme's interface and three compiled kernels over the same model, Newton
# and loop (θ = ½ is the plain mid-point rule); the compiled unknown is Δq, the mid-point family's.


@njit(error_model="numpy")
def _evaluate_theta(m, w, s, c, need):
    theta = 0.5 + s.par[1]
    dt = c[0]
    qn, vn = s.state[QN], s.state[VN]
    u, dq, dv, fint = w.v[U], w.v[DQ], w.v[DV], w.v[FINT]
    inertia, full, load = w.v[INERTIA], w.v[FULL], w.v[AUX]
    fabs = w.v[ABS_F]  # the sums of the absolute values of R's terms: its round-off floor
    gather_free(m, w.x, dq)
    for g in range(qn.shape[0]):
        dv[g] = (dq[g] / dt - vn[g]) / theta
        fint[g] = 0.0
        inertia[g] = m.pmass[g] * dv[g]
        fabs[g] = 0.0
    mc = 1.0 / (theta * dt * dt)
    if need:
        begin_matrix(m, w.ab, mc)
    on = need or not need
    # f_int at q_n + θΔq: the displacements u_n + θΔq, tangent θ K
    add_beams_u(
        m, w, u, dq, theta, 0.0, 0.0, 1.0, theta, mc, dv, fint, inertia, fabs, w.el[0], w.el[3], need, on
    )  # fmt: skip
    add_springs_u(m, w.ab, qn, s.state[QLO], dq, theta, theta, fint, fabs, need)
    for g in range(qn.shape[0]):
        full[g] = inertia[g] / dt + fint[g] - load[g]
        fabs[g] += m.mabs[g] * (abs(dq[g]) / dt + abs(vn[g])) / (theta * dt) + abs(load[g])
    # no energy identity: energy test off (a runtime False)
    return residual_norms(
        m, full, w.rhs, inertia, 1.0 / dt, fint, 1.0, load, 1.0, load, 1.0, fabs, dq, not on, c
    )


@njit(error_model="numpy")
def _chunk_theta(m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec):
    return drive(
        predict_two_point, _evaluate_theta, finish_two_point,
        m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec,
    )  # fmt: skip


class ThetaMethod(TwoPointScheme):
    name = "theta-method"
    kernel = _chunk_theta

    def __init__(self, theta: float = 0.6):
        self.theta = float(theta)
        self.kinematic_beta = self.theta - 0.5  # Δq = Δt (v_m + β Δv)
        self.load_fractions = (self.theta,)

    def kernel_parameters(self) -> tuple:
        return (0.0, self.kinematic_beta)

    def internal(self, assembly, qn, q, tangent):
        f, out = assembly.internal(qn + self.theta * (q - qn), tangent)
        return f, (None if out.tangent is None else self.theta * out.tangent), out

    def load(self, assembly, t, dt):
        return assembly.external_force(t + self.theta * dt)

    def follower_points(self, t, dt):
        return ((t + self.theta * dt, self.theta, 1.0),)


def test_a_scheme_defined_in_a_test_runs_through_simulate():
    model = pinned_model(np.random.default_rng(3))
    kw = dict(dt=0.02, t_end=0.4)
    fast = reissner.simulate(model, ThetaMethod(0.6), **kw)
    assert fast.info["batched_steps"] == 20
    slow_scheme = type("ThetaVectorised", (ThetaMethod,), {})(0.6)  # a subclass declares no kernel
    slow = reissner.simulate(model, slow_scheme, **kw)
    assert slow.info["batched_steps"] == 0
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-11 * np.abs(slow.q).max())
    # θ = ½ is the mid-point rule
    half = reissner.simulate(model, ThetaMethod(0.5), **kw)
    mid = reissner.simulate(model, reissner.Midpoint(), **kw)
    np.testing.assert_allclose(half.q, mid.q, rtol=0, atol=1e-11 * np.abs(mid.q).max())
