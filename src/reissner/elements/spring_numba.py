"""Compiled (numba) spring forces of the energy–momentum (EM) and second-order energy-decaying (ED2)
schemes, on the arrays of the compiled model (:mod:`reissner.assembly.compiled`: sdofs [ns, 2] with column
1 −1 for a grounded spring, sk [ns], sref [ns, 2]). Same mathematics as
:func:`reissner.elements.spring.em_spring_force` and :func:`reissner.elements.spring.ed2_spring_force`
(derivations there); ``tests/test_springs_em_ed2.py`` checks the compiled steps against the vectorised
ones."""

from __future__ import annotations

import numpy as np
from numba import njit

from reissner.elements.energy_momentum_numba import _divided_rotation

__all__ = ["add_springs_em", "add_springs_ed2", "ed2_spring_dissipation"]


@njit(cache=True, error_model="numpy", inline="always")
def add_springs_em(m, ab, qn, x, fint, need):  # pragma: no cover
    """EM: the springs' force conjugate to the unknowns x [nd] (Δq on translations, w = 2 tan(Δθ/2) on
    rotations) from q_n [nd] added to fint, ``f = k ū g[w] p`` (g = 1 on translations), and if need its
    tangent ∂f/∂x into the band storage ab (free dofs; A[i, j] at ab[j, 2b + i − j])."""
    sdofs, sk, sref, band_of = m.sdofs, m.sk, m.sref, m.band_of
    kv = 2 * m.band[0]
    for s in range(sdofs.shape[0]):
        k = sk[s]
        ga, gb = sdofs[s, 0], sdofs[s, 1]
        two = gb >= 0
        rot = m.is_rot[ga] != 0
        wa = x[ga]
        wb = x[gb] if two else 0.0
        un = qn[ga] - sref[s, 0]
        if two:
            un -= qn[gb] - sref[s, 1]
        if rot:
            dta = 2.0 * np.arctan(0.5 * wa)
            dtb = 2.0 * np.arctan(0.5 * wb) if two else 0.0
            _, g, dgb, dga = _divided_rotation(wb, wa)  # g = (Δθ_a − Δθ_b)/(w_a − w_b)
            ea = 1.0 / (1.0 + 0.25 * wa * wa)
            eb = 1.0 / (1.0 + 0.25 * wb * wb)
        else:
            dta, dtb, g, dga, dgb, ea, eb = wa, wb, 1.0, 0.0, 0.0, 1.0, 1.0
        ubar = un + 0.5 * (dta - dtb)
        f = k * ubar * g
        fint[ga] += f
        if two:
            fint[gb] -= f
        if not need:
            continue
        ka = k * (0.5 * ea * g + ubar * dga)  # ∂f/∂x_a (row a; row b has the opposite sign)
        kb = k * (-0.5 * eb * g + ubar * dgb)  # ∂f/∂x_b
        ra = band_of[ga]
        rb = band_of[gb] if two else -1
        if ra >= 0:
            ab[ra, kv] += ka
            if rb >= 0:
                ab[rb, kv + ra - rb] += kb  # A[a, b]
                ab[ra, kv + rb - ra] -= ka  # A[b, a]
        if rb >= 0:
            ab[rb, kv] -= kb


@njit(cache=True, error_model="numpy", inline="always")
def add_springs_ed2(m, ab, rows, kv, qn, qa, qb, alpha, fa, fb, need):  # pragma: no cover
    """ED2: the springs' stage forces f_a = k[½(u_n + u_a) − α δu] p, f_b = k[½(u_a + u_b) + α δu] p
    (δu = u_b − 2u_a + u_n) added to fa, fb [nd], and if need their tangent blocks (½ + 2α, −α; ½ − 2α,
    ½ + α) k p pᵀ into the band storage ab of the stage system (rows [2, nd] the x-row of each free dof's
    q_a and q_b, kv = 2b)."""
    sdofs, sk, sref = m.sdofs, m.sk, m.sref
    c_aa, c_ab, c_ba, c_bb = 0.5 + 2.0 * alpha, -alpha, 0.5 - 2.0 * alpha, 0.5 + alpha
    for s in range(sdofs.shape[0]):
        k = sk[s]
        g0, g1 = sdofs[s, 0], sdofs[s, 1]
        two = g1 >= 0
        un = qn[g0] - sref[s, 0]
        ua = qa[g0] - sref[s, 0]
        ub = qb[g0] - sref[s, 0]
        if two:
            un -= qn[g1] - sref[s, 1]
            ua -= qa[g1] - sref[s, 1]
            ub -= qb[g1] - sref[s, 1]
        du = (ub - 2.0 * ua) + un
        f_a = k * (0.5 * (un + ua) - alpha * du)
        f_b = k * (0.5 * (ua + ub) + alpha * du)
        fa[g0] += f_a
        fb[g0] += f_b
        if two:
            fa[g1] -= f_a
            fb[g1] -= f_b
        if not need:
            continue
        for i in range(2 if two else 1):
            gi = g0 if i == 0 else g1
            pi = 1.0 if i == 0 else -1.0
            for j in range(2 if two else 1):
                gj = g0 if j == 0 else g1
                t = k * (pi * (1.0 if j == 0 else -1.0))
                for sr in range(2):
                    row = rows[sr, gi]
                    if row < 0:
                        continue
                    for sc in range(2):
                        col = rows[sc, gj]
                        if col < 0:
                            continue
                        if sr == 0:
                            cm = c_aa if sc == 0 else c_ab
                        else:
                            cm = c_ba if sc == 0 else c_bb
                        ab[col, kv + row - col] += cm * t


@njit(cache=True, error_model="numpy", inline="always")
def ed2_spring_dissipation(m, qn, qa, qb):  # pragma: no cover
    """Σ_s k δu² (J, without the factor α), δu = u_b − 2u_a + u_n: the springs' share of ED2's D_α."""
    sdofs, sref = m.sdofs, m.sref
    d = 0.0
    for s in range(sdofs.shape[0]):
        g0, g1 = sdofs[s, 0], sdofs[s, 1]
        un = qn[g0] - sref[s, 0]
        ua = qa[g0] - sref[s, 0]
        ub = qb[g0] - sref[s, 0]
        if g1 >= 0:
            un -= qn[g1] - sref[s, 1]
            ua -= qa[g1] - sref[s, 1]
            ub -= qb[g1] - sref[s, 1]
        du = (ub - 2.0 * ua) + un
        d += m.sk[s] * du * du
    return d
