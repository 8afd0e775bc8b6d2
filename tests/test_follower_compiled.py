"""Follower loads on the compiled path of every scheme: the compiled step against the vectorised step with
the numpy reference element (to 1e-12, same Newton iterations), each scheme's follower tangent against
finite differences, the energy identities closed by the applied load's work, and the exact impulse of a
follower pulse whose jumps lie on time nodes."""

import copy

import numpy as np
import pytest

import reissner
from oracle import reference_assembly
from reissner.assembly import Assembly
from reissner.integrators import State
from reissner.model.library import flying_beam

from conftest import SCHEMES, assert_step_tangent, assert_steps_agree, paired_steps, pinned_model

#: schemes with an exact energy identity E_{n+1} − E_n = W − D
ENERGY_EXACT = [
    s for s in SCHEMES if type(s).__name__ in {"EnergyConserving", "EnergyDecaying", "GamsViscous"}
]
ENERGY_EXACT += [s for s in SCHEMES if type(s).__name__ in {"EnergyMomentum", "EnergyDecaying2"}]


def with_followers(model: reissner.Model, tip: int) -> reissner.Model:
    """Two follower loads on one node (a smooth and a pulsed time function) and one on another."""
    model.add_follower_load(tip, fx=3.0, fy=-5.0, time_function=reissner.Sine(frequency=1.0))
    model.add_follower_load(tip, fx=-1.0, fy=2.0, time_function=reissner.RectangularPulse(0.0, 0.12))
    model.add_follower_load(2, fx=-2.0, fy=1.0)
    return model


def follower_models(rng, which: str) -> reissner.Model:
    if which == "flying":
        return with_followers(flying_beam(6), 6)
    m = pinned_model(rng)  # pinned: constrained dofs, a point mass, gravity and a dead load
    return with_followers(m, m.n_nodes - 1)


@pytest.mark.parametrize("integrator", SCHEMES, ids=repr)
@pytest.mark.parametrize("which", ["flying", "pinned"])
def test_compiled_step_with_follower_loads_agrees_with_the_vectorised_step(rng, integrator, which):
    """Same iterates to round-off and the same Newton iteration counts (so the compiled follower tangent
    is the vectorised one), work, reactions and dissipation to 1e-12."""
    model = follower_models(rng, which)
    fast = Assembly(model)
    ref = reference_assembly(model)
    q, v = model.initial_state()
    v[fast.free] = rng.normal(0, 0.5, fast.free.size)
    state = integrator.init(ref, State(0.0, q, v))
    newton = reissner.NewtonOptions()
    assert integrator.compiled_step(fast, integrator.init(fast, state), 0.05, newton) is not None
    assert integrator.compiled_step(ref, state, 0.05, newton) is None
    names = ("work", "work_reactions", "dissipation_alpha", "dissipation_beta")
    for s_fast, i_fast, s_ref, i_ref in paired_steps(integrator, fast, ref, state, 0.05, 6):
        assert_steps_agree(s_fast, i_fast, s_ref, i_ref, names=names)
    assert abs(i_ref.work) > 0.0


def _perturbed_state(rng, model, asm):
    q, v = model.initial_state()
    q[asm.free] += rng.normal(0, 0.05, asm.free.size)
    rot = asm.node_dofs[:, 2]
    q[rot] = rng.uniform(-2.0, 2.0, rot.size)
    v[asm.free] = rng.normal(0, 1.0, asm.free.size)
    return q, v


@pytest.mark.parametrize("integrator", SCHEMES, ids=repr)
def test_step_tangent_with_follower_loads_matches_finite_differences(rng, integrator):
    model = follower_models(rng, "pinned")
    asm = Assembly(model)
    q, v = _perturbed_state(rng, model, asm)
    dt = 0.05
    state = integrator.init(asm, State(0.04, q, v))
    fun = integrator.residual(asm, state, dt)
    free = asm.free
    system = asm.system
    if isinstance(integrator, reissner.EnergyMomentum):
        x = dt * v[free] + rng.normal(0, 0.02, free.size)  # (Δr, w)
    elif isinstance(integrator, reissner.EnergyDecaying2):
        system, _ = integrator.stage_system(asm)
        x = np.empty(2 * free.size)
        x[0::2] = q[free] + 0.5 * dt * v[free] + rng.normal(0, 0.02, free.size)
        x[1::2] = q[free] + dt * v[free] + rng.normal(0, 0.02, free.size)
    else:
        x = q[free] + dt * v[free] + rng.normal(0, 0.02, free.size)
    assert_step_tangent(fun, system, x, h=1e-6)


def vectorised(integrator):
    """A copy of ``integrator`` of a subclass that declares no kernel: it runs the vectorised step."""
    cls = type(integrator)
    out = copy.copy(integrator)
    out.__class__ = type(f"Vectorised{cls.__name__}", (cls,), {})
    return out


