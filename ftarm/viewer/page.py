"""The exported page: a scene as one self-contained HTML file that opens offline.

:func:`page_html` takes meshcat's static page and runs the embedded commands inline (no
``fetch``), adds the legend's box and lets ``#t=SECONDS`` pause an animation;
:func:`export_html` writes it atomically.
"""

from __future__ import annotations

import base64
import html
import json
import os
import re
from pathlib import Path
from typing import Any

import umsgpack

from ftarm.io.files import atomic_write
from ftarm.viewer.constants import (
    _COLORBAR_NODE,
    _COLORBAR_PROPERTY,
    _LEGEND_NODE,
    _LEGEND_PROPERTY,
)

_FETCH = re.compile(
    r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)

_DECODER = """
function ftarmBytes(text) {
  var raw = atob(text), out = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) { out[i] = raw.charCodeAt(i); }
  return out;
}
"""

_LEGEND_PAGE = """
<div id="ftarm-legend"></div>
<div id="ftarm-colorbar"></div>
<style>
#ftarm-colorbar { position: absolute; top: 10px; left: 10px; z-index: 10; display: none;
  padding: 8px 12px 10px; border-radius: 6px; pointer-events: none;
  background: rgba(255, 255, 255, 0.9); box-shadow: 0 1px 4px rgba(0, 0, 0, 0.25);
  color: #111; font: 12px/1.3 "DejaVu Sans", Helvetica, Arial, sans-serif; }
#ftarm-colorbar .cb-label { max-width: 16em; margin-bottom: 6px; }
#ftarm-colorbar .cb-bar { position: relative; width: 16px; height: 220px; margin: 6px 0 6px;
  border: 1px solid #333; }
#ftarm-colorbar .cb-tick { position: absolute; left: 22px; transform: translateY(50%);
  white-space: nowrap; }
#ftarm-colorbar .cb-tick::before { content: ""; position: absolute; left: -7px; top: 50%;
  width: 5px; border-top: 1px solid #333; }
#ftarm-colorbar .cb-marker { font-weight: bold; }
#ftarm-colorbar .cb-marker::before { left: -23px; width: 20px; border-top: 2px solid; }
#ftarm-colorbar .cb-note { max-width: 16em; margin-top: 4px; }
#ftarm-legend { position: absolute; bottom: 10px; left: 10px; z-index: 10; display: none;
  max-width: 64em; padding: 8px 12px; border-radius: 6px; pointer-events: none;
  background: rgba(255, 255, 255, 0.9); box-shadow: 0 1px 4px rgba(0, 0, 0, 0.25);
  color: #111; font: 13px/1.45 "DejaVu Sans", Helvetica, Arial, sans-serif; }
#ftarm-legend .sw { display: inline-block; width: 0.9em; height: 0.9em; margin-right: 0.45em;
  vertical-align: -0.1em; border-radius: 2px; border: 1.5px solid #333; box-sizing: border-box; }
</style>
<script>
(function () {
  var path = %PATH%, box = document.getElementById("ftarm-legend"), shown = null;
  var barPath = %BARPATH%, bar = document.getElementById("ftarm-colorbar"), barShown = null;
  function entries() {
    try { return viewer.scene_tree.find(path).object.%PROPERTY% || []; }
    catch (e) { return []; }
  }
  function colorbar() {
    try { return viewer.scene_tree.find(barPath).object.%BARPROPERTY% || ""; }
    catch (e) { return ""; }
  }
  var match = /(?:^#|&)t=([0-9.]+)/.exec(location.hash);
  var pauseAt = match ? parseFloat(match[1]) : null;
  function hold() {
    // Seek on every frame, not once: an object (or its animation track) that is bound after
    // the first frame still gets the paused time, however slowly the page loads.
    if (pauseAt === null || !viewer.animator.actions.length) { return; }
    viewer.animator.pause();
    viewer.animator.seek(pauseAt);
    viewer.animator.display_progress(pauseAt);
  }
  function update() {
    hold();
    var list = entries(), t = viewer.animator.time || 0, pick = null;
    for (var i = 0; i < list.length; i++) {
      if (t >= list[i].t0 && t < list[i].t1) { pick = i; break; }
    }
    if (pick === null && list.length) { pick = list.length - 1; }
    if (pick !== shown) {
      box.innerHTML = pick === null ? "" : list[pick].html;
      box.style.display = pick === null ? "none" : "block";
      shown = pick;
    }
    var html = colorbar();
    if (html !== barShown) {
      bar.innerHTML = html;
      bar.style.display = html ? "block" : "none";
      barShown = html;
    }
    requestAnimationFrame(update);
  }
  update();
})();
</script>
"""


def page_html(viz: Any, *, title: str = "ftarm") -> str:
    """The self-contained HTML page of ``viz``'s scene.

    It is meshcat's static page (the viewer's JavaScript inlined, every command, meshes
    included, embedded as base64 msgpack) with three changes: the commands are decoded and
    run in order, synchronously, instead of through ``fetch`` of ``data:`` URLs; the
    scene's legend is shown in a box at the bottom left (and a map's colour bar, when the scene
    has one, at the top left); and ``#t=SECONDS`` in the address
    pauses an animation at that time.

    Args:
        viz: A visualiser from :func:`offline_visualizer` or :func:`start_server` (any
            meshcat visualiser that can produce ``static_html()``).
        title: The page title.
    """
    page = viz.static_html().lstrip()
    page, count = _FETCH.subn(r'viewer.handle_command_bytearray(ftarmBytes("\1"));', page)
    if count:
        page = page.replace(
            "var viewer = new MeshCat.Viewer(", _DECODER + "var viewer = new MeshCat.Viewer(", 1
        )
    path = [*viz.path.entries, *_LEGEND_NODE.split("/")]
    bar_path = [*viz.path.entries, *_COLORBAR_NODE.split("/")]
    legend = (
        _LEGEND_PAGE.replace("%PATH%", json.dumps(path))
        .replace("%PROPERTY%", _LEGEND_PROPERTY)
        .replace("%BARPATH%", json.dumps(bar_path))
        .replace("%BARPROPERTY%", _COLORBAR_PROPERTY)
    )
    page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(title)}</title>", 1)
    head, sep, tail = page.rpartition("</body>")
    return (head + legend + sep + tail) if sep else page + legend


def export_html(
    viz: Any, path: str | os.PathLike[str], *, title: str = "ftarm", force: bool = True
) -> Path:
    """Write ``viz``'s scene as one self-contained HTML page (see :func:`page_html`).

    The page needs no network: the viewer's JavaScript and every mesh are inside. The file
    is written atomically (a temporary file beside it, then renamed).

    Args:
        viz: The visualiser.
        path: Destination file.
        title: The page title.
        force: Replace an existing file.

    Returns:
        The destination path.

    Raises:
        OutputError: if the file exists (and ``force`` is false) or cannot be written.
    """
    return atomic_write(path, page_html(viz, title=title), force=force)


def decode_page_commands(page: str) -> list[dict[str, Any]]:
    """The meshcat commands embedded in a page written by :func:`export_html` (for tests)."""
    found = re.findall(r'ftarmBytes\("([A-Za-z0-9+/=]*)"\)', page)
    found += re.findall(r'base64,([A-Za-z0-9+/=]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(text)) for text in found]
