"""Hinge and support forces in the results: the force a hinge's pin exerts on the side of its second node
(the scheme's residual contributions of that side at the shared x, y), each support's force and moment."""

from __future__ import annotations

import json

import numpy as np
import pytest

from oracle import reference_assembly
from reissner import Model, Section, simulate
from reissner.analysis.static import solve_static
from reissner.assembly.assembler import Assembly
from reissner.assembly.hinges import hinge_split, support_table
from reissner.integrators import State, make_integrator
from reissner.solvers.newton import NewtonOptions

G = 9.81
SEC = Section(EA=1e6, GA=5e5, EI=1e3, rhoA=20.0, rhoI=0.1)
TIGHT = NewtonOptions(rtol=1e-13)
SCHEMES = (
    "energy-conserving",
    "energy-decaying",
    "gams-viscous",
    "midpoint",
    "trapezoidal",
    "newmark",
    "hht",
    "generalized-alpha",
    "energy-momentum",
    "energy-decaying-2",
)


def two_link(n: int = 3):
    """A double pendulum of two flexible links under gravity: the upper pinned at the origin, the lower
    hinged to its end (its start is the hinge's second node)."""
    m = Model("two-link pendulum")
    up = m.add_member((0, 0), (1, 0), n, SEC, name="upper")
    m.pin(up.start)
    b = m.add_hinge(up.end)
    lo = m.add_member((1, 0), (1.6, -0.8), n, SEC, name="lower", start_node=b)
    m.set_gravity(0.0, -G)
    return m, lo


def _lower(asm: Assembly, lo):
    """(dofs [k, 6], masses [k, 6, 6], weight (x, y) (N)) of the lower link's elements."""
    e = list(lo.elements)
    weight = np.array([0.0, -G]) * float(np.sum(asm.elements.rhoA[e] * asm.elements.length[e]))
    return asm.elements.dofs[e], asm.element_mass[e], weight


def _momentum(dofs, Me, v) -> np.ndarray:
    """Linear momentum (x, y) (kg m/s) of elements from their consistent masses."""
    f = np.einsum("eab,eb->ea", Me, v[dofs])
    return np.array([f[:, 0::3].sum(), f[:, 1::3].sum()])


def _steps(asm, name, n=30, dt=1e-2):
    integ = make_integrator(name)
    q0, v0 = asm.model.initial_state()
    st = integ.init(asm, State(0.0, q0, v0))
    for _ in range(n):
        new, info = integ.step(asm, st, dt, TIGHT)
        yield st, new, info
        st = new


def test_hinge_force_is_the_lower_links_momentum_change_minus_its_weight_energy_conserving():
    """EC: the pin's force on the lower link is its discrete momentum change per step over Δt minus its
    weight, to 1e-11 of the weight (the Newton residual at its free nodes is all that differs; 7e-14
    measured)."""
    m, lo = two_link()
    asm = Assembly(m)
    dofs, Me, weight = _lower(asm, lo)
    dt = 1e-2
    worst = biggest = 0.0
    for st, new, info in _steps(asm, "energy-conserving", dt=dt):
        balance = (_momentum(dofs, Me, new.v) - _momentum(dofs, Me, st.v)) / dt - weight
        F = info.hinge_forces[0]
        worst = max(worst, float(np.abs(F - balance).max()) / abs(weight[1]))
        biggest = max(biggest, float(np.abs(F).max()))
    assert worst <= 1e-11
    assert biggest > 0.1 * abs(weight[1])  # a force that matters (the links' release is near free fall)


@pytest.mark.parametrize(
    "name", ["energy-decaying", "midpoint", "trapezoidal", "energy-momentum", "energy-decaying-2"]
)
def test_hinge_force_balance_other_schemes(name):
    """Every scheme whose balance is M Δv/Δt + f − f_ext (mid-point family, EM; ED2: the mean of its two
    half-steps) has the same identity: hinge force = ΔP/Δt − weight of the lower link."""
    m, lo = two_link()
    asm = Assembly(m)
    dofs, Me, weight = _lower(asm, lo)
    dt = 1e-2
    for st, new, info in _steps(asm, name, dt=dt):
        balance = (_momentum(dofs, Me, new.v) - _momentum(dofs, Me, st.v)) / dt - weight
        assert np.abs(info.hinge_forces[0] - balance).max() <= 1e-9 * abs(weight[1])


