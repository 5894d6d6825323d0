"""The ``grasp_state_tsf85`` node: a Robotiq TSF-85 on a serial port, as the monitor's pad topics.

It reads the sensor through :class:`~grasp_state_monitor.tsf85.link.TactileLink`
(``pyrobotiqtactile`` over pyserial) and publishes, for each fingertip named in
``fingers`` (index = the sensor's fingertip id; '' skips one):

=================================  ==========================  ===========
topic                              type                        QoS
=================================  ==========================  ===========
``<finger>/tactile/pressure``      sensor_msgs/Image mono16    sensor data
``<finger>/tactile/imu``           sensor_msgs/Imu             sensor data
``/diagnostics``                   DiagnosticArray             reliable, 10
=================================  ==========================  ===========

The frames follow the monitor's conventions (``docs/real_2f85.md``): 7 x 4, row-major, mN
per taxel (``pressure_scale`` mN per count: the force map a user calibrates), row 0 at the
pad's inner end, ``header.stamp`` the host's time at the packet. The Imu carries the
gyroscope (rad/s) and accelerometer (m/s^2) in the IMU's frame (``frame_id``
``<finger>_tsf85``), no orientation (its covariance[0] is -1). A port that cannot be
opened, or disappears, is an ERROR on ``/diagnostics`` naming it; the node keeps running
and opens it again every ``reopen_period`` s. An open port from which no sample has come for
:data:`SILENCE_S` s (or 20 sensor periods, whichever is longer) is a WARN: a device that is
not the sensor's hub, or a sensor that does not stream. Malformed packets (bytes lost or
damaged on the line: :func:`~grasp_state_monitor.tsf85.link.packet_problem`) are dropped,
and a report that follows some is a WARN that counts them. A ``period_ms`` outside 0-255 is
refused at start (exit code 1); fingertip ids beyond the names in ``fingers`` are not
published (the hub has two pads: a third name is warned of at start).

Parameters: ``port`` (/dev/ttyUSB0), ``fingers`` ([right, left]), ``period_ms`` (10),
``pressure_scale`` (1.0), ``gyro_scale`` and ``accel_scale`` (the stated full scales of
:mod:`~grasp_state_monitor.tsf85.link`), ``reopen_period`` (1.0 s).
"""

from __future__ import annotations

from collections.abc import Sequence
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3
from grasp_state_monitor.ros.executable import run_node
from grasp_state_monitor.ros.node import ConfigurationError
from grasp_state_monitor.tsf85.link import (
    ACCEL_SCALE,
    GYRO_SCALE,
    LinkSettings,
    PadSample,
    TactileLink,
    TactileLinkError,
)
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image, Imu

__all__ = ['Tsf85Node', 'main']

NODE_NAME = 'grasp_state_tsf85'
SENSOR_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
STATUS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: Period (s) of the timer that drains the serial port.
READ_PERIOD_S = 0.002
#: Shortest silence (s) of an open port that is reported (WARN): no sample from the sensor.
SILENCE_S = 1.0
#: Fingertips of the sensor's hub.
HUB_FINGERS = 2


