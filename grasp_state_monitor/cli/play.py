r"""``grasp-state-play``: play a bag into a running monitor node and record what it says.

Examples::

    # terminal 1: the node, judging in bag time
    ros2 run grasp_state_monitor grasp_state_monitor --ros-args \
        --params-file config/set2.yaml -p use_sim_time:=true
    # terminal 2: play the bag at twice its speed and record the node's outputs
    grasp-state-play runs/set2_closing_ejection/bag --rate 2 --record live_outputs

The bag's messages are published on their topics with the bag's timing scaled by ``--rate``,
with ``/clock`` (the bag time of each message) before them. With ``--record OUT`` every topic
the node publishes (found through the ROS graph: ``/diagnostics``, ``~/<finger>/outcome``,
``~/<finger>/grasp_state``, ...) is written into the new rosbag2 bag ``OUT``, stamped with
the bag time, so that ``grasp-state-replay`` of the same bag can be compared with it.

DDS traffic of this tool is confined to 127.0.0.1
(:func:`~grasp_state_monitor.ros.loopback.confine_dds_to_loopback`): the node must run on the
same machine, with the same ``ROS_DOMAIN_ID`` (``--domain-id``, default: the environment's
or 0) and the same loopback profile (the node's tests and launch use it too).
Ctrl-C or SIGTERM stops the playing at the next message; the recording made so far is
closed and kept. Exit status: 0 on success, 1 if the bag or the recording failed or the
playing was stopped, 2 for bad options.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import os
from pathlib import Path
import sys
from typing import Any, TYPE_CHECKING

if TYPE_CHECKING:
    from grasp_state_monitor.ros.player import BagRecorder
    from grasp_state_monitor.ros.run import RosRun

__all__ = ['build_parser', 'main']

PROG = 'grasp-state-play'


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-play``."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description='Publish a bag into a running grasp_state_monitor node (with /clock) '
                    "and optionally record the node's outputs into a new bag.")
    p.add_argument('bag', metavar='BAG', help='rosbag2 directory or ROS 1 .bag file')
    p.add_argument('--rate', type=float, default=1.0, metavar='F',
                   help='playback speed factor (default: 1.0)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC',
                   help='bag topics to play (default: all but /clock)')
    p.add_argument('--no-clock', action='store_true', help='do not publish /clock')
    p.add_argument('--record', metavar='OUT', help="record the node's outputs into bag OUT")
    p.add_argument('--storage', choices=('sqlite3', 'mcap'), default='sqlite3',
                   help='storage of the recorded bag (default: sqlite3)')
    p.add_argument('--node', default='grasp_state_monitor', metavar='NAME',
                   help='name of the node whose outputs are recorded')
    p.add_argument('--namespace', default='/', metavar='NS', help="the node's namespace")
    p.add_argument('--domain-id', type=int, metavar='N',
                   help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 0)')
    p.add_argument('--wait', type=float, default=10.0, metavar='S',
                   help='longest wait for the node to subscribe (s, default: 10)')
    p.add_argument('--quiet', type=float, default=0.5, metavar='S',
                   help='after playing, record until the node is silent this long (s)')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 1 failure, 2 usage)."""
    opts = _options(argv)

    from grasp_state_monitor.ros.player import BagPlayer
    from grasp_state_monitor.ros.run import RosRun
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    with RosRun(PROG, interrupted_status=1) as ros:
        node = ros.add(rclpy.create_node(
            'grasp_state_player', context=ros.context,
            parameter_overrides=[Parameter('use_sim_time', value=True)]))
        executor = SingleThreadedExecutor(context=ros.context)
        executor.add_node(node)
        ros.spin_in_thread(executor, 'player_spin')
        player = BagPlayer(node, opts.bag, rate=opts.rate, topics=opts.topics,
                           publish_clock=not opts.no_clock)
        recorder = _recorder(ros, node, opts) if opts.record else None
        if not player.wait_for_subscribers(opts.wait, topics=list(player.topics)):
            print(f'{PROG}: warning: no subscriber on some played topics after '
                  f'{opts.wait:g} s; playing anyway', file=sys.stderr)
        stats = player.play()
        print(f'{opts.bag}: {"stopped after" if stats.stopped else "played"} {stats.total} '
              f'messages, {stats.bag_duration_s:.2f} s of bag time in '
              f'{stats.wall_duration_s:.2f} s (rate {opts.rate:g}, largest lag '
              f'{stats.max_lag_s * 1e3:.1f} ms)')
        if recorder is not None and not stats.stopped:
            updates = [t for t in recorder.topics if t.endswith('/grasp_state')]
            got = recorder.wait_quiet(opts.quiet, timeout_s=max(10.0, 2 * opts.quiet),
                                      topic=updates or None)
            if updates and not got:
                print(f'{PROG}: warning: the node published no grasp_state while the bag '
                      'played: it refused every input, or none is for its fingers (a bag '
                      'played again into a running node is older than what it has accepted: '
                      'restart the node)', file=sys.stderr)
        if stats.stopped:
            ros.stopped()
        else:
            ros.completed = True
    return ros.exit_status


def _options(argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse and check the command line; confine DDS to loopback on its domain.

    A bad option exits with status 2 and says why.
    """
    parser = build_parser()
    opts = parser.parse_args(argv)
    if not opts.rate > 0.0:
        parser.error('--rate must be > 0')
    for name in ('wait', 'quiet'):
        if not getattr(opts, name) >= 0.0:
            parser.error(f'--{name} must be >= 0 (got {getattr(opts, name)!r})')
    if not Path(opts.bag).exists():
        parser.error(f'{opts.bag}: no such bag')
    if opts.record and Path(opts.record).exists():
        parser.error(f'--record {opts.record}: already exists')
    domain = opts.domain_id if opts.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '0') or 0)

    from grasp_state_monitor.ros.loopback import confine_dds_to_loopback

    try:
        confine_dds_to_loopback(domain)
    except ValueError as exc:
        parser.error(str(exc))
    return opts


def _recorder(ros: RosRun, node: Any, opts: argparse.Namespace) -> BagRecorder:
    """Start recording the node's output topics into ``--record``; return the recorder.

    What was recorded is written and counted when the run ends, whatever ends it.
    """
    from grasp_state_monitor.ros.player import BagRecorder, node_output_topics

    topics = node_output_topics(node, opts.node, opts.namespace, timeout_s=opts.wait)
    recorder = BagRecorder(node, opts.record, topics, storage=opts.storage)

    def finish_recording() -> None:
        counts = recorder.close()
        print(f'{opts.record}: recorded {sum(counts.values())} messages on '
              f'{len(counts)} topics')
        for topic, count in sorted(counts.items()):
            print(f'  {topic}: {count}')

    ros.on_exit(finish_recording)
    if not recorder.wait_for_publishers(opts.wait):
        print(f'{PROG}: warning: not every output topic has a publisher yet',
              file=sys.stderr)
    return recorder


if __name__ == '__main__':
    sys.exit(main())
