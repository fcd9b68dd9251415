"""A meshcat window that records the scene in memory: static HTML without a server.

:class:`RecordingWindow` stands in for meshcat's ``ViewerWindow``: it keeps
the drawing commands in meshcat's own scene tree, exactly as the meshcat
server does (``meshcat.servers.zmqserver``, 0.3.2), and writes the same
self-contained page from them. It opens no socket and starts no process,
so ``upspu-pin view --html`` binds no port.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

#: Where a recording window says it is (it serves nothing).
OFFLINE_URL = "about:blank"

_PAGE = """<!DOCTYPE html>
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


class RecordingWindow:
    """Meshcat's window interface (``send``, ``get_scene``) over an in-memory scene tree.

    Attributes:
        zmq_url: Always ``""``: there is no server.
        web_url: Always :data:`OFFLINE_URL`.
    """

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self._new_tree = SceneTree
        self.tree = SceneTree()
        self.zmq_url = ""
        self.web_url = OFFLINE_URL

    def send(self, command: Any) -> None:
        """Apply one meshcat command to the tree, as the server would."""
        import umsgpack
        from meshcat.servers.tree import find_node

        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        blob = umsgpack.packb(data)
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = self._new_tree()
            return
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = blob
        elif kind == "set_object":
            node.object = blob
            node.properties = []
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "set_animation":
            node.animation = blob

    def get_scene(self) -> str:
        """The self-contained HTML page of the scene (meshcat's JavaScript embedded)."""
        import meshcat
        from meshcat.servers.tree import walk

        commands = []
        for node in walk(self.tree):
            blobs = [node.object, *node.properties, node.transform, node.animation]
            commands += [_command(b) for b in blobs if b is not None]
        script = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
        return _PAGE.format(mainminjs=script.read_text(encoding="utf-8"), commands="".join(commands))


def _command(blob: bytes) -> str:
    """One drawing command as the JavaScript meshcat's server writes."""
    return (
        '\nfetch("data:application/octet-binary;base64,' + base64.b64encode(blob).decode("ascii") + '")\n'
        "    .then(res => res.arrayBuffer())\n"
        "    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n"
    )
