"""A tool (``--tool``) is drawn in the scenes as the capsule the collision model tests."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import ftarm
from ftarm.cell.collision import TOOL_OBJECT, TOOL_RADIUS
from ftarm.viewer.stage import TOOL_RGBA, _visual_geometry


def test_the_tool_is_a_capsule_from_the_flange_to_the_tool_point() -> None:
    bare = ftarm.load_arm("panda")
    tooled = ftarm.load_arm("panda", tool=(0.0, 0.02, 0.15))
    plain = _visual_geometry(bare.kin)
    geom = _visual_geometry(tooled.kin)
    assert len(geom.geometryObjects) == len(plain.geometryObjects) + 1
    tool = geom.geometryObjects[len(geom.geometryObjects) - 1]
    assert tool.name == TOOL_OBJECT
    assert tool.geometry.radius == TOOL_RADIUS
    assert np.isclose(2 * tool.geometry.halfLength, np.hypot(0.02, 0.15), rtol=1e-12)
    assert tuple(tool.meshColor) == TOOL_RGBA
    # Its ends are the flange and the tool point at any pose.
    model, data = tooled.kin.full_model, tooled.kin.full_model.createData()
    gdata = pin.GeometryData(geom)
    for q in tooled.sample(3, seed=1):
        from ftarm.viewer.joints import full_configuration

        pin.forwardKinematics(model, data, full_configuration(tooled, q))
        pin.updateGeometryPlacements(model, data, geom, gdata)
        placed = gdata.oMg[len(geom.geometryObjects) - 1]
        axis = placed.rotation[:, 2] * tool.geometry.halfLength
        ends = {tuple(np.round(placed.translation + s * axis, 9)) for s in (-1, 1)}
        _, point = tooled.tip_pose(q)
        _, flange = bare.tip_pose(q)
        assert ends == {tuple(np.round(point, 9)), tuple(np.round(flange, 9))}
    # The arm without a tool draws none.
    assert all(g.name != TOOL_OBJECT for g in plain.geometryObjects)
