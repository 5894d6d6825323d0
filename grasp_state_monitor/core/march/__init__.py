"""The compiled march: one implementation of every finger's slide, stops and contact shapes.

:mod:`~grasp_state_monitor.core.march.kernel` holds the numba code,
:mod:`~grasp_state_monitor.core.march.layout` lays a finger out for it and
:mod:`~grasp_state_monitor.core.march.cache` says where numba keeps the compiled code.
"""

__all__: list[str] = []
