"""Seeing a failure: the arm in a meshcat scene, its locked link, and the dexterity left.

The maths lives elsewhere (:func:`ftarm.fault_tolerance`, :class:`ftarm.arm.arm.Arm`); this package
draws it. Every drawing function takes a :class:`meshcat.Visualizer` as its first argument and
replaces what that visualiser showed (:mod:`ftarm.viewer.scenes`):

* :func:`show_locked_joint`: the arm at a pose, drawn from its URDF meshes with Pinocchio's
  ``MeshcatVisualizer``, the locked joint's link in :data:`LOCKED_LINK_RGBA` (magenta); at the
  tip the healthy position ellipsoid and the one left after the failure, an arrow along the
  worst-case direction, and a legend with the numbers.
* :func:`animate_all_failures`: the same for every joint in turn.
* :func:`animate_circle`: the arm with the joint frozen follows a small circle at the tip with
  the remaining joints (resolved-rate motion with the pseudo-inverse of ``fJ``), beside a faint
  copy of the healthy arm doing the same (:func:`track_circle` computes the motion).

Two visualisers are provided: :func:`offline_visualizer` records the scene in memory (no server,
no socket) for :func:`export_html`, which writes one self-contained page; :func:`start_server`
runs meshcat's server bound to the loopback address only, for a live view. :func:`screenshot`
renders a page in headless Chromium.

The modules, one concept each:

* :mod:`~ftarm.viewer.joints`, :mod:`~ftarm.viewer.failure`, :mod:`~ftarm.viewer.motion`: the
  numbers a scene shows and the circle's motion (pure maths, no meshcat);
* :mod:`~ftarm.viewer.stage`, :mod:`~ftarm.viewer.drawing`, :mod:`~ftarm.viewer.camera`,
  :mod:`~ftarm.viewer.scenes`: the arm in a visualiser and what is drawn around it;
* :mod:`~ftarm.viewer.recorder`, :mod:`~ftarm.viewer.page`, :mod:`~ftarm.viewer.server`,
  :mod:`~ftarm.viewer.browser`: where a scene goes (memory, an HTML file, a live server, a PNG);
* :mod:`~ftarm.viewer.cell`: the cell's obstacles and the closest pair (:func:`draw_cell`,
  :func:`draw_closest_pair`);
* :mod:`~ftarm.viewer.workmap`: a workspace map's cells around the arm and its colour bar
  (:func:`draw_map`);
* :mod:`~ftarm.viewer.limits`: a limits design: the failure-tolerant cells and the artificial
  ranges (:func:`draw_limits`);
* :mod:`~ftarm.viewer.colors`: colours chosen against the arm's own (:func:`contrasting_color`);
* :mod:`~ftarm.viewer.constants`, :mod:`~ftarm.viewer.errors`: colours and the error type.
"""

from ftarm.viewer.browser import CHROMIUM_FLAGS, chromium_binary, screenshot
from ftarm.viewer.cell import draw_cell, draw_closest_pair
from ftarm.viewer.colors import arm_colors, contrasting_color
from ftarm.viewer.constants import (
    ARROW_COLOR,
    BACKGROUND_RGB,
    CLOSEST_COLOR,
    FAILURE_COLORS,
    GHOST_COLOR,
    HEALTHY_COLOR,
    LOCKED_COLOR,
    LOCKED_LINK_COLOR,
    LOCKED_LINK_RGBA,
    OBSTACLE_COLOR,
    TARGET_COLOR,
)
from ftarm.viewer.errors import ViewerError
from ftarm.viewer.failure import ELLIPSOID_SHARE, SceneInfo, failure_summary, position_ellipsoid
from ftarm.viewer.joints import full_configuration, joint_by_number, joint_index, reach
from ftarm.viewer.limits import JointBox, LimitsDrawing, draw_limits, ranges_html
from ftarm.viewer.motion import PINV_RCOND, CircleInfo, CircleTrack, circle_axes, track_circle
from ftarm.viewer.page import decode_page_commands, export_html, page_html
from ftarm.viewer.recorder import SceneRecorder, offline_visualizer
from ftarm.viewer.scenes import FPS, animate_all_failures, animate_circle, show_locked_joint
from ftarm.viewer.server import LOOPBACK, start_server, stop_server
from ftarm.viewer.stage import ROBOT_NODE
from ftarm.viewer.stage import _visual_geometry as _visual_geometry  # used by the tests
from ftarm.viewer.workmap import MapDrawing, colour_bar_html, draw_map

__all__ = [
    "ARROW_COLOR",
    "BACKGROUND_RGB",
    "CHROMIUM_FLAGS",
    "CLOSEST_COLOR",
    "ELLIPSOID_SHARE",
    "FAILURE_COLORS",
    "FPS",
    "GHOST_COLOR",
    "HEALTHY_COLOR",
    "LOCKED_COLOR",
    "LOCKED_LINK_COLOR",
    "LOCKED_LINK_RGBA",
    "LOOPBACK",
    "OBSTACLE_COLOR",
    "PINV_RCOND",
    "ROBOT_NODE",
    "TARGET_COLOR",
    "CircleInfo",
    "CircleTrack",
    "JointBox",
    "LimitsDrawing",
    "MapDrawing",
    "SceneInfo",
    "SceneRecorder",
    "ViewerError",
    "animate_all_failures",
    "animate_circle",
    "arm_colors",
    "chromium_binary",
    "circle_axes",
    "colour_bar_html",
    "contrasting_color",
    "decode_page_commands",
    "draw_cell",
    "draw_closest_pair",
    "draw_limits",
    "draw_map",
    "export_html",
    "failure_summary",
    "full_configuration",
    "joint_by_number",
    "joint_index",
    "offline_visualizer",
    "page_html",
    "position_ellipsoid",
    "ranges_html",
    "reach",
    "screenshot",
    "show_locked_joint",
    "start_server",
    "stop_server",
    "track_circle",
]
