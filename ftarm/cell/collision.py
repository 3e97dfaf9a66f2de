r"""The arm's collision model: its collision geometry, its cell, the pairs tested, distances.

Built with Pinocchio's collision layer (coal) from the URDF's ``<collision>`` elements
(``pin.buildGeomFromUrdfString``) and reduced with the arm (``pin.buildReducedModel``), so every
locked joint's links ride on the link they are locked to. The cell's obstacles
(:mod:`ftarm.cell.obstacles`) are added as objects fixed to the base.

Pairs. A pair is tested when its distance can change with the arm joints: self pairs of
objects on different moving bodies, minus the pairs the SRDF disables (``pin.removeCollisionPairs``)
or, without an SRDF, minus adjacent links and pairs in contact at every one of
:data:`~ftarm.description.srdf.INFERENCE_SAMPLES` sampled poses (:mod:`ftarm.description.srdf`);
and every moving
object against every obstacle. Links fixed to the base are never tested against the cell: they
stand on it.

Two geometries. The search uses the **convex hull** of every mesh (coal's
``BVHModel.buildConvexHull``): GJK/EPA give a signed distance (negative inside) with witness
points, about 8 µs a pair. A hull contains its mesh, so a hull distance is never larger than
the mesh distance: a pose clear on hulls is clear on meshes. The report
(:meth:`CollisionModel.check`) uses the **exact meshes** (BVH), bounded by the hulls so that
only the nearest pairs are computed.

Gradients. For a pair at distance :math:`d = n^\top (p_2 - p_1)` (witness points
:math:`p_1, p_2`, unit normal :math:`n` from object 1 to object 2), the points move with their
bodies and the normal is stationary at the nearest points, so
:math:`\partial d / \partial q = n^\top (J_{p_2} - J_{p_1})`, with :math:`J_p` the linear
Jacobian of the body point at :math:`p` (zero on an obstacle).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import ArmModel, SobolPoints
from ftarm.cell.obstacles import NO_CELL, Cell
from ftarm.description.srdf import (
    INFERENCE_CONTACT,
    INFERENCE_SAMPLES,
    LinkPair,
    adjacent_bodies,
    adjacent_links,
    always_colliding,
    pair_key,
    srdf_disabled_pairs,
)
from ftarm.description.urdf import read_urdf
from ftarm.exceptions import CollisionModelError

#: Tolerance [m] of GJK and EPA on the hulls.
GJK_TOLERANCE = 1e-9

#: Radius [m] of the capsule that stands for a tool (``--tool``): from the frame it is on to
#: the tool point, tested against the cell and every link but the two it is mounted on.
TOOL_RADIUS = 0.005

#: The name of the tool's collision object.
TOOL_OBJECT = "tool"


@dataclass(frozen=True)
class PairDistance:
    """The distance of one pair at one pose.

    Attributes:
        pair: The two names: links (or obstacles), object 1 first.
        distance: Signed distance [m]; negative when the shapes overlap.
        point1: Witness point on object 1, world frame [m].
        point2: Witness point on object 2, world frame [m].
    """

    pair: tuple[str, str]
    distance: float
    point1: tuple[float, float, float]
    point2: tuple[float, float, float]


@dataclass(frozen=True)
class Clearance:
    """How far an arm at a pose is from itself and its cell, on the exact meshes.

    Attributes:
        min_distance: Smallest distance over the tested pairs [m]; ``inf`` without pairs;
            at most 0 when a pair is in contact.
        closest: The closest pair and its witness points, or ``None`` without pairs.
        in_collision: Whether a pair is in contact (distance <= 0 or a mesh contact found).
        geometry: ``"mesh"`` (exact meshes) or ``"hull"`` (convex hulls).
    """

    min_distance: float
    closest: PairDistance | None
    in_collision: bool
    geometry: str

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``min_distance`` (null without pairs), ``closest_pair``, witness points."""
        c = self.closest
        return {
            "min_distance": None if c is None else self.min_distance,
            "closest_pair": None if c is None else list(c.pair),
            "witness_points": None if c is None else [list(c.point1), list(c.point2)],
            "in_collision": self.in_collision,
            "geometry": self.geometry,
        }


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _hull(geometry: Any) -> Any:
    """The convex hull of a mesh (coal ``Convex``); primitives are returned as they are."""
    import coal

    if isinstance(geometry, coal.BVHModelBase):
        if geometry.num_vertices < 4:
            return geometry
        geometry.buildConvexHull(True, "Qt")
        return geometry.convex
    return geometry


