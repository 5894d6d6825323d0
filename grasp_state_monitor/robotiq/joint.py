"""The driver joint of ``/joint_states`` from the status registers (ROS-free).

:class:`DriverJoint` turns each status read into the driver's position (gPO through the
position map, rad), velocity (the change of position over ``window`` s: gPO moves in steps
of 3.1 mrad, so a difference of successive reads at 200 Hz would jump by 0.6 rad/s) and
effort (gCU through the current map, N m, signed closing-positive by the request's
direction: gPR at or above gPO closes; None without a current map). Times s.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from grasp_state_monitor.robotiq.link import GripperStatus
from grasp_state_monitor.robotiq.maps import TableMap

__all__ = ['DriverJoint', 'DriverSample']


@dataclass(frozen=True)
class DriverSample:
    """The driver joint at one status read.

    Attributes:
        t: Time of the read (s).
        position: Driver angle (rad).
        velocity: Its rate (rad/s).
        effort: Driver torque (N m), None without a current map.
    """

    t: float
    position: float
    velocity: float
    effort: float | None


class DriverJoint:
    """Successive status reads into driver samples (module docstring).

    Args:
        position: The position map.
        current: The current map, or None.
        window: Span of the velocity's difference (s).
    """

    def __init__(self, position: TableMap, current: TableMap | None, window: float) -> None:
        self.position, self.current, self.window = position, current, window
        self._history: deque[tuple[float, float]] = deque()

    def sample(self, status: GripperStatus) -> DriverSample:
        """Return the driver's sample at a status read."""
        q = self.position.value(status.position)
        history = self._history
        history.append((status.t, q))
        while len(history) > 2 and history[1][0] <= status.t - self.window:
            history.popleft()
        t0, q0 = history[0]
        velocity = (q - q0) / (status.t - t0) if status.t > t0 else 0.0
        effort = None
        if self.current is not None:
            sign = 1.0 if status.request_echo >= status.position else -1.0
            effort = sign * self.current.value(status.current)
        return DriverSample(status.t, q, velocity, effort)

    def reset(self) -> None:
        """Forget the history (after a reconnection the motion in between is unknown)."""
        self._history.clear()