def test_hinge_force_newmark_is_end_point():
    """The Newmark family reports end-point reactions R_{n+1} = M a_{n+1} + f_int − f_ext, so Newmark's
    hinge force is M a_{n+1} − weight of the lower link (not the momentum change over the step). (HHT and
    generalized-α solve the α-weighted balance: their end-point residual at the link's free nodes is not
    zero, and the identity holds only to it; their hinge forces are tested against the vectorised step.)"""
    m, lo = two_link()
    asm = Assembly(m)
    dofs, Me, weight = _lower(asm, lo)
    for _, new, info in _steps(asm, "newmark"):
        balance = _momentum(dofs, Me, new.extra["a"]) - weight
        assert np.abs(info.hinge_forces[0] - balance).max() <= 1e-9 * abs(weight[1])


@pytest.mark.parametrize("name", SCHEMES)
def test_hinge_force_compiled_equals_vectorised(name):
    """The compiled path (the scheme's kernels on the split model) and the vectorised path (its numpy
    residual on the split assembly, numpy elements) give the same hinge forces, as they give the same
    reactions: to 1e-11 of the lower link's weight, plus the residuals where the two Newtons stopped (the
    numpy path's unknowns are positions, its round-off floor higher: it may stop one iteration earlier;
    the forces then differ by about that residual, twice it for the Newmark family's accelerations)."""
    m, lo = two_link()
    fast, ref = Assembly(m), reference_assembly(m)
    weight = abs(_lower(fast, lo)[2][1])
    integ = make_integrator(name)
    for st, _, info in _steps(fast, name, n=5):
        _, info_ref = integ.step(ref, st, 1e-2, TIGHT)
        assert info_ref.hinge_forces is not None
        stop = info.newton.residuals[-1] + info_ref.newton.residuals[-1]
        assert np.abs(info.hinge_forces - info_ref.hinge_forces).max() <= 1e-11 * weight + 2.0 * stop


def test_hinge_force_in_results_and_file(tmp_path):
    """Result.hinge_forces and Result.support_forces per saved step (NaN at step 0), and results.nc holds
    them with units and long names; no moment variable for hinges."""
    from reissner.io.dataset import open_results
    from reissner.io.netcdf import NetCDFWriter

    m, lo = two_link()
    writer = NetCDFWriter(tmp_path / "results.nc", model=m)
    r = simulate(m, "energy-conserving", dt=1e-2, t_end=0.1, save_every=2, sinks=[writer])
    assert r.hinge_forces.shape == (r.n_saved, 1, 2)
    assert r.support_forces.shape == (r.n_saved, 1, 3)
    assert np.isnan(r.hinge_forces[0]).all() and np.isnan(r.support_forces[0]).all()
    assert np.isfinite(r.hinge_forces[1:]).all()
    assert np.isnan(r.support_forces[1:, 0, 2]).all()  # a pin: no moment
    # the support's force is the nodal reaction of its node
    np.testing.assert_array_equal(r.support_forces[1:, 0, :2], r.reactions[1:, 0, :2])
    assert r.info["hinges"] == [{"name": "hinge 0", "nodes": [m.hinges[0][0], m.hinges[0][1]]}]
    ds = open_results(tmp_path)
    np.testing.assert_array_equal(ds["hinge_fx"].values, r.hinge_forces[:, :, 0])
    np.testing.assert_array_equal(ds["hinge_fy"].values, r.hinge_forces[:, :, 1])
    np.testing.assert_array_equal(ds["support_fy"].values, r.support_forces[:, :, 1])
    assert ds["hinge_fx"].attrs["units"] == "N" and ds["support_moment"].attrs["units"] == "N m"
    assert "pin" in ds["hinge_fx"].attrs["long_name"]
    assert int(ds["hinge_other"].values[0]) == m.hinges[0][1]
    assert json.loads(ds["support_node"].attrs["dofs"]) == [["x", "y"]]
    assert not any(name.startswith("hinge_m") for name in ds.variables)
    xr_ds = r.to_xarray(model=m)
    np.testing.assert_array_equal(xr_ds["hinge_fy"].values, ds["hinge_fy"].values)


