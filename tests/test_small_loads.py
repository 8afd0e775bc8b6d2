"""A load below the residual's round-off floor still moves the structure: the floor stops Newton only after
a correction (the linear solve resolves what the residual test would take for round-off).

The limit that remains is the resolution of the positions themselves: a step whose displacement is below
ε|x| cannot be stored in q (docs/robustness.md, "Small loads")."""

import numpy as np
import pytest

import reissner
from reissner.solvers.linear import LinearSystem
from reissner.solvers.newton import NewtonOptions, newton_solve

E, RHO, B = 2.1e11, 7850.0, 0.01  # steel, 10 × 10 mm
STEEL = reissner.Section(
    EA=E * B * B, GA=E / 2.6 * B * B * 5 / 6, EI=E * B**4 / 12, rhoA=RHO * B * B, rhoI=RHO * B**4 / 12
)
PULSE = 5e-3  # s


def pushed_bar(force: float, n: int = 1000) -> reissner.Model:
    """A free steel bar (1 m) pushed along its axis by ``force`` (N) at one end for 5 ms."""
    m = reissner.Model("pushed steel bar")
    a = m.add_member((0.0, 0.0), (1.0, 0.0), n, STEEL)
    m.add_nodal_load(a.end, fx=-force, time_function=reissner.RectangularPulse(t_start=0.0, t_end=PULSE))
    return m


@pytest.mark.parametrize(
    "scheme, tol",
    [("energy-conserving", 1e-4), ("newmark", 1e-4), ("energy-decaying-2", 1e-4), ("energy-momentum", 1e-12)],
)
def test_a_tenth_of_a_millinewton_gives_the_bar_its_impulse(scheme, tol):
    # The old floor (8ε max(EA, GA, EI/L²)/L (|x| + ℓ) ≈ 0.6 N here) took this load for round-off: 0 Newton
    # iterations per step and P = 0. The impulse is limited by the resolution of q (ε|x| per step) for the
    # schemes whose unknown is q_{n+1}; energy-momentum solves for the increment.
    force = 1e-4
    r = reissner.simulate(
        pushed_bar(force), reissner.make_integrator(scheme), dt=1e-5, t_end=6e-3, save_every=600
    )
    assert r.status == "completed"
    assert r.info["newton_iterations_mean"] >= 1.0
    assert abs(r.momentum_x[-1] + force * PULSE) <= tol * force * PULSE


def test_the_momentum_scales_with_the_load():
    impulses = []
    forces = np.logspace(-3, 3, 4)  # down to 1e-4 N the resolution of q costs ~2e-5 (200 elements)
    for force in forces:
        r = reissner.simulate(
            pushed_bar(force, 200), reissner.EnergyConserving(), dt=1e-5, t_end=6e-3, save_every=600
        )
        impulses.append(-r.momentum_x[-1] / force)
    np.testing.assert_allclose(impulses, PULSE, rtol=1e-5)


def test_newton_corrects_once_before_the_floor_may_stop_it():
    # R(x) = A x − b with |b| far below the floor: the residual test alone would accept x = 0
    a = np.array([[4.0, 1.0], [1.0, 3.0]])
    b = np.array([1e-9, -2e-9])
    system = LinearSystem(np.array([[0, 1]]), 2, method="sparse")

    def fun(x, need):
        return a @ x - b, system.assemble(a[None]) if need else None, float(np.abs(b).max())

    x, info = newton_solve(fun, np.zeros(2), system, NewtonOptions(), floor=1.0)
    assert info.iterations == 1
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-12)
