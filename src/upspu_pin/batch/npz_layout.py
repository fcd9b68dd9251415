"""An NPZ file laid out before it is written, so that each worker writes its chunks' bytes in place.

An NPZ is a zip of ``.npy`` members (here stored, uncompressed, with ZIP64
records, as ``zipfile`` writes with ``force_zip64=True``). A streamed sweep
knows every array's key, dtype, row shape and number of rows before its
first chunk (a sweep of no pose gives them), hence the size of every member
and the offset of every chunk's bytes in the final file (:meth:`NpzLayout.plan`).
So the worker that computed a chunk writes its rows straight into the file
at their offsets (:func:`pwrite_all`, which releases the GIL) and takes
their CRC-32 (``zlib.crc32``, which releases it too); the consumer only
joins those in chunk order (:class:`Crc32`: zlib's ``crc32_combine``, a few
microseconds a chunk), and at the end the
local headers, the small members after the arrays and the central directory
are written (:func:`finish`). Nothing is spooled or copied twice.
"""

from __future__ import annotations

import errno
import functools
import io
import os
import struct
import time
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

#: The zip version a ZIP64 member needs (4.5).
_ZIP64_VERSION = 45
#: A local header's ZIP64 extra field: id, size, then the uncompressed and compressed sizes.
_LOCAL_EXTRA = 4 + 16
_LIMIT = 0xFFFFFFFF


@dataclass(frozen=True)
class Member:
    """One ``.npy`` member of the file.

    Attributes:
        name: Its name in the zip (``"<key>.npy"``).
        header_offset: Where its local header starts.
        npy_header: The ``.npy`` header (format 1.0) of the whole array.
        row_bytes: Bytes of one pose's row.
        size: Bytes of the member (``.npy`` header and rows).
    """

    name: str
    header_offset: int
    npy_header: bytes
    row_bytes: int
    size: int

    @property
    def data_offset(self) -> int:
        """Where the member's bytes (its ``.npy`` header) start."""
        return self.header_offset + 30 + len(self.name.encode("ascii")) + _LOCAL_EXTRA

    def rows_offset(self, start: int) -> int:
        """Where the row of pose ``start`` starts."""
        return self.data_offset + len(self.npy_header) + start * self.row_bytes


@dataclass(frozen=True)
class NpzLayout:
    """Where every array member of the file lies.

    Attributes:
        members: By array key, in the file's order.
        end: Where the members after the arrays start.
        date_time: The members' modification time (as ``zipfile.ZipInfo`` takes it).
    """

    members: dict[str, Member]
    end: int
    date_time: tuple[int, int, int, int, int, int]

    @classmethod
    def plan(cls, template: Mapping[str, np.ndarray], count: int) -> NpzLayout:
        """The layout of ``count`` rows of each array of ``template`` (its rows' shapes and dtypes)."""
        members, offset = {}, 0
        for key, array in template.items():
            header = np.lib.format.header_data_from_array_1_0(np.ascontiguousarray(array))
            header["shape"] = (count, *array.shape[1:])
            buffer = io.BytesIO()
            np.lib.format.write_array_header_1_0(buffer, header)
            row = array.dtype.itemsize * int(np.prod(array.shape[1:], dtype=np.int64))
            member = Member(f"{key}.npy", offset, buffer.getvalue(), row,
                            len(buffer.getvalue()) + count * row)
            members[key] = member
            offset = member.data_offset + member.size
        now = time.localtime()
        stamp = (max(now.tm_year, 1980), now.tm_mon, now.tm_mday, now.tm_hour, now.tm_min, now.tm_sec)
        return cls(members, offset, stamp)


#: CRC-32's reflected polynomial.
_POLY = 0xEDB88320


def _multiply(a: int, b: int) -> int:
    """a(x) b(x) modulo the CRC-32 polynomial (zlib's ``multmodp``; ``a`` not 0)."""
    m, p = 1 << 31, 0
    while True:
        if a & m:
            p ^= b
            if not a & (m - 1):
                return p
        m >>= 1
        b = (b >> 1) ^ _POLY if b & 1 else b >> 1


@functools.cache
def _powers() -> tuple[int, ...]:
    """x^(2^k) modulo the polynomial, k = 0 .. 63."""
    square = 1 << 30  # x^1
    powers = [square]
    for _ in range(63):
        square = _multiply(square, square)
        powers.append(square)
    return tuple(powers)


def _shift(length: int) -> int:
    """x^(8 length) modulo the polynomial: what ``length`` more bytes do to a CRC (zlib's ``x2nmodp``)."""
    p, powers = 1 << 31, _powers()  # x^0
    k = 3
    while length:
        if length & 1:
            p = _multiply(powers[k], p)
        length >>= 1
        k += 1
    return p


@functools.lru_cache(maxsize=256)
def _nibble_tables(length: int) -> tuple[tuple[int, ...], ...]:
    """The product by :func:`_shift` ``(length)`` as 8 tables of 16, one per 4 bits of a CRC.

    The product is linear in the CRC (over GF(2)), so it is the XOR of the
    products of the CRC's eight nibbles, each looked up. Bit p of a CRC stands
    for x^(31 - p); the products by x^i are the shift times x, i times (one
    step each), and a table's entries are XORs of those.
    """
    by_power = []  # shift x^i, i = 0 .. 31
    v = _shift(length)
    for _ in range(32):
        by_power.append(v)
        v = (v >> 1) ^ _POLY if v & 1 else v >> 1
    tables = []
    for k in range(8):
        table = [0] * 16
        for nibble in range(1, 16):
            low = nibble & -nibble
            table[nibble] = table[nibble ^ low] ^ by_power[31 - (4 * k + low.bit_length() - 1)]
        tables.append(tuple(table))
    return tuple(tables)


