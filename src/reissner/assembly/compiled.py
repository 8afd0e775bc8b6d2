"""The compiled model: the arrays of one :class:`~reissner.assembly.Assembly` as a numba struct, built once,
and the measures (energies, momenta, resultants) computed from it — the only copy every compiled path uses.

A :class:`CompiledModel` holds plain arrays only (shapes in brackets; ne linear elements, nd dofs, nf free
dofs, ns springs, nn nodes, nl loads):

- beam group (order 1): props [ne, 13] (:func:`~reissner.elements.linear_numba.compensated_properties`:
  the 7 columns of :func:`~reissner.elements.linear_numba.element_properties` and the reference
  configuration's),
  edofs [ne, 6], emass [ne, 6, 6] consistent mass (kg, kg m²), eband [ne, 6] the band rows of edofs
  (−1 constrained) and mblk [ne, 3, 4] the mass's nonzero 2 × 2 blocks (:func:`_element_tables`);
- springs: sdofs [ns, 2] (column 1 −1 for a grounded spring), sk [ns] (N/m or N m/rad), sref [ns, 2]
  the dofs' unstressed values;
- point masses: pmass [nd] on the dof diagonal, pm, pj [nn] per node (kg, kg m²); mabs [nd] the row sums
  Σ_j |M_ij| of the whole mass (kg, kg m²: the scale of the round-off of an inertia term,
  :func:`residual_norms`);
- the linear system: band_of [nd] row of each free dof in the band storage (−1 constrained), free [nf],
  constrained [nc], band [1] the half bandwidth;
- loads: table [nl, nd] nodal and distributed loads per unit time-function factor, grav [nd] gravity's
  nodal forces (N, N m);
- follower loads (:meth:`Assembly.follower_force`): fdofs [nfol, 3] the (x, y, θ) dofs of each loaded node,
  fF0 [nfol, 2] the force at θ = 0 per unit time-function factor (N), ftf [nfol] the column of each load's
  time function in the factors the driver tabulates (after the nl of the table's loads);
- node_dofs [nn, 3], q0 [nd] the reference configuration, is_rot [nd] 1 on rotation dofs;
- higher-order group (all Lagrange elements of order 2 and 3, nh of them, padded to order 3): hdofs
  [nh, 16] and hgauss [nh, 3, 16] the tables of :mod:`reissner.elements.lagrange_numba`, hmass
  [nh, 12, 12] consistent mass (kg, kg m²); in a model without them, three empty 1-D arrays (a type of
  their own: the section "higher-order group" below);
- row_seg [n_segments] the model segment of each element row: the element arrays (stress, strain
  increments) have the linear elements' rows first, then one row per higher-order Gauss point (those of an
  order-p element lie in its p segments, as :meth:`Assembly.resultants` reports them).

Compiled paths apply to banded systems of beam elements of order 1–3, springs, point masses and
follower loads.
"""

from __future__ import annotations

import weakref
from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from reissner.elements.lagrange_numba import MAX_DOFS, lagrange_kernel_u, lagrange_tables
from reissner.elements.linear_numba import compensated_properties, element_kernel_u
from reissner.solvers.kernel_args import field_type
from reissner.solvers.newton import ENERGY_ROUND, ROUND

__all__ = [
    "CompiledModel",
    "compiled_model",
    "compiled_reason",
    "follower_time_functions",
    "measures",
    "split_compiled_model",
    "residual_norms",
    "rounded_sizes",
    "ROUND",
    "ENERGY_ROUND",
]



class CompiledModel(NamedTuple):
    """Constant arrays of one assembly (module docstring)."""

    props: np.ndarray
    edofs: np.ndarray
    emass: np.ndarray
    pmass: np.ndarray
    mabs: np.ndarray
    sdofs: np.ndarray
    sk: np.ndarray
    sref: np.ndarray
    band_of: np.ndarray
    free: np.ndarray
    constrained: np.ndarray
    band: np.ndarray
    table: np.ndarray
    grav: np.ndarray
    fdofs: np.ndarray
    fF0: np.ndarray
    ftf: np.ndarray
    node_dofs: np.ndarray
    pm: np.ndarray
    pj: np.ndarray
    q0: np.ndarray
    is_rot: np.ndarray
    hdofs: np.ndarray
    hgauss: np.ndarray
    hmass: np.ndarray
    row_seg: np.ndarray
    eband: np.ndarray
    mblk: np.ndarray


def compiled_reason(assembly) -> str | None:
    """Why ``assembly`` has no compiled model (a sentence), or None if it has one."""
    if assembly.system.method != "banded":
        return f"the {assembly.system.method} linear system takes the vectorised path"
    return None


def follower_time_functions(assembly) -> list:
    """The time functions whose factors the compiled loop tabulates: the table's loads' (columns 0 … nl − 1)
    and then the follower loads' (columns ``CompiledModel.ftf``)."""
    return list(assembly._time_functions) + list(getattr(assembly, "_fol_tf", []))


_MODELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def compiled_model(assembly) -> CompiledModel | None:
    """The :class:`CompiledModel` of ``assembly`` (built once), or None where :func:`compiled_reason`
    gives a reason."""
    if compiled_reason(assembly) is not None:
        return None
    m = _MODELS.get(assembly)
    if m is None:
        m = _MODELS[assembly] = _build(assembly)
    return m


