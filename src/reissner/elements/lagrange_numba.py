"""The algorithmic force of :mod:`reissner.elements.higher_order`, compiled (numba): the Lagrange
elements of order p = 1, 2, 3 (p + 1 nodes, p reduced-integration Gauss points) with the conventions of
:func:`reissner.elements.linear_numba.element_kernel` (α the energy-decaying stress parameter, ``s`` the
tangent direction: 0 gives ∂f/∂q_b, 1 with qa = qb the static tangent).

The elements of every order share two tables, padded to order 3 (shapes in brackets, nh elements):

- ``gauss`` [nh, 3, 16] per Gauss point g < p: the weight w_g J_g (m), θ₀,g (rad), Γ₀,g (2), EA, GA (N),
  EI (N m²), an unused column, then N_a(ξ_g) (4 columns) and dN_a/ds = N_a′(ξ_g)/J_g (1/m, 4 columns);
- ``dofs`` [nh, 16] int64: the 3(p+1) global dofs (columns 0 … 3p+2, node by node), the order p (column
  12) and the row of each Gauss point in the stress and strain-increment outputs (columns 13 … 12+p).

``tests/test_higher_order_compiled.py`` checks the kernel against the numpy transcription
``tests/oracle/higher_order.py`` to 1e-12 and its tangent against central differences.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reissner.elements.higher_order import LagrangeElementData

__all__ = [
    "lagrange_tables",
    "lagrange_kernel",
    "lagrange_kernel_u",
    "algorithmic_force_ho_compiled",
    "MAX_DOFS",
]

# Columns of the Gauss-point table and of the integer table.
W_, TH0_, G0X_, G0Y_, EA_, GA_, EI_ = range(7)
N_, DNDS_ = 8, 12
ORDER_, ROW_ = 12, 13
#: Element dofs of the largest order (3): the padded width of the element matrices.
MAX_DOFS = 12


def lagrange_tables(data: LagrangeElementData, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(gauss [ne, 3, 16], dofs [ne, 16] int64) of one order's elements (module docstring); rows [ne, p]
    the output row of each Gauss point."""
    ne, p = data.n_elements, data.order
    n = p + 1
    gauss = np.zeros((ne, 3, 16))
    gauss[:, :p, W_] = data.weight
    gauss[:, :p, TH0_] = data.theta0
    gauss[:, :p, G0X_] = data.gamma0[..., 0]
    gauss[:, :p, G0Y_] = data.gamma0[..., 1]
    gauss[:, :p, EA_] = data.EA[:, None]
    gauss[:, :p, GA_] = data.GA[:, None]
    gauss[:, :p, EI_] = data.EI[:, None]
    gauss[:, :p, N_ : N_ + n] = data.N[None]
    gauss[:, :p, DNDS_ : DNDS_ + n] = data.dN[None] / data.jac[:, :, None]  # as the numpy element divides
    dofs = np.zeros((ne, 16), dtype=np.int64)
    dofs[:, : 3 * n] = data.dofs
    dofs[:, ORDER_] = p
    dofs[:, ROW_ : ROW_ + p] = np.asarray(rows, dtype=np.int64).reshape(ne, p)
    return gauss, dofs


@njit(cache=True, fastmath=False, inline="always")
def lagrange_kernel(gauss, dofs, e, qa, qb, alpha, s, tangent, f, K, stress, dstrain):  # pragma: no cover
    """Element ``e`` between the global configurations qa, qb [nd]: adds its algorithmic force to the
    global vector f [nd]; writes K[:3(p+1), :3(p+1)] (if tangent; K [12, 12] scratch), and at each Gauss
    point's row r: stress[r] (N_alg, Q_alg, M_alg) and dstrain[r] (ΔΓ₁, ΔΓ₂, Δκ). Scalar arithmetic, as
    the linear kernel. Definitions in :mod:`reissner.elements.higher_order`."""
    _lagrange(gauss, dofs, e, qa, qb, qa, False, 0.0, 1.0, alpha, s, tangent, f, K, stress, dstrain)


