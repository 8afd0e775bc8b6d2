"""Linear springs: grounded and across a hinge, in statics, dynamics (EC/ED accounting), modes, files."""

import numpy as np
import pytest

import reissner
from oracle import reference_assembly
from reissner.assembly import Assembly
from reissner.integrators import State

from conftest import assert_step_tangent, paired_steps

SEC = reissner.Section(EA=1e6, GA=1e6, EI=1e2, rhoA=1.0, rhoI=1e-2)


def cantilever(k=None, n=20, load=-1e-4):
    m = reissner.Model("cantilever on a spring")
    b = m.add_member((0.0, 0.0), (2.0, 0.0), n, SEC)
    m.fix(b.start)
    if k is not None:
        m.add_spring(b.end, "y", k)
    m.add_nodal_load(b.end, fy=load)
    return m, b


def test_grounded_spring_adds_its_stiffness_to_the_beam_tip_in_parallel():
    P = -1e-4  # small: the response is linear to ~1e-10
    m0, b = cantilever(None, load=P)
    d0 = reissner.solve_static(m0, n_steps=1).final[b.end, 1]
    k_beam = P / d0
    for k in (1.0, 37.5, 1e3):
        m, b = cantilever(k, load=P)
        d = reissner.solve_static(m, n_steps=1).final[b.end, 1]
        assert d == pytest.approx(P / (k + k_beam), rel=1e-7)


def hinged_cantilever(k_rot=None, P=-1e-4):
    m = reissner.Model("hinged cantilever")
    a = m.add_member((0.0, 0.0), (1.0, 0.0), 10, SEC, name="a")
    h = m.add_hinge(a.end)
    b = m.add_member((1.0, 0.0), (1.5, 0.0), 5, SEC, name="b", start_node=h)
    m.fix(a.start)
    if k_rot is not None:
        m.add_spring(a.end, "theta", k_rot, other=h)
    m.add_nodal_load(b.end, fy=P)
    return m, a, b, h


def test_rotational_spring_across_a_hinge_opens_by_moment_over_stiffness():
    P, k_rot, Lb = -1e-4, 2.0, 0.5
    m, a, b, h = hinged_cantilever(k_rot, P)
    q = reissner.solve_static(m, n_steps=1).final
    # the hinge carries the moment P·L_b: its two sides turn apart by P·L_b/k
    assert q[h, 2] - q[a.end, 2] == pytest.approx(P * Lb / k_rot, rel=1e-6)
    # … and the tip moves by that kink times L_b more than with a rigid joint
    rigid = reissner.Model("rigid")
    c = rigid.add_member((0.0, 0.0), (1.0, 0.0), 10, SEC)
    d = rigid.add_member((1.0, 0.0), (1.5, 0.0), 5, SEC, start_node=c.end)
    rigid.fix(c.start)
    rigid.add_nodal_load(d.end, fy=P)
    q_rigid = reissner.solve_static(rigid, n_steps=1).final
    assert q[b.end, 1] - q_rigid[d.end, 1] == pytest.approx(P * Lb**2 / k_rot, rel=1e-5)
    # without the spring the hinge is a mechanism: the static tangent is singular
    with pytest.raises(reissner.NewtonFailure):
        reissner.solve_static(hinged_cantilever(None, P)[0], n_steps=1, max_cutbacks=0)


def free_model_with_springs():
    """A free-flying bent beam held by springs on every kind of dof, with a hinge spring, set moving."""
    m = reissner.Model("springs")
    a = m.add_member((0.0, 0.0), (1.0, 0.3), 6, SEC, name="a")
    h = m.add_hinge(a.end)
    b = m.add_member((1.0, 0.3), (1.8, -0.2), 5, SEC, name="b", start_node=h)
    m.add_spring(a.start, "x", 300.0)
    m.add_spring(a.start, "y", 500.0)
    m.add_spring(a.start, "theta", 40.0)
    m.add_spring(b.end, "y", 200.0)
    m.add_spring(a.end, "theta", 15.0, other=h)
    m.add_point_mass(b.end, mass=0.5)
    m.set_initial_velocity(b.end, vx=1.0, vy=-2.0, omega=3.0)
    m.set_initial_velocity(a.start, vy=1.0)
    return m