def _spring_arrays(assembly) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    dofs, k, ref = [], [], []
    for sp in assembly.spring_groups:
        n, width = sp.dofs.shape
        d = np.full((n, 2), -1, dtype=np.int64)
        r = np.zeros((n, 2))
        d[:, :width] = sp.dofs
        r[:, :width] = sp.reference
        dofs.append(d)
        ref.append(r)
        k.append(sp.stiffness_matrix[:, 0, 0])
    if not dofs:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0), np.zeros((0, 2))
    return (
        np.ascontiguousarray(np.concatenate(dofs)),
        np.ascontiguousarray(np.concatenate(k), dtype=float),
        np.ascontiguousarray(np.concatenate(ref)),
    )


def split_compiled_model(assembly, split) -> CompiledModel:
    """The :class:`CompiledModel` of the split model of ``assembly``
    (:class:`~reissner.assembly.hinges.HingeSplit`): its arrays, with the band rows of the original dofs
    (a split dof reads the unknown of its original) and the split free and constrained dofs."""
    m = compiled_model(assembly)
    return _build(
        split.assembly,
        band_of=np.ascontiguousarray(m.band_of[split.idx]),
        band=m.band,
        free=split.free,
        constrained=split.constrained,
    )


def _build(assembly, band_of=None, band=None, free=None, constrained=None) -> CompiledModel:
    sys_ = assembly.system
    nd = assembly.n_dofs
    if band_of is None:
        band_of = np.full(nd, -1, dtype=np.int64)
        band_of[assembly.free] = sys_.band_dof
        band = np.array([sys_.bandwidth], dtype=np.int64)
        free, constrained = assembly.free, assembly.constrained
    sdofs, sk, sref = _spring_arrays(assembly)
    emass = assembly.group_mass[0]
    pt = np.asarray(assembly._point_table, dtype=float)
    is_rot = np.zeros(nd, dtype=np.int64)
    is_rot[assembly.node_dofs[:, 2]] = 1
    nl = assembly._load_table.shape[0]
    return CompiledModel(
        props=compensated_properties(
            np.asarray(assembly._props, dtype=float),
            assembly.elements.dofs,
            np.asarray(assembly.q0, dtype=float),
        ),
        edofs=np.ascontiguousarray(assembly.elements.dofs, dtype=np.int64),
        emass=np.ascontiguousarray(emass, dtype=float),
        pmass=np.ascontiguousarray(assembly.point_mass, dtype=float),
        mabs=np.ascontiguousarray(np.asarray(abs(assembly.mass).sum(axis=1)).ravel(), dtype=float),
        sdofs=sdofs,
        sk=sk,
        sref=sref,
        band_of=band_of,
        free=np.ascontiguousarray(free, dtype=np.int64),
        constrained=np.ascontiguousarray(constrained, dtype=np.int64),
        band=np.ascontiguousarray(band, dtype=np.int64),
        table=np.ascontiguousarray(assembly._load_table, dtype=float).reshape(nl, nd),
        grav=np.ascontiguousarray(assembly.gravity_force, dtype=float),
        fdofs=np.ascontiguousarray(assembly._fol_dofs, dtype=np.int64).reshape(-1, 3),
        fF0=np.ascontiguousarray(assembly._fol_F0, dtype=float).reshape(-1, 2),
        ftf=nl + np.arange(len(assembly._fol_tf), dtype=np.int64),
        node_dofs=np.ascontiguousarray(assembly.node_dofs, dtype=np.int64),
        pm=np.ascontiguousarray(pt[:, 0]),
        pj=np.ascontiguousarray(pt[:, 1]),
        q0=np.ascontiguousarray(assembly.q0, dtype=float),
        is_rot=is_rot,
        **_lagrange_arrays(assembly),
        **_element_tables(emass, assembly.elements.dofs, band_of),
    )


def _element_tables(emass: np.ndarray, edofs: np.ndarray, band_of: np.ndarray) -> dict:
    """eband [ne, 6] the band row of each linear element's dofs (−1 constrained) and mblk [ne, 3, 4] the
    nonzero entries of its consistent mass, (M[c, c], M[c, c+3], M[c+3, c], M[c+3, c+3]) for c = x, y, θ
    (kg, kg m²): the element loops read them instead of band_of[edofs] and the 36 entries of emass
    (measured: the band scatter and M Δv took 40 % of the element pass at 10 000 elements)."""
    edofs = np.asarray(edofs, dtype=np.int64)
    ne = edofs.shape[0]
    a = np.arange(6)
    coupled = (a[:, None] % 3) == (a[None, :] % 3)
    if ne and np.any(emass[:, ~coupled] != 0.0):
        raise AssertionError("a linear element's consistent mass couples different dof kinds")
    c = np.arange(3)
    mblk = np.stack(
        [emass[:, c, c], emass[:, c, c + 3], emass[:, c + 3, c], emass[:, c + 3, c + 3]], axis=-1
    ).reshape(ne, 3, 4)
    return dict(
        eband=np.ascontiguousarray(band_of[edofs].reshape(ne, 6), dtype=np.int64),
        mblk=np.ascontiguousarray(mblk, dtype=float),
    )