def spinning_beam_with_follower_load() -> reissner.Model:
    """A free beam, spinning, with a follower force at its tip that turns with the tip section."""
    m = reissner.Model("spinning beam with a follower load")
    sec = reissner.Section(EA=1e4, GA=1e4, EI=100.0, rhoA=1.0, rhoI=10.0)
    b = m.add_member((0.0, 0.0), (3.0, 0.5), 6, sec)
    m.set_initial_velocity(b.start, vx=0.2, vy=-0.3, omega=0.5)
    m.set_initial_velocity(b.end, vx=0.6, vy=0.4, omega=0.8)
    m.add_follower_load(b.end, fx=4.0, fy=30.0, time_function=reissner.Sine(frequency=0.7))
    m.add_follower_load(b.start, fx=-20.0, fy=5.0, time_function=reissner.RectangularPulse(0.0, 0.5))
    return m


@pytest.mark.parametrize("integrator", ENERGY_EXACT, ids=repr)
def test_energy_identity_closes_with_the_applied_follower_load_work(integrator):
    model = spinning_beam_with_follower_load()
    r = reissner.simulate(
        model, integrator, dt=0.02, t_end=1.0, newton=reissner.NewtonOptions(rtol=1e-12), batched=True
    )
    assert r.status == "completed"
    assert r.info["batched_steps"] == r.info["steps_done"] == 50  # all on the compiled path
    scale = max(np.abs(r.energy_total).max(), np.abs(r.work_external).max())
    assert np.abs(r.work_external).max() > 0.1 * np.abs(r.energy_total).max()  # the loads do real work
    assert np.abs(r.energy_balance_residual).max() <= 1e-8 * scale
    # and the same run on the vectorised path
    ref = reissner.simulate(
        model, vectorised(integrator), dt=0.02, t_end=1.0, newton=reissner.NewtonOptions(rtol=1e-12)
    )
    assert ref.info["batched_steps"] == 0
    np.testing.assert_allclose(r.q, ref.q, rtol=0, atol=1e-10 * np.abs(ref.q).max())
    np.testing.assert_allclose(r.work_external, ref.work_external, rtol=0, atol=1e-10 * scale)


@pytest.mark.parametrize("integrator", SCHEMES, ids=repr)
def test_follower_pulse_with_jumps_on_time_nodes_gives_the_exact_impulse(integrator):
    """A follower pulse on a node whose rotation is held (its direction fixed) from t = 0.125 to 0.375 s
    with Δt = 1/16 s: each scheme's load times take the pulse's limits from inside the steps, so the
    change of linear momentum is the impulse F₀·0.25 s (no other force acts in x, y)."""
    m = reissner.Model("held tip")
    sec = reissner.Section(EA=1e3, GA=1e3, EI=10.0, rhoA=1.0, rhoI=0.5)
    b = m.add_member((0.0, 0.0), (2.0, 0.0), 4, sec)
    m.fix(b.end, "theta")
    m.set_initial_velocity(b.start, omega=0.3)
    F0 = np.array([2.0, -3.0])
    m.add_follower_load(b.end, fx=F0[0], fy=F0[1], time_function=reissner.RectangularPulse(0.125, 0.375))
    r = reissner.simulate(
        m, integrator, dt=0.0625, t_end=0.5, newton=reissner.NewtonOptions(rtol=1e-12), batched=True
    )
    assert r.info["batched_steps"] == r.info["steps_done"] == 8
    dP = np.array([r.momentum_x[-1] - r.momentum_x[0], r.momentum_y[-1] - r.momentum_y[0]])
    np.testing.assert_allclose(dP, 0.25 * F0, rtol=0, atol=1e-10)
    # the held direction: the same motion as the dead load
    d = reissner.Model("held tip, dead load")
    bd = d.add_member((0.0, 0.0), (2.0, 0.0), 4, sec)
    d.fix(bd.end, "theta")
    d.set_initial_velocity(bd.start, omega=0.3)
    d.add_nodal_load(bd.end, fx=F0[0], fy=F0[1], time_function=reissner.RectangularPulse(0.125, 0.375))
    rd = reissner.simulate(d, integrator, dt=0.0625, t_end=0.5, newton=reissner.NewtonOptions(rtol=1e-12))
    np.testing.assert_allclose(r.q, rd.q, rtol=0, atol=1e-10 * np.abs(rd.q).max())


@pytest.mark.parametrize("integ", [reissner.Newmark(), reissner.GeneralizedAlpha(1.0)], ids=repr)
def test_trapezoidal_members_of_the_newmark_family_reproduce_the_trapezoidal_rule_with_follower_loads(integ):
    """Follower loads enter the Newmark family as its dead loads do: Newmark(¼, ½) and generalized-α with
    ρ∞ = 1 take the trapezoidal rule's steps (and its work quadrature) with them too."""
    model = spinning_beam_with_follower_load()
    kw = dict(dt=0.02, t_end=1.0, newton=reissner.NewtonOptions(rtol=1e-12))
    trap = reissner.simulate(model, reissner.Trapezoidal(), **kw)
    r = reissner.simulate(model, integ, **kw)
    np.testing.assert_allclose(r.q, trap.q, rtol=0, atol=1e-8 * np.abs(trap.q).max())
    np.testing.assert_allclose(r.work_external, trap.work_external, rtol=0, atol=1e-7 * trap.energy_scale)
