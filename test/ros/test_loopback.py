"""DDS traffic of the tests stays on 127.0.0.1.

With the packaged profile and ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` (what
:func:`grasp_state_monitor.ros.loopback.confine_dds_to_loopback` sets), every UDP socket that a
process holds after creating DDS participants is bound to 127.0.0.1, no multicast group is
joined, and messages between two processes arrive. (With the ``LOCALHOST`` range instead,
rmw_fastrtps adds a transport of its own whose send sockets bind 0.0.0.0 and the external
interface; that is why it is not used.)
"""

from collections.abc import Callable
import dataclasses
import ipaddress
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
from xml.etree import ElementTree

from grasp_state_monitor.ros import loopback
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from sensor_msgs.msg import JointState

#: Set by conftest.py for this pytest process.
TEST_DOMAIN_ID = int(os.environ['ROS_DOMAIN_ID'])
LOOPBACK = '127.0.0.1'
PROFILES_NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'


@dataclasses.dataclass(frozen=True)
class UdpSocket:
    """A UDP socket of a process, as /proc/net/udp and /proc/net/udp6 list it."""

    family: str
    address: str
    port: int
    inode: int


def _socket_inodes(pid: int) -> set[int]:
    inodes = set()
    for fd in Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except FileNotFoundError:  # closed while listing
            continue
        if target.startswith('socket:['):
            inodes.add(int(target[len('socket:['):-1]))
    return inodes


def _decode_address(hex_address: str) -> str:
    # /proc/net/udp* print each 32-bit word of the address in host byte order.
    raw = bytes.fromhex(hex_address)
    if sys.byteorder == 'little':
        raw = b''.join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return str(ipaddress.ip_address(raw))


def udp_sockets(pid: int) -> list[UdpSocket]:
    """Return the UDP sockets (IPv4 and IPv6) that process ``pid`` holds open."""
    inodes = _socket_inodes(pid)
    sockets = []
    for family, table in (('IPv4', '/proc/net/udp'), ('IPv6', '/proc/net/udp6')):
        path = Path(table)
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            inode = int(fields[9])
            if inode in inodes:
                address, port = fields[1].split(':')
                sockets.append(UdpSocket(family, _decode_address(address), int(port, 16), inode))
    return sockets


def joined_multicast_groups() -> set[str]:
    """Return the IPv4 multicast groups joined on any interface of this network namespace."""
    groups = set()
    for line in Path('/proc/net/igmp').read_text().splitlines()[1:]:
        fields = line.split()
        if line[:1].isspace() and fields and len(fields[0]) == 8:
            groups.add(_decode_address(fields[0]))
    return groups


def dds_ports(domain_id: int) -> range:
    """Return the well-known Fast DDS UDP ports of a domain (RTPS 9.6.1.1, PB=7400, DG=250)."""
    base = 7400 + 250 * domain_id
    return range(base, base + 250)


def assert_confined_to_loopback(sockets: list[UdpSocket], domain_id: int) -> None:
    """Assert the loopback property of the module docstring for one process's sockets."""
    assert sockets, 'the process holds no UDP socket: no DDS participant was created'
    assert [s for s in sockets if s.family == 'IPv6'] == []
    domain_ports = dds_ports(domain_id)
    receivers = [s for s in sockets if s.port in domain_ports]
    assert receivers, f'no socket on the ports of domain {domain_id}: {sockets}'
    assert {s.address for s in sockets} == {LOOPBACK}, sockets
    assert not any(
        ipaddress.ip_address(group) in ipaddress.ip_network('239.255.0.0/16')
        for group in joined_multicast_groups()
    ), 'a DDS multicast group (239.255.x.x) is joined'


def test_profile_is_packaged_and_loopback_only():
    root = ElementTree.parse(loopback.loopback_profile_path()).getroot()
    ns = PROFILES_NS
    transport = root.find(f'{ns}profiles/{ns}transport_descriptors/{ns}transport_descriptor')
    assert transport.findtext(f'{ns}type') == 'UDPv4'
    whitelist = transport.findall(f'{ns}interfaceWhiteList/{ns}address')
    assert [a.text for a in whitelist] == [LOOPBACK]
    participant = root.find(f'{ns}profiles/{ns}participant')
    assert participant.get('is_default_profile') == 'true'
    rtps = participant.find(f'{ns}rtps')
    assert rtps.findtext(f'{ns}useBuiltinTransports') == 'false'
    assert rtps.findtext(f'{ns}userTransports/{ns}transport_id') == transport.findtext(
        f'{ns}transport_id')
    for locators in ('metatrafficUnicastLocatorList', 'initialPeersList'):
        addresses = rtps.findall(f'{ns}builtin/{ns}{locators}/{ns}locator/{ns}udpv4/{ns}address')
        assert [a.text for a in addresses] == [LOOPBACK], locators


