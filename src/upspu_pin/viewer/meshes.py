"""Meshes for display: screened before they are read, taken from the loaded geometry, decimated when huge.

**Screened.** Pinocchio reads a URDF's mesh files with assimp, which opens
whatever path it is given: ``/dev/zero``, a FIFO (it would wait forever) or
a file of gigabytes. :func:`screen_mesh_files` runs first, on the URDF's
text: every file that a ``<mesh filename>`` of a visual can name (the path
itself when absolute or ``file://``; each package folder joined with a
``package://``, ``model://`` or relative path, the folders of
``ROS_PACKAGE_PATH`` included) that exists must be a regular file of at most
:data:`MAX_MESH_BYTES`.

**One geometry per mesh.** The viewer draws the triangles that Pinocchio
loaded (its ``BVHModel``, vertices already multiplied by the URDF's
``scale``), as a meshcat ``BufferGeometry`` with vertex normals. A mesh with
more than :data:`DISPLAY_TRIANGLES` triangles is decimated for display by
vertex clustering (:func:`decimate`: deterministic, numpy only). The same
file at the same scale gives the same bytes, so the static page embeds it
once (:mod:`upspu_pin.viewer.offline`). The stiffness models never see
these meshes.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from upspu_pin.description.convention import parse_xml
from upspu_pin.description.resources import model_file_problem
from upspu_pin.errors import ModelFileError

#: The largest mesh file read [bytes].
MAX_MESH_BYTES = 100_000_000
#: Meshes with more triangles are decimated for display to at most this many.
DISPLAY_TRIANGLES = 20_000
_SCHEMES = ("package://", "model://")


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """A triangle mesh as drawn (read-only arrays).

    Attributes:
        vertices: (N, 3) vertex positions in the mesh's frame [m] (float32).
        faces: (M, 3) vertex indices of each triangle, counter-clockwise seen from outside (uint32).
        normals: (N, 3) unit vertex normals (float32).
        source_triangles: Triangles of the mesh as loaded (more than ``len(faces)`` when decimated).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    source_triangles: int

    @property
    def decimated(self) -> bool:
        """Whether the drawn mesh has fewer triangles than the loaded one."""
        return len(self.faces) < self.source_triangles


def mesh_candidates(filename: str, package_dirs: Sequence[str]) -> list[Path]:
    """Every file Pinocchio may open for the URDF mesh ``filename`` (existing or not)."""
    folders = [*package_dirs, *(p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p)]
    if filename.startswith("file://"):
        return [Path(filename[len("file://"):])]
    for scheme in _SCHEMES:
        if filename.startswith(scheme):
            return [Path(d) / filename[len(scheme):] for d in folders]
    if Path(filename).is_absolute():
        return [Path(filename)]
    return [Path(d) / filename for d in folders]


def screen_mesh_files(urdf: str, package_dirs: Sequence[str], *, source: str,
                      max_bytes: int | None = None) -> None:
    """Refuse a URDF whose visual meshes name a non-regular or oversized file, before anything reads it.

    Args:
        urdf: The URDF text.
        package_dirs: The folders its ``package://`` and relative paths are resolved against.
        source: The model, for the error.
        max_bytes: The largest mesh file [bytes] (None: :data:`MAX_MESH_BYTES`).

    Raises:
        ModelFileError: A mesh file is a device, FIFO, socket or folder, or
            larger than ``max_bytes``; the reason names the mesh file.
    """
    limit = MAX_MESH_BYTES if max_bytes is None else max_bytes
    root = parse_xml(urdf, source=source)
    for mesh in root.iterfind(".//visual/geometry/mesh"):
        filename = (mesh.get("filename") or "").strip()
        for path in mesh_candidates(filename, package_dirs):
            if not os.path.lexists(path):
                continue
            problem = model_file_problem(path)
            if problem:
                reason = problem.replace("model file", "mesh file")
                if "regular file" not in reason:
                    reason += "; a mesh must be a regular file"
                raise ModelFileError(source, f"refused mesh {str(path)!r} (<mesh filename={filename!r}>): "
                                     + reason)
            size = os.stat(path).st_size
            if size > limit:
                raise ModelFileError(source, f"refused mesh {str(path)!r} (<mesh filename={filename!r}>): "
                                     f"it has {size} bytes, more than the {limit} a mesh may have")


