"""The Robotiq TSF-85 tactile fingertips over their USB serial link (``pyrobotiqtactile``).

:class:`~grasp_state_monitor.tsf85.link.TactileLink` opens the sensor's serial port,
starts its stream (the autosend command) and turns each packet that the library's own
parser decodes into one :class:`~grasp_state_monitor.tsf85.link.PadSample` per fingertip:
the 7 x 4 static pressure frame in mN (a calibrated map), the gyroscope in rad/s and the
accelerometer in m/s^2, stamped on the host's clock. The node ``grasp_state_tsf85``
(:mod:`grasp_state_monitor.ros.tsf85`) publishes them as the monitor's pad topics. No ROS
here; errors are :class:`~grasp_state_monitor.tsf85.link.TactileLinkError`.
"""

from grasp_state_monitor.tsf85.link import LinkSettings, PadSample, TactileLink, TactileLinkError

__all__ = ['LinkSettings', 'PadSample', 'TactileLink', 'TactileLinkError']
