"""Recover the messages of a damaged mcap file: every chunk the damage spares, and more.

A bad sector, a copy cut short or a few wrong bytes make rosbags' reader stop at the first
chunk it cannot read. Most of such a file is still readable:

* the summary section at the end holds the chunk index, which locates every chunk (and
  the schemas and channels); where it is missing or unreadable, the data section is walked
  record by record, and past a damaged record the walk resumes at the next chunk record
  that reads;
* an uncompressed chunk whose body is damaged loses only its damaged records: its records
  are walked and, past one that cannot be read, the walk resumes at the next valid message
  record (a message of a known channel, whose log time lies within the chunk's and which
  is followed by another record or the chunk's end); a compressed chunk that cannot be
  decompressed, or whose CRC fails once decompressed, is lost whole (the damage garbles
  what follows it).

Every damaged byte range is noted (:class:`~grasp_state_monitor.bags.integrity.Damage`),
with how many messages were read before the first one, for the error that the replay
reports. Messages come in storage order.

Floor 3 of the package (the storage formats).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, replace
import mmap
import os
from pathlib import Path
import struct
import zlib

from grasp_state_monitor.bags import mcap
from grasp_state_monitor.bags.integrity import Damage

__all__ = ['McapRecovery']

#: Opcodes of the records that may stand in a data section or a chunk (mcap spec).
_KNOWN_OPS = frozenset(range(0x01, 0x11))
_OP_CHUNK_INDEX, _OP_FOOTER = 0x08, 0x02
#: A message record's fixed fields: channel (u16), sequence (u32), log and publish times.
_MESSAGE_HEAD = 22
_COMPRESSIONS = ('', 'zstd', 'lz4')


@dataclass(frozen=True)
class _ChunkHead:
    """The fields of a chunk record that locate its body (file offsets)."""

    offset: int
    end: int
    start_ns: int
    end_ns: int
    size: int
    crc: int
    compression: str
    body: int
    body_end: int
    cut: bool = False


def _chunk_head(data: mmap.mmap | bytes, offset: int, limit: int) -> _ChunkHead | None:
    """Return the chunk record at ``offset`` if its fields are sound, else None."""
    try:
        if data[offset] != mcap.OP_CHUNK:
            return None
        (length,) = struct.unpack_from('<Q', data, offset + 1)
        end = offset + 9 + length
        start_ns, end_ns, size, crc = struct.unpack_from('<QQQI', data, offset + 9)
        (n,) = struct.unpack_from('<I', data, offset + 37)
        if end > limit or n > 8 or start_ns > end_ns:
            return None
        compression = bytes(data[offset + 41:offset + 41 + n]).decode('ascii')
        (body_size,) = struct.unpack_from('<Q', data, offset + 41 + n)
    except (struct.error, IndexError, UnicodeDecodeError):
        return None
    body = offset + 49 + n
    if compression not in _COMPRESSIONS or body + body_size != end or (
            not compression and body_size != size):
        return None
    return _ChunkHead(offset, end, start_ns, end_ns, size, crc, compression, body, end)


def _cut_chunk(data: mmap.mmap, offset: int) -> _ChunkHead | None:
    """Return the uncompressed chunk at ``offset`` that the end of the file cuts, else None.

    Its body is what the file holds of it: its complete records are still readable.
    """
    size = len(data)
    try:
        (length,) = struct.unpack_from('<Q', data, offset + 1)
        head = _chunk_head(data, offset, offset + 9 + length)
    except struct.error:
        return None
    if head is None or head.compression or head.body >= size:
        return None
    return _ChunkHead(offset, size, head.start_ns, head.end_ns, size - head.body, 0, '',
                      head.body, size, cut=True)


def _plausible(body: bytes, pos: int, cut: bool) -> bool:
    """Whether a record may start at ``pos``: a known opcode and a length within ``body``.

    In a chunk that the end of the file ``cut``, the record may run past its end.
    """
    if pos + 9 > len(body):
        return cut
    if body[pos] not in _KNOWN_OPS or body[pos] == mcap.OP_CHUNK:
        return False
    return cut or pos + 9 + struct.unpack_from('<Q', body, pos + 1)[0] <= len(body)


def _runs_past(body: bytes, pos: int) -> bool:
    """Whether the record at ``pos`` runs past the end of ``body`` (or its header does)."""
    return pos + 9 > len(body) or pos + 9 + struct.unpack_from('<Q', body, pos + 1)[0] > len(
        body)


class McapRecovery:
    """The messages of a damaged mcap file (iterate), then where it is damaged.

    Iterating yields ``(topic, msgtype, log time (ns), raw)`` in storage order. After it,
    :attr:`damage` lists the damaged byte ranges (each with the number of messages read
    before it), and :attr:`count` says how many messages were read.

    Args:
        path: The mcap file.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.damage: list[Damage] = []
        self.count = 0
        self._schemas: dict[int, str] = {}
        self._channels: dict[int, tuple[str, int]] = {}

    def __iter__(self) -> Iterator[tuple[str, str, int, bytes]]:
        """Yield the recovered messages (see the class docstring)."""
        with open(self.path, 'rb') as fh:
            if os.fstat(fh.fileno()).st_size < len(mcap.MAGIC):
                return
            with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
                if data[:len(mcap.MAGIC)] != mcap.MAGIC:
                    return
                yield from self._recover(data)

    def _note(self, start: int, stop: int, what: str) -> None:
        """Note a damaged byte range ``[start, stop)``."""
        self.damage.append(Damage(self.path.name, start, stop, what, self.count))

    def _recover(self, data: mmap.mmap) -> Iterator[tuple[str, str, int, bytes]]:
        """Read the chunks the index locates, or those a walk of the data section finds."""
        index = self._chunk_index(data)
        heads = self._indexed(data, *index) if index is not None else self._walk_data(data)
        for head in heads:
            for channel, log_time, raw in self._chunk_messages(data, head):
                topic, sid = self._channels.get(channel, ('', -1))
                if topic and sid in self._schemas:
                    self.count += 1
                    yield topic, self._schemas[sid], log_time, raw

    # -- where the chunks are ---------------------------------------------------------------

    def _chunk_index(self, data: mmap.mmap) -> tuple[list[tuple[int, int]], int] | None:
        """Return the summary's chunk index ``[(offset, length)]`` and the summary's offset.

        None if the summary cannot be read. Its schemas and channels are taken on the way.
        """
        size = len(data)
        footer = size - len(mcap.MAGIC) - 29
        if footer < len(mcap.MAGIC) or data[size - len(mcap.MAGIC):] != mcap.MAGIC or (
                data[footer] != _OP_FOOTER):
            return None
        (summary,) = struct.unpack_from('<Q', data, footer + 9)
        if not len(mcap.MAGIC) < summary < footer:
            return None
        index: list[tuple[int, int]] = []
        try:
            for _, op, rec, complete in mcap.records(memoryview(data)[summary:footer]):
                if not complete:
                    return None
                if op == _OP_CHUNK_INDEX:
                    index.append(struct.unpack_from('<QQ', rec, 16))
                self._definition(op, rec)
        except struct.error:
            return None
        return sorted(index), summary

    def _indexed(self, data: mmap.mmap, index: list[tuple[int, int]], summary: int
                 ) -> Iterator[_ChunkHead]:
        """Yield the chunks of the index; note those whose record is damaged."""
        for offset, length in index:
            head = _chunk_head(data, offset, summary)
            if head is None or head.end != offset + length:
                self._note(offset, min(offset + length, summary), 'the chunk cannot be read')
            else:
                yield head

    def _walk_data(self, data: mmap.mmap) -> Iterator[_ChunkHead]:
        """Yield the chunks of a walk of the data section, past any damaged record."""
        pos, size = len(mcap.MAGIC), len(data)
        while pos + 9 <= size:
            op = data[pos]
            (length,) = struct.unpack_from('<Q', data, pos + 1)
            end = pos + 9 + length
            if op == mcap.OP_DATA_END or op == _OP_FOOTER:
                return
            head = _chunk_head(data, pos, size) if op == mcap.OP_CHUNK else None
            if head is not None:
                yield head
            elif op == mcap.OP_CHUNK and end > size and (cut := _cut_chunk(data, pos)):
                yield cut                   # a recorder stopped while writing it
                return
            elif op not in _KNOWN_OPS or op == mcap.OP_CHUNK or end > size:
                found = self._next_chunk(data, pos + 1)
                self._note(pos, found if found is not None else size,
                           'the records cannot be read' if found is not None
                           else 'the file is cut short in it')
                if found is None:
                    return
                pos = found
                continue
            else:
                self._definition(op, memoryview(data)[pos + 9:end])
            pos = end

    @staticmethod
    def _next_chunk(data: mmap.mmap, pos: int) -> int | None:
        """Return the offset of the next sound chunk record from ``pos`` on, None if none."""
        size = len(data)
        while True:
            pos = data.find(bytes([mcap.OP_CHUNK]), pos)
            if pos < 0:
                return None
            if _chunk_head(data, pos, size) is not None:
                return pos
            pos += 1

    def _definition(self, op: int, rec: memoryview | bytes) -> None:
        """Take a schema or channel record (others are not needed)."""
        try:
            if op == mcap.OP_SCHEMA:
                (sid,) = struct.unpack_from('<H', rec, 0)
                self._schemas[sid] = mcap.read_string(memoryview(rec), 2)[0]
            elif op == mcap.OP_CHANNEL:
                cid, sid = struct.unpack_from('<HH', rec, 0)
                self._channels[cid] = (mcap.read_string(memoryview(rec), 4)[0], sid)
        except (struct.error, UnicodeDecodeError):
            pass

    # -- what a chunk still holds -------------------------------------------------------------

    def _chunk_messages(self, data: mmap.mmap, head: _ChunkHead
                        ) -> Iterator[tuple[int, int, bytes]]:
        """Yield ``(channel, log time, raw)`` of the chunk's readable message records."""
        body = memoryview(data)[head.body:head.body_end]
        inner = mcap.decompress(head.compression, body, head.size)
        if inner is None or len(inner) != head.size:
            self._note(head.offset, head.end, 'the chunk cannot be decompressed')
            return
        inner = bytes(inner)
        failed = bool(head.crc) and zlib.crc32(inner) != head.crc
        if failed and head.compression:
            # The damage garbles what follows it once decompressed: nothing tells it apart.
            self._note(head.offset, head.end, 'the compressed chunk fails its CRC')
            return
        if failed:
            self._note(head.offset, head.end, 'the chunk fails its CRC')
            noted, before = len(self.damage) - 1, self.count
        base = head.body if not head.compression else None
        yield from self._records(inner, head, base)
        if failed:
            self.damage[noted] = replace(self.damage[noted], read_in=self.count - before)

    def _records(self, body: bytes, head: _ChunkHead, base: int | None
                 ) -> Iterator[tuple[int, int, bytes]]:
        """Walk a chunk's records; past one that cannot be read, go on at the next message.

        ``base`` is the file offset of an uncompressed body (None: the damaged range is
        the chunk's).
        """
        pos, end = 0, len(body)
        while pos < end:
            length = self._record(body, pos, head)
            if length is None and head.cut and _runs_past(body, pos):
                self._note(head.body + pos, head.body_end, 'the file is cut short in it')
                return
            if length is None:
                found = self._next_message(body, pos + 1, head)
                stop = found if found is not None else end
                if base is not None:
                    self._note(base + pos, base + stop, 'the records cannot be read')
                if found is None:
                    return
                pos = found
                continue
            if body[pos] == mcap.OP_MESSAGE:
                channel, _, log_time = struct.unpack_from('<HIQ', body, pos + 9)
                yield channel, log_time, body[pos + 9 + _MESSAGE_HEAD:pos + 9 + length]
            else:
                self._definition(body[pos], memoryview(body)[pos + 9:pos + 9 + length])
            pos += 9 + length

    def _record(self, body: bytes, pos: int, head: _ChunkHead) -> int | None:
        """Return the length of the sound record at ``pos`` of a chunk's body, else None."""
        if pos + 9 > len(body):
            return None
        op = body[pos]
        (length,) = struct.unpack_from('<Q', body, pos + 1)
        if op not in _KNOWN_OPS or op == mcap.OP_CHUNK or pos + 9 + length > len(body):
            return None
        if op == mcap.OP_MESSAGE:
            if length < _MESSAGE_HEAD:
                return None
            channel, _, log_time = struct.unpack_from('<HIQ', body, pos + 9)
            if channel not in self._channels or not head.start_ns <= log_time <= head.end_ns:
                return None
        after = pos + 9 + length
        if after < len(body) and not _plausible(body, after, head.cut):
            return None                      # a wrong length: the next record is not one
        return int(length)

    def _next_message(self, body: bytes, pos: int, head: _ChunkHead) -> int | None:
        """Return the position of the next sound message record."""
        while True:
            pos = body.find(bytes([mcap.OP_MESSAGE]), pos)
            if pos < 0:
                return None
            if self._record(body, pos, head) is not None:
                return pos
            pos += 1
