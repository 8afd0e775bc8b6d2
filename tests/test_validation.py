"""Bad input to the Python API raises ValueError naming the argument, its value and what is allowed."""

import math

import numpy as np
import pytest

import reissner
from reissner.model.library import flying_beam

SEC = dict(EA=1e4, GA=1e4, EI=100.0, rhoA=1.0, rhoI=10.0)


@pytest.mark.parametrize(
    "field, value, pattern",
    [
        ("EA", -1.0, r"Section\.EA must be > 0, got -1\.0"),
        ("GA", 0.0, r"Section\.GA must be > 0, got 0\.0"),
        ("EI", math.nan, r"Section\.EI must be a finite number, got nan"),
        ("rhoA", -2.0, r"Section\.rhoA must be >= 0, got -2\.0"),
        ("rhoI", math.inf, r"Section\.rhoI must be a finite number, got inf"),
    ],
)
def test_bad_section(field, value, pattern):
    with pytest.raises(ValueError, match=pattern):
        reissner.Section(**{**SEC, field: value})


def test_bad_material_section():
    with pytest.raises(ValueError, match=r"shear_factor must be > 0, got -0\.5"):
        reissner.Section.from_material(E=1.0, G=1.0, A=1.0, I=1.0, shear_factor=-0.5)


def test_zero_length_element():
    m = reissner.Model()
    a = m.add_node(1.0, 2.0)
    b = m.add_node(1.0, 2.0)
    with pytest.raises(ValueError, match="zero length"):
        m.add_element(a, b, reissner.Section(**SEC))
    with pytest.raises(ValueError, match="zero length|start"):
        m.add_member((0, 0), (0, 0), 3, reissner.Section(**SEC))


@pytest.mark.parametrize("node", [7, -1, 2.5, "a"])
def test_unknown_node(node):
    m = flying_beam(2)
    with pytest.raises(ValueError, match=r"node must be a node index in 0\.\.2, got"):
        m.add_nodal_load(node, fx=1.0)


def test_bad_numbers_in_loads_and_geometry():
    m = flying_beam(2)
    with pytest.raises(ValueError, match="fx must be a finite number, got nan"):
        m.add_nodal_load(0, fx=math.nan)
    with pytest.raises(ValueError, match="x must be a finite number, got inf"):
        m.add_node(math.inf, 0.0)
    with pytest.raises(ValueError, match="n_elements must be an integer >= 1, got 0"):
        m.add_member((0, 0), (1, 0), 0, reissner.Section(**SEC))
    with pytest.raises(ValueError, match="dofs must be among"):
        m.fix(0, "z")


@pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf])
def test_bad_time_step(dt):
    with pytest.raises(ValueError, match=r"dt must be"):
        reissner.simulate(flying_beam(2), "energy-conserving", dt=dt, t_end=1.0)


def test_bad_simulation_arguments():
    m = flying_beam(2)
    with pytest.raises(ValueError, match=r"t_end must be > t_start"):
        reissner.simulate(m, "energy-conserving", dt=0.1, t_end=0.0)
    with pytest.raises(
        ValueError, match=r"unknown integrator 'energy-conservng' \(did you mean 'energy-conserving'"
    ):
        reissner.simulate(m, "energy-conservng", dt=0.1, t_end=1.0)
    with pytest.raises(ValueError, match=r"save_every must be an integer >= 1, got 0"):
        reissner.simulate(m, "midpoint", dt=0.1, t_end=1.0, save_every=0)
    with pytest.raises(ValueError, match=r"alpha must be >= 0, got -0\.1"):
        reissner.EnergyDecaying(alpha=-0.1, beta=0.1)
    with pytest.raises(ValueError, match=r"rho_inf must be in \[0, 1\], got 1\.5"):
        reissner.EnergyDecaying.from_rho_inf(1.5)
    with pytest.raises(ValueError, match=r"NewtonOptions\.rtol must be > 0"):
        reissner.NewtonOptions(rtol=0.0)


def test_bad_time_functions():
    with pytest.raises(ValueError, match=r"t_end must be > t_start = 2\.0, got 1\.0"):
        reissner.RectangularPulse(2.0, 1.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        reissner.PiecewiseLinear(times=(0.0, 0.0), values=(1.0, 2.0))
    with pytest.raises(ValueError, match="same length"):
        reissner.PiecewiseLinear(times=(0.0, 1.0), values=(1.0,))


def test_model_level_errors():
    m = reissner.Model("empty")
    with pytest.raises(ValueError, match="has no elements"):
        reissner.simulate(m, "energy-conserving", dt=0.1, t_end=1.0)
    m = flying_beam(2)
    m.add_node(50.0, 50.0)
    with pytest.raises(ValueError, match=r"nodes \[3\] belong to no element"):
        reissner.simulate(m, "energy-conserving", dt=0.1, t_end=1.0)
    m = flying_beam(2)
    m.fix(0)
    m.set_initial_velocity(0, vx=1.0)
    with pytest.raises(ValueError, match="initial velocities on fixed dofs"):
        reissner.simulate(m, "energy-conserving", dt=0.1, t_end=1.0)


def test_time_functions_values():
    t = np.array([-1.0, 0.0, 0.5, 1.0, 2.0])
    np.testing.assert_allclose(reissner.Ramp(0.0, 1.0)(t), [0, 0, 0.5, 1, 1])
    np.testing.assert_allclose(
        reissner.RectangularPulse(0.0, 1.0, 3.0)(t), [0, 1.5, 3, 1.5, 0]
    )  # jumps: means
    np.testing.assert_allclose(reissner.Hat(0.0, 0.5, 1.0)(t), [0, 0, 1, 0, 0])
    np.testing.assert_allclose(reissner.Sine(0.25)(t), np.sin(0.5 * np.pi * t))
    np.testing.assert_allclose(reissner.PiecewiseLinear((0.0, 1.0), (2.0, 4.0))(t), [2, 2, 3, 4, 4])
    assert float(reissner.Constant(2.5)(3.0)) == 2.5