def test_confine_sets_environment(monkeypatch):
    for name in ('ROS_STATIC_PEERS', 'ROS_DISCOVERY_SERVER', 'SKIP_DEFAULT_XML_FILE'):
        monkeypatch.setenv(name, '192.0.2.1')
    loopback.confine_dds_to_loopback(TEST_DOMAIN_ID)
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(loopback.loopback_profile_path())
    assert Path(os.environ['FASTRTPS_DEFAULT_PROFILES_FILE']).is_file()
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'
    assert os.environ['ROS_DOMAIN_ID'] == str(TEST_DOMAIN_ID)
    assert os.environ['RMW_IMPLEMENTATION'] == 'rmw_fastrtps_cpp'
    for name in ('ROS_STATIC_PEERS', 'ROS_DISCOVERY_SERVER', 'SKIP_DEFAULT_XML_FILE'):
        assert name not in os.environ


@pytest.mark.parametrize('domain_id', [-1, 102, 232])
def test_confine_rejects_domain_out_of_range(domain_id):
    with pytest.raises(ValueError, match=r'domain_id must be in 0\.\.101'):
        loopback.confine_dds_to_loopback(domain_id)


@pytest.mark.parametrize('domain_id', [1.0, '7', True, None])
def test_confine_rejects_non_integer_domain(domain_id):
    with pytest.raises(ValueError, match=r'domain_id must be an integer in 0\.\.101'):
        loopback.confine_dds_to_loopback(domain_id)


def test_rejected_domain_leaves_environment_unchanged():
    before = dict(os.environ)
    with pytest.raises(ValueError):
        loopback.confine_dds_to_loopback(500)
    assert dict(os.environ) == before


def _joint_state(positions: list[float]) -> JointState:
    message = JointState()
    message.name = ['finger_joint_1', 'finger_joint_2']
    message.position = positions
    return message


@pytest.mark.ros
def test_pub_sub_in_process_binds_loopback_only(
    ros_context: Context,
    spin_until: Callable[[Executor, Callable[[], bool], float], bool],
):
    before = {s.inode for s in udp_sockets(os.getpid())}
    node = rclpy.create_node('loopback_pub_sub', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    received: list[JointState] = []
    node.create_subscription(JointState, '/joint_states', received.append, 10)
    publisher = node.create_publisher(JointState, '/joint_states', 10)
    timer = node.create_timer(0.05, lambda: publisher.publish(_joint_state([0.25, -0.5])))

    assert spin_until(executor, lambda: bool(received), 10.0)
    assert list(received[0].name) == ['finger_joint_1', 'finger_joint_2']
    assert list(received[0].position) == [0.25, -0.5]
    opened = [s for s in udp_sockets(os.getpid()) if s.inode not in before]
    assert_confined_to_loopback(opened, TEST_DOMAIN_ID)

    node.destroy_timer(timer)
    executor.shutdown()
    node.destroy_node()


PUBLISHER_PROCESS = """
import time

import rclpy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node('loopback_test_publisher')
publisher = node.create_publisher(JointState, '/joint_states', 10)
message = JointState()
message.name = ['finger_joint_1', 'finger_joint_2']
message.position = [0.125, 1.5]
try:
    while True:
        publisher.publish(message)
        time.sleep(0.05)
except KeyboardInterrupt:
    pass
finally:
    node.destroy_node()
    rclpy.try_shutdown()
"""


#: A guard against a hang, not a speed bound: on a loaded machine a Python process takes tens
#: of seconds to start, or to tear down its DDS participant after SIGINT (20 s was exceeded
#: in a full suite run on two shared cores; alone the test takes under a second).
PROCESS_GUARD_S = 180.0


@pytest.mark.ros
def test_pub_sub_across_processes_over_loopback(
    ros_context: Context,
    spin_until: Callable[[Executor, Callable[[], bool], float], bool],
):
    node = rclpy.create_node('loopback_subscriber', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    received: list[JointState] = []
    node.create_subscription(JointState, '/joint_states', received.append, 10)
    # The child inherits this process's environment, confined by conftest.py.
    child = subprocess.Popen(
        [sys.executable, '-c', PUBLISHER_PROCESS],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        arrived = spin_until(executor, lambda: bool(received) or child.poll() is not None,
                             PROCESS_GUARD_S)
        assert child.poll() is None, child.communicate()[1]
        assert arrived, f'no JointState from the publisher process within {PROCESS_GUARD_S} s'
        assert list(received[0].name) == ['finger_joint_1', 'finger_joint_2']
        assert list(received[0].position) == [0.125, 1.5]
        assert_confined_to_loopback(udp_sockets(child.pid), TEST_DOMAIN_ID)
        assert_confined_to_loopback(udp_sockets(os.getpid()), TEST_DOMAIN_ID)
        child.send_signal(signal.SIGINT)
        _, stderr = child.communicate(timeout=PROCESS_GUARD_S)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 0, stderr
    assert 'Traceback' not in stderr, stderr
    executor.shutdown()
    node.destroy_node()


def test_udp_socket_listing_sees_a_known_socket():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((LOOPBACK, 0))
        port = probe.getsockname()[1]
        assert (LOOPBACK, port) in {(s.address, s.port) for s in udp_sockets(os.getpid())}
