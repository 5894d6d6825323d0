"""The bytes of an mcap file: records, chunks and their CRCs.

Enough of the mcap format (https://mcap.dev/spec) to scan a file record by record, even a
damaged one, to check the CRC-32 of each chunk and of the data section, which rosbags' reader
does not check, and to write those CRCs into a file that rosbags' writer left at 0 ("no
CRC"). A CRC of 0 means that none was written, and is not checked.
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
from dataclasses import dataclass
import os
from pathlib import Path
import struct
import zlib

__all__ = [
    'MAGIC',
    'Chunk',
    'Scan',
    'chunk_is_intact',
    'crc_problems',
    'decompress',
    'read_chunk',
    'read_string',
    'records',
    'scan',
    'topic_counts',
    'write_crcs',
]

MAGIC = b'\x89MCAP0\r\n'
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x03, 0x04, 0x05, 0x06, 0x0F


def records(data: bytes | memoryview, start: int = 0
            ) -> Iterator[tuple[int, int, memoryview, bool]]:
    """Yield ``(offset, opcode, content, complete)`` for the records of an mcap byte range.

    The last record may be cut short (``complete`` False, the content is what is there);
    nothing is yielded after it.
    """
    view = memoryview(data)
    pos, end = start, len(view)
    while pos + 9 <= end:
        op = view[pos]
        (length,) = struct.unpack_from('<Q', view, pos + 1)
        if pos + 9 + length > end:
            yield pos, op, view[pos + 9:end], False
            return
        yield pos, op, view[pos + 9:pos + 9 + length], True
        pos += 9 + length


def read_string(buf: memoryview, pos: int) -> tuple[str, int]:
    """Return the length-prefixed UTF-8 string at ``pos`` and the position after it.

    Raises:
        struct.error: the string runs beyond the buffer.
        UnicodeDecodeError: it is not UTF-8.
    """
    (n,) = struct.unpack_from('<I', buf, pos)
    if pos + 4 + n > len(buf):
        raise struct.error('string beyond the record')
    return bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8'), pos + 4 + n


@dataclass(frozen=True)
class Chunk:
    """The fields of a chunk record.

    Attributes:
        start_ns: Earliest message log time in the chunk (ns).
        end_ns: Latest message log time in the chunk (ns).
        size: Length of the uncompressed records (bytes).
        crc: CRC-32 of the uncompressed records; 0 if none was written.
        crc_offset: Position of the CRC field in the record's content.
        compression: '' (none), 'zstd' or 'lz4'.
        body: The (compressed) records, cut short if the chunk is.
    """

    start_ns: int
    end_ns: int
    size: int
    crc: int
    crc_offset: int
    compression: str
    body: memoryview


def read_chunk(rec: memoryview, complete: bool = True) -> Chunk:
    """Return the fields of a chunk record's content.

    Raises:
        struct.error: the record is too short for its fields.
        UnicodeDecodeError: the compression name is not UTF-8.
    """
    start, end, size, crc = struct.unpack_from('<QQQI', rec, 0)
    compression, pos = read_string(rec, 28)
    body = rec[pos + 8:]
    if complete:
        (n,) = struct.unpack_from('<Q', rec, pos)
        body = body[:n]
    return Chunk(start, end, size, crc, 24, compression, body)


def decompress(compression: str, body: memoryview, size: int) -> bytes | memoryview | None:
    """Return a chunk's uncompressed records, None if they cannot be decompressed."""
    try:
        if compression == '':
            return body
        if compression == 'zstd':
            try:
                from compression import zstd  # type: ignore[import-not-found]
            except ImportError:
                from backports import zstd
            return zstd.decompress(bytes(body))
        if compression == 'lz4':
            import lz4.frame

            return lz4.frame.decompress(bytes(body))
    except Exception:  # a cut or corrupt chunk ends the readable part
        return None
    return None


def chunk_is_intact(chunk: Chunk) -> bool:
    """Return whether a chunk decompresses and matches its CRC (True if it has no CRC)."""
    if chunk.crc == 0:
        return True
    inner = decompress(chunk.compression, chunk.body, chunk.size)
    return inner is not None and zlib.crc32(inner) == chunk.crc


