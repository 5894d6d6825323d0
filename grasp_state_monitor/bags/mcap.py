"""The bytes of an mcap file: records, chunks and their CRCs.

Enough of the mcap format (https://mcap.dev/spec) to scan a file record by record, even a
damaged one, to check the CRC-32 of each chunk and of the data section, which rosbags' reader
does not check, and to write those CRCs into a file that rosbags' writer left at 0 ("no
CRC"). A CRC of 0 means that none was written, and is not checked.

A file is read from its bytes in memory or, in bounded memory, record by record from the
file itself (:func:`crc_problems` and :func:`topic_counts` take either; :class:`ChunkWalk`
reads a file once for its chunks' messages, its counts and its soundness).
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
import contextlib
from dataclasses import dataclass
import os
from pathlib import Path
import struct
from typing import BinaryIO
import zlib

__all__ = [
    'MAGIC',
    'Chunk',
    'ChunkWalk',
    'Source',
    'chunk_is_intact',
    'crc_problems',
    'decompress',
    'file_records',
    'read_chunk',
    'read_string',
    'records',
    'topic_counts',
    'write_crcs',
]

#: An mcap file given by its bytes or by its path (then read record by record).
Source = bytes | memoryview | str | os.PathLike[str]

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


def file_records(fh: BinaryIO, start: int = 0
                 ) -> Iterator[tuple[int, int, bytes, bool]]:
    """Yield the records of an open mcap file from byte ``start`` on, as :func:`records` does.

    One record is in memory at a time; a record said to run beyond the end of the file is
    the last one, cut short (``complete`` False, the content is what is there).
    """
    size = os.fstat(fh.fileno()).st_size
    fh.seek(start)
    pos = start
    while pos + 9 <= size:
        header = fh.read(9)
        op = header[0]
        (length,) = struct.unpack_from('<Q', header, 1)
        if pos + 9 + length > size:
            yield pos, op, fh.read(), False
            return
        yield pos, op, fh.read(length), True
        pos += 9 + length


def _records_of(data: bytes | memoryview | BinaryIO, start: int
                ) -> Iterator[tuple[int, int, bytes | memoryview, bool]]:
    """Yield the records of bytes in memory (:func:`records`) or of an open file."""
    if isinstance(data, (bytes, memoryview)):
        return records(data, start)
    return file_records(data, start)


@contextlib.contextmanager
def _opened(source: Source) -> Iterator[bytes | memoryview | BinaryIO]:
    """Give the bytes of ``source``, or the file it names opened for reading."""
    if isinstance(source, (bytes, memoryview)):
        yield source
        return
    with open(source, 'rb') as fh:
        yield fh


def _head(data: bytes | memoryview | BinaryIO) -> bytes:
    """Return the first bytes of an mcap source (its magic, if it is one)."""
    if isinstance(data, (bytes, memoryview)):
        return bytes(data[:len(MAGIC)])
    data.seek(0)
    return data.read(len(MAGIC))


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


def crc_problems(data: Source) -> list[str]:
    """Return the chunks and the data section of an mcap file that fail their CRC.

    Each problem names the chunk by its byte offset and log times (ns). A data section
    CRC that fails is reported only when no chunk CRC explains it. A file that is not mcap,
    or cut short, gives what could be checked. ``data`` is the file's bytes or its path
    (read one record at a time).
    """
    problems: list[str] = []
    with _opened(data) as opened:
        if _head(opened) != MAGIC:
            return problems
        crc = zlib.crc32(MAGIC)
        try:
            for offset, op, rec, complete in _records_of(opened, len(MAGIC)):
                if not complete:
                    break
                if op == OP_DATA_END:
                    (stored,) = struct.unpack_from('<I', rec, 0)
                    if stored and not problems and crc != stored:
                        problems.append('the data section fails its CRC')
                    break
                crc = zlib.crc32(rec, zlib.crc32(_record_header(op, len(rec)), crc))
                if op == OP_CHUNK:
                    chunk = read_chunk(memoryview(rec))
                    if not chunk_is_intact(chunk):
                        problems.append(f'chunk at byte {offset} (log times {chunk.start_ns} to '
                                        f'{chunk.end_ns} ns) fails its CRC')
        except (struct.error, UnicodeDecodeError):
            pass
    return problems


def _record_header(op: int, length: int) -> bytes:
    """Return the 9 bytes before a record's content: its opcode and length."""
    return struct.pack('<BQ', op, length)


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


