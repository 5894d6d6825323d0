"""A simulated Robotiq TSF-85 tactile fingertip and the 2F-85's gPO, as the real ones report.

The TSF-85 (one per fingertip) has a 7 x 4 grid of static pressure taxels (uint16); here
each taxel holds the normal force on it in millinewtons (the calibrated map of the package's
convention, ``docs/real_2f85.md``). :class:`SimulatedPad` makes a frame from MuJoCo's
contact forces on the pad (:meth:`~grasp_state_monitor.sim.robotiq_servo.RobotiqServo.
pad_contacts`):

* the rows cover the pad's face in equal parts, from where its collision boxes begin
  (:func:`~grasp_state_monitor.sim.gripper_runs.pad_start`, 7.02 mm) to its tip (l2,
  44.52 mm), row 0 at the inner end; the columns (4) lie across the pad, :data:`COLUMN_PITCH`
  apart;
* an elastomer spreads each contact's normal force with a Gaussian kernel of
  :data:`KERNEL_SIGMA` along the pad (integrated over each row's extent, so a frame's sum
  is the force on the face); across the pad, a point contact (a sphere) spreads with the same
  kernel about the pad's middle and a line contact (a cylinder along the joint axes) evenly;
* each taxel gets Gaussian noise of :data:`NOISE_MN` mN, is rounded and clipped to
  0..65535 (a saturated taxel reads 65535).

:class:`SimulatedImu` is the pad's IMU, computed from MuJoCo's own body kinematics of the
follower (the distal phalanx that carries the pad; the model itself is not changed): the
gyroscope gives the body's angular velocity in its own frame averaged over each output
period, as a MEMS gyroscope's decimation filter does (the rotation between two samples over
their interval: so that integrating the samples gives the rotation, as on the real sensor),
the accelerometer the body's linear acceleration less gravity (the model has none), as
MuJoCo's ``accelerometer`` sensor computes it at a site on that body. Each gyroscope axis
gets a bias drawn once per run, every axis white noise; then each is quantised to the stated
full scale (int16 counts, as the TSF-85's packets carry them;
:data:`GYRO_COUNTS_PER_RAD_S`, :data:`ACCEL_COUNTS_PER_M_S2`).
In the follower's frame the joint axes are its x axis (:data:`GYRO_AXIS`), so the gyroscope's
x is d(theta1 + theta2)/dt.

:func:`gpo_angle` quantises the driver angle as gPO does (256 steps over 0-0.8 rad).
This module does not import the numerical core. Lengths m, forces N (taxels mN), rates
rad/s, accelerations m/s^2.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

from grasp_state_monitor.sim.gripper_runs import gripper_geometry, pad_start
from grasp_state_monitor.sim.robotiq_servo import (
    driver_angle,
    PadContact,
    position_count,
    RobotiqServo,
)
import mujoco
import numpy as np

__all__ = ['ACCEL_COUNTS_PER_M_S2', 'COLUMNS', 'COLUMN_PITCH', 'GYRO_AXIS',
           'GYRO_COUNTS_PER_RAD_S', 'KERNEL_SIGMA', 'NOISE_MN', 'ROWS', 'SimulatedImu',
           'SimulatedPad', 'gpo_angle']

#: Taxel rows along the pad and columns across it.
ROWS, COLUMNS = 7, 4
#: Distance (m) between the columns' centres across the pad.
COLUMN_PITCH = 0.005
#: Standard deviation (m) of the elastomer's Gaussian spread of a contact.
KERNEL_SIGMA = 0.002
#: Standard deviation of a taxel's noise (mN).
NOISE_MN = 5.0
#: A taxel's full scale (counts, mN).
FULL_SCALE = 65535
#: Gyroscope counts per rad/s: int16 over +-2000 deg/s (a stated MEMS full scale).
GYRO_COUNTS_PER_RAD_S = 32768.0 / math.radians(2000.0)
#: Accelerometer counts per m/s^2: int16 over +-16 g.
ACCEL_COUNTS_PER_M_S2 = 32768.0 / (16.0 * 9.80665)
#: The joint axes in the follower's frame (the IMU's, here): the flexing rate's direction.
GYRO_AXIS = (1.0, 0.0, 0.0)


def gpo_angle(driver: float) -> float:
    """Return the driver angle (rad) that gPO reports: the nearest of 256 steps, clamped.

    >>> round(gpo_angle(0.4012), 6), gpo_angle(-0.2)
    (0.401569, 0.0)
    """
    return driver_angle(position_count(driver))


def _erf_cdf(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.vectorize(math.erf)(x / math.sqrt(2.0)))


@dataclass(frozen=True)
class SimulatedPad:
    """A TSF-85 on the 2F-85's pad (module docstring).

    Attributes:
        start: Where the face begins along the pad (m).
        end: Its tip (m).
        sigma: The elastomer kernel's standard deviation (m).
        noise_mn: Taxel noise (mN).
        line: Whether the contact is a line across the pad (a cylinder) or a point.
    """

    start: float
    end: float
    sigma: float = KERNEL_SIGMA
    noise_mn: float = NOISE_MN
    line: bool = False

    @classmethod
    def on_2f85(cls, line: bool = False, sigma: float = KERNEL_SIGMA,
                noise_mn: float = NOISE_MN) -> SimulatedPad:
        """Return the pad of the Menagerie 2F-85's right finger (face 7.02-44.52 mm)."""
        _, geometry = gripper_geometry()
        return cls(pad_start(), float(geometry['l2']), sigma, noise_mn, line)

    @property
    def rows(self) -> np.ndarray:
        """Row centres along the pad (m), row 0 first."""
        pitch = (self.end - self.start) / ROWS
        return self.start + (np.arange(ROWS) + 0.5) * pitch

    def _row_weights(self, k: float) -> np.ndarray:
        """Share of a contact at k (m) on each row: the kernel over the row's extent."""
        edges = np.linspace(self.start, self.end, ROWS + 1)
        cdf = _erf_cdf((edges - k) / self.sigma)
        return np.diff(cdf)

    def _column_weights(self) -> np.ndarray:
        if self.line:
            return np.full(COLUMNS, 1.0 / COLUMNS)
        centres = (np.arange(COLUMNS) - 0.5 * (COLUMNS - 1)) * COLUMN_PITCH
        edges = np.concatenate([[-np.inf], 0.5 * (centres[1:] + centres[:-1]), [np.inf]])
        return np.diff(_erf_cdf(edges / self.sigma))

    def forces(self, contacts: Sequence[PadContact]) -> np.ndarray:
        """Noise-free force on each taxel (N), ``(rows, columns)``."""
        out = np.zeros((ROWS, COLUMNS))
        cols = self._column_weights()
        for c in contacts:
            out += c.normal_force * np.outer(self._row_weights(c.k), cols)
        return out

    def frame(self, contacts: Sequence[PadContact], rng: np.random.Generator) -> np.ndarray:
        """One pressure frame: uint16 mN per taxel, ``(rows, columns)``, with noise."""
        mn = 1e3 * self.forces(contacts) + rng.normal(0.0, self.noise_mn, (ROWS, COLUMNS))
        return np.clip(np.rint(mn), 0, FULL_SCALE).astype(np.uint16)


