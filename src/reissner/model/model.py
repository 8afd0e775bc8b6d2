"""The model: nodes, elements grouped in members, sections, supports, loads and initial conditions.

Conventions: every node carries three degrees of freedom ``(x, y, θ)`` — the current position (m) and the
rotation of the cross-section from its reference orientation (rad, counter-clockwise positive). Each element
end stores its own reference orientation ``θ₀`` so that members meeting at an angle share a node as a rigid
joint; a hinge joins two coincident nodes that share x and y but keep their own rotations. Global dofs are
numbered node by node (``node_dofs``), hinged nodes sharing their translational dofs. Loads are dead
(fixed direction) nodal forces (N) and moments (N m), distributed member loads (N/m) and gravity (m/s²),
each nodal or distributed load scaled by a time function. Prescribed motion sets a dof to its reference
value plus ``value · f(t)``. Linear springs tie a dof to the ground, or the same dof of two nodes together.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from reissner.model._validate import check_finite, check_int, check_positive
from reissner.model.section import Section
from reissner.model.timefunctions import Constant, TimeFunction

__all__ = [
    "Model",
    "Member",
    "HigherOrderGroup",
    "NodalLoad",
    "FollowerLoad",
    "DistributedLoad",
    "Prescribed",
    "Spring",
    "DOF_NAMES",
]

#: Names of the three nodal degrees of freedom, in storage order.
DOF_NAMES = ("x", "y", "theta")
_DOF_INDEX = {name: k for k, name in enumerate(DOF_NAMES)}


ORDERS = (1, 2, 3)


def _check_order(order) -> None:
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order not in ORDERS:
        raise ValueError(f"order must be 1, 2 or 3 (2-, 3- or 4-node Lagrange elements), got {order!r}")


@dataclass(frozen=True)
class HigherOrderGroup:
    """The finite elements of one Lagrange ``order`` p > 1: conn [ne, p+1] nodes along each element,
    theta0 [ne, p+1] reference orientations at them (rad), segments [ne, p] the model's 2-node ``elements``
    (segments) each spans, in order, and sections (one per element)."""

    order: int
    conn: np.ndarray
    theta0: np.ndarray
    segments: np.ndarray
    sections: list


@dataclass(frozen=True)
class Member:
    """A named run of consecutive elements; ``nodes`` and ``elements`` are global indices. For ``order``
    p > 1 each finite element spans p consecutive ``elements`` (2-node segments between its nodes, the
    units of output and plotting) and ``nodes`` include the p − 1 interior nodes of every element."""

    name: str
    nodes: tuple[int, ...]
    elements: tuple[int, ...]
    section: Section
    order: int = 1

    @property
    def start(self) -> int:
        return self.nodes[0]

    @property
    def end(self) -> int:
        return self.nodes[-1]


@dataclass(frozen=True)
class Prescribed:
    """dof "x", "y" or "theta" of ``node`` follows reference + ``value · time_function(t)`` (m or rad)."""

    node: int
    dof: str
    value: float
    time_function: TimeFunction


@dataclass(frozen=True)
class Spring:
    """Linear spring of ``stiffness`` (N/m on x or y, N m/rad on θ) on ``dof`` of ``node``: grounded
    (energy ½k·u², u the dof's change from the reference) when ``other`` is None, else between the same dof
    of ``node`` and ``other`` (energy ½k·(u_node − u_other)², e.g. a rotational spring across a hinge)."""

    node: int
    dof: str
    stiffness: float
    other: int | None = None


@dataclass(frozen=True)
class DistributedLoad:
    """Dead load per reference length (qx, qy) (N/m) on every element of ``member``, times
    ``time_function``."""

    member: str
    components: tuple[float, float]
    time_function: TimeFunction = field(default_factory=Constant)


@dataclass(frozen=True)
class FollowerLoad:
    """Nodal force that turns with the cross-section at ``node``: F(t) = f(t)·R(θ_node)·(fx, fy), so
    (fx, fy) (N) is its value in the reference orientation."""

    node: int
    components: tuple[float, float]
    time_function: TimeFunction = field(default_factory=Constant)


@dataclass(frozen=True)
class NodalLoad:
    """Dead nodal load ``(fx, fy, moment)`` scaled by ``time_function``."""

    node: int
    components: tuple[float, float, float]
    time_function: TimeFunction = field(default_factory=Constant)


def _time_function(time_function: TimeFunction | None) -> TimeFunction:
    """The given time function, or Constant(1) for None; ValueError for anything else."""
    if time_function is None:
        return Constant()
    if not isinstance(time_function, TimeFunction):
        raise ValueError(f"time_function must be a reissner TimeFunction, got {type(time_function).__name__}")
    return time_function


class Model:
    """A planar beam model built through the Python API.

    Nodes carry the dofs (x, y, θ): position (m) and section rotation (rad, counter-clockwise). Members,
    arcs and polylines of 2-node or higher-order elements are added with their :class:`Section`; supports,
    hinges, springs, point masses, loads (dead, follower, distributed, gravity), prescribed motion and
    initial velocities complete the model. The model is plain data: :func:`~reissner.simulate` and the
    static and modal analyses build their operators from it.

    Parameters
    ----------
    name : str, default "model"
        A name, kept in results and model files.

    Attributes
    ----------
    MAX_ELEMENTS : int
        At most this many elements (2 000 000): a resource guard against typos such as
        ``n_elements = 1e9``; raise it on the class if you mean it.
    members : list of Member
        The members in the order they were added.
    loads : list of NodalLoad
        The dead nodal loads.

    See Also
    --------
    reissner.load_model : A model (and its analysis) from a TOML model file.

    Examples
    --------
    The flying beam: a free beam of 10 elements pushed at one end by a force and a moment.

    >>> from reissner import Model, RectangularPulse, Section
    >>> sec = Section(EA=1e4, GA=1e4, EI=500.0, rhoA=1.0, rhoI=10.0)
    >>> m = Model("flying beam")
    >>> beam = m.add_member(start=(6, 0), end=(0, 8), n_elements=10, section=sec)
    >>> load = m.add_nodal_load(beam.start, fx=8, moment=-80, time_function=RectangularPulse(0, 2.5))
    >>> m.n_nodes, m.n_elements, m.n_dofs
    (11, 10, 33)
    """

    MAX_ELEMENTS = 2_000_000

    def __init__(self, name: str = "model"):
        self.name = str(name)
        self._xy: list[tuple[float, float]] = []
        self._conn: list[tuple[int, int]] = []
        self._theta0: list[tuple[float, float]] = []  # reference orientation at each element end (rad)
        self._sections: list[Section] = []
        self.members: list[Member] = []
        self._fixed: dict[int, set[int]] = {}
        self._support_names: dict[int, str] = {}  # node → name of its support in the results
        self.loads: list[NodalLoad] = []
        self._v0: dict[int, tuple[float, float, float]] = {}
        self._point_mass: dict[int, tuple[float, float]] = {}
        self._hinges: list[tuple[int, int]] = []
        self._hinge_names: dict[int, str] = {}  # hinge index → its name in the results
        self.prescribed: list[Prescribed] = []
        self.distributed_loads: list[DistributedLoad] = []
        self.follower_loads: list[FollowerLoad] = []
        self.springs: list[Spring] = []
        self.gravity: tuple[float, float] = (0.0, 0.0)
        self._ho: list[tuple[int, int, int]] = []  # (order p, first segment, count) of higher-order runs

    # ------------------------------------------------------------------ nodes and elements
    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self._xy)

    @property
    def n_elements(self) -> int:
        """Number of elements (2-node segments; an element of order p counts p)."""
        return len(self._conn)

    @property
    def node_dofs(self) -> np.ndarray:
        """[n_nodes, 3] global dof index of (x, y, θ) of each node; hinged nodes share x and y."""
        if not self._hinges:
            return 3 * np.arange(self.n_nodes, dtype=np.int64)[:, None] + np.arange(3)
        parent = list(range(self.n_nodes))

        def root(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for a, b in self._hinges:
            ra, rb = root(a), root(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
        table = np.empty((self.n_nodes, 3), dtype=np.int64)
        next_dof = 0
        translation: dict[int, tuple[int, int]] = {}
        for i in range(self.n_nodes):
            r = root(i)
            if r not in translation:
                translation[r] = (next_dof, next_dof + 1)
                next_dof += 2
            table[i, 0:2] = translation[r]
            table[i, 2] = next_dof
            next_dof += 1
        return table

    @property
    def n_dofs(self) -> int:
        """Number of global dofs: 3 per node, less the x and y that hinged nodes share."""
        return 3 * self.n_nodes - 2 * (self.n_nodes - len(np.unique(self.node_dofs[:, 0])))

    def add_node(self, x: float, y: float) -> int:
        """Add a node at a reference position.

        Parameters
        ----------
        x, y : float
            Reference position (m).

        Returns
        -------
        int
            The node's index.

        Raises
        ------
        ValueError
            If ``x`` or ``y`` is not a finite number.
        """
        check_finite("x", x)
        check_finite("y", y)
        self._xy.append((float(x), float(y)))
        return self.n_nodes - 1

    def _check_node(self, name: str, node) -> int:
        if isinstance(node, bool) or not isinstance(node, int | np.integer) or not 0 <= node < self.n_nodes:
            raise ValueError(
                f"{name} must be a node index in 0..{self.n_nodes - 1}, got {node!r} (unknown node)"
            )
        return int(node)

    def add_element(
        self,
        node1: int,
        node2: int,
        section: Section,
        theta0: tuple[float, float] | None = None,
    ) -> int:
        """Add a 2-node element between two existing nodes.

        Parameters
        ----------
        node1, node2 : int
            Node indices of its ends.
        section : Section
            Its cross-section.
        theta0 : tuple of (float, float), optional
            Reference section orientations at the two ends (rad); by default both are the chord angle (a
            straight element).

        Returns
        -------
        int
            The element's index.

        Raises
        ------
        ValueError
            If a node is not a node index of the model, ``section`` is not a Section, the element has zero
            length, or ``theta0`` is not finite.
        """
        n1 = self._check_node("node1", node1)
        n2 = self._check_node("node2", node2)
        if not isinstance(section, Section):
            raise ValueError(f"section must be a reissner.Section, got {type(section).__name__}")
        (x1, y1), (x2, y2) = self._xy[n1], self._xy[n2]
        length = float(np.hypot(x2 - x1, y2 - y1))
        if not length > 0.0:
            raise ValueError(
                f"element from node {n1} to node {n2} has zero length (both at ({x1}, {y1})); "
                "element length must be > 0"
            )
        if theta0 is None:
            chord = float(np.arctan2(y2 - y1, x2 - x1))
            theta0 = (chord, chord)
        check_finite("theta0", theta0)
        self._conn.append((n1, n2))
        self._theta0.append((float(theta0[0]), float(theta0[1])))
        self._sections.append(section)
        return self.n_elements - 1

    def _new_member_name(self, name: str | None) -> str:
        name = name if name is not None else f"member{len(self.members)}"
        if any(m.name == name for m in self.members):
            raise ValueError(f"member name {name!r} is already used")
        return name

    def add_member(
        self,
        start,
        end,
        n_elements: int,
        section: Section,
        name: str | None = None,
        start_node: int | None = None,
        end_node: int | None = None,
        order: int = 1,
    ) -> Member:
        """Add a straight member of equal elements.

        Parameters
        ----------
        start, end : tuple of (float, float)
            Positions (x, y) of its ends (m).
        n_elements : int
            Number of elements, >= 1.
        section : Section
            The cross-section of every element.
        name : str, optional
            The member's name (default "memberK"); unique in the model.
        start_node, end_node : int, optional
            Existing nodes to join rigidly at its ends; their positions must match ``start`` and ``end``.
        order : {1, 2, 3}, default 1
            Lagrange order of the elements (2, 3 or 4 equally spaced nodes each).

        Returns
        -------
        reissner.model.model.Member
            The member: its ``name``, global ``nodes`` and ``elements`` (``start`` and ``end`` are its end
            nodes).

        Raises
        ------
        ValueError
            If ``n_elements`` or ``order`` is not allowed, the model would exceed ``MAX_ELEMENTS``, ``start``
            or ``end`` is not a finite (x, y) pair, the name is taken, a joined node does not lie at its end,
            or ``section`` is not a Section.
        """
        check_int("n_elements", n_elements, minimum=1)
        _check_order(order)
        self._check_room(n_elements * order)
        p0 = np.asarray(start, dtype=float)
        p1 = np.asarray(end, dtype=float)
        if p0.shape != (2,) or p1.shape != (2,):
            raise ValueError(f"start and end must be (x, y) pairs, got {start!r} and {end!r}")
        check_finite("start", p0)
        check_finite("end", p1)
        points = p0 + np.linspace(0.0, 1.0, n_elements * order + 1)[:, None] * (p1 - p0)
        return self.add_polyline(
            points, section, name=name, start_node=start_node, end_node=end_node, order=order, interior=True
        )

    def add_arc(
        self,
        center,
        radius: float,
        angle_start: float,
        angle_end: float,
        n_elements: int,
        section: Section,
        name: str | None = None,
        start_node: int | None = None,
        end_node: int | None = None,
        order: int = 1,
    ) -> Member:
        """Add a circular-arc member (a curved reference configuration).

        The section orientation at each node is the arc's tangent there, so the reference curvature is
        (angle_end − angle_start)/arc length; interior nodes are equally spaced in angle.

        Parameters
        ----------
        center : tuple of (float, float)
            Centre of the circle (m).
        radius : float
            Radius (m), > 0.
        angle_start, angle_end : float
            Polar angles of the two ends (rad); different.
        n_elements : int
            Number of elements, >= 1.
        section : Section
            The cross-section of every element.
        name : str, optional
            The member's name (default "memberK"); unique in the model.
        start_node, end_node : int, optional
            Existing nodes to join rigidly at its ends; their positions must match.
        order : {1, 2, 3}, default 1
            Lagrange order of the elements.

        Returns
        -------
        reissner.model.model.Member
            The member.

        Raises
        ------
        ValueError
            If ``radius`` is not > 0, the angles are not finite or equal, or for the reasons of
            :meth:`add_member`.
        """
        check_int("n_elements", n_elements, minimum=1)
        _check_order(order)
        self._check_room(n_elements * order)
        check_positive("radius", radius)
        check_finite("angle_start", angle_start)
        check_finite("angle_end", angle_end)
        if angle_end == angle_start:
            raise ValueError("angle_end must differ from angle_start (a zero-length arc)")
        c = np.asarray(center, dtype=float)
        phi = np.linspace(angle_start, angle_end, n_elements * order + 1)
        points = c + radius * np.column_stack([np.cos(phi), np.sin(phi)])
        sense = np.sign(angle_end - angle_start)
        tangent = phi + sense * np.pi / 2
        return self.add_polyline(
            points,
            section,
            name=name,
            theta0=tangent,
            start_node=start_node,
            end_node=end_node,
            order=order,
            interior=True,
        )

    def add_polyline(
        self,
        points,
        section: Section,
        name: str | None = None,
        theta0=None,
        start_node: int | None = None,
        end_node: int | None = None,
        order: int = 1,
        interior: bool = False,
    ) -> Member:
        """Add a member through a list of points, one element per segment.

        Parameters
        ----------
        points : array_like, shape (k, 2)
            The points (m), k >= 2.
        section : Section
            The cross-section of every element.
        name : str, optional
            The member's name (default "memberK"); unique in the model.
        theta0 : array_like, shape (k,), optional
            Reference section orientation at each point (rad; interpolated linearly to interior nodes); by
            default each element is straight.
        start_node, end_node : int, optional
            Existing nodes to join rigidly at its ends; their positions must match.
        order : {1, 2, 3}, default 1
            Lagrange order of the elements; their p − 1 interior nodes are equally spaced on each segment.
        interior : bool, default False
            The points already include the interior nodes (k = n·order + 1).

        Returns
        -------
        reissner.model.model.Member
            The member.

        Raises
        ------
        ValueError
            If ``points`` or ``theta0`` has the wrong shape or is not finite, an element has zero length, or
            for the reasons of :meth:`add_member`.
        """
        _check_order(order)
        pts = np.asarray(points, dtype=float)
        self._check_room((pts.shape[0] - 1) * (1 if interior else order) if pts.ndim == 2 else 0)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f"points must be an array of shape (k >= 2, 2), got shape {pts.shape}")
        check_finite("points", pts)
        if theta0 is not None:
            theta0 = np.asarray(theta0, dtype=float)
            if theta0.shape != (pts.shape[0],):
                raise ValueError(f"theta0 must have shape ({pts.shape[0]},), got {theta0.shape}")
        if interior and (pts.shape[0] - 1) % order:
            raise ValueError(
                f"with interior=True, points must hold n·order + 1 points, got {pts.shape[0]} for order "
                f"{order}"
            )
        if order > 1 and not interior:
            t = np.arange(order) / order
            ends = np.diff(pts, axis=0)
            fine = (pts[:-1, None, :] + t[None, :, None] * ends[:, None, :]).reshape(-1, 2)
            fine_pts = np.vstack([fine, pts[-1:]])
            if theta0 is not None:
                th = theta0[:-1, None] + t[None, :] * np.diff(theta0)[:, None]
                theta0 = np.concatenate([th.ravel(), theta0[-1:]])
            pts = fine_pts
        name = self._new_member_name(name)
        if not isinstance(section, Section):
            raise ValueError(f"section must be a reissner.Section, got {type(section).__name__}")
        seg = np.diff(pts, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(lengths <= 0.0):
            k = int(np.flatnonzero(lengths <= 0.0)[0])
            raise ValueError(
                f"element {k} of member {name!r} has zero length (points {k} and {k + 1} are both at "
                f"({pts[k, 0]}, {pts[k, 1]})); element length must be > 0"
            )
        # Bulk construction (a million elements in well under a second): nodes, then elements.
        nodes = []
        for k, join in ((0, start_node), (len(pts) - 1, end_node)):
            if join is not None:
                join = self._check_node("start_node" if k == 0 else "end_node", join)
                p = pts[k]
                if not np.allclose(self._xy[join], p, rtol=0, atol=1e-12 * (1 + np.abs(p).max())):
                    raise ValueError(
                        f"node {join} at {self._xy[join]} does not lie at member point {tuple(p)}"
                    )
        first_new = self.n_nodes
        inner = pts[1:-1]
        idx = [start_node if start_node is not None else None]
        if start_node is None:
            self._xy.append((float(pts[0, 0]), float(pts[0, 1])))
            idx[0] = first_new
        base = self.n_nodes
        self._xy.extend(zip(inner[:, 0].tolist(), inner[:, 1].tolist(), strict=True))
        idx.extend(range(base, base + len(inner)))
        if end_node is not None:
            idx.append(int(end_node))
        else:
            self._xy.append((float(pts[-1, 0]), float(pts[-1, 1])))
            idx.append(self.n_nodes - 1)
        nodes = [int(i) for i in idx]
        if theta0 is None:
            chord = np.arctan2(seg[:, 1], seg[:, 0])
            th = np.column_stack([chord, chord])
        else:
            th = np.column_stack([theta0[:-1], theta0[1:]])
        e0 = self.n_elements
        self._conn.extend(zip(nodes[:-1], nodes[1:], strict=True))
        self._theta0.extend(map(tuple, th.tolist()))
        self._sections.extend([section] * len(seg))
        elements = list(range(e0, self.n_elements))
        if order > 1:
            self._ho.append((order, e0, len(seg) // order))
        member = Member(name=name, nodes=tuple(nodes), elements=tuple(elements), section=section, order=order)
        self.members.append(member)
        return member

    def _check_room(self, n_new: int) -> None:
        if self.n_elements + n_new > self.MAX_ELEMENTS:
            raise ValueError(
                f"n_elements = {n_new} would make {self.n_elements + n_new} elements, more than the limit "
                f"Model.MAX_ELEMENTS = {self.MAX_ELEMENTS}"
            )

    def member(self, name: str) -> Member:
        """The member of a given name.

        Parameters
        ----------
        name : str
            The member's name.

        Returns
        -------
        reissner.model.model.Member
            The member.

        Raises
        ------
        ValueError
            If there is no member of that name; the message lists the members.
        """
        for m in self.members:
            if m.name == name:
                return m
        raise ValueError(f"unknown member {name!r}; members are {[m.name for m in self.members]}")

    def add_hinge(self, node: int, other: int | None = None, name: str | None = None) -> int:
        """Add a hinge: a pin joint between two coincident nodes.

        ``other`` shares x and y with ``node`` and keeps its own rotation, so no moment passes between them.
        Connect one side's members to ``node`` and the other side's to the returned node.

        Parameters
        ----------
        node : int
            A node of one side.
        other : int, optional
            A node of the other side at the same place; None adds a new one.
        name : str, optional
            The hinge's name in the results (default "hinge K"), whose hinge force is the pin's force on the
            side of ``other``.

        Returns
        -------
        int
            The node ``other``.

        Raises
        ------
        ValueError
            If a node is not a node index of the model, the two are the same node or do not coincide.
        """
        node = self._check_node("node", node)
        if other is None:
            other = self.add_node(*self._xy[node])
        other = self._check_node("other", other)
        if other == node:
            raise ValueError(f"a hinge joins two different nodes, got node {node} twice")
        if not np.allclose(
            self._xy[node], self._xy[other], rtol=0, atol=1e-12 * (1 + np.abs(self._xy[node]).max())
        ):
            raise ValueError(
                f"hinged nodes must coincide: node {node} at {self._xy[node]}, "
                f"node {other} at {self._xy[other]}"
            )
        self._hinges.append((node, other))
        if name is not None:
            self._hinge_names[len(self._hinges) - 1] = str(name)
        return other

    def hinge_name(self, k: int) -> str:
        """The name of a hinge in the results.

        Parameters
        ----------
        k : int
            Index of the hinge, in the order of ``hinges``.

        Returns
        -------
        str
            The name given to :meth:`add_hinge` (a model file gives ``MEMBER.start`` or ``MEMBER.end`` of the
            hinged member end), else "hinge K".
        """
        return self._hinge_names.get(int(k), f"hinge {int(k)}")

    @property
    def hinges(self) -> list[tuple[int, int]]:
        """The hinges as ``(node, other)`` pairs, in the order they were added."""
        return list(self._hinges)

    # ------------------------------------------------------------------ supports, masses, loads, ICs
    def fix(
        self, node: int, dofs: str | tuple[str, ...] = ("x", "y", "theta"), name: str | None = None
    ) -> None:
        """Fix degrees of freedom of a node (a support).

        Parameters
        ----------
        node : int
            The node.
        dofs : str or tuple of str, default ("x", "y", "theta")
            Any of "x", "y", "theta"; all three make a clamp.
        name : str, optional
            The support's name in the results (default "node N").

        Raises
        ------
        ValueError
            If ``node`` is not a node index of the model or a dof is not a dof name.
        """
        node = self._check_node("node", node)
        if isinstance(dofs, str):
            dofs = (dofs,)
        for d in dofs:
            if d not in _DOF_INDEX:
                raise ValueError(f"dofs must be among {DOF_NAMES}, got {d!r}")
            self._fixed.setdefault(node, set()).add(_DOF_INDEX[d])
        if name is not None:
            self._support_names[node] = str(name)

    def pin(self, node: int, name: str | None = None) -> None:
        """Pin a node: fix its x and y; its rotation stays free.

        Parameters
        ----------
        node : int
            The node.
        name : str, optional
            The support's name in the results, as in :meth:`fix`.

        Raises
        ------
        ValueError
            If ``node`` is not a node index of the model.
        """
        self.fix(node, ("x", "y"), name=name)

    def support_name(self, node: int) -> str:
        """The name of the support at a node in the results.

        Parameters
        ----------
        node : int
            The node.

        Returns
        -------
        str
            The name given to :meth:`fix` or :meth:`pin` (a model file gives the node reference of
            ``[[supports]]``), else "node N".
        """
        return self._support_names.get(int(node), f"node {int(node)}")

    def add_point_mass(self, node: int, mass: float = 0.0, rotary_inertia: float = 0.0) -> None:
        """Add a lumped mass and rotary inertia at a node (to the diagonal of the mass matrix).

        Parameters
        ----------
        node : int
            The node.
        mass : float, default 0.0
            Mass (kg), >= 0.
        rotary_inertia : float, default 0.0
            Rotary inertia (kg m²), >= 0.

        Raises
        ------
        ValueError
            If ``node`` is not a node index of the model or a value is negative or not finite.
        """
        node = self._check_node("node", node)
        for name, value in (("mass", mass), ("rotary_inertia", rotary_inertia)):
            check_finite(name, value)
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value!r}")
        m0, j0 = self._point_mass.get(node, (0.0, 0.0))
        self._point_mass[node] = (m0 + float(mass), j0 + float(rotary_inertia))

    def add_spring(self, node: int, dof: str, stiffness: float, other: int | None = None) -> Spring:
        """Add a linear spring on a dof: to the ground, or to the same dof of another node.

        The spring is unstressed in the reference configuration; its energy is part of the strain energy V.
        A rotational spring across a hinge is ``add_spring(a, "theta", k, other=b)`` with
        ``b = add_hinge(a)``.

        Parameters
        ----------
        node : int
            The node.
        dof : {"x", "y", "theta"}
            The dof.
        stiffness : float
            Stiffness (N/m on x or y, N m/rad on θ), >= 0.
        other : int, optional
            The other node; None grounds the spring.

        Returns
        -------
        reissner.model.model.Spring
            The spring.

        Raises
        ------
        ValueError
            If a node is not a node index of the model, ``dof`` is not a dof name, ``stiffness`` is
            negative or not finite, or the spring would join a dof to itself (the same node, or hinged
            nodes on x or y).
        """
        node = self._check_node("node", node)
        if dof not in _DOF_INDEX:
            raise ValueError(f"dof must be one of {DOF_NAMES}, got {dof!r}")
        check_finite("stiffness", stiffness)
        if stiffness < 0:
            raise ValueError(f"stiffness must be >= 0, got {stiffness!r}")
        if other is not None:
            other = self._check_node("other", other)
            if other == node:
                raise ValueError(
                    f"a spring between two nodes needs two different nodes, got node {node} twice"
                )
        spring = Spring(node, dof, float(stiffness), other)
        self.springs.append(spring)
        if other is not None:
            try:
                self.spring_table()
            except ValueError:
                self.springs.pop()
                raise
        return spring

    def spring_table(self) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """The global dofs and stiffnesses of the springs.

        Returns
        -------
        grounded : tuple of numpy.ndarray
            ``(dofs, k)`` of the grounded springs: dofs of shape (n1, 1), stiffnesses of shape (n1,) (N/m or
            N m/rad).
        coupled : tuple of numpy.ndarray
            ``(dofs, k)`` of the springs between two dofs: shapes (n2, 2) and (n2,).

        Raises
        ------
        ValueError
            For a spring between two nodes that share the dof (hinged nodes share x and y).
        """
        nd = self.node_dofs
        g_dofs, g_k, c_dofs, c_k = [], [], [], []
        for s in self.springs:
            k = _DOF_INDEX[s.dof]
            if s.other is None:
                g_dofs.append([nd[s.node, k]])
                g_k.append(s.stiffness)
                continue
            a, b = nd[s.node, k], nd[s.other, k]
            if a == b:
                raise ValueError(
                    f"the spring on {s.dof!r} between nodes {s.node} and {s.other} joins a dof to itself "
                    "(hinged nodes share x and y); put it on 'theta' or between other nodes"
                )
            c_dofs.append([a, b])
            c_k.append(s.stiffness)
        as_int = lambda d, n: np.array(d, dtype=np.int64).reshape(-1, n)  # noqa: E731
        return (as_int(g_dofs, 1), np.array(g_k, dtype=float)), (
            as_int(c_dofs, 2),
            np.array(c_k, dtype=float),
        )

    def add_nodal_load(
        self,
        node: int,
        fx: float = 0.0,
        fy: float = 0.0,
        moment: float = 0.0,
        time_function: TimeFunction | None = None,
    ) -> NodalLoad:
        """Add a dead nodal load: a force and a moment of fixed direction, times a time function.

        Parameters
        ----------
        node : int
            The node.
        fx, fy : float, default 0.0
            Force components (N).
        moment : float, default 0.0
            Moment (N m), counter-clockwise positive.
        time_function : TimeFunction, optional
            The load factor f(t) (default ``Constant(1)``).

        Returns
        -------
        reissner.model.model.NodalLoad
            The load.

        Raises
        ------
        ValueError
            If ``node`` is not a node index of the model, a component is not finite, or ``time_function`` is
            not a TimeFunction.
        """
        node = self._check_node("node", node)
        for name, value in (("fx", fx), ("fy", fy), ("moment", moment)):
            check_finite(name, value)
        load = NodalLoad(node, (float(fx), float(fy), float(moment)), _time_function(time_function))
        self.loads.append(load)
        return load

    def add_follower_load(
        self,
        node: int,
        fx: float = 0.0,
        fy: float = 0.0,
        moment: float = 0.0,
        time_function: TimeFunction | None = None,
    ) -> FollowerLoad:
        """Add a follower force: a nodal force that turns with the cross-section of its node.

        F(t) = f(t)·R(θ_node)·(fx, fy). A follower moment is the same as a dead moment in the plane (a
        rotation does not change it) and is added as a dead nodal moment.

        Parameters
        ----------
        node : int
            The node.
        fx, fy : float, default 0.0
            Force components at θ = 0 (N).
        moment : float, default 0.0
            Moment (N m), added as a dead nodal moment.
        time_function : TimeFunction, optional
            The load factor f(t) (default ``Constant(1)``).

        Returns
        -------
        reissner.model.model.FollowerLoad
            The load.

        Raises
        ------
        ValueError
            If ``node`` is not a node index of the model, a component is not finite, or ``time_function`` is
            not a TimeFunction.
        """
        node = self._check_node("node", node)
        for name, value in (("fx", fx), ("fy", fy), ("moment", moment)):
            check_finite(name, value)
        tf = _time_function(time_function)
        if moment != 0.0:
            self.add_nodal_load(node, moment=moment, time_function=tf)
        load = FollowerLoad(node, (float(fx), float(fy)), tf)
        self.follower_loads.append(load)
        return load

    def add_distributed_load(
        self, member: str, qx: float = 0.0, qy: float = 0.0, time_function: TimeFunction | None = None
    ) -> DistributedLoad:
        """Add a dead distributed load on every element of a member.

        Consistent nodal forces: half of q·L_e to each end of a linear element.

        Parameters
        ----------
        member : str
            The member's name.
        qx, qy : float, default 0.0
            Load per reference length (N/m).
        time_function : TimeFunction, optional
            The load factor f(t) (default ``Constant(1)``).

        Returns
        -------
        reissner.model.model.DistributedLoad
            The load.

        Raises
        ------
        ValueError
            If there is no member of that name, a component is not finite, or ``time_function`` is not a
            TimeFunction.
        """
        self.member(member)
        for name, value in (("qx", qx), ("qy", qy)):
            check_finite(name, value)
        tf = _time_function(time_function)
        load = DistributedLoad(member, (float(qx), float(qy)), tf)
        self.distributed_loads.append(load)
        return load

    def set_gravity(self, gx: float = 0.0, gy: float = -9.81) -> None:
        """Set a uniform gravitational acceleration, acting on the members (ρA) and point masses.

        Its potential is part of the total energy (``energy_gravity``), not of the external work. Its datum
        is the reference configuration: V_g = −f_g·(q − q_ref) (J), with f_g the consistent nodal gravity
        forces and q_ref the reference positions (zero rotations), so V_g = 0 in the reference configuration
        and falls as the mass moves along g.

        Parameters
        ----------
        gx, gy : float
            Acceleration components (m/s²); default (0, −9.81).

        Raises
        ------
        ValueError
            If a component is not finite.
        """
        check_finite("gx", gx)
        check_finite("gy", gy)
        self.gravity = (float(gx), float(gy))

    def prescribe(self, node: int, dof: str, time_function: TimeFunction, value: float = 1.0) -> Prescribed:
        """Prescribe the motion of a dof: its reference value plus ``value · time_function(t)``.

        The reaction and the work it does are reported.

        Parameters
        ----------
        node : int
            The node.
        dof : {"x", "y", "theta"}
            The dof.
        time_function : TimeFunction
            The history f(t).
        value : float, default 1.0
            Amplitude (m or rad).

        Returns
        -------
        reissner.model.model.Prescribed
            The prescribed motion.

        Raises
        ------
        ValueError
            If ``node`` is not a node index of the model, ``dof`` is not a dof name, ``value`` is not finite,
            ``time_function`` is missing or not a TimeFunction, or the dof is already prescribed.
        """
        node = self._check_node("node", node)
        if dof not in _DOF_INDEX:
            raise ValueError(f"dof must be one of {DOF_NAMES}, got {dof!r}")
        check_finite("value", value)
        if time_function is None:
            raise ValueError("time_function is required for prescribed motion (the dof's history)")
        time_function = _time_function(time_function)
        if any(p.node == node and p.dof == dof for p in self.prescribed):
            raise ValueError(f"dof {dof!r} of node {node} is already prescribed")
        p = Prescribed(node, dof, float(value), time_function)
        self.prescribed.append(p)
        return p

    def set_initial_velocity(self, node: int, vx: float = 0.0, vy: float = 0.0, omega: float = 0.0) -> None:
        """Set the initial velocity of a node; the other nodes start at rest.

        Parameters
        ----------
        node : int
            The node.
        vx, vy : float, default 0.0
            Velocity (m/s).
        omega : float, default 0.0
            Angular velocity (rad/s).

        Raises
        ------
        ValueError
            If ``node`` is not a node index of the model or a value is not finite.
        """
        node = self._check_node("node", node)
        for name, value in (("vx", vx), ("vy", vy), ("omega", omega)):
            check_finite(name, value)
        self._v0[node] = (float(vx), float(vy), float(omega))

    @property
    def initial_velocities(self) -> dict[int, tuple[float, float, float]]:
        """Node → (vx, vy, ω) (m/s, rad/s) of the nodes given an initial velocity.

        The other nodes start at rest.
        """
        return dict(self._v0)

    def initial_velocity_conflicts(self) -> list[tuple[str, int, float, int, float]]:
        """Hinged nodes given different initial velocities on a dof they share (x or y).

        Hinged nodes may differ in ω (each keeps its own θ).

        Returns
        -------
        list of tuple
            One ``(dof, node_a, value_a, node_b, value_b)`` per pair (velocities in m/s), node_a the first
            node of the group given a velocity; empty when there is none.
        """
        if not self._hinges or not self._v0:
            return []
        nd = self.node_dofs
        conflicts = []
        for k in range(2):
            first: dict[int, tuple[int, float]] = {}
            for n in sorted(self._v0):
                value = self._v0[n][k]
                a, va = first.setdefault(int(nd[n, k]), (n, value))
                if a != n and value != va:
                    conflicts.append((DOF_NAMES[k], a, va, n, value))
        return conflicts

    # ------------------------------------------------------------------ array views
    @property
    def reference_positions(self) -> np.ndarray:
        """(n_nodes, 2) reference coordinates (m)."""
        return np.array(self._xy, dtype=float).reshape(-1, 2)

    @property
    def connectivity(self) -> np.ndarray:
        """(n_elements, 2) node indices of the 2-node segments.

        A segment is a linear element, or one of the p pieces between consecutive nodes of an element of
        order p (see ``higher_order_groups``).
        """
        return np.array(self._conn, dtype=np.int64).reshape(-1, 2)

    @property
    def element_theta0(self) -> np.ndarray:
        """(n_elements, 2) reference section orientation at each element end (rad)."""
        return np.array(self._theta0, dtype=float).reshape(-1, 2)

    @property
    def element_sections(self) -> list[Section]:
        return list(self._sections)

    @property
    def element_order(self) -> np.ndarray:
        """(n_elements,) Lagrange order of the finite element each segment belongs to."""
        order = np.ones(self.n_elements, dtype=np.int64)
        for p, e0, n in self._ho:
            order[e0 : e0 + p * n] = p
        return order

    @property
    def has_higher_order(self) -> bool:
        return bool(self._ho)

    def higher_order_groups(self) -> list[HigherOrderGroup]:
        """The elements of order p > 1, one group per order present.

        Returns
        -------
        list of reissner.model.model.HigherOrderGroup
            One group per order p > 1, elements in member order: node table (ne, p+1), reference
            orientations (ne, p+1) (rad), the segments (ne, p) each element spans and the sections.
        """
        groups = []
        conn, th0 = self.connectivity, self.element_theta0
        for p in ORDERS[1:]:
            runs = [(e0, n) for q, e0, n in self._ho if q == p]
            if not runs:
                continue
            segs = np.concatenate([e0 + np.arange(n * p) for e0, n in runs]).reshape(-1, p)
            nodes = np.concatenate([conn[segs, 0], conn[segs[:, -1:], 1]], axis=1)
            theta = np.concatenate([th0[segs, 0], th0[segs[:, -1:], 1]], axis=1)
            groups.append(HigherOrderGroup(p, nodes, theta, segs, [self._sections[e] for e in segs[:, 0]]))
        return groups

    @property
    def fixed_dofs(self) -> np.ndarray:
        """Sorted global indices of the fixed degrees of freedom."""
        nd = self.node_dofs
        return np.unique(np.array([nd[n, k] for n, ks in self._fixed.items() for k in ks], dtype=np.int64))

    @property
    def prescribed_dofs(self) -> np.ndarray:
        """Global dof index of each entry of ``prescribed`` (same order)."""
        nd = self.node_dofs
        return np.array([nd[p.node, _DOF_INDEX[p.dof]] for p in self.prescribed], dtype=np.int64)

    @property
    def point_masses(self) -> np.ndarray:
        """(n_dofs,) lumped diagonal mass: m (kg) on x and y, rotary inertia (kg m²) on θ.

        Indexed by global dof (``node_dofs``; not 3 per node once a hinge shares dofs). Per node:
        ``point_mass_table``.
        """
        diag = np.zeros(self.n_dofs)
        nd = self.node_dofs
        for n, (m, j) in self._point_mass.items():
            diag[nd[n, 0:2]] += m
            diag[nd[n, 2]] += j
        return diag

    @property
    def point_mass_table(self) -> np.ndarray:
        """[n_nodes, 2] lumped mass (kg) and rotary inertia (kg m²) at each node."""
        table = np.zeros((self.n_nodes, 2))
        for n, mj in self._point_mass.items():
            table[n] = mj
        return table

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The initial state: reference positions with zero rotation, and the initial velocities.

        Returns
        -------
        q0 : numpy.ndarray, shape (n_dofs,)
            Positions (m) and rotations (rad, zero) by global dof.
        v0 : numpy.ndarray, shape (n_dofs,)
            Velocities (m/s, rad/s) by global dof.
        """
        nd = self.node_dofs
        q0 = np.zeros(self.n_dofs)
        q0[nd[:, 0]] = self.reference_positions[:, 0]
        q0[nd[:, 1]] = self.reference_positions[:, 1]
        v0 = np.zeros(self.n_dofs)
        for n, v in self._v0.items():
            v0[nd[n]] = v
        return q0, v0

    def validate(self) -> None:
        """Check that the model can be analysed.

        Raises
        ------
        ValueError
            If the model has no elements, nodes that belong to no element, a dof both fixed and prescribed,
            a spring joining a dof to itself, or hinged nodes with conflicting initial velocities.
        """
        if self.n_elements == 0:
            raise ValueError(f"model {self.name!r} has no elements; add a member or an element")
        used = np.zeros(self.n_nodes, dtype=bool)
        used[self.connectivity.ravel()] = True
        if not used.all():
            free = np.flatnonzero(~used).tolist()
            raise ValueError(f"nodes {free} belong to no element; remove them or connect them")
        clash = set(self.prescribed_dofs.tolist()) & set(self.fixed_dofs.tolist())
        if clash:
            raise ValueError(f"dofs {sorted(clash)} are both fixed and prescribed; choose one")
        self.spring_table()  # a spring joining a dof to itself
        for dof, a, va, b, vb in self.initial_velocity_conflicts():
            raise ValueError(_velocity_conflict_message(dof, a, va, b, vb))

    def member_mass(self) -> float:
        """The translational mass of the members.

        Returns
        -------
        float
            Σ ρA·L over the segments (kg).
        """
        xy = self.reference_positions
        conn = self.connectivity
        lengths = np.hypot(*(xy[conn[:, 1]] - xy[conn[:, 0]]).T)
        rhoA = np.array([s.rhoA for s in self._sections])
        return float(lengths @ rhoA)

    def point_mass_total(self) -> float:
        """The sum of the lumped masses.

        Counted per node (not from the per-dof ``point_masses``, whose numbering is not 3 per node once
        hinged nodes share their x and y).

        Returns
        -------
        float
            The lumped mass (kg).
        """
        return float(self.point_mass_table[:, 0].sum())

    def total_mass(self) -> float:
        """The translational mass: members plus point masses.

        Returns
        -------
        float
            The mass (kg).
        """
        return self.member_mass() + self.point_mass_total()

    def summary(self) -> dict:
        """A plain-data summary of the model, as the command line prints it.

        Returns
        -------
        dict
            Name; numbers of nodes, elements, dofs and free dofs; member names; total, member and point
            masses (kg); supports (node → fixed dofs); numbers of hinges, loads, prescribed dofs, springs
            and initial velocities; gravity (m/s²).
        """
        return {
            "name": self.name,
            "nodes": self.n_nodes,
            "elements": self.n_elements,
            "dofs": self.n_dofs,
            "free_dofs": self.n_dofs - len(self.fixed_dofs),
            "members": [m.name for m in self.members],
            "total_mass": self.total_mass(),
            "member_mass": self.member_mass(),
            "point_mass": self.point_mass_total(),
            "point_mass_nodes": int(np.count_nonzero(self.point_mass_table.any(axis=1))),
            "supports": {n: [DOF_NAMES[k] for k in sorted(ks)] for n, ks in self._fixed.items()},
            "hinges": len(self._hinges),
            "loads": len(self.loads) + len(self.distributed_loads) + len(self.follower_loads),
            "prescribed": len(self.prescribed),
            "springs": len(self.springs),
            "gravity": self.gravity,
            "initial_velocities": len(self._v0),
        }


def _velocity_conflict_message(dof: str, a: int, va: float, b: int, vb: float) -> str:
    key = f"v{dof}"
    return (
        f"conflicting initial velocities at a hinge: nodes {a} and {b} share their {dof} dof but have "
        f"{key} = {va} (node {a}) and {key} = {vb} (node {b}); give hinged nodes the same vx and vy "
        "(omega may differ)"
    )
