"""Checks of a rosbag2 bag that rosbags does not make: mcap CRCs and message counts.

* :func:`storage_crc_problems`: the chunks (and data sections) of a bag's mcap files that
  fail their CRC-32;
* :func:`message_count_problem`: the message counts that ``metadata.yaml`` states (total,
  per storage file, per topic) against the messages the storage files hold;
* :class:`Damage`: a damaged byte range that the recovery of a bag found.

Both read an mcap file one record at a time (the memory is set by its largest chunk).

Floor 3 of the package (the storage formats; PyYAML for metadata.yaml).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grasp_state_monitor.bags import mcap

__all__ = [
    'Damage',
    'counts_problem',
    'declared_counts',
    'message_count_problem',
    'storage_crc_problems',
    'storage_files',
    'storage_topic_counts',
]


@dataclass(frozen=True)
class Damage:
    """A damaged byte range of a storage file, as the recovery of a bag found it.

    Attributes:
        file: The storage file's name.
        start: First damaged byte (offset in the file).
        stop: The byte after the last damaged one.
        what: What is wrong there, in words ('the chunk fails its CRC', ...).
        read_before: Messages the recovery had read before it.
        read_in: Messages the recovery read from within it (those of a chunk that fails
            its CRC: they may be wrong).
    """

    file: str
    start: int
    stop: int
    what: str
    read_before: int
    read_in: int = 0


def storage_crc_problems(bag: Path) -> list[str]:
    """Return the CRC failures of a rosbag2 bag's mcap files, each named by its file."""
    return [f'{file.name}: {problem}' for file in sorted(bag.glob('*.mcap'))
            for problem in mcap.crc_problems(file)]


def storage_topic_counts(file: Path) -> dict[str, int] | None:
    """Return the number of messages per topic in a storage file, None if unreadable."""
    import sqlite3

    if file.suffix == '.mcap':
        return mcap.topic_counts(file)
    try:
        conn = sqlite3.connect(f'file:{file}?immutable=1', uri=True)
        try:
            names = dict(conn.execute('SELECT id, name FROM topics').fetchall())
            rows = conn.execute('SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id'
                                ).fetchall()
        finally:
            conn.close()
    except sqlite3.Error:
        return None
    return {str(names.get(tid, '')): int(n) for tid, n in rows}


def storage_files(bag: Path) -> list[Path]:
    """Return the storage files (``.db3``, ``.mcap``) of a bag directory, sorted."""
    return sorted(p for p in bag.iterdir() if p.suffix in ('.db3', '.mcap'))


def _declared_counts(info: Any) -> dict[str, int]:
    """Return the message counts a metadata.yaml states: the total, per file, per topic."""
    out = {'messages': int(info['message_count'])}
    for entry in info.get('files') or []:
        if 'message_count' in entry:
            out[f'messages in {entry["path"]}'] = int(entry['message_count'])
    for entry in info.get('topics_with_message_count') or []:
        out[f'messages on {entry["topic_metadata"]["name"]}'] = int(entry['message_count'])
    return out


def _held_counts(bag: Path) -> dict[str, int] | None:
    """Return the message counts of a bag's storage, with the keys of :func:`_declared_counts`."""
    out = {'messages': 0}
    for file in storage_files(bag):
        counts = storage_topic_counts(file)
        if counts is None:
            return None
        out[f'messages in {file.name}'] = sum(counts.values())
        out['messages'] += sum(counts.values())
        for name, n in counts.items():
            out[f'messages on {name}'] = out.get(f'messages on {name}', 0) + n
    return out


def declared_counts(bag: Path) -> dict[str, int] | None:
    """Return the message counts a bag's ``metadata.yaml`` states, None if unreadable.

    Keys: ``'messages'`` (the total), ``'messages in <file>'``, ``'messages on <topic>'``.
    """
    import yaml

    # libyaml's safe loader where PyYAML has it: the same documents, a tenth of the time.
    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
    try:
        info = yaml.load((bag / 'metadata.yaml').read_text(encoding='utf-8'), Loader=loader)
        return _declared_counts(info['rosbag2_bagfile_information'])
    except (OSError, yaml.YAMLError, AttributeError, KeyError, TypeError, ValueError):
        return None


def counts_problem(bag: Path, declared: dict[str, int], held: dict[str, int]) -> str | None:
    """Return what is wrong when the declared and held message counts differ, None if not.

    Both have the keys of :func:`declared_counts`; a count the storage lacks is 0.
    """
    wrong = [f'{n} {what} (the storage holds {held.get(what, 0)})'
             for what, n in declared.items() if held.get(what, 0) != n]
    if not wrong:
        return None
    return (f'{bag}: metadata.yaml says {", ".join(wrong)}: the bag was changed after it was '
            'recorded (the results cover the messages it holds)')


def message_count_problem(bag: Path) -> str | None:
    """Return what is wrong when ``metadata.yaml`` and the storage disagree on the messages.

    The total, the count of each storage file and the count of each topic are compared.
    None if they agree, or if either cannot be read (rosbags then says what is wrong).
    """
    declared = declared_counts(bag)
    if declared is None:
        return None
    held = _held_counts(bag)
    if held is None:
        return None
    return counts_problem(bag, declared, held)
