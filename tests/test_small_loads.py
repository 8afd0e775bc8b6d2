"""A load below the residual's round-off floor still moves the structure: the floor stops Newton only after
a correction (the linear solve resolves what the residual test would take for round-off).

The compiled steps of the mid-point and Newmark families solve for the increment Δq and carry the
compensation q_lo of the positions (TwoSum), their strains formed from the displacements: a motion far
below ε|x| is resolved (docs/robustness.md, "Small loads"); so does energy-momentum, whose unknown is the
increment. energy-decaying-2, whose unknown is still q_{n+1}, resolves the step's motion to ε|x| only."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reissner
from reissner.assembly import Assembly
from reissner.integrators import State
from reissner.solvers.driver import two_sum
from reissner.solvers.linear import LinearSystem
from reissner.solvers.newton import NewtonOptions, newton_solve

E, RHO, B = 2.1e11, 7850.0, 0.01  # steel, 10 × 10 mm
STEEL = reissner.Section(
    EA=E * B * B, GA=E / 2.6 * B * B * 5 / 6, EI=E * B**4 / 12, rhoA=RHO * B * B, rhoI=RHO * B**4 / 12
)
PULSE = 5e-3  # s
EPS = np.finfo(float).eps
MIDPOINT_FAMILY = ["energy-conserving", "energy-decaying", "gams-viscous", "midpoint", "trapezoidal"]
COMPENSATED = MIDPOINT_FAMILY + ["newmark", "hht", "generalized-alpha"]


def pushed_bar(force: float, n: int = 1000) -> reissner.Model:
    """A free steel bar (1 m) pushed along its axis by ``force`` (N) at one end for 5 ms."""
    m = reissner.Model("pushed steel bar")
    a = m.add_member((0.0, 0.0), (1.0, 0.0), n, STEEL)
    m.add_nodal_load(a.end, fx=-force, time_function=reissner.RectangularPulse(t_start=0.0, t_end=PULSE))
    return m


def impulse_error(scheme: str, force: float, n: int) -> tuple[float, float]:
    """(|P_x + F·5 ms| / (F·5 ms), mean Newton iterations) of the pushed bar after 6 ms."""
    r = reissner.simulate(
        pushed_bar(force, n), reissner.make_integrator(scheme), dt=1e-5, t_end=6e-3, save_every=600
    )
    assert r.status == "completed"
    return abs(r.momentum_x[-1] + force * PULSE) / (force * PULSE), r.info["newton_iterations_mean"]


@pytest.mark.parametrize("force", [1e-4, 1e-8])
@pytest.mark.parametrize("scheme", COMPENSATED + ["energy-momentum"])
def test_the_bar_gets_its_impulse_to_1e_9(scheme, force):
    # Before the increment unknown and the compensated configuration: 8e-6 at 1e-4 N, and at 1e-8 N the
    # bar did not move at all (P = 0): q stores a step's motion to ε|x| only, the strains to ε|x|/L.
    err, its = impulse_error(scheme, force, 1000)
    assert its >= 1.0
    assert err <= 1e-9


def test_the_scheme_on_q_n_plus_1_resolves_a_tenth_of_a_millinewton():
    # The old floor (8ε max(EA, GA, EI/L²)/L (|x| + ℓ) ≈ 0.6 N here) took this load for round-off: 0 Newton
    # iterations per step and P = 0. energy-decaying-2's unknown is q_{n+1}: the impulse is limited by the
    # resolution of q (ε|x| per step).
    err, its = impulse_error("energy-decaying-2", 1e-4, 1000)
    assert its >= 1.0
    assert err <= 1e-4


def test_the_bar_of_10_000_elements_gets_its_impulse_to_1e_9():
    # 7.7e-12 measured (≈ 6 s)
    err, _ = impulse_error("energy-conserving", 1e-8, 10_000)
    assert err <= 1e-9


def pushed_by_hand(scheme: str, force: float, n: int) -> tuple[float, float]:
    """(P_x (kg m/s), tip displacement (m): (q − q0) + q_lo of the pushed end's x) after 6 ms of the
    pushed bar, stepped by hand (the State carries q_lo)."""
    model = pushed_bar(force, n)
    asm = Assembly(model)
    integrator = reissner.make_integrator(scheme)
    q0, v0 = model.initial_state()
    state = integrator.init(asm, State(0.0, q0.copy(), v0))
    dt = 1e-5
    for k in range(600):
        if (
            k == 500
        ):  # the pulse ends on this node: the Newmark family's accelerations jump (as simulate does)
            state = integrator.at_jump(asm, state)
        state, _ = integrator.step(asm, state, dt, NewtonOptions())
        state = State((k + 1) * dt, state.q, state.v, state.extra)
    px = float((asm.mass @ state.v)[asm.node_dofs[:, 0]].sum())
    tip = asm.node_dofs[-1, 0]
    return px, float((state.q[tip] - q0[tip]) + state.extra["q_lo"][tip])


@pytest.mark.parametrize("scheme", COMPENSATED)
def test_momentum_and_displacement_scale_with_the_load(scheme):
    # 1e-17 N … 10 N: the axial push is linear (Γ₁ = u′ exactly without rotation), so P and u scale
    # with F; the smallest moves the tip by ~1e-22 m, 1e-6 ε of its position.
    reference = 1e-5  # N
    scales = 10.0 ** np.arange(-12, 7, 3)
    p, u = np.transpose([pushed_by_hand(scheme, reference * f, 200) for f in scales])
    np.testing.assert_allclose(-p / (reference * scales), PULSE, rtol=1e-9)
    np.testing.assert_allclose(u / scales, u[-1] / scales[-1], rtol=1e-6)
    assert u[-1] < 0.0


@pytest.mark.parametrize("force", [1e-8, 1.0])
def test_the_energy_balance_closes_at_any_load_size(force):
    # T, V from the compensated state, the work from Δq: the balance at ~3e-15 of an energy scale ∝ F²
    r = reissner.simulate(
        pushed_bar(force, 200), reissner.EnergyConserving(), dt=1e-5, t_end=6e-3, save_every=100
    )
    assert r.energy_scale == pytest.approx(1.593e-5 * force**2, rel=1e-3)
    assert np.abs(r.energy_balance_residual).max() <= 1e-12 * r.energy_scale


@settings(max_examples=60, deadline=None)
@given(
    x0=st.floats(-1e3, 1e3, allow_nan=False),
    d=st.floats(1e-22, 1e-2) | st.floats(-1e-2, -1e-22),
    k=st.integers(1, 3000),
)
def test_twosum_keeps_the_sum_of_many_increments_exact(x0, d, k):
    # The compensated update of the mid-point and Newmark families' finish: (q, q_lo) ← TwoSum(q, Δq + q_lo).
    hi, lo = x0, 0.0
    for _ in range(k):
        hi, lo = two_sum(hi, d + lo)
    exact = Fraction(x0) + k * Fraction(d)
    err = abs(Fraction(hi) + Fraction(lo) - exact)
    # per step the rounding of Δq + q_lo: ε/2 (|Δq| + ulp(q)/2)
    assert err <= k * EPS * (abs(d) + EPS * (abs(float(exact)) + abs(x0)))


def test_the_plain_sum_drifts_where_the_compensated_one_does_not():
    hi, lo, plain = 1.0, 0.0, 1.0
    for _ in range(1000):
        hi, lo = two_sum(hi, 1e-17 + lo)
        plain += 1e-17
    assert plain == 1.0  # each increment below ε/2: the plain sum never moves
    assert abs((hi - 1.0) + lo - 1e-14) <= 1e-14 * 1e-12


def test_a_resume_keeps_the_compensation_bitwise(tmp_path):
    from reissner.analysis.checkpoint import Checkpoint

    model = pushed_bar(1e-8, 20)
    kw = dict(dt=1e-5, t_end=2e-4, save_every=10)
    whole = reissner.simulate(model, reissner.EnergyConserving(), **kw)
    ckpt = tmp_path / "run.ckpt"
    calls = iter(range(10**6))
    first = reissner.simulate(
        model, reissner.EnergyConserving(), checkpoint=ckpt, should_stop=lambda: next(calls) == 9, **kw
    )
    assert first.status == "interrupted"
    saved = Checkpoint.load(ckpt)
    assert np.any(saved.extra["q_lo"] != 0.0)  # the motion, far below ε|x|, lives in q_lo
    rest = reissner.simulate(model, reissner.EnergyConserving(), resume=saved, **kw)
    np.testing.assert_array_equal(rest.momentum_x[-1], whole.momentum_x[-1])
    np.testing.assert_array_equal(rest.resultants[-1], whole.resultants[-1])
    assert abs(whole.momentum_x[-1] + 1e-8 * 2e-4) <= 1e-9 * 1e-8 * 2e-4


def test_newton_corrects_once_before_the_floor_may_stop_it():
    # R(x) = A x − b with |b| far below the floor: the residual test alone would accept x = 0
    a = np.array([[4.0, 1.0], [1.0, 3.0]])
    b = np.array([1e-9, -2e-9])
    system = LinearSystem(np.array([[0, 1]]), 2, method="sparse")

    def fun(x, need):
        fun.round_off = (1.0, 0.0, 0.0)  # a floor of 1 N
        return a @ x - b, system.assemble(a[None]) if need else None, float(np.abs(b).max())

    x, info = newton_solve(fun, np.zeros(2), system, NewtonOptions())
    assert info.iterations == 1
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-12)
