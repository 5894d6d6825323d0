"""Read finger descriptions from a ROS 2 parameter YAML file (``config/*.yaml``).

The layout is the one the node reads with ``--ros-args --params-file``::

    grasp_state_monitor:              # node name; '/**' or any single node key is accepted
      ros__parameters:
        fingers: [finger]             # default: [finger]
        finger:
          model: {...}                # -> Finger.from_mapping (lengths in m, angles in rad)
          contact: {shape: point}     # -> ContactShape.from_mapping (default: point)

The command-line tools and the tests use this module; the node gets the same mappings from
its ROS parameters and builds the finger with the same :meth:`Finger.from_mapping`. Every
problem raises :class:`~grasp_state_monitor.errors.FingerConfigError` with a message that
names the file, e.g. ``"config/bad.yaml: finger 'finger': model.l2: must be > 0 (got -1)"``.

Numbers follow the ROS parameter parser: ``1e-3`` is a float (plain PyYAML would read it as
a string).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import os
import re
from typing import Any

from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger
from grasp_state_monitor.errors import FingerConfigError
import yaml

__all__ = ['FingerConfig', 'finger_names', 'load_finger_config', 'load_finger_configs']

#: Node name whose section is preferred when a file holds several nodes.
NODE_NAME = 'grasp_state_monitor'
DEFAULT_FINGERS = ('finger',)


@dataclass(frozen=True)
class FingerConfig:
    """One finger of a parameter file, validated.

    Attributes:
        name: Finger name (its key under ``ros__parameters``).
        finger: The validated finger model (m, rad, N m).
        shape: Local object shape at the distal contact (point if the file gives none).
        raw: The finger's section of the file as read (``model``, ``contact``, ``joints``...).
        path: The file it was read from.
    """

    name: str
    finger: Finger
    shape: ContactShape
    raw: Mapping[str, Any] = field(repr=False, compare=False)
    path: str = ''


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that reads ``1e-3`` and ``2E5`` as floats, like the ROS parser."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'),
)


def _read(path: str | os.PathLike[str]) -> tuple[str, Any]:
    name = os.fspath(path)
    try:
        with open(name, encoding='utf-8') as fh:
            text = fh.read()
    except FileNotFoundError:
        raise FingerConfigError(f'{name}: file not found') from None
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise FingerConfigError(f'{name}: cannot read the file ({reason})') from None
    try:
        return name, yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc)
        raise FingerConfigError(f'{name}: YAML syntax error{where}: {problem}') from None


def _node_key(keys: list[str]) -> str | None:
    """Pick the node section: the only one, else ours, else the wildcard one."""
    if len(keys) == 1:
        return keys[0]
    for wanted in (NODE_NAME, '/' + NODE_NAME):
        if wanted in keys:
            return wanted
    ours = [k for k in keys if k.rsplit('/', 1)[-1] == NODE_NAME]
    if len(ours) == 1:
        return ours[0]
    return '/**' if '/**' in keys else None


def _parameters(path: str | os.PathLike[str]) -> tuple[str, Mapping[str, Any]]:
    """Read the file and return its name and the node's ``ros__parameters`` mapping."""
    name, doc = _read(path)
    if not isinstance(doc, Mapping) or not doc:
        raise FingerConfigError(
            f'{name}: not a ROS 2 parameter file: expected a mapping of node name to '
            f'ros__parameters (got {type(doc).__name__})'
        )
    keys = [str(k) for k in doc]
    key = _node_key(keys)
    if key is None:
        raise FingerConfigError(
            f"{name}: several node sections ({', '.join(keys)}) and none is "
            f"'{NODE_NAME}' or '/**'"
        )
    node = doc[key]
    if not isinstance(node, Mapping) or 'ros__parameters' not in node:
        raise FingerConfigError(f"{name}: no ros__parameters under node '{key}'")
    params = node['ros__parameters']
    if not isinstance(params, Mapping):
        raise FingerConfigError(f'{name}: {key}.ros__parameters: must be a mapping')
    return name, params


def _finger_list(name: str, params: Mapping[str, Any]) -> list[str]:
    fingers = params.get('fingers', list(DEFAULT_FINGERS))
    if (isinstance(fingers, (str, bytes)) or not isinstance(fingers, list) or not fingers
            or not all(isinstance(f, str) and f for f in fingers)):
        raise FingerConfigError(
            f'{name}: fingers: must be a non-empty list of finger names (got {fingers!r})'
        )
    return fingers


def _build(name: str, params: Mapping[str, Any], finger: str) -> FingerConfig:
    where = f"{name}: finger '{finger}'"
    section = params.get(finger)
    if section is None:
        raise FingerConfigError(f'{where}: no section {finger!r} under ros__parameters')
    if not isinstance(section, Mapping):
        raise FingerConfigError(f'{where}: must be a mapping (got {type(section).__name__})')
    if 'model' not in section:
        raise FingerConfigError(f'{where}: model: required section is missing')
    model = section['model']
    if not isinstance(model, Mapping):
        raise FingerConfigError(f'{where}: model: must be a mapping (got {type(model).__name__})')
    try:
        built = Finger.from_mapping(model)
    except FingerConfigError as exc:
        raise FingerConfigError(f'{where}: model.{exc}') from None
    try:
        shape = ContactShape.from_mapping(section.get('contact') or {})
    except FingerConfigError as exc:
        raise FingerConfigError(f'{where}: {exc}') from None
    return FingerConfig(finger, built, shape, dict(section), name)


def finger_names(path: str | os.PathLike[str]) -> list[str]:
    """Names of the fingers a parameter file declares (its ``fingers`` list).

    Raises:
        FingerConfigError: naming the file and the problem.
    """
    name, params = _parameters(path)
    return _finger_list(name, params)


def load_finger_config(path: str | os.PathLike[str], finger: str | None = None) -> FingerConfig:
    """Read and validate one finger of a ROS 2 parameter file.

    Args:
        path: The YAML file (see the module docstring for its layout).
        finger: Name of the finger; the first of the file's ``fingers`` list if None.

    Returns:
        The validated finger, its contact shape and its raw section.

    Raises:
        FingerConfigError: naming the file and the problem: missing or unreadable file, YAML
            syntax error (with its line), no ``ros__parameters``, unknown finger name,
            missing ``model`` or a field of the model or contact breaking a rule.
    """
    name, params = _parameters(path)
    fingers = _finger_list(name, params)
    chosen = fingers[0] if finger is None else finger
    if chosen not in fingers:
        raise FingerConfigError(
            f"{name}: unknown finger {chosen!r} (the file declares: {', '.join(fingers)})"
        )
    return _build(name, params, chosen)


def load_finger_configs(path: str | os.PathLike[str]) -> dict[str, FingerConfig]:
    """Read and validate every finger of a ROS 2 parameter file, in declaration order.

    Raises:
        FingerConfigError: as :func:`load_finger_config`, for the first finger that fails.
    """
    name, params = _parameters(path)
    return {f: _build(name, params, f) for f in _finger_list(name, params)}
