"""Live replay: publish a bag into a running node over DDS, and record what the node says.

* :class:`BagPlayer` reads a bag (rosbag2 sqlite3/mcap or ROS 1, through rosbags'
  AnyReader) and publishes its messages on their topics, keeping the bag's timing scaled by
  a rate factor (2.0 = twice as fast). The serialized bytes of a rosbag2 bag are published
  as they are (no decode, any message type); ROS 1 messages are converted to ROS 2 CDR
  with rosbags. It also publishes ``/clock`` (rosgraph_msgs/msg/Clock) with the bag time of
  every message before the message itself, so that a node with ``use_sim_time`` judges in
  bag time. The bag's own ``/clock`` topic is not republished (one clock source).
* :class:`BagRecorder` subscribes to topics (for example every topic a node publishes,
  :func:`node_output_topics`) in raw form and streams them into a new rosbag2 bag with
  rosbags, stamped with its node's clock (bag time when ``use_sim_time`` is set).

Both take an rclpy node that the caller created (after
:func:`grasp_state_monitor.ros.loopback.confine_dds_to_loopback` and ``rclpy.init``). The
player publishes from the calling thread; the recorder's callbacks run in whatever executor
spins its node. Times are seconds at this interface; bag stamps are nanoseconds.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterator, Mapping
import contextlib
from dataclasses import dataclass, field
import importlib
from pathlib import Path
import threading
import time
from typing import Any

from grasp_state_monitor.bags.reader import BagError

__all__ = [
    'BagPlayer',
    'BagRecorder',
    'PlayStats',
    'bag_topics',
    'message_class',
    'node_output_topics',
]

CLOCK_TOPIC = '/clock'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'

#: Longest sleep (s) between checks of the stop flag while waiting for a message's time.
_SLEEP_SLICE_S = 0.05


def message_class(msgtype: str) -> type:
    """Return the rclpy message class of a ROS 2 type name such as 'sensor_msgs/msg/JointState'.

    Raises:
        BagError: if the type's Python package is not installed.
    """
    parts = msgtype.split('/')
    if len(parts) == 2:           # ROS 1 style 'sensor_msgs/JointState'
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3:
        raise BagError(f'message type {msgtype!r}: expected package/msg/Name')
    pkg, kind, name = parts
    try:
        message_type: type = getattr(importlib.import_module(f'{pkg}.{kind}'), name)
        return message_type
    except (ImportError, AttributeError) as exc:
        raise BagError(f'message type {msgtype}: no ROS 2 Python type installed '
                       f'({type(exc).__name__}: {exc})') from exc


def _ros2_name(msgtype: str) -> str:
    """ROS 2 spelling of a type name (AnyReader reports ROS 1 types as pkg/msg/Name too)."""
    parts = msgtype.split('/')
    return f'{parts[0]}/msg/{parts[1]}' if len(parts) == 2 else msgtype


def bag_topics(bag: str | Path) -> dict[str, str]:
    """Topic -> message type (ROS 2 spelling) of a bag.

    Raises:
        BagError: naming the bag if it cannot be opened.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    path = Path(bag)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            return {c.topic: _ros2_name(c.msgtype) for c in reader.connections}
    except Exception as exc:
        raise BagError(f'{path}: cannot open bag: {type(exc).__name__}: {exc}') from exc


@dataclass
class PlayStats:
    """What a :meth:`BagPlayer.play` call published.

    Attributes:
        counts: Messages published per topic (``/clock`` included).
        bag_duration_s: Bag time covered, first to last message (s).
        wall_duration_s: Wall-clock time the playback took (s).
        max_lag_s: Largest delay of a publication behind its schedule (s).
        stopped: Whether playback was stopped before the end.
    """

    counts: dict[str, int] = field(default_factory=dict)
    bag_duration_s: float = 0.0
    wall_duration_s: float = 0.0
    max_lag_s: float = 0.0
    stopped: bool = False

    @property
    def total(self) -> int:
        """Number of messages published."""
        return sum(self.counts.values())


