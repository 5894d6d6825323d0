"""Recover the readable part of a damaged rosbag2 bag, and read bags with that fallback.

A rosbag2 bag whose storage file is truncated (e.g. the recorder was killed) or corrupt cannot
be opened, or read to its end, by rosbags. Its readable part is then recovered directly from
the bytes of the sqlite3 or mcap file (:class:`Recovery`, with
:mod:`~grasp_state_monitor.bags.sqlite_recovery` and
:mod:`~grasp_state_monitor.bags.mcap_recovery`: only what the damage touches is lost) and
deserialized with rosbags as usual. :func:`iter_bag_samples` reads a bag with rosbags, falls
back on the recovery, says where the storage is damaged and how many messages were read on
either side (:class:`BagDamageError`), and adds the checks of
:mod:`~grasp_state_monitor.bags.integrity` (mcap CRCs, message counts).

Floor 3 of the package (rosbags only): it knows bags and storage formats, not the supervisor.
Times are nanoseconds in the storage records and bag seconds (float) in the samples.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.bags.integrity import (
    Damage,
    declared_counts,
    message_count_problem,
    storage_crc_problems,
)
from grasp_state_monitor.bags.mcap_recovery import McapRecovery
from grasp_state_monitor.bags.reader import (
    BagError,
    read_samples,
    Sample,
    samples_from_cdr,
    TopicMap,
)
from grasp_state_monitor.bags.sqlite_recovery import SqliteRecovery

__all__ = ['BagDamageError', 'Recovery', 'iter_bag_samples', 'salvage_messages']


class BagDamageError(BagError):
    """A bag's storage is damaged; its readable part was recovered and yielded.

    The message names the bag, the damaged byte ranges and how many messages were read on
    either side of the damage (and how many are lost, when ``metadata.yaml`` says how many
    there were).
    """


def _key(sample: Sample) -> tuple[Any, ...]:
    """Return the identity of a sample, to match two reads of one bag (NaN-safe)."""
    return (type(sample).__name__, sample.receive, getattr(sample, 'finger', ''),
            getattr(sample, 'which', ''))


#: Parts of a reader error that mean the storage file is damaged (not a topic or type error).
_STORAGE_DAMAGE = (': cannot open bag: ', ': bag is truncated or corrupt after ',
                   ': not a rosbag2 bag: the directory has no metadata.yaml')


def iter_bag_samples(bag: str | os.PathLike[str], topics: TopicMap) -> Iterator[Sample]:
    """Yield a bag's samples, with the checks and the recovery that rosbags does not make.

    * A storage file that rosbags cannot read to its end is recovered (:class:`Recovery`),
      as :func:`_read_with_recovery` says; :class:`BagDamageError` says where it is damaged.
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
    except BagDamageError:
        raise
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
    read a rosbag2 bag's storage file to its end (damaged: it cannot be opened, or a chunk
    cannot be read), the messages that remain readable are recovered (:class:`Recovery`):
    those not yielded yet are yielded, then :class:`BagDamageError` says where the storage is
    damaged and what was read on either side. Recovery continues only if it reproduces the
    last message already yielded (same order), so nothing is doubled.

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
        recovery = Recovery(bag)
        extra = 0
        try:
            for sample in _continued(samples_from_cdr(recovery, topics, Path(bag),
                                                      recovery.left_out), yielded, last):
                extra += 1
                yield sample
        except BagError as inner:
            if extra == 0:
                raise exc from None
            raise BagError(f'{text}; {_recovered(extra, yielded)}, then: {inner}') from exc
        said = recovery.describe()
        if said is not None:
            raise BagDamageError(f'{bag}: {said}') from exc
        if extra == 0:
            raise
        raise BagError(f'{text}; {_recovered(extra, yielded)}') from exc


def _recovered(extra: int, yielded: int) -> str:
    """Say how many messages the recovery read, after ``yielded`` read before the damage.

    >>> _recovered(1436, 0)
    '1436 messages recovered from the readable part'
    >>> _recovered(10, 5)
    '10 more messages recovered from the readable part'
    """
    more = ' more' if yielded else ''
    return f'{extra}{more} messages recovered from the readable part'


def _continued(recovered: Iterator[Sample], yielded: int, last: Sample | None
               ) -> Iterator[Sample]:
    """Yield the recovered samples that come after the ``yielded`` ones (``last`` the last).

    While the recovery reproduces rosbags' order (its sample ``yielded - 1`` is ``last``),
    the first ``yielded`` are skipped; in another order, only those later in bag time than
    ``last`` are given, so that nothing is doubled.
    """
    same_order = True
    for index, sample in enumerate(recovered):
        if same_order and index < yielded:
            if index == yielded - 1 and last is not None and _key(sample) != _key(last):
                same_order = False
            continue
        if same_order or last is None or sample.receive > last.receive:
            yield sample