class Tsf85Node(Node):
    """Publish a TSF-85's frames and IMU (module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.link: TactileLink | None = None
        self._closing = False     # destroy_node under way: a failing read is its doing
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ('port', '/dev/ttyUSB0'), ('fingers', ['right', 'left']), ('period_ms', 10),
            ('pressure_scale', 1.0), ('gyro_scale', GYRO_SCALE), ('accel_scale', ACCEL_SCALE),
            ('reopen_period', 1.0))}
        if not 0 <= int(p['period_ms']) <= 255:
            message = f"period_ms: must be in [0, 255] (got {p['period_ms']})"
            self.get_logger().fatal(f'refusing to start: {message}')
            self.destroy_node()
            raise ConfigurationError(message)
        self.settings = LinkSettings(str(p['port']), int(p['period_ms']),
                                     float(p['pressure_scale']), float(p['gyro_scale']),
                                     float(p['accel_scale']))
        self.fingers: Sequence[str] = list(p['fingers'])
        if len(self.fingers) > HUB_FINGERS:
            self.get_logger().warning(
                f'fingers: the hub has {HUB_FINGERS} pads; {list(self.fingers[HUB_FINGERS:])} '
                'will receive nothing')
        self._silence_s = max(SILENCE_S, 20e-3 * int(p['period_ms']))
        self._last_sample = time.monotonic()
        self._malformed_seen = 0
        self._pubs = {name: (self.create_publisher(Image, f'{name}/tactile/pressure', SENSOR_QOS),
                             self.create_publisher(Imu, f'{name}/tactile/imu', SENSOR_QOS))
                      for name in self.fingers if name}
        self._status = self.create_publisher(DiagnosticArray, '/diagnostics', STATUS_QOS)
        self.published = 0
        self.problem = ''
        self._reopen()
        self.create_timer(float(p['reopen_period']), self._reopen)
        self.create_timer(READ_PERIOD_S, self._read)

    def _reopen(self) -> None:
        """Open the link if it is closed; report the link's state on /diagnostics."""
        if self.link is None:
            link = TactileLink(self.settings)
            try:
                link.connect()
                self.link, self.problem = link, ''
                self._last_sample = time.monotonic()
                self._malformed_seen = 0
            except TactileLinkError as exc:
                self._fail(str(exc))
        self._report()

    def _fail(self, message: str) -> None:
        if message != self.problem:
            self.get_logger().error(message)
        self.problem = message

    def _report(self) -> None:
        level = DiagnosticStatus.ERROR if self.problem else DiagnosticStatus.OK
        message = self.problem or f'streaming, {self.published} samples published'
        malformed = self.link.malformed if self.link is not None else self._malformed_seen
        if not self.problem and malformed > self._malformed_seen:
            level = DiagnosticStatus.WARN
            assert self.link is not None
            message = (f'{malformed - self._malformed_seen} malformed packets dropped since the '
                       f'last report ({malformed} in all; the latest: {self.link.last_problem}); '
                       f'{self.published} samples published')
        self._malformed_seen = malformed
        silent = time.monotonic() - self._last_sample
        if not self.problem and silent > self._silence_s:
            level = DiagnosticStatus.WARN
            message = (f'no sample from the sensor for {silent:.3g} s on {self.settings.port}: '
                       'is it the TSF-85 hub, and does it stream? '
                       f'({self.published} samples published)')
        status = DiagnosticStatus(level=level, name=f'{NODE_NAME}: link', hardware_id=(
            f'TSF-85 on {self.settings.port}'), message=message)
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._status.publish(msg)

    def _read(self) -> None:
        if self.link is None:
            return
        try:
            samples = self.link.read()
        except TactileLinkError as exc:
            self.link = None
            if self._closing:     # the port closed under the read by destroy_node
                return
            self._fail(str(exc))
            self._report()
            return
        for sample in samples:
            self._last_sample = time.monotonic()
            self._publish(sample)

    def _publish(self, sample: PadSample) -> None:
        name = self.fingers[sample.finger] if sample.finger < len(self.fingers) else ''
        if not name:
            return
        frames, imus = self._pubs[name]
        sec, nsec = divmod(round(sample.stamp_s * 1e9), 1_000_000_000)
        if sample.pressure_mn is not None:
            rows, cols = sample.pressure_mn.shape
            image = Image(height=rows, width=cols, encoding='mono16', is_bigendian=0,
                          step=2 * cols, data=sample.pressure_mn.astype('<u2').tobytes())
            image.header.stamp.sec, image.header.stamp.nanosec = sec, nsec
            image.header.frame_id = f'{name}_tsf85'
            frames.publish(image)
        if sample.angular_velocity is not None and sample.linear_acceleration is not None:
            imu = Imu(angular_velocity=Vector3(x=sample.angular_velocity[0],
                                               y=sample.angular_velocity[1],
                                               z=sample.angular_velocity[2]),
                      linear_acceleration=Vector3(x=sample.linear_acceleration[0],
                                                  y=sample.linear_acceleration[1],
                                                  z=sample.linear_acceleration[2]))
            imu.orientation_covariance[0] = -1.0
            imu.header.stamp.sec, imu.header.stamp.nanosec = sec, nsec
            imu.header.frame_id = f'{name}_tsf85'
            imus.publish(imu)
        elif sample.pressure_mn is None:
            return   # neither a frame nor an IMU sample: nothing published
        self.published += 1

    def destroy_node(self) -> None:
        """Close the serial link, then destroy the node."""
        self._closing = True
        if self.link is not None:
            self.link.close()
            self.link = None
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the node until Ctrl-C or SIGTERM; 0 after a clean shutdown, 1 after a refusal."""
    rclpy.init(args=args)
    return run_node(Tsf85Node, refusals=(ConfigurationError,))
