"""Recover the readable part of a damaged rosbag2 bag, and read bags with that fallback.

A rosbag2 bag whose storage file is truncated (e.g. the recorder was killed) or corrupt cannot
be opened, or read to its end, by rosbags. Its readable part is then recovered directly from
the bytes of the sqlite3 or mcap file (:func:`salvage_messages`) and deserialized with rosbags
as usual; :func:`iter_bag_samples` reads a bag with rosbags and falls back on the recovery.

Floor 3 of the package (rosbags only): it knows bags and storage formats, not the supervisor.
Times are nanoseconds in the storage records and bag seconds (float) in the samples.
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
import os
from pathlib import Path
import shutil
import struct
import tempfile
from typing import Any

from grasp_state_monitor.bags.reader import (
    BagError,
    read_samples,
    Sample,
    samples_from_cdr,
    TopicMap,
)

__all__ = ['iter_bag_samples', 'salvage_messages']


def _key(sample: Sample) -> tuple[Any, ...]:
    """Return the identity of a sample, to match two reads of one bag (NaN-safe)."""
    return (type(sample).__name__, sample.receive, getattr(sample, 'finger', ''),
            getattr(sample, 'which', ''))


#: Parts of a reader error that mean the storage file is damaged (not a topic or type error).
_STORAGE_DAMAGE = (': cannot open bag: ', ': bag is truncated or corrupt after ')


def iter_bag_samples(bag: str | os.PathLike[str], topics: TopicMap) -> Iterator[Sample]:
    """Yield a bag's samples, as :func:`~grasp_state_monitor.bags.reader.read_samples` does.

    Messages are read and deserialized by rosbags (``read_samples``). When rosbags cannot
    read a rosbag2 bag's storage file to its
    end (truncated or corrupt: it cannot be opened, or a chunk cannot be read), the messages
    that remain readable are recovered with :func:`salvage_messages`: those not yielded yet
    are yielded, then the original error is raised with the number of messages recovered.
    Recovery continues only if it reproduces the last message already yielded (same order),
    so nothing is doubled.

    Raises:
        BagError: naming the bag and the problem; the samples before it were yielded.
    """
    yielded = 0
    last: Sample | None = None
    try:
        for sample in read_samples(bag, topics):
            yielded += 1
            last = sample
            yield sample
    except BagError as exc:
        text = str(exc)
        if not Path(bag).is_dir() or not any(part in text for part in _STORAGE_DAMAGE):
            raise
        extra = 0
        try:
            for index, sample in enumerate(_salvaged_samples(Path(bag), topics)):
                if index < yielded:
                    if index == yielded - 1 and last is not None and (
                            _key(sample) != _key(last)):
                        break                 # another order than rosbags': do not mix
                    continue
                extra += 1
                yield sample
        except BagError as inner:
            if extra == 0:
                raise exc from None
            raise BagError(f'{text}; {extra} more messages recovered from the readable '
                           f'part, then: {inner}') from exc
        if extra == 0:
            raise
        raise BagError(f'{text}; {extra} more messages recovered from the readable part'
                       ) from exc


def _salvaged_samples(bag: Path, topics: TopicMap) -> Iterator[Sample]:
    """Decode the messages of :func:`salvage_messages` into samples (with rosbags)."""
    return samples_from_cdr(salvage_messages(bag), topics, bag)


def salvage_messages(bag: str | os.PathLike[str]) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield ``(topic, msgtype, timestamp_ns, cdr_bytes)`` from what is left of a rosbag2 bag.

    For bags that rosbags refuses to open: a sqlite3 file cut short (its page count is set to
    what remains, on a temporary copy) or with corrupt pages (rows are read in insertion order
    until the first bad page), or an mcap file without its summary and footer (records are
    scanned from the start; compressed chunks are decompressed with zstd or lz4). Messages
    come in storage order, which is recording order for bags written by rosbag2 or rosbags.
    Reading stops quietly at the first unreadable byte.

    Raises:
        BagError: if the bag has no sqlite3 or mcap storage file.
    """
    path = Path(bag)
    files = sorted(p for p in path.iterdir() if p.suffix in ('.db3', '.mcap'))
    if not files:
        raise BagError(f'{path}: no .db3 or .mcap storage file to recover messages from')
    for file in files:
        if file.suffix == '.db3':
            yield from _salvage_sqlite(file)
        else:
            yield from _salvage_mcap(file)


