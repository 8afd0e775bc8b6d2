"""Higher-order (Lagrange p = 2, 3) elements on the compiled path: the compiled element kernel against the
numpy element and finite differences, and the compiled step of every scheme that takes them against the
vectorised step with the numpy reference element, to round-off."""

import numpy as np
import pytest

import reissner
from oracle import reference_assembly
from oracle.higher_order import algorithmic_force_ho
from reissner import Model, Section
from reissner.assembly import Assembly
from reissner.assembly.compiled import compiled_model, compiled_reason
from reissner.elements.higher_order import LagrangeElementData
from reissner.elements.lagrange_numba import algorithmic_force_ho_compiled
from reissner.integrators import State
from reissner.model.timefunctions import RectangularPulse

from conftest import SCHEMES as ALL_SCHEMES
from conftest import assert_steps_agree, paired_steps


def random_elements(rng, order: int, ne: int = 4):
    """ne elements of ``order`` along a random polyline with random sections and reference orientations,
    and two configurations [ne, nd] of them: perturbed reference positions, rotations far beyond ±π."""
    xy = np.cumsum(rng.uniform(0.3, 1.0, (ne * order + 1, 2)), axis=0)
    conn = np.arange(ne)[:, None] * order + np.arange(order + 1)
    theta0 = rng.uniform(-0.4, 0.4, conn.shape)
    sec = [rng.uniform(lo, hi, ne) for lo, hi in ((50, 200), (20, 100), (1, 5))]
    data = LagrangeElementData.from_arrays(order, xy, conn, theta0, *sec, 1.0, 0.5)
    q0 = np.column_stack([xy, np.zeros(len(xy))]).ravel()
    qa = q0[data.dofs] + rng.normal(0, 0.1, data.dofs.shape)
    qa[:, 2::3] = rng.uniform(-6.0, 6.0, qa[:, 2::3].shape)
    return data, qa, qa + rng.normal(0, 0.2, qa.shape)


CASES = [(0.0, 0.0, False), (0.1, 0.0, False), (0.0, 1.0, True), (0.2, 0.3, False), (0.05, 1.0, True)]


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("alpha, s, same", CASES)
def test_compiled_lagrange_kernel_matches_the_numpy_element(rng, order, alpha, s, same):
    data, qa, qb = random_elements(rng, order)
    if same:
        qb = qa
    ref = algorithmic_force_ho(data, qa, qb, alpha, s)
    out = algorithmic_force_ho_compiled(data, qa, qb, alpha, s)
    for name in ("force", "tangent", "stress", "dstrain"):
        a, b = getattr(out, name), getattr(ref, name)
        assert a.shape == b.shape, name
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(np.abs(b).max(), 1e-300), err_msg=name)
    no_tangent = algorithmic_force_ho_compiled(data, qa, qb, alpha, s, tangent=False)
    assert no_tangent.tangent is None
    np.testing.assert_array_equal(no_tangent.force, out.force)


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("alpha", [0.0, 0.15])
def test_compiled_lagrange_tangents_match_finite_differences(rng, order, alpha):
    """∂f/∂q_b (s = 0) and the static tangent (s = 1, q_a = q_b: along (δ, δ)) by central differences."""
    data, qa, qb = random_elements(rng, order, ne=2)
    h = 1e-6
    nd = qa.shape[1]
    for s, A, B in ((0.0, qa, qb), (1.0, qa, qa)):
        K = algorithmic_force_ho_compiled(data, A, B, alpha, s).tangent
        fd = np.empty_like(K)
        for k in range(nd):
            d = np.zeros_like(qa)
            d[:, k] = h
            shift = s * d
            fp = algorithmic_force_ho_compiled(data, A + shift, B + d, alpha, s, tangent=False).force
            fm = algorithmic_force_ho_compiled(data, A - shift, B - d, alpha, s, tangent=False).force
            fd[:, :, k] = (fp - fm) / (2 * h)
        assert np.abs(K - fd).max() <= 1e-6 * np.abs(fd).max(), s


def bent_model(orders) -> Model:
    """A pinned, bent chain of members of the given orders, two elements each (the second a circular arc:
    a curved reference), with a tip mass, gravity and a nodal load."""
    m = Model("bent chain")
    sec = Section(EA=1e3, GA=5e2, EI=20.0, rhoA=1.0, rhoI=0.5)
    end = None
    for k, p in enumerate(orders):
        start = (0.0, 0.0) if end is None else tuple(m.reference_positions[end])
        if k == 1:  # a quarter circle turning right, from its top
            center = (start[0], start[1] - 1.5)
            member = m.add_arc(center, 1.5, 0.5 * np.pi, 0.0, 2, sec, f"m{k}", start_node=end, order=p)
        else:
            member = m.add_member(start, (start[0] + 1.5, start[1] + 1.0), 2, sec, f"m{k}", end, order=p)
        end = member.end
    m.fix(0, ("x", "y"))
    m.set_gravity(0.0, -9.81)
    m.add_nodal_load(end, fx=2.0, fy=-1.0, moment=0.5)
    m.add_point_mass(end, mass=0.7, rotary_inertia=0.05)
    return m


