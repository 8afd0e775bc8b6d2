"""Cross-section properties of a planar Reissner beam."""

from __future__ import annotations

from dataclasses import dataclass

from reissner.model._validate import check_nonnegative, check_positive

__all__ = ["Section"]


@dataclass(frozen=True)
class Section:
    """Stiffness and inertia of a cross-section, per unit reference length.

    Consistent units other than SI are allowed. A weightless member (a rigid link modelled as stiff and
    massless) has ``rhoA = rhoI = 0``.

    Parameters
    ----------
    EA : float
        Axial stiffness (N), > 0.
    GA : float
        Shear stiffness including the shear correction factor (N), > 0.
    EI : float
        Bending stiffness (N m²), > 0.
    rhoA : float, default 0.0
        Mass per unit length (kg/m), >= 0.
    rhoI : float, default 0.0
        Rotary inertia per unit length (kg m), >= 0.

    Raises
    ------
    ValueError
        If a stiffness is not a finite number > 0, or an inertia not a finite number >= 0.

    See Also
    --------
    Section.from_material : The same from material constants and section geometry.

    Examples
    --------
    >>> from reissner import Section
    >>> Section(EA=1e4, GA=1e4, EI=1e2, rhoA=1.0, rhoI=10.0)
    Section(EA=10000.0, GA=10000.0, EI=100.0, rhoA=1.0, rhoI=10.0)
    >>> Section.from_material(E=210e9, G=81e9, A=1e-4, I=1e-9, rho=7850.0, shear_factor=5 / 6).EI
    210.0
    """

    EA: float
    GA: float
    EI: float
    rhoA: float = 0.0
    rhoI: float = 0.0

    def __post_init__(self):
        for name in ("EA", "GA", "EI"):
            check_positive(f"Section.{name}", getattr(self, name))
        for name in ("rhoA", "rhoI"):
            check_nonnegative(f"Section.{name}", getattr(self, name))
        for name in ("EA", "GA", "EI", "rhoA", "rhoI"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def from_material(
        cls, *, E: float, G: float, A: float, I: float, rho: float = 0.0, shear_factor: float = 1.0
    ) -> Section:
        """Build a section from material constants and section geometry.

        Parameters
        ----------
        E : float
            Young's modulus (Pa), > 0.
        G : float
            Shear modulus (Pa), > 0.
        A : float
            Cross-section area (m²), > 0.
        I : float
            Second moment of area (m⁴), > 0.
        rho : float, default 0.0
            Density (kg/m³), >= 0.
        shear_factor : float, default 1.0
            Shear correction factor (dimensionless; 5/6 for a rectangle), > 0.

        Returns
        -------
        Section
            ``EA = E·A``, ``GA = shear_factor·G·A``, ``EI = E·I``, ``rhoA = rho·A``, ``rhoI = rho·I``.

        Raises
        ------
        ValueError
            If ``E``, ``G``, ``A``, ``I`` or ``shear_factor`` is not > 0, or ``rho`` is negative.
        """
        for name, value in (("E", E), ("G", G), ("A", A), ("I", I), ("shear_factor", shear_factor)):
            check_positive(name, value)
        check_nonnegative("rho", rho)
        return cls(EA=E * A, GA=shear_factor * G * A, EI=E * I, rhoA=rho * A, rhoI=rho * I)
