"""What a grasp's owner can act on: the advisor, the time to event, the loss probability.

:mod:`~grasp_state_monitor.core.advice.advisor` searches the actuator torque and the spring
for a stable end with a margin; :mod:`~grasp_state_monitor.core.advice.motion` times the
damped slide to its end; :mod:`~grasp_state_monitor.core.advice.probability` gives the
probability of losing the object under sensor noise. Each serves every finger of the model.
"""

__all__: list[str] = []