def topic_counts(data: Source) -> dict[str, int]:
    """Return the number of message records per topic of an mcap file, in chunks or not.

    Counting stops at the first record cut short or chunk that cannot be decompressed.
    Messages of an unknown channel count under ''. ``data`` is the file's bytes or its path
    (read one record at a time).
    """
    channels: dict[int, str] = {}
    counts: dict[str, int] = {}
    with _opened(data) as opened, contextlib.suppress(struct.error, UnicodeDecodeError):
        if _head(opened) == MAGIC:
            for _, op, rec, complete in _records_of(opened, len(MAGIC)):
                if not complete:
                    break
                view = memoryview(rec)
                if op == OP_CHUNK:
                    chunk = read_chunk(view)
                    inner = decompress(chunk.compression, chunk.body, chunk.size)
                    if inner is None or not _count(memoryview(inner), 0, channels, counts):
                        break
                elif op == OP_MESSAGE:
                    _count_message(view, 0, len(rec), channels, counts)
                elif op == OP_CHANNEL:
                    channels[struct.unpack_from('<H', view, 0)[0]] = read_string(view, 4)[0]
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


#: A chunk's messages as :class:`ChunkWalk` gives them: ``(channel id, log time (ns), raw)``.
Message = tuple[int, int, bytes]


class ChunkWalk:
    """One pass over an mcap file in bounded memory: its chunks' messages, counts, soundness.

    Iterating reads the file record by record and yields, for each chunk record in file
    order, ``(offset, (compression, compressed size, uncompressed size), messages)``: its
    byte offset, its sizes, and the messages of ``channels`` in it, in file order
    (:data:`Message`). Every byte is checked on the way, as rosbags' reader does not: the
    records complete up to the closing magic, every chunk decompressed to its size and
    matching its CRC, the data section matching its CRC, no chunk within a chunk. At the
    first thing wrong the walk stops and :attr:`problem` says what.

    Args:
        path: The mcap file.
        channels: The channel ids whose messages are given.

    Attributes:
        problem: Why the file is not sound (None while it is; after a whole walk, None: it
            is sound, and :func:`crc_problems` finds nothing).
        crc_failed: Whether that problem is a CRC that fails.
        counts: The message records per topic so far (after a whole walk of a sound file,
            what :func:`topic_counts` counts).
    """

    def __init__(self, path: str | os.PathLike[str], channels: Collection[int]) -> None:
        self.path = Path(path)
        self.channels = frozenset(channels)
        self.problem: str | None = None
        self.crc_failed = False
        self.counts: dict[str, int] = {}
        self._topics: dict[int, str] = {}

    def __iter__(self) -> Iterator[tuple[int, tuple[str, int, int], list[Message]]]:
        """Yield the chunks' messages (see the class docstring)."""
        try:
            with open(self.path, 'rb') as fh:
                if fh.read(len(MAGIC)) != MAGIC:
                    self.problem = 'the file does not start with the mcap magic'
                    return
                yield from self._walk(fh)
        except (struct.error, UnicodeDecodeError) as exc:
            self.problem = f'a record cannot be read ({exc})'

    def _fail(self, problem: str, crc: bool = False) -> None:
        self.problem = problem
        self.crc_failed = crc

    def _walk(self, fh: BinaryIO) -> Iterator[tuple[int, tuple[str, int, int], list[Message]]]:
        """Walk the top-level records (see :meth:`__iter__`)."""
        crc = zlib.crc32(MAGIC)
        data_end = False
        end = len(MAGIC)
        for offset, op, rec, complete in file_records(fh, len(MAGIC)):
            if not complete:
                self._fail(f'the record at byte {offset} runs beyond the end of the file')
                return
            end = offset + 9 + len(rec)
            if op == OP_DATA_END and not data_end:
                data_end = True
                (stored,) = struct.unpack_from('<I', rec, 0)
                if stored and crc != stored:
                    self._fail('the data section fails its CRC', crc=True)
                    return
            elif not data_end:
                crc = zlib.crc32(rec, zlib.crc32(_record_header(op, len(rec)), crc))
            if op == OP_MESSAGE:
                _count_message(memoryview(rec), 0, len(rec), self._topics, self.counts)
            elif op == OP_CHANNEL:
                self._topics[struct.unpack_from('<H', rec, 0)[0]] = read_string(
                    memoryview(rec), 4)[0]
            elif op == OP_CHUNK:
                found = self._chunk(memoryview(rec), offset)
                if found is None:
                    return
                yield offset, found[0], found[1]
        fh.seek(end)
        if fh.read() != MAGIC:
            self._fail('the file does not end with the mcap magic')

    def _chunk(self, rec: memoryview, offset: int
               ) -> tuple[tuple[str, int, int], list[Message]] | None:
        """Check, count and collect the messages of the chunk record at ``offset``."""
        chunk = read_chunk(rec)
        inner = decompress(chunk.compression, chunk.body, chunk.size)
        if inner is None or len(inner) != chunk.size:
            self._fail(f'chunk at byte {offset} cannot be decompressed to its size')
            return None
        if chunk.crc and zlib.crc32(inner) != chunk.crc:
            self._fail(f'chunk at byte {offset} (log times {chunk.start_ns} to {chunk.end_ns} '
                       'ns) fails its CRC', crc=True)
            return None
        messages = _chunk_messages(bytes(inner), self.channels, self._topics, self.counts)
        if messages is None:
            self._fail(f'chunk at byte {offset} holds a record that cannot be read')
            return None
        return (chunk.compression, len(chunk.body), chunk.size), messages