def _adjacent(kin: ArmModel) -> set[LinkPair]:
    """The links joined by a joint: from the URDF text, or from the model's frame tree for an
    arm given with its collision geometry (no URDF).

    Raises:
        CollisionModelError: for an arm with neither.
    """
    if kin.collision is not None:
        return adjacent_bodies(kin.full_model)
    return adjacent_links(_urdf_xml(kin))


def _urdf_xml(kin: ArmModel) -> str:
    """The URDF text the arm was loaded from (read again from its file if need be).

    Raises:
        CollisionModelError: for an arm not loaded from a URDF.
    """
    xml = kin.xml
    if xml is None and kin.urdf is not None and kin.format == "urdf":
        xml = read_urdf(kin.urdf).xml
    if xml is None:
        raise CollisionModelError(
            f"{kin.name} was not loaded from a URDF ({kin.format}), so ftarm has no "
            "collision geometry for it; load it from a URDF, pass `collision` (a "
            "pin.GeometryModel) to Arm.from_pinocchio, or skip the collision checks"
        )
    return xml


def _reduced_geometry(kin: ArmModel) -> tuple[Any, Any, str | None]:
    """The reduced model and its collision geometry: the URDF's ``<collision>`` elements (or
    the geometry given with the model), each locked joint's links riding on the link they are
    locked to; and the warning on meshes far from their links (:mod:`ftarm.cell.misplaced`)."""
    from ftarm.cell.misplaced import misplaced_meshes

    full = kin.full_model
    geom = kin.geometry_model(
        pin.GeometryType.COLLISION
    )  # meshes checked (ftarm.description.meshes)
    warning = misplaced_meshes(full, geom)
    locked = [full.getJointId(name) for name in kin.fixed]
    if not locked:
        return full.copy(), geom, warning
    model, (geom,) = pin.buildReducedModel(full, [geom], locked, kin.full_q)
    return model, geom, warning


def add_tool_geometry(model: Any, geom: Any, kin: ArmModel) -> int | None:
    """Add the tool as a capsule of :data:`TOOL_RADIUS` from the frame it is on to the tool
    point (a sphere for a tool of no length) to ``geom``, a geometry of ``model`` (the whole
    robot's or a reduced one, with the tool's frames); its object's index, or ``None``
    without a tool. The collision model tests it; the scenes draw it."""
    import coal

    if kin.tool is None or kin.tool_on is None:
        return None
    tool = model.frames[model.getFrameId(kin.tip)]
    base = model.frames[model.getFrameId(kin.tool_on)].placement.translation
    point = tool.placement.translation
    axis = point - base
    length = float(np.linalg.norm(axis))
    if length < 1e-9:
        shape, placement = coal.Sphere(TOOL_RADIUS), pin.SE3(np.eye(3), point)
    else:
        z = axis / length
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, z)
        x /= np.linalg.norm(x)
        rotation = np.column_stack([x, np.cross(z, x), z])
        shape = coal.Capsule(TOOL_RADIUS, length)
        placement = pin.SE3(rotation, (base + point) / 2)
    frame = model.getFrameId(kin.tip)
    geom.addGeometryObject(
        pin.GeometryObject(TOOL_OBJECT, tool.parentJoint, frame, placement, shape)
    )
    return len(geom.geometryObjects) - 1


