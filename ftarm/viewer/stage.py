"""The stage: an arm loaded into a visualiser, its geometry and where each piece is.

:class:`_Stage` wraps Pinocchio's ``MeshcatVisualizer`` for the arm's visual geometry (loaded
once per URDF) and gives the world placement of every geometry object, the objects of one
link, points for the camera and single-colour copies of any object.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ftarm.arm.arm import Arm, ArmModel
from ftarm.viewer._meshcat import mg
from ftarm.viewer.joints import full_configuration

#: Name of the arm's node in the scene (Pinocchio's ``MeshcatVisualizer`` root).
ROBOT_NODE = "robot"


_GEOMETRY: dict[tuple[Any, ...], Any] = {}

#: Colour (RGBA) of the tool's capsule in the scenes.
TOOL_RGBA = (0.2, 0.2, 0.2, 1.0)
_SOLIDS: dict[tuple[str, str], tuple[Any, bool]] = {}


def _visual_geometry(kin: ArmModel) -> Any:
    """The arm's visual geometry, with its tool (``--tool``) drawn as the capsule the collision
    model tests (:func:`ftarm.cell.collision.add_tool_geometry`)."""
    key = (str(kin.urdf), tuple(str(p) for p in kin.package_dirs), kin.tool)
    if kin.urdf is None or kin.format != "urdf":
        return _with_tool(kin, kin.visual_geometry())  # given, or from xacro/MJCF text
    if key not in _GEOMETRY:
        _GEOMETRY[key] = _with_tool(kin, kin.visual_geometry())
    return _GEOMETRY[key]


def _with_tool(kin: ArmModel, geom: Any) -> Any:
    from ftarm.cell.collision import add_tool_geometry

    if kin.tool is None:
        return geom
    geom = geom.copy()
    index = add_tool_geometry(kin.full_model, geom, kin)
    if index is not None:
        geom.geometryObjects[index].meshColor = np.array(TOOL_RGBA)
    return geom


def _solid_geometry(urdf: str, gobj: Any) -> tuple[Any, bool] | None:
    """A single-colour meshcat geometry of a geometry object, and whether meshScale applies.

    Meshes come from the collision-library copy Pinocchio loaded (binary vertices, already
    scaled), which is much smaller than the mesh file's text; primitives from Pinocchio.
    """
    from pinocchio.visualize import meshcat_visualizer as pmv

    key = (urdf, gobj.name)
    if key not in _SOLIDS:
        geom = gobj.geometry
        name = type(geom).__name__
        if hasattr(geom, "num_tris") and hasattr(geom, "vertices"):
            vertices = np.asarray(geom.vertices(), dtype=np.float32)
            faces = np.array(
                [[t[0], t[1], t[2]] for t in (geom.tri_indices(i) for i in range(geom.num_tris))],
                dtype=np.uint32,
            ).reshape(-1, 3)
            if faces.size == 0:
                return None
            _SOLIDS[key] = ((vertices, faces), False)
        elif name in ("Box", "Cylinder", "Sphere", "Capsule", "Cone"):
            _SOLIDS[key] = (None, True)
        else:
            return None
    payload, scaled = _SOLIDS[key]
    if payload is None:
        prim = pmv.loadPrimitive(gobj)
        return (prim, True) if prim is not None else None
    vertices, faces = payload
    return mg.TriangularMeshGeometry(vertices, faces), scaled


class _Stage:
    """The arm loaded into a visualiser: Pinocchio's meshcat visualiser and the placements."""

    def __init__(self, viz: Any, arm: Arm) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        self.viz = viz
        self.arm = arm
        self.model = arm.kin.full_model
        self.geom = _visual_geometry(arm.kin)
        self.urdf = str(arm.kin.urdf)
        self.data = self.model.createData()
        self.geom_data = pin.GeometryData(self.geom)
        self.pin_viz = MeshcatVisualizer(self.model, None, self.geom)
        self.pin_viz.initViewer(viewer=viz)
        self.pin_viz.loadViewerModel(rootNodeName=ROBOT_NODE)
        self.objects = list(self.geom.geometryObjects)
        self.nodes = [
            self.pin_viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in self.objects
        ]

    def display(self, q: NDArray[np.float64]) -> None:
        self.pin_viz.display(full_configuration(self.arm, q))

    def placements(self, q: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        """Rigid world placement (4 x 4) of each geometry object at arm configuration q."""
        pin.forwardKinematics(self.model, self.data, full_configuration(self.arm, q))
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.geom_data)
        return [np.array(self.geom_data.oMg[i].homogeneous) for i in range(len(self.objects))]

    def link_objects(self, f: int) -> list[int]:
        """Geometry objects of the link that joint f moves (or the first link below with any)."""
        model = self.model
        frontier = [model.getJointId(self.arm.joint_names[f])]
        while frontier:
            found = [i for i, g in enumerate(self.objects) if g.parentJoint in frontier]
            if found:
                return found
            frontier = [j for j in range(1, model.njoints) if model.parents[j] in frontier]
        return []

    def arm_points(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Corner points [m] of the boxes around the arm's geometry (for the camera)."""
        model = self.model
        arm_ids = {model.getJointId(n) for n in self.arm.joint_names}
        first = min(arm_ids)
        keep = set(arm_ids) | {model.parents[first]}
        for j in range(1, model.njoints):  # everything below an arm joint
            k = j
            while k > 0 and k not in arm_ids:
                k = model.parents[k]
            if k > 0:
                keep.add(j)
        points = []
        for T, gobj in zip(self.placements(q), self.objects, strict=True):
            if gobj.parentJoint not in keep:
                continue
            local = _local_corners(gobj)
            points.append(local @ T[:3, :3].T + T[:3, 3])
        if not points:
            return np.zeros((1, 3))
        return np.vstack(points)

    def solid(self, path: str, index: int, color: int, opacity: float) -> bool:
        """Draw geometry object ``index`` in one colour at ``path``; False if unsupported."""
        result = _solid_geometry(self.urdf, self.objects[index])
        if result is None:
            return False
        geometry, _ = result
        props: dict[str, Any] = {}
        if opacity < 1:
            # pushed back in depth, so that it never flickers where it overlaps an opaque mesh
            props.update(
                depthWrite=False, polygonOffset=True, polygonOffsetFactor=2, polygonOffsetUnits=2
            )
        material = mg.MeshLambertMaterial(color=color, opacity=opacity, **props)
        self.viz[path].set_object(geometry, material)
        return True

    def solid_transform(self, index: int, T: NDArray[np.float64]) -> NDArray[np.float64]:
        """The node transform of a solid copy of object ``index`` placed at rigid ``T``."""
        result = _SOLIDS.get((self.urdf, self.objects[index].name))
        if result is not None and result[1]:
            scale = np.asarray(self.objects[index].meshScale, dtype=float)
            return T @ np.diag([*scale, 1.0])
        return T

    def pin_transform(self, index: int, T: NDArray[np.float64]) -> NDArray[np.float64]:
        """The transform Pinocchio gives its own node for object ``index`` at rigid ``T``."""
        scale = np.asarray(self.objects[index].meshScale, dtype=float)
        return T @ np.diag([*scale, 1.0])


def _local_corners(gobj: Any) -> NDArray[np.float64]:
    geom = gobj.geometry
    name = type(geom).__name__
    scale = np.abs(np.asarray(gobj.meshScale, dtype=float))
    if hasattr(geom, "vertices") and hasattr(geom, "num_vertices") and geom.num_vertices:
        v = np.asarray(geom.vertices(), dtype=float)
        lo, hi = v.min(axis=0), v.max(axis=0)
    elif name == "Box":
        hi = np.asarray(geom.halfSide, dtype=float) * scale
        lo = -hi
    elif name in ("Cylinder", "Capsule", "Cone"):
        hi = np.array([geom.radius, geom.radius, geom.halfLength]) * scale
        lo = -hi
    elif name == "Sphere":
        hi = np.full(3, geom.radius) * scale
        lo = -hi
    else:
        lo = hi = np.zeros(3)
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
