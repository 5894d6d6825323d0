"""Decode the CDR of the monitor's two input types straight into numpy columns.

rosbags deserializes a message into a Python object, field by field; the offline analysis
of a whole bag needs a few fields of thousands of messages as arrays. This decoder reads
them from the raw CDR (ROS 2, little or big endian, as rosbag2 stores it) of
``geometry_msgs/msg/PointStamped`` (header stamp, frame_id, ``point.x``) and
``sensor_msgs/msg/JointState`` (header stamp, names, positions, velocities, efforts) in
array operations:

* messages are grouped by byte length; a group whose messages share every byte outside the
  numbers (frame id, joint names, array lengths: the layout) is one ``(messages, bytes)``
  matrix whose number columns are read as float64 or int32 at once;
* a message whose layout differs from the first of its group is decoded on its own, with
  :func:`struct.unpack_from`.

Both give what rosbags' deserialization gives, value for value (checked against it on every
message of the test bags, both storages). Times: header stamps in s (``sec + nanosec *
1e-9``, as :mod:`~grasp_state_monitor.bags.reader` computes them); angles in rad, rates in
rad/s, efforts in N m, contact locations in the bag's length unit.

Floor 3 of the package (numpy and the standard library only).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import struct

from grasp_state_monitor.bags.reader import BagError
import numpy as np

__all__ = ['JOINTS_MAX', 'ContactColumns', 'JointColumns', 'decode_joint_states',
           'decode_point_stamped']

_NAN = float('nan')
#: Most joints a JointState decoded in columns may name: far more than any hand. A wider one
#: would make every message of its piece as wide (one of 2M names: 15 GB for 360 messages);
#: :func:`decode_joint_states` refuses it, and the batch replay leaves the bag to the
#: messages.
JOINTS_MAX = 4096


@dataclass(frozen=True)
class ContactColumns:
    """PointStamped messages as columns (one entry per message).

    Attributes:
        stamp: Header stamps (s), ``sec + nanosec * 1e-9`` (0 when the stamp is 0).
        x: ``point.x`` (the contact location, m; NaN = no contact).
        frame_id: Header frame id of each message.
    """

    stamp: np.ndarray
    x: np.ndarray
    frame_id: list[str]


@dataclass(frozen=True)
class JointColumns:
    """JointState messages as columns (one row per message).

    Attributes:
        stamp: Header stamps (s), ``sec + nanosec * 1e-9`` (0 when the stamp is 0).
        layout: Index into ``layouts`` of each message.
        layouts: The distinct ``(names, positions, velocities, efforts)`` array lengths, with
            the names: ``(names tuple, n_position, n_velocity, n_effort)``.
        position: ``(messages, joints)`` positions (rad), NaN-padded beyond a message's own.
        velocity: Velocities (rad/s), the same shape; NaN where the message has none.
        effort: Efforts (N m), the same shape; NaN where the message has none.
    """

    stamp: np.ndarray
    layout: np.ndarray
    layouts: list[tuple[tuple[str, ...], int, int, int]]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    def column(self, joint: str, values: np.ndarray) -> np.ndarray:
        """Return the values (one of the three matrices) of ``joint``; NaN where it is absent.

        A name given twice in a message counts by its last entry (as the supervisor routes
        a JointState, by a mapping of the names).
        """
        where = np.array([{n: i for i, n in enumerate(names)}.get(joint, -1)
                          for names, *_ in self.layouts] or [-1], dtype=np.int64)
        index = where[self.layout] if len(self.layout) else np.zeros(0, np.int64)
        out = np.full(len(index), _NAN)
        named = index >= 0
        if values.shape[1]:
            rows = np.flatnonzero(named)
            out[rows] = values[rows, index[rows]]
        return out

    def named(self, joint: str) -> np.ndarray:
        """Return whether each message names ``joint``."""
        has = np.array([joint in names for names, *_ in self.layouts] or [False])
        return has[self.layout] if len(self.layout) else np.zeros(0, bool)


# -- one message, with struct ---------------------------------------------------------------


class _Cursor:
    """Read CDR primitives from one message (after its 4-byte encapsulation header)."""

    __slots__ = ('data', 'end', 'pos')

    def __init__(self, data: bytes) -> None:
        data = bytes(data)
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise BagError(f'not a CDR message (encapsulation header {data[:4].hex()})')
        self.data = data
        self.end = '<' if data[1] == 1 else '>'
        self.pos = 0

    def align(self, n: int) -> None:
        self.pos = (self.pos + n - 1) & -n

    def unpack(self, fmt: str, size: int, align: int) -> tuple[object, ...]:
        self.align(align)
        if 4 + self.pos + size > len(self.data):
            raise BagError(f'CDR message of {len(self.data)} bytes ends inside a field')
        out = struct.unpack_from(self.end + fmt, self.data, 4 + self.pos)
        self.pos += size
        return out

    def string(self) -> str:
        (n,) = self.unpack('I', 4, 4)
        assert isinstance(n, int)
        start = 4 + self.pos
        if n == 0 or start + n > len(self.data):
            raise BagError('CDR string of a bad length')
        text = self.data[start:start + n - 1].decode('utf-8')
        self.pos += n
        return text

    def doubles(self) -> tuple[tuple[float, ...], int]:
        """Return a sequence of float64 and the byte offset of its first value."""
        (n,) = self.unpack('I', 4, 4)
        assert isinstance(n, int)
        if 8 * n > len(self.data):
            raise BagError('CDR sequence of a bad length')
        if n:  # an empty sequence has no element to align
            self.align(8)
        offset = 4 + self.pos
        values = self.unpack(f'{n}d', 8 * n, 8) if n else ()
        return tuple(float(v) for v in values), offset  # type: ignore[arg-type]


def _header(c: _Cursor) -> tuple[float, str]:
    sec, nanosec = c.unpack('iI', 8, 4)
    assert isinstance(sec, int) and isinstance(nanosec, int)
    return sec + nanosec * 1e-9, c.string()


def _point_one(data: bytes) -> tuple[float, float, str, int]:
    """Return (stamp, x, frame_id, offset of x in the message) of one PointStamped."""
    c = _Cursor(data)
    stamp, frame = _header(c)
    c.align(8)
    offset = 4 + c.pos
    (x,) = c.unpack('d', 8, 8)
    c.unpack('dd', 16, 8)
    assert isinstance(x, float)
    return stamp, x, frame, offset


def _joint_one(data: bytes) -> tuple[float, tuple[str, ...], tuple[tuple[float, ...], ...],
                                     tuple[int, ...]]:
    """Return (stamp, names, (positions, velocities, efforts), offsets of the 3 arrays)."""
    c = _Cursor(data)
    stamp, _ = _header(c)
    (n,) = c.unpack('I', 4, 4)
    assert isinstance(n, int)
    if n > len(data):
        raise BagError('CDR sequence of a bad length')
    names = tuple(c.string() for _ in range(n))
    arrays, offsets = [], []
    for _ in range(3):
        values, offset = c.doubles()
        arrays.append(values)
        offsets.append(offset)
    return stamp, names, tuple(arrays), tuple(offsets)


# -- many messages, in columns --------------------------------------------------------------


def _groups(raws: Sequence[bytes]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Return ``(message indices, (messages, length) uint8 matrix)`` per byte length."""
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
    out = []
    for length in sorted(set(lengths.tolist())):   # (np.unique would import numpy.ma)
        rows = np.flatnonzero(lengths == length)
        buf = b''.join([raws[i] for i in rows.tolist()])
        out.append((rows, np.frombuffer(buf, dtype=np.uint8).reshape(len(rows), int(length))))
    return out