def _lagrange_arrays(assembly) -> dict:
    """hdofs, hgauss, hmass and row_seg of the CompiledModel (module docstring) from the assembly's
    higher-order groups."""
    ne = assembly.elements.dofs.shape[0]
    segs = [np.asarray(assembly.linear_segments, dtype=np.int64)]
    if not assembly.groups:  # no group: a type of its own (the section "higher-order group" below)
        z = np.zeros(0)
        return dict(hdofs=np.zeros(0, dtype=np.int64), hgauss=z, hmass=z, row_seg=segs[0])
    dofs, gauss, mass = [], [], []
    row = ne
    for grp, gsegs, Me in zip(assembly.groups, assembly.group_segments, assembly.group_mass[1:], strict=True):
        n, p = grp.n_elements, grp.order
        g, d = lagrange_tables(grp, row + np.arange(n * p).reshape(n, p))
        k = Me.shape[1]
        M = np.zeros((n, MAX_DOFS, MAX_DOFS))
        M[:, :k, :k] = Me
        gauss.append(g)
        dofs.append(d)
        mass.append(M)
        segs.append(np.asarray(gsegs, dtype=np.int64).ravel())
        row += n * p
    return dict(
        hdofs=np.ascontiguousarray(np.concatenate(dofs)),
        hgauss=np.ascontiguousarray(np.concatenate(gauss)),
        hmass=np.ascontiguousarray(np.concatenate(mass)),
        row_seg=np.ascontiguousarray(np.concatenate(segs)),
    )


def to_segments(m: CompiledModel, rows: np.ndarray) -> np.ndarray:
    """An element array [n_rows, 3] in row order (module docstring) in model-segment order."""
    out = np.empty_like(rows)
    out[m.row_seg] = rows
    return out


@njit(cache=True, error_model="numpy")
def measures(m, q, qlo, v, res, out):  # pragma: no cover
    """Energies and momenta of the state (q + qlo, v) [nd] (qlo the compensation of the schemes that carry
    one, else zeros): out[0:6] = T, V, V_g (J), P_x, P_y (kg m/s), H about the origin (kg m²/s); res
    [n_segments, 3] the material resultants (N, Q, M) at each segment's Gauss point (in segment order). V
    includes the springs; V_g is measured from the reference configuration. The strains are formed from
    the displacements (q − q0) + qlo as :func:`~reissner.elements.linear_numba.element_kernel_u` forms them,
    so that V and the resultants agree with the forces of the compensated steps at any load size."""
    props, edofs, emass, q0, row_seg = m.props, m.edofs, m.emass, m.q0, m.row_seg
    pmass, pm, pj, grav = m.pmass, m.pm, m.pj, m.grav
    T = 0.0
    V = 0.0
    px = 0.0
    py = 0.0
    H = 0.0
    for e in range(props.shape[0]):
        L, EA, GA, EI = props[e, 0], props[e, 4], props[e, 5], props[e, 6]
        d = edofs[e]
        u0, u1, u2 = (
            (q[d[0]] - q0[d[0]]) + qlo[d[0]],
            (q[d[1]] - q0[d[1]]) + qlo[d[1]],
            (q[d[2]] - q0[d[2]]) + qlo[d[2]],
        )
        u3, u4, u5 = (
            (q[d[3]] - q0[d[3]]) + qlo[d[3]],
            (q[d[4]] - q0[d[4]]) + qlo[d[4]],
            (q[d[5]] - q0[d[5]]) + qlo[d[5]],
        )
        g0, g1 = _strain_u(
            props[e, 7], props[e, 8], props[e, 9], props[e, 10], (u3 - u0) / L, (u4 - u1) / L, 0.5 * (u2 + u5)
        )
        kappa = props[e, 12] + (u5 - u2) / L
        r = row_seg[e]
        res[r, 0] = EA * g0
        res[r, 1] = GA * g1
        res[r, 2] = EI * kappa
        V += 0.5 * L * (EA * g0**2 + GA * g1**2 + EI * kappa**2)
        for a in range(6):
            s_ = 0.0
            for b in range(6):
                s_ += emass[e, a, b] * v[d[b]]
            T += v[d[a]] * s_
        for a in range(2):  # translational and rotational blocks of the consistent mass
            sx = 0.0
            sy = 0.0
            sr = 0.0
            for b in range(2):
                sx += emass[e, 3 * a, 3 * b] * v[d[3 * b]]
                sy += emass[e, 3 * a, 3 * b] * v[d[3 * b + 1]]
                sr += emass[e, 3 * a + 2, 3 * b + 2] * v[d[3 * b + 2]]
            px += sx
            py += sy
            H += q[d[3 * a]] * sy - q[d[3 * a + 1]] * sx + sr
    hv, hT, hpx, hpy, hH = higher_order_measures(m, q, qlo, v, res)
    V += hv
    T += hT
    px += hpx
    py += hpy
    H += hH
    for g in range(q.shape[0]):
        T += pmass[g] * v[g] * v[g]
    nd_ = m.node_dofs
    for n in range(nd_.shape[0]):
        x, y, vx, vy = q[nd_[n, 0]], q[nd_[n, 1]], v[nd_[n, 0]], v[nd_[n, 1]]
        px += pm[n] * vx
        py += pm[n] * vy
        H += pm[n] * (x * vy - y * vx) + pj[n] * v[nd_[n, 2]]
    for k in range(m.sk.shape[0]):
        g0, g1 = m.sdofs[k, 0], m.sdofs[k, 1]
        u = (q[g0] - m.sref[k, 0]) + qlo[g0]
        if g1 >= 0:
            u -= (q[g1] - m.sref[k, 1]) + qlo[g1]
        V += 0.5 * m.sk[k] * u * u
    Vg = 0.0
    for g in range(q.shape[0]):
        Vg -= grav[g] * ((q[g] - q0[g]) + qlo[g])
    out[0] = 0.5 * T
    out[1] = V
    out[2] = Vg
    out[3] = px
    out[4] = py
    out[5] = H


