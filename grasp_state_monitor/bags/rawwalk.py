"""The raw messages of a rosbag2 bag in rosbags' order, piece by piece, with the checks made.

rosbags' :class:`~rosbags.rosbag2.Reader` yields ``(connection, time, raw)`` one message at
a time through two generators; the integrity checks
(:mod:`~grasp_state_monitor.bags.integrity`: mcap CRCs, message counts) then read the
storage again. A walk here reads the same messages in the same order, in pieces of a given
number of messages, so that a replay's memory is set by the piece, not by the bag:

* one sqlite3 file (:func:`sqlite3_pieces`): the very query rosbags' storage reader runs (so
  the same order, ties included), fetched a piece at a time; the storage's message counts
  come from the counting rosbags' reader made when it opened the file;
* one mcap file with a chunk index (:func:`mcap_pieces`): one pass over the file, record by
  record (:class:`~grasp_state_monitor.bags.mcap.ChunkWalk`: CRCs, counts, the messages of
  the chunks), the messages put in the order of rosbags' indexed reader; only chunks whose
  log times overlap are held together;
* any other bag (:func:`rosbags_pieces`): rosbags' own messages, then the separate checks.

A walk yields :class:`RawPiece` objects and, when it finds that the bag is not read this
way (a CRC that fails, counts that differ from ``metadata.yaml``, an error of rosbags), one
string saying why, then nothing more: the pieces yielded before may then be wrong, and the
caller reads the bag otherwise.

Floor 3 of the package (the storage formats; rosbags' readers).
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
from dataclasses import dataclass
from itertools import islice
from operator import itemgetter
from pathlib import Path
from typing import Any

from grasp_state_monitor.bags import mcap
from grasp_state_monitor.bags.integrity import (
    counts_problem,
    declared_counts,
    message_count_problem,
    storage_crc_problems,
    storage_files,
)

__all__ = ['COUNTS_DIFFER', 'PieceSizes', 'Pieces', 'RawPiece', 'mcap_pieces',
           'rosbags_pieces', 'sqlite3_pieces']

#: Why a walk stops when the storage holds other message counts than ``metadata.yaml`` says.
COUNTS_DIFFER = 'message counts differ from metadata.yaml'


@dataclass
class RawPiece:
    """Consecutive raw messages of a bag's wanted connections, in rosbags' reading order.

    Attributes:
        conn_ids: The id of each message's connection (rosbags' bag-level connection).
        times: Bag time of each message (ns).
        raws: The raw CDR of each message.
    """

    conn_ids: list[int]
    times: list[int]
    raws: list[bytes]

    def __len__(self) -> int:
        """Return the number of messages."""
        return len(self.times)


#: A walk: pieces of messages; a string (the last item) says why the walk stopped short.
Pieces = Iterator[RawPiece | str]


class PieceSizes:
    """The sizes (messages) of a walk's successive pieces.

    ``size`` each; with ``first``, a ramp before: ``first``, twice that, ... while below
    ``size`` (a reader that waits for the first piece gets one sooner).

    >>> sizes = PieceSizes(20, first=4)
    >>> [sizes.advance() for _ in range(5)]
    [4, 8, 16, 20, 20]
    """

    def __init__(self, size: int, first: int | None = None) -> None:
        self.size = size
        #: The size of the next piece.
        self.current = size if first is None else min(first, size)

    def advance(self) -> int:
        """Return the size of the next piece, and move on to the one after it."""
        current = self.current
        self.current = min(2 * current, self.size)
        return current


def _sizes(size: int | PieceSizes) -> PieceSizes:
    return size if isinstance(size, PieceSizes) else PieceSizes(size)


def _connmap(storage: Any, wanted: Collection[Any]) -> dict[int, Any]:
    """Map a storage's connection ids to the wanted bag-level connections.

    The match of rosbags' ``DirectoryReader.messages``: same topic, type and extension, and
    the same type hash where both have one; the first wanted connection that matches.
    """
    out = {}
    for x in storage.connections:
        conn = next((y for y in wanted if y.topic == x.topic and y.msgtype == x.msgtype
                     and y.ext == x.ext and (not x.digest or not y.digest
                                             or y.digest == x.digest)), None)
        if conn is not None:
            out[x.id] = conn
    return out


def _one_storage(bag: Path, reader: Any, kind: type) -> Any:
    """Return the one storage reader of an open bag if it is a ``kind``, its bag's only file.

    None for a bag of several files, with other storage files beside, or compressed.
    """
    storage_reader: Any = getattr(reader, 'storage', None)
    storages: Any = getattr(storage_reader, 'storages', None)
    if not storages or len(storages) != 1 or not isinstance(storages[0], kind):
        return None
    storage: Any = storages[0]
    if getattr(storage_reader.metadata, 'compression_mode', None) or (
            [f.name for f in storage_files(bag)] != [Path(storage.path).name]):
        return None
    return storage


# -- sqlite3 -----------------------------------------------------------------------------------


def _sqlite3_held(storage: Any, name: str) -> dict[str, int]:
    """Return a sqlite3 file's message counts, from what rosbags' reader counted on opening.

    The keys of :func:`~grasp_state_monitor.bags.integrity.declared_counts`; messages whose
    topic id no topic has count under the topic ''.
    """
    total = int(storage.metadata.message_count)
    out = {'messages': total, f'messages in {name}': total}
    known = 0
    for conn in storage.connections:
        key = f'messages on {conn.topic}'
        out[key] = out.get(key, 0) + int(conn.msgcount)
        known += int(conn.msgcount)
    if total != known:
        out['messages on '] = out.get('messages on ', 0) + total - known
    return out


def _sqlite3_query(ids: Collection[int]) -> str:
    """Return the query of rosbags' ``Sqlite3Reader.messages`` (no time bounds), word for word.

    So that sqlite orders the messages (ties included) as for rosbags.
    """
    return ' '.join(['SELECT topics.id,messages.timestamp,messages.data',
                     'FROM messages JOIN topics ON messages.topic_id=topics.id',
                     f'WHERE topics.id IN ({",".join("?" for _ in ids)})',
                     'ORDER BY timestamp'])


def sqlite3_pieces(bag: Path, reader: Any, wanted: Collection[Any],
                   size: int | PieceSizes) -> Pieces | None:
    """Return the walk of an open one-file sqlite3 bag, None for another bag.

    Args:
        bag: The rosbag2 directory.
        reader: rosbags' open ``rosbags.rosbag2.Reader`` of it.
        wanted: The bag-level connections to read.
        size: Messages per piece (or the sizes of the pieces in turn).
    """
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

    storage = _one_storage(bag, reader, Sqlite3Reader)
    if storage is None or storage.dbconn is None:
        return None
    connmap = _connmap(storage, wanted)
    declared = declared_counts(bag)
    problem = None if declared is None else counts_problem(
        bag, declared, _sqlite3_held(storage, Path(storage.path).name))
    return _sqlite3_walk(storage, {cid: conn.id for cid, conn in connmap.items()},
                         problem, size)


def _sqlite3_walk(storage: Any, ids: dict[int, int], problem: str | None,
                  size: int | PieceSizes) -> Pieces:
    """Fetch the rows of the storage's connections ``ids`` (storage id -> bag-level id)."""
    if problem is not None:
        yield COUNTS_DIFFER
        return
    if not ids:
        return
    import apsw  # rosbags' sqlite3 binding

    topic_ids = tuple(set(ids))
    try:
        cursor = storage.dbconn.execute(_sqlite3_query(topic_ids), topic_ids)
        sizes = _sizes(size)
        while rows := list(islice(cursor, sizes.advance())):
            cids, times, raws = (list(col) for col in zip(*rows, strict=True))
            if not all(type(t) is int for t in times):
                yield 'a message row whose bag time is not an integer (a damaged row)'
                return
            yield RawPiece(list(map(ids.__getitem__, cids)), times, raws)
    except apsw.Error as exc:   # a damaged file: rosbags' reader raises the same
        yield f'rosbags: {type(exc).__name__}'