def test_hinge_forces_every_saved_step_across_chunks():
    """The compiled loop's hinge pass covers every saved step of every chunk (and steps not saved are
    skipped): the same forces with chunks of one step as with long chunks."""
    m, _ = two_link()
    a = simulate(m, "energy-conserving", dt=1e-2, t_end=0.13, save_every=3)
    b = simulate(m, "energy-conserving", dt=1e-2, t_end=0.13, save_every=3, batched=False)
    np.testing.assert_allclose(a.hinge_forces[1:], b.hinge_forces[1:], rtol=0, atol=1e-9)
    assert np.isfinite(a.hinge_forces[1:]).all()


def test_clamped_beam_support_balances_the_load_at_static_equilibrium():
    """A cantilever under a tip load and a distributed load: once the motion has died out (ED damps it),
    the clamp's force balances the loads and its moment balances their moment about the clamp."""
    m = Model("cantilever")
    sec = Section(EA=1e5, GA=5e4, EI=50.0, rhoA=1.0, rhoI=0.01)
    beam = m.add_member((0, 0), (1, 0), 8, sec, name="beam")
    m.fix(beam.start)
    m.add_nodal_load(beam.end, fy=-2.0)
    m.add_distributed_load("beam", qy=-1.0)
    r = simulate(
        m, make_integrator("energy-decaying", alpha=0.3, beta=0.3), dt=0.05, t_end=40.0, save_every=100
    )
    F = r.support_forces[-1, 0]
    assert r.info["supports"][0]["moment"]
    np.testing.assert_allclose(F[:2], [0.0, 3.0], atol=1e-6)  # the loads' total is (0, −3) N
    # moment about the clamp of the loads at the deformed positions (the distributed load's consistent
    # nodal forces): M_support + Σ (x_i − x_0) f_y,i = 0
    x = r.q[-1, :, 0] - r.q[-1, 0, 0]
    nodes = list(beam.nodes)
    fy = np.zeros(m.n_nodes)
    fy[nodes] -= 1.0 / 8
    fy[nodes[0]] += 0.5 / 8
    fy[nodes[-1]] += 0.5 / 8 - 2.0
    np.testing.assert_allclose(F[2], -float(x @ fy), atol=1e-6)


def test_support_reaction_static_model_agrees_with_the_static_solver():
    """The settled dynamic support moment equals the static solver's equilibrium (same loads)."""
    m = Model("cantilever")
    sec = Section(EA=1e5, GA=5e4, EI=50.0, rhoA=1.0, rhoI=0.01)
    beam = m.add_member((0, 0), (1, 0), 4, sec, name="beam")
    m.fix(beam.start)
    m.add_nodal_load(beam.end, fy=-2.0)
    st = solve_static(m, n_steps=2)
    r = simulate(
        m, make_integrator("energy-decaying", alpha=0.3, beta=0.3), dt=0.05, t_end=40.0, save_every=100
    )
    x_tip = float(st.q[-1][beam.end, 0])
    np.testing.assert_allclose(r.support_forces[-1, 0, 2], 2.0 * x_tip, rtol=1e-6)


def test_support_table_names_clamps_pins_and_prescribed():
    m = Model("supports")
    beam = m.add_member((0, 0), (2, 0), 2, SEC, name="beam")
    m.fix(beam.start)
    m.pin(beam.end)
    from reissner.model.timefunctions import Ramp

    m.prescribe(beam.nodes[1], "y", Ramp(0, 1), value=0.1)
    t = support_table(m)
    assert [s["node"] for s in t] == [0, 1, 2]
    assert t[0]["dofs"] == ["x", "y", "theta"] and t[0]["moment"]
    assert t[1]["dofs"] == ["y"] and not t[1]["moment"]
    assert t[2]["dofs"] == ["x", "y"] and not t[2]["moment"]


