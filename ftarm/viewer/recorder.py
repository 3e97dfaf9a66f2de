"""The offline visualiser: a meshcat scene recorded in memory, with no server or socket.

:class:`SceneRecorder` stands in for meshcat's server window and produces the same static
page; :func:`ftarm.viewer.export_html` turns it into a self-contained file.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import umsgpack

from ftarm.exceptions import InvalidInputError
from ftarm.viewer._meshcat import meshcat


class SceneRecorder:
    """A stand-in for meshcat's server window that keeps the scene in memory.

    It stores every command the way meshcat's server does (one object, its properties, one
    transform and one animation per path) and produces the same static HTML page, without a
    server, a socket or a browser. Use it through :func:`offline_visualizer`.
    """

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.web_url = ""
        self.server_proc = None

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data.get("path", "").split("/") if p]
        if kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise InvalidInputError(f"the offline recorder cannot handle {kind!r} commands")

    def commands(self) -> list[dict[str, Any]]:
        """The recorded commands, decoded, in the order the page replays them."""
        return [umsgpack.unpackb(packed) for packed in self._packed()]

    def _packed(self) -> list[bytes]:
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def get_scene(self) -> str:
        """The static HTML page, in the format of meshcat's server."""
        script = Path(meshcat.__file__).parent.joinpath("viewer", "dist", "main.min.js")
        commands = "".join(
            _FETCH_COMMAND.format(base64.b64encode(packed).decode("ascii"))
            for packed in self._packed()
        )
        return _STATIC_PAGE.format(mainminjs=script.read_text(encoding="utf-8"), commands=commands)

    def close(self) -> None:
        """Nothing to close."""


# The page and the command format of meshcat's server (meshcat/servers/zmqserver.py, 0.3.2).
_FETCH_COMMAND = """
fetch("data:application/octet-binary;base64,{}")
    .then(res => res.arrayBuffer())
    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));
    """

_STATIC_PAGE = """
<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
            {mainminjs}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            {commands}
        </script>
         <style>
            body {{margin: 0; }}
            #meshcat-pane {{
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }}
        </style>
        <script id="embedded-json"></script>
    </body>
</html>
"""


def offline_visualizer() -> Any:
    """A :class:`meshcat.Visualizer` that records the scene in memory, for :func:`export_html`.

    No server is started and no socket is opened.
    """
    return meshcat.Visualizer(window=SceneRecorder())
