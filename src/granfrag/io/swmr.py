"""Opening results.h5 for appending in place with HDF5's single-writer/multiple-reader mode (SWMR),
and making a file whose writer was killed openable again.

Under SWMR (HDF5 1.10 and later; "Single Writer/Multiple Reader (SWMR) User's Guide", The HDF
Group) the library writes the file's metadata in an order such that the file on disk is
consistent at every moment for a reader, so a writer killed at any moment (kill -9 included)
leaves a file that opens and holds every dataset as of its last flush.  Such a file keeps the
superblock's "open for writing" flags set: a reader in SWMR mode opens it as it is
(:func:`open_read`); :func:`clear_status_flags` clears them (what ``h5clear -s --increment``
does) so that any reader, and the next writer, open it.

The superblock of version 2 or 3 (HDF5 File Format Specification, section II.A) is: the signature
(8 bytes), version, size of offsets O, size of lengths, the file consistency flags, the base
address, superblock extension address, end-of-file address and root group header address (O
bytes each), and a Jenkins lookup3 checksum of the bytes before it.
"""
from __future__ import annotations

import struct
from pathlib import Path

import h5py

SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _fapl() -> h5py.h5p.PropFAID:
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_libver_bounds(h5py.h5f.LIBVER_LATEST, h5py.h5f.LIBVER_LATEST)
    # no lock: a reader holding the file open must never stop the run from writing on
    fapl.set_file_locking(False, True)
    return fapl


def open_write(path) -> h5py.File:
    """``path`` (written with ``libver="latest"``) open for appending in SWMR mode: datasets may
    grow and change, no object may be added or removed."""
    fid = h5py.h5f.open(str(path).encode(), h5py.h5f.ACC_RDWR | h5py.h5f.ACC_SWMR_WRITE, _fapl())
    return h5py.File(fid)


def open_read(path) -> h5py.File:
    """``path`` open for reading: in SWMR mode (so also while it is written, or after its writer
    was killed), else, for a file of an older layout, plainly."""
    try:
        return h5py.File(path, "r", swmr=True, locking=False)
    except OSError:
        return h5py.File(path, "r", locking=False)


def _rot(x: int, k: int) -> int:
    return ((x << k) | (x >> (32 - k))) & 0xFFFFFFFF


def lookup3(data: bytes, initval: int = 0) -> int:
    """Bob Jenkins' lookup3 ``hashlittle`` of ``data`` (the checksum of HDF5's metadata)."""
    length = len(data)
    a = b = c = (0xDEADBEEF + length + initval) & 0xFFFFFFFF
    k = 0
    m = 0xFFFFFFFF
    while length - k > 12:
        x, y, z = struct.unpack_from("<III", data, k)
        a, b, c = (a + x) & m, (b + y) & m, (c + z) & m
        a = (a - c) & m; a ^= _rot(c, 4); c = (c + b) & m  # noqa: E702 - the mix, as published
        b = (b - a) & m; b ^= _rot(a, 6); a = (a + c) & m  # noqa: E702
        c = (c - b) & m; c ^= _rot(b, 8); b = (b + a) & m  # noqa: E702
        a = (a - c) & m; a ^= _rot(c, 16); c = (c + b) & m  # noqa: E702
        b = (b - a) & m; b ^= _rot(a, 19); a = (a + c) & m  # noqa: E702
        c = (c - b) & m; c ^= _rot(b, 4); b = (b + a) & m  # noqa: E702
        k += 12
    if length == k:
        return c
    tail = data[k:] + bytes(12 - (length - k))
    x, y, z = struct.unpack("<III", tail)
    a, b, c = (a + x) & m, (b + y) & m, (c + z) & m
    c ^= b; c = (c - _rot(b, 14)) & m  # noqa: E702 - the final mix
    a ^= c; a = (a - _rot(c, 11)) & m  # noqa: E702
    b ^= a; b = (b - _rot(a, 25)) & m  # noqa: E702
    c ^= b; c = (c - _rot(b, 16)) & m  # noqa: E702
    a ^= c; a = (a - _rot(c, 4)) & m  # noqa: E702
    b ^= a; b = (b - _rot(a, 14)) & m  # noqa: E702
    c ^= b; c = (c - _rot(b, 24)) & m  # noqa: E702
    return c


def status_flags(path) -> int:
    """The file consistency flags of ``path``'s superblock (0: closed cleanly)."""
    with open(path, "rb") as fh:
        head = fh.read(12)
    if head[:8] != SIGNATURE or head[8] not in (2, 3):
        return 0
    return head[11]


def clear_status_flags(path) -> bool:
    """Clear the "open for writing" flags a killed writer left in ``path``'s superblock and raise
    its end-of-file address to the file's size (so that nothing written is overwritten later);
    returns False when there was nothing to clear.  One write of the superblock's bytes."""
    path = Path(path)
    with open(path, "r+b") as fh:
        head = fh.read(12)
        if head[:8] != SIGNATURE or head[8] not in (2, 3) or head[11] == 0:
            return False
        size = head[9]
        fmt = {4: "<I", 8: "<Q"}[size]
        body = bytearray(head + fh.read(4 * size))
        eof_at = 12 + 2 * size
        stored = struct.unpack_from(fmt, body, eof_at)[0]
        actual = path.stat().st_size
        struct.pack_into(fmt, body, eof_at, max(stored, actual))
        body[11] = 0
        fh.seek(0)
        fh.write(bytes(body) + struct.pack("<I", lookup3(bytes(body))))
    return True