@dataclass(frozen=True)
class SimulatedImu:
    """The TSF-85's IMU on the follower of one finger (module docstring).

    Attributes:
        gyro_noise: White noise of each gyroscope axis (rad/s, one sigma per sample).
        gyro_bias: Standard deviation of each axis's bias, drawn once per run (rad/s).
        accel_noise: White noise of each accelerometer axis (m/s^2).
    """

    gyro_noise: float = 0.005
    gyro_bias: float = 0.002
    accel_noise: float = 0.05

    def bias(self, rng: np.random.Generator) -> np.ndarray:
        """Return a run's gyroscope offsets, one per axis (rad/s), drawn from ``rng``."""
        return rng.normal(0.0, self.gyro_bias, 3)

    @staticmethod
    def orientation(servo: RobotiqServo, side: str) -> np.ndarray:
        """Return the follower's orientation now (a unit quaternion, MuJoCo's order)."""
        return np.array(servo.data.xquat[servo.pads[side].body], dtype=float)

    def read(self, servo: RobotiqServo, side: str, previous: np.ndarray, period: float,
             bias: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(gyro, accel)`` as int16 counts (3 each) in the follower's frame, now.

        ``previous`` is the follower's orientation (:meth:`orientation`) one output
        ``period`` (s) ago: the gyroscope's mean rate is the rotation since then over it.
        """
        model, data = servo.model, servo.data
        body = servo.pads[side].body
        rotation = np.zeros(3)
        mujoco.mju_subQuat(rotation, self.orientation(servo, side), previous)
        gyro = rotation / period + bias + rng.normal(0.0, self.gyro_noise, 3)
        res = np.zeros(6)
        mujoco.mj_rnePostConstraint(model, data)
        mujoco.mj_objectAcceleration(model, data, mujoco.mjtObj.mjOBJ_BODY, body, res, 1)
        accel = res[3:] - data.xmat[body].reshape(3, 3).T @ model.opt.gravity
        accel = accel + rng.normal(0.0, self.accel_noise, 3)
        return (_int16(gyro * GYRO_COUNTS_PER_RAD_S), _int16(accel * ACCEL_COUNTS_PER_M_S2))


def _int16(values: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(values), -32768, 32767).astype(np.int16)
