"""Gams–Planinc–Saje-type viscous dissipation on the energy-conserving scheme — a labelled RECONSTRUCTION.

Gams, Planinc & Saje (2007, Comput. Mech. 41:17–29) add a heuristic viscosity-type dissipation to an
energy-conserving scheme. Their formula was not available to us (docs/theory.md §5); what is implemented
here is a reconstruction with the same idea, not their published scheme: the EC scheme of docs/theory.md §3
plus a viscous stress proportional to the algorithmic strain rate,

    N_alg = C Γ_m + η C ΔΓ/Δt,    M_alg = EI κ_m + η EI Δκ/Δt,    η = c·Δt (s),

with the velocity update of EC unchanged (``Δq = Δt v_m``, no velocity modification). Since
``η ΔΓ/Δt = c ΔΓ``, the stress is exactly the α part of the energy-decaying scheme with α = c and β = 0
(:func:`~reissner.elements.linear.algorithmic_force` with ``alpha = c``): same operator, same tangent, and the
exact energy identity

    E_{n+1} − E_n = f_ext(t_{n+½})·Δq − D,
    D = Σ_e L_e η (ΔΓᵀ C ΔΓ + EI Δκ²)/Δt = c Σ_e L_e (ΔΓᵀ C ΔΓ + EI Δκ²).

D is reported as ``dissipation_alpha``, so the energy balance residual closes to solver tolerance. With β = 0
one root of the amplification matrix tends to −1 as Ω → ∞: ρ∞ = 1 for every c, i.e. this viscosity does
not remove the highest frequencies in the limit (energy-decaying with β > 0 does). First order for c > 0.
"""

from __future__ import annotations

from reissner.integrators.base import Parameter, check_parameter
from reissner.integrators.midpoint import EnergyDecaying, chunk_algorithmic

__all__ = ["GamsViscous"]


class GamsViscous(EnergyDecaying):
    """EC plus a viscous stress η C ΔΓ/Δt (and η EI Δκ/Δt) with η = c·Δt.

    A reconstruction of Gams, Planinc & Saje (2007), not their published formula (module docstring).
    Exactly :class:`EnergyDecaying` with α = c, β = 0 (it reuses its force, tangent, mid-point load and
    dissipation ``dissipation_alpha`` (J)); ``rho_inf`` is 1 for every c.

    Parameters
    ----------
    c : float, default 0.05
        Viscosity time constant per step (dimensionless), >= 0; c = 0 is the energy-conserving scheme.

    Raises
    ------
    ValueError
        If ``c`` is not a finite number >= 0.
    """

    name = "gams-viscous"
    kernel = chunk_algorithmic  # ED's kernel with α = c, β = 0
    load_fractions = (0.5,)
    PARAMETERS = (Parameter("c", 0.05, 0.0, doc="viscosity factor c: η = c Δt; ρ∞ = 1 for every c"),)
    RHO_INF = None

    def __init__(self, c: float = 0.05):
        c = check_parameter(GamsViscous.PARAMETERS[0], c)
        super().__init__(alpha=c, beta=0.0)
        self.c = c

    @classmethod
    def from_rho_inf(cls, rho_inf: float) -> GamsViscous:
        """Not available: ρ∞ = 1 for every c (the β = 0 root tends to −1 as Ω → ∞).

        Parameters
        ----------
        rho_inf : float
            The high-frequency spectral radius (dimensionless).

        Returns
        -------
        GamsViscous
            Never: it always raises.

        Raises
        ------
        ValueError
            Always: choose ``c``, or use the energy-decaying scheme.
        """
        raise ValueError("gams-viscous has rho_inf = 1 for every c; choose c, or use energy-decaying")

    def viscosity(self, dt: float) -> float:
        """The viscosity time constant η = c·Δt of a step.

        Parameters
        ----------
        dt : float
            The step (s).

        Returns
        -------
        float
            η (s).
        """
        return self.c * dt
