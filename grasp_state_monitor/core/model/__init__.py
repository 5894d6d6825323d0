"""The finger model: one description of every two-phalanx finger the package analyses.

:class:`~grasp_state_monitor.core.model.planar.PlanarFinger` is the one model: a planar
finger with any transmission (a crank, a gradient table, or the paper's coaxial input),
springs at both joints, offset pads and stops. The paper's
:class:`~grasp_state_monitor.core.model.finger.Finger` (Table 1's description, with its R(theta2))
is the case of a coaxial transmission: :func:`~grasp_state_monitor.core.model.planar.as_planar`
gives its model, exactly. Contact shapes (:mod:`~grasp_state_monitor.core.model.contact`),
trajectories of a fixed object (:mod:`~grasp_state_monitor.core.model.trajectory`) and the
statics (:mod:`~grasp_state_monitor.core.model.statics`) complete it.
"""

__all__: list[str] = []
