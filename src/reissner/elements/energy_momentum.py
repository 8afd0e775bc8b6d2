"""Energy–momentum (EM) element of docs/theory.md §3b: exact discrete gradient of the linear element's
strain energy under Cayley nodal rotation updates.

Element unknowns ``x_e = (Δr₁, w₁, Δr₂, w₂)`` [ne, 6] with ``w_i = 2 tan(Δθ_i/2)``, element configurations
``q_e`` [ne, 6] at step n (dof order ``x1, y1, θ1, x2, y2, θ2``); all arrays have the element axis first.

The element's strains are written through rotation invariants. With nodal directors
``t_i = (cos ψ_i, sin ψ_i)``, ``d = r₂ − r₁``, ``φ = ψ₂ − ψ₁``, ``s = 1/(2 cos(φ/2))``,
``N_a = d·(t₁ + t₂)`` and ``N_b = d·J(t₁ + t₂)``: ``s N_a = d·t(ψ̄)`` and ``s N_b = d·J t(ψ̄)`` (because
``t₁ + t₂ = 2 cos(φ/2) t(ψ̄)``).
The directors are offset per element and step so that both start the step at the Gauss-point orientation,
``ψ_iⁿ = θ_gⁿ = θ₀,e + (θ₁ⁿ + θ₂ⁿ)/2``, and turn by the nodal increments, ``ψ_iⁿ⁺¹ = θ_gⁿ + Δθ_i``. Then
``ψ̄ = θ_g`` at both states and

    Γ₁ = s N_a / L − Γ₀,₁ ,   Γ₂ = s N_b / L − Γ₀,₂ ,   κ = (θ₂ − θ₁)/L

are exactly the element's strains, for curved references and rigid corners too (only θ_g and θ₂ − θ₁ enter).
The choice ψ_i = θ_i is the same construction with a fixed offset; the per-step offset moves the
invariants' only singularity from a kink ``|θ₂ − θ₁| = π`` in one element (reached by a soft beam rolled
up by a large moment) to a relative rotation *increment* ``|Δθ₂ − Δθ₁| = π`` within one step
(docs/theory.md §3b).

The rows ``Da, Db, Dφ`` (docs/theory.md §3b) satisfy ``Da·x_e = Δa``, ``Db·x_e = Δb``, ``Dφ·x_e = Δφ``
exactly, so ``f_e·x_e = V_{n+1} − V_n``, and they annihilate translations and the mid-point rigid rotation
``(0, 1, J d_m, 1)``, so linear and angular momentum are exact.

This module holds the element's output type :class:`EMForce` and the Cayley-parameter helpers (also used by
the springs' EM force); the force and its analytic tangent ``∂f_e/∂x_e`` have one implementation, compiled:
:func:`reissner.elements.energy_momentum_numba.em_element_kernel` and its all-elements wrapper
:func:`~reissner.elements.energy_momentum_numba.em_force_compiled_full`. The tests check it against a numpy
transcription, ``tests/oracle/energy_momentum.py`` (which also takes complex input, for complex-step checks
of the tangent).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EMForce", "cayley_angle"]

_SMALL = 1e-2  # below this |argument| the series of atan(u)/u is used


def cayley_angle(w: np.ndarray) -> np.ndarray:
    """Rotation increment Δθ = 2 arctan(w/2) (rad) of Cayley parameters w (same shape)."""
    return 2.0 * np.arctan(0.5 * w)


def _atanc(u):
    """arctan(u)/u and its derivative (series below |u| < 1e-2; complex-step safe)."""
    small = np.abs(np.real(u)) < _SMALL
    us = np.where(small, 1.0, u)
    u2 = u * u
    val = np.where(small, 1.0 - u2 / 3.0 + u2 * u2 / 5.0 - u2**3 / 7.0, np.arctan(us) / us)
    der = np.where(
        small,
        u * (-2.0 / 3.0 + 4.0 * u2 / 5.0 - 6.0 * u2 * u2 / 7.0),
        (us / (1.0 + us * us) - np.arctan(us)) / (us * us),
    )
    return val, der


def _divided_rotation(w1, w2, dth1, dth2):
    """g = (Δθ₂ − Δθ₁)/(w₂ − w₁) [ne] and its derivatives ∂g/∂w₁, ∂g/∂w₂, without cancellation.

    ``g = atanc(u)/c`` with ``c = 1 + w₁w₂/4``, ``u = (w₂ − w₁)/(2c)`` while c > ½; otherwise
    (|w₂ − w₁| > 2√2, no cancellation) the plain quotient."""
    c = 1.0 + 0.25 * w1 * w2
    near = np.real(c) > 0.5
    cs = np.where(near, c, 1.0)
    u = (w2 - w1) / (2.0 * cs)
    at, dat = _atanc(u)
    g_near = at / cs
    dg1_near = -dat * (1.0 + 0.25 * w2 * w2) / (2.0 * cs**3) - at * w2 / (4.0 * cs * cs)
    dg2_near = dat * (1.0 + 0.25 * w1 * w1) / (2.0 * cs**3) - at * w1 / (4.0 * cs * cs)
    dw = np.where(near, 1.0, w2 - w1)
    g_far = (dth2 - dth1) / dw
    e1 = 1.0 / (1.0 + 0.25 * w1 * w1)
    e2 = 1.0 / (1.0 + 0.25 * w2 * w2)
    g = np.where(near, g_near, g_far)
    dg1 = np.where(near, dg1_near, (g_far - e1) / dw)
    dg2 = np.where(near, dg2_near, (e2 - g_far) / dw)
    return g, dg1, dg2


@dataclass(frozen=True)
class EMForce:
    """Output of the EM force of a group of elements (:mod:`reissner.elements.energy_momentum_numba`).

    force [ne, 6] (N, N m; the moment rows are conjugate to w); tangent [ne, 6, 6] ∂force/∂x_e or None;
    stress [ne, 3] the algorithmic resultants (N̄, Q̄, M̄) = (EA Γ̄₁, GA Γ̄₂, EI κ̄) (N, N, N m);
    dstrain [ne, 3] the strain increments (ΔΓ₁, ΔΓ₂, Δκ); phi_new [ne] the relative rotation increment
    Δθ₂ − Δθ₁ of the step (rad), the argument of the invariants' only singularity (±π).
    """

    force: np.ndarray
    tangent: np.ndarray | None
    stress: np.ndarray
    dstrain: np.ndarray
    phi_new: np.ndarray
