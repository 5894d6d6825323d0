"""Recover the readable part of a damaged rosbag2 bag, and read bags with that fallback.

A rosbag2 bag whose storage file is truncated (e.g. the recorder was killed) or corrupt cannot
be opened, or read to its end, by rosbags. Its readable part is then recovered directly from
the bytes of the sqlite3 or mcap file (:func:`salvage_messages`) and deserialized with rosbags
as usual. :func:`iter_bag_samples` reads a bag with rosbags, falls back on the recovery and
adds the checks of :mod:`~grasp_state_monitor.bags.integrity` (mcap CRCs, message counts).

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

from grasp_state_monitor.bags import mcap
from grasp_state_monitor.bags.integrity import message_count_problem, storage_crc_problems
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
    """Yield a bag's samples, with the checks and the recovery that rosbags does not make.

    * A storage file that rosbags cannot read to its end is recovered
      (:func:`salvage_messages`), as :func:`_read_with_recovery` says.
    * An mcap chunk (or data section) that fails its CRC is raised once the samples were
      yielded: mcap's CRC says that a chunk is damaged, not which of its messages are.
    * A bag read to its end whose storage holds another number of messages than its
      ``metadata.yaml`` says is raised once all its samples were yielded.

    Raises:
        BagError: naming the bag and the problem; the samples read were yielded.
    """
    path = Path(bag)
    damage = storage_crc_problems(path) if path.is_dir() else []
    crc = (f'{"; ".join(damage)}, so the messages read from it may be wrong'
           if damage else '')
    try:
        yield from _read_with_recovery(bag, topics)
    except BagError as exc:
        if crc:
            raise BagError(f'{exc}; {crc}') from exc
        raise
    if crc:
        raise BagError(f'{path}: {crc}')
    problem = message_count_problem(path) if path.is_dir() else None
    if problem is not None:
        raise BagError(problem)


def _read_with_recovery(bag: str | os.PathLike[str], topics: TopicMap) -> Iterator[Sample]:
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
            except sqlite3.DatabaseError:
                return
            for tid, t_ns, data in _sqlite_rows(conn):
                if tid in topics:
                    yield topics[tid][0], topics[tid][1], int(t_ns), bytes(data)
        finally:
            conn.close()


#: Largest message id searched for rows after a damaged page of a sqlite3 file.
_MAX_ROW_ID = 1 << 48


def _sqlite_rows(conn: Any) -> Iterator[tuple[int, int, bytes]]:
    """Yield ``(topic_id, timestamp, data)`` of the readable rows of ``messages``, by id.

    The rows are read in id order; at a damaged page the scan resumes at the first readable
    row after it (:func:`_next_readable_id`), so that only the rows on damaged pages are lost.
    """
    import sqlite3

    start = -1 << 62
    while True:
        last: int | None = None
        try:
            for rid, tid, t_ns, data in conn.execute(
                    'SELECT id, topic_id, timestamp, data FROM messages WHERE id >= ? '
                    'ORDER BY id', (start,)):
                last = rid
                yield tid, t_ns, data
            return
        except sqlite3.DatabaseError:
            pass
        resume = _next_readable_id(conn, start if last is None else last + 1)
        if resume is None:
            return
        start = resume


def _first_id_from(conn: Any, rid: int) -> int | None:
    """Return the first message id >= ``rid`` if its row can be read, else None."""
    import sqlite3

    try:
        row = conn.execute('SELECT id, topic_id, timestamp, data FROM messages WHERE id >= ? '
                           'ORDER BY id LIMIT 1', (rid,)).fetchone()
    except sqlite3.DatabaseError:
        return None
    return None if row is None else int(row[0])


def _next_readable_id(conn: Any, bad: int) -> int | None:
    """Return the first readable message id after a scan from id ``bad`` failed, or None.

    Looks ahead in growing steps for a start from which a row can be read, then narrows
    the step down (bisection) so that no readable row after the damage is skipped.
    """
    step = 1
    while bad + step <= _MAX_ROW_ID:
        found = _first_id_from(conn, bad + step)
        if found is not None:
            lo, hi = bad + step // 2, bad + step       # a start at lo fails, at hi reads
            while hi - lo > 1:
                mid = (lo + hi) // 2
                first = _first_id_from(conn, mid)
                if first is None:
                    lo = mid
                else:
                    hi, found = mid, first
            return found
        if _any_row_after(conn, bad + step) is False:
            return None
        step *= 2
    return None


def _any_row_after(conn: Any, rid: int) -> bool | None:
    """Return whether a message id >= ``rid`` exists (None if the index cannot tell)."""
    import sqlite3

    try:
        return conn.execute('SELECT 1 FROM messages WHERE id >= ? LIMIT 1',
                            (rid,)).fetchone() is not None
    except sqlite3.DatabaseError:
        return None


def _salvage_mcap(file: Path) -> Iterator[tuple[str, str, int, bytes]]:
    """Scan the complete message records of a damaged mcap file, chunks included.

    The mcap library's readers need complete records, but a recorder killed in the middle
    of a chunk leaves one partial chunk (rosbag2 writes large ones): its complete message
    records are still readable. Only used on files that rosbags refuses to read.
    """
    data = file.read_bytes()
    if not data.startswith(mcap.MAGIC):
        return
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}

    def walk(records: Iterator[tuple[int, int, memoryview, bool]]
             ) -> Iterator[tuple[str, str, int, bytes]]:
        for _, op, rec, complete in records:
            if op == mcap.OP_CHUNK:
                chunk = mcap.read_chunk(rec, complete)
                # A chunk cut short still gives its complete records if it is uncompressed.
                if not complete and chunk.compression:
                    return
                inner = mcap.decompress(chunk.compression, chunk.body, chunk.size)
                if inner is None:
                    return
                yield from walk(mcap.records(inner))
            elif not complete:
                return
            elif op == mcap.OP_SCHEMA:
                (sid,) = struct.unpack_from('<H', rec, 0)
                schemas[sid] = mcap.read_string(rec, 2)[0]
            elif op == mcap.OP_CHANNEL:
                cid, sid = struct.unpack_from('<HH', rec, 0)
                channels[cid] = (mcap.read_string(rec, 4)[0], sid)
            elif op == mcap.OP_MESSAGE:
                (cid,) = struct.unpack_from('<H', rec, 0)
                (log_time,) = struct.unpack_from('<Q', rec, 6)
                topic, sid = channels.get(cid, ('', -1))
                if topic and sid in schemas:
                    yield topic, schemas[sid], int(log_time), bytes(rec[22:])

    with contextlib.suppress(struct.error, UnicodeDecodeError):
        yield from walk(mcap.records(data, len(mcap.MAGIC)))