class Crc32:
    """The CRC-32 of bytes given in parts, each part's CRC taken elsewhere (a worker).

    ``crc.join(part_crc, part_length)`` is zlib's ``crc32_combine``: the CRC
    of the bytes so far followed by the part. The product of a length is
    tabulated once per process (:func:`_nibble_tables`, some 0.1 ms), so a
    chunk costs eight lookups (the consumer of a stream joins every member of
    every chunk, holding the GIL; the 32-step product took some 30 us).
    """

    def __init__(self, crc: int = 0) -> None:
        self.value = crc

    def join(self, crc: int, length: int) -> None:
        """Append a part of ``length`` bytes whose own CRC-32 is ``crc``."""
        if length:
            t, v = _nibble_tables(length), self.value
            self.value = (t[0][v & 15] ^ t[1][v >> 4 & 15] ^ t[2][v >> 8 & 15] ^ t[3][v >> 12 & 15]
                          ^ t[4][v >> 16 & 15] ^ t[5][v >> 20 & 15] ^ t[6][v >> 24 & 15]
                          ^ t[7][v >> 28 & 15] ^ crc)


def reserve(fd: int, layout: NpzLayout) -> None:
    """Allocate the file's blocks for the members' bytes, ``[0, layout.end)``, before any is written.

    The workers' writes then fill allocated blocks: on this project's ext4 VM a
    96 MB file written in 3 MB ``pwrite`` calls took 5.1 GB/s so (the allocation
    included), against 3.3 GB/s into a file that grows. A full disk fails here, before
    the first chunk is computed. A file system without ``fallocate`` is written as before.

    Raises:
        OSError: The space cannot be allocated (``ENOSPC``, for example).
    """
    if layout.end <= 0 or not hasattr(os, "posix_fallocate"):
        return
    try:
        os.posix_fallocate(fd, 0, layout.end)
    except OSError as exc:
        if exc.errno not in (errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
            raise


def pwrite_all(fd: int, data: bytes | memoryview, offset: int) -> None:
    """Write all of ``data`` at ``offset`` of the file ``fd`` (``os.pwrite`` may write less)."""
    view = memoryview(data).cast("B")
    while len(view):
        done = os.pwrite(fd, view, offset)
        view, offset = view[done:], offset + done


def finish(fd: int, layout: NpzLayout, crcs: Mapping[str, int],
           extra: Mapping[str, np.ndarray]) -> None:
    """Write the local headers (with the members' CRC-32), the ``extra`` members and the directory.

    Args:
        fd: The file, whose member bytes are all written.
        layout: Its layout.
        crcs: The CRC-32 of each array member's bytes, by key.
        extra: Small arrays written as members after the arrays (``np.save`` each).
    """
    entries = []
    for key, member in layout.members.items():
        info = _info(member.name, member.size, crcs[key], layout.date_time)
        pwrite_all(fd, info.FileHeader(zip64=True), member.header_offset)
        entries.append((info, member.header_offset))
    offset = layout.end
    for key, value in extra.items():
        buffer = io.BytesIO()
        np.save(buffer, value)
        data = buffer.getvalue()
        info = _info(f"{key}.npy", len(data), zlib.crc32(data), layout.date_time)
        header = info.FileHeader(zip64=True)
        pwrite_all(fd, header + data, offset)
        entries.append((info, offset))
        offset += len(header) + len(data)
    directory = b"".join(_central(info, at) for info, at in entries)
    pwrite_all(fd, directory + _end_records(len(entries), len(directory), offset), offset)


def _info(name: str, size: int, crc: int, date_time: tuple[int, int, int, int, int, int]) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=date_time)
    info.compress_type = zipfile.ZIP_STORED
    info.file_size = info.compress_size = size
    info.CRC = crc
    info.create_version = info.extract_version = _ZIP64_VERSION
    info.external_attr = 0o600 << 16
    return info


def _central(info: zipfile.ZipInfo, offset: int) -> bytes:
    """The central directory entry of ``info``, its local header at ``offset``; sizes and offset in ZIP64."""
    dt = info.date_time
    dosdate = (dt[0] - 1980) << 9 | dt[1] << 5 | dt[2]
    dostime = dt[3] << 11 | dt[4] << 5 | (dt[5] // 2)
    extra = struct.pack("<HHQQQ", 1, 24, info.file_size, info.compress_size, offset)
    name = info.filename.encode("ascii")
    return struct.pack("<4s4B4HL2L5H2L", b"PK\x01\x02", _ZIP64_VERSION, 3, _ZIP64_VERSION, 0, 0,
                       zipfile.ZIP_STORED, dostime, dosdate, info.CRC, _LIMIT, _LIMIT, len(name),
                       len(extra), 0, 0, 0, info.external_attr, _LIMIT) + name + extra


def _end_records(entries: int, size: int, offset: int) -> bytes:
    """The ZIP64 end of central directory record and locator, then the end record."""
    at = offset + size
    zip64 = struct.pack("<4sQ2H2L4Q", b"PK\x06\x06", 44, _ZIP64_VERSION, _ZIP64_VERSION, 0, 0,
                        entries, entries, size, offset)
    locator = struct.pack("<4sLQL", b"PK\x06\x07", 0, at, 1)
    end = struct.pack("<4s4H2LH", b"PK\x05\x06", 0, 0, min(entries, 0xFFFF), min(entries, 0xFFFF),
                      min(size, _LIMIT), min(offset, _LIMIT), 0)
    return zip64 + locator + end