def _add_obstacles(geom: Any, cell: Cell) -> None:
    """Add the cell's obstacles to the geometry, fixed to the base (named ``cell:NAME``)."""
    for obstacle in cell.obstacles:
        geom.addGeometryObject(
            pin.GeometryObject(
                f"cell:{obstacle.name}", 0, 0, obstacle.placement(), obstacle.shape()
            )
        )


def _hull_geometry(geom: Any) -> Any:
    """A copy of the geometry with every mesh replaced by its convex hull."""
    hull = geom.copy()
    for obj in hull.geometryObjects:
        obj.geometry = _hull(obj.geometry.clone())
    return hull


def _tighten_gjk(gdata: Any) -> None:
    """Set GJK's and EPA's tolerance of every distance request to :data:`GJK_TOLERANCE`."""
    for request in gdata.distanceRequests:
        # GJK's default tolerance (1e-6) leaves noise of that size in the distance, which
        # the search would see as a rough constraint; 1e-9 costs a few more iterations.
        request.gjk_tolerance = GJK_TOLERANCE
        request.epa_tolerance = GJK_TOLERANCE


class CollisionModel:
    """An arm's collision geometry and cell, and the distances of its tested pairs.

    Build one with :func:`collision_model`. It owns Pinocchio data and is not thread-safe.

    Attributes:
        kin: The arm's kinematic model.
        cell: The obstacles.
        pairs: The tested pairs as names (object 1, object 2), in constraint order.
        pair_source: Where the self pairs came from: ``"srdf"``, ``"inferred"`` or ``"none"``.
        srdf: The SRDF file, or ``None``.
        disabled: How many self pairs of moving bodies were disabled.
        misplaced: One line on collision meshes that lie far from their links
            (:func:`ftarm.cell.misplaced.misplaced_meshes`), or ``None``.
    """

    def __init__(self, kin: ArmModel, cell: Cell, srdf: Path | None, infer: bool = True) -> None:
        self.kin = kin
        self.cell = cell
        self.srdf = srdf
        adjacent = _adjacent(kin)
        model, geom, self.misplaced = _reduced_geometry(kin)
        self.tool = add_tool_geometry(model, geom, kin)
        self.model = model
        self.data = model.createData()
        joints = [model.joints[i] for i in range(1, model.njoints)]
        self._idx_q = [j.idx_q for j in joints]
        self._nq = [j.nq for j in joints]
        self.robot_objects = len(geom.geometryObjects)
        _add_obstacles(geom, cell)
        self._names = [self._object_name(model, g, i) for i, g in enumerate(geom.geometryObjects)]
        self.mesh = geom
        self.hull = _hull_geometry(geom)
        links = [f.name for f in kin.full_model.frames if f.type == pin.FrameType.BODY]
        self._select_pairs(model, adjacent, links, infer)
        self.mesh_data = pin.GeometryData(self.mesh)
        self.hull_data = pin.GeometryData(self.hull)
        _tighten_gjk(self.hull_data)
        self._bounds()
        self.pairs = tuple(
            (self._names[p.first], self._names[p.second]) for p in self.mesh.collisionPairs
        )

    # -- construction ------------------------------------------------------------------------
    @staticmethod
    def _object_name(model: Any, gobj: Any, index: int) -> str:
        if gobj.name.startswith("cell:"):
            return gobj.name.removeprefix("cell:")
        if gobj.name == TOOL_OBJECT:
            return TOOL_OBJECT
        return str(model.frames[gobj.parentFrame].name)

    def _select_pairs(
        self, model: Any, adjacent: set[LinkPair], links: list[str], infer: bool
    ) -> None:
        """Self pairs (SRDF or MoveIt's rule) and cell pairs, set on both geometries."""
        moving = self._add_self_pairs()
        before = len(self.mesh.collisionPairs)
        self.pair_source = self._disable_self_pairs(model, adjacent, links, infer, before)
        self.disabled = before - len(self.mesh.collisionPairs)
        for i in moving:
            for j in range(self.robot_objects, len(self.mesh.geometryObjects)):
                self.mesh.addCollisionPair(pin.CollisionPair(i, j))
        self.hull.removeAllCollisionPairs()
        for p in self.mesh.collisionPairs:
            self.hull.addCollisionPair(p)

    def _add_self_pairs(self) -> list[int]:
        """Add every pair of robot objects on different bodies, one of them moving, to the
        mesh geometry; the moving objects (not fixed to the base)."""
        objs = list(self.mesh.geometryObjects)
        robot = range(self.robot_objects)
        moving = [i for i in robot if objs[i].parentJoint != 0]
        wrist: set[int] = set()
        if self.tool is not None:  # the tool is mounted on the wrist: not tested against it
            joint = objs[self.tool].parentJoint
            wrist = {joint, int(self.model.parents[joint])}
        for i in robot:
            for j in range(i + 1, self.robot_objects):
                if objs[i].parentJoint == objs[j].parentJoint or not (i in moving or j in moving):
                    continue
                tool_pair = self.tool in (i, j)
                other = objs[j if i == self.tool else i].parentJoint
                if not (tool_pair and other in wrist):
                    self.mesh.addCollisionPair(pin.CollisionPair(i, j))
        return moving

    def _disable_self_pairs(
        self, model: Any, adjacent: set[LinkPair], links: list[str], infer: bool, before: int
    ) -> str:
        """Remove the self pairs the SRDF disables or, without one, MoveIt's rule drops (when
        ``infer``); where the pairs came from (:attr:`pair_source`).

        Args:
            model: The reduced model.
            adjacent: The links joined by a joint.
            links: The full model's link names, to validate the SRDF's.
            infer: Whether to infer the pairs without an SRDF.
            before: Number of self pairs before any was removed.
        """
        if self.srdf is not None:
            srdf_disabled_pairs(self.srdf, links)  # validates the link names
            pin.removeCollisionPairs(model, self.mesh, str(self.srdf))
            return "srdf" if before else "none"
        if before and infer:
            self._infer_pairs(model, adjacent)
            return "inferred"
        return "none" if not before else "all"

    def _infer_pairs(self, model: Any, adjacent: set[LinkPair]) -> None:
        """MoveIt's rule: drop adjacent links and pairs in contact (closer than
        :data:`~ftarm.description.srdf.INFERENCE_CONTACT` on the hulls) at every sampled pose."""
        names = self._names
        keep = [
            p
            for p in self.mesh.collisionPairs
            if pair_key(names[p.first], names[p.second]) not in adjacent
        ]
        hull = self.hull
        hull.removeAllCollisionPairs()
        for p in keep:
            hull.addCollisionPair(p)
        hdata = pin.GeometryData(hull)
        data = model.createData()
        poses = SobolPoints(len(self.kin.joint_names), 1).draw(
            INFERENCE_SAMPLES, self.kin.lower, self.kin.upper
        )
        last: list[Any] = [None]

        def in_contact(q: Any, k: int) -> bool:
            if last[0] is not q:
                pin.updateGeometryPlacements(model, data, hull, hdata, self.to_pin(q))
                last[0] = q
            # a distance, not coal's collision test: GJK's boolean test misses some shallow
            # overlaps of a convex hull and a cylinder that the distance (EPA) sees
            return bool(pin.computeDistance(hull, hdata, k).min_distance < INFERENCE_CONTACT)

        always = set(always_colliding(range(len(keep)), poses, in_contact))
        self.mesh.removeAllCollisionPairs()
        for k, p in enumerate(keep):
            if k not in always:
                self.mesh.addCollisionPair(p)

    def _bounds(self) -> None:
        """Bounding spheres (centre in the object's frame, radius) of the hulls, per pair."""
        import coal

        centers, radii, planes = [], [], {}
        for i, obj in enumerate(self.hull.geometryObjects):
            shape = obj.geometry
            if isinstance(shape, coal.Halfspace):
                planes[i] = (np.array(shape.n), float(shape.d))
                centers.append(np.zeros(3))
                radii.append(0.0)
                continue
            shape.computeLocalAABB()
            centers.append(np.array(shape.aabb_center))
            radii.append(float(shape.aabb_radius))
        self._centers = np.array(centers).reshape(-1, 3)
        self._radii = np.array(radii)
        pairs = list(self.hull.collisionPairs)
        self._first = np.array([p.first for p in pairs], dtype=int)
        self._second = np.array([p.second for p in pairs], dtype=int)
        self._plane_pairs = [(k, p.second) for k, p in enumerate(pairs) if p.second in planes]
        self._planes = planes
        objs = self.hull.geometryObjects
        self._joint1 = np.array([objs[p.first].parentJoint for p in pairs], dtype=int)
        self._joint2 = np.array([objs[p.second].parentJoint for p in pairs], dtype=int)

    # -- poses -------------------------------------------------------------------------------
    @property
    def n_pairs(self) -> int:
        """Number of tested pairs (the constraints of the search)."""
        return len(self.pairs)

    def to_pin(self, q: ArrayLike) -> NDArray[np.float64]:
        """Pinocchio configuration of the reduced model from an ftarm configuration."""
        qa = np.asarray(q, dtype=float)
        out = np.empty(self.model.nq)
        for value, iq, nq in zip(qa, self._idx_q, self._nq, strict=True):
            if nq == 1:
                out[iq] = value
            else:
                out[iq] = np.cos(value)
                out[iq + 1] = np.sin(value)
        return out

    def _place(self, q: ArrayLike, geom: Any, gdata: Any, jacobians: bool = False) -> None:
        qp = self.to_pin(q)
        if jacobians:
            pin.computeJointJacobians(self.model, self.data, qp)
        else:
            pin.forwardKinematics(self.model, self.data, qp)
        pin.updateGeometryPlacements(self.model, self.data, geom, gdata)

    def _lower_bounds(self, gdata: Any) -> NDArray[np.float64]:
        """A lower bound on each pair's distance from the bounding spheres [m]."""
        centers = np.array(
            [gdata.oMg[i].act(c) for i, c in enumerate(self._centers)], dtype=float
        ).reshape(-1, 3)
        c1, c2 = centers[self._first], centers[self._second]
        lb = np.linalg.norm(c1 - c2, axis=1) - self._radii[self._first] - self._radii[self._second]
        for k, j in self._plane_pairs:
            normal, offset = self._planes[j]
            lb[k] = float(normal @ c1[k]) - offset - self._radii[self._first[k]]
        return lb

    def _pair(self, geom: Any, gdata: Any, k: int) -> tuple[float, Any, Any, Any]:
        res = pin.computeDistance(geom, gdata, k)
        return (
            float(res.min_distance),
            np.array(res.getNearestPoint1()),
            np.array(res.getNearestPoint2()),
            np.array(res.normal),
        )

    # -- the search's side: hulls, broad phase, gradients ------------------------------------
    def lower_bounds(self, q: ArrayLike) -> NDArray[np.float64]:
        """A lower bound on every pair's hull distance at ``q`` (bounding spheres) [m]."""
        self._place(q, self.hull, self.hull_data)
        return self._lower_bounds(self.hull_data)

    def distances(
        self,
        q: ArrayLike,
        *,
        within: float = np.inf,
        gradients: bool = False,
        pairs: NDArray[np.int64] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """Hull distances of the pairs that may lie within ``within``, and their gradients.

        Args:
            q: Configuration [rad or m].
            within: Pairs whose bounding spheres are farther apart than this [m] are not
                computed: their entry is ``inf`` and their gradient row 0.
            gradients: Also return ``d distance / dq``, shape ``(pairs, n)`` [m per rad or m].
            pairs: Compute only these pairs (indices); the others read ``inf``.

        Returns:
            ``(distances (pairs,) [m], gradients or None)``.
        """
        self._place(q, self.hull, self.hull_data, jacobians=gradients)
        d = np.full(self.n_pairs, np.inf)
        grad = np.zeros((self.n_pairs, self.model.nv)) if gradients else None
        near = np.flatnonzero(self._lower_bounds(self.hull_data) < within)
        if pairs is not None:
            near = np.intersect1d(near, pairs)
        cache: dict[int, NDArray[np.float64]] = {}
        for k in near:
            d[k], p1, p2, normal = self._pair(self.hull, self.hull_data, int(k))
            if grad is not None:
                grad[k] = normal @ (
                    self._point_jacobian(int(self._joint2[k]), p2, cache)
                    - self._point_jacobian(int(self._joint1[k]), p1, cache)
                )
        return d, grad

    def _point_jacobian(
        self, joint: int, point: NDArray[np.float64], cache: dict[int, NDArray[np.float64]]
    ) -> NDArray[np.float64]:
        """Linear Jacobian ``(3, n)`` of the point ``point`` (world) fixed to ``joint``'s body."""
        if joint == 0:
            return np.zeros((3, self.model.nv))
        if joint not in cache:
            cache[joint] = pin.getJointJacobian(
                self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED
            )
        J = cache[joint]
        lever = point - self.data.oMi[joint].translation
        return np.asarray(J[:3] - _skew(lever) @ J[3:])

    def is_clear(self, q: ArrayLike, clearance: float) -> bool:
        """Whether every pair's hull distance is at least ``clearance`` [m] (the fast test)."""
        self._place(q, self.hull, self.hull_data)
        for k in np.flatnonzero(self._lower_bounds(self.hull_data) < clearance):
            if self._pair(self.hull, self.hull_data, int(k))[0] < clearance:
                return False
        return True

    # -- the report's side: exact meshes -----------------------------------------------------
    def check(self, q: ArrayLike, *, exact: bool = True) -> Clearance:
        """The closest pair at ``q`` on the exact meshes (or on the hulls).

        On meshes, the hull distances bound the mesh distances from below, so pairs are
        computed in increasing hull distance until no other pair can be closer. A mesh pair
        whose surfaces intersect counts as 0 (BVH distances of intersecting surfaces are not
        signed).
        """
        if not self.n_pairs:
            return Clearance(np.inf, None, False, "mesh" if exact else "hull")
        hull_d, _ = self.distances(q)
        if not exact:
            k = int(np.argmin(hull_d))
            d, p1, p2, _ = self._pair(self.hull, self.hull_data, k)
            return Clearance(d, self._pair_distance(k, d, p1, p2), d <= 0, "hull")
        self._place(q, self.mesh, self.mesh_data)
        best: tuple[float, int, Any, Any] | None = None
        for k in np.argsort(hull_d, kind="stable"):
            if best is not None and hull_d[k] >= best[0]:
                break
            d, p1, p2, _ = self._pair(self.mesh, self.mesh_data, int(k))
            if d > 0 and hull_d[k] <= 0 and pin.computeCollision(self.mesh, self.mesh_data, int(k)):
                d = 0.0
            if best is None or d < best[0]:
                best = (d, int(k), p1, p2)
        assert best is not None
        d, k, p1, p2 = best
        return Clearance(d, self._pair_distance(k, d, p1, p2), d <= 0, "mesh")

    def _pair_distance(self, k: int, d: float, p1: Any, p2: Any) -> PairDistance:
        return PairDistance(
            pair=self.pairs[k],
            distance=float(d),
            point1=tuple(float(v) for v in p1),  # type: ignore[arg-type]
            point2=tuple(float(v) for v in p2),  # type: ignore[arg-type]
        )

    def describe(self) -> dict[str, Any]:
        """JSON form of the model: pair counts, where the pairs came from, the cell."""
        n_cell = sum(1 for p in self.mesh.collisionPairs if p.second >= self.robot_objects)
        return {
            "self_pairs": self.n_pairs - n_cell,
            "cell_pairs": n_cell,
            "pair_source": self.pair_source,
            "srdf": None if self.srdf is None else str(self.srdf),
            "disabled_pairs": self.disabled,
            "cell": self.cell.to_dict(),
            "tool": None
            if self.tool is None
            else f"a {TOOL_RADIUS * 1e3:g} mm capsule from {self.kin.tool_on} to the tool point, "
            "tested against the cell and every link but the two it is mounted on",
            "geometry_warning": self.misplaced,
        }


#: The collision models built so far, newest last (at most :data:`MAX_MODELS`).
_MODELS: OrderedDict[tuple[Any, ...], CollisionModel] = OrderedDict()

#: The most collision models kept; the least recently used goes first.
MAX_MODELS = 32


def _arm_key(kin: ArmModel) -> tuple[Any, ...]:
    """What makes two loads of an arm the same arm: its description and its chain.

    Loading the same file twice gives equal keys, so it shares one collision model; an
    in-memory model (``Arm.from_pinocchio`` without a file) is keyed by the object itself.
    """
    if kin.xml is None and kin.urdf is None:
        return ("memory", id(kin))
    return (
        kin.name,
        None if kin.urdf is None else str(kin.urdf),
        None if kin.xml is None else hashlib.sha256(kin.xml.encode("utf-8")).hexdigest(),
        kin.format,
        kin.tip,
        kin.joint_names,
        tuple(sorted(kin.fixed.items())),
        None if kin.collision is None else id(kin.collision),
        kin.tool,
    )


def collision_model(
    kin: ArmModel, cell: Cell = NO_CELL, srdf: str | Path | None = None
) -> CollisionModel:
    """The collision model of an arm in a cell (cached per arm, cell and SRDF).

    Args:
        kin: The arm's kinematic model (``arm.kin``).
        cell: The obstacles (default: none).
        srdf: The SRDF whose disabled pairs are not tested; ``None``: MoveIt's rule.

    Raises:
        CollisionModelError: for an SRDF that cannot be read or names unknown links.
        CellError: for a cell whose meshes cannot be read.
    """
    path = None if srdf is None else Path(srdf).resolve()
    key = (*_arm_key(kin), cell, path)
    if key in _MODELS:
        _MODELS.move_to_end(key)
        return _MODELS[key]
    if path is not None and not path.exists():  # a folder or device: refused when read
        raise CollisionModelError(f"SRDF file {path} does not exist", source=str(path))
    _MODELS[key] = CollisionModel(kin, cell, path)
    while len(_MODELS) > MAX_MODELS:
        _MODELS.popitem(last=False)
    return _MODELS[key]


def has_geometry_source(kin: ArmModel) -> bool:
    """Whether the arm has collision elements to read: it was loaded from a URDF (or xacro), or
    given with a collision geometry model (``Arm.from_pinocchio(collision=...)``)."""
    return (
        kin.collision is not None
        or kin.xml is not None
        or (kin.urdf is not None and kin.format == "urdf")
    )


def arm_collision_model(
    arm: Any, *, cell: Cell | None = None, srdf: str | Path | None = None
) -> CollisionModel:
    """The collision model of an :class:`~ftarm.arm.arm.Arm`, with the registry's defaults.

    Args:
        arm: The arm.
        cell: The obstacles; ``None``: the default cell of the entry the arm was loaded from
            (a registry arm's table, a TOML's ``[cell]``), else
            :data:`~ftarm.cell.obstacles.DEFAULT_FLOOR`; ``NO_CELL`` for none.
        srdf: The SRDF; ``None``: the entry's (a registry arm on its own URDF, a TOML file
            outside the registry), else MoveIt's rule.
    """
    from ftarm.arm.registry import own_entry
    from ftarm.cell.obstacles import DEFAULT_FLOOR, entry_cell

    spec = arm.kin.entry if arm.kin.entry is not None else own_entry(arm)
    if cell is None:
        cell = DEFAULT_FLOOR if spec is None else entry_cell(spec)
    if srdf is None and spec is not None:
        srdf = spec.srdf
    return collision_model(arm.kin, cell, srdf)


__all__ = [
    "Clearance",
    "CollisionModel",
    "PairDistance",
    "arm_collision_model",
    "collision_model",
    "has_geometry_source",
]