# -- mcap --------------------------------------------------------------------------------------


def _clusters(chunks: list[Any]) -> list[list[int]]:
    """Group index chunks whose messages interleave; return their offsets, in reading order.

    rosbags merges the chunks by (log time, chunk offset): taken in the order of their
    start, a chunk begins a new group when it starts after every chunk of the group ended,
    or at the very time the group ends while it lies after them in the file (its messages
    of that time come after theirs). Each group's messages then all come after those of
    the group before.
    """
    groups: list[list[int]] = []
    reach = last = -1
    for info in sorted(chunks, key=lambda c: (c.message_start_time, c.chunk_start_offset)):
        start, offset = info.message_start_time, info.chunk_start_offset
        if not groups or start > reach or (start == reach and offset > last):
            groups.append([])
        groups[-1].append(offset)
        reach = max(reach, info.message_end_time) if len(groups[-1]) > 1 else (
            info.message_end_time)
        last = max(last, offset) if len(groups[-1]) > 1 else offset
    return groups


class _Pieces:
    """Gather messages ``(channel, time, raw)`` into pieces of ``size`` (or its sizes)."""

    def __init__(self, ids: dict[int, int], size: int | PieceSizes) -> None:
        self.ids, self.sizes = ids, _sizes(size)
        self.held: list[tuple[int, int, bytes]] = []

    def add(self, messages: list[tuple[int, int, bytes]]) -> Iterator[RawPiece]:
        """Take messages; yield the pieces that are full."""
        self.held.extend(messages)
        while len(self.held) >= self.sizes.current:
            size = self.sizes.advance()
            piece, self.held = self.held[:size], self.held[size:]
            yield self._piece(piece)

    def rest(self) -> Iterator[RawPiece]:
        """Yield what is left, as the last piece."""
        if self.held:
            yield self._piece(self.held)
            self.held = []

    def _piece(self, messages: list[tuple[int, int, bytes]]) -> RawPiece:
        ids = self.ids
        return RawPiece([ids[m[0]] for m in messages], [m[1] for m in messages],
                        [m[2] for m in messages])


