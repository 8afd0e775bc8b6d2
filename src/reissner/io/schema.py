"""The TOML model-file schema, as pydantic models (validation only; building the model is in
:mod:`reissner.io.modelfile`).

Every table forbids unknown keys; every number is strict (a TOML string such as ``"1e4"`` or a boolean is
not a number) and finite. Error locations are the key paths of the file, e.g. ``members[2].section.EA``.
Discriminated unions carry tags that start with ``<``; :func:`reissner.io.modelfile.format_error` removes
them from the key path.
"""

from __future__ import annotations

import dataclasses
import difflib
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, create_model, model_validator
from pydantic_core import PydanticCustomError

from reissner.integrators import parameter_names
from reissner.model.timefunctions import TIME_FUNCTIONS

__all__ = ["ModelSpec", "SCHEMA_VERSION", "NAME_PATTERN", "MAX_STEPS", "MAX_ELEMENTS", "MAX_TABLE_ENTRIES"]

#: Version of the model-file format (the optional top-level key ``format_version``).
SCHEMA_VERSION = 1

#: Upper bounds of counts and sizes, what no run can hold (what this machine can hold is estimated by
#: :func:`reissner.io.modelfile.estimate_run`): steps and stored steps are counted by the results file's
#: 32-bit ``step`` variable; a million elements take about 5 GB before the first step.
MAX_STEPS = 2**31 - 1
MAX_ELEMENTS = 1_000_000
#: Entries of one array of numbers (a table time function's ``times`` and ``values``).
MAX_TABLE_ENTRIES = 1_000_000

#: Names of sections, members, named nodes and time functions: letters, digits, ``_`` and ``-``.
NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_\-]*$"


