"""Confine ROS 2 / Fast DDS traffic of this process to the loopback interface.

Fast DDS binds every network interface and sends multicast discovery by default, even with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``. The packaged profile
``resources/fastdds_loopback.xml`` replaces the builtin transports by one UDPv4 transport
whitelisted to 127.0.0.1, with unicast discovery on 127.0.0.1 only.

The discovery range is set to ``SYSTEM_DEFAULT`` on purpose: with ``LOCALHOST``,
rmw_fastrtps (Jazzy) adds a UDPv4 transport of its own, without the whitelist, whose send
sockets bind 0.0.0.0 and every interface address. With ``SYSTEM_DEFAULT`` rmw leaves the
profile's transports alone and every socket of the process is bound to 127.0.0.1.

The environment is read when a DDS participant is created, so call
:func:`confine_dds_to_loopback` before ``rclpy.init`` (child processes inherit it).
"""

from importlib import resources
import os
from pathlib import Path

#: Smallest and largest ROS_DOMAIN_ID accepted (the range safe on Linux for Fast DDS ports).
DOMAIN_ID_MIN = 0
DOMAIN_ID_MAX = 101

#: Environment variables that add peers or transports, or skip or override the profile.
_CONFLICTING_VARIABLES = (
    'ROS_STATIC_PEERS',
    'ROS_DISCOVERY_SERVER',
    'ROS_LOCALHOST_ONLY',
    'FASTDDS_BUILTIN_TRANSPORTS',
    'FASTDDS_ENVIRONMENT_FILE',
    'SKIP_DEFAULT_XML_FILE',
)


def loopback_profile_path() -> Path:
    """Return the path of the packaged Fast DDS loopback profile.

    Returns:
        Absolute path of ``grasp_state_monitor/ros/resources/fastdds_loopback.xml``.

    Raises:
        FileNotFoundError: If the package is installed without its resource file, or in a
            form (such as a zip archive) where the file has no path on disk.
    """
    resource = resources.files('grasp_state_monitor.ros') / 'resources' / 'fastdds_loopback.xml'
    path = Path(str(resource))
    if not path.is_file():
        raise FileNotFoundError(
            f'Fast DDS loopback profile not found at {path}: grasp_state_monitor must be '
            'installed with its package data, unzipped')
    return path.resolve()


def confine_dds_to_loopback(domain_id: int) -> None:
    """Set the environment so that DDS participants created afterwards use 127.0.0.1 only.

    Sets ``FASTRTPS_DEFAULT_PROFILES_FILE`` to the packaged loopback profile,
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` (see the module docstring),
    ``ROS_DOMAIN_ID`` and ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp``, and removes the
    variables that would add peers or transports or bypass the profile
    (``ROS_STATIC_PEERS``, ``ROS_DISCOVERY_SERVER``, ``ROS_LOCALHOST_ONLY``,
    ``FASTDDS_BUILTIN_TRANSPORTS``, ``FASTDDS_ENVIRONMENT_FILE``, ``SKIP_DEFAULT_XML_FILE``).
    Call it before ``rclpy.init``.

    Args:
        domain_id: ROS domain id, an integer in 0..101.

    Raises:
        ValueError: If ``domain_id`` is not an integer in 0..101.
        FileNotFoundError: If the packaged profile is missing.
    """
    if isinstance(domain_id, bool) or not isinstance(domain_id, int):
        raise ValueError(
            f'domain_id must be an integer in {DOMAIN_ID_MIN}..{DOMAIN_ID_MAX}, '
            f'got {domain_id!r}')
    if not DOMAIN_ID_MIN <= domain_id <= DOMAIN_ID_MAX:
        raise ValueError(
            f'domain_id must be in {DOMAIN_ID_MIN}..{DOMAIN_ID_MAX}, got {domain_id}')
    profile = loopback_profile_path()
    for name in _CONFLICTING_VARIABLES:
        os.environ.pop(name, None)
    os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