@njit(cache=True, error_model="numpy", inline="always")
def _strain_u(r0x, r0y, c0, s0, ux, uy, phi):  # pragma: no cover
    """Γ − Γ₀ = (R(θ) − R(θ_r))ᵀ r₀′ + R(θ)ᵀ u′ at θ = θ_r + φ (cos θ_r = c0, sin θ_r = s0), as
    :func:`~reissner.elements.linear_numba.element_kernel_u` forms it."""
    h = np.sin(0.5 * phi)
    cm, sp = -2.0 * h * h, np.sin(phi)
    dc, ds = c0 * cm - s0 * sp, s0 * cm + c0 * sp
    c, s = c0 + dc, s0 + ds
    return (dc * r0x + ds * r0y) + (c * ux + s * uy), (-ds * r0x + dc * r0y) + (-s * ux + c * uy)


@njit(cache=True, error_model="numpy")
def lagrange_measures(m, q, qlo, v, res):  # pragma: no cover
    """The higher-order group's part of :func:`measures`: (V (J), vᵀMv (2 J), P_x, P_y (kg m/s), H about the
    origin (kg m²/s)); its resultants into res [n_segments, 3]."""
    hd, hg, hm = m.hdofs, m.hgauss, m.hmass
    V = 0.0
    T = 0.0
    px = 0.0
    py = 0.0
    H = 0.0
    for e in range(hd.shape[0]):
        p = hd[e, 12]
        n = p + 1
        for g in range(p):
            gp = hg[e, g]
            r0x = 0.0
            r0y = 0.0
            th_r = gp[1]
            k0 = 0.0
            ux = 0.0
            uy = 0.0
            phi = 0.0
            kappa = 0.0
            for a in range(n):
                ix, iy, it = hd[e, 3 * a], hd[e, 3 * a + 1], hd[e, 3 * a + 2]
                Da, Na = gp[12 + a], gp[8 + a]
                r0x += Da * m.q0[ix]
                r0y += Da * m.q0[iy]
                th_r += Na * m.q0[it]
                k0 += Da * m.q0[it]
                ux += Da * ((q[ix] - m.q0[ix]) + qlo[ix])
                uy += Da * ((q[iy] - m.q0[iy]) + qlo[iy])
                ut = (q[it] - m.q0[it]) + qlo[it]
                phi += Na * ut
                kappa += Da * ut
            kappa += k0
            g0, g1 = _strain_u(r0x, r0y, np.cos(th_r), np.sin(th_r), ux, uy, phi)
            r = m.row_seg[hd[e, 13 + g]]
            res[r, 0] = gp[4] * g0
            res[r, 1] = gp[5] * g1
            res[r, 2] = gp[6] * kappa
            V += 0.5 * gp[0] * (gp[4] * g0**2 + gp[5] * g1**2 + gp[6] * kappa**2)
        for a in range(3 * n):
            t = 0.0
            for b in range(3 * n):
                t += hm[e, a, b] * v[hd[e, b]]
            T += v[hd[e, a]] * t
        for a in range(n):  # translational and rotational blocks of the consistent mass
            sx = 0.0
            sy = 0.0
            sr = 0.0
            for b in range(n):
                sx += hm[e, 3 * a, 3 * b] * v[hd[e, 3 * b]]
                sy += hm[e, 3 * a, 3 * b] * v[hd[e, 3 * b + 1]]
                sr += hm[e, 3 * a + 2, 3 * b + 2] * v[hd[e, 3 * b + 2]]
            px += sx
            py += sy
            H += q[hd[e, 3 * a]] * sy - q[hd[e, 3 * a + 1]] * sx + sr
    return V, T, px, py, H


# ------------------------------------------------------------------------------------------- assembly
# The pieces every scheme's residual is made of, written into the band storage of the Newton matrix
# (LAPACK layout: A[i, j] at ab[j, 2b + i − j], rows 0 … b−1 the pivoting fill-in).


@njit(cache=True, error_model="numpy", inline="always")
def begin_matrix(m, ab, mass_coeff):  # pragma: no cover
    """Zero the band storage ab [nf, 3b+1] and put mass_coeff × the point masses on its diagonal."""
    kl = m.band[0]
    kv = 2 * kl
    free, band_of, pmass = m.free, m.band_of, m.pmass  # fields read once: kernel_args
    for j in range(ab.shape[0]):
        for r in range(kl, ab.shape[1]):
            ab[j, r] = 0.0
    for i in range(free.shape[0]):
        g = free[i]
        ab[band_of[g], kv] = mass_coeff * pmass[g]


@njit(cache=True, error_model="numpy", inline="always")
def force_terms(props, e, xa, xb, ut, ur):  # pragma: no cover
    """The sums of the absolute values of the terms that make up the force entries of linear element e in
    the configurations given by the rows 0 of xa, xb [1, 6] (as the element kernels take them:
    displacements and increments, or positions and their increments): (translational entries (N),
    rotational entries (N m)). Its strains are sums of terms of the size of r′ and of the rotations (rad),
    so that the round-off of N and Q is ε (EA + GA) times those sizes, not ε |N| (a strain can be far
    smaller than its terms); that of an end moment ε EI (|κ₀| + |θ|/L) plus ½L times the forces'.
    ut (m), ur (rad): the sizes of the element's entries that are rounded one by one at each evaluation,
    translations and rotations — Newton's unknown (resolved to ε per entry, so that K ε|Δq| is where the
    residual stalls, even where xa, xb are its differences or a sum that cancels, u + ½Δq ≈ 0) and any
    configuration formed anew from it (u + ½Δq, positions): r′ then carries ε ut/L, far more than ε|r′|
    on a fine mesh that has moved."""
    L, EA, GA, EI, k0 = props[e, 0], props[e, 4], props[e, 5], props[e, 6], props[e, 12]
    ra = (
        abs(xa[0, 3] - xa[0, 0])
        + abs(xa[0, 4] - xa[0, 1])
        + abs(xb[0, 3] - xb[0, 0])
        + abs(xb[0, 4] - xb[0, 1])
        + ut
    )
    th = abs(xa[0, 2]) + abs(xa[0, 5]) + abs(xb[0, 2]) + abs(xb[0, 5]) + ur
    st = (EA + GA) * (ra / L + th)
    return st, EI * (abs(k0) + th / L) + 0.5 * L * st