def suggest(word: str, choices) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``choices``, or ``""``."""
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


class Strict(BaseModel):
    """Base table: strict types, finite numbers, unknown keys rejected with a did-you-mean."""

    model_config = ConfigDict(strict=True, allow_inf_nan=False, frozen=True, extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _unknown_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            allowed = list(cls.model_fields)
            for key in data:
                if key not in cls.model_fields:
                    raise PydanticCustomError(
                        "unknown_key",
                        "unknown key {key!r}{hint}; allowed keys here: {allowed}",
                        {"key": key, "hint": suggest(key, allowed), "allowed": ", ".join(allowed)},
                    )
        return data


Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Count = Annotated[int, Field(ge=1, le=MAX_STEPS)]
Elements = Annotated[int, Field(ge=1, le=MAX_ELEMENTS)]
Name = Annotated[str, Field(pattern=NAME_PATTERN)]
Point = Annotated[list[float], Field(min_length=2, max_length=2)]


def _type_tag(value: Any) -> str | None:
    if isinstance(value, str):
        return "<ref>"
    if isinstance(value, list):
        return "<point>"
    if isinstance(value, int) and not isinstance(value, bool):
        return "<index>"
    return None


#: A position [x, y] (m) or a reference to an existing node (``"beam.end"``, a named node, an index).
PointOrRef = Annotated[
    Annotated[Point, Tag("<point>")] | Annotated[str, Tag("<ref>")] | Annotated[int, Tag("<index>")],
    Discriminator(
        _type_tag,
        custom_error_type="point_or_ref",
        custom_error_message='must be a point [x, y] or a node reference such as "beam.end"',
    ),
]


def _ref_tag(value: Any) -> str | None:
    if isinstance(value, str):
        return "<ref>"
    if isinstance(value, int) and not isinstance(value, bool):
        return "<index>"
    return None


#: A node reference: a named node, ``MEMBER.start``, ``MEMBER.end``, ``MEMBER.node[K]`` or a node index.
NodeRef = Annotated[
    Annotated[str, Tag("<ref>")] | Annotated[int, Tag("<index>")],
    Discriminator(
        _ref_tag,
        custom_error_type="node_ref",
        custom_error_message='must be a node reference such as "beam.end" or a node index',
    ),
]

#: An element reference: ``MEMBER.element[K]`` or an element index.
ElementRef = Annotated[
    Annotated[str, Tag("<ref>")] | Annotated[int, Tag("<index>")],
    Discriminator(
        _ref_tag,
        custom_error_type="element_ref",
        custom_error_message='must be an element reference such as "beam.element[0]" or an element index',
    ),
]


# ---------------------------------------------------------------------------------------------- sections
class StiffnessSection(Strict):
    """Section by its resultant stiffnesses and inertias per unit length."""

    EA: Positive
    GA: Positive
    EI: Positive
    rhoA: NonNegative = 0.0
    rhoI: NonNegative = 0.0


class MaterialSection(Strict):
    """Section from material constants and geometry."""

    E: Positive
    G: Positive
    A: Positive
    I: Positive  # noqa: E741
    rho: NonNegative = 0.0
    shear_factor: Positive = 1.0


_MATERIAL_KEYS = {"E", "G", "A", "I", "rho", "shear_factor"}


def _section_tag(value: Any) -> str | None:
    if isinstance(value, dict):
        return "<material>" if _MATERIAL_KEYS & set(value) else "<stiffness>"
    return None


SectionSpec = Annotated[
    Annotated[StiffnessSection, Tag("<stiffness>")] | Annotated[MaterialSection, Tag("<material>")],
    Discriminator(_section_tag, custom_error_type="section_table", custom_error_message="must be a table"),
]


def _section_or_name_tag(value: Any) -> str | None:
    if isinstance(value, str):
        return "<name>"
    return _section_tag(value)


SectionRef = Annotated[
    Annotated[str, Tag("<name>")]
    | Annotated[StiffnessSection, Tag("<stiffness>")]
    | Annotated[MaterialSection, Tag("<material>")],
    Discriminator(
        _section_or_name_tag,
        custom_error_type="section_ref",
        custom_error_message="must be the name of a section or an inline section table",
    ),
]


# ---------------------------------------------------------------------------------------- time functions
def _time_function_model(kind: str, cls: type) -> type[Strict]:
    fields: dict[str, Any] = {"kind": (Literal[kind], ...)}
    for f in dataclasses.fields(cls):
        if isinstance(f.default, tuple):
            fields[f.name] = (
                Annotated[list[float], Field(min_length=1, max_length=MAX_TABLE_ENTRIES)],
                list(f.default),
            )
        else:
            fields[f.name] = (float, f.default)
    return create_model(f"TimeFunction_{kind}", __base__=Strict, **fields)


#: One pydantic table per time-function kind, generated from :data:`reissner.model.TIME_FUNCTIONS`.
TIME_FUNCTION_MODELS: dict[str, type[Strict]] = {
    k: _time_function_model(k, c) for k, c in TIME_FUNCTIONS.items()
}


def _kind_tag(value: Any) -> str | None:
    if (
        isinstance(value, dict)
        and isinstance(value.get("kind"), str)
        and value["kind"] in TIME_FUNCTION_MODELS
    ):
        return value["kind"]
    return None


def _union(*types):
    out = types[0]
    for t in types[1:]:
        out = out | t
    return out


TimeFunctionSpec = Annotated[
    _union(*(Annotated[m, Tag(k)] for k, m in TIME_FUNCTION_MODELS.items())),
    Discriminator(
        _kind_tag,
        custom_error_type="time_function_kind",
        custom_error_message="must be a time function table with a known kind",
    ),
]


def _tf_ref_tag(value: Any) -> str | None:
    if isinstance(value, str):
        return "<name>"
    if isinstance(value, dict):
        return "<table>"
    return None


TimeFunctionRef = Annotated[
    Annotated[str, Tag("<name>")] | Annotated[TimeFunctionSpec, Tag("<table>")],
    Discriminator(
        _tf_ref_tag,
        custom_error_type="time_function_ref",
        custom_error_message="must be the name of a time function or an inline table {{ kind = ... }}",
    ),
]


# ---------------------------------------------------------------------------------------------- members
class StraightMember(Strict):
    """A straight member from ``start`` to ``end`` cut into ``n_elements`` equal elements of Lagrange
    ``order`` 1, 2 or 3 (2, 3 or 4 nodes; same key on every member kind)."""

    kind: Literal["straight"] = "straight"
    name: Name | None = None
    start: PointOrRef
    end: PointOrRef
    n_elements: Elements
    section: SectionRef
    order: Literal[1, 2, 3] = 1
    start_hinge: bool = False
    end_hinge: bool = False


class PolylineMember(Strict):
    """A member through ``points``, one element per segment."""

    kind: Literal["polyline"]
    name: Name | None = None
    points: Annotated[list[PointOrRef], Field(min_length=2, max_length=MAX_ELEMENTS + 1)]
    section: SectionRef
    order: Literal[1, 2, 3] = 1
    start_hinge: bool = False
    end_hinge: bool = False


class ArcMember(Strict):
    """A circular arc around ``center``; angles are polar angles measured from +x."""

    kind: Literal["arc"]
    name: Name | None = None
    center: Point
    radius: Positive
    angle_start: float
    angle_end: float
    angle_unit: Literal["rad", "deg"] = "rad"
    n_elements: Elements
    section: SectionRef
    order: Literal[1, 2, 3] = 1
    start_node: NodeRef | None = None
    end_node: NodeRef | None = None
    start_hinge: bool = False
    end_hinge: bool = False


MEMBER_KINDS = ("straight", "polyline", "arc")


def _member_tag(value: Any) -> str | None:
    if isinstance(value, dict):
        kind = value.get("kind", "straight")
        if isinstance(kind, str) and kind in MEMBER_KINDS:
            return f"<{kind}>"
    return None


MemberSpec = Annotated[
    Annotated[StraightMember, Tag("<straight>")]
    | Annotated[PolylineMember, Tag("<polyline>")]
    | Annotated[ArcMember, Tag("<arc>")],
    Discriminator(
        _member_tag, custom_error_type="member_kind", custom_error_message="must be a member table"
    ),
]


# ------------------------------------------------------------------------------- supports, loads, masses
Dof = Literal["x", "y", "theta"]


class Support(Strict):
    """Fixed degrees of freedom of one node: ``kind = "clamp"`` (x, y, θ), ``"pin"`` (x, y) or ``dofs``;
    ``name`` names it in the results (default: the node reference as written)."""

    node: NodeRef
    kind: Literal["clamp", "pin"] | None = None
    dofs: Annotated[list[Dof], Field(min_length=1)] | None = None
    name: Annotated[str, Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _one_of(self):
        if (self.kind is None) == (self.dofs is None):
            raise PydanticCustomError(
                "support_kind",
                'give exactly one of kind = "clamp" | "pin" or dofs = ["x", "y", "theta"]',
            )
        return self


class PointMass(Strict):
    """Lumped mass (kg) and rotary inertia (kg m²) at a node."""

    node: NodeRef
    mass: NonNegative = 0.0
    rotary_inertia: NonNegative = 0.0


class Spring(Strict):
    """Linear spring on one dof: to the ground, or to the same dof of node ``other`` (a rotational spring
    across a hinge). stiffness in N/m (x, y) or N m/rad (theta)."""

    node: NodeRef
    dof: Dof
    stiffness: NonNegative
    other: NodeRef | None = None


class Load(Strict):
    """Dead nodal force (N) and moment (N m) times a time function (default constant 1)."""

    node: NodeRef
    fx: float = 0.0
    fy: float = 0.0
    moment: float = 0.0
    time_function: TimeFunctionRef | None = None


class FollowerLoad(Strict):
    """Nodal force (N) that turns with the node's cross-section — (fx, fy) is its value at θ = 0 — and a
    moment (N m, the same as a dead moment in the plane), times a time function."""

    node: NodeRef
    fx: float = 0.0
    fy: float = 0.0
    moment: float = 0.0
    time_function: TimeFunctionRef | None = None


class DistributedLoad(Strict):
    """Dead load per reference length (qx, qy) (N/m) on every element of a member."""

    member: Name
    qx: float = 0.0
    qy: float = 0.0
    time_function: TimeFunctionRef | None = None


class PrescribedMotion(Strict):
    """A dof follows its reference value plus ``value · time_function(t)`` (m or rad)."""

    node: NodeRef
    dof: Dof
    time_function: TimeFunctionRef
    value: float = 1.0


class InitialVelocity(Strict):
    """Initial velocity (m/s) and angular velocity (rad/s) of a node, or of every node (``node = "all"``)."""

    node: NodeRef
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0


# --------------------------------------------------------------------------------------------- analysis
#: Integrator parameters of ``[analysis]``: the names the registry's schemes declare
#: (:func:`reissner.integrators.parameter_names`); which integrator takes which, and their ranges, are
#: checked by :func:`reissner.integrators.make_integrator` from the same declarations.
INTEGRATOR_PARAMETERS = parameter_names()
NewtonValue = Annotated[
    Annotated[float, Tag("<float>")] | Annotated[int, Tag("<int>")] | Annotated[bool, Tag("<bool>")],
    Discriminator(
        lambda v: "<bool>" if isinstance(v, bool) else "<int>" if isinstance(v, int) else "<float>"
    ),
]


#: Keys of ``kind = "static-arclength"`` (path following past limit points, :func:`reissner.solve_arclength`).
ARCLENGTH_KEYS = (
    "arc_length",
    "lam_end",
    "max_steps",
    "monitor",
    "monitor_dof",
    "max_displacement",
    "psi",
    "desired_iterations",
)

#: Keys of ``kind = "static-displacement"`` (displacement control at a node,
#: :func:`reissner.solve_displacement_control`), all required there.
DISPLACEMENT_KEYS = ("control", "control_dof", "target")

#: The optional keys of ``[analysis]`` each kind takes (all take ``kind`` and ``[analysis.newton]``; the
#: static kinds ignore ``save_every``, which has a default), each kind's name in messages, the keys it needs.
KIND_KEYS = {
    "dynamic": ("integrator", *INTEGRATOR_PARAMETERS, "dt", "t_end", "save_every", "max_cutbacks"),
    "static": ("n_steps", "max_cutbacks", "load_time"),
    "static-arclength": (*ARCLENGTH_KEYS, "max_cutbacks", "load_time"),
    "static-displacement": (*DISPLACEMENT_KEYS, "n_steps", "max_cutbacks", "load_time"),
}
KIND_NAMES = {
    "dynamic": "a dynamic analysis",
    "static": "a static analysis",
    "static-arclength": "a path-following analysis",
    "static-displacement": "a displacement-control analysis",
}
KIND_NEEDS = {"dynamic": ("dt", "t_end"), "static-displacement": DISPLACEMENT_KEYS}


def _either(words: list[str]) -> str:
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"


class _AnalysisHead(Strict):
    kind: Literal["dynamic", "static", "static-arclength", "static-displacement"] = "dynamic"
    integrator: str | None = None


#: ``kind``, ``integrator`` and one optional number per name of :data:`INTEGRATOR_PARAMETERS`.
_AnalysisScheme = create_model(
    "_AnalysisScheme",
    __base__=_AnalysisHead,
    **{name: (float | None, None) for name in INTEGRATOR_PARAMETERS},
)


class Analysis(_AnalysisScheme):
    """What to compute: a dynamic run (integrator, its parameters, dt, t_end), a static load stepping
    (n_steps), a static path by arc length (static-arclength) or by displacement control at a node
    (static-displacement)."""

    dt: Positive | None = None
    t_end: Positive | None = None
    save_every: Count = 1
    max_cutbacks: Annotated[int, Field(ge=0, le=30)] | None = None
    n_steps: Count | None = None
    load_time: float | None = None
    arc_length: Positive | None = None
    lam_end: float | None = None
    max_steps: Count | None = None
    monitor: NodeRef | None = None
    monitor_dof: Dof | None = None
    max_displacement: Positive | None = None
    psi: Annotated[float, Field(ge=0)] | None = None
    desired_iterations: Count | None = None
    control: NodeRef | None = None
    control_dof: Dof | None = None
    target: float | None = None
    newton: dict[str, NewtonValue] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _consistent(self):
        allowed = KIND_KEYS[self.kind]
        for key in type(self).model_fields:
            value = getattr(self, key)
            if key in ("kind", "newton", "save_every", *allowed) or value is None:
                continue
            kinds = [k for k, keys in KIND_KEYS.items() if key in keys]
            raise PydanticCustomError(
                "kind_only",
                "{key} is only used by {users} (kind = {kinds})",
                {
                    "key": key,
                    "value": value,
                    "users": _either([KIND_NAMES[k] for k in kinds]),
                    "kinds": _either([f'"{k}"' for k in kinds]),
                    "kind": self.kind,
                    "hint": suggest(key, allowed),
                    "allowed": ", ".join((*allowed, "newton")),
                },
            )
        for key in KIND_NEEDS.get(self.kind, ()):
            if getattr(self, key) is None:
                raise PydanticCustomError(
                    "kind_needs",
                    '{key} is required for {name} (kind = "{kind}")',
                    {"key": key, "name": KIND_NAMES[self.kind], "kind": self.kind},
                )
        if (self.monitor is None) != (self.monitor_dof is None) or (
            self.max_displacement is not None and self.monitor is None
        ):
            raise PydanticCustomError(
                "monitor_pair", "monitor and monitor_dof go together (and max_displacement needs them)", {}
            )
        if self.kind == "dynamic" and self.dt > self.t_end:
            raise PydanticCustomError(
                "dt_range", "dt = {dt} must be <= t_end = {t_end}", {"dt": self.dt, "t_end": self.t_end}
            )
        if self.target == 0.0:
            raise PydanticCustomError(
                "nonzero", "{key} must be nonzero (the displacement to reach, m or rad)", {"key": "target"}
            )
        return self


class Output(Strict):
    """What the plots show: node and element histories, deformed-shape snapshots."""

    nodes: list[NodeRef] | None = None
    elements: list[ElementRef] | None = None
    snapshots: Annotated[int, Field(ge=1, le=200)] = 9
    snapshot_times: Annotated[list[float], Field(min_length=1)] | None = None
    sync_every: Count = 200


class ModelSpec(Strict):
    """The whole model file."""

    format_version: Literal[1] = SCHEMA_VERSION
    name: str | None = None
    description: str = ""
    units: str = ""
    unit_system: Literal["SI", "N-mm-s-tonne", "consistent"] = "SI"
    sections: dict[Name, SectionSpec] = Field(default_factory=dict)
    time_functions: dict[Name, TimeFunctionSpec] = Field(default_factory=dict)
    nodes: dict[Name, Point] = Field(default_factory=dict)
    members: Annotated[list[MemberSpec], Field(min_length=1)]
    supports: list[Support] = Field(default_factory=list)
    masses: list[PointMass] = Field(default_factory=list)
    springs: list[Spring] = Field(default_factory=list)
    gravity: Point | None = None
    loads: list[Load] = Field(default_factory=list)
    follower_loads: list[FollowerLoad] = Field(default_factory=list)
    distributed_loads: list[DistributedLoad] = Field(default_factory=list)
    prescribed: list[PrescribedMotion] = Field(default_factory=list)
    initial_velocities: list[InitialVelocity] = Field(default_factory=list)
    analysis: Analysis
    output: Output = Field(default_factory=Output)