@njit(cache=True, fastmath=False, inline="always")
def lagrange_kernel_u(
    gauss, dofs, e, q0, ua, du, wa, wb, alpha, s, tangent, f, K, stress, dstrain
):  # pragma: no cover
    """:func:`lagrange_kernel` on displacements: the configurations q0 + u_a and q0 + u_a + Δ with
    u_a = ua + wa du, Δ = wb du [nd] (the reference, the displacements from it and the step's increments
    with their weights), the strains formed from the
    displacements as in :func:`~reissner.elements.linear_numba.element_kernel_u` (relative precision at
    any size, zero in the reference configuration)."""
    _lagrange(gauss, dofs, e, ua, du, q0, True, wa, wb, alpha, s, tangent, f, K, stress, dstrain)


@njit(cache=True, fastmath=False, inline="always")
def _lagrange(
    gauss, dofs, e, qa, qb, q0, comp, ca_, cb_, alpha, s, tangent, f, K, stress, dstrain
):  # pragma: no cover
    """:func:`lagrange_kernel` (comp False: configurations qa, qb) or :func:`lagrange_kernel_u` (comp
    True: displacements qa + ca_ qb and increments cb_ qb from the reference q0)."""
    p = dofs[e, ORDER_]
    n = p + 1
    wb = 0.5 + alpha
    wa = 0.5 - alpha
    wm = 0.5 * (1.0 + s)
    wd = 1.0 - s
    if tangent:
        for a in range(3 * n):
            for b in range(3 * n):
                K[a, b] = 0.0
    for g in range(p):
        gp = gauss[e, g]
        w = gp[W_]
        EA = gp[EA_]
        GA = gp[GA_]
        EI = gp[EI_]
        rax = 0.0
        ray = 0.0
        rbx = 0.0
        rby = 0.0
        dtha = 0.0
        dthb = 0.0
        ka = 0.0
        kb = 0.0
        for a in range(n):
            Na = gp[N_ + a]
            Da = gp[DNDS_ + a]
            ix, iy, it = dofs[e, 3 * a], dofs[e, 3 * a + 1], dofs[e, 3 * a + 2]
            if comp:
                xa, ya, ta = qa[ix] + ca_ * qb[ix], qa[iy] + ca_ * qb[iy], qa[it] + ca_ * qb[it]
                xb, yb, tb = cb_ * qb[ix], cb_ * qb[iy], cb_ * qb[it]
            else:
                xa, ya, ta, xb, yb, tb = qa[ix], qa[iy], qa[it], qb[ix], qb[iy], qb[it]
            rax += Da * xa
            ray += Da * ya
            rbx += Da * xb
            rby += Da * yb
            dtha += Na * ta
            dthb += Na * tb
            ka += Da * ta
            kb += Da * tb
        if comp:  # qa the displacements, qb the increments: strains as element_kernel_u forms them
            r0x = 0.0
            r0y = 0.0
            th_r = gp[TH0_]
            k0 = 0.0
            for a in range(n):
                Da = gp[DNDS_ + a]
                ix, iy, it = dofs[e, 3 * a], dofs[e, 3 * a + 1], dofs[e, 3 * a + 2]
                r0x += Da * q0[ix]
                r0y += Da * q0[iy]
                th_r += gp[N_ + a] * q0[it]
                k0 += Da * q0[it]
            uax, uay, ubx, uby = rax, ray, rax + rbx, ray + rby
            pa, dp = dtha, dthb
            pb = pa + dp
            kb = k0 + (ka + kb)
            ka = k0 + ka
            c0, s0 = np.cos(th_r), np.sin(th_r)
            spa, ha = np.sin(pa), np.sin(0.5 * pa)
            spb, hb = np.sin(pb), np.sin(0.5 * pb)
            cma, cmb = -2.0 * ha * ha, -2.0 * hb * hb  # cos φ − 1
            dca, dsa = c0 * cma - s0 * spa, s0 * cma + c0 * spa
            dcb, dsb = c0 * cmb - s0 * spb, s0 * cmb + c0 * spb
            ca, sa, cb, sb = c0 + dca, s0 + dsa, c0 + dcb, s0 + dsb
            ga0 = (dca * r0x + dsa * r0y) + (ca * uax + sa * uay)
            ga1 = (-dsa * r0x + dca * r0y) + (-sa * uax + ca * uay)
            gb0 = (dcb * r0x + dsb * r0y) + (cb * ubx + sb * uby)
            gb1 = (-dsb * r0x + dcb * r0y) + (-sb * ubx + cb * uby)
            rax, ray, rbx, rby = r0x + uax, r0y + uay, r0x + ubx, r0y + uby
            thm = th_r + 0.5 * (pa + pb)
            half = 0.5 * dp
        else:
            tha = gp[TH0_] + dtha
            thb = gp[TH0_] + dthb
            ca, sa = np.cos(tha), np.sin(tha)
            cb, sb = np.cos(thb), np.sin(thb)
            ga0 = (ca * rax + sa * ray) - gp[G0X_]
            ga1 = (-sa * rax + ca * ray) - gp[G0Y_]
            gb0 = (cb * rbx + sb * rby) - gp[G0X_]
            gb1 = (-sb * rbx + cb * rby) - gp[G0Y_]
            thm = 0.5 * (tha + thb)
            half = 0.5 * (thb - tha)
        RTa0 = ca * rax + sa * ray
        RTa1 = -sa * rax + ca * ray
        RTb0 = cb * rbx + sb * rby
        RTb1 = -sb * rbx + cb * rby
        N0 = EA * (wb * gb0 + wa * ga0)
        N1 = GA * (wb * gb1 + wa * ga1)
        M = EI * (wb * kb + wa * ka)
        rmx = 0.5 * (rax + rbx)
        rmy = 0.5 * (ray + rby)
        z1 = np.cos(half)
        if abs(half) < 1e-2:
            h2 = half * half
            z2 = 1.0 - h2 / 6.0 + h2 * h2 / 120.0
            dz2 = half * (-1.0 / 3.0 + h2 / 30.0 - h2 * h2 / 840.0)
        else:
            z2 = np.sin(half) / half
            dz2 = (half * np.cos(half) - np.sin(half)) / (half * half)
        cm, sm = np.cos(thm), np.sin(thm)
        F0 = cm * N0 - sm * N1  # R(θ_m) N
        F1 = sm * N0 + cm * N1
        Jr0 = -rmy
        Jr1 = rmx
        h = F0 * Jr0 + F1 * Jr1
        zh = z2 * h
        for a in range(n):
            Da = gp[DNDS_ + a]
            f[dofs[e, 3 * a]] += w * (z1 * Da * F0)
            f[dofs[e, 3 * a + 1]] += w * (z1 * Da * F1)
            f[dofs[e, 3 * a + 2]] += w * (-zh * gp[N_ + a] + M * Da)
        r = dofs[e, ROW_ + g]
        stress[r, 0] = N0
        stress[r, 1] = N1
        stress[r, 2] = M
        dstrain[r, 0] = gb0 - ga0
        dstrain[r, 1] = gb1 - ga1
        dstrain[r, 2] = kb - ka
        if not tangent:
            continue
        RmJN0 = -cm * N1 - sm * N0  # R_m J N
        RmJN1 = -sm * N1 + cm * N0
        dMw = w * EI * (wb + s * wa)
        dz1c = -0.5 * np.sin(half) * wd
        dz2c = 0.5 * dz2 * wd

        # Unit columns: ∂(Z₁ F) (2 entries) and ∂(Z₂ h) along ∂r′ = (1, 0), (0, 1) and ∂θ_g = 1, from
        # ∂Γ = Rᵀ ∂r′ − J Rᵀ r′ ∂θ_g at b (and a, for s ≠ 0). The columns of node b are linear in them:
        # dN_b/ds times the x and y columns, N_b times the θ column (plus the bending term, ∂κ = dN_b/ds).
        sw = s * wa
        dN0 = EA * (wb * cb + sw * ca)
        dN1 = -GA * (wb * sb + sw * sa)
        dF0 = cm * dN0 - sm * dN1
        dF1 = sm * dN0 + cm * dN1
        x0, x1, x2 = z1 * dF0, z1 * dF1, z2 * (Jr0 * dF0 + Jr1 * dF1 + wm * F1)
        dN0 = EA * (wb * sb + sw * sa)
        dN1 = GA * (wb * cb + sw * ca)
        dF0 = cm * dN0 - sm * dN1
        dF1 = sm * dN0 + cm * dN1
        y0, y1, y2 = z1 * dF0, z1 * dF1, z2 * (Jr0 * dF0 + Jr1 * dF1 - wm * F0)
        dN0 = EA * (wb * RTb1 + sw * RTa1)
        dN1 = -GA * (wb * RTb0 + sw * RTa0)
        dF0 = wm * RmJN0 + cm * dN0 - sm * dN1
        dF1 = wm * RmJN1 + sm * dN0 + cm * dN1
        t0 = F0 * dz1c + z1 * dF0
        t1 = F1 * dz1c + z1 * dF1
        t2 = h * dz2c + z2 * (Jr0 * dF0 + Jr1 * dF1)
        for b in range(n):
            Nb = gp[N_ + b]
            Db = gp[DNDS_ + b]
            for a in range(n):
                wDa = w * gp[DNDS_ + a]
                wNa = w * gp[N_ + a]
                K[3 * a, 3 * b] += wDa * x0 * Db
                K[3 * a, 3 * b + 1] += wDa * y0 * Db
                K[3 * a, 3 * b + 2] += wDa * t0 * Nb
                K[3 * a + 1, 3 * b] += wDa * x1 * Db
                K[3 * a + 1, 3 * b + 1] += wDa * y1 * Db
                K[3 * a + 1, 3 * b + 2] += wDa * t1 * Nb
                K[3 * a + 2, 3 * b] -= wNa * x2 * Db
                K[3 * a + 2, 3 * b + 1] -= wNa * y2 * Db
                K[3 * a + 2, 3 * b + 2] += -wNa * t2 * Nb + gp[DNDS_ + a] * dMw * Db