def test_three_members_on_one_supported_pin():
    """Three members on one pin that is also a support (two hinges at one place): each hinge reports the
    force on its own second node's member, and the support's reaction minus the two hinge forces is the
    force on the first member — by the first member's balance (EC), its momentum change per step over Δt
    minus its weight."""
    m = Model("three at a pin")
    a = m.add_member((0, 0), (1, 0), 2, SEC, name="a")
    m.pin(a.end)
    m.add_member((1, 0), (2, 0.5), 2, SEC, name="b", start_node=m.add_hinge(a.end))
    m.add_member((1, 0), (1.2, 1), 2, SEC, name="c", start_node=m.add_hinge(a.end))
    m.set_gravity(0, -G)
    asm = Assembly(m)
    assert hinge_split(asm).shadow.shape == (2, 2)
    dofs, Me, weight = _lower(asm, a)
    pin = asm.node_dofs[a.end, :2]
    dt = 1e-2
    for st, new, info in _steps(asm, "energy-conserving", n=10, dt=dt):
        on_a = info.reactions[pin] - info.hinge_forces.sum(axis=0)
        balance = (_momentum(dofs, Me, new.v) - _momentum(dofs, Me, st.v)) / dt - weight
        assert np.abs(on_a - balance).max() <= 1e-9 * abs(weight[1])
        assert np.abs(info.hinge_forces).max() > 1.0


def test_support_names_from_the_model_file_and_the_api():
    """A support is named by ``name`` in ``[[supports]]``, else by its node reference as written; in the
    Python API by ``fix(..., name=)``, else "node N"."""
    import reissner.io as rio

    text = """
[sections.s]
EA = 1e6
GA = 5e5
EI = 1e3
rhoA = 2.0
rhoI = 0.01

[[members]]
name = "beam"
start = [0.0, 0.0]
end = [2.0, 0.0]
n_elements = 2
section = "s"

[[supports]]
node = "beam.start"
kind = "clamp"

[[supports]]
node = "beam.end"
kind = "pin"
name = "right bearing"

[[supports]]
node = 1
dofs = ["y"]

[analysis]
dt = 0.1
t_end = 0.2
"""
    m = rio.parse_model(text, source="named.toml").model
    assert [s["name"] for s in support_table(m)] == ["beam.start", "node 1", "right bearing"]
    api = Model("api")
    beam = api.add_member((0, 0), (1, 0), 1, SEC)
    api.fix(beam.start, name="wall")
    api.pin(beam.end)
    assert [s["name"] for s in support_table(api)] == ["wall", f"node {beam.end}"]


def test_hinge_names():
    """A hinge is named by add_hinge(..., name=), else "hinge K"; a model file's by the hinged member end."""
    import reissner.io as rio

    m = Model("h")
    a = m.add_member((0, 0), (1, 0), 1, SEC, name="a")
    m.add_member((1, 0), (2, 0), 1, SEC, start_node=m.add_hinge(a.end, name="knee"))
    m.add_member((1, 0), (1, 1), 1, SEC, start_node=m.add_hinge(a.end))
    assert [m.hinge_name(k) for k in range(2)] == ["knee", "hinge 1"]
    text = """
[sections.s]
EA = 1e6
GA = 5e5
EI = 1e3
rhoA = 2.0
rhoI = 0.01

[[members]]
name = "a"
start = [0.0, 0.0]
end = [1.0, 0.0]
n_elements = 1
section = "s"

[[members]]
start = "a.end"
end = [2.0, 0.0]
start_hinge = true
n_elements = 1
section = "s"

[analysis]
dt = 0.1
t_end = 0.2
"""
    mf = rio.parse_model(text, source="h.toml").model
    assert mf.hinge_name(0) == "member1.start" and mf.members[1].name == "member1"


def test_hinge_force_on_a_sparse_system_matches_the_banded_one():
    """A sparse linear system runs the vectorised step (compiled elements): the same hinge forces."""
    m, lo = two_link()
    banded, sparse = Assembly(m), Assembly(m, solver="sparse")
    weight = abs(_lower(banded, lo)[2][1])
    integ = make_integrator("energy-conserving")
    for st, _, info in _steps(banded, "energy-conserving", n=5):
        _, other = integ.step(sparse, st, 1e-2, TIGHT)
        assert np.abs(info.hinge_forces - other.hinge_forces).max() <= 1e-11 * weight
