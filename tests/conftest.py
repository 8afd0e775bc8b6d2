import numpy as np
import pytest

import reissner


def random_model(rng: np.random.Generator, n_elements: int = 6, curved: bool = True) -> reissner.Model:
    """A free-free chain with random sections, random element lengths and random reference orientations."""
    m = reissner.Model("random chain")
    pts = np.cumsum(rng.uniform(0.4, 1.2, (n_elements + 1, 2)) * [1.0, 0.4], axis=0)
    theta0 = rng.uniform(-0.4, 0.4, n_elements + 1) if curved else None
    nodes = [m.add_node(*p) for p in pts]
    for k in range(n_elements):
        sec = reissner.Section(
            EA=rng.uniform(50, 200), GA=rng.uniform(20, 100), EI=rng.uniform(1, 5), rhoA=1.0, rhoI=0.5
        )
        th = None if theta0 is None else (theta0[k], theta0[k + 1])
        m.add_element(nodes[k], nodes[k + 1], sec, theta0=th)
    return m


def random_configuration(rng, model: reissner.Model, rotation_span: float = 10.0, noise: float = 0.15):
    """Reference positions perturbed, rotations anywhere in ±rotation_span rad (far beyond ±π)."""
    q, _ = model.initial_state()
    q[0::3] += rng.normal(0, noise, model.n_nodes)
    q[1::3] += rng.normal(0, noise, model.n_nodes)
    q[2::3] = rng.uniform(-rotation_span, rotation_span, model.n_nodes)
    return q


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def assert_step_tangent(fun, system, x: np.ndarray, h: float = 1e-6, rtol: float = 1e-6) -> None:
    """The matrix of a step residual ``fun(x, need_matrix) -> (R, storage, scale)`` (storage of the
    assembly's ``system``) equals the central differences of R at x, to ``rtol`` of the largest entry."""
    _, A, _ = fun(x, True)
    K = system.to_dense(A)
    Kfd = np.column_stack(
        [(fun(x + h * e, False)[0] - fun(x - h * e, False)[0]) / (2 * h) for e in np.eye(x.size)]
    )
    assert np.abs(K - Kfd).max() <= rtol * np.abs(Kfd).max()


def pinned_model(rng: np.random.Generator) -> reissner.Model:
    """Random curved chain pinned at node 0 with a tip mass and gravity: constrained dofs,
    point masses and a dead load in one model."""
    m = random_model(rng, n_elements=7)
    m.fix(0, ("x", "y"))
    m.add_point_mass(m.n_nodes - 1, mass=0.7, rotary_inertia=0.05)
    m.set_gravity(0.0, -9.81)
    m.add_nodal_load(3, fx=2.0, fy=-1.0, moment=0.5)
    return m


def assert_steps_agree(s_fast, i_fast, s_ref, i_ref, names=("work", "work_reactions")) -> None:
    """Two steps of one scheme (compiled and reference) agree: q to 1e-12 and v to 1e-10 of their largest
    entry, the resultants and the reactions to 1e-9, the StepInfo scalars ``names`` to 1e-12."""
    np.testing.assert_allclose(s_fast.q, s_ref.q, rtol=0, atol=1e-12 * np.abs(s_ref.q).max())
    np.testing.assert_allclose(s_fast.v, s_ref.v, rtol=0, atol=1e-10 * np.abs(s_ref.v).max())
    np.testing.assert_allclose(i_fast.stress, i_ref.stress, rtol=0, atol=1e-9 * np.abs(i_ref.stress).max())
    np.testing.assert_allclose(
        i_fast.reactions, i_ref.reactions, rtol=0, atol=1e-9 * max(1.0, np.abs(i_ref.reactions).max())
    )
    for name in names:
        a, b = getattr(i_fast, name), getattr(i_ref, name)
        assert abs(a - b) <= 1e-12 * max(1.0, abs(b)), name


def paired_steps(integrator, fast, ref, state, dt: float, n_steps: int, newton=None):
    """Step ``integrator`` on two assemblies of one model (e.g. the compiled and the numpy path) from the
    same ``state``; each step asserts Newton iteration counts within one and yields (state_fast,
    info_fast, state_ref, info_ref). Not the same count: the compiled unknown is the increment Δq
    (resolved to ε|Δq|), the numpy path's the positions q_{n+1} (resolved to ε|q|), so that their
    round-off floors and energy tests, and with them the last iteration, may differ."""
    newton = reissner.NewtonOptions() if newton is None else newton
    s_fast = s_ref = state
    for _ in range(n_steps):
        s_fast, i_fast = integrator.step(fast, s_fast, dt, newton)
        s_ref, i_ref = integrator.step(ref, s_ref, dt, newton)
        assert abs(i_fast.newton.iterations - i_ref.newton.iterations) <= 1
        yield s_fast, i_fast, s_ref, i_ref


#: Every registry scheme, with non-trivial parameters (the compiled-step tests run them all).
SCHEMES = [
    reissner.EnergyConserving(),
    reissner.EnergyDecaying(alpha=0.1, beta=0.05),
    reissner.GamsViscous(c=0.1),
    reissner.Midpoint(),
    reissner.Trapezoidal(),
    reissner.Newmark(beta=0.3, gamma=0.6),
    reissner.HHT(hht_alpha=-0.1),
    reissner.GeneralizedAlpha(rho_inf=0.6),
    reissner.EnergyMomentum(),
    reissner.EnergyDecaying2(alpha=0.05, beta=0.03),
]
