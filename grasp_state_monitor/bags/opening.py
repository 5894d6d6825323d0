"""rosbags' reader of a bag, with the message types of definitions met before reused.

Opening a bag with :class:`rosbags.highlevel.AnyReader` parses the message definitions
the bag carries, builds a typestore of them (a class per type) and checks each type's
hash against the one the bag records. A fleet of bags recorded by one hand carries the
same definitions in every bag, so :class:`TypesOnceReader` does that once per process and
set of definitions (:data:`KEPT_TYPESTORES` of them are kept): its connections, errors and
typestore are those of :class:`~rosbags.highlevel.AnyReader`, and only the parsing is not
repeated. The typestore is shared by the readers of those bags (rosbags only reads it).

Floor 3 of the package (the storage formats; rosbags' readers).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from contextlib import ExitStack
from typing import Any

from rosbags.highlevel import AnyReader

__all__ = ['KEPT_TYPESTORES', 'TypesOnceReader', 'definitions_key']

#: Sets of message definitions whose typestores a process keeps.
KEPT_TYPESTORES = 8
#: The typestores built in this process, by :func:`definitions_key`.
_TYPESTORES: dict[Hashable, Any] = {}


def definitions_key(connections: Sequence[Any], is2: bool, default: object) -> Hashable:
    """Return what the typestore of an opened bag depends on.

    Every connection's type, definition (format and text) and type hash, in order, with
    the kind of bag (rosbag2 or ROS 1) and the default typestore (by identity).
    """
    return (is2, id(default), tuple((c.msgtype, str(c.msgdef.format), c.msgdef.data,
                                     c.digest) for c in connections))


class TypesOnceReader(AnyReader):
    """:class:`~rosbags.highlevel.AnyReader` that builds the types of a set of definitions once.

    The first bag of a set of definitions is opened by rosbags as usual (its readers are
    opened a second time for it, to compare its definitions with those kept, unless none
    are kept yet); a later bag with the same definitions gets the typestore built then. A
    bag whose types rosbags refuses raises as with rosbags, every time.
    """

    def _open(self) -> None:
        """Open the readers; reuse the typestore of the same definitions if there is one."""
        assert self.stack is not None
        if not _TYPESTORES:   # none to reuse: rosbags' own open, once, and keep its types
            super()._open()
            _TYPESTORES[definitions_key(self.connections, self.is2,
                                        self.default_typestore)] = self.typestore
            return
        for reader in self.readers:
            self.stack.enter_context(reader)
        connections = [c for reader in self.readers for c in reader.connections]
        key = definitions_key(connections, self.is2, self.default_typestore)
        kept = _TYPESTORES.get(key)
        if kept is not None:
            self.connections, self.typestore = connections, kept
            return
        self.stack.close()      # rosbags' own open, from the start
        self.stack = ExitStack()
        super()._open()
        if len(_TYPESTORES) >= KEPT_TYPESTORES:
            _TYPESTORES.clear()
        _TYPESTORES[key] = self.typestore