def test_energy_conserving_scheme_conserves_energy_with_springs():
    m = free_model_with_springs()
    r = reissner.simulate(
        m, "energy-conserving", dt=0.01, t_end=2.0, newton=reissner.NewtonOptions(rtol=1e-12)
    )
    E = r.energy_total
    assert np.ptp(E) <= 1e-10 * E[0]
    # the springs do work: strain energy is exchanged with kinetic energy
    assert np.ptp(r.energy_strain) > 0.1 * E[0]
    # grounded springs take linear momentum out of the body (it is not conserved)
    assert np.ptp(r.momentum_y) > 0.1


@pytest.mark.parametrize("alpha,beta", [(0.1, 0.0), (0.05, 0.05)])
def test_energy_decaying_scheme_dissipates_and_accounts_for_spring_increments(alpha, beta):
    m = free_model_with_springs()
    r = reissner.simulate(m, reissner.EnergyDecaying(alpha, beta), dt=0.01, t_end=1.0)
    assert np.all(np.diff(r.energy_total) <= 1e-12 * r.energy_total[0])
    assert np.abs(r.energy_balance_residual).max() <= 1e-9 * r.energy_scale
    assert r.dissipation_alpha[-1] > 0


def test_spring_forces_and_tangent_match_energy_and_finite_differences():
    rng = np.random.default_rng(7)
    m = free_model_with_springs()
    asm = Assembly(m)
    q, _ = m.initial_state()
    qa = q + rng.normal(0, 0.05, q.size)
    qb = qa + rng.normal(0, 0.05, q.size)
    for alpha in (0.0, 0.2):
        f, out = asm.algorithmic(qa, qb, alpha)
        # the discrete-gradient identity: f·Δq = ΔV + D_α, to round-off
        dV = asm.strain_energy(qb) - asm.strain_energy(qa)
        lhs = f @ (qb - qa)
        assert lhs == pytest.approx(dV + asm.dissipation_alpha(out, alpha), rel=1e-10, abs=1e-12)
        K = asm.global_matrix(out.tangent).toarray()
        h = 1e-6
        Kfd = np.column_stack(
            [
                (
                    asm.algorithmic(qa, qb + h * e, alpha, False)[0]
                    - asm.algorithmic(qa, qb - h * e, alpha, False)[0]
                )
                / (2 * h)
                for e in np.eye(q.size)
            ]
        )
        assert np.abs(K - Kfd).max() <= 1e-6 * np.abs(Kfd).max()
    # static force is the gradient of the strain energy
    f, out = asm.internal(qa)
    g = np.array(
        [(asm.strain_energy(qa + 1e-6 * e) - asm.strain_energy(qa - 1e-6 * e)) / 2e-6 for e in np.eye(q.size)]
    )
    assert np.abs(f - g).max() <= 1e-6 * np.abs(g).max()


@pytest.mark.parametrize(
    "integrator",
    [
        reissner.EnergyConserving(),
        reissner.EnergyDecaying(0.1, 0.1),
        reissner.Trapezoidal(),
        reissner.Newmark(),
    ],
)
def test_step_residual_tangent_with_springs(integrator):
    rng = np.random.default_rng(11)
    m = free_model_with_springs()
    asm = Assembly(m)
    q, v = m.initial_state()
    q[asm.free] += rng.normal(0, 0.05, asm.free.size)
    v[asm.free] = rng.normal(0, 1, asm.free.size)
    state = integrator.init(asm, State(0.0, q, v)) if hasattr(integrator, "init") else State(0.0, q, v)
    fun = integrator.residual(asm, state, 0.01)
    x = q[asm.free] + 0.01 * v[asm.free] + rng.normal(0, 0.002, asm.free.size)
    assert_step_tangent(fun, asm.system, x, h=1e-7)


