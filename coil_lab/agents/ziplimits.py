"""Zip archives read within limits: the central directory's size and entry count are checked before
:mod:`zipfile` parses it, and members are read in chunks with the decompressed bytes counted as they
stream, so neither a huge directory nor a deflate bomb can take more memory than the limit.

Used for the SB3 model zip, the ``policy.pth`` archive inside it and BC ``.skops`` files. Errors are
:class:`ZipLimitError` (a ``ValueError``) with a one-line reason; callers add the file name.
"""

from __future__ import annotations

import struct
import zipfile

CHUNK = 1 << 20


class ZipLimitError(ValueError):
    """An archive beyond a limit (one that is no zip at all raises :class:`zipfile.BadZipFile`)."""


def _end_record(fh) -> tuple[int, int]:
    """(entries, central directory bytes) from the end-of-central-directory record zipfile itself reads."""
    end = getattr(zipfile, "_EndRecData", None)
    if end is not None:
        rec = end(fh)
        if not rec:
            raise zipfile.BadZipFile("no end-of-central-directory record")
        return int(rec[zipfile._ECD_ENTRIES_TOTAL]), int(rec[zipfile._ECD_SIZE])
    fh.seek(0, 2)  # pragma: no cover - a Python without the private helper: the plain record only
    size = fh.tell()
    fh.seek(max(0, size - 65557))
    tail = fh.read()
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < 22:
        raise zipfile.BadZipFile("no end-of-central-directory record")
    _, _, _, _, entries, cd_size, _, _ = struct.unpack("<4s4H2LH", tail[at:at + 22])
    return entries, cd_size


def open_zip(fh, max_entries: int, max_directory: int) -> zipfile.ZipFile:
    """``zipfile.ZipFile(fh)`` once the directory it would parse is within the limits."""
    entries, cd_size = _end_record(fh)
    if entries > max_entries:
        raise ZipLimitError(f"the archive lists {entries} members; at most {max_entries} are read")
    if cd_size > max_directory:
        raise ZipLimitError(f"the archive's directory is {cd_size} bytes; at most {max_directory} are read")
    fh.seek(0)
    zf = zipfile.ZipFile(fh)
    if len(zf.infolist()) > max_entries:  # the record may understate what the directory holds
        zf.close()
        raise ZipLimitError(f"the archive holds more than {max_entries} members")
    return zf


def check_members(zf: zipfile.ZipFile, limits: dict, default: int, total: int, stored_only: bool = False) -> None:
    """Every member's declared size within its limit (``limits[name]`` or ``default``), the sum within
    ``total``, no encryption, and with ``stored_only`` no compression (torch writes archives stored)."""
    seen = 0
    for info in zf.infolist():
        if info.flag_bits & 0x1:
            raise ZipLimitError(f"member {info.filename!r} is encrypted")
        if stored_only and (info.compress_type != zipfile.ZIP_STORED or info.compress_size != info.file_size):
            raise ZipLimitError(f"member {info.filename!r} is compressed (method {info.compress_type}); this "
                                "archive is written uncompressed")
        limit = limits.get(info.filename, default)
        if info.file_size > limit:
            raise ZipLimitError(f"member {info.filename!r} is {info.file_size} bytes uncompressed; at most "
                                f"{limit} are read")
        seen += info.file_size
        if seen > total:
            raise ZipLimitError(f"the members come to more than {total} bytes uncompressed; at most {total} "
                                "are read")


def read_member(zf: zipfile.ZipFile, name: str, limit: int) -> bytes:
    """A member's bytes, decompressed chunk by chunk and counted: more than ``limit`` is refused as
    soon as it streams past (the header's size may lie)."""
    parts, got = [], 0
    with zf.open(name) as fh:
        while True:
            chunk = fh.read(min(CHUNK, limit + 1 - got))
            if not chunk:
                break
            got += len(chunk)
            if got > limit:
                raise ZipLimitError(f"member {name!r} decompresses to more than {limit} bytes")
            parts.append(chunk)
    return b"".join(parts)
