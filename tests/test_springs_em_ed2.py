"""Springs in the energy–momentum (EM) and second-order energy-decaying (ED2) schemes: the compiled steps
against the vectorised ones, the tangents, the exact energy identities (with the springs' share of ED2's
D_α), P and H of EM under a spring between two rotations, and the springs' discrete identities on random
states."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reissner
from oracle import reference_assembly
from reissner.assembly import Assembly
from reissner.elements.spring import SpringData, ed2_spring_force, em_spring_force, spring_energy
from reissner.integrators import EnergyDecaying2, EnergyMomentum, State
from reissner.model.timefunctions import Sine

from conftest import assert_step_tangent, assert_steps_agree, paired_steps, random_model

NAMES = ("work", "work_reactions", "dissipation_alpha", "dissipation_beta")


def free_model(rng):
    """A free random chain with every kind of spring: between two rotations, grounded on y and on θ,
    between two x."""
    m = random_model(rng, n_elements=6)
    m.add_spring(0, "theta", 3.0, other=5)
    m.add_spring(6, "y", 40.0)
    m.add_spring(2, "theta", 7.0)
    m.add_spring(1, "x", 20.0, other=4)
    return m


def driven_model(rng):
    """A pinned chain whose rotation at node 0 is prescribed, with springs on that constrained rotation
    (to node 3's) and on a hinge across node 4: springs with a constrained dof and reactions that work."""
    m = reissner.Model("driven chain with springs")
    sec = reissner.Section(EA=150.0, GA=60.0, EI=3.0, rhoA=1.0, rhoI=0.5)
    a = m.add_member((0.0, 0.0), (2.0, 0.4), 4, sec)
    h = m.add_hinge(a.end)
    b = m.add_member((2.0, 0.4), (3.0, 0.2), 2, sec, start_node=h)
    m.pin(a.start)
    m.prescribe(a.start, "theta", Sine(frequency=1.5), value=0.6)
    m.add_spring(a.start, "theta", 4.0, other=3)
    m.add_spring(a.end, "theta", 2.5, other=h)
    m.add_spring(b.end, "y", 30.0)
    m.add_point_mass(b.end, mass=0.3, rotary_inertia=0.02)
    return m


MODELS = {"free": free_model, "driven": driven_model}
SCHEMES = {"em": lambda: EnergyMomentum(), "ed2": lambda: EnergyDecaying2(0.1, 0.05)}


def start(rng, model, asm):
    q, v = model.initial_state()
    v[asm.free] = rng.normal(0, 0.8, asm.free.size)
    q[asm.constrained] = asm.constrained_values(0.0)
    return State(0.0, q, v)


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("which", list(MODELS))
def test_compiled_step_agrees_with_the_vectorised_step(rng, which, scheme):
    model = MODELS[which](rng)
    fast, ref = Assembly(model), reference_assembly(model)
    assert fast.has_springs
    integ = SCHEMES[scheme]()
    state = integ.init(ref, start(rng, model, fast))
    assert integ.compiled(fast) is not None
    assert integ.compiled_step(fast, state, 0.05, reissner.NewtonOptions()) is not None
    n = 0
    for s_fast, i_fast, s_ref, i_ref in paired_steps(integ, fast, ref, state, 0.05, 6):
        n += 1
        assert_steps_agree(s_fast, i_fast, s_ref, i_ref, NAMES)
        if which == "driven":
            assert abs(i_ref.work_reactions) > 1e-6
    assert n == 6


@pytest.mark.parametrize("which", list(MODELS))
def test_vectorised_tangents_match_central_differences(rng, which):
    model = MODELS[which](rng)
    asm = reference_assembly(model)
    state = start(rng, model, asm)
    state.q[asm.node_dofs[:, 2]] += rng.normal(0, 0.4, model.n_nodes) * (
        ~np.isin(asm.node_dofs[:, 2], asm.constrained)
    )
    free, dt = asm.free, 0.1
    fun = EnergyMomentum().residual(asm, state, dt)
    assert_step_tangent(fun, asm.system, dt * state.v[free] + rng.normal(0, 0.05, free.size))
    integ = EnergyDecaying2(0.1, 0.05)
    fun = integ.residual(asm, state, dt)
    X = np.empty(2 * free.size)
    X[0::2] = state.q[free] + 0.5 * dt * state.v[free]
    X[1::2] = state.q[free] + dt * state.v[free]
    assert_step_tangent(fun, integ.stage_system(asm)[0], X + rng.normal(0, 0.02, X.size))


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("make", [Assembly, reference_assembly], ids=["compiled", "reference"])
def test_energy_identity_closes_with_the_springs(rng, make, scheme):
    """E_{n+1} − E_n = work + reaction work − D_α − D_β to 1e-10 of E, stiff springs included; for ED2 the
    springs' share of D_α is needed for it to close."""
    model = driven_model(rng)
    model.add_spring(2, "theta", 300.0, other=5)
    asm = make(model)
    integ = SCHEMES[scheme]()
    s = integ.init(asm, start(rng, model, asm))

    def energy(x):
        return asm.kinetic_energy(x.v) + asm.strain_energy(x.q)

    for _ in range(8):
        s1, info = integ.step(asm, s, 0.08, reissner.NewtonOptions(rtol=1e-13))
        supplied = info.work + info.work_reactions - info.dissipation_alpha - info.dissipation_beta
        assert abs(energy(s1) - energy(s) - supplied) <= 1e-10 * energy(s)
        if scheme == "ed2":
            assert info.dissipation_alpha > 0.0
        s = s1


def two_node_rotational(rng):
    """A free beam whose only spring joins two rotations (an invariant under rigid motion)."""
    m = random_model(rng, n_elements=5)
    m.add_spring(0, "theta", 25.0, other=5)
    return m


def test_em_keeps_p_and_h_with_a_spring_between_two_rotations(rng):
    """The compiled loop (simulate) and the vectorised step (numpy kernel) over 20 steps: P, H and E to
    1e-10, with the spring holding a sizeable share of the energy."""
    model = two_node_rotational(rng)
    _, v = model.initial_state()
    v[:] = rng.normal(0, 1.0, v.size)
    for n in range(model.n_nodes):
        model.set_initial_velocity(n, vx=v[3 * n], vy=v[3 * n + 1], omega=3.0 * v[3 * n + 2])
    newton = reissner.NewtonOptions(rtol=1e-13)
    r = reissner.simulate(model, EnergyMomentum(), dt=0.05, t_end=1.0, newton=newton)
    assert r.status == "completed" and r.info["batched_steps"] == 20
    asm = reference_assembly(model)
    s = State(0.0, *model.initial_state())
    measured = []
    for _ in range(21):
        P = asm.momenta(s.q, s.v)
        measured.append((*P, asm.kinetic_energy(s.v) + asm.strain_energy(s.q)))
        s, _ = EnergyMomentum().step(asm, s, 0.05, newton)
    series = {
        "compiled": [getattr(r, n) for n in ("momentum_x", "momentum_y", "angular_momentum", "energy_total")],
        "vectorised": np.array(measured).T,
    }
    for path, values in series.items():
        for name, x in zip(("P_x", "P_y", "H", "E"), values, strict=True):
            assert np.ptp(x) <= 1e-10 * max(1.0, np.abs(x).max()), (path, name)
    k = model.springs[0].stiffness
    qf = r.q[-1]
    assert 0.5 * k * (qf[0, 2] - qf[5, 2]) ** 2 > 1e-3 * r.energy_total[0]  # the spring works


def test_em_grounded_rotational_spring_changes_h_by_its_moment(rng):
    """A grounded rotational spring exerts a net moment: ΔH = −Δt f_θ exactly (its force conjugate to w)."""
    model = random_model(rng, n_elements=4)
    model.add_spring(2, "theta", 40.0)
    asm = reference_assembly(model)
    integ = EnergyMomentum()
    s = start(rng, model, asm)
    dt = 0.05
    g = asm.node_dofs[2, 2]
    for _ in range(5):
        s1, _ = integ.step(asm, s, dt, reissner.NewtonOptions(rtol=1e-13))
        x = integ.unknowns(asm, s1.q - s.q, np.arange(asm.n_dofs))
        sp = asm.spring_groups[0]
        f = em_spring_force(sp, s.q[sp.dofs], x[sp.dofs], np.ones_like(sp.dofs, bool), False).force
        dH = asm.momenta(s1.q, s1.v)[2] - asm.momenta(s.q, s.v)[2]
        assert sp.dofs[0, 0] == g
        assert abs(dH + dt * f[0, 0]) <= 1e-10 * max(1.0, abs(dt * f[0, 0]))
        assert abs(f[0, 0]) > 1e-3
        s = s1


def test_models_with_springs_and_higher_order_elements_are_refused():
    m = reissner.Model("order 2 with a spring")
    sec = reissner.Section(EA=1e3, GA=1e3, EI=10.0, rhoA=1.0, rhoI=0.1)
    b = m.add_member((0.0, 0.0), (1.0, 0.0), 2, sec, order=2)
    m.add_spring(b.end, "theta", 5.0)
    for integ in (EnergyMomentum(), EnergyDecaying2()):
        with pytest.raises(ValueError, match="order 1"):
            reissner.simulate(m, integ, dt=0.01, t_end=0.02)


def _spring_data(two: bool, k: np.ndarray, ref: np.ndarray) -> SpringData:
    n = k.size
    dofs = np.arange(2 * n).reshape(n, 2) if two else np.arange(n).reshape(n, 1)
    q_ref = ref[: dofs.size]
    return SpringData.from_table(dofs, k, q_ref)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    two=st.booleans(),
    rot=st.booleans(),
    scale=st.floats(0.01, 1.5),
)
def test_spring_forces_give_the_exact_energy_difference(seed, two, rot, scale):
    """EM: f·x = ΔV for random stiffnesses, states and (Cayley) increments, and a spring between two
    rotations has zero net moment; ED2: f_a·(q_a − q_n) + f_b·(q_b − q_a) = ΔV + α δuᵀKδu."""
    rng = np.random.default_rng(seed)
    n = 5
    k = 10.0 ** rng.uniform(-2, 3, n)
    sp = _spring_data(two, k, rng.normal(0, 2.0, 2 * n))
    width = sp.dofs.shape[1]
    qn = rng.normal(0, 3.0, (n, width))
    x = rng.normal(0, scale, (n, width)) * (4.0 if rot else 1.0)
    rot_e = np.full((n, width), rot)
    out = em_spring_force(sp, qn, x, rot_e, True)
    q1 = qn + out.dstrain
    dV = spring_energy(sp, q1) - spring_energy(sp, qn)
    work = np.einsum("ei,ei->e", out.force, x)
    size = k * (np.abs(qn).sum(1) + np.abs(q1).sum(1) + 1.0) ** 2
    assert np.all(np.abs(work - dV) <= 1e-12 * size)
    if two:
        assert np.all(np.abs(out.force.sum(axis=1)) <= 1e-12 * np.abs(out.force).max(initial=1.0))
    # EM tangent against central differences
    h = 1e-6
    for j in range(width):
        xp, xm = x.copy(), x.copy()
        xp[:, j] += h
        xm[:, j] -= h
        fd = (
            em_spring_force(sp, qn, xp, rot_e, False).force - em_spring_force(sp, qn, xm, rot_e, False).force
        ) / (2 * h)
        assert np.allclose(out.tangent[:, :, j], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max(initial=1.0))
    alpha = rng.uniform(0.0, 0.3)
    qa = qn + rng.normal(0, scale, qn.shape)
    qb = qa + rng.normal(0, scale, qn.shape)
    fa, fb, Kt, du = ed2_spring_force(sp, qn, qa, qb, alpha, True)
    work = np.einsum("ei,ei->e", fa, qa - qn) + np.einsum("ei,ei->e", fb, qb - qa)
    dV = spring_energy(sp, qb) - spring_energy(sp, qn)
    diss = alpha * np.einsum("ei,eij,ej->e", du, sp.stiffness_matrix, du)
    size = k * (np.abs(qn).sum(1) + np.abs(qa).sum(1) + np.abs(qb).sum(1) + 1.0) ** 2
    assert np.all(np.abs(work - dV - diss) <= 1e-12 * size)
    assert np.all(diss >= 0.0)
    # ED2 tangent: exact (the stage forces are linear)
    for j in range(2 * width):
        d = np.zeros((n, 2 * width))
        d[:, j] = 1.0
        fa2, fb2, _, _ = ed2_spring_force(sp, qn, qa + d[:, :width], qb + d[:, width:], alpha, False)
        col = np.concatenate([fa2 - fa, fb2 - fb], axis=1)
        assert np.allclose(Kt[:, :, j], col, rtol=0, atol=1e-9 * k.max())
