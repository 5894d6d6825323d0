"""Recover the messages of a damaged sqlite3 storage file, and find its damaged pages.

A sqlite3 file cut short cannot be opened (its header counts more pages than it holds); one
with damaged pages stops a query at the first of them. The recovery reads a temporary copy
whose page count is set to what remains, reads the rows of ``messages`` in id order and,
at a damaged page, resumes at the first readable row after it, so that only the rows on
damaged pages are lost.

sqlite3 has no checksums: a damaged page is found by walking the b-trees of the file's
tables and indices from their root pages, page by page (a page whose header is not a
b-tree page's, or whose cells or children point outside the page or the file); a row whose
bytes were overwritten without breaking its page comes back changed, unnoticed.

Floor 3 of the package (the storage formats).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import mmap
from pathlib import Path
import shutil
import sqlite3
import struct
import tempfile
from typing import Any

from grasp_state_monitor.bags.integrity import Damage

__all__ = ['SqliteRecovery']

#: What a read of damaged pages raises: sqlite's errors, and its NOMEM (a MemoryError) for a
#: damaged record length that claims more bytes than there are.
_ROW_ERRORS = (sqlite3.DatabaseError, MemoryError)

#: What a file cut short misses.
_CUT = 'missing: the file is cut short'
#: Largest message id searched for rows after a damaged page.
_MAX_ROW_ID = 1 << 48
#: The page types of b-tree pages (interior index, interior table, leaf index, leaf table).
_BTREE = frozenset({0x02, 0x05, 0x0A, 0x0D})
_INTERIOR = frozenset({0x02, 0x05})


class SqliteRecovery:
    """The messages of a damaged sqlite3 file (iterate), then where it is damaged.

    Iterating yields ``(topic, msgtype, timestamp (ns), raw)`` in id order (recording
    order for bags written by rosbag2 or rosbags). After it, :attr:`damage` lists the
    damaged byte ranges (each with the number of messages read before it), :attr:`count`
    how many messages were read, and :attr:`unread` how many stretches of rows could not be
    read (some of them possibly on pages the page walk does not find damaged).

    Args:
        path: The ``.db3`` file.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.damage: list[Damage] = []
        self.count = 0
        self.unread: list[int] = []

    def __iter__(self) -> Iterator[tuple[str, str, int, bytes]]:
        """Yield the recovered messages (see the class docstring)."""
        with tempfile.TemporaryDirectory(prefix='grasp-replay-salvage-') as tmp:
            copy = Path(tmp) / self.path.name
            try:
                shutil.copyfile(self.path, copy)
            except OSError as exc:   # a directory or an unreadable file in the bag
                self.damage.append(Damage(self.path.name, 0, 0, 'the file cannot be read '
                                          f'({exc.strerror or exc})', 0))
                return
            sizes = _set_page_count(copy, self.path.name, self.damage)
            if sizes is None:
                return
            page, declared = sizes
            conn = sqlite3.connect(f'file:{copy}?immutable=1', uri=True)
            try:
                yield from self._rows(conn)
                pages = _damaged_pages(conn, copy, page, declared)
            finally:
                conn.close()
        found = [Damage(self.path.name, (p - 1) * page, p * page, 'the page cannot be read',
                        self.unread[min(i, len(self.unread) - 1)] if self.unread else
                        self.count) for i, p in enumerate(pages)]
        cut = [d for d in self.damage if d.what == _CUT]
        if not cut:   # rows unread on pages the walk finds sound: no byte range to give
            found += [Damage(self.path.name, 0, 0, 'rows cannot be read', before)
                      for before in self.unread[len(pages):]]
        self.damage = [*found, *(Damage(d.file, d.start, d.stop, d.what, self.count)
                                 for d in cut)]

    def _rows(self, conn: Any) -> Iterator[tuple[str, str, int, bytes]]:
        """Yield the readable messages, noting where a stretch of rows cannot be read."""
        try:
            topics = {tid: (name, msgtype) for tid, name, msgtype in
                      conn.execute('SELECT id, name, type FROM topics')}
        except _ROW_ERRORS:
            return
        for tid, t_ns, data in _readable_rows(conn, self._unread):
            if type(t_ns) is not int or not isinstance(data, bytes):
                self._unread()       # a damaged row: its cells are not of their types
            elif tid in topics:
                self.count += 1
                yield topics[tid][0], topics[tid][1], t_ns, data

    def _unread(self) -> None:
        """Note that rows cannot be read after the messages read so far."""
        self.unread.append(self.count)


def _set_page_count(copy: Path, name: str, damage: list[Damage]) -> tuple[int, int] | None:
    """Make a copy cut short readable: its page count is set to the pages it holds.

    Returns the page size (bytes) and the page count the header declared, None if the file
    is not sqlite3. A file cut short is noted in ``damage``.
    """
    with open(copy, 'r+b') as fh:
        header = fh.read(100)
        if len(header) < 100 or not header.startswith(b'SQLite format 3\x00'):
            return None
        page = struct.unpack('>H', header[16:18])[0]
        page = 65536 if page == 1 else page
        size = copy.stat().st_size
        pages = size // page
        (declared,) = struct.unpack('>I', header[28:32])
        if declared > pages or size % page:
            damage.append(Damage(name, pages * page, max(declared * page, size),
                                 _CUT, 0))
        fh.truncate(pages * page)
        fh.seek(28)
        fh.write(struct.pack('>I', pages))
    return page, declared


