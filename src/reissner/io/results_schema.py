"""Names, dimensions, units and descriptions of the results file (``results.nc``), schema version 1.

Shared by the streaming writer (:mod:`reissner.io.netcdf`) and :func:`reissner.io.dataset.result_to_dataset`
so that a file written during a run and a dataset made from the returned :class:`~reissner.Result` agree.

Dynamic runs: dimensions ``time`` (unlimited), ``node``, ``element``, ``end`` (= 2), and, in a model with
supports or hinges, ``support`` and ``hinge`` (netCDF-3 has no empty fixed dimension: a model without
supports has no ``support`` dimension nor its variables, and likewise for hinges). Static runs use ``step``
instead of ``time`` with the coordinate ``load_factor``.

Supports: ``support_node`` [support] (attributes ``names``, ``dofs``: JSON lists), ``support_fx``,
``support_fy``, ``support_moment`` [time, support] the force (N) and moment (N m) each support exerts on the
structure, NaN on a dof the support leaves free (a pin has no moment) and at step 0. Hinges:
``hinge_node``, ``hinge_other`` [hinge] (attribute ``names``), ``hinge_fx``, ``hinge_fy`` [time, hinge] the
force (N) the pin exerts on the side of ``hinge_other`` (:mod:`reissner.assembly.hinges`), NaN at step 0; a
hinge transmits no moment, so there is no moment variable.
"""

from __future__ import annotations

from reissner.analysis.result import SCALAR_VARIABLES

__all__ = [
    "SCHEMA_NAME",
    "SCHEMA_VERSION",
    "NODE_VARIABLES",
    "ELEMENT_VARIABLES",
    "SCALARS",
    "SUPPORT_VARIABLES",
    "HINGE_VARIABLES",
    "force_tables",
    "LONG_NAMES",
    "UNIT_SYSTEMS",
    "QUANTITIES",
    "SPELLINGS",
    "check_unit_system",
    "quantity_units",
    "units",
    "unit_attrs",
]

SCHEMA_NAME = "reissner-results"
SCHEMA_VERSION = 1

#: (time, node) variables and the (q or v, column) they come from.
NODE_VARIABLES = {
    "x": ("q", 0),
    "y": ("q", 1),
    "theta": ("q", 2),
    "vx": ("v", 0),
    "vy": ("v", 1),
    "omega": ("v", 2),
}
#: (time, element) variables: columns of the resultants.
ELEMENT_VARIABLES = {"N": 0, "Q": 1, "M": 2}
#: (time) scalar series.
SCALARS = SCALAR_VARIABLES
#: (time, support) variables: columns of ``StepRecord.support_forces``.
SUPPORT_VARIABLES = {"support_fx": 0, "support_fy": 1, "support_moment": 2}
#: (time, hinge) variables: columns of ``StepRecord.hinge_forces``.
HINGE_VARIABLES = {"hinge_fx": 0, "hinge_fy": 1}

LONG_NAMES = {
    "time": "time",
    "step": "step number",
    "load_factor": "load factor lambda",
    "x": "current x position of the node",
    "y": "current y position of the node",
    "theta": "rotation of the cross-section from its reference orientation",
    "vx": "x velocity of the node",
    "vy": "y velocity of the node",
    "omega": "angular velocity of the cross-section",
    "N": "axial force (material, at the Gauss point)",
    "Q": "shear force (material, at the Gauss point)",
    "M": "bending moment (at the Gauss point)",
    "energy_kinetic": "kinetic energy T",
    "energy_strain": "strain energy V (elements and springs)",
    "energy_gravity": "gravity potential V_g (measured from the reference configuration)",
    "energy_total": "total energy E = T + V + V_g",
    "work_external": "cumulative work of the external loads W",
    "work_reactions": "cumulative work of the support and prescribed-motion reactions W_r",
    "dissipation": "cumulative algorithmic dissipation D",
    "dissipation_alpha": "cumulative dissipation of the alpha (strain) term",
    "dissipation_beta": "cumulative dissipation of the beta (velocity) term",
    "energy_balance_residual": "energy balance residual E - E0 - W - W_r + D",
    "momentum_x": "linear momentum, x",
    "momentum_y": "linear momentum, y",
    "angular_momentum": "angular momentum about the origin",
    "newton_iterations": "Newton iterations of the step",
    "support": "support index",
    "support_node": "node of the support",
    "support_fx": "x force of the support on the structure",
    "support_fy": "y force of the support on the structure",
    "support_moment": "moment of the support on the structure (clamps; NaN where theta is free)",
    "hinge": "hinge index",
    "hinge_node": "first node of the hinge",
    "hinge_other": "second node of the hinge (the side the force acts on)",
    "hinge_fx": "x force of the hinge pin on the side of hinge_other",
    "hinge_fy": "y force of the hinge pin on the side of hinge_other",
    "arc_length": "arc length (or controlled increment) of the path step",
    "path_displacement": "monitored dof of the path minus its reference value",
    "node": "node index",
    "element": "element index",
    "x0": "reference x position",
    "y0": "reference y position",
    "connectivity": "node indices of the element ends",
    "element_member": "index of the member the element belongs to",
}