#: Every scheme that takes higher-order elements (all but EM and ED2), with non-trivial parameters.
SCHEMES = [s for s in ALL_SCHEMES if not isinstance(s, (reissner.EnergyMomentum, reissner.EnergyDecaying2))]
MODELS = {"p2": (2, 2), "p3": (3, 3), "p1+p2": (1, 2, 1)}


@pytest.mark.parametrize("integrator", SCHEMES, ids=repr)
@pytest.mark.parametrize("which", list(MODELS))
def test_compiled_higher_order_step_agrees_with_the_vectorised_step(rng, integrator, which):
    model = bent_model(MODELS[which])
    fast = Assembly(model)
    ref = reference_assembly(model)  # the vectorised step with the numpy elements
    assert compiled_reason(fast) is None and compiled_model(fast).hdofs.shape[0] > 0
    q, v = model.initial_state()
    v[fast.free] = rng.normal(0, 0.5, fast.free.size)
    state = State(0.0, q, v)
    newton = reissner.NewtonOptions()
    assert integrator.compiled_step(fast, integrator.init(fast, state), 0.05, newton)
    assert integrator.compiled_step(ref, integrator.init(ref, state), 0.05, newton) is None
    state = integrator.init(ref, state)
    names = ("work", "dissipation_alpha", "dissipation_beta", "work_reactions")
    for s_fast, i_fast, s_ref, i_ref in paired_steps(integrator, fast, ref, state, 0.05, 6):
        np.testing.assert_allclose(s_fast.q, s_ref.q, rtol=0, atol=1e-12 * np.abs(s_ref.q).max())
        assert_steps_agree(s_fast, i_fast, s_ref, i_ref, names)
        assert i_fast.stress.shape == (model.n_elements, 3)
        if "a" in s_ref.extra:
            a_ref = s_ref.extra["a"]
            np.testing.assert_allclose(s_fast.extra["a"], a_ref, rtol=0, atol=1e-8 * np.abs(a_ref).max())


def flying_beam(order: int, n: int) -> Model:
    m = Model("flying beam")
    beam = m.add_member((6.0, 0.0), (0.0, 8.0), n, Section(1e4, 1e4, 100.0, 1.0, 10.0), "beam", order=order)
    m.add_nodal_load(beam.start, fx=8.0, moment=-80.0, time_function=RectangularPulse(0.0, 2.5))
    return m


@pytest.mark.parametrize("order, n", [(2, 5), (3, 4)])
def test_compiled_energy_conserving_run_closes_the_energy_identity(order, n):
    """EC in the compiled loop: E constant after the pulse (to the Newton tolerance) and the balance closed; ED's
    dissipation closes its balance."""
    m = flying_beam(order, n)
    res = reissner.simulate(m, "energy-conserving", dt=0.1, t_end=5.0)
    assert res.info["batched_steps"] == 50
    E, t = res.series("energy_total"), res.time
    after = E[t > 2.5 + 1e-9]
    assert np.ptp(after) <= 1e-10 * after.mean()  # to the Newton tolerance
    assert np.abs(res.series("energy_balance_residual")).max() <= 1e-10 * E.max()
    res = reissner.simulate(m, reissner.EnergyDecaying(alpha=0.1, beta=0.1), dt=0.1, t_end=5.0)
    assert res.info["batched_steps"] == 50 and res.series("dissipation_alpha")[-1] > 0.0
    assert np.abs(res.series("energy_balance_residual")).max() <= 1e-10 * res.series("energy_total").max()


@pytest.mark.parametrize("which", list(MODELS))
def test_compiled_records_match_the_vectorised_measures(which):
    """The records of the compiled loop (energies, momenta, resultants per segment) against the same run
    on the vectorised path (a subclass without a kernel of its own)."""
    model = bent_model(MODELS[which])
    kw = dict(dt=0.05, t_end=0.5)
    fast = reissner.simulate(model, reissner.EnergyDecaying(0.1, 0.1), **kw)
    slow = reissner.simulate(model, type("Vectorised", (reissner.EnergyDecaying,), {})(0.1, 0.1), **kw)
    assert fast.info["batched_steps"] == 10 and slow.info["batched_steps"] == 0
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12 * np.abs(slow.q).max())
    for name in reissner.analysis.result.SCALAR_VARIABLES:
        a, b = fast.series(name), slow.series(name)
        # the numpy path's unknowns are positions: its round-off floor and energy test may end Newton one
        # iteration earlier or later than the compiled path's on increments
        tol = 1.0 if name == "newton_iterations" else 1e-10 * max(1.0, np.abs(b).max())
        np.testing.assert_allclose(a, b, rtol=0, atol=tol, err_msg=name)
    assert fast.resultants.shape == slow.resultants.shape == (11, model.n_elements, 3)
    np.testing.assert_allclose(
        fast.resultants, slow.resultants, rtol=0, atol=1e-9 * np.abs(slow.resultants).max()
    )


@pytest.mark.parametrize("scheme", [reissner.EnergyMomentum(), reissner.EnergyDecaying2()])
def test_two_node_schemes_refuse_higher_order_elements_in_a_step(scheme):
    model = flying_beam(2, 3)
    asm = Assembly(model)
    q, v = model.initial_state()
    with pytest.raises(ValueError, match="order 1"):
        scheme.step(asm, State(0.0, q, v), 0.1, reissner.NewtonOptions())
