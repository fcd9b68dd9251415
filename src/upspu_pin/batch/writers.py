"""Writing a streamed sweep to disk chunk by chunk: CSV, NPZ or a Zarr store, in bounded memory.

Each writer consumes a :class:`~upspu_pin.batch.stream.ChunkStream` and keeps
nothing of a chunk once it is written, so peak memory does not grow with the
number of poses. What is written equals what the in-memory writers of
:mod:`upspu_pin.batch.export` write for the whole :class:`SweepResult`:

* CSV (``.csv``): the header, then each chunk's rows appended, through one
  atomic file (:mod:`upspu_pin.io.atomic`);
* NPZ (``.npz``): a zip (stored, ZIP64) of one ``.npy`` member per array (a
  :mod:`numpy.lib.format` header for the final shape, then every chunk's
  rows), laid out before the first chunk (:mod:`upspu_pin.batch.npz_layout`),
  so that the worker that computed a chunk writes its rows in place, in the
  temporary file of one atomic write; ``numpy.load`` reads it like the output
  of ``numpy.savez``;
* Zarr (a folder ending in ``.zarr``, the ``zarr`` extra): a group with one
  chunked array per key, with the dimension names, coordinates and units of
  :meth:`SweepResult.to_xarray` (:mod:`upspu_pin.batch.labels`; a grid's
  arrays have one dimension per axis, chunked in blocks of whole rows), and
  the labels in its attributes; written to a hidden folder beside the
  destination that takes its place at the end
  (:func:`upspu_pin.io.atomic.atomic_folder`), so a reader sees the old store
  or the new one. ``xarray.open_zarr`` gives the labelled dataset; ``zarr.open``
  (and Dask's ``from_zarr``) read the arrays. Only a
  store this writer wrote (:func:`zarr_store_problem`) or an empty folder is
  replaced; a link is followed to its target; anything else is refused
  untouched.

The staging folder is named and locked as the temporary files
of atomic writes (:mod:`upspu_pin.io.tempname`): those a killed writer left
are removed by the next write to the same destination.

The Zarr layout (:func:`zarr_layout`: array names, dtypes, shapes, chunks,
attributes), the writing of one chunk's region (:func:`write_zarr_chunk`) and
the staging folder (:func:`staged_folder`) are defined here once; the same
store written by the tasks of a Dask cluster (:mod:`upspu_pin.batch.cluster`)
uses them.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import threading
import warnings
import zlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import ModuleType
from typing import IO, Any

import numpy as np

from upspu_pin.batch.export import METADATA_KEYS, csv_header, metadata, write_csv_rows
from upspu_pin.batch.grid import GridBlocks
from upspu_pin.batch.labels import layout
from upspu_pin.batch.npz_layout import Crc32, NpzLayout, finish, pwrite_all, reserve
from upspu_pin.batch.result import SweepResult
from upspu_pin.batch.stream import ChunkStream
from upspu_pin.errors import MissingDependencyError, OutputError
from upspu_pin.io.atomic import atomic_folder, atomic_write_with
from upspu_pin.io.target import os_reason, resolve_folder

#: File name endings of the streamed outputs.
SUFFIXES = (".csv", ".npz", ".zarr")
#: The root metadata document of a Zarr (v3) store.
ZARR_METADATA = "zarr.json"
#: What :func:`staged_folder` may replace, in words.
ZARR_ACCEPTED = ("a Zarr store written by upspu-pin (a folder whose zarr.json is a zarr v3 group "
                 "with the sweep's attributes, and which holds only its arrays)")
#: The most bytes of a ``zarr.json`` read to recognise a store.
_METADATA_MAX = 1 << 20


class WriteSummary:
    """Counts over the poses written (the CLI's summary line), gathered chunk by chunk.

    Attributes:
        poses: Poses.
        valid: Valid poses.
        singular: Singular poses.
        out_of_limits: Poses outside a joint limit, a stroke or the U limits.
    """

    def __init__(self) -> None:
        self.poses = self.valid = self.singular = self.out_of_limits = 0

    def add(self, chunk: SweepResult) -> None:
        """Count one chunk."""
        self.poses += len(chunk)
        self.valid += int(chunk.valid.sum())
        self.singular += int(chunk.singular.sum())
        self.out_of_limits += int((chunk.outside_joint_limits | chunk.outside_strokes
                                   | chunk.outside_u_limits).sum())

    @classmethod
    def of(cls, chunk: SweepResult) -> WriteSummary:
        """The counts of one chunk."""
        summary = cls()
        summary.add(chunk)
        return summary

    def merge(self, other: WriteSummary) -> None:
        """Add the counts of ``other`` (the summary of other chunks)."""
        self.poses += other.poses
        self.valid += other.valid
        self.singular += other.singular
        self.out_of_limits += other.out_of_limits


def write_stream(stream: ChunkStream, path: str | os.PathLike[str]) -> WriteSummary:
    """Compute ``stream`` and write it to ``path`` (by its ending: ``.csv``, ``.npz`` or ``.zarr``).

    Raises:
        OutputError: ``path`` cannot be written, or has another ending.
        MissingDependencyError: A ``.zarr`` store without zarr installed.
    """
    name = os.fspath(path)
    if name.endswith(".csv"):
        return write_csv_stream(stream, name)
    if name.endswith(".npz"):
        return write_npz_stream(stream, name)
    if name.rstrip("/").endswith(".zarr"):
        return write_zarr_stream(stream, name.rstrip("/"))
    raise OutputError(name, "the name must end in " + ", ".join(SUFFIXES))


def write_csv_stream(stream: ChunkStream, path: str | os.PathLike[str]) -> WriteSummary:
    """The CSV of :func:`upspu_pin.batch.export.write_csv`, chunk by chunk."""
    summary = WriteSummary()

    def writer(handle: IO[bytes]) -> None:
        for i, chunk in enumerate(stream):
            if i == 0:
                handle.write(csv_header(chunk))
            write_csv_rows(chunk, handle)
            summary.add(chunk)
        if stream.count == 0:
            handle.write(csv_header(_empty(stream)))

    atomic_write_with(path, writer)
    return summary


def write_npz_stream(stream: ChunkStream, path: str | os.PathLike[str]) -> WriteSummary:
    """The NPZ of :func:`upspu_pin.batch.export.write_npz`, chunk by chunk (see the module).

    The file is laid out first (:class:`~upspu_pin.batch.npz_layout.NpzLayout`):
    each worker writes the rows of the chunk it computed at their place in the
    temporary file of the atomic write and takes their CRC-32; this thread joins
    the CRC-32s in chunk order; then the headers and the directory are written.
    """
    summary = WriteSummary()
    template = _empty(stream)
    plan = NpzLayout.plan(template.as_arrays(), stream.count)

    def writer(handle: IO[bytes]) -> None:
        handle.flush()
        fd = handle.fileno()
        reserve(fd, plan)
        crcs = {}
        for key, member in plan.members.items():
            pwrite_all(fd, member.npy_header, member.data_offset)
            crcs[key] = Crc32(zlib.crc32(member.npy_header))

        def write(start: int, chunk: SweepResult) -> tuple[WriteSummary, dict[str, tuple[int, int]]]:
            written = {}
            for key, array in chunk.as_arrays().items():  # in the worker: the chunk's rows of the file
                rows = np.ascontiguousarray(array)
                pwrite_all(fd, rows.data, plan.members[key].rows_offset(start))
                written[key] = (zlib.crc32(rows.data), rows.nbytes)  # both release the GIL
            return WriteSummary.of(chunk), written

        with contextlib.closing(stream.map_chunks(write, keeps_chunk=False)) as parts:  # written now
            for part, written in parts:
                sizes = {key: length for key, (_, length) in written.items()}
                if sizes != {key: part.poses * m.row_bytes for key, m in plan.members.items()}:
                    # a chunk whose arrays are not the template's would leave zeros in the file
                    raise OutputError(os.fspath(path), "a chunk's arrays do not fit the file's layout "
                                      f"(poses {summary.poses}:{summary.poses + part.poses})")
                for key, (crc, length) in written.items():
                    crcs[key].join(crc, length)
                summary.merge(part)
        finish(fd, plan, {key: crc.value for key, crc in crcs.items()}, metadata(template))

    atomic_write_with(path, writer)
    return summary


def write_zarr_stream(stream: ChunkStream, path: str | os.PathLike[str]) -> WriteSummary:
    """A Zarr store (a folder) of the arrays of ``as_arrays()``, chunk by chunk (see the module).

    Raises:
        MissingDependencyError: zarr is not installed (the ``zarr`` extra).
        OutputError: The store cannot be written.
    """
    zarr = zarr_module()
    summary = WriteSummary()
    with staged_folder(path) as tmp:
        arrays = zarr_layout(zarr.open_group(str(tmp), mode="w"), stream)
        blocks = stream.blocks

        def write(start: int, chunk: SweepResult) -> WriteSummary:
            write_zarr_chunk(arrays, start, chunk, blocks=blocks)  # in the worker: a chunk of its own
            return WriteSummary.of(chunk)

        for part in stream.map_chunks(write, stream.store_bounds(), keeps_chunk=False):
            summary.merge(part)
    return summary


def zarr_module() -> ModuleType:
    """The ``zarr`` module.

    Raises:
        MissingDependencyError: zarr is not installed (the ``zarr`` extra).
    """
    try:
        import zarr
    except ImportError as exc:
        raise MissingDependencyError("zarr", "zarr", "a .zarr output") from exc
    return zarr


def zarr_layout(group: Any, stream: ChunkStream) -> dict[str, Any]:
    """Create the arrays, coordinates and attributes of the store of ``stream`` in the Zarr ``group``.

    The labels of :func:`upspu_pin.batch.labels.layout`, those of
    :meth:`SweepResult.to_xarray`: one array per key of ``as_arrays()`` (for a
    grid, all but ``q``, whose values are the axes' coordinates) with its
    ``dimension_names``, ``units`` and ``long_name``, shaped over all the
    stream's poses (a grid: one dimension per axis); the coordinate arrays,
    written here; the axis labels, units, ``k``, ``c``, frame and models in the
    group's attributes; then the metadata consolidated into the root
    ``zarr.json``, so that ``xarray.open_zarr`` reads it in one go. The arrays
    are chunked by the chunks of :meth:`ChunkStream.store_bounds` (a grid's
    blocks of whole rows, else the sweep's chunk size), so the writer of one of
    them writes one whole Zarr chunk, and no two writers share one.

    Returns:
        The data arrays, by key, left empty (:func:`write_zarr_chunk` fills them).
    """
    template = _empty(stream)
    labels = layout(template, grid=stream.grid, count=stream.count)
    blocks = stream.blocks
    pose_chunks = blocks.chunks if blocks is not None else (stream.chunk_size,)
    shapes = template.as_arrays()
    arrays = {}
    for variable in labels.variables:
        tail = shapes[variable.name].shape[1:]
        arrays[variable.name] = group.create_array(
            variable.name, shape=labels.pose_shape + tail, dtype=shapes[variable.name].dtype,
            chunks=pose_chunks + tail, fill_value=None, dimension_names=labels.pose_dims + variable.dims,
            attributes=variable.attrs)
    for coord in labels.coords:
        values = np.asarray(coord.values)
        array = group.create_array(coord.name, shape=values.shape, dtype=str if values.dtype.kind == "U"
                                   else values.dtype, fill_value=None, dimension_names=coord.dims,
                                   attributes=coord.attrs)
        array[...] = values
    group.attrs.update(labels.attrs)
    _consolidate(group)
    return arrays


_CONSOLIDATE_LOCK = threading.Lock()


def _consolidate(group: Any) -> None:
    """Consolidate the metadata of the store of ``group`` into its root ``zarr.json``.

    zarr warns that consolidated metadata is not part of the zarr v3
    specification yet; xarray reads it (and warns without it). The warning is
    silenced for this call only; the lock keeps two sweeps from restoring each
    other's warning filters.
    """
    zarr = zarr_module()
    with _CONSOLIDATE_LOCK, warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Consolidated metadata is currently not part")
        zarr.consolidate_metadata(group.store)


def open_zarr_arrays(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The arrays, by key, of the store at ``path`` laid out by :func:`zarr_layout`, to write.

    The coordinates are among them (written by the layout); :func:`write_zarr_chunk`
    writes the data arrays only.
    """
    return dict(zarr_module().open_group(os.fspath(path), mode="r+").arrays())


def write_zarr_chunk(arrays: Mapping[str, Any], start: int, chunk: SweepResult, *,
                     blocks: GridBlocks | None = None) -> None:
    """Write ``chunk``, the results of the poses ``start:start + len(chunk)``, into ``arrays``.

    With the ``blocks`` of a grid, the poses are one block (of
    :meth:`ChunkStream.store_bounds`) and fill its box of the grid; ``q`` is
    not stored (the coordinates are the grid's axes).
    """
    stop = start + len(chunk)
    region = blocks.region(start, stop) if blocks is not None else (slice(start, stop),)
    sizes = tuple(r.stop - r.start for r in region)
    for key, array in chunk.as_arrays().items():
        if blocks is not None and key == "q":
            continue
        arrays[key][region] = array.reshape(sizes + array.shape[1:])


@contextlib.contextmanager
def staged_folder(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A new hidden folder beside ``path``, put in its place when the block ends well.

    :func:`upspu_pin.io.atomic.atomic_folder` with the rule of this writer:
    an existing ``path`` is replaced only if it is a Zarr store this writer
    wrote (:func:`zarr_store_problem`) or an empty folder; a link is followed.

    Raises:
        OutputError: ``path`` is something else (nothing is touched), or the
            folder cannot be made or renamed (or the block raised an OSError).
    """
    with atomic_folder(path, problem=zarr_store_problem, accepted=ZARR_ACCEPTED) as tmp:
        yield tmp


def check_zarr_output(path: str | os.PathLike[str]) -> None:
    """Refuse ``path`` now if :func:`staged_folder` would (before a cluster is started, say).

    Raises:
        OutputError: ``path`` may not be replaced by a Zarr store.
    """
    resolve_folder(path, problem=zarr_store_problem, accepted=ZARR_ACCEPTED)


def zarr_store_problem(folder: Path) -> str | None:
    """Why the non-empty ``folder`` is not a Zarr store of this writer, or None if it is one.

    A store of this writer has a ``zarr.json`` at its root that is a zarr v3
    group with the attributes of :func:`~upspu_pin.batch.export.metadata`, and
    holds nothing but arrays: folders with their own ``zarr.json`` and their
    chunks (``c/`` and folders and files named by numbers below it). Nothing
    is followed (a link is foreign) and only ``zarr.json`` files are read
    (at most 1 MB each).
    """
    try:
        return _store_problem(folder)
    except OSError as exc:
        return f"it cannot be read to check that it is a Zarr store ({os_reason(exc)})"


def _store_problem(folder: Path) -> str | None:
    root = _zarr_json(folder / ZARR_METADATA)
    if isinstance(root, str):
        names = sorted(os.listdir(folder))
        shown = ", ".join(repr(name) for name in names[:3]) + (", ..." if len(names) > 3 else "")
        return f"{root}; it holds {shown}"
    wanted = set(METADATA_KEYS)
    attrs = root.get("attributes")
    if root.get("zarr_format") != 3 or root.get("node_type") != "group" or not (
            isinstance(attrs, dict) and wanted <= set(attrs)):
        return f"its {ZARR_METADATA} is not that of a sweep's Zarr store"
    for entry in sorted(os.listdir(folder)):
        if entry == ZARR_METADATA:
            continue
        node = folder / entry
        array = _zarr_json(node / ZARR_METADATA) if _is_folder(node) else f"it holds {entry!r}"
        if isinstance(array, str) or array.get("node_type") != "array":
            return f"it holds {entry!r}, which is not an array of a Zarr store"
        for name in sorted(os.listdir(node)):
            if name == ZARR_METADATA:
                continue
            foreign = _foreign_chunk(node / name) if name == "c" else f"{entry}/{name}"
            if foreign is not None:
                return f"it holds {foreign!r}, which a Zarr store does not"
    return None


def _is_folder(path: Path) -> bool:
    """A real folder (not a link to one)."""
    try:
        return stat.S_ISDIR(os.lstat(path).st_mode)
    except OSError:
        return False


def _zarr_json(path: Path) -> dict[str, Any] | str:
    """The parsed metadata document ``path``, or why it is not one (never follows a link)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return f"it has no {ZARR_METADATA} (a Zarr store's metadata)"
    with os.fdopen(fd, "rb") as handle:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return f"its {ZARR_METADATA} is not a regular file"
        text = handle.read(_METADATA_MAX + 1)
    try:
        document = json.loads(text) if len(text) <= _METADATA_MAX else None
    except ValueError:
        document = None
    if not isinstance(document, dict):
        return f"its {ZARR_METADATA} is not a Zarr store's metadata"
    return document


def _foreign_chunk(top: Path) -> str | None:
    """The first entry under an array's ``c/`` that is not a chunk (a folder or file named by a number)."""
    pending = [top]
    while pending:
        folder = pending.pop()
        if not _is_folder(folder):
            return str(folder)
        for name in os.listdir(folder):
            path = folder / name
            kind = os.lstat(path).st_mode
            if not name.isdigit() or not (stat.S_ISDIR(kind) or stat.S_ISREG(kind)):
                return str(path.relative_to(top.parent.parent))
            if stat.S_ISDIR(kind):
                pending.append(path)
    return None


def _empty(stream: ChunkStream) -> SweepResult:
    """A sweep of no pose, for the labels and shapes of an empty stream."""
    from upspu_pin.batch.poses import assemble

    out = stream.pipeline.allocate(0)
    return assemble(stream.robot, stream.pipeline, np.empty((0, stream.robot.n)), out)