def mcap_pieces(bag: Path, reader: Any, wanted: Collection[Any], size: int | PieceSizes
                ) -> Pieces | None:
    """Return the walk of an open one-file mcap bag with a chunk index, None for another bag.

    rosbags reads the chunks of the summary's chunk index that hold a wanted channel (by
    the index's message counts), keeps their messages within the index's log times, sorts
    each chunk's by log time (stably) and merges the chunks by (log time, chunk offset):
    the walk gives that order, a group of overlapping chunks (:func:`_clusters`) at a time.

    Args:
        bag: The rosbag2 directory.
        reader: rosbags' open ``rosbags.rosbag2.Reader`` of it.
        wanted: The bag-level connections to read.
        size: Messages per piece (or the sizes of the pieces in turn).
    """
    from rosbags.rosbag2.storage_mcap import McapReader

    storage = _one_storage(bag, reader, McapReader)
    if storage is None or not storage.chunks:
        return None
    connmap = _connmap(storage, wanted)
    ids = {x.id: connmap[x.id].id for x in storage.connections if x.id in connmap}
    return _mcap_walk(bag, Path(storage.path), list(storage.chunks), ids, size)


def _mcap_walk(bag: Path, file: Path, chunks: list[Any], ids: dict[int, int],
               size: int | PieceSizes) -> Pieces:
    """Walk an mcap file (see :func:`mcap_pieces`); ``ids``: channel id -> bag-level id."""
    index = {info.chunk_start_offset: info for info in chunks}
    if len(index) != len(chunks):
        yield 'the mcap chunk index lists a chunk twice'
        return
    read = [info for info in chunks if any(info.channel_count.get(c, 0) for c in ids)]
    groups = _clusters(read)
    group_of = {offset: g for g, offsets in enumerate(groups) for offset in offsets}
    left = [len(offsets) for offsets in groups]
    held: dict[int, list[tuple[int, list[mcap.Message]]]] = {}
    done = 0
    out = _Pieces(ids, size)
    walk = mcap.ChunkWalk(file, ids)
    for offset, sizes, messages in walk:
        info = index.get(offset)
        g = group_of.get(offset)
        if info is None or g is None:
            continue                        # a chunk rosbags does not read
        if sizes != (info.compression, info.compressed_size, info.uncompressed_size):
            yield 'the mcap chunk index does not match the chunks'
            return
        start, stop = info.message_start_time, info.message_end_time + 1
        held.setdefault(g, []).append((offset, [m for m in messages
                                                if start <= m[1] < stop]))
        left[g] -= 1
        while done < len(groups) and left[done] == 0:
            yield from out.add(_merged(held.pop(done, [])))
            done += 1
    if walk.problem is not None:
        yield 'an mcap CRC fails' if walk.crc_failed else f'mcap: {walk.problem}'
        return
    if done < len(groups):
        yield 'a chunk of the mcap index is not in the file'
        return
    yield from out.rest()
    yield from _mcap_counts(bag, file.name, walk.counts)


def _merged(chunks: list[tuple[int, list[mcap.Message]]]) -> list[mcap.Message]:
    """Return the messages of chunks ``(offset, messages)`` by (log time, offset), stably."""
    if len(chunks) == 1:
        return sorted(chunks[0][1], key=itemgetter(1))
    keyed = [(m[1], offset, k, m) for offset, messages in chunks
             for k, m in enumerate(messages)]
    keyed.sort(key=itemgetter(0, 1, 2))
    return [k[3] for k in keyed]


def _mcap_counts(bag: Path, name: str, counts: dict[str, int]) -> Iterator[str]:
    """Yield :data:`COUNTS_DIFFER` if the file's counts are not those of ``metadata.yaml``."""
    total = sum(counts.values())
    held = {'messages': total, f'messages in {name}': total}
    held.update({f'messages on {topic}': n for topic, n in counts.items()})
    declared = declared_counts(bag)
    if declared is not None and counts_problem(bag, declared, held) is not None:
        yield COUNTS_DIFFER


# -- any other bag -------------------------------------------------------------------------------


def rosbags_pieces(bag: Path, reader: Any, wanted: Collection[Any], size: int | PieceSizes
                   ) -> Pieces:
    """Walk a bag with rosbags' own reader of it, then make the integrity checks.

    Args:
        bag: The rosbag2 directory.
        reader: rosbags' open ``rosbags.rosbag2.Reader`` of it (one bag: it yields
            AnyReader's order, without its merge).
        wanted: The bag-level connections to read.
        size: Messages per piece (or the sizes of the pieces in turn).
    """
    if storage_crc_problems(bag):
        yield 'an mcap CRC fails'
        return
    piece = RawPiece([], [], [])
    sizes = _sizes(size)
    try:
        for conn, t_ns, raw in reader.messages(connections=wanted):
            piece.conn_ids.append(conn.id)
            piece.times.append(t_ns)
            piece.raws.append(raw)
            if len(piece) >= sizes.current:
                sizes.advance()
                yield piece
                piece = RawPiece([], [], [])
    except Exception as exc:  # rosbags' and the storage plugins' own errors
        yield f'rosbags: {type(exc).__name__}'
        return
    if len(piece):
        yield piece
    if message_count_problem(bag) is not None:
        yield COUNTS_DIFFER