@njit(cache=True, fastmath=False)
def _force_kernel(gauss, dofs, qa, qb, alpha, s, tangent, f, Kout, Ks, stress, dstrain):  # pragma: no cover
    nd = Kout.shape[1]
    for e in range(dofs.shape[0]):
        lagrange_kernel(gauss, dofs, e, qa, qb, alpha, s, tangent, f, Ks, stress, dstrain)
        if tangent:
            for a in range(nd):
                for b in range(nd):
                    Kout[e, a, b] = Ks[a, b]


def algorithmic_force_ho_compiled(
    data: LagrangeElementData, qa: np.ndarray, qb: np.ndarray, alpha: float = 0.0, s: float = 0.0,
    tangent: bool = True,
):  # fmt: skip
    """The algorithmic force of all elements of one order on element configurations
    qa, qb [ne, 3(p+1)]; returns an :class:`~reissner.elements.linear.AlgorithmicForce` (force [ne, nd],
    tangent [ne, nd, nd] or None, stress and dstrain [ne, p, 3])."""
    from reissner.elements.linear import AlgorithmicForce

    ne, nd = data.dofs.shape
    p = data.order
    local = LagrangeElementData(**{**data.__dict__, "dofs": np.arange(ne * nd).reshape(ne, nd)})
    gauss, dofs = lagrange_tables(local, np.arange(ne * p).reshape(ne, p))
    f = np.zeros(ne * nd)
    Kout = np.zeros((ne if tangent else 1, nd, nd))
    stress = np.zeros((ne * p, 3))
    dstrain = np.zeros((ne * p, 3))
    xa = np.ascontiguousarray(qa, dtype=float).ravel()
    xb = np.ascontiguousarray(qb, dtype=float).ravel()
    Ks = np.zeros((MAX_DOFS, MAX_DOFS))
    _force_kernel(gauss, dofs, xa, xb, float(alpha), float(s), bool(tangent), f, Kout, Ks, stress, dstrain)
    return AlgorithmicForce(
        f.reshape(ne, nd), Kout if tangent else None, stress.reshape(ne, p, 3), dstrain.reshape(ne, p, 3)
    )