def crc_problems(data: bytes | memoryview) -> list[str]:
    """Return the chunks and the data section of an mcap file that fail their CRC.

    Each problem names the chunk by its byte offset and log times (ns). A data section
    CRC that fails is reported only when no chunk CRC explains it. A file that is not mcap,
    or cut short, gives what could be checked.
    """
    problems: list[str] = []
    if bytes(data[:len(MAGIC)]) != MAGIC:
        return problems
    try:
        for offset, op, rec, complete in records(data, len(MAGIC)):
            if not complete:
                break
            if op == OP_CHUNK:
                chunk = read_chunk(rec)
                if not chunk_is_intact(chunk):
                    problems.append(f'chunk at byte {offset} (log times {chunk.start_ns} to '
                                    f'{chunk.end_ns} ns) fails its CRC')
            elif op == OP_DATA_END:
                (crc,) = struct.unpack_from('<I', rec, 0)
                if crc and not problems and zlib.crc32(data[:offset]) != crc:
                    problems.append('the data section fails its CRC')
                break
    except (struct.error, UnicodeDecodeError):
        pass
    return problems


def write_crcs(path: str | os.PathLike[str]) -> int:
    """Write the CRC-32 of each chunk and of the data section into an mcap file, in place.

    Only CRC fields that are 0 (none written) are filled. Returns the number of CRCs written.
    """
    file = Path(path)
    data = bytearray(file.read_bytes())
    written = 0
    for offset, op, rec, complete in list(records(bytes(data), len(MAGIC))):
        if not complete:
            break
        if op == OP_CHUNK:
            chunk = read_chunk(rec)
            inner = decompress(chunk.compression, chunk.body, chunk.size)
            if chunk.crc == 0 and inner is not None:
                struct.pack_into('<I', data, offset + 9 + chunk.crc_offset, zlib.crc32(inner))
                written += 1
        elif op == OP_DATA_END:
            if struct.unpack_from('<I', rec, 0)[0] == 0:
                struct.pack_into('<I', data, offset + 9, zlib.crc32(data[:offset]))
                written += 1
            break
    file.write_bytes(bytes(data))
    return written


def topic_counts(data: bytes | memoryview) -> dict[str, int]:
    """Return the number of message records per topic of an mcap file, in chunks or not.

    Counting stops at the first record cut short or chunk that cannot be decompressed.
    Messages of an unknown channel count under ''.
    """
    channels: dict[int, str] = {}
    counts: dict[str, int] = {}
    if bytes(data[:len(MAGIC)]) == MAGIC:
        with contextlib.suppress(struct.error, UnicodeDecodeError):
            _count(memoryview(data), len(MAGIC), channels, counts)
    return counts


def _count(view: memoryview, pos: int, channels: dict[int, str],
           counts: dict[str, int]) -> bool:
    """Count the message records by topic from ``pos`` on, as :func:`records` walks them.

    A message counts under the topic its channel has at that point ('' before the channel).

    Returns False at a record cut short or a chunk that cannot be decompressed (the walk
    of :func:`topic_counts` stops there). A tight loop: one record costs two look-ups.
    """
    end = len(view)
    unpack = struct.unpack_from
    while pos + 9 <= end:
        op = view[pos]
        (length,) = unpack('<Q', view, pos + 1)
        start, pos = pos + 9, pos + 9 + length
        if pos > end:
            return False
        if op == OP_MESSAGE:
            if length < 2:
                raise struct.error('message record too short')
            topic = channels.get(unpack('<H', view, start)[0], '')
            counts[topic] = counts.get(topic, 0) + 1
        elif op == OP_CHANNEL:
            rec = view[start:pos]
            channels[unpack('<H', rec, 0)[0]] = read_string(rec, 4)[0]
        elif op == OP_CHUNK:
            chunk = read_chunk(view[start:pos])
            inner = decompress(chunk.compression, chunk.body, chunk.size)
            if inner is None or not _count(memoryview(inner), 0, channels, counts):
                return False
    return True


