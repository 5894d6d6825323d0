"""Settings of a supervised hand: its fingers, the timing and thresholds, the plane grid.

Plain frozen data, built by :mod:`grasp_state_monitor.supervision.parameters` from the
node's parameters and read by every step of the supervision. Units: m (or the finger's
length unit), rad, N m, s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from grasp_state_monitor.core.advice.motion import Damping, Inertia
from grasp_state_monitor.core.advice.probability import SensorNoise
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.mirror import MirrorPlane
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.supervision.estimator import TactileSettings

__all__ = ['CONTACTS', 'FingerSettings', 'MonitorConfig', 'MonitorSettings', 'PadsTouch',
           'PlaneSettings']

#: Which contact: the proximal or the distal phalanx.
CONTACTS = ('proximal', 'distal')


@dataclass(frozen=True)
class FingerSettings:
    """Everything the supervisor needs to know about one finger.

    Attributes:
        name: Finger name (status name, topic and joint prefix).
        finger: The validated finger model (m, rad, N m); for a planar finger, the paper's
            finger equivalent at its reference theta1
            (:func:`~grasp_state_monitor.core.plane.slices.slice_finger`): its lengths,
            distal joint range, friction and actuator.
        shape: Local object shape at the distal contact.
        proximal_joint: Name of the proximal joint (theta1) in the joint states.
        distal_joint: Name of the distal joint (theta2) in the joint states.
        actuator_joint: Joint whose effort is the live actuator torque Ta (N m); '' for none.
        proximal_frame: Expected header frame of proximal contacts; '' accepts any.
        distal_frame: Expected header frame of distal contacts; '' accepts any.
        proximal_topic: Topic of the proximal contacts (as configured).
        distal_topic: Topic of the distal contacts (as configured).
        planar: The planar finger (crank or gradient-table transmission), None for the
            paper's finger. Its forces and predictions replace the paper's; its joint map
            turns the robot's joint coordinates into theta1, theta2 and the input's effort
            into Ta.
        damping: Viscous damping of the joints and the actuator (N m s/rad) for the time to
            event's motion model; zero: the observed rate of theta1 is used.
        noise: Standard deviations of the contact location (m) and joint angle (rad)
            noise for the loss probability; zero: exact measurements.
        tactile: For a finger whose inputs are its actuator angle and a tactile pad
            (``inputs: driver_tactile``), how they are read
            (:mod:`~grasp_state_monitor.supervision.estimator`); None: measured joints and
            contacts.
        contact_separation: How far (m) the pad leaves the object before a contact lost on
            the input's travel limit is gone, for the time to event (0: at once).
        inertia: Inertia of the joints and the actuator (kg m^2) of the motion model;
            zero: the quasi-static slide.
        pads_touch: For a finger of a parallel gripper, where its pad meets the opposing
            finger's (:class:`PadsTouch`); None: no opposing finger.
    """

    name: str
    finger: Finger
    shape: ContactShape = field(default_factory=ContactShape.point)
    proximal_joint: str = ''
    distal_joint: str = ''
    actuator_joint: str = ''
    proximal_frame: str = ''
    distal_frame: str = ''
    proximal_topic: str = ''
    distal_topic: str = ''
    planar: PlanarFinger | None = None
    damping: Damping = field(default_factory=Damping)
    noise: SensorNoise = field(default_factory=SensorNoise)
    tactile: TactileSettings | None = None
    contact_separation: float = 0.0
    inertia: Inertia = field(default_factory=Inertia)
    pads_touch: PadsTouch | None = None

    @classmethod
    def default(cls, name: str, finger: Finger,
                shape: ContactShape | None = None) -> FingerSettings:
        """Return settings with the default joint, frame and topic names of ``name``."""
        return cls(name, finger, shape or ContactShape.point(), f'{name}_joint_1',
                   f'{name}_joint_2', '', f'{name}_proximal_link', f'{name}_distal_link',
                   f'{name}/contact/proximal', f'{name}/contact/distal')

    def frame(self, which: str) -> str:
        """Return the expected frame of the ``which`` ('proximal' or 'distal') contact."""
        return self.proximal_frame if which == 'proximal' else self.distal_frame

    def topic(self, which: str) -> str:
        """Return the topic of the ``which`` ('proximal' or 'distal') contact."""
        return self.proximal_topic if which == 'proximal' else self.distal_topic


@dataclass(frozen=True)
class PadsTouch:
    """Where a finger's pad meets the opposing finger's (see the core's ``mirror``).

    A distal contact within ``span`` (m) of the pad's end nearest the hand's mid-plane,
    while that end is within ``gap`` (m) of the plane (or past it), is the other pad.

    Attributes:
        plane: The hand's mid-plane in the finger's palm frame.
        gap: Largest distance (m) of the pad's end from the plane at which the pads touch.
        span: Largest distance (m) of the contact from that end.
    """

    plane: MirrorPlane
    gap: float
    span: float


@dataclass(frozen=True)
class MonitorSettings:
    """Timing and decision thresholds shared by all fingers.

    Attributes:
        contact_timeout: A lost contact message is held this long (s); a contact stream silent
            for longer, by the clock, makes the finger STALE.
        joint_timeout: Joint states older than this (s) by the clock make the finger STALE.
        rest_travel: A stable slide shorter than this (rad of theta1) counts as at rest.
        frontier_margin: Plane cells around a resting state checked for non-stable outcomes.
        recommendation_period: Shortest interval (s) between two recommendations, unless the
            outcome changes.
        loss_warn_probability: An OK grasp whose stable outcome has at least this loss
            probability (under the sensor noise) is WARN.
    """

    contact_timeout: float = 0.25
    joint_timeout: float = 0.5
    rest_travel: float = 0.02
    frontier_margin: int = 2
    recommendation_period: float = 0.2
    loss_warn_probability: float = 0.2


@dataclass(frozen=True)
class PlaneSettings:
    """Grid and cache of the precomputed grasp-state planes.

    Attributes:
        k2_steps: Grid cells along k2/l2.
        theta2_steps: Grid cells along theta2.
        cache_dir: Plane cache directory; '' for the default one
            (:func:`~grasp_state_monitor.core.plane.plane.default_cache_dir`).
        theta1_step: Largest theta1 step (rad) between the precomputed slices of a planar
            finger's plane.
    """

    k2_steps: int = 200
    theta2_steps: int = 200
    cache_dir: str = ''
    theta1_step: float = 0.1


@dataclass(frozen=True)
class MonitorConfig:
    """Configuration of a :class:`Supervisor`.

    Attributes:
        fingers: The fingers, in order.
        monitor: Timing and thresholds.
        plane: Plane grid and cache.
    """

    fingers: tuple[FingerSettings, ...]
    monitor: MonitorSettings = field(default_factory=MonitorSettings)
    plane: PlaneSettings = field(default_factory=PlaneSettings)

    def finger(self, name: str) -> FingerSettings:
        """Return the settings of the finger called ``name``.

        Raises:
            KeyError: if there is no such finger.
        """
        for settings in self.fingers:
            if settings.name == name:
                return settings
        raise KeyError(name)
