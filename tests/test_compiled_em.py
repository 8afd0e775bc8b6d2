"""The compiled energy–momentum step (kernels of reissner.integrators.energy_momentum in the compiled loop)
against the Python step with the numpy reference element; E, P and H of the compiled loop; chunks of one
step; the EC restart after a failed compiled Newton solve."""

import numpy as np
import pytest

import reissner
from oracle import reference_assembly
from reissner.assembly import Assembly
from reissner.integrators import EnergyMomentum, State
from reissner.model.library import flying_beam
from reissner.model.timefunctions import Sine

from conftest import assert_steps_agree, paired_steps, pinned_model, random_model

T_PULSE = 2.5


def driven_model(rng):
    """Random curved chain pinned at node 0 whose rotation there is prescribed (up to ±0.8 rad), with a
    clamped x at the tip: constrained rotation unknowns w = 2 tan(Δθ/2) ≠ 0 and reactions that work."""
    m = random_model(rng, n_elements=6)
    m.pin(0)
    m.prescribe(0, "theta", Sine(frequency=1.5), value=0.8)
    m.fix(m.n_nodes - 1, "x")
    m.add_point_mass(4, mass=0.3, rotary_inertia=0.02)
    return m


MODELS = {"flying": lambda rng: flying_beam(6), "pinned": pinned_model, "driven": driven_model}


@pytest.mark.parametrize("which", list(MODELS))
def test_compiled_step_agrees_with_python_step_and_numpy_kernel(rng, which):
    model = MODELS[which](rng)
    fast = Assembly(model)
    ref = reference_assembly(model)
    integ = EnergyMomentum()
    q, v = model.initial_state()
    v[fast.free] = rng.normal(0, 0.5, fast.free.size)
    q[fast.constrained] = fast.constrained_values(0.0)
    state = integ.init(ref, State(0.0, q, v))
    assert integ.compiled_step(fast, state, 0.05, reissner.NewtonOptions()) is not None
    assert integ.compiled_step(ref, state, 0.05, reissner.NewtonOptions()) is None
    n = 0
    for s_fast, i_fast, s_ref, i_ref in paired_steps(integ, fast, ref, state, 0.05, 6):
        n += 1
        assert_steps_agree(s_fast, i_fast, s_ref, i_ref)
        assert s_fast.t == s_ref.t
        assert np.all(i_fast.reactions[fast.free] == 0.0)
        assert i_fast.dissipation_alpha == i_fast.dissipation_beta == 0.0
        assert i_fast.newton.scale == pytest.approx(i_ref.newton.scale, rel=1e-12)
        if which == "driven":
            assert abs(i_ref.work_reactions) > 1e-6  # the prescribed rotation does work
    assert n == 6


@pytest.fixture(scope="module")
def b1_runs():
    kw = dict(dt=0.05, t_end=5.0)
    return (
        reissner.simulate(flying_beam(10), "energy-momentum", **kw),
        reissner.simulate(flying_beam(10), "energy-momentum", batched=False, **kw),
    )


def test_simulate_takes_the_compiled_loop_and_conserves_e_p_h(b1_runs):
    r, _ = b1_runs
    assert r.info["batched_steps"] == r.info["n_steps"] == 100
    k = r.time >= T_PULSE - 1e-12
    E, H = r.energy_total[k], r.angular_momentum[k]
    assert np.ptp(E) / E[0] <= 1e-10
    assert np.ptp(H) / np.abs(H).max() <= 1e-10
    assert np.abs(r.momentum_x[k] - 20.0).max() <= 1e-10 * 20
    assert np.abs(r.momentum_y[k]).max() <= 1e-10 * 20
    assert np.abs(r.energy_balance_residual).max() <= 1e-10 * r.energy_scale


def test_chunks_of_one_step_give_the_chunked_results(b1_runs):
    a, b = b1_runs
    assert a.info["batched_steps"] == b.info["batched_steps"] == 100
    for name in ("q", "v", "energy_total", "angular_momentum", "energy_balance_residual", "time"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_python_path_gives_the_same_run():
    """The compiled loop against manual Python steps (the numpy reference element) over a whole run."""
    model = flying_beam(6)
    r = reissner.simulate(model, EnergyMomentum(), dt=0.1, t_end=4.0, save_every=40)
    asm = reference_assembly(model)
    q, v = model.initial_state()
    state = State(0.0, q, v)
    for _ in range(40):
        state, _ = EnergyMomentum().step(asm, state, 0.1, reissner.NewtonOptions())
    assert r.info["batched_steps"] == 40
    np.testing.assert_allclose(r.q[-1].ravel(), state.q, rtol=0, atol=1e-10 * np.abs(state.q).max())


def test_guard_failure_of_the_compiled_solve_restarts_from_ec(caplog):
    """A violent state (5 % position noise, Δt = 0.15, stiff modes far from resolved): iterates of the
    compiled Newton solve cross an element's relative rotation guard, the compiled step fails with a
    non-finite residual, and the step restarts from the EC solution: the same iterations, the same
    states as the Python path, E and H exact."""
    rng = np.random.default_rng(0)
    m = reissner.Model("free-free random")
    sec = reissner.Section(EA=1e4, GA=1e4, EI=100.0, rhoA=1.0, rhoI=10.0)
    m.add_member((0.0, 0.0), (10.0, 0.0), 10, sec)
    fast, ref = Assembly(m), reference_assembly(m)
    s = np.linspace(0.0, 10.0, 11)
    q, _ = m.initial_state()
    amp = rng.uniform(0.5, 1.5)
    q[0::3] = 1.01 * s + rng.normal(0, 0.02, 11)
    q[1::3] = 1.01 * amp * np.sin(np.pi * s / 10) + rng.normal(0, 0.02, 11)
    q[2::3] = np.arctan(amp * np.pi / 10 * np.cos(np.pi * s / 10)) + rng.normal(0, 0.1, 11)
    v = rng.normal(0.0, 1.0, q.size)
    noise = np.random.default_rng(0)
    q[0::3] += noise.normal(0, 0.05, 11)
    q[1::3] += noise.normal(0, 0.05, 11)
    state = State(0.0, q, v)
    newton = reissner.NewtonOptions(rtol=1e-12)
    integ = EnergyMomentum()
    E, H = [], []
    restarts = 0
    with caplog.at_level("DEBUG", logger="reissner.integrators.energy_momentum"):
        for s_fast, i_fast, s_ref, _ in paired_steps(integ, fast, ref, state, 0.15, 24, newton):
            np.testing.assert_allclose(s_fast.q, s_ref.q, rtol=0, atol=1e-9 * np.abs(s_ref.q).max())
            restarts += any(np.isnan(r) for r in i_fast.newton.residuals)
            E.append(fast.kinetic_energy(s_fast.v) + fast.strain_energy(s_fast.q))
            H.append(fast.momenta(s_fast.q, s_fast.v)[2])
    assert restarts >= 2
    assert sum("EC restart" in rec.message for rec in caplog.records) >= 2 * restarts
    assert np.ptp(E) / E[0] <= 1e-10
    assert np.ptp(H) / np.abs(H).max() <= 1e-10