@njit(cache=True, error_model="numpy", inline="always")
def rounded_sizes(x, w):  # pragma: no cover
    """(Σ |x| over the translations, over the rotations) of the element row x [1, 6], times w ≥ 0: the ut,
    ur of :func:`force_terms`."""
    return (
        w * (abs(x[0, 0]) + abs(x[0, 1]) + abs(x[0, 3]) + abs(x[0, 4])),
        w * (abs(x[0, 2]) + abs(x[0, 5])),
    )


@njit(cache=True, error_model="numpy")
def add_beams_u(
    m, w, u, du, wa, wb, alpha, s, kscale, mass_coeff, dv, fint, inertia, fabs, stress, dstrain, need, inert
):  # pragma: no cover
    """The beam groups' algorithmic force f(q_a, q_b; α) [nd] added to fint between the configurations
    q_a = q0 + u + wa du and q_b = q_a + wb du (u [nd] the displacements from the reference, du [nd] the
    step's increments), by the kernels on displacements
    (:func:`~reissner.elements.linear_numba.element_kernel_u`, whose strains keep their relative precision
    however small the motion); the sums of the absolute values of the terms of each force entry added to
    fabs [nd] (:func:`force_terms`; the residual's round-off floor, :func:`residual_norms`); if inert,
    their consistent-mass product M dv added to inertia; if need,
    ``kscale · (∂f/∂q_b + s ∂f/∂q_a) + mass_coeff · M`` added to the band storage w.ab; stress, dstrain
    [n_rows, 3] the element outputs (rows of the linear elements, then the higher-order Gauss points' rows
    of :func:`add_lagrange_beams_u`)."""
    edofs, props, eband, mblk = m.edofs, m.props, m.eband, m.mblk  # read once: kernel_args
    kv = 2 * m.band[0]
    ab = w.ab
    xa, xb, fe, Ke = w.r6[0], w.r6[1], w.r6[2], w.Ke
    dw = abs(wa) + abs(wb)  # du is Newton's unknown, rounded per entry (force_terms)
    xd = w.r6[3]
    for e in range(edofs.shape[0]):
        for a in range(6):
            g = edofs[e, a]
            xa[0, a] = u[g] + wa * du[g]
            xb[0, a] = wb * du[g]
            xd[0, a] = du[g]
        element_kernel_u(props, e, xa, xb, 0, alpha, s, need, fe, Ke, stress, dstrain, 0)
        ut, ur = rounded_sizes(xd, dw)
        if wa != 0.0:  # q_a = u + wa du formed per evaluation, rounded to ε|q_a|
            ft, fr = rounded_sizes(xa, 1.0)
            ut += ft
            ur += fr
        st, sr = force_terms(props, e, xa, xb, ut, ur)
        fabs[edofs[e, 0]] += st
        fabs[edofs[e, 1]] += st
        fabs[edofs[e, 2]] += sr
        fabs[edofs[e, 3]] += st
        fabs[edofs[e, 4]] += st
        fabs[edofs[e, 5]] += sr
        for a in range(6):
            fint[edofs[e, a]] += fe[0, a]
        if inert:  # M Δv by the mass's 2 × 2 blocks (the other 24 entries are zero)
            for c in range(3):
                g0, g1 = edofs[e, c], edofs[e, c + 3]
                d0, d1 = dv[g0], dv[g1]
                inertia[g0] += mblk[e, c, 0] * d0 + mblk[e, c, 1] * d1
                inertia[g1] += mblk[e, c, 2] * d0 + mblk[e, c, 3] * d1
        if need:
            add_element_matrix(eband, mblk, kv, ab, e, Ke, kscale, mass_coeff)
    higher_order_beams_u(
        m,
        w,
        u,
        du,
        wa,
        wb,
        alpha,
        s,
        kscale,
        mass_coeff,
        dv,
        fint,
        inertia,
        fabs,
        stress,
        dstrain,
        need,
        inert,
    )


