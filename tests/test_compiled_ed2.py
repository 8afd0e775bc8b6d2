"""The compiled ED2 step (kernels of reissner.integrators.energy_decaying2 in the compiled loop, unknowns
(q_a, q_b) in the stage system) against the Python step with the numpy reference element; the energy
balance of the compiled loop; chunks of one step; models the kernels do not take."""

import numpy as np
import pytest

import reissner
from oracle import reference_assembly
from reissner.assembly import Assembly
from reissner.integrators import EnergyDecaying2, State
from reissner.model.library import flying_beam
from reissner.model.timefunctions import Sine

from conftest import assert_steps_agree, paired_steps, pinned_model

T_PULSE = 2.5


def prescribed_model(rng):
    """The pinned chain (conftest.pinned_model) with a prescribed rotation at node 0: constrained dofs
    whose reactions work, point masses and dead loads in one model."""
    m = pinned_model(rng)
    m.prescribe(0, "theta", Sine(frequency=2.0), value=0.2)
    return m


MODELS = {"flying": lambda rng: flying_beam(6), "pinned": prescribed_model}


@pytest.mark.parametrize("alpha, beta", [(0.05, 0.05), (0.2, 0.0)])
@pytest.mark.parametrize("which", list(MODELS))
def test_compiled_step_agrees_with_python_step_and_numpy_kernel(rng, which, alpha, beta):
    model = MODELS[which](rng)
    fast = Assembly(model)
    ref = reference_assembly(model)
    integ = EnergyDecaying2(alpha, beta)
    q, v = model.initial_state()
    v[fast.free] = rng.normal(0, 0.5, fast.free.size)
    q[fast.constrained] = fast.constrained_values(0.0)
    state = integ.init(ref, State(0.0, q, v))
    assert integ.compiled_step(fast, state, 0.05, reissner.NewtonOptions()) is not None
    assert integ.compiled_step(ref, state, 0.05, reissner.NewtonOptions()) is None
    n = 0
    for s_fast, i_fast, s_ref, i_ref in paired_steps(integ, fast, ref, state, 0.05, 6):
        n += 1
        assert_steps_agree(
            s_fast, i_fast, s_ref, i_ref, ("work", "work_reactions", "dissipation_alpha", "dissipation_beta")
        )
        assert s_fast.t == s_ref.t
        assert np.all(i_fast.reactions[fast.free] == 0.0)
        assert i_fast.newton.scale == pytest.approx(i_ref.newton.scale, rel=1e-12)
        assert i_ref.dissipation_alpha > 0.0
        assert (i_ref.dissipation_beta > 0.0) == (beta > 0.0)
        if which == "pinned":
            assert abs(i_ref.work_reactions) > 1e-6  # the prescribed rotation does work
    assert n == 6


def test_compiled_form_uses_the_stage_system():
    asm = Assembly(flying_beam(6))
    integ = EnergyDecaying2(0.1, 0.02)
    scheme = integ.compiled(asm)
    system, _ = integ.stage_system(asm)
    assert scheme.system is system and scheme.par == (0.1, 0.02) and scheme.load_fractions == (0.25, 0.75)
    rows = scheme.rows
    assert rows.shape == (2, asm.n_dofs) and rows.dtype == np.int64
    np.testing.assert_array_equal(np.sort(rows[:, asm.free].ravel()), np.arange(2 * asm.free.size))
    np.testing.assert_array_equal(rows[0, asm.free], system.band_dof[0::2])


@pytest.fixture(scope="module")
def b1_runs():
    kw = dict(dt=0.05, t_end=5.0)
    return (
        reissner.simulate(flying_beam(10), "energy-decaying-2", **kw),
        reissner.simulate(flying_beam(10), "energy-decaying-2", batched=False, **kw),
    )


def test_simulate_takes_the_compiled_loop_and_closes_the_energy_balance(b1_runs):
    r, _ = b1_runs
    assert r.info["batched_steps"] == r.info["n_steps"] == 100
    assert np.abs(r.energy_balance_residual).max() <= 1e-9 * r.energy_scale
    E = r.energy_total[r.time >= T_PULSE - 1e-12]
    assert np.all(np.diff(E) <= 0.0)
    assert E[-1] < E[0]
    assert np.all(np.diff(r.dissipation_alpha) >= 0) and np.all(np.diff(r.dissipation_beta) >= 0)


def test_chunks_of_one_step_give_the_chunked_results(b1_runs):
    a, b = b1_runs
    assert a.info["batched_steps"] == b.info["batched_steps"] == 100
    for name in (
        "q",
        "v",
        "time",
        "energy_total",
        "energy_balance_residual",
        "dissipation_alpha",
        "dissipation_beta",
        "work_external",
    ):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_python_path_gives_the_same_run():
    """The compiled loop against manual Python steps (the numpy reference element) over a whole run."""
    model = flying_beam(6)
    integ = EnergyDecaying2.from_rho_inf(0.5)
    r = reissner.simulate(model, integ, dt=0.1, t_end=4.0, save_every=40)
    asm = reference_assembly(model)
    q, v = model.initial_state()
    state = State(0.0, q, v)
    for _ in range(40):
        state, _ = integ.step(asm, state, 0.1, reissner.NewtonOptions())
    assert r.info["batched_steps"] == 40
    np.testing.assert_allclose(r.q[-1].ravel(), state.q, rtol=0, atol=1e-10 * np.abs(state.q).max())


def test_compiled_step_reports_newton_failure_like_the_python_step():
    model = flying_beam(10)
    few = reissner.NewtonOptions(max_iterations=1, continuation=False)
    for asm in (Assembly(model), reference_assembly(model)):
        q, v = model.initial_state()
        with pytest.raises(reissner.NewtonFailure, match="did not converge in 1 iterations") as err:
            EnergyDecaying2().step(asm, State(0.0, q, v), 0.5, few)
        assert len(err.value.info.residuals) == 2


def test_a_subclass_without_its_own_kernel_runs_its_python_step():
    class Slower(EnergyDecaying2):
        pass

    asm = Assembly(flying_beam(4))
    assert Slower().compiled(asm) is None
    assert EnergyDecaying2().compiled(asm) is not None