class BagPlayer:
    """Publish a bag's messages with the bag's timing (scaled), plus ``/clock``.

    Args:
        node: The rclpy node to publish from.
        bag: A rosbag2 directory or a ROS 1 ``.bag`` file.
        rate: Playback speed factor (> 0): bag seconds per wall-clock second.
        topics: Topics to play (default: every topic of the bag except ``/clock``).
        remap: Optional topic renames, bag topic -> published topic.
        publish_clock: Publish ``/clock`` with the bag time before each message.
        qos_depth: History depth of the reliable publishers (messages kept for late readers).

    Raises:
        BagError: if the bag cannot be opened, a requested topic is not in it, or a type
            has no ROS 2 Python message class here.
    """

    def __init__(self, node: Any, bag: str | Path, *, rate: float = 1.0,
                 topics: Collection[str] | None = None,
                 remap: Mapping[str, str] | None = None, publish_clock: bool = True,
                 qos_depth: int = 1000) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        if not rate > 0.0:
            raise ValueError(f'rate must be > 0 (got {rate!r})')
        self.node = node
        self.bag = Path(bag)
        self.rate = float(rate)
        self.publish_clock = publish_clock
        available = bag_topics(self.bag)
        if topics is None:
            chosen = [t for t in available if t != CLOCK_TOPIC]
        else:
            missing = sorted(set(topics) - set(available))
            if missing:
                raise BagError(f'{self.bag}: no topic {missing[0]} (the bag has: '
                               f'{", ".join(sorted(available)) or "no topics"})')
            chosen = list(topics)
        self.topics = {t: available[t] for t in chosen}
        self._remap = dict(remap or {})
        qos = QoSProfile(depth=qos_depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        self._publishers = {
            topic: node.create_publisher(message_class(msgtype), self._remap.get(topic, topic),
                                         qos)
            for topic, msgtype in self.topics.items()}
        self._clock_pub = None
        self._clock_cls: Any = None
        if publish_clock:
            self._clock_cls = message_class(CLOCK_TYPE)
            self._clock_pub = node.create_publisher(self._clock_cls, CLOCK_TOPIC, qos)
        self._stop = threading.Event()

    def stop(self) -> None:
        """Ask a running :meth:`play` to return after the current message (thread-safe)."""
        self._stop.set()

    def wait_for_subscribers(self, timeout_s: float = 10.0,
                             topics: Collection[str] | None = None) -> bool:
        """Wait until every played topic (or those given) has at least one subscriber.

        Args:
            timeout_s: Longest wait (s).
            topics: Bag topics to wait for (default: all played topics and ``/clock``).

        Returns:
            True if all were matched, False on time-out.
        """
        pubs = [self._publishers[t] for t in (topics if topics is not None else self.topics)]
        if topics is None and self._clock_pub is not None:
            pubs.append(self._clock_pub)
        deadline = time.monotonic() + timeout_s
        while any(p.get_subscription_count() == 0 for p in pubs):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def _messages(self) -> Iterator[tuple[str, int, bytes]]:
        """Yield (topic, bag timestamp ns, ROS 2 CDR bytes) in bag order."""
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import get_typestore, Stores

        jazzy = get_typestore(Stores.ROS2_JAZZY)
        try:
            reader = AnyReader([self.bag], default_typestore=jazzy)
            reader.open()
        except Exception as exc:
            raise BagError(f'{self.bag}: cannot open bag: {type(exc).__name__}: {exc}') from exc
        try:
            conns = [c for c in reader.connections if c.topic in self.topics]
            ros1 = not reader.is2
            iterator = reader.messages(connections=conns)
            count = 0
            while True:
                try:
                    conn, t_ns, raw = next(iterator)
                except StopIteration:
                    return
                except Exception as exc:
                    raise BagError(f'{self.bag}: bag is truncated or corrupt after {count} '
                                   f'messages: {type(exc).__name__}: {exc}') from exc
                if ros1:
                    try:
                        msg = reader.deserialize(raw, conn.msgtype)
                        data = bytes(jazzy.serialize_cdr(msg, _ros2_name(conn.msgtype)))
                    except Exception as exc:
                        raise BagError(f'{self.bag}: message {count} on {conn.topic} cannot '
                                       f'be converted to ROS 2: {exc}') from exc
                else:
                    data = bytes(raw)
                count += 1
                yield conn.topic, t_ns, data
        finally:
            with contextlib.suppress(Exception):  # closing a corrupt bag may fail too
                reader.close()

    def play(self, *, on_message: Callable[[str, int], None] | None = None) -> PlayStats:
        """Publish the bag from the calling thread, keeping its timing at ``rate``.

        Message ``i`` is published at wall time ``start + (t_i - t_0) / rate``; a message
        that is late is published at once (``max_lag_s`` says by how much). With
        ``publish_clock``, ``/clock`` carries ``t_i`` just before each new bag time. The
        playing stops (``stopped``) at :meth:`stop` or when the node's context shuts down.

        Args:
            on_message: Optional callback ``(topic, bag timestamp ns)`` after each publish.

        Returns:
            What was published.

        Raises:
            BagError: if the bag turns out truncated or corrupt (messages before it were
                published).
        """
        self._stop.clear()
        context = self.node.context
        stats = PlayStats()
        counts = stats.counts
        t0_ns: int | None = None
        last_clock_ns: int | None = None
        wall0 = time.monotonic()
        last_ns = 0
        try:
            for topic, t_ns, data in self._messages():
                if t0_ns is None:
                    t0_ns = t_ns
                    wall0 = time.monotonic()
                due = wall0 + (t_ns - t0_ns) * 1e-9 / self.rate
                self._wait_until(due)
                # Stopped, or the context was shut down (e.g. by a signal: rclpy's handler
                # does not run the context's on_shutdown callbacks).
                if self._stop.is_set() or not context.ok():
                    stats.stopped = True
                    break
                stats.max_lag_s = max(stats.max_lag_s, time.monotonic() - due)
                if self._clock_pub is not None and t_ns != last_clock_ns:
                    self.publish_clock_at(t_ns)
                    counts[CLOCK_TOPIC] = counts.get(CLOCK_TOPIC, 0) + 1
                    last_clock_ns = t_ns
                self._publishers[topic].publish(data)
                counts[topic] = counts.get(topic, 0) + 1
                last_ns = t_ns
                if on_message is not None:
                    on_message(topic, t_ns)
        finally:
            stats.wall_duration_s = time.monotonic() - wall0
            if t0_ns is not None:
                stats.bag_duration_s = (last_ns - t0_ns) * 1e-9
        return stats

    def _wait_until(self, due: float) -> None:
        """Sleep until ``due`` (``time.monotonic()`` s), or until :meth:`stop`."""
        while not self._stop.is_set():
            wait = due - time.monotonic()
            if wait <= 0.0:
                return
            time.sleep(min(wait, _SLEEP_SLICE_S))

    def publish_clock_at(self, t_ns: int) -> None:
        """Publish one ``/clock`` message at bag time ``t_ns`` (ns), e.g. to flush timers."""
        if self._clock_pub is None:
            raise BagError('publish_clock_at: the player was created with publish_clock=False')
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        msg = self._clock_cls()
        msg.clock.sec = sec
        msg.clock.nanosec = nsec
        self._clock_pub.publish(msg)

    def destroy(self) -> None:
        """Destroy the publishers (the node stays the caller's)."""
        for pub in self._publishers.values():
            self.node.destroy_publisher(pub)
        if self._clock_pub is not None:
            self.node.destroy_publisher(self._clock_pub)
        self._publishers = {}
        self._clock_pub = None


def node_output_topics(node: Any, node_name: str, namespace: str = '/', *,
                       timeout_s: float = 5.0, expect: Collection[str] = (),
                       settle_s: float = 0.3,
                       exclude: Collection[str] = ('/rosout', '/parameter_events')
                       ) -> dict[str, str]:
    """Topic -> type of everything a node publishes, found through the ROS graph.

    Returns once the node's publications include ``expect`` and have not changed for
    ``settle_s`` (discovery reports them one by one).

    Args:
        node: Any rclpy node of the same context (used to query the graph).
        node_name: Name of the node whose publications are wanted.
        namespace: Its namespace (``arm``, ``/arm`` and ``/arm/`` name the same).
        timeout_s: Longest wait (s) for the node (and the ``expect`` topics) to show up.
        expect: Topics that must be among its publications before returning.
        settle_s: Time (s) the set of publications must stay the same.
        exclude: Topics never returned.

    Returns:
        Topic -> type name, e.g. {'/grasp_state_monitor/finger/outcome': 'std_msgs/msg/String'}.

    Raises:
        BagError: if the node or an expected topic does not show up in time.
    """
    namespace = '/' + namespace.strip('/')
    deadline = time.monotonic() + timeout_s
    found: dict[str, str] = {}
    since = time.monotonic()
    while True:
        try:
            pairs = node.get_publisher_names_and_types_by_node(node_name, namespace)
        except Exception:  # the node is not discovered yet (rclpy raises NodeNameNonExistentError)
            pairs = []
        now = {t: types[0] for t, types in pairs if t not in exclude and types}
        if now != found:
            found, since = now, time.monotonic()
        elif found and set(expect) <= set(found) and time.monotonic() - since >= settle_s:
            return found
        if time.monotonic() > deadline:
            if found and set(expect) <= set(found):
                return found
            raise BagError(_not_published(node, node_name, namespace, expect, found,
                                          timeout_s))
        time.sleep(0.05)


def _not_published(node: Any, node_name: str, namespace: str, expect: Collection[str],
                   found: Mapping[str, str], timeout_s: float) -> str:
    """Say what :func:`node_output_topics` did not find: the node, any topic, or some."""
    name = f'{namespace.rstrip("/")}/{node_name}'
    after = f'after {timeout_s:g} s'
    if (node_name, namespace) not in node.get_node_names_and_namespaces():
        return (f'node {name}: not found {after} (is it running, on the same '
                'ROS_DOMAIN_ID?)')
    if not found:
        return f'node {name}: publishes no topic {after}'
    missing = sorted(set(expect) - set(found))
    return f'node {name}: does not publish {", ".join(missing)} {after}'


def _matching_qos(node: Any, topic: str, depth: int) -> Any:
    """Return the QoS to record ``topic`` with, matching its publishers.

    Reliable unless a publisher is best effort; transient local (the latched value is
    delivered at once) when every publisher is.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    infos = node.get_publishers_info_by_topic(topic)
    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    if infos:
        if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
            reliability = ReliabilityPolicy.BEST_EFFORT
        if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos):
            durability = DurabilityPolicy.TRANSIENT_LOCAL
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=reliability,
                      durability=durability)


class BagRecorder:
    """Stream subscribed topics into a new rosbag2 bag (raw CDR, no decode).

    Each message is written with the recorder node's clock (ns) at reception: bag time when
    the node has ``use_sim_time`` and a ``/clock`` is published (the player does; 0 before
    the first ``/clock``), else wall-clock time. The subscriptions match the publishers'
    QoS (reliability, and durability: latched values are recorded). The callbacks only
    queue the bytes; a writer thread of its own owns the rosbags writer (sqlite3 connections
    are bound to one thread). Types must be known to rosbags' ROS 2 Jazzy typestore (it
    writes their definitions into the bag); topics of other types are refused.

    Args:
        node: The rclpy node to subscribe with (spin it in an executor).
        path: Bag directory to create (must not exist).
        topics: Topic -> message type name to record.
        storage: 'sqlite3' or 'mcap'.
        qos_depth: History depth of the reliable subscriptions.

    Raises:
        BagError: if the path exists, the storage is unknown, a type is unknown or the bag
            cannot be created.
    """

    def __init__(self, node: Any, path: str | Path, topics: Mapping[str, str], *,
                 storage: str = 'sqlite3', qos_depth: int = 1000) -> None:
        import queue

        from grasp_state_monitor.bags.writer import jazzy_typestore, STORAGES

        self.node = node
        self.path = Path(path)
        if storage not in STORAGES:
            raise BagError(f'{self.path}: unknown storage {storage!r} '
                           f'(expected one of {", ".join(STORAGES)})')
        if self.path.exists():
            raise BagError(f'{self.path}: bag path already exists')
        ts = jazzy_typestore()
        unknown = sorted(t for t, m in topics.items() if m not in ts.types)
        if unknown:
            raise BagError(f'{self.path}: topic {unknown[0]} has type {topics[unknown[0]]}, '
                           'which the ROS 2 Jazzy typestore does not know')
        self.topics = dict(topics)
        self.counts: dict[str, int] = dict.fromkeys(self.topics, 0)
        self._queue: queue.SimpleQueue[tuple[str, int, bytes] | None] = queue.SimpleQueue()
        self._error: BaseException | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._write_loop, args=(storage,),
                                        name='bag_recorder', daemon=True)
        self._thread.start()
        self._ready.wait()
        if (error := self._writer_error()) is not None:
            self._thread.join()
            raise BagError(f'{self.path}: cannot create the bag: {error}')
        self._closed = False
        self._subscriptions = [
            node.create_subscription(message_class(m), t, self._callback(t),
                                     _matching_qos(node, t, qos_depth), raw=True)
            for t, m in self.topics.items()]

    def _writer_error(self) -> BaseException | None:
        """Return the exception that stopped the writer thread, if one did (set by it)."""
        return self._error

    def _write_loop(self, storage: str) -> None:
        from grasp_state_monitor.bags.writer import jazzy_typestore, STORAGES
        from rosbags.rosbag2 import Writer

        ts = jazzy_typestore()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
            writer.open()
            conns = {t: writer.add_connection(t, m, typestore=ts)
                     for t, m in self.topics.items()}
        except Exception as exc:
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        try:
            while True:
                item = self._queue.get()
                if item is None:
                    break
                topic, stamp_ns, data = item
                writer.write(conns[topic], stamp_ns, data)
        except Exception as exc:
            self._error = exc
        finally:
            writer.close()

    def _callback(self, topic: str) -> Callable[[bytes], None]:
        def record(data: bytes) -> None:
            if self._closed:
                return
            self._queue.put((topic, self.node.get_clock().now().nanoseconds, data))
            self.counts[topic] += 1
        return record

    def wait_for_publishers(self, timeout_s: float = 10.0) -> bool:
        """Wait until every recorded topic has at least one publisher; False on time-out."""
        deadline = time.monotonic() + timeout_s
        while any(s.get_publisher_count() == 0 for s in self._subscriptions):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def wait_quiet(self, quiet_s: float = 0.5, timeout_s: float = 30.0,
                   topic: str | Collection[str] | None = None) -> int:
        """Wait until no message arrived for ``quiet_s`` (s); return the count then.

        Args:
            quiet_s: Silence that ends the wait (s).
            timeout_s: Longest wait (s).
            topic: Topic or topics to watch (default: all; periodic topics such as
                ``/diagnostics`` never fall silent).
        """
        watched = ([topic] if isinstance(topic, str) else list(topic)
                   if topic is not None else list(self.counts))

        def count() -> int:
            return sum(self.counts[t] for t in watched)

        deadline = time.monotonic() + timeout_s
        last, since = count(), time.monotonic()
        while time.monotonic() < deadline:
            time.sleep(0.02)
            now_count = count()
            if now_count != last:
                last, since = now_count, time.monotonic()
            elif time.monotonic() - since >= quiet_s:
                break
        return last

    def close(self) -> dict[str, int]:
        """Stop recording, finish the bag and return the message count per topic.

        Raises:
            BagError: if writing failed (the bag holds what was written before).
        """
        if not self._closed:
            self._closed = True
            for sub in self._subscriptions:
                self.node.destroy_subscription(sub)
            self._subscriptions = []
            self._queue.put(None)
            self._thread.join()
            if self._error is not None:
                raise BagError(f'{self.path}: recording failed: {self._error}')
        return dict(self.counts)

    def __enter__(self) -> BagRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
