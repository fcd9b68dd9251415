"""A meshcat window that records the scene in memory: static HTML without a server.

:class:`RecordingWindow` stands in for meshcat's ``ViewerWindow``: it keeps
the drawing commands in meshcat's own scene tree, exactly as the meshcat
server does (``meshcat.servers.zmqserver``, 0.3.2), and writes the same
self-contained page from them. It opens no socket and starts no process,
so ``upspu-pin view --html`` binds no port.

**Each payload once.** Meshcat's own page embeds every command whole, so a
mesh drawn on three links is embedded three times. Here every string or
byte array of :data:`SHARED_BYTES` or more inside a command (a mesh's
vertices, normals, indices) is written once, in a table, and each command
is the concatenation of its own bytes and references into that table:
the browser receives exactly the bytes meshcat's page would send, in the
same order.
"""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path
from typing import Any

#: Where a recording window says it is (it serves nothing).
OFFLINE_URL = "about:blank"
#: Strings and byte arrays this long or longer are embedded once and referenced [bytes].
SHARED_BYTES = 1024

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
            var upspuShared = {shared};
            function upspuBytes(text) {{
                var raw = atob(text), out = new Uint8Array(raw.length);
                for (var i = 0; i < raw.length; i++) {{ out[i] = raw.charCodeAt(i); }}
                return out;
            }}
            function upspuCommand(parts) {{
                var pieces = parts.map(function (p) {{
                    if (typeof p === "number") {{
                        if (typeof upspuShared[p] === "string") {{
                            upspuShared[p] = upspuBytes(upspuShared[p]);
                        }}
                        return upspuShared[p];
                    }}
                    return upspuBytes(p);
                }});
                var size = pieces.reduce(function (n, p) {{ return n + p.length; }}, 0);
                var bytes = new Uint8Array(size), at = 0;
                pieces.forEach(function (p) {{ bytes.set(p, at); at += p.length; }});
                viewer.handle_command_bytearray(bytes);
            }}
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
        return scene_page(self.commands())

    def commands(self) -> list[bytes]:
        """The drawing commands (msgpack) in the order meshcat's server writes them."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            blobs = [node.object, *node.properties, node.transform, node.animation]
            out += [b for b in blobs if b is not None]
        return out


def scene_page(commands: list[bytes]) -> str:
    """The self-contained page that plays ``commands`` (msgpack), each long payload embedded once."""
    import meshcat

    table = SharedPayloads()
    lines = "".join(table.command(b) for b in commands)
    script = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return _PAGE.format(mainminjs=script.read_text(encoding="utf-8"), commands=lines,
                        shared=json.dumps(table.encoded()))


def meshcat_page_commands(page: str) -> list[bytes]:
    """The commands of a page written by meshcat's server (``fetch("data:...;base64,...")`` each)."""
    return [base64.b64decode(b) for b in _MESHCAT_COMMAND.findall(page)]


def page_commands(page: str) -> list[bytes]:
    """The commands of a page written by :func:`scene_page`, rebuilt as the browser rebuilds them."""
    match = _SHARED.search(page)
    if match is None:
        raise ValueError("not a page of upspu_pin's viewer")
    shared = [base64.b64decode(p) for p in json.loads(match.group(1))]
    return [b"".join(shared[p] if isinstance(p, int) else base64.b64decode(p) for p in json.loads(parts))
            for parts in _COMMAND.findall(page)]


_MESHCAT_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)')
_SHARED = re.compile(r"var upspuShared = (\[[^\]]*\]);")
_COMMAND = re.compile(r"upspuCommand\((\[[^\]]*\])\);")


class SharedPayloads:
    """The table of long payloads of a page, each stored once, and commands that reference it."""

    def __init__(self) -> None:
        #: The long payloads, each once, in order of first use.
        self.payloads: list[bytes] = []
        self._index: dict[bytes, int] = {}

    def split(self, blob: bytes) -> list[bytes | int]:
        """``blob`` as its own byte runs and indices into :attr:`payloads` (concatenated, it is ``blob``)."""
        import umsgpack

        parts: list[bytes | int] = []
        at = 0
        for payload in _long_values(umsgpack.unpackb(blob)):
            start = blob.find(payload, at)
            if start < 0:  # pragma: no cover - every value is in its own encoding
                continue
            index = self._index.setdefault(payload, len(self.payloads))
            if index == len(self.payloads):
                self.payloads.append(payload)
            parts += [blob[at:start], index]
            at = start + len(payload)
        parts.append(blob[at:])
        return [p for p in parts if p != b""]

    def command(self, blob: bytes) -> str:
        """One drawing command: its bytes rebuilt from the table, then handed to meshcat."""
        parts = [p if isinstance(p, int) else base64.b64encode(p).decode("ascii") for p in self.split(blob)]
        return f"\nupspuCommand({json.dumps(parts)});"

    def encoded(self) -> list[str]:
        """The payloads, base64."""
        return [base64.b64encode(p).decode("ascii") for p in self.payloads]


def _long_values(value: Any) -> list[bytes]:
    """The strings (UTF-8) and byte arrays of at least :data:`SHARED_BYTES` in a decoded command, in order."""
    import umsgpack

    if isinstance(value, dict):
        return [b for k, v in value.items() for x in (k, v) for b in _long_values(x)]
    if isinstance(value, (list, tuple)):
        return [b for x in value for b in _long_values(x)]
    if isinstance(value, umsgpack.Ext):
        value = value.data
    if isinstance(value, str):
        value = value.encode("utf-8")
    if isinstance(value, (bytes, bytearray)) and len(value) >= SHARED_BYTES:
        return [bytes(value)]
    return []
