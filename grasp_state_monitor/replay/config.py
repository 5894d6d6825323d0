"""What a replay reads and how: the node's parameter file and the topics of its bag.

The supervisor of a replay is built from the node's parameter file, as the node builds it
(:func:`load_config`, :func:`build_supervisor`), and the topics to read are the node's, with
an optional ``--topics-from`` mapping on top (:func:`topic_map`).
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
import os
from typing import Any

from grasp_state_monitor.bags.reader import BagError, TopicMap
from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.supervision.model import FingerModel
from grasp_state_monitor.supervision.parameters import (
    config_from_files,
    NodeConfig,
    ParameterError,
)
from grasp_state_monitor.supervision.supervisor import Supervisor

__all__ = ['ReplayError', 'build_supervisor', 'config_for_topics', 'load_config', 'topic_map']


class ReplayError(GraspStateError):
    """A replay cannot start (configuration or topic map); the message names the file."""


def load_config(path: str | os.PathLike[str],
                overrides: Mapping[str, Any] | None = None) -> NodeConfig:
    """Read the node's parameter file and build its configuration, as the node does.

    Args:
        path: ROS 2 parameter YAML file (``config/*.yaml``).
        overrides: Flat parameter values that replace the file's, e.g.
            ``{'plane.k2_steps': 80}`` (like ``--ros-args -p``).

    Raises:
        ReplayError: naming the file and the parameter rule that is broken, or ``-p`` when
            an override broke it (e.g. ``-p finger.model.l1: must be > 0 (got -1)``).
    """
    name = os.fspath(path)
    try:
        return config_from_files([name], overrides)
    except ParameterError as exc:
        text = str(exc)
        if exc.path or text.startswith(name):
            raise ReplayError(text) from None
        given = exc.name.split('[', 1)[0] in (overrides or {})
        raise ReplayError(f'-p {text}' if given else f'{name}: {text}') from None


def build_supervisor(config: NodeConfig, topics: TopicMap | None = None,
                     models: Mapping[str, FingerModel] | None = None) -> Supervisor:
    """Build the supervisor of a node configuration (planes loaded from the cache or computed).

    With ``topics``, the supervisor's messages name the bag's topics
    (:func:`config_for_topics`). ``models`` are finger models already built for this
    configuration (a fresh supervisor on them costs no plane: a fleet of bags builds the
    models once per process).
    """
    if topics is not None:
        config = config_for_topics(config, topics)
    return Supervisor(config.monitor, models)


def config_for_topics(config: NodeConfig, topics: TopicMap) -> NodeConfig:
    """Return the configuration with the topics of a bag where they differ from the node's.

    The topics of a ``--topics-from`` mapping replace the node's in the settings, so that
    what the supervisor says ("no contact message on ...") names the topics of the bag. A
    topic that is the node's own keeps the node's (relative) spelling.
    """
    fingers = []
    for f in config.monitor.fingers:
        if f.tactile is not None:
            fingers.append(f)
            continue
        prox, dist = topics.contacts.get(f.name, (_absolute(f.proximal_topic),
                                                  _absolute(f.distal_topic)))
        fingers.append(dataclasses.replace(
            f, proximal_topic=f.proximal_topic if prox == _absolute(f.proximal_topic) else prox,
            distal_topic=f.distal_topic if dist == _absolute(f.distal_topic) else dist))
    joints = config.joint_states_topic
    if topics.joint_states != _absolute(joints):
        joints = topics.joint_states
    return dataclasses.replace(
        config, monitor=dataclasses.replace(config.monitor, fingers=tuple(fingers)),
        joint_states_topic=joints)


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


def topic_map(config: NodeConfig, overrides: Mapping[str, Any] | None = None) -> TopicMap:
    """Return the topics to read: the node's, then a ``--topics-from`` mapping on top.

    The node's relative topic names (``joint_states``, ``<finger>/contact/proximal``) are
    resolved in the root namespace. ``overrides`` has the layout of
    :meth:`~grasp_state_monitor.bags.reader.TopicMap.for_fingers`.

    Raises:
        BagError: if the overrides name an unknown key or finger.
    """
    tactile = {f.name: _absolute(f.tactile.topic) for f in config.monitor.fingers
               if f.tactile is not None}
    imu = {f.name: _absolute(f.tactile.imu_topic) for f in config.monitor.fingers
           if f.tactile is not None and f.tactile.imu_topic}
    base: dict[str, Any] = {
        'joint_states': _absolute(config.joint_states_topic),
        'fingers': {f.name: {'proximal': _absolute(f.proximal_topic),
                             'distal': _absolute(f.distal_topic)}
                    for f in config.monitor.fingers if f.name not in tactile},
    }
    o = dict(overrides or {})
    per = o.get('fingers')
    if per is not None and not isinstance(per, Mapping):
        raise BagError('topic map: fingers must be a mapping of finger -> topics')
    for name, topics in (per or {}).items():
        if name in base['fingers'] and isinstance(topics, Mapping):
            base['fingers'][name] = {**base['fingers'][name], **topics}
        else:
            base['fingers'][name] = topics
    for key, value in o.items():
        if key != 'fingers':
            base[key] = value
    return TopicMap.for_fingers(config.fingers, base, tactile, imu)