def _readable_rows(conn: Any, unread: Callable[[], None]) -> Iterator[tuple[int, int, bytes]]:
    """Yield ``(topic_id, timestamp, data)`` of the readable rows of ``messages``, by id.

    The rows are read in id order; at a damaged page the scan resumes at the first readable
    row after it (:func:`_next_readable_id`), and ``unread()`` is called.
    """
    start = -1 << 62
    done = start - 1                      # the highest id yielded
    while True:
        try:
            for rid, tid, t_ns, data in conn.execute(
                    'SELECT id, topic_id, timestamp, data FROM messages WHERE id >= ? '
                    'ORDER BY id', (start,)):
                if rid <= done:           # a damaged index gives an id again, or behind
                    continue
                done = rid
                yield tid, t_ns, data
            return
        except _ROW_ERRORS:
            pass
        unread()
        resume = _next_readable_id(conn, max(start, done + 1))
        if resume is None:
            return
        start = max(resume, start + 1)    # always ahead: the damage is passed, once


def _first_id_from(conn: Any, rid: int) -> int | None:
    """Return the first message id >= ``rid`` if its row can be read, else None."""
    try:
        row = conn.execute('SELECT id, topic_id, timestamp, data FROM messages WHERE id >= ? '
                           'ORDER BY id LIMIT 1', (rid,)).fetchone()
    except _ROW_ERRORS:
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
    try:
        return conn.execute('SELECT 1 FROM messages WHERE id >= ? LIMIT 1',
                            (rid,)).fetchone() is not None
    except _ROW_ERRORS:
        return None


def _damaged_pages(conn: Any, copy: Path, page: int, declared: int) -> list[int]:
    """Return the damaged pages (1-based) of the b-trees of a sqlite3 file, in order.

    The root pages come from ``sqlite_master``; none are found if it cannot be read. Pages
    beyond the end of a file cut short (up to the ``declared`` count) are not walked.
    """
    try:
        roots = [int(r) for (r,) in conn.execute(
            'SELECT rootpage FROM sqlite_master WHERE rootpage > 0')]
    except _ROW_ERRORS:
        return []
    with open(copy, 'rb') as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
        held = len(data) // page
        bad, seen, todo = [], set(), [1, *roots]
        while todo:
            number = todo.pop()
            if number in seen or number > held:
                continue
            seen.add(number)
            children = _page_children(data, number, page, max(held, declared))
            if children is None:
                bad.append(number)
            else:
                todo.extend(children)
    return sorted(bad)


def _page_children(data: mmap.mmap, number: int, page: int, count: int) -> list[int] | None:
    """Return the child pages of a b-tree page, None if its header or cells are unsound."""
    start = (number - 1) * page
    head = start + (100 if number == 1 else 0)
    kind = data[head]
    if kind not in _BTREE:
        return None
    (cells,) = struct.unpack_from('>H', data, head + 3)
    pointers = head + (12 if kind in _INTERIOR else 8)
    if pointers + 2 * cells > start + page:
        return None
    children = []
    for i in range(cells):
        (cell,) = struct.unpack_from('>H', data, pointers + 2 * i)
        if not pointers + 2 * cells <= start + cell < start + page - 4 or not _cell_is_sound(
                data, kind, start + cell, start + page, page):
            return None
        if kind in _INTERIOR:
            children.append(struct.unpack_from('>I', data, start + cell)[0])
    if kind in _INTERIOR:
        children.append(struct.unpack_from('>I', data, head + 8)[0])
    if any(not 1 <= c <= count for c in children):
        return None
    return children


def _varint(data: mmap.mmap, pos: int, end: int) -> tuple[int, int] | None:
    """Return sqlite's variable-length integer at ``pos`` and the position after it."""
    value = 0
    for i in range(9):
        if pos + i >= end:
            return None
        byte = data[pos + i]
        if i == 8:
            return (value << 8) | byte, pos + 9
        value = (value << 7) | (byte & 0x7F)
        if byte < 0x80:
            return value, pos + i + 1
    return None


def _cell_is_sound(data: mmap.mmap, kind: int, cell: int, end: int, page: int) -> bool:
    """Whether a b-tree cell's sizes and record header fit the page.

    A table interior cell is a child and a rowid; the other cells carry a record whose
    header's serial types must add up to its size (a record that spills to overflow pages
    is only checked for a sound header).
    """
    pos = cell + 4 if kind in _INTERIOR else cell
    if kind == 0x05:
        return _varint(data, pos, end) is not None
    size = _varint(data, pos, end)
    if size is None:
        return False
    payload, pos = size
    if kind == 0x0D:
        rowid = _varint(data, pos, end)
        if rowid is None:
            return False
        pos = rowid[1]
    header = _varint(data, pos, end)
    if header is None or not 0 < header[0] <= payload:
        return False
    stop, at, content = pos + header[0], header[1], 0
    if stop > end:
        return False
    while at < stop:
        serial = _varint(data, at, stop)
        if serial is None or serial[0] in (10, 11):
            return False
        content += _SERIAL_SIZES.get(serial[0], (serial[0] - 12) // 2)
        at = serial[1]
    local = payload <= page - 35
    return not local or content == payload - header[0]


#: Bytes of the fixed-size serial types of a record (sqlite file format, 2.1).
_SERIAL_SIZES = {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 6, 6: 8, 7: 8, 8: 0, 9: 0}
