"""The estimated inputs of a finger that reports its actuator angle and a tactile pad.

A finger whose ``inputs`` are ``driver_tactile`` (``config/robotiq_2f85_tsf85.yaml``: a
Robotiq 2F-85 with TSF-85 pads, as sold) publishes a JointState with its actuator joint alone
(the driver; position only, the effort empty or a calibrated current) and a pressure frame
per pad (``<finger>/tactile/pressure``, :mod:`~grasp_state_monitor.supervision.tactile`).
:class:`FingerEstimator` turns them into what the finger's supervisor reads from a finger
with measured joints and contacts, through one :class:`~grasp_state_monitor.supervision.
observer.JointObserver`:

* each actuator sample: theta1, theta2 (:meth:`on_input`) with the
  :class:`~grasp_state_monitor.supervision.observer.Estimate` (its deviations, residual and
  mode) that the reports carry;
* each IMU sample (:meth:`on_imu`, where the pad has one): the gyroscope's rate about the
  joint axes (its angular velocity along ``gyro_axis``) to the observer, which measures a
  free closing's flex with it;
* each frame: the pad's contact (:meth:`on_frame`): the distal contact location fused from
  the pad and the trajectory (inverse-variance mean), NaN without a contact, and the proximal
  contact (NaN: absent; half the proximal phalanx, whose location no sensor gives, when the
  observer infers one). A bad frame (size, encoding, saturation, two blobs) is a problem.

The live node and the replay both feed the supervisor, which feeds this: one code path.
Units: rad, m, N m, N, s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.supervision.observer import Estimate, JointObserver, ObserverSettings
from grasp_state_monitor.supervision.records import ImuRecord, TactileRecord
from grasp_state_monitor.supervision.tactile import (
    decode_taxels,
    frame_problem,
    frame_reading,
    FrameProblem,
    kernel_params,
    pad_contact,
    PadContact,
    PadGeometry,
    Reading,
)

__all__ = ['INPUTS', 'FingerEstimator', 'TactileSettings']

#: What a finger reports: its joints and contacts, or its actuator and a tactile pad.
INPUTS = ('joints', 'driver_tactile')


@dataclass(frozen=True)
class TactileSettings:
    """How a finger with an actuator angle and a tactile pad is read.

    Attributes:
        topic: Topic of the pad's pressure frames (sensor_msgs/Image, mono16).
        pad: The pad's taxel geometry and thresholds.
        observer: The observer's settings.
        effort_to_torque: Ta (N m) per unit of the actuator joint's effort (1: the effort is
            the torque; a calibrated current map otherwise).
        imu_topic: Topic of the pad's IMU (sensor_msgs/Imu), '' for a pad without one.
        gyro_axis: The joint axes in the IMU's frame (a unit vector): positive along it is
            the distal phalanx flexing (theta1 + theta2 increasing).
    """

    topic: str
    pad: PadGeometry = field(default_factory=PadGeometry)
    observer: ObserverSettings = field(default_factory=ObserverSettings)
    effort_to_torque: float = 1.0
    imu_topic: str = ''
    gyro_axis: tuple[float, float, float] = (1.0, 0.0, 0.0)


class FingerEstimator:
    """The pad and the observer of one finger (module docstring).

    Args:
        finger: The planar finger.
        settings: Its tactile settings.
        compiled: Whether the pad and the observer's contact step are the compiled ones
            (:mod:`~grasp_state_monitor.supervision.estimator_kernel`) or their Python
            references (the same floats; the tests compare the two).
    """

    def __init__(self, finger: PlanarFinger, settings: TactileSettings,
                 compiled: bool = True) -> None:
        self.finger = finger
        self.settings = settings
        self.compiled = compiled
        self.observer = JointObserver(finger, settings.observer, compiled)
        self._pad_params = kernel_params(settings.pad)
        # The input joint's map (sign, offset), read per sample.
        m = finger.input_map
        self._input_map = (m.sign, m.offset)
        self._layout: tuple[int, int, str, int, int] | None = None   # of the last good frame
        self.reset()

    def reset(self) -> None:
        """Forget every sample (the observer's anchor and the pad's presence)."""
        self.observer.reset()
        self._present = False
        self._reading: Reading | None = None

    @property
    def contact(self) -> PadContact | None:
        """Return the last good frame's contact, None before one."""
        return None if self._reading is None else PadContact(*self._reading)

    def torque(self, effort: float | None, configured: float) -> float:
        """Ta (N m): a finite effort through ``effort_to_torque``, else the configured Ta.

        An effort of 0 is a motor that draws no current (a position servo resting at its
        goal, gCU 0): Ta 0, a finger that is not closing, as for measured joints; without
        an effort (an empty array) the configured Ta stands in.
        """
        if effort is not None and math.isfinite(effort):
            return effort * self.settings.effort_to_torque
        return configured

    def on_input(self, stamp_s: float, q: float, torque: float) -> Estimate:
        """Take an actuator joint sample q (rad) at ``stamp_s`` (s) with Ta (N m)."""
        sign, offset = self._input_map
        return self.observer.on_input(stamp_s, sign * q + offset, torque)

    def on_imu(self, record: ImuRecord) -> FrameProblem | None:
        """Take an IMU sample: its gyroscope along ``gyro_axis`` to the observer (rad/s).

        Returns the ``non_finite`` problem of a sample whose angular velocity is not finite.
        """
        w, a = record.angular_velocity, self.settings.gyro_axis
        # Python floats (the same values) whatever the sample's numbers: the arithmetic
        # here and the observer's on the rate runs per sample.
        rate = float(w[0]) * a[0] + float(w[1]) * a[1] + float(w[2]) * a[2]
        if not math.isfinite(rate):
            return 'non_finite', f'angular velocity {tuple(w)} rad/s is not finite'
        self.observer.on_gyro(record.stamp_s, rate)
        return None

    def on_frame(self, stamp_s: float, record: TactileRecord
                 ) -> tuple[float, float] | FrameProblem:
        """Take a pad frame; return the (proximal, distal) contact locations (m), or a problem.

        NaN is no contact.
        """
        pad = self.settings.pad
        layout = (record.height, record.width, record.encoding, record.step, len(record.data))
        if layout != self._layout:      # checked once for the frames of one layout
            problem = frame_problem(pad, *layout)
            if problem is not None:
                return problem
            self._layout = layout
        if self.compiled:
            found = frame_reading(record.data, record.is_bigendian, pad, self._pad_params,
                                  self._present)
        else:
            found = pad_contact(decode_taxels(record.data, record.is_bigendian), pad,
                                self._present)
        if len(found) == 2:
            return found
        present, x, _, sigma = self._reading = found
        self._present = present
        obs = self.observer
        obs.on_pad(stamp_s, present, x, sigma)
        est = obs.estimate
        if not present:
            return math.nan, math.nan
        if est is None or est.mode in ('not_observable', 'rigid', 'flexed', 'lost') or not (
                est.sigma_k2 > 0.0 and sigma > 0.0):
            distal = x
        else:
            w_pad, w_geo = 1.0 / sigma ** 2, 1.0 / est.sigma_k2 ** 2
            distal = (w_pad * x + w_geo * est.k2) / (w_pad + w_geo)
        proximal = 0.5 * self.finger.l1 if est is not None and est.proximal else math.nan
        return proximal, min(max(distal, 0.0), self.finger.l2)
