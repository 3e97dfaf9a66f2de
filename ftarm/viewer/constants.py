"""Constants shared by the viewer's modules: the scene's colours and the legend's node.

The colours are those of the legend's swatches too, so the scenes (:mod:`ftarm.viewer.scenes`)
and the results that describe them (:mod:`ftarm.viewer.failure`, :mod:`ftarm.viewer.motion`)
take them from here. The legend is stored as a property of one scene node, which the page
(:mod:`ftarm.viewer.page`) reads back.
"""

from __future__ import annotations

#: Colour (RGBA in [0, 1]) of the locked joint's link: pure magenta, in no arm's own meshes.
LOCKED_LINK_RGBA = (1.0, 0.0, 1.0, 1.0)  # the same colour, RGBA in [0, 1]

#: Colours (0xRRGGBB) of the scene's parts.
LOCKED_LINK_COLOR = 0xFF00FF
HEALTHY_COLOR = 0x2CA02C
LOCKED_COLOR = 0x00B4D8  # the ellipsoid left after a failure, unless the arm is cyan
ARROW_COLOR = 0x1F3FBF
GHOST_COLOR = 0x5B8FD6
TARGET_COLOR = 0x202020
OBSTACLE_COLOR = 0xB4B4B4
CLOSEST_COLOR = 0xD62728
POLYTOPE_COLOR = 0x444444  # the velocity polytope left after a failure (a wireframe)

#: Colours the ellipsoid left after a failure may take, preferred first: the first far enough
#: from the arm's own colours is used (:func:`ftarm.viewer.colors.contrasting_color`).
FAILURE_COLORS = (LOCKED_COLOR, 0xFFD400, 0xFF7F0E, 0x7B2CBF)

#: Background colour (RGB in [0, 1]), uniform so that screenshots are easy to check.
BACKGROUND_RGB = (0.97, 0.97, 0.97)


# The legend's entries are a property of this node; the page's script shows them.
_LEGEND_NODE = "ftarm/legend"
_LEGEND_PROPERTY = "ftarm_legend"

# The colour bar of a map (an HTML fragment) is a property of this node; the page shows it.
_COLORBAR_NODE = "ftarm/map/colorbar"
_COLORBAR_PROPERTY = "ftarm_colorbar"