def _count_message(view: memoryview, start: int, length: int, channels: dict[int, str],
                   counts: dict[str, int]) -> None:
    """Count a message record under its channel's topic ('' before the channel)."""
    if length < 2:
        raise struct.error('message record too short')
    topic = channels.get(struct.unpack_from('<H', view, start)[0], '')
    counts[topic] = counts.get(topic, 0) + 1


def _chunk_messages(body: bytes, wanted: frozenset[int], channels: dict[int, str],
                    counts: dict[str, int]) -> list[Message] | None:
    """Count a chunk's message records; return those of ``wanted``, None if a record is bad.

    A record is bad when it runs beyond the chunk, is a chunk, or is a message record
    shorter than its fixed fields (22 bytes); the chunk's records must end at its end.
    """
    view = memoryview(body)
    messages: list[Message] = []
    append = messages.append
    unpack = struct.unpack_from
    # Counted by channel id here, under their topics when a channel record or the end comes
    # (a message before its channel's record counts under '', as in :func:`_count_message`).
    by_channel: dict[int, int] = {}
    topic_at: dict[int, str] = {}
    pos, end = 0, len(body)
    try:
        while pos + 9 <= end:
            op = body[pos]
            (length,) = unpack('<Q', body, pos + 1)
            start, pos = pos + 9, pos + 9 + length
            if pos > end or op == OP_CHUNK:
                return None
            if op == OP_MESSAGE:
                if length < 2:
                    raise struct.error('message record too short')
                channel = body[start] | body[start + 1] << 8
                if channel not in by_channel:
                    by_channel[channel] = 0
                    topic_at[channel] = channels.get(channel, '')
                by_channel[channel] += 1
                if length < 22:
                    return None
                (log_time,) = unpack('<Q', body, start + 6)
                if channel in wanted:
                    append((channel, log_time, body[start + 22:pos]))
            elif op == OP_CHANNEL:
                sub = view[start:pos]
                _count_channels(by_channel, topic_at, counts)
                channels[unpack('<H', sub, 0)[0]] = read_string(sub, 4)[0]
    finally:
        _count_channels(by_channel, topic_at, counts)
    return messages if pos == end else None


def _count_channels(by_channel: dict[int, int], topic_at: dict[int, str],
                    counts: dict[str, int]) -> None:
    """Add the messages counted by channel to ``counts`` by topic; empty the channel counts."""
    for channel, n in by_channel.items():
        topic = topic_at[channel]
        counts[topic] = counts.get(topic, 0) + n
    by_channel.clear()
    topic_at.clear()