@njit(cache=True, error_model="numpy")
def add_lagrange_beams_u(
    m, w, u, du, wa, wb, alpha, s, kscale, mass_coeff, dv, fint, inertia, fabs, stress, dstrain, need, inert
):  # pragma: no cover
    """:func:`add_beams_u` for the higher-order group (called by it): the force of
    :func:`~reissner.elements.lagrange_numba.lagrange_kernel_u` added to fint (the sums of the absolute
    values of its terms, as :func:`force_terms` takes them, to fabs), M dv to inertia (if inert), the
    tangent and mass to the band storage (if need); the Gauss points' outputs in their rows of stress,
    dstrain. w.Kb[0] holds the element tangent."""
    hd, hm, hg, band_of, q0 = m.hdofs, m.hmass, m.hgauss, m.band_of, m.q0  # read once: kernel_args
    ab = w.ab
    Ke = w.Kb[0]
    kv = 2 * m.band[0]
    dw = abs(wa) + abs(wb)
    for e in range(hd.shape[0]):
        lagrange_kernel_u(hg, hd, e, q0, u, du, wa, wb, alpha, s, need, fint, Ke, stress, dstrain)
        n = hd[e, 12] + 1
        nd = 3 * n
        # the element's force terms: its stiffest Gauss point's (EA + GA), EI over the node spacing
        # (the Gauss points' data: gp[0] the weight·J, gp[4:7] EA, GA, EI)
        k = 0.0
        kr = 0.0
        for gpt in range(hd[e, 12]):
            gp = hg[e, gpt]
            k = max(k, gp[4] + gp[5])
            kr = max(kr, gp[6])
        ra = 0.0
        th = 0.0
        span = 0.0
        for a in range(n):
            ix, iy, it = hd[e, 3 * a], hd[e, 3 * a + 1], hd[e, 3 * a + 2]
            # the configuration's entries and the unknown's (rounded per entry: force_terms)
            ra = max(
                ra,
                abs(u[ix] + wa * du[ix]) + abs(u[iy] + wa * du[iy]) + dw * (abs(du[ix]) + abs(du[iy])),
            )
            th = max(th, abs(u[it] + wa * du[it]) + dw * abs(du[it]))
            span = max(span, abs(q0[ix] - q0[hd[e, 0]]) + abs(q0[iy] - q0[hd[e, 1]]))
        h = span / (n - 1)  # node spacing
        st = k * (2.0 * ra / h + th)
        sr = kr * th / h + 0.5 * span * st
        for a in range(n):
            fabs[hd[e, 3 * a]] += st
            fabs[hd[e, 3 * a + 1]] += st
            fabs[hd[e, 3 * a + 2]] += sr
        if inert:
            for a in range(nd):
                t = 0.0
                for b in range(nd):
                    t += hm[e, a, b] * dv[hd[e, b]]
                inertia[hd[e, a]] += t
        if need:
            for b in range(nd):
                col = band_of[hd[e, b]]
                if col < 0:
                    continue
                for a in range(nd):
                    row = band_of[hd[e, a]]
                    if row >= 0:
                        ab[col, kv + row - col] += kscale * Ke[a, b] + mass_coeff * hm[e, a, b]