def mesh_arrays(geometry: Any) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, 3) [m] and triangles (M, 3) of a loaded Pinocchio/coal ``BVHModel``."""
    vertices = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
    count = int(geometry.num_tris)
    faces = np.empty((count, 3), dtype=np.int64)
    for i in range(count):
        t = geometry.tri_indices(i)
        faces[i] = (t[0], t[1], t[2])
    return vertices, faces


def decimate(vertices: np.ndarray, faces: np.ndarray, *,
             max_triangles: int = DISPLAY_TRIANGLES) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_triangles`` triangles of the mesh, by vertex clustering on a cubic grid.

    Every vertex moves to the mean of the vertices in its grid cell;
    triangles left with fewer than three distinct vertices, and repeated
    ones, are dropped. The grid starts at 256 cells along the bounding box's
    longest side and coarsens by 15 % until the count fits, so the result
    depends on the mesh alone. A mesh that already fits is returned as it is.

    Args:
        vertices: (N, 3) positions [m].
        faces: (M, 3) vertex indices.
        max_triangles: The most triangles kept (>= 1).

    Returns:
        The vertices and faces kept (unused vertices removed).
    """
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) <= max_triangles:
        return vertices, faces
    lo = vertices.min(axis=0)
    span = float((vertices.max(axis=0) - lo).max()) or 1.0
    cells = 256.0
    while True:
        n = max(int(cells), 1)
        index = np.minimum(np.floor((vertices - lo) / span * n), n - 1).astype(np.int64)
        _, cluster = np.unique(index[:, 0] * (n * n) + index[:, 1] * n + index[:, 2], return_inverse=True)
        f = cluster.reshape(-1)[faces]
        f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
        _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
        f = f[np.sort(first)]
        if len(f) <= max_triangles or n == 1:
            break
        cells *= 0.85
    count = int(cluster.max()) + 1
    sums = np.zeros((count, 3))
    np.add.at(sums, cluster.reshape(-1), vertices)
    centres = sums / np.bincount(cluster.reshape(-1), minlength=count)[:, None]
    used, compact = np.unique(f, return_inverse=True)
    return centres[used], compact.reshape(-1, 3)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals (N, 3): area-weighted sums of the adjacent faces' normals ((0, 0, 1) if none)."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    face_normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    out = np.zeros_like(v)
    for k in range(3):
        np.add.at(out, f[:, k], face_normals)
    norm = np.linalg.norm(out, axis=1)
    out[norm == 0] = (0.0, 0.0, 1.0)
    norm[norm == 0] = 1.0
    result: np.ndarray = out / norm[:, None]
    return result


def display_mesh(geometry: Any, *, max_triangles: int = DISPLAY_TRIANGLES) -> TriangleMesh:
    """The mesh drawn for a loaded ``BVHModel``: decimated above ``max_triangles``, with normals."""
    vertices, faces = mesh_arrays(geometry)
    kept_v, kept_f = decimate(vertices, faces, max_triangles=max_triangles)
    arrays = (kept_v.astype(np.float32), kept_f.astype(np.uint32),
              vertex_normals(kept_v, kept_f).astype(np.float32))
    for a in arrays:
        a.setflags(write=False)
    return TriangleMesh(*arrays, source_triangles=len(faces))


def meshcat_geometry(mesh: TriangleMesh) -> Any:
    """The meshcat ``BufferGeometry`` of ``mesh`` (positions, normals, indices; imports meshcat)."""
    import meshcat.geometry as g

    class BufferMesh(g.TriangularMeshGeometry):  # type: ignore[misc]
        def lower(self, object_data: Any) -> dict[str, Any]:
            data: dict[str, Any] = super().lower(object_data)
            data["data"]["attributes"]["normal"] = g.pack_numpy_array(np.ascontiguousarray(mesh.normals.T))
            return data

    return BufferMesh(mesh.vertices, mesh.faces)


def decimated_meshes(shapes: Sequence[Any]) -> dict[str, tuple[int, int]]:
    """The mesh files of ``shapes`` drawn decimated: ``{file: (triangles loaded, triangles drawn)}``."""
    return {s.mesh_file: (s.mesh.source_triangles, len(s.mesh.faces))
            for s in shapes if s.mesh is not None and s.mesh.decimated}