class Recovery:
    """The readable part of a damaged rosbag2 bag: its messages (iterate), then its damage.

    For bags that rosbags cannot read to their end: every storage file in name order,
    recovered by :class:`~grasp_state_monitor.bags.sqlite_recovery.SqliteRecovery` or
    :class:`~grasp_state_monitor.bags.mcap_recovery.McapRecovery`. Iterating yields
    ``(topic, msgtype, timestamp_ns, cdr_bytes)`` in storage order (recording order for
    bags written by rosbag2 or rosbags); after it, :attr:`damage` lists the damaged byte
    ranges, each with the number of messages read before it, and :meth:`describe` says it
    in words.

    Args:
        bag: A rosbag2 directory.

    Raises:
        BagError: (iterating) if the bag has no sqlite3 or mcap storage file.
    """

    def __init__(self, bag: str | os.PathLike[str]) -> None:
        self.bag = Path(bag)
        self.damage: list[Damage] = []
        self.count = 0
        #: Recovered messages that cannot be decoded (damaged: left out): topic, time (s).
        self.undecodable: list[tuple[str, float]] = []

    def __iter__(self) -> Iterator[tuple[str, str, int, bytes]]:
        """Yield the recovered messages of every storage file."""
        files = sorted(p for p in self.bag.iterdir() if p.suffix in ('.db3', '.mcap'))
        if not files:
            raise BagError(f'{self.bag}: no .db3 or .mcap storage file to recover messages '
                           'from')
        for file in files:
            before = self.count
            part = SqliteRecovery(file) if file.suffix == '.db3' else McapRecovery(file)
            for message in part:
                self.count += 1
                yield message
            self.damage += [replace(d, read_before=d.read_before + before)
                            for d in part.damage]

    def left_out(self, topic: str, t_s: float) -> None:
        """Note a recovered message of ``topic`` at bag time ``t_s`` that cannot be decoded."""
        self.undecodable.append((topic, t_s))

    def describe(self) -> str | None:
        """Say where the storage is damaged and how many messages were read on either side.

        None if the recovery found no damage. The number of messages lost is given when
        ``metadata.yaml`` says how many the bag holds.
        """
        shown = _narrowest(self.damage)
        if not shown:
            return None
        first = min(shown, key=lambda d: d.read_before)
        read = _read_around(first.read_before, first.read_in,
                            self.count - first.read_before - first.read_in)
        declared = declared_counts(self.bag)
        total = declared.get('messages') if declared is not None else None
        kept = self.count - len(self.undecodable)
        lost = f'; {total - kept} of {total} are lost' if (
            total is not None and total > kept) else ''
        files = dict.fromkeys(d.file for d in shown)
        where = '; '.join(f'{name} is damaged {_ranges(name, shown, self.damage)}'
                          for name in files)
        left = ''
        if self.undecodable:
            topic, t_s = self.undecodable[0]
            n = len(self.undecodable)
            left = (f' ({n} of them cannot be decoded and {"is" if n == 1 else "are"} left '
                    f'out, the first on {topic} at {t_s:.3f} s)')
        return f'{where}: {read}{left}{lost}'


def _read_around(before: int, inside: int, after: int) -> str:
    """Say how many messages were read before the damage, within it and after it.

    >>> _read_around(1056, 0, 738)
    '1056 messages were read before the damage and 738 after it'
    >>> _read_around(0, 3000, 0)
    'no message was read before the damage, 3000 within it (they may be wrong)'
    """
    parts = [f'{before} messages were read before the damage' if before else
             'no message was read before the damage']
    if inside:
        parts.append(f'{inside} within it (they may be wrong)')
    if after:
        parts.append(f'{after} after it')
    return ', '.join(parts[:-1]) + ' and ' + parts[-1] if len(parts) == 3 else (
        ' and '.join(parts) if after and not inside else ', '.join(parts))


def _narrowest(damage: list[Damage]) -> list[Damage]:
    """Return the damaged ranges that hold no narrower one, in the order found.

    The range of a chunk that fails its CRC holds those of its records that cannot be read.
    """
    return [d for d in damage if not any(
        o is not d and o.file == d.file and d.start <= o.start and o.stop <= d.stop
        and o.stop > o.start and (o.start, o.stop) != (d.start, d.stop) for o in damage)]


#: Damaged ranges said one by one in an error (the others are counted).
_SAID_RANGES = 3


def _ranges(name: str, shown: list[Damage], damage: list[Damage]) -> str:
    """Say the damaged ranges of file ``name``, and the chunks around them that fail a CRC."""
    mine = sorted((d for d in shown if d.file == name), key=lambda d: (d.start, d.stop))
    parts = [f'at bytes {d.start} to {d.stop - 1} ({d.what})' if d.stop > d.start
             else f'({d.what})' for d in mine[:_SAID_RANGES]]
    if len(mine) > _SAID_RANGES:
        more = len(mine) - _SAID_RANGES
        parts.append(f'and in {more} more place{"s" if more > 1 else ""}')
    around = [o for o in damage if o.file == name and o not in shown and any(
        o.start <= d.start and d.stop <= o.stop for d in mine)]
    notes = [f'the chunk around {"it" if len(mine) == 1 else "them"}, bytes {o.start} to '
             f'{o.stop - 1}, fails its CRC, so its other messages may be wrong too'
             for o in around]
    return ', '.join(parts) + ''.join(f'; {note}' for note in notes)


def salvage_messages(bag: str | os.PathLike[str]) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield ``(topic, msgtype, timestamp_ns, cdr_bytes)`` from what is left of a rosbag2 bag.

    The messages of :class:`Recovery`: for bags that rosbags refuses to open or to read to
    their end (a sqlite3 file cut short or with damaged pages; an mcap file cut short,
    without its summary, or with damaged chunks or records).

    Raises:
        BagError: if the bag has no sqlite3 or mcap storage file.
    """
    return iter(Recovery(bag))