def test_modes_of_masses_on_springs():
    """Two point masses M joined by a light, stiff beam on equal vertical springs k: the bounce and the
    rocking modes are both at ω² = k/M (the beam's mass 1e-8 of M), the elastic ones far above."""
    M, k = 2.0, 800.0
    sec = reissner.Section(EA=1e9, GA=1e9, EI=1e7, rhoA=1e-8, rhoI=1e-12)
    m = reissner.Model("masses on springs")
    b = m.add_member((0.0, 0.0), (1.0, 0.0), 4, sec)
    m.fix(b.start, "x")
    for node in (b.start, b.end):
        m.add_point_mass(node, mass=M)
        m.add_spring(node, "y", k)
    modes = reissner.modal_analysis(m, count=3)
    omega = modes.omega
    np.testing.assert_allclose(omega[:2], np.sqrt(k / M), rtol=1e-6)
    assert omega[2] > 100 * np.sqrt(k / M)


def test_spring_errors_are_named():
    m, b = cantilever(None)
    with pytest.raises(ValueError, match="stiffness must be >= 0"):
        m.add_spring(b.end, "y", -1.0)
    with pytest.raises(ValueError, match="dof must be one of"):
        m.add_spring(b.end, "z", 1.0)
    with pytest.raises(ValueError, match="two different nodes"):
        m.add_spring(b.end, "theta", 1.0, other=b.end)
    mh, a, bb, h = hinged_cantilever()
    with pytest.raises(ValueError, match="hinged nodes share x and y"):
        mh.add_spring(a.end, "x", 1.0, other=h)
    assert len(mh.springs) == 0  # the refused spring is not kept


def test_energy_momentum_and_energy_decaying_2_close_their_energy_identities_with_springs():
    """EM conserves E with every kind of spring; ED2 decays it and its balance (the springs' share of D_α
    included) closes (tests/test_springs_em_ed2.py has the step-level checks)."""
    m = free_model_with_springs()
    newton = reissner.NewtonOptions(rtol=1e-12)
    r = reissner.simulate(m, "energy-momentum", dt=0.01, t_end=1.0, newton=newton)
    assert np.ptp(r.energy_total) <= 1e-10 * r.energy_total[0]
    assert np.ptp(r.energy_strain) > 0.1 * r.energy_total[0]
    r = reissner.simulate(m, reissner.EnergyDecaying2(0.1, 0.05), dt=0.01, t_end=1.0, newton=newton)
    assert np.all(np.diff(r.energy_total) <= 1e-12 * r.energy_total[0])
    assert np.abs(r.energy_balance_residual).max() <= 1e-10 * r.energy_scale
    assert r.dissipation_alpha[-1] > 0


def test_springs_from_a_model_file(tmp_path):
    from reissner.io.modelfile import load_model

    text = """
name = "spring-loaded pin"
[sections.s]
EA = 1e6
GA = 1e6
EI = 100.0
rhoA = 1.0
rhoI = 0.01
[[members]]
name = "a"
start = [0.0, 0.0]
end = [1.0, 0.0]
n_elements = 10
section = "s"
[[members]]
name = "b"
start = "a.end"
start_hinge = true
end = [1.5, 0.0]
n_elements = 5
section = "s"
[[supports]]
node = "a.start"
kind = "clamp"
[[springs]]
node = "a.end"
other = "b.start"
dof = "theta"
stiffness = 2.0
[[springs]]
node = "b.end"
dof = "y"
stiffness = 10.0
[[loads]]
node = "b.end"
fy = -1e-4
[analysis]
kind = "static"
"""
    path = tmp_path / "pin.toml"
    path.write_text(text)
    model = load_model(path).model
    assert [(s.dof, s.stiffness, s.other is None) for s in model.springs] == [
        ("theta", 2.0, False),
        ("y", 10.0, True),
    ]
    bad = text.replace('dof = "theta"', 'dof = "x"')
    path.write_text(bad)
    with pytest.raises(Exception, match=r"springs\[0\]"):
        load_model(path)


def constrained_model_with_springs():
    """A beam whose support carries springs: grounded springs on a fixed dof and on a prescribed one, a
    spring from a free dof to a fixed one, and springs between and on free dofs (reactions include them)."""
    m = reissner.Model("springs on supports")
    a = m.add_member((0.0, 0.0), (1.0, 0.2), 6, SEC, name="a")
    h = m.add_hinge(a.end)
    b = m.add_member((1.0, 0.2), (1.6, -0.1), 4, SEC, name="b", start_node=h)
    m.fix(a.start, ("x", "y"))
    m.prescribe(a.start, "theta", reissner.Sine(frequency=2.0), value=0.2)
    m.add_spring(a.start, "x", 250.0)  # fixed dof
    m.add_spring(a.start, "theta", 30.0)  # prescribed dof
    m.add_spring(b.end, "y", 120.0, other=a.start)  # free dof to a fixed dof
    m.add_spring(a.end, "theta", 8.0, other=h)  # across the hinge, both free
    m.add_spring(b.end, "x", 60.0)
    m.add_point_mass(b.end, mass=0.3)
    m.add_nodal_load(b.end, fy=-2.0)
    m.set_initial_velocity(b.end, vx=0.5, vy=-1.0)
    return m