def _numbers(matrix: np.ndarray, offset: int, count: int, dtype: str) -> np.ndarray:
    """Read ``count`` numbers of ``dtype`` at byte ``offset`` of every row of ``matrix``."""
    size = np.dtype(dtype).itemsize * count
    return np.ascontiguousarray(matrix[:, offset:offset + size]).view(dtype).reshape(
        len(matrix), count)


def _same_layout(matrix: np.ndarray, number_spans: Sequence[tuple[int, int]]) -> np.ndarray:
    """Return which rows equal the first row outside the byte spans ``[start, stop)``."""
    keep = np.ones(matrix.shape[1], dtype=bool)
    for start, stop in number_spans:
        keep[start:stop] = False
    return (matrix[:, keep] == matrix[0, keep]).all(axis=1)


def _stamps(matrix: np.ndarray, endian: str) -> np.ndarray:
    sec = _numbers(matrix, 4, 1, endian + 'i4')[:, 0].astype(np.float64)
    nanosec = _numbers(matrix, 8, 1, endian + 'u4')[:, 0].astype(np.float64)
    return sec + nanosec * 1e-9


def decode_point_stamped(raws: Sequence[bytes]) -> ContactColumns:
    """Decode raw CDR ``geometry_msgs/msg/PointStamped`` messages into columns.

    Raises:
        BagError: if a message is not such a CDR message (too short, bad lengths).
    """
    n = len(raws)
    stamp = np.empty(n)
    x = np.empty(n)
    frames: list[str] = [''] * n
    for rows, matrix in _groups(raws):
        _, _, frame0, offset = _point_one(bytes(matrix[0]))
        endian = '<' if matrix[0, 1] == 1 else '>'
        same = _same_layout(matrix, [(4, 12), (offset, offset + 24)])
        good = rows[same]
        stamp[good] = _stamps(matrix[same], endian)
        x[good] = _numbers(matrix[same], offset, 1, endian + 'f8')[:, 0]
        for i in good.tolist():
            frames[i] = frame0
        for i in rows[~same].tolist():
            stamp[i], x[i], frames[i], _ = _point_one(raws[i])
    return ContactColumns(stamp, x, frames)