#: The unit systems a model file can declare (``unit_system``, docs/model-format.md): the default SI; N, mm,
#: s, tonne (t): the consistent system of many structural models (stress in MPa, density in t/mm³);
#: "consistent": the model's own consistent units, not named, so the files give no ``units`` to its
#: dimensional variables (CF: no units rather than wrong ones), and ``unit_system = "consistent"``.
UNIT_SYSTEMS = ("SI", "N-mm-s-tonne", "consistent")

#: The quantity of each dimensional results variable.
QUANTITIES = {
    "time": "time",
    **{name: "length" for name in ("x", "y", "x0", "y0", "reference_xy", "mode_shape_xy")},
    "theta": "angle",
    "vx": "velocity",
    "vy": "velocity",
    "omega": "angular_velocity",
    **{name: "force" for name in ("N", "Q", "reaction_x", "reaction_y", "support_fx", "support_fy")},
    **{name: "force" for name in ("hinge_fx", "hinge_fy")},
    **{name: "moment" for name in ("M", "reaction_moment", "support_moment")},
    **{name: "energy" for name in SCALAR_VARIABLES if name.startswith(("energy", "work", "dissipation"))},
    "momentum_x": "momentum",
    "momentum_y": "momentum",
    "angular_momentum": "angular_momentum",
}

#: The UDUNITS spelling of each quantity in each unit system (none: the variable has no ``units``).
SPELLINGS = {
    "SI": {
        "time": "s",
        "length": "m",
        "angle": "rad",
        "velocity": "m/s",
        "angular_velocity": "rad/s",
        "force": "N",
        "moment": "N m",
        "energy": "J",
        "momentum": "kg m/s",
        "angular_momentum": "kg m^2/s",
        "mass": "kg",
        "rotary_inertia": "kg m^2",
        "acceleration": "m/s^2",
        "line_load": "N/m",
        "stiffness": "N/m",
        "rotational_stiffness": "N m/rad",
        "bending_stiffness": "N m^2",
        "mass_per_length": "kg/m",
        "rotary_inertia_per_length": "kg m",
    },
    "N-mm-s-tonne": {
        "time": "s",
        "length": "mm",
        "angle": "rad",
        "velocity": "mm/s",
        "angular_velocity": "rad/s",
        "force": "N",
        "moment": "N mm",
        "energy": "N mm",
        "momentum": "t mm/s",
        "angular_momentum": "t mm^2/s",
        "mass": "t",
        "rotary_inertia": "t mm^2",
        "acceleration": "mm/s^2",
        "line_load": "N/mm",
        "stiffness": "N/mm",
        "rotational_stiffness": "N mm/rad",
        "bending_stiffness": "N mm^2",
        "mass_per_length": "t/mm",
        "rotary_inertia_per_length": "t mm",
    },
    "consistent": {"angle": "rad"},
}

#: Dimensionless variables: units "1" in every system.
DIMENSIONLESS = (
    "step", "load_factor", "connectivity", "element_member", "node", "element", "support", "hinge",
    "support_node", "hinge_node", "hinge_other", "newton_iterations", "arc_length",
)  # fmt: skip


def check_unit_system(system: str) -> str:
    """``system`` if it is one of :data:`UNIT_SYSTEMS`; ValueError naming them otherwise."""
    if system not in UNIT_SYSTEMS:
        raise ValueError(f"unit system must be one of {', '.join(map(repr, UNIT_SYSTEMS))}, got {system!r}")
    return system


def quantity_units(quantity: str, system: str = "SI") -> str | None:
    """The spelling of ``quantity`` (a value of :data:`QUANTITIES`) in ``system``; None where the system
    names no unit (``"consistent"``)."""
    return SPELLINGS[check_unit_system(system)].get(quantity)


def units(name: str, system: str = "SI") -> str | None:
    """Units of a results variable in the unit system ``system`` (:data:`UNIT_SYSTEMS`): "1" for
    dimensionless, None for a dimensional variable of a system that names no units ("consistent": the
    variable gets no ``units`` attribute)."""
    check_unit_system(system)
    if name in DIMENSIONLESS or name not in QUANTITIES:
        return "1"
    return quantity_units(QUANTITIES[name], system)


def unit_attrs(name: str, system: str = "SI") -> dict[str, str]:
    """``{"units": ...}`` for variable ``name`` in ``system``, or ``{}`` where it has none."""
    u = units(name, system)
    return {} if u is None else {"units": u}


def force_tables(info: dict) -> tuple[list[dict], list[dict]]:
    """The supports and hinges of a run's ``info`` (``reissner.simulate``): lists of dicts (support: name,
    node, dofs; hinge: name, nodes)."""
    return list(info.get("supports") or []), list(info.get("hinges") or [])