@pytest.mark.parametrize(
    "integrator",
    [
        reissner.EnergyConserving(),
        reissner.EnergyDecaying(0.1, 0.1),
        reissner.Midpoint(),
        reissner.Trapezoidal(),
        reissner.HHT(hht_alpha=-0.1),
    ],
    ids=repr,
)
@pytest.mark.parametrize("which", ["free", "constrained"])
def test_compiled_step_with_springs_agrees_with_the_python_step(integrator, which):
    """The compiled step (springs in the compiled model) against the Python step with the numpy kernel:
    q, work and dissipation to 1e-12, energies and the reactions' work to 1e-11, v to 1e-10 (the trapezoidal rule's v = 2Δq/Δt − v_n
    amplifies the round-off of q), Newton iterations within one (the numpy path's unknowns are positions:
    its round-off floor is higher, and it may stop one iteration earlier). Reactions to 1e-6 N: they are sums of element
    forces EA·Γ that cancel at the support, so the two kernels' round-off in q moves them by ~1e-10 N with
    or without springs (a missing spring force on a support would be ~1e8 times the tolerance)."""
    rng = np.random.default_rng(5)
    model = free_model_with_springs() if which == "free" else constrained_model_with_springs()
    fast = Assembly(model)
    ref = reference_assembly(model)
    q, v = model.initial_state()
    v[fast.free] += rng.normal(0, 0.5, fast.free.size)
    state = integrator.init(ref, State(0.0, q, v))
    assert fast.has_springs and integrator.compiled(fast) is not None
    assert integrator.compiled_step(ref, state, 0.02, reissner.NewtonOptions()) is None
    for s_fast, i_fast, s_ref, i_ref in paired_steps(integrator, fast, ref, state, 0.02, 12):
        np.testing.assert_allclose(s_fast.q, s_ref.q, rtol=0, atol=1e-12 * np.abs(s_ref.q).max())
        np.testing.assert_allclose(s_fast.v, s_ref.v, rtol=0, atol=1e-10 * np.abs(s_ref.v).max())
        V_f, V_r = ref.strain_energy(s_fast.q), ref.strain_energy(s_ref.q)
        T_f, T_r = ref.kinetic_energy(s_fast.v), ref.kinetic_energy(s_ref.v)
        assert abs(V_f - V_r) <= 1e-11 * (V_r + T_r) and abs(T_f - T_r) <= 1e-11 * (V_r + T_r)
        np.testing.assert_allclose(
            i_fast.stress, i_ref.stress, rtol=0, atol=1e-9 * np.abs(i_ref.stress).max()
        )
        np.testing.assert_allclose(i_fast.reactions, i_ref.reactions, rtol=0, atol=1e-6)
        for name, tol in (
            ("work", 1e-12),
            ("dissipation_alpha", 1e-12),
            ("dissipation_beta", 1e-12),
            ("work_reactions", 1e-11),  # R·Δq: the reactions carry the supports' cancellation
        ):
            a, b = getattr(i_fast, name), getattr(i_ref, name)
            assert abs(a - b) <= tol * max(1.0, abs(b)), name
    if which == "constrained":  # the springs on the support are in its reactions
        assert np.abs(i_ref.reactions[ref.constrained]).min() > 1.0
    if getattr(integrator, "alpha", 0.0) > 0:
        assert i_fast.dissipation_alpha > 0


def test_simulate_with_springs_takes_the_compiled_loop():
    m = free_model_with_springs()
    fast = reissner.simulate(m, "energy-conserving", dt=0.01, t_end=0.3)
    assert fast.info["batched_steps"] == 30
    assert np.ptp(fast.energy_total) <= 1e-9 * fast.energy_total[0]