@dataclass
class Scan:
    """What one walk of a clean mcap file found (see :func:`scan`).

    Attributes:
        counts: The number of message records per topic, as :func:`topic_counts` counts them.
        chunks: Per chunk record (by its byte offset): its compression, compressed and
            uncompressed sizes, and its messages in file order as
            ``(channel id, log time (ns), raw data)``.
    """

    counts: dict[str, int]
    chunks: dict[int, tuple[tuple[str, int, int], list[tuple[int, int, bytes]]]]


def scan(data: bytes) -> Scan | None:
    """Walk a whole mcap file once: CRCs, message counts and the messages of its chunks.

    Returns None unless the file is clean: mcap, every record complete up to the closing
    magic, every chunk
    decompressed to its size and matching its CRC, the data section matching its CRC, no
    chunk within a chunk. For a clean file :func:`crc_problems` finds nothing and
    :func:`topic_counts` counts what :attr:`Scan.counts` holds.
    """
    if data[:len(MAGIC)] != MAGIC:
        return None
    found = Scan({}, {})
    channels: dict[int, str] = {}
    try:
        if not _scan_records(memoryview(data), channels, found):
            return None
    except (struct.error, UnicodeDecodeError):
        return None
    return found


def _scan_records(view: memoryview, channels: dict[int, str], found: Scan) -> bool:
    """Walk the top-level records of a file for :func:`scan`; False if it is not clean."""
    pos, end = len(MAGIC), len(view)
    unpack = struct.unpack_from
    data_end = False
    while pos + 9 <= end:
        op = view[pos]
        (length,) = unpack('<Q', view, pos + 1)
        start, pos = pos + 9, pos + 9 + length
        if pos > end:
            return False
        if op == OP_MESSAGE:
            _count_message(view, start, length, channels, found.counts)
        elif op == OP_CHANNEL:
            rec = view[start:pos]
            channels[unpack('<H', rec, 0)[0]] = read_string(rec, 4)[0]
        elif op == OP_CHUNK:
            if not _scan_chunk(view[start:pos], start - 9, channels, found):
                return False
        elif op == OP_DATA_END and not data_end:
            data_end = True
            (crc,) = unpack('<I', view, start)
            if crc and zlib.crc32(view[:start - 9]) != crc:
                return False
    return bytes(view[pos:]) == MAGIC


def _count_message(view: memoryview, start: int, length: int, channels: dict[int, str],
                   counts: dict[str, int]) -> None:
    """Count a message record under its channel's topic ('' before the channel)."""
    if length < 2:
        raise struct.error('message record too short')
    topic = channels.get(struct.unpack_from('<H', view, start)[0], '')
    counts[topic] = counts.get(topic, 0) + 1


def _scan_chunk(rec: memoryview, offset: int, channels: dict[int, str], found: Scan) -> bool:
    """Check, count and collect the messages of the chunk record at ``offset``."""
    chunk = read_chunk(rec)
    inner = decompress(chunk.compression, chunk.body, chunk.size)
    if inner is None or len(inner) != chunk.size or (
            chunk.crc and zlib.crc32(inner) != chunk.crc):
        return False
    body = bytes(inner)
    view = memoryview(body)
    messages: list[tuple[int, int, bytes]] = []
    unpack = struct.unpack_from
    pos, end = 0, len(body)
    while pos + 9 <= end:
        op = body[pos]
        (length,) = unpack('<Q', body, pos + 1)
        start, pos = pos + 9, pos + 9 + length
        if pos > end or op == OP_CHUNK:
            return False
        if op == OP_MESSAGE:
            _count_message(view, start, length, channels, found.counts)
            if length < 22:
                return False
            channel, _, log_time = unpack('<HIQ', body, start)
            messages.append((channel, log_time, body[start + 22:pos]))
        elif op == OP_CHANNEL:
            sub = view[start:pos]
            channels[unpack('<H', sub, 0)[0]] = read_string(sub, 4)[0]
    if pos != end:
        return False
    found.chunks[offset] = ((chunk.compression, len(chunk.body), chunk.size), messages)
    return True
