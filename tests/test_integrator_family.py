"""The integrator family beyond EC/ED: Newmark, HHT, generalized-α, the Gams-type viscosity; their
accounting, time order, and the long B1 run at Δt = 0.5."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import reissner
from reissner.analysis.spectral import linear_frequencies
from reissner.assembly import Assembly
from reissner.integrators import (
    HHT,
    INTEGRATORS,
    EnergyConserving,
    EnergyDecaying,
    GamsViscous,
    GeneralizedAlpha,
    Newmark,
    State,
    Trapezoidal,
    make_integrator,
)
from reissner.model.library import flying_beam

T_PULSE = 2.5
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _example(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def b1_trapezoidal():
    return reissner.simulate(flying_beam(10), Trapezoidal(), dt=0.1, t_end=15.0)


# ------------------------------------------------------------------------------------------ parameters
def test_registry_and_parameters():
    for name in ("newmark", "hht", "generalized-alpha", "gams-viscous"):
        assert INTEGRATORS[name].name == name
    assert make_integrator("generalized-alpha", rho_inf=0.5).parameters == {"rho_inf": 0.5}
    assert make_integrator("hht", rho_inf=0.5).hht_alpha == pytest.approx(-1 / 3)
    assert make_integrator("hht", hht_alpha=-0.1).rho_inf == pytest.approx(0.9 / 1.1)
    assert make_integrator("hht", hht_alpha=-0.1).parameters == {"hht_alpha": -0.1}
    assert make_integrator("newmark", beta=0.3, gamma=0.6).parameters == {"beta": 0.3, "gamma": 0.6}
    assert make_integrator("gams-viscous", c=0.2).parameters == {"c": 0.2}
    with pytest.raises(ValueError, match="alpha is not a parameter of integrator 'generalized-alpha'"):
        make_integrator("generalized-alpha", alpha=0.1)
    with pytest.raises(ValueError, match="not both"):
        HHT(hht_alpha=-0.1, rho_inf=0.9)
    with pytest.raises(ValueError, match=r"\[-1/3, 0\]"):
        HHT(hht_alpha=-0.5)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        GeneralizedAlpha(1.5)
    with pytest.raises(ValueError, match="beta must be > 0"):
        Newmark(beta=0.0)
    with pytest.raises(ValueError, match="c must be >= 0"):
        GamsViscous(-1.0)
    with pytest.raises(ValueError, match="rho_inf = 1 for every c"):
        GamsViscous.from_rho_inf(0.5)


def test_generalized_alpha_weights_on_step_n():
    """docs/theory.md §5: α_m = (2ρ∞−1)/(ρ∞+1), α_f = ρ∞/(ρ∞+1), γ = ½ − α_m + α_f, β = ¼(1 − α_m + α_f)²."""
    g = GeneralizedAlpha(0.6)
    am, af = 0.2 / 1.6, 0.6 / 1.6
    assert (g.alpha_m, g.alpha_f) == pytest.approx((am, af), abs=1e-15)
    assert (g.gamma, g.beta) == pytest.approx((0.5 - am + af, 0.25 * (1 - am + af) ** 2), abs=1e-15)
    h = HHT(hht_alpha=-0.2)
    assert (h.alpha_m, h.alpha_f, h.gamma, h.beta) == pytest.approx((0.0, 0.2, 0.7, 0.36), abs=1e-15)


# ------------------------------------------------------------------------------------ state and init
def test_initial_acceleration_from_equilibrium():
    """M a_0 = f_ext(t_0) − f_int(q_0) on the free dofs, from a deformed, loaded start."""
    model = flying_beam(6, time_function=reissner.Constant())
    asm = Assembly(model)
    q, v = model.initial_state()
    q = q + 0.01 * np.sin(np.arange(q.size))
    state = GeneralizedAlpha(0.8).init(asm, State(0.0, q, v))
    a = state.extra["a"]
    f_int, _ = asm.internal(q, tangent=False)
    np.testing.assert_allclose(asm.mass @ a, asm.external_force(0.0) - f_int, atol=1e-10)
    # an acceleration already in the state is kept (restarts)
    again = Newmark().init(asm, state)
    assert again.extra["a"] is a


def test_massless_free_dofs_are_refused():
    model = reissner.Model("massless")
    beam = model.add_member((0, 0), (1, 0), 2, reissner.Section(EA=1, GA=1, EI=1, rhoA=1.0, rhoI=0.0))
    model.fix(beam.start)
    with pytest.raises(ValueError, match="no mass"):
        reissner.simulate(model, "hht", dt=0.1, t_end=0.2)


def test_step_needs_the_acceleration():
    model = flying_beam(4)
    asm = Assembly(model)
    q, v = model.initial_state()
    with pytest.raises(ValueError, match=r"extra\['a'\]"):
        HHT().step(asm, State(0.0, q, v), 0.1, reissner.NewtonOptions())


# ------------------------------------------------------------------------------ equivalences on B1
@pytest.mark.parametrize("integ", [Newmark(0.25, 0.5), GeneralizedAlpha(1.0), HHT(hht_alpha=0.0)], ids=repr)
def test_trapezoidal_members_reproduce_the_trapezoidal_rule(integ, b1_trapezoidal):
    r = reissner.simulate(flying_beam(10), integ, dt=0.1, t_end=15.0)
    scale = np.abs(b1_trapezoidal.q).max()
    assert np.abs(r.q - b1_trapezoidal.q).max() <= 1e-8 * scale
    # same work quadrature, so the same energy error
    np.testing.assert_allclose(
        r.energy_balance_residual, b1_trapezoidal.energy_balance_residual, atol=1e-7 * r.energy_scale
    )


def test_gams_viscous_is_ed_with_beta_zero_and_its_balance_closes():
    """η C ΔΓ/Δt with η = cΔt is c C ΔΓ: the same step as ED(α = c, β = 0), to round-off; the dissipation
    D = c Σ L(ΔΓᵀCΔΓ + EIΔκ²) closes the energy balance."""
    c = 0.08
    r = reissner.simulate(flying_beam(10), GamsViscous(c), dt=0.1, t_end=15.0)
    ed = reissner.simulate(flying_beam(10), EnergyDecaying(alpha=c, beta=0.0), dt=0.1, t_end=15.0)
    np.testing.assert_array_equal(r.q, ed.q)
    assert np.abs(r.energy_balance_residual).max() <= 1e-9 * r.energy_scale
    assert r.dissipation_beta.max() == 0.0
    assert np.all(np.diff(r.dissipation_alpha) >= 0) and r.dissipation_alpha[-1] > 0.1 * r.energy_scale
    E = r.energy_total[r.time >= T_PULSE - 1e-12]
    assert np.all(np.diff(E) <= 1e-12 * E[0])
    assert GamsViscous(c).viscosity(0.1) == pytest.approx(c * 0.1)


@pytest.mark.parametrize("integ", [GeneralizedAlpha(0.8), HHT(rho_inf=0.8)], ids=repr)
def test_newmark_family_reports_its_energy_error(integ):
    """No energy identity: no dissipation is reported, and the balance residual (E − E0 − W) is the energy
    the scheme lost or gained; after the pulse it equals E − E(2.5) exactly."""
    r = reissner.simulate(flying_beam(10), integ, dt=0.1, t_end=15.0)
    assert r.dissipation.max() == 0.0
    k = r.time >= T_PULSE - 1e-12
    res, E = r.energy_balance_residual[k], r.energy_total[k]
    np.testing.assert_allclose(res - res[0], E - E[0], atol=1e-9 * r.energy_scale)
    assert res[-1] < -1e-3 * r.energy_scale  # numerical dissipation at ρ∞ = 0.8
    # after the pulse the internal forces are self-equilibrated: ΣMa decays (at once for HHT, by the factor
    # −α_m/(1 − α_m) per step for generalized-α) and the linear momentum settles to a constant
    P = r.momentum_x[k]
    assert abs(P[-1] - P[-2]) <= 1e-9 * 20 and abs(P[-1] - 20.0) < 0.05 * 20


# ------------------------------------------------------------------------------------------ time order
@pytest.fixture(scope="module")
def order_model():
    """Soft B1 (EA = GA = 25, EI = 10) under the smooth load sin(πt/2), T = 2."""
    return flying_beam(10, EA=25.0, GA=25.0, EI=10.0, time_function=reissner.Sine(frequency=0.25))


@pytest.mark.parametrize(
    "integ", [GeneralizedAlpha(0.8), GeneralizedAlpha(0.5), HHT(hht_alpha=-0.1), Newmark(0.25, 0.5)], ids=repr
)
def test_second_order_in_the_asymptotic_range(order_model, integ):
    dts = 0.02 / 2.0 ** np.arange(4)
    omega_dt = linear_frequencies(order_model).max() * dts.max()
    assert omega_dt < 1.0  # every linearised mode is resolved: ω_max = 17.3 rad/s, ω_max·Δt ≤ 0.35
    newton = reissner.NewtonOptions(rtol=1e-13)

    def run(dt):
        r = reissner.simulate(order_model, integ, dt=dt, t_end=2.0, newton=newton, save_every=10**6)
        return r.q[-1, :, :2]

    ref = run(dts[-1] / 8)  # the same scheme at a much finer step
    errors = [np.abs(run(dt) - ref).max() for dt in dts]
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(slope - 2.0) <= 0.15, (slope, errors)


# ------------------------------------------------------------------------------ B1 long run, Δt = 0.5
def test_b1_long_run_trapezoidal_grows_ec_constant_ed_decays():
    """B1 at Δt = 0.5 to T = 100. Newton diverges on some of these steps from the schemes' predictor; the
    library then solves the same step equations by continuation in the step length. Cut-back is off, so
    every step is of length 0.5."""
    from reissner.analysis.simulate import StepControl

    newton = reissner.NewtonOptions(rtol=1e-12)
    runs = {}
    for key, integ in (
        ("trap", Trapezoidal()),
        ("ec", EnergyConserving()),
        ("ed", EnergyDecaying(0.05, 0.05)),
    ):
        r = reissner.simulate(
            flying_beam(10), integ, dt=0.5, t_end=100.0, newton=newton, throw=False, step_control=StepControl(0)
        )
        k = r.time >= T_PULSE - 1e-12
        runs[key] = (r, r.energy_total[k])
    # trapezoidal: the energy grows (×85 by t = 18.5, where its step equations lose their solution)
    r, E = runs["trap"]
    assert E.max() > 20.0 * E[0]
    # EC: conserved to 1e-10 over the 195 steps after the pulse, to T = 100
    r, E = runs["ec"]
    assert r.status == "completed" and r.time[-1] == pytest.approx(100.0)
    assert np.abs(E - E[0]).max() <= 1e-10 * E[0]
    # ED: decays monotonically, to T = 100
    r, E = runs["ed"]
    assert r.status == "completed" and r.time[-1] == pytest.approx(100.0)
    assert np.all(np.diff(E) <= 1e-12 * E[0]) and E[-1] < 0.5 * E[0]
    assert np.abs(r.energy_balance_residual).max() <= 1e-9 * r.energy_scale


def test_compare_study_runs(tmp_path):
    """The comparison example end to end on a short horizon."""
    ex = _example("compare_schemes")
    rows, hist = ex.run_study(dts=(0.1, 0.2), t_end=4.0, schemes_=[EnergyConserving(), GeneralizedAlpha(0.8)])
    paths = ex.write_outputs(rows, hist, tmp_path, 4.0)
    assert all(p.exists() for p in paths)
    ec = [r for r in rows if r["scheme"].startswith("energy-conserving")]
    assert all(abs(r["drift"]) < 1e-9 for r in ec)


def _shaken_beam():
    """A free beam whose root is shaken vertically (prescribed motion) and held in x."""
    sec = reissner.Section(EA=1e5, GA=1e5, EI=10.0, rhoA=1.0, rhoI=1e-3)
    m = reissner.Model("shaken beam")
    b = m.add_member((0.0, 0.0), (1.0, 0.0), 8, sec)
    m.prescribe(b.start, "y", reissner.Sine(frequency=2.0), value=0.05)
    m.fix(b.start, "x")
    return m


def test_newmark_reaction_work_is_second_order_like_the_trapezoidal_rule():
    """Newmark (β = ¼, γ = ½) is the trapezoidal rule: with prescribed motion its reaction work is the
    trapezoidal ½(R_n + R_{n+1})·Δq of end-point reactions, so its balance residual is the trapezoidal rule's
    (to round-off) and falls at second order (it was R_{n+1}·Δq, a first-order error of 30 %)."""
    m = _shaken_beam()
    res = {}
    for dt in (1e-3, 5e-4):
        nm = reissner.simulate(m, "newmark", dt=dt, t_end=0.02)
        tr = reissner.simulate(m, "trapezoidal", dt=dt, t_end=0.02)
        np.testing.assert_allclose(nm.work_reactions, tr.work_reactions, rtol=1e-7, atol=1e-12)
        res[dt] = abs(nm.energy_balance_residual[-1]) / nm.energy_scale
    assert res[1e-3] < 1e-4
    assert 2.0 - 0.3 <= np.log2(res[1e-3] / res[5e-4]) <= 2.0 + 0.3


def test_energy_created_by_a_scheme_is_logged_once(caplog):
    """The trapezoidal rule on B1 at Δt = 0.5 jumps to step solutions with many times the energy: one
    warning names the scheme; EC on the same run logs none."""
    import logging

    from reissner.model.library import flying_beam

    with caplog.at_level(logging.WARNING, logger="reissner.analysis.simulate"):
        reissner.simulate(flying_beam(10), "energy-conserving", dt=0.5, t_end=25.0)
        assert not [r for r in caplog.records if "created energy" in r.getMessage()]
        reissner.simulate(flying_beam(10), "trapezoidal", dt=0.5, t_end=25.0)
    warned = [r for r in caplog.records if "created energy" in r.getMessage()]
    assert len(warned) == 1 and "trapezoidal" in warned[0].getMessage()