@njit(cache=True, error_model="numpy", inline="always")
def add_element_matrix(eband, mblk, kv, ab, e, Ke, kscale, mass_coeff):  # pragma: no cover
    """``kscale · Ke[0] + mass_coeff · M_e`` of linear element e (6 × 6, band rows eband[e], −1 constrained)
    into the band storage ab (A[i, j] at ab[j, kv + i − j], kv = 2b), the mass from its nonzero 2 × 2 blocks
    mblk[e] (:func:`_element_tables`; the entries between different dof kinds are zero, and leaving their
    + 0.0 out changes no bit). Array arguments, not the model: the caller reads them once outside its
    element loop (solvers.kernel_args)."""
    for b in range(6):
        col = eband[e, b]
        if col < 0:
            continue
        cb, jb = b % 3, b // 3
        for a in range(6):
            row = eband[e, a]
            if row >= 0:
                v = kscale * Ke[0, a, b]
                if a % 3 == cb:
                    v += mass_coeff * mblk[e, cb, 2 * (a // 3) + jb]
                ab[col, kv + row - col] += v


@njit(cache=True, error_model="numpy", inline="always")
def mass_times(m, v, out):  # pragma: no cover
    """out = M v [nd] (consistent element masses and point masses)."""
    edofs, emass, pmass = m.edofs, m.emass, m.pmass
    for g in range(v.shape[0]):
        out[g] = pmass[g] * v[g]
    for e in range(edofs.shape[0]):
        for a in range(6):
            t = 0.0
            for b in range(6):
                t += emass[e, a, b] * v[edofs[e, b]]
            out[edofs[e, a]] += t
    higher_order_mass_times(m, v, out)


@njit(cache=True, error_model="numpy")
def internal_force_u(m, w, qn, qlo, u, out, fabs, stress):  # pragma: no cover
    """out = f_int(q) [nd] of the beams and springs at q = q0 + u, u [nd] the displacements
    (q0 + u = qn + qlo, qn [nd] rounded, qlo its compensation), fabs [nd] the sums of the absolute values
    of its terms; stress [n_rows, 3] the resultants."""
    for g in range(u.shape[0]):
        out[g] = 0.0
        fabs[g] = 0.0
    no = u.shape[0] < 0  # a runtime False
    add_beams_u(m, w, u, u, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, u, out, out, fabs, stress, w.el[4], no, no)
    add_springs_u(m, w.ab, qn, qlo, u, 0.0, 0.0, out, fabs, no)


@njit(cache=True, error_model="numpy", inline="always")
def add_springs_u(m, ab, qn, qlo, du, wd, tw, fint, fabs, need):  # pragma: no cover
    """The springs' force K u, u = (qn − reference) + qlo + wd du (qn [nd] rounded, qlo its compensation,
    du [nd] the step's increments), added to fint (its terms' absolute values to fabs), and tw · K to the
    band storage ab (if need)."""
    sdofs, sk, sref, band_of = m.sdofs, m.sk, m.sref, m.band_of
    kv = 2 * m.band[0]
    for k in range(sdofs.shape[0]):
        st = sk[k]
        g0, g1 = sdofs[k, 0], sdofs[k, 1]
        u0 = ((qn[g0] - sref[k, 0]) + qlo[g0]) + wd * du[g0]
        if g1 < 0:  # grounded: K = k [[1]]
            fint[g0] += st * u0
            fabs[g0] += abs(st) * (abs(u0) + abs(wd * du[g0]))  # the increment's rounding too
            if need:
                r0 = band_of[g0]
                if r0 >= 0:
                    ab[r0, kv] += tw * st
            continue
        u1 = ((qn[g1] - sref[k, 1]) + qlo[g1]) + wd * du[g1]
        fint[g0] += st * u0 + -st * u1  # K = k [[1, −1], [−1, 1]]
        fint[g1] += -st * u0 + st * u1
        t = abs(st) * (
            abs(u0) + abs(u1) + abs(wd * du[g0]) + abs(wd * du[g1])
        )  # the increments' rounding too
        fabs[g0] += t
        fabs[g1] += t
        if need:
            t = tw * st
            r0, r1 = band_of[g0], band_of[g1]
            if r0 >= 0:
                ab[r0, kv] += t
            if r1 >= 0:
                ab[r1, kv] += t
            if r0 >= 0 and r1 >= 0:
                ab[r1, kv + r0 - r1] -= t
                ab[r0, kv + r1 - r0] -= t


@njit(cache=True, error_model="numpy", inline="always")
def strain_dissipation_u(m, du, dstrain):  # pragma: no cover
    """Σ_e L_e (EA ΔΓ₁² + GA ΔΓ₂² + EI Δκ²) from the strain increments dstrain [n_rows, 3] (and its
    Gauss-point sum Σ_g w_g J_g (…) over the higher-order elements), plus the springs' Δuᵀ K Δu from the
    step's increments du [nd] (J per unit α)."""
    p = m.props
    d = 0.0
    for e in range(p.shape[0]):
        d += p[e, 0] * (
            p[e, 4] * dstrain[e, 0] ** 2 + p[e, 5] * dstrain[e, 1] ** 2 + p[e, 6] * dstrain[e, 2] ** 2
        )
    d += higher_order_dissipation(m, dstrain)
    for k in range(m.sdofs.shape[0]):
        g0, g1 = m.sdofs[k, 0], m.sdofs[k, 1]
        x = du[g0]
        if g1 >= 0:
            x -= du[g1]
        d += m.sk[k] * x * x
    return d


@njit(cache=True, error_model="numpy", inline="always")
def gather_free(m, x, q):  # pragma: no cover
    """q[free] = x in band order."""
    free, band_of = m.free, m.band_of
    for i in range(free.shape[0]):
        g = free[i]
        q[g] = x[band_of[g]]


@njit(cache=True, error_model="numpy", inline="always")
def residual_norms(m, full, rhs, a, ca, b, cb, c, cc, d, cd, absum, dx, energy, ctl):  # pragma: no cover
    """rhs[band] = full[free]; returns (max |full| over the free dofs (NaN if any is NaN), the force scale
    max(|ca a|, |cb b|, |cc c|, |cd d|) over the free dofs) for the terms a, b, c, d [nd] with factors ca,
    cb, cc, cd that make up the residual. absum [nd] holds the sums of the absolute values of the terms
    assembled into each entry: the residual's round-off floor ``ctl[4] = ROUND · max absum`` over the free
    dofs; if ``energy`` (a scheme with an energy identity whose step error is R·dx, dx [nd] the step's
    increments), ``ctl[8] = |Σ full dx|`` and its tolerance ``ctl[9] = ENERGY_ROUND · F · Σ |dx|`` (J) over
    the free dofs, else ``ctl[8] = 0``."""
    res = 0.0
    sc = 0.0
    amax = 0.0
    e = 0.0
    ea = 0.0
    free, band_of = m.free, m.band_of
    for i in range(free.shape[0]):
        g = free[i]
        r = full[g]
        rhs[band_of[g]] = r
        res = max(res, abs(r))
        if r != r:
            res = np.nan
        sc = max(sc, abs(ca * a[g]), abs(cb * b[g]), abs(cc * c[g]), abs(cd * d[g]))
        amax = max(amax, absum[g])
        if energy:
            e += r * dx[g]
            ea += abs(dx[g])
    ctl[4] = ROUND * amax
    ctl[8] = abs(e)
    ctl[9] = ENERGY_ROUND * sc * ea
    return res, sc


@njit(cache=True, error_model="numpy", inline="always")
def add_follower(m, ab, kv, rows, cols, qa, qb, wt, cayley, factor, tw, fac, load, need):  # pragma: no cover
    """The follower loads F_i = fac[i] R(θ_i) F0_i (N) (:meth:`Assembly.follower_force`) at the rotations
    θ = qa + wt (qb − qa) of their nodes (``cayley``: θ = qa + 2 wt arctan(qb/2), qb the Cayley parameters
    w = 2 tan(Δθ/2) of the energy–momentum scheme): ``factor · F`` added to load [nd]; if need,
    ``−tw · ∂F/∂θ · c`` (∂F/∂θ = J F; c = 1, or dΔθ/dw = 1/(1 + w²/4) with cayley) into the band storage
    ab (A[i, j] at ab[j, kv + i − j]) at the rows ``rows`` [nd] of the force dofs and the columns ``cols``
    [nd] of the rotation dof (−1: not an unknown). fac [nfol] the time-function factors."""
    fd, F0 = m.fdofs, m.fF0
    for i in range(fd.shape[0]):
        gx, gy, gt = fd[i, 0], fd[i, 1], fd[i, 2]
        if cayley:
            th = qa[gt] + 2.0 * wt * np.arctan(0.5 * qb[gt])
        else:
            th = qa[gt] + wt * (qb[gt] - qa[gt])
        co, si = np.cos(th), np.sin(th)
        fx, fy = fac[i] * F0[i, 0], fac[i] * F0[i, 1]
        Fx = co * fx - si * fy
        Fy = si * fx + co * fy
        load[gx] += factor * Fx
        load[gy] += factor * Fy
        if need and tw != 0.0:
            col = cols[gt]
            if col < 0:
                continue
            t = tw / (1.0 + 0.25 * qb[gt] * qb[gt]) if cayley else tw
            rx, ry = rows[gx], rows[gy]
            if rx >= 0:  # ∂F_x/∂θ = −F_y, ∂F_y/∂θ = F_x; the residual carries −F
                ab[col, kv + rx - col] += t * Fy
            if ry >= 0:
                ab[col, kv + ry - col] -= t * Fx


# ------------------------------------------------------------------------------ higher-order group
# The group's code is chosen by the type of m.hdofs at compile time (2-D: a group, 1-D empty: none), so that
# the kernels of a model without higher-order elements compile none of it (the group's functions cost ≈ 4 s
# of cold compile time); a model with them has a CompiledModel type, and chunk entries, of its own. The
# dispatching overloads are not inlined: inlined into the inlined scheme kernels they broke the compiled
# Newton's convergence test (numba 0.68: every residual norm read 0).


@njit(cache=True, error_model="numpy")
def lagrange_mass_times(m, v, out):  # pragma: no cover
    """out += M v [nd] of the higher-order group."""
    hd, hm = m.hdofs, m.hmass
    for e in range(hd.shape[0]):
        nd = 3 * (hd[e, 12] + 1)
        for a in range(nd):
            t = 0.0
            for b in range(nd):
                t += hm[e, a, b] * v[hd[e, b]]
            out[hd[e, a]] += t


@njit(cache=True, error_model="numpy")
def lagrange_dissipation(m, dstrain):  # pragma: no cover
    """Σ_e Σ_g w_g J_g (EA ΔΓ₁² + GA ΔΓ₂² + EI Δκ²) of the higher-order group from the strain increments
    dstrain [n_rows, 3] (J per unit α)."""
    hd, hg = m.hdofs, m.hgauss
    d = 0.0
    for e in range(hd.shape[0]):
        for g in range(hd[e, 12]):
            r = hd[e, 13 + g]
            gp = hg[e, g]
            d += gp[0] * (
                gp[4] * dstrain[r, 0] ** 2 + gp[5] * dstrain[r, 1] ** 2 + gp[6] * dstrain[r, 2] ** 2
            )
    return d


def _has_group(m) -> bool:
    """Whether the numba type of a CompiledModel has a higher-order group (m.hdofs 2-D)."""
    return field_type(m, "hdofs").ndim == 2


def higher_order_measures(m, q, qlo, v, res):
    """:func:`lagrange_measures`, or zeros on a model without higher-order elements (compiled code)."""
    raise NotImplementedError("compiled code only")


def higher_order_beams_u(
    m, w, u, du, wa, wb, alpha, s, ks, mc, dv, fint, inertia, fabs, stress, dstrain, need, inert
):
    """:func:`add_lagrange_beams_u`, or nothing on a model without higher-order elements (compiled code)."""
    raise NotImplementedError("compiled code only")


def higher_order_mass_times(m, v, out):
    """:func:`lagrange_mass_times`, or nothing on a model without higher-order elements (compiled code)."""
    raise NotImplementedError("compiled code only")


def higher_order_dissipation(m, dstrain):
    """:func:`lagrange_dissipation`, or 0 on a model without higher-order elements (compiled code)."""
    raise NotImplementedError("compiled code only")


@overload(higher_order_measures)
def _ol_measures(m, q, qlo, v, res):
    if _has_group(m):
        return lambda m, q, qlo, v, res: lagrange_measures(m, q, qlo, v, res)
    return lambda m, q, qlo, v, res: (0.0, 0.0, 0.0, 0.0, 0.0)


@overload(higher_order_beams_u)
def _ol_beams_u(m, w, u, du, wa, wb, alpha, s, ks, mc, dv, fint, inertia, fabs, stress, dstrain, need, inert):
    def beams(m, w, u, du, wa, wb, alpha, s, ks, mc, dv, fint, inertia, fabs, stress, dstrain, need, inert):
        add_lagrange_beams_u(
            m, w, u, du, wa, wb, alpha, s, ks, mc, dv, fint, inertia, fabs, stress, dstrain, need, inert
        )

    def none(m, w, u, du, wa, wb, alpha, s, ks, mc, dv, fint, inertia, fabs, stress, dstrain, need, inert):
        return None

    return beams if _has_group(m) else none


@overload(higher_order_mass_times)
def _ol_mass_times(m, v, out):
    if _has_group(m):
        return lambda m, v, out: lagrange_mass_times(m, v, out)
    return lambda m, v, out: None


@overload(higher_order_dissipation)
def _ol_dissipation(m, dstrain):
    if _has_group(m):
        return lambda m, dstrain: lagrange_dissipation(m, dstrain)
    return lambda m, dstrain: 0.0