def decode_joint_states(raws: Sequence[bytes]) -> JointColumns:
    """Decode raw CDR ``sensor_msgs/msg/JointState`` messages into columns.

    Raises:
        BagError: if a message is not such a CDR message (too short, bad lengths), or names
            more than :data:`JOINTS_MAX` joints.
    """
    n = len(raws)
    stamp = np.empty(n)
    layout = np.zeros(n, dtype=np.int64)
    layouts: list[tuple[tuple[str, ...], int, int, int]] = []
    index: dict[tuple[tuple[str, ...], int, int, int], int] = {}
    parts: list[tuple[np.ndarray, list[np.ndarray]]] = []

    def layout_of(names: tuple[str, ...], arrays: tuple[tuple[float, ...], ...]) -> int:
        key = (names, len(arrays[0]), len(arrays[1]), len(arrays[2]))
        if key not in index:
            index[key] = len(layouts)
            layouts.append(key)
        return index[key]

    singles: list[tuple[int, tuple[tuple[float, ...], ...]]] = []
    for rows, matrix in _groups(raws):
        _, names, arrays, offsets = _joint_one(bytes(matrix[0]))
        endian = '<' if matrix[0, 1] == 1 else '>'
        spans = [(4, 12)] + [(o, o + 8 * len(a)) for o, a in zip(offsets, arrays, strict=True)]
        same = _same_layout(matrix, spans)
        good = rows[same]
        stamp[good] = _stamps(matrix[same], endian)
        layout[good] = layout_of(names, arrays)
        parts.append((good, [_numbers(matrix[same], o, len(a), endian + 'f8')
                             for o, a in zip(offsets, arrays, strict=True)]))
        for i in rows[~same].tolist():
            stamp[i], names_i, arrays_i, _ = _joint_one(raws[i])
            layout[i] = layout_of(names_i, arrays_i)
            singles.append((i, arrays_i))
    width = max((max(k[1:]) for k in layouts), default=0)
    if width > JOINTS_MAX:    # the columns would pad every message of the piece to it
        raise BagError(f'a JointState with {width} joints, more than {JOINTS_MAX}: not '
                       'decoded in columns')
    matrices = [np.full((n, width), _NAN) for _ in range(3)]
    for good, values in parts:
        for m, v in zip(matrices, values, strict=True):
            m[good, :v.shape[1]] = v
    for i, arrays_i in singles:
        for m, a in zip(matrices, arrays_i, strict=True):
            m[i, :len(a)] = a
    return JointColumns(stamp, layout, layouts, *matrices)