def _salvage_sqlite(file: Path) -> Iterator[tuple[str, str, int, bytes]]:
    import sqlite3

    with tempfile.TemporaryDirectory(prefix='grasp-replay-salvage-') as tmp:
        copy = Path(tmp) / file.name
        shutil.copyfile(file, copy)
        with open(copy, 'r+b') as fh:
            header = fh.read(100)
            if len(header) < 100 or not header.startswith(b'SQLite format 3\x00'):
                return
            page = struct.unpack('>H', header[16:18])[0]
            page = 65536 if page == 1 else page
            pages = copy.stat().st_size // page
            fh.truncate(pages * page)
            fh.seek(28)
            fh.write(struct.pack('>I', pages))
        conn = sqlite3.connect(f'file:{copy}?immutable=1', uri=True)
        try:
            try:
                topics = {tid: (name, msgtype) for tid, name, msgtype in
                          conn.execute('SELECT id, name, type FROM topics')}
                rows = conn.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id')
                for tid, t_ns, data in rows:
                    if tid in topics:
                        yield topics[tid][0], topics[tid][1], int(t_ns), bytes(data)
            except sqlite3.DatabaseError:
                return
        finally:
            conn.close()


_MCAP_MAGIC = b'\x89MCAP0\r\n'
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x03, 0x04, 0x05, 0x06


def _mcap_records(data: bytes | memoryview, start: int = 0
                  ) -> Iterator[tuple[int, memoryview, bool]]:
    """``(opcode, content, complete)`` records of an mcap byte range.

    The last record may be cut short (``complete`` False, the content is what is there);
    nothing is yielded after it.
    """
    view = memoryview(data)
    pos, end = start, len(view)
    while pos + 9 <= end:
        op = view[pos]
        (length,) = struct.unpack_from('<Q', view, pos + 1)
        if pos + 9 + length > end:
            yield op, view[pos + 9:end], False
            return
        yield op, view[pos + 9:pos + 9 + length], True
        pos += 9 + length


def _mcap_string(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', buf, pos)
    if pos + 4 + n > len(buf):
        raise struct.error('string beyond the record')
    return bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8'), pos + 4 + n


def _salvage_mcap(file: Path) -> Iterator[tuple[str, str, int, bytes]]:
    """Scan the complete message records of a damaged mcap file, chunks included.

    The mcap library's readers need complete records, but a recorder killed in the middle
    of a chunk leaves one partial chunk (rosbag2 writes large ones): its complete message
    records are still readable. Only used on files that rosbags refuses to read.
    """
    data = file.read_bytes()
    if not data.startswith(_MCAP_MAGIC):
        return
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}

    def walk(records: Iterator[tuple[int, memoryview, bool]]
             ) -> Iterator[tuple[str, str, int, bytes]]:
        for op, rec, complete in records:
            if op == _OP_CHUNK:
                # A chunk cut short still gives its complete records if it is uncompressed.
                (size,) = struct.unpack_from('<Q', rec, 16)
                compression, pos = _mcap_string(rec, 28)
                body = rec[pos + 8:]
                if complete:
                    (n,) = struct.unpack_from('<Q', rec, pos)
                    body = body[:n]
                elif compression:
                    return
                inner = _decompress(compression, body, size)
                if inner is None:
                    return
                yield from walk(_mcap_records(inner))
            elif not complete:
                return
            elif op == _OP_SCHEMA:
                (sid,) = struct.unpack_from('<H', rec, 0)
                schemas[sid] = _mcap_string(rec, 2)[0]
            elif op == _OP_CHANNEL:
                cid, sid = struct.unpack_from('<HH', rec, 0)
                channels[cid] = (_mcap_string(rec, 4)[0], sid)
            elif op == _OP_MESSAGE:
                (cid,) = struct.unpack_from('<H', rec, 0)
                (log_time,) = struct.unpack_from('<Q', rec, 6)
                topic, sid = channels.get(cid, ('', -1))
                if topic and sid in schemas:
                    yield topic, schemas[sid], int(log_time), bytes(rec[22:])

    with contextlib.suppress(struct.error, UnicodeDecodeError):
        yield from walk(_mcap_records(data, len(_MCAP_MAGIC)))


def _decompress(compression: str, body: memoryview, size: int) -> bytes | memoryview | None:
    try:
        if compression == '':
            return body
        if compression == 'zstd':
            try:
                from compression import zstd  # type: ignore[import-not-found]
            except ImportError:
                from backports import zstd  # type: ignore[import-not-found,no-redef]
            return zstd.decompress(bytes(body))
        if compression == 'lz4':
            import lz4.frame  # type: ignore[import-not-found]

            return lz4.frame.decompress(bytes(body))
    except Exception:  # a cut or corrupt chunk ends the readable part
        return None
    return None
