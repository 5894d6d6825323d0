"""The raw messages of a rosbag2 bag in rosbags' order, with its counts checked, in one walk.

rosbags' :class:`~rosbags.rosbag2.Reader` yields ``(connection, time, raw)`` one message at
a time through two generators; the integrity checks
(:func:`~grasp_state_monitor.bags.integrity.message_count_problem`) then count the messages
of the storage again. For the common bag (one sqlite3 file, no per-message compression)
:func:`sqlite3_walk` reads the same rows with the very query rosbags' storage reader runs
(so in the same order, ties included) in one call, and takes the storage's message counts
from the counting rosbags' reader did when it opened the file. For one mcap file,
:func:`mcap_scan` walks the file once (:func:`~grasp_state_monitor.bags.mcap.scan`: CRCs,
counts and the messages of the chunks) and :func:`mcap_walk` puts the messages in the order
of rosbags' indexed reader. Any other bag gives None: the caller then reads it with rosbags'
messages and the separate checks.

Floor 3 of the package (the storage formats; rosbags' readers).
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grasp_state_monitor.bags import mcap
from grasp_state_monitor.bags.integrity import counts_problem, declared_counts, storage_files

__all__ = ['RawWalk', 'mcap_scan', 'mcap_walk', 'sqlite3_walk']


@dataclass
class RawWalk:
    """The raw messages of a bag's wanted connections, in rosbags' reading order.

    Attributes:
        conn_ids: The id of each message's connection (rosbags' bag-level connection).
        times: Bag time of each message (ns).
        raws: The raw CDR of each message.
        counts_problem: What :func:`~grasp_state_monitor.bags.integrity.message_count_problem`
            says of the bag (None: the counts agree).
    """

    conn_ids: list[int]
    times: list[int]
    raws: list[bytes]
    counts_problem: str | None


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


def _sqlite3_rows(storage: Any, ids: Collection[int]) -> list[tuple[int, int, bytes]]:
    """Return ``(topic id, time (ns), raw)`` of the messages of ``ids``, as rosbags reads them.

    The query of rosbags' ``Sqlite3Reader.messages`` with no time bounds, word for word, so
    that sqlite orders the messages (ties included) as for rosbags.
    """
    query = ['SELECT topics.id,messages.timestamp,messages.data',
             'FROM messages JOIN topics ON messages.topic_id=topics.id']
    ids = tuple(set(ids))
    query.append(f'WHERE topics.id IN ({",".join("?" for _ in ids)})')
    query.append('ORDER BY timestamp')
    return list(storage.dbconn.execute(' '.join(query), ids))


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


def sqlite3_walk(bag: Path, reader: Any, wanted: Collection[Any]) -> RawWalk | None:
    """Return the messages of ``wanted`` of an open one-file sqlite3 bag, None for another bag.

    Args:
        bag: The rosbag2 directory.
        reader: rosbags' open ``rosbags.rosbag2.Reader`` of it.
        wanted: The bag-level connections to read.
    """
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

    storage = _one_storage(bag, reader, Sqlite3Reader)
    if storage is None or storage.dbconn is None:
        return None
    connmap = _connmap(storage, wanted)
    rows = _sqlite3_rows(storage, [x.id for x in storage.connections if x.id in connmap]
                         ) if connmap else []
    columns = zip(*rows, strict=True) if rows else ((), (), ())
    cids, times, raws = (list(col) for col in columns)
    ids = {cid: conn.id for cid, conn in connmap.items()}
    declared = declared_counts(bag)
    problem = None if declared is None else counts_problem(
        bag, declared, _sqlite3_held(storage, Path(storage.path).name))
    return RawWalk(list(map(ids.__getitem__, cids)), times, raws, problem)


def mcap_scan(bag: Path) -> mcap.Scan | None:
    """Return the walk of a bag's one storage file if it is a clean mcap file, else None."""
    files = storage_files(bag)
    if len(files) != 1 or files[0].suffix != '.mcap':
        return None
    return mcap.scan(files[0].read_bytes())


def _mcap_order(chunks: list[Any], channels: Collection[int], found: mcap.Scan
                ) -> list[tuple[int, int, bytes]] | None:
    """Return the messages of ``channels`` as rosbags' indexed mcap reader yields them.

    rosbags reads the chunks of the summary's chunk index that hold a wanted channel (by
    the index's message counts), keeps their messages within the index's log times, sorts
    each chunk's by log time (stably) and merges the chunks by (log time, chunk offset).
    None if a chunk of the index is not one of the walk's chunk records, or is twice in it.
    """
    if len({info.chunk_start_offset for info in chunks}) != len(chunks):
        return None
    keyed = []
    seq = 0
    for info in chunks:
        if not any(info.channel_count.get(cid, 0) for cid in channels):
            continue
        entry = found.chunks.get(info.chunk_start_offset)
        if entry is None or entry[0] != (info.compression, info.compressed_size,
                                         info.uncompressed_size):
            return None
        start, stop = info.message_start_time, info.message_end_time + 1
        for message in entry[1]:
            if message[0] in channels and start <= message[1] < stop:
                keyed.append((message[1], info.chunk_start_offset, seq, message))
            seq += 1
    keyed.sort(key=lambda k: k[:3])
    return [k[3] for k in keyed]


def mcap_walk(bag: Path, reader: Any, wanted: Collection[Any], found: mcap.Scan
              ) -> RawWalk | None:
    """Return the messages of ``wanted`` of an open one-file mcap bag, None for another bag.

    Args:
        bag: The rosbag2 directory.
        reader: rosbags' open ``rosbags.rosbag2.Reader`` of it.
        wanted: The bag-level connections to read.
        found: :func:`mcap_scan` of the bag.
    """
    from rosbags.rosbag2.storage_mcap import McapReader

    storage = _one_storage(bag, reader, McapReader)
    if storage is None or not storage.chunks:
        return None
    connmap = _connmap(storage, wanted)
    ids = {x.id: connmap[x.id].id for x in storage.connections if x.id in connmap}
    ordered = _mcap_order(storage.chunks, ids, found) if ids else []
    if ordered is None:
        return None
    name = Path(storage.path).name
    held = {'messages': sum(found.counts.values()),
            f'messages in {name}': sum(found.counts.values())}
    held.update({f'messages on {topic}': n for topic, n in found.counts.items()})
    declared = declared_counts(bag)
    problem = None if declared is None else counts_problem(bag, declared, held)
    return RawWalk([ids[m[0]] for m in ordered], [m[1] for m in ordered],
                   [m[2] for m in ordered], problem)
