"""Every scheme × every model feature: the pair runs with the scheme's identities, or the scheme refuses the
model with a named error. The table asserted here is the one of docs/schemes.md ("Features")."""

import numpy as np
import pytest

import reissner

SEC = reissner.Section(EA=1e4, GA=1e4, EI=100.0, rhoA=1.0, rhoI=10.0)

SCHEMES = {
    "energy-conserving": reissner.EnergyConserving(),
    "energy-decaying": reissner.EnergyDecaying(0.1, 0.1),
    "energy-momentum": reissner.EnergyMomentum(),
    "energy-decaying-2": reissner.EnergyDecaying2(0.05, 0.05),
    "gams-viscous": reissner.GamsViscous(0.1),
    "midpoint": reissner.Midpoint(),
    "trapezoidal": reissner.Trapezoidal(),
    "newmark": reissner.Newmark(),
    "hht": reissner.HHT(hht_alpha=-0.1),
    "generalized-alpha": reissner.GeneralizedAlpha(0.8),
}
#: schemes with an exact energy identity (the balance residual closes to the Newton tolerance)
ENERGY_EXACT = {
    "energy-conserving",
    "energy-decaying",
    "energy-momentum",
    "energy-decaying-2",
    "gams-viscous",
}
FEATURES = [
    "none",
    "springs",
    "follower load",
    "hinge",
    "point mass",
    "gravity",
    "prescribed motion",
    "distributed load",
    "order 2",
    "order 3",
]
#: (scheme, feature) pairs a scheme refuses, with a pattern of its message
REFUSED = {
    **{
        (s, f): pat
        for s in ("energy-momentum", "energy-decaying-2")
        for f, pat in (
            ("order 2", "order 1"),
            ("order 3", "order 1"),
        )
    },
}
#: features under which no external force or moment acts: P and H are constants of the motion
FREE = {"none", "hinge", "point mass"}


def featured_model(feature: str) -> reissner.Model:
    """A free beam of 4 elements (2 m), bent and spinning, with one feature added."""
    m = reissner.Model(f"beam with {feature}")
    order = {"order 2": 2, "order 3": 3}.get(feature, 1)
    if feature == "hinge":
        a = m.add_member((0.0, 0.0), (1.0, 0.3), 2, SEC)
        h = m.add_hinge(a.end)
        b = m.add_member((1.0, 0.3), (2.0, 0.0), 2, SEC, start_node=h)
        nodes = [a.start, a.end, h, b.end]
    else:
        a = m.add_member((0.0, 0.0), (2.0, 0.3), 4, SEC, order=order)
        nodes = [a.start, a.end]
    for k, n in enumerate(nodes):  # the hinge's two nodes share x, y (and so their vx, vy)
        k = 1 if feature == "hinge" and k == 2 else k
        m.set_initial_velocity(n, vx=0.3 * k, vy=-0.2, omega=0.4 + 0.1 * k)
    tip = nodes[-1]
    if feature == "springs":
        m.add_spring(tip, "y", 500.0)
        m.add_spring(a.start, "theta", 50.0, other=tip)
    elif feature == "follower load":
        m.add_follower_load(tip, fx=0.0, fy=20.0)
    elif feature == "point mass":
        m.add_point_mass(tip, mass=0.5, rotary_inertia=0.02)
    elif feature == "gravity":
        m.set_gravity(0.0, -9.81)
    elif feature == "prescribed motion":
        m.fix(a.start, ("x", "y"))
        m.prescribe(a.start, "theta", reissner.Sine(frequency=2.0), value=0.1)
        m.set_initial_velocity(a.start)
    elif feature == "distributed load":
        m.add_distributed_load(a.name, qx=1.0, qy=-3.0)
    return m


@pytest.mark.parametrize("feature", FEATURES)
@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_scheme_runs_the_feature_with_its_identities_or_refuses_it_by_name(scheme, feature):
    model = featured_model(feature)
    integrator = SCHEMES[scheme]
    kw = dict(dt=0.01, t_end=0.08, newton=reissner.NewtonOptions(rtol=1e-12))
    if (scheme, feature) in REFUSED:
        with pytest.raises(ValueError, match=REFUSED[scheme, feature]) as err:
            reissner.simulate(model, integrator, **kw)
        assert scheme in str(err.value) or type(integrator).__name__ in str(err.value)
        return
    r = reissner.simulate(model, integrator, **kw)
    assert r.status == "completed" and r.info["steps_done"] == 8
    scale = max(np.abs(r.energy_total).max(), np.abs(r.energy_kinetic).max(), np.abs(r.work_external).max())
    if scheme in ENERGY_EXACT:
        assert np.abs(r.energy_balance_residual).max() <= 1e-8 * scale
    if feature in FREE and scheme in ("energy-momentum", "midpoint"):  # P and H exact
        for name in ("momentum_x", "momentum_y", "angular_momentum"):
            x = getattr(r, name)
            assert np.ptp(x) <= 1e-9 * max(1.0, np.abs(x).max()), name
    elif feature in FREE and scheme not in ("newmark", "hht", "generalized-alpha", "trapezoidal"):
        for name in ("momentum_x", "momentum_y"):  # P exact for the mid-point family
            x = getattr(r, name)
            assert np.ptp(x) <= 1e-9 * max(1.0, np.abs(x).max()), name
